//! The packed VDIM and the reference map as the GPU stores them.
//!
//! Decision: the packed VDIM is `Rgba16Float` by default (filterable on every adapter; at most
//! 1.2·10⁻⁴ parameter units of error), `Rgba32Float` only where FLOAT32_FILTERABLE exists;
//! R is `Rg32Float`, read with `textureLoad` (no filtering).

use btf_synth::packed::PackedVdim;
use half::f16;

use crate::error::{GpuError, Result, param};

/// Texel format of the packed VDIM texture (`[d, δx, δy, 0]`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum VdimFormat {
    /// Half floats: filterable on every adapter (the default). The values are rounded to
    /// f16 when the texture is built, and the CPU reference reads the rounded values.
    #[default]
    Rgba16Float,
    /// Single floats: needs the adapter feature `FLOAT32_FILTERABLE`.
    Rgba32Float,
}

/// The decoder's VDIM: the packed `[d, δ]` texture of report Figure 7 (layout and
/// texture coordinates of [`PackedVdim`]) plus the reference map R (unwrapped (s, t) per
/// reference texel, stored as `Rg32Float` and fetched without filtering).
#[derive(Debug, Clone, PartialEq)]
pub struct VdimTexture {
    /// The packed texture with the texel values as uploaded (rounded to f16 for
    /// [`VdimFormat::Rgba16Float`]).
    pub packed: PackedVdim,
    /// R(i, j), row-major N × N, as uploaded (f32).
    pub reference: Vec<[f32; 2]>,
    /// The texel format of the packed texture.
    pub format: VdimFormat,
}

fn round_f16(x: f32) -> f32 {
    f16::from_f32(x).to_f32()
}

impl VdimTexture {
    /// Builds the texture from a packed VDIM and its reference map
    /// ([`btf_synth::vdim::VdimEncoding::reference`]).
    pub fn new(packed: &PackedVdim, reference: &[[f64; 2]], format: VdimFormat) -> Result<Self> {
        let n = packed.resolution;
        if n == 0 || packed.rows < 2 || packed.azimuths < 1 {
            return Err(param(
                "packed VDIM grid",
                format!("N={n} P={} A={}", packed.rows, packed.azimuths),
                "N >= 1, P >= 2, A >= 1",
            ));
        }
        if packed.width != n * (packed.azimuths + 1) || packed.height != n * packed.rows {
            return Err(param(
                "packed VDIM size",
                format!("{}x{}", packed.width, packed.height),
                "N (A + 1) x N P",
            ));
        }
        if !(packed.theta_max > 0.0 && packed.theta_max < std::f64::consts::FRAC_PI_2) {
            return Err(param(
                "packed VDIM theta_max (rad)",
                packed.theta_max,
                "0 < θmax < π/2",
            ));
        }
        if packed.texels.len() != packed.width * packed.height {
            return Err(GpuError::Length {
                what: "packed VDIM texels",
                found: packed.texels.len(),
                expected: packed.width * packed.height,
            });
        }
        if reference.len() != n * n {
            return Err(GpuError::Length {
                what: "VDIM reference map",
                found: reference.len(),
                expected: n * n,
            });
        }
        check_finite("packed VDIM texel", &packed.texels, |t| {
            t.iter().all(|c| c.is_finite())
        })?;
        check_finite("VDIM reference texel", reference, |r| {
            r.iter().all(|c| c.is_finite())
        })?;
        let mut packed = packed.clone();
        if format == VdimFormat::Rgba16Float {
            for t in &mut packed.texels {
                *t = t.map(round_f16);
            }
        }
        Ok(Self {
            packed,
            reference: reference
                .iter()
                .map(|r| [r[0] as f32, r[1] as f32])
                .collect(),
            format,
        })
    }

    /// The closed-form VDIM of a flat plane at height `h` above the reference plane, on a
    /// `grid:PxA@θmax` sampling: `d = h tan θ_p`, `δ = (cos φ_a, sin φ_a)`, R = the texel
    /// centres (identity).
    pub fn analytic_plane(
        resolution: usize,
        rows: usize,
        azimuths: usize,
        theta_max_deg: f64,
        height: f64,
        format: VdimFormat,
    ) -> Result<Self> {
        if !(1..=4096).contains(&resolution) {
            return Err(param("VDIM resolution", resolution, "1..=4096"));
        }
        if rows < 2 || azimuths < 1 || !(theta_max_deg > 0.0 && theta_max_deg < 90.0) {
            return Err(param(
                "packed grid",
                format!("{rows}x{azimuths}@{theta_max_deg}"),
                "P >= 2, A >= 1, 0 < θmax < 90",
            ));
        }
        if !height.is_finite() || height < 0.0 {
            return Err(param("plane height", height, "finite and >= 0"));
        }
        let n = resolution;
        let bw = azimuths + 1;
        let (width, h_px) = PackedVdim::size(n, rows, azimuths);
        let theta_max = theta_max_deg.to_radians();
        let mut texels = vec![[0.0f32; 3]; width * h_px];
        for y in 0..h_px {
            let p = y % rows;
            let th = p as f64 * theta_max / (rows - 1) as f64;
            for x in 0..width {
                let a = (x % bw) % azimuths;
                let ph = std::f64::consts::TAU * a as f64 / azimuths as f64;
                texels[y * width + x] =
                    [(height * th.tan()) as f32, ph.cos() as f32, ph.sin() as f32];
            }
        }
        let packed = PackedVdim::new(n, rows, azimuths, theta_max, texels);
        let reference: Vec<[f64; 2]> = (0..n * n)
            .map(|k| {
                [
                    ((k % n) as f64 + 0.5) / n as f64,
                    ((k / n) as f64 + 0.5) / n as f64,
                ]
            })
            .collect();
        Self::new(&packed, &reference, format)
    }

    /// Texel data for upload: RGBA f32 (the alpha channel is 0).
    pub(crate) fn rgba_f32(&self) -> Vec<[f32; 4]> {
        self.packed
            .texels
            .iter()
            .map(|t| [t[0], t[1], t[2], 0.0])
            .collect()
    }
}

/// The largest error, in parameter units, that storing `packed` as half floats adds to
/// the decoded displacement `Δ = d · normalize(δ)` over all texels.
pub fn f16_displacement_error(packed: &PackedVdim) -> f64 {
    let decode = |t: [f32; 3]| {
        let [d, x, y] = t.map(f64::from);
        let l = (x * x + y * y).sqrt();
        if l < 1e-12 {
            [0.0, 0.0]
        } else {
            [d * x / l, d * y / l]
        }
    };
    packed
        .texels
        .iter()
        .map(|t| {
            let a = decode(*t);
            let b = decode(t.map(round_f16));
            ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
        })
        .fold(0.0, f64::max)
}

/// [`GpuError::NonFinite`] naming the first of `values` that is not `finite`.
fn check_finite<T: std::fmt::Debug>(
    what: &'static str,
    values: &[T],
    finite: impl Fn(&T) -> bool,
) -> Result<()> {
    match values.iter().position(|v| !finite(v)) {
        Some(index) => Err(GpuError::NonFinite {
            what,
            index,
            value: format!("{:?}", values[index]),
        }),
        None => Ok(()),
    }
}
