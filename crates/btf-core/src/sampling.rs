//! Directions and direction samplings (DESIGN §3).
//!
//! A [`Sampling`] is an ordered set of directions on the upper hemisphere. Three kinds exist:
//!
//! - [`Sampling::Ubo81`]: the 81 directions of the Bonn UBO2003 database, polar rings
//!   0°, 15°, 30°, 45°, 60°, 75° with 1, 6, 12, 18, 20, 24 azimuths equally spaced from φ = 0;
//! - [`Sampling::Grid`]: `P` polar rows equally spaced from 0° to θmax inclusive, `A` azimuths
//!   per row (φ_a = a·360°/A), the pole row repeated `A` times (the report's Figure 7);
//! - [`Sampling::List`]: an explicit list of directions, without ring structure.
//!
//! Index order is ring by ring (increasing θ), within a ring increasing φ.
//! Textual form (parsed by [`Sampling::parse`], written by `Display`, used by serde):
//! `ubo81`, `grid:PxA` (θmax = 80°), `grid:PxA@T`, `list:θ1,φ1;θ2,φ2;...` (degrees).

use std::f64::consts::TAU;
use std::fmt;
use std::str::FromStr;

/// A unit direction pointing away from the surface (z > 0), by its polar angle `theta`
/// from +z and azimuth `phi` from +x towards +y, both in radians.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Direction {
    /// Polar angle from +z, radians.
    pub theta: f64,
    /// Azimuth from +x towards +y, radians.
    pub phi: f64,
}

impl Direction {
    /// A direction from angles in degrees.
    pub fn from_degrees(theta_deg: f64, phi_deg: f64) -> Self {
        Self {
            theta: theta_deg.to_radians(),
            phi: phi_deg.to_radians(),
        }
    }

    /// The unit vector (x, y, z).
    pub fn to_vec(self) -> [f64; 3] {
        let (st, ct) = self.theta.sin_cos();
        let (sp, cp) = self.phi.sin_cos();
        [st * cp, st * sp, ct]
    }

    /// The direction of a (not necessarily unit) vector; `phi` in [0, 2 pi).
    pub fn from_vec(v: [f64; 3]) -> Self {
        let r = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        let theta = (v[2] / r).clamp(-1.0, 1.0).acos();
        let mut phi = v[1].atan2(v[0]);
        if phi < 0.0 {
            phi += std::f64::consts::TAU;
        }
        Self { theta, phi }
    }

    /// The angles `(theta, phi)` in degrees.
    pub fn to_degrees(self) -> (f64, f64) {
        (self.theta.to_degrees(), self.phi.to_degrees())
    }

    /// The dot product of the two unit vectors.
    pub fn dot(self, other: Direction) -> f64 {
        let a = self.to_vec();
        let b = other.to_vec();
        a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
    }

    /// The angle between the two directions, radians in [0, π].
    pub fn angle_to(self, other: Direction) -> f64 {
        // atan2 of |a×b| and a·b is accurate for small angles, unlike acos.
        let a = self.to_vec();
        let b = other.to_vec();
        let c = [
            a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0],
        ];
        let s = (c[0] * c[0] + c[1] * c[1] + c[2] * c[2]).sqrt();
        s.atan2(a[0] * b[0] + a[1] * b[1] + a[2] * b[2])
    }
}

/// One polar ring of a ring-structured sampling: `count` directions at polar angle `theta`
/// (radians), azimuths `φ_a = a·2π/count` for `a` in `0..count`, stored at direction indices
/// `first..first + count`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ring {
    /// Polar angle of the ring, radians.
    pub theta: f64,
    /// Index of the ring's first direction (φ = 0).
    pub first: usize,
    /// Number of directions in the ring.
    pub count: usize,
}

/// Polar angles (degrees) of the UBO2003 rings.
const UBO81_THETA_DEG: [f64; 6] = [0.0, 15.0, 30.0, 45.0, 60.0, 75.0];
/// Azimuth counts of the UBO2003 rings.
const UBO81_COUNTS: [usize; 6] = [1, 6, 12, 18, 20, 24];
/// Default θmax of `grid:PxA`, degrees.
pub const GRID_DEFAULT_THETA_MAX_DEG: f64 = 80.0;
/// Accepted range of `P` in `grid:PxA`.
pub const GRID_POLAR_RANGE: std::ops::RangeInclusive<usize> = 2..=1024;
/// Accepted range of `A` in `grid:PxA`.
pub const GRID_AZIMUTH_RANGE: std::ops::RangeInclusive<usize> = 1..=4096;
/// The accepted textual forms, quoted by every parse error.
pub const SAMPLING_FORMS: &str = "\"ubo81\", \"grid:PxA\" (θmax 80°), \"grid:PxA@T\" (T = θmax in degrees), \"list:θ1,φ1;θ2,φ2;...\" (degrees)";
/// Snapping tolerance (in units of a ring or azimuth spacing) under which an angle counts as
/// exactly on a sample, so sampled directions are reproduced with weight exactly 1.
const SNAP: f64 = 1e-9;

