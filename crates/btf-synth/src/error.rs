//! Typed errors of the synthesis stage.

use thiserror::Error;

/// Everything that can go wrong when building a scene or synthesizing a BTF, a Flat-BTF or a VDIM.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum SynthError {
    /// The mesh has no triangles.
    #[error("mesh has no triangles (expected at least 1)")]
    EmptyMesh,
    /// A triangle refers to a vertex that does not exist.
    #[error("triangle {triangle} refers to vertex {vertex} (expected < {vertex_count})")]
    VertexIndex {
        /// Triangle index.
        triangle: usize,
        /// Offending vertex index.
        vertex: u32,
        /// Number of vertices.
        vertex_count: usize,
    },
    /// A vertex position or normal is not finite.
    #[error("vertex {vertex} has a non-finite {what} {value:?} (expected finite numbers)")]
    NonFinite {
        /// Vertex index.
        vertex: usize,
        /// "position", "normal" or "uv".
        what: &'static str,
        /// The value found.
        value: [f64; 3],
    },
    /// A vertex lies outside the tile box x, y in [0, 1].
    #[error(
        "vertex {vertex} at ({x}, {y}) lies outside the tile x, y in [0, 1] (the periodic tracer needs one tile copy per cell)"
    )]
    OutsideTile {
        /// Vertex index.
        vertex: usize,
        /// x coordinate.
        x: f64,
        /// y coordinate.
        y: f64,
    },
    /// Two arrays that must have the same length do not.
    #[error("{what} has length {found} (expected {expected})")]
    Length {
        /// Which array.
        what: &'static str,
        /// Its length.
        found: usize,
        /// The required length.
        expected: usize,
    },
    /// A parameter is out of its allowed range.
    #[error("invalid {name} {value} (expected {expected})")]
    Parameter {
        /// Parameter name.
        name: &'static str,
        /// Value given (formatted).
        value: String,
        /// Allowed range, in words.
        expected: &'static str,
    },
    /// A direction is not in the upper hemisphere or is not finite.
    #[error(
        "invalid {what} direction theta={theta_deg} deg, phi={phi_deg} deg (expected 0 <= theta < 90)"
    )]
    Direction {
        /// "view" or "light".
        what: &'static str,
        /// Polar angle, degrees.
        theta_deg: f64,
        /// Azimuth, degrees.
        phi_deg: f64,
    },
    /// A stored VDIM stream is damaged or not a VDIM stream.
    #[error("corrupt VDIM stream: {what} = {found} (expected {expected})")]
    Corrupt {
        /// The field.
        what: &'static str,
        /// The value read.
        found: String,
        /// What a valid stream holds.
        expected: String,
    },
    /// Push-pull filling of a view's holes failed (a non-finite defined value, a mask of the
    /// wrong size).
    #[error("cannot fill the holes of Flat-BTF view {view}: {source}")]
    Fill {
        /// The view.
        view: usize,
        /// The filler's error.
        #[source]
        source: btf_core::FillError,
    },
    /// A container of btf-core refused a shape or a length.
    #[error(transparent)]
    Shape(#[from] btf_core::ShapeError),
    /// The consumer callback of a streamed computation asked to stop.
    #[error("stopped by the consumer at view {view}: {message}")]
    Consumer {
        /// View index at which the consumer failed.
        view: usize,
        /// The consumer's message.
        message: String,
    },
}

/// Result alias of this crate.
pub type Result<T> = std::result::Result<T, SynthError>;

/// Checks a direction for use as view or light: finite, 0 <= theta < 90 degrees.
pub(crate) fn check_direction(what: &'static str, d: btf_core::Direction) -> Result<()> {
    let ok = d.theta.is_finite()
        && d.phi.is_finite()
        && d.theta >= 0.0
        && d.theta < std::f64::consts::FRAC_PI_2;
    if ok {
        Ok(())
    } else {
        Err(SynthError::Direction {
            what,
            theta_deg: d.theta.to_degrees(),
            phi_deg: d.phi.to_degrees(),
        })
    }
}

/// `Ok` where `ok` holds, else a [`SynthError::Parameter`] naming the parameter, the value
/// given and the allowed range.
pub(crate) fn check_param(
    ok: bool,
    name: &'static str,
    value: impl std::fmt::Display,
    expected: &'static str,
) -> Result<()> {
    if ok {
        Ok(())
    } else {
        Err(SynthError::Parameter {
            name,
            value: value.to_string(),
            expected,
        })
    }
}

/// Checks a parameter that must be a finite number > 0.
pub(crate) fn check_positive(name: &'static str, x: f64) -> Result<()> {
    check_param(x > 0.0 && x.is_finite(), name, x, "a finite number > 0")
}

/// Checks that an array has the required length ([`SynthError::Length`] naming it if not).
pub(crate) fn check_len(what: &'static str, found: usize, expected: usize) -> Result<()> {
    if found == expected {
        Ok(())
    } else {
        Err(SynthError::Length {
            what,
            found,
            expected,
        })
    }
}

/// Checks that `values` holds whole images of `nn` values each, at least one (one per light,
/// lights × N × N), and returns how many.
pub(crate) fn check_light_images<T>(what: &'static str, values: &[T], nn: usize) -> Result<usize> {
    if values.is_empty() || !values.len().is_multiple_of(nn) {
        return Err(SynthError::Length {
            what,
            found: values.len(),
            expected: nn * values.len().div_ceil(nn).max(1),
        });
    }
    Ok(values.len() / nn)
}