/// Error of [`Sampling::parse`] and of [`Sampling::grid`]/[`Sampling::list`]: names the input,
/// what is wrong, and the accepted forms.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SamplingError {
    /// The text matches none of the accepted forms.
    #[error("invalid sampling \"{input}\": {reason} (accepted forms: {SAMPLING_FORMS})")]
    Syntax {
        /// The text that was parsed.
        input: String,
        /// What is wrong with it.
        reason: String,
    },
    /// A number is outside its accepted range.
    #[error("invalid sampling \"{input}\": {what} = {value} is out of range (expected {expected})")]
    OutOfRange {
        /// The text that was parsed (or a description of the arguments).
        input: String,
        /// Which quantity is out of range.
        what: String,
        /// The value given.
        value: String,
        /// The accepted range.
        expected: String,
    },
}

/// An ordered set of directions on the upper hemisphere (see the module docs).
#[derive(Debug, Clone, PartialEq)]
pub enum Sampling {
    /// The 81 directions of the Bonn UBO2003 database.
    Ubo81,
    /// `polar` rows from θ = 0 to `theta_max_deg` inclusive, `azimuth` directions per row,
    /// the pole row repeated.
    Grid {
        /// Number of polar rows P (≥ 2).
        polar: usize,
        /// Number of azimuths per row A (≥ 1).
        azimuth: usize,
        /// Polar angle of the last row, degrees, in (0, 90).
        theta_max_deg: f64,
    },
    /// An explicit list of directions (no ring structure).
    List(Vec<Direction>),
}

/// Up to 4 `(direction index, weight)` pairs with weights ≥ 0 summing to 1, from
/// [`Sampling::interpolate`]. Zero weights are dropped and repeated indices merged, so a
/// sampled direction gives the single pair `(index, 1.0)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Interpolation {
    pairs: [(usize, f64); 4],
    len: usize,
}

impl Interpolation {
    /// Builds from raw pairs: drops zero weights, merges repeated indices, normalizes the sum
    /// to 1. At most 4 distinct indices with positive weight must be given.
    fn from_raw(raw: &[(usize, f64)]) -> Self {
        let mut out = Interpolation {
            pairs: [(0, 0.0); 4],
            len: 0,
        };
        for &(i, w) in raw {
            if w <= 0.0 {
                continue;
            }
            if let Some(p) = out.pairs[..out.len].iter_mut().find(|p| p.0 == i) {
                p.1 += w;
            } else if out.len < 4 {
                out.pairs[out.len] = (i, w);
                out.len += 1;
            }
        }
        let sum: f64 = out.pairs[..out.len].iter().map(|p| p.1).sum();
        if sum > 0.0 {
            for p in &mut out.pairs[..out.len] {
                p.1 /= sum;
            }
        }
        out
    }

    /// The `(direction index, weight)` pairs.
    pub fn pairs(&self) -> &[(usize, f64)] {
        &self.pairs[..self.len]
    }

    /// The weights as a dense vector of length `n` (the sampling's length).
    pub fn dense(&self, n: usize) -> Vec<f64> {
        let mut v = vec![0.0; n];
        for &(i, w) in self.pairs() {
            if i < n {
                v[i] += w;
            }
        }
        v
    }
}

/// Linear bracket of `x` within `[0, n)` cells of unit spacing with wrap-around: the two
/// neighbours `(k, k+1 mod n)` and the weight of the second. Snaps near-integers.
fn wrapped_bracket(t: f64, n: usize) -> (usize, usize, f64) {
    let mut t = t.rem_euclid(n as f64);
    let r = t.round();
    if (t - r).abs() < SNAP {
        t = r;
    }
    let k = t.floor();
    let w = t - k;
    let k = (k as usize) % n;
    (k, (k + 1) % n, w)
}

impl Sampling {
    /// `grid:PxA@T` with validated arguments.
    pub fn grid(
        polar: usize,
        azimuth: usize,
        theta_max_deg: f64,
    ) -> Result<Sampling, SamplingError> {
        let input = format!("grid:{polar}x{azimuth}@{theta_max_deg}");
        validate_grid(&input, polar, azimuth, theta_max_deg)?;
        Ok(Sampling::Grid {
            polar,
            azimuth,
            theta_max_deg,
        })
    }

    /// A list sampling from directions with validated angles (θ in [0°, 90°), finite φ,
    /// at least one direction).
    pub fn list(directions: Vec<Direction>) -> Result<Sampling, SamplingError> {
        let input = Sampling::List(directions.clone()).to_string();
        validate_list(&input, &directions)?;
        Ok(Sampling::List(directions))
    }

    /// Parses the textual form (see the module docs). Surrounding whitespace is ignored and
    /// the keywords are case-insensitive.
    pub fn parse(text: &str) -> Result<Sampling, SamplingError> {
        let s = text.trim();
        let lower = s.to_ascii_lowercase();
        let syntax = |reason: &str| SamplingError::Syntax {
            input: text.to_string(),
            reason: reason.to_string(),
        };
        // `s` (trimmed) as a number, or the syntax error `why`.
        fn number<T: FromStr>(
            s: &str,
            why: impl FnOnce() -> SamplingError,
        ) -> Result<T, SamplingError> {
            s.trim().parse().map_err(|_| why())
        }
        if lower == "ubo81" {
            return Ok(Sampling::Ubo81);
        }
        if let Some(rest) = lower.strip_prefix("grid:") {
            let (dims, theta_max_deg) = match rest.split_once('@') {
                Some((d, t)) => {
                    let t: f64 = number(t, || syntax(&format!("θmax \"{t}\" is not a number")))?;
                    (d, t)
                }
                None => (rest, GRID_DEFAULT_THETA_MAX_DEG),
            };
            let (p, a) = dims
                .split_once('x')
                .ok_or_else(|| syntax(&format!("\"{dims}\" is not of the form PxA")))?;
            let integer = |s: &str, what: &str| {
                number(s, || {
                    syntax(&format!("{what} \"{s}\" is not a non-negative integer"))
                })
            };
            let polar: usize = integer(p, "P")?;
            let azimuth: usize = integer(a, "A")?;
            validate_grid(text, polar, azimuth, theta_max_deg)?;
            return Ok(Sampling::Grid {
                polar,
                azimuth,
                theta_max_deg,
            });
        }
        if let Some(rest) = lower.strip_prefix("list:") {
            let mut dirs = Vec::new();
            for item in rest.split(';') {
                if item.trim().is_empty() {
                    continue;
                }
                let (t, p) = item.split_once(',').ok_or_else(|| {
                    syntax(&format!("list entry \"{item}\" is not of the form θ,φ"))
                })?;
                let angle = |s: &str, what: &str| {
                    number(s, || {
                        syntax(&format!("{what} \"{s}\" in \"{item}\" is not a number"))
                    })
                };
                let (t, p): (f64, f64) = (angle(t, "θ")?, angle(p, "φ")?);
                dirs.push(Direction::from_degrees(t, p));
            }
            validate_list(text, &dirs)?;
            return Ok(Sampling::List(dirs));
        }
        Err(syntax("unknown sampling kind"))
    }

    /// Checks the parameters of a sampling built directly from its variants (what
    /// [`Sampling::parse`], [`Sampling::grid`] and [`Sampling::list`] guarantee).
    pub fn validate(&self) -> Result<(), SamplingError> {
        match self {
            Sampling::Ubo81 => Ok(()),
            Sampling::Grid {
                polar,
                azimuth,
                theta_max_deg,
            } => validate_grid(&self.to_string(), *polar, *azimuth, *theta_max_deg),
            Sampling::List(d) => validate_list(&self.to_string(), d),
        }
    }

    /// Number of directions.
    pub fn len(&self) -> usize {
        match self {
            Sampling::Ubo81 => UBO81_COUNTS.iter().sum(),
            Sampling::Grid { polar, azimuth, .. } => polar * azimuth,
            Sampling::List(d) => d.len(),
        }
    }

    /// Whether the sampling holds no direction (only possible for an unvalidated empty list).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The rings of a ring-structured sampling (ubo81, grid), in index order; `None` for a list.
    pub fn rings(&self) -> Option<Vec<Ring>> {
        match self {
            Sampling::Ubo81 => {
                let mut first = 0;
                Some(
                    UBO81_THETA_DEG
                        .iter()
                        .zip(UBO81_COUNTS)
                        .map(|(&t, count)| {
                            let r = Ring {
                                theta: t.to_radians(),
                                first,
                                count,
                            };
                            first += count;
                            r
                        })
                        .collect(),
                )
            }
            Sampling::Grid {
                polar,
                azimuth,
                theta_max_deg,
            } => Some(
                (0..*polar)
                    .map(|r| Ring {
                        theta: grid_theta_deg(r, *polar, *theta_max_deg).to_radians(),
                        first: r * azimuth,
                        count: *azimuth,
                    })
                    .collect(),
            ),
            Sampling::List(_) => None,
        }
    }

    /// All directions in index order.
    pub fn directions(&self) -> Vec<Direction> {
        match self {
            Sampling::Ubo81 => UBO81_THETA_DEG
                .iter()
                .zip(UBO81_COUNTS)
                .flat_map(|(&t, n)| {
                    (0..n).map(move |a| Direction::from_degrees(t, a as f64 * 360.0 / n as f64))
                })
                .collect(),
            Sampling::Grid {
                polar,
                azimuth,
                theta_max_deg,
            } => {
                let (p, n, tm) = (*polar, *azimuth, *theta_max_deg);
                (0..p)
                    .flat_map(|r| {
                        (0..n).map(move |a| {
                            Direction::from_degrees(
                                grid_theta_deg(r, p, tm),
                                a as f64 * 360.0 / n as f64,
                            )
                        })
                    })
                    .collect()
            }
            Sampling::List(d) => d.clone(),
        }
    }

    /// Index of the sampled direction with the largest dot product with `d` (the first one on
    /// ties). Returns 0 for an empty list.
    pub fn nearest(&self, d: Direction) -> usize {
        let v = d.to_vec();
        let mut best = (0, f64::NEG_INFINITY);
        for (i, s) in self.directions().into_iter().enumerate() {
            let u = s.to_vec();
            let dot = u[0] * v[0] + u[1] * v[1] + u[2] * v[2];
            if dot > best.1 {
                best = (i, dot);
            }
        }
        best.0
    }

    /// The two rings bracketing polar angle `theta` (radians) with linear weights:
    /// `[(k, 1 − w), (k + 1, w)]` for `θ_k ≤ θ ≤ θ_{k+1}`. Outside the ring range the nearest
    /// ring gets weight 1 (the second entry then repeats it with weight 0). `None` for a list.
    pub fn ring_bracket(&self, theta: f64) -> Option<[(usize, f64); 2]> {
        let rings = self.rings()?;
        if rings.is_empty() {
            return None;
        }
        Some(ring_bracket_in(&rings, theta))
    }

    /// The two azimuth neighbours of `phi` (radians, any value; wraps at 2π) within ring `ring`,
    /// as `[(direction index, weight); 2]`, linear in φ. A single-direction ring takes all the
    /// weight. `None` for a list or a ring index out of range.
    pub fn azimuth_bracket(&self, ring: usize, phi: f64) -> Option<[(usize, f64); 2]> {
        let rings = self.rings()?;
        rings.get(ring).map(|r| azimuth_bracket_in(r, phi))
    }

    /// Interpolation weights of direction `d` over the sampled directions.
    ///
    /// Ring samplings: bilinear, linear in θ between the two bracketing rings (clamped to the
    /// last ring beyond it) and linear in φ between the two azimuth neighbours within each ring
    /// (wrapping at 2π). List: the 3 nearest directions by angle with weights ∝ 1/angle (a
    /// direction at angle 0 takes weight 1). Sampled directions are reproduced exactly.
    pub fn interpolate(&self, d: Direction) -> Interpolation {
        match self.rings() {
            Some(rings) if rings.is_empty() => Interpolation {
                pairs: [(0, 0.0); 4],
                len: 0,
            },
            Some(rings) => {
                let rb = ring_bracket_in(&rings, d.theta);
                let mut raw = [(0usize, 0.0f64); 4];
                for (k, &(ri, wr)) in rb.iter().enumerate() {
                    let ab = azimuth_bracket_in(&rings[ri], d.phi);
                    raw[2 * k] = (ab[0].0, wr * ab[0].1);
                    raw[2 * k + 1] = (ab[1].0, wr * ab[1].1);
                }
                Interpolation::from_raw(&raw)
            }
            None => {
                let dirs = self.directions();
                let mut by_angle: Vec<(usize, f64)> = dirs
                    .iter()
                    .enumerate()
                    .map(|(i, s)| (i, s.angle_to(d)))
                    .collect();
                by_angle.sort_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)));
                by_angle.truncate(3);
                match by_angle.first() {
                    None => Interpolation {
                        pairs: [(0, 0.0); 4],
                        len: 0,
                    },
                    Some(&(i, a)) if a < 1e-12 => Interpolation::from_raw(&[(i, 1.0)]),
                    Some(_) => {
                        let raw: Vec<(usize, f64)> =
                            by_angle.iter().map(|&(i, a)| (i, 1.0 / a)).collect();
                        Interpolation::from_raw(&raw)
                    }
                }
            }
        }
    }
}

/// θ of row `r` of a grid, degrees.
fn grid_theta_deg(r: usize, polar: usize, theta_max_deg: f64) -> f64 {
    if polar < 2 {
        return 0.0; // invalid grid (see `Sampling::validate`); keep the angles finite
    }
    r as f64 * theta_max_deg / (polar - 1) as f64
}

fn ring_bracket_in(rings: &[Ring], theta: f64) -> [(usize, f64); 2] {
    let last = rings.len() - 1;
    if theta.is_nan() || theta <= rings[0].theta {
        return [(0, 1.0), (0, 0.0)];
    }
    if theta >= rings[last].theta {
        return [(last, 1.0), (last, 0.0)];
    }
    // rings are sorted by increasing theta: find k with θ_k ≤ θ < θ_{k+1}.
    let k = rings.partition_point(|r| r.theta <= theta) - 1;
    let span = rings[k + 1].theta - rings[k].theta;
    let mut w = (theta - rings[k].theta) / span;
    if w < SNAP {
        w = 0.0;
    } else if w > 1.0 - SNAP {
        w = 1.0;
    }
    [(k, 1.0 - w), (k + 1, w)]
}

fn azimuth_bracket_in(ring: &Ring, phi: f64) -> [(usize, f64); 2] {
    if ring.count <= 1 || !phi.is_finite() {
        return [(ring.first, 1.0), (ring.first, 0.0)];
    }
    let n = ring.count;
    let (a0, a1, w) = wrapped_bracket(phi / TAU * n as f64, n);
    [(ring.first + a0, 1.0 - w), (ring.first + a1, w)]
}

fn validate_grid(
    input: &str,
    polar: usize,
    azimuth: usize,
    theta_max_deg: f64,
) -> Result<(), SamplingError> {
    let range = |what: &str, value: String, expected: String| SamplingError::OutOfRange {
        input: input.to_string(),
        what: what.to_string(),
        value,
        expected,
    };
    if !GRID_POLAR_RANGE.contains(&polar) {
        return Err(range(
            "P (polar rows)",
            polar.to_string(),
            format!("{}..={}", GRID_POLAR_RANGE.start(), GRID_POLAR_RANGE.end()),
        ));
    }
    if !GRID_AZIMUTH_RANGE.contains(&azimuth) {
        return Err(range(
            "A (azimuths)",
            azimuth.to_string(),
            format!(
                "{}..={}",
                GRID_AZIMUTH_RANGE.start(),
                GRID_AZIMUTH_RANGE.end()
            ),
        ));
    }
    if !(theta_max_deg > 0.0 && theta_max_deg < 90.0) {
        return Err(range(
            "θmax (degrees)",
            theta_max_deg.to_string(),
            "0 < θmax < 90".to_string(),
        ));
    }
    Ok(())
}

fn validate_list(input: &str, dirs: &[Direction]) -> Result<(), SamplingError> {
    if dirs.is_empty() {
        return Err(SamplingError::Syntax {
            input: input.to_string(),
            reason: "the list is empty".to_string(),
        });
    }
    for (i, d) in dirs.iter().enumerate() {
        let (t, p) = d.to_degrees();
        if !(0.0..90.0).contains(&t) {
            return Err(SamplingError::OutOfRange {
                input: input.to_string(),
                what: format!("θ of entry {i} (degrees)"),
                value: t.to_string(),
                expected: "0 <= θ < 90".to_string(),
            });
        }
        if !p.is_finite() {
            return Err(SamplingError::OutOfRange {
                input: input.to_string(),
                what: format!("φ of entry {i} (degrees)"),
                value: p.to_string(),
                expected: "a finite number".to_string(),
            });
        }
    }
    Ok(())
}

/// The shortest decimal text of an angle in degrees that parses back to the same radians,
/// searching the f64 neighbours (±16 ulps) of `rad.to_degrees()`; when none maps back exactly
/// (possible for radians that did not come from degrees), the shortest text of
/// `rad.to_degrees()` itself.
fn degrees_text(rad: f64) -> String {
    let deg = rad.to_degrees();
    if !deg.is_finite() {
        return format!("{deg}");
    }
    let mut best: Option<String> = None;
    let mut candidate = |d: f64| {
        if d.to_radians() == rad {
            let s = format!("{d}");
            if best.as_ref().is_none_or(|b| s.len() < b.len()) {
                best = Some(s);
            }
        }
    };
    candidate(deg);
    // f64 neighbours by bit stepping (deg is finite and, for z > 0 directions, small)
    let step = |x: f64, up: bool| -> f64 {
        if x == 0.0 {
            let tiny = f64::from_bits(1);
            return if up { tiny } else { -tiny };
        }
        let b = x.to_bits();
        if (x > 0.0) == up {
            f64::from_bits(b + 1)
        } else {
            f64::from_bits(b - 1)
        }
    };
    let (mut up, mut down) = (deg, deg);
    for _ in 0..16 {
        up = step(up, true);
        down = step(down, false);
        candidate(up);
        candidate(down);
    }
    best.unwrap_or_else(|| format!("{deg}"))
}

impl fmt::Display for Sampling {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Sampling::Ubo81 => write!(f, "ubo81"),
            Sampling::Grid {
                polar,
                azimuth,
                theta_max_deg,
            } => {
                if *theta_max_deg == GRID_DEFAULT_THETA_MAX_DEG {
                    write!(f, "grid:{polar}x{azimuth}")
                } else {
                    write!(f, "grid:{polar}x{azimuth}@{theta_max_deg}")
                }
            }
            Sampling::List(dirs) => {
                write!(f, "list:")?;
                for (i, d) in dirs.iter().enumerate() {
                    if i > 0 {
                        write!(f, ";")?;
                    }
                    write!(f, "{},{}", degrees_text(d.theta), degrees_text(d.phi))?;
                }
                Ok(())
            }
        }
    }
}

impl FromStr for Sampling {
    type Err = SamplingError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Sampling::parse(s)
    }
}

impl serde::Serialize for Sampling {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.collect_str(self)
    }
}

impl<'de> serde::Deserialize<'de> for Sampling {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        let s = String::deserialize(deserializer)?;
        Sampling::parse(&s).map_err(serde::de::Error::custom)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() <= tol
    }

    #[test]
    fn ubo81_rings_and_angles() {
        let s = Sampling::Ubo81;
        assert_eq!(s.len(), 81);
        let dirs = s.directions();
        assert_eq!(dirs.len(), 81);
        let rings = s.rings().unwrap();
        let counts: Vec<usize> = rings.iter().map(|r| r.count).collect();
        assert_eq!(counts, vec![1, 6, 12, 18, 20, 24]);
        let firsts: Vec<usize> = rings.iter().map(|r| r.first).collect();
        assert_eq!(firsts, vec![0, 1, 7, 19, 37, 57]);
        let check = |i: usize, t: f64, p: f64| {
            let (dt, dp) = dirs[i].to_degrees();
            assert!(
                close(dt, t, 1e-12) && close(dp, p, 1e-12),
                "index {i}: ({dt}, {dp}) != ({t}, {p})"
            );
        };
        check(0, 0.0, 0.0);
        check(1, 15.0, 0.0);
        check(2, 15.0, 60.0);
        check(7, 30.0, 0.0);
        check(8, 30.0, 30.0);
        check(19, 45.0, 0.0);
        check(20, 45.0, 20.0);
        check(37, 60.0, 0.0);
        check(56, 60.0, 342.0);
        check(57, 75.0, 0.0);
        check(80, 75.0, 345.0);
    }

    #[test]
    fn grid_sizes_and_pole_repetition() {
        let s = Sampling::parse("grid:8x32").unwrap();
        assert_eq!(
            s,
            Sampling::Grid {
                polar: 8,
                azimuth: 32,
                theta_max_deg: 80.0
            }
        );
        assert_eq!(s.len(), 256);
        let dirs = s.directions();
        assert_eq!(dirs.len(), 256);
        for (a, d) in dirs.iter().take(32).enumerate() {
            assert_eq!(d.theta, 0.0);
            assert!(close(d.phi.to_degrees(), a as f64 * 360.0 / 32.0, 1e-12));
        }
        // last row at θmax, row r at r·θmax/(P−1)
        let (t, p) = dirs[7 * 32 + 5].to_degrees();
        assert!(close(t, 80.0, 1e-12) && close(p, 5.0 * 11.25, 1e-12));
        let (t, _) = dirs[3 * 32].to_degrees();
        assert!(close(t, 3.0 * 80.0 / 7.0, 1e-12));
        let s = Sampling::parse("grid:16x16@85").unwrap();
        assert_eq!(s.len(), 256);
        assert!(close(s.directions()[255].theta.to_degrees(), 85.0, 1e-12));
        let rings = s.rings().unwrap();
        assert_eq!(rings.len(), 16);
        assert!(rings.iter().all(|r| r.count == 16));
        assert_eq!(rings[15].first, 240);
    }

    #[test]
    fn parse_display_round_trip() {
        for text in [
            "ubo81",
            "grid:16x16",
            "grid:8x32",
            "grid:16x16@85",
            "grid:2x1@0.5",
            "list:0,0;30,45;60,300",
        ] {
            let s: Sampling = text.parse().unwrap();
            assert_eq!(s.to_string(), text);
            assert_eq!(Sampling::parse(&s.to_string()).unwrap(), s);
        }
        // directions from degrees survive the text form exactly, and the text is short
        let s = Sampling::List(vec![
            Direction::from_degrees(12.345, 0.1),
            Direction::from_degrees(89.9, 359.99),
        ]);
        assert_eq!(s.to_string(), "list:12.345,0.1;89.9,359.99");
        assert_eq!(Sampling::parse(&s.to_string()).unwrap(), s);
        // arbitrary radians survive within an ulp, and the text is then a fixed point
        let s = Sampling::List(vec![
            Direction {
                theta: 0.123456789,
                phi: 5.4321,
            },
            Direction {
                theta: 1.0,
                phi: 0.1,
            },
        ]);
        let once = Sampling::parse(&s.to_string()).unwrap();
        let (Sampling::List(a), Sampling::List(b)) = (&s, &once) else {
            panic!("list expected")
        };
        for (x, y) in a.iter().zip(b) {
            assert!((x.theta - y.theta).abs() <= 1e-15 && (x.phi - y.phi).abs() <= 1e-15);
        }
        assert_eq!(Sampling::parse(&once.to_string()).unwrap(), once);
        // case and whitespace
        assert_eq!(Sampling::parse("  UBO81 ").unwrap(), Sampling::Ubo81);
        // serde as the string
        let json = serde_json::to_string(&Sampling::parse("grid:16x16@85").unwrap()).unwrap();
        assert_eq!(json, "\"grid:16x16@85\"");
        let back: Sampling = serde_json::from_str(&json).unwrap();
        assert_eq!(
            back,
            Sampling::Grid {
                polar: 16,
                azimuth: 16,
                theta_max_deg: 85.0
            }
        );
        assert!(serde_json::from_str::<Sampling>("\"grid:1x4\"").is_err());
    }

    #[test]
    fn parse_errors_name_input_and_forms() {
        let e = Sampling::parse("ubo80").unwrap_err();
        let msg = e.to_string();
        assert!(
            msg.contains("\"ubo80\"") && msg.contains("grid:PxA") && msg.contains("list:"),
            "{msg}"
        );
        let e = Sampling::parse("grid:1x16").unwrap_err();
        assert!(
            matches!(e, SamplingError::OutOfRange { ref value, .. } if value == "1"),
            "{e}"
        );
        assert!(e.to_string().contains("2..=1024"), "{e}");
        let e = Sampling::parse("grid:4x0").unwrap_err();
        assert!(e.to_string().contains("1..=4096"), "{e}");
        let e = Sampling::parse("grid:4x4@90").unwrap_err();
        assert!(e.to_string().contains("0 < θmax < 90"), "{e}");
        for bad in ["grid:4by4", "grid:4x4@abc", "list:", "list:30"] {
            assert!(
                matches!(Sampling::parse(bad), Err(SamplingError::Syntax { .. })),
                "{bad}"
            );
        }
        assert!(matches!(
            Sampling::parse("list:95,0"),
            Err(SamplingError::OutOfRange { .. })
        ));
        assert!(Sampling::grid(16, 16, 80.0).is_ok());
        assert!(Sampling::grid(16, 16, f64::NAN).is_err());
        assert!(Sampling::list(vec![]).is_err());
        // variants built by hand are checked by validate() and never panic
        let bad = Sampling::Grid {
            polar: 0,
            azimuth: 4,
            theta_max_deg: 80.0,
        };
        assert!(bad.validate().is_err());
        assert!(
            bad.interpolate(Direction::from_degrees(10.0, 0.0))
                .pairs()
                .is_empty()
        );
        assert!(bad.ring_bracket(0.1).is_none());
        let one = Sampling::Grid {
            polar: 1,
            azimuth: 4,
            theta_max_deg: 80.0,
        };
        assert!(one.directions().iter().all(|d| d.theta == 0.0));
        assert!(Sampling::Ubo81.validate().is_ok());
        assert!(
            Sampling::List(vec![Direction::from_degrees(91.0, 0.0)])
                .validate()
                .is_err()
        );
    }

    #[test]
    fn nearest_finds_the_sample() {
        for s in [Sampling::Ubo81, Sampling::parse("grid:6x12").unwrap()] {
            for (i, d) in s.directions().iter().enumerate() {
                let j = s.nearest(*d);
                // grid pole copies are the same direction: the first copy wins
                assert!(s.directions()[j].angle_to(*d) < 1e-12, "{s} {i} -> {j}");
                if d.theta > 0.0 {
                    assert_eq!(j, i);
                }
            }
        }
        assert_eq!(
            Sampling::Ubo81.nearest(Direction::from_degrees(31.0, 2.0)),
            7
        );
    }

    #[test]
    fn interpolation_exact_at_samples() {
        let samplings = [
            Sampling::Ubo81,
            Sampling::parse("grid:8x32").unwrap(),
            Sampling::parse("grid:16x16@85").unwrap(),
            Sampling::parse("list:0,0;30,0;30,120;30,240;60,60").unwrap(),
        ];
        for s in &samplings {
            for (i, d) in s.directions().iter().enumerate() {
                let w = s.interpolate(*d);
                assert_eq!(w.pairs(), &[(i, 1.0)], "{s} index {i}");
            }
        }
    }

    #[test]
    fn interpolation_weights_sum_to_one_and_bilinear() {
        let s = Sampling::Ubo81;
        let mut seed = 12345u64;
        let mut rnd = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        for _ in 0..500 {
            let d = Direction {
                theta: rnd() * 1.5,
                phi: rnd() * 20.0 - 10.0,
            };
            for samp in [
                &s,
                &Sampling::parse("grid:5x7").unwrap(),
                &Sampling::parse("list:0,0;20,0;20,90;40,45").unwrap(),
            ] {
                let w = samp.interpolate(d);
                assert!(!w.pairs().is_empty() && w.pairs().len() <= 4);
                let sum: f64 = w.pairs().iter().map(|p| p.1).sum();
                assert!(close(sum, 1.0, 1e-12), "sum {sum}");
                assert!(w.pairs().iter().all(|p| p.1 >= 0.0 && p.0 < samp.len()));
            }
        }
        // (22.5°, 15°) on ubo81: halfway between rings 15° and 30°; on ring 1 (60° spacing)
        // φ = 15° is a quarter of the way from 0° to 60°, on ring 2 (30° spacing) halfway.
        let w = s.interpolate(Direction::from_degrees(22.5, 15.0));
        let dense = w.dense(81);
        assert!(close(dense[1], 0.5 * 0.75, 1e-12) && close(dense[2], 0.5 * 0.25, 1e-12));
        assert!(close(dense[7], 0.25, 1e-12) && close(dense[8], 0.25, 1e-12));
        // pole ring of ubo81 takes its ring's whole weight
        let w = s.interpolate(Direction::from_degrees(5.0, 100.0)).dense(81);
        assert!(close(w[0], 2.0 / 3.0, 1e-12));
        // beyond the last ring: clamp to it
        let w = s.interpolate(Direction::from_degrees(85.0, 7.5)).dense(81);
        assert!(close(w[57], 0.5, 1e-12) && close(w[58], 0.5, 1e-12));
        // wrap at 2π: φ = 350° on ring 45° (20° spacing) lies between 340° (index 36) and 0° (19)
        let w = s
            .interpolate(Direction::from_degrees(45.0, 350.0))
            .dense(81);
        assert!(close(w[36], 0.5, 1e-12) && close(w[19], 0.5, 1e-12));
    }

    #[test]
    fn brackets_are_public_and_consistent() {
        let s = Sampling::parse("grid:5x8@80").unwrap();
        let rb = s.ring_bracket(30f64.to_radians()).unwrap();
        // rings at 0, 20, 40, 60, 80
        assert_eq!(rb[0].0, 1);
        assert_eq!(rb[1].0, 2);
        assert!(close(rb[0].1, 0.5, 1e-12) && close(rb[1].1, 0.5, 1e-12));
        let ab = s.azimuth_bracket(2, 100f64.to_radians()).unwrap();
        // 45° spacing: between 90° (a=2) and 135° (a=3)
        assert_eq!((ab[0].0, ab[1].0), (2 * 8 + 2, 2 * 8 + 3));
        assert!(close(ab[1].1, 10.0 / 45.0, 1e-12));
        assert!(s.azimuth_bracket(5, 0.0).is_none());
        assert!(
            Sampling::parse("list:0,0")
                .unwrap()
                .ring_bracket(0.1)
                .is_none()
        );
        let ab = Sampling::Ubo81.azimuth_bracket(0, 2.0).unwrap();
        assert_eq!(ab[0], (0, 1.0));
    }

    #[test]
    fn interpolation_is_continuous() {
        for s in [Sampling::Ubo81, Sampling::parse("grid:8x32").unwrap()] {
            let n = s.len();
            let eps = 1e-7;
            for t in [3.0f64, 14.9, 15.0, 37.0, 74.9, 75.0, 79.0] {
                for p in [0.0f64, 1.0, 59.9, 60.0, 123.0, 359.9999] {
                    let d = Direction::from_degrees(t, p);
                    let a = s.interpolate(d).dense(n);
                    for (dt, dp) in [(eps, 0.0), (-eps, 0.0), (0.0, eps), (0.0, -eps)] {
                        let b = s
                            .interpolate(Direction {
                                theta: d.theta + dt,
                                phi: d.phi + dp,
                            })
                            .dense(n);
                        let l1: f64 = a.iter().zip(&b).map(|(x, y)| (x - y).abs()).sum();
                        assert!(l1 < 1e-4, "{s} at ({t}, {p}) step ({dt}, {dp}): L1 {l1}");
                    }
                }
            }
        }
    }

    #[test]
    fn list_interpolation_inverse_angle() {
        let s = Sampling::parse("list:0,0;30,0;30,180;60,90").unwrap();
        let d = Direction::from_degrees(10.0, 0.0);
        let w = s.interpolate(d);
        assert_eq!(w.pairs().len(), 3);
        let dense = w.dense(4);
        // angles 10°, 20°, 40° → weights ∝ 1/10, 1/20, 1/40
        let z = 1.0 / 10.0 + 1.0 / 20.0 + 1.0 / 40.0;
        assert!(close(dense[0], 0.1 / z, 1e-9), "{dense:?}");
        assert!(close(dense[1], 0.05 / z, 1e-9), "{dense:?}");
        assert!(close(dense[2], 0.025 / z, 1e-9), "{dense:?}");
        assert_eq!(dense[3], 0.0);
    }

    #[test]
    fn direction_vec_round_trip() {
        let d = Direction::from_degrees(37.0, 250.0);
        let e = Direction::from_vec(d.to_vec());
        assert!(close(e.theta, d.theta, 1e-12) && close(e.phi, d.phi, 1e-12));
        assert!(close(
            d.angle_to(Direction::from_degrees(37.0, 250.0)),
            0.0,
            1e-12
        ));
        assert!(close(
            Direction::from_degrees(0.0, 0.0).angle_to(d),
            37f64.to_radians(),
            1e-12
        ));
    }
}
