//! The Pulli model: a knitted height field, columns of V-shaped stitches along y.
//!
//! The tile holds 6 wales (columns, along x) by 8 courses (rows, along y) of stitches. Each
//! stitch is a V of two yarn legs, rounded tubes of half width 0.22 of the wale width that
//! run from the stitch's bottom centre, 0.2 of a course below the cell, up to its top
//! corners, 0.2 above, so consecutive rows interlock. Along a leg the yarn height is
//! a (0.55 + 0.45 sin(pi t)) (lower where it passes under the neighbouring loops) with
//! a = 0.09 (+-10 % per stitch) across a cos(pi q / 2) cross-section; the surface is the
//! highest leg above a back fabric at z = 0.012, plus 0.004 of periodic fibre noise, so
//! H is about 0.11. The V columns are the strong directional feature.

use crate::material::{Albedo, Brdf, Material, Rgb};
use crate::noise::{fbm3, hash_unit, value_noise3};
use crate::sheet::Sheet;
use std::f64::consts::PI;

/// Parameters of the knit pattern (all lengths in tile units).
#[derive(Debug, Clone, PartialEq)]
pub struct KnitPattern {
    /// Stitch columns per tile (along x).
    pub wales: u32,
    /// Stitch rows per tile (along y).
    pub courses: u32,
    /// Yarn half width as a fraction of the wale width.
    pub half_width: f64,
    /// Yarn height amplitude.
    pub amplitude: f64,
    /// Height of the back fabric between yarns.
    pub base: f64,
    /// Amplitude of the fibre noise.
    pub fuzz: f64,
    /// Seed of the per-stitch variations.
    pub seed: u64,
}

/// What lies at a point of the knit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KnitSample {
    /// Surface height.
    pub height: f64,
    /// The stitch (column, row, wrapped into the tile) whose leg is on top, or `None` on the
    /// back fabric.
    pub stitch: Option<(u32, u32)>,
    /// Position along that leg, in [0, 1].
    pub along: f64,
}

impl KnitPattern {
    /// The pattern of the Pulli model for a seed.
    pub fn new(seed: u64) -> Self {
        KnitPattern {
            wales: 6,
            courses: 8,
            half_width: 0.22,
            amplitude: 0.09,
            base: 0.012,
            fuzz: 0.004,
            seed,
        }
    }

    /// Height and stitch at (x, y); periodic with period 1.
    pub fn sample(&self, x: f64, y: f64) -> KnitSample {
        let (w, c) = (self.wales.max(1) as i64, self.courses.max(1) as i64);
        let (sx, sy) = (1.0 / w as f64, 1.0 / c as f64);
        let (ci, cj) = ((x * w as f64).floor() as i64, (y * c as f64).floor() as i64);
        let half = self.half_width * sx;
        let mut best = (0.0, None, 0.0);
        for dj in -1..=1 {
            for di in -1..=1 {
                let (i, j) = (ci + di, cj + dj);
                let (wi, wj) = (i.rem_euclid(w), j.rem_euclid(c));
                let amp = self.amplitude * (0.9 + 0.2 * hash_unit(wi, wj, 1, self.seed));
                let shift = 0.06 * sx * (hash_unit(wi, wj, 2, self.seed) - 0.5);
                let bottom = [(i as f64 + 0.5) * sx + shift, (j as f64 - 0.2) * sy];
                for top_x in [0.05, 0.95] {
                    let top = [(i as f64 + top_x) * sx + shift, (j as f64 + 1.2) * sy];
                    let (d, t) = distance_to_segment([x, y], bottom, top);
                    if d < half {
                        let h = amp * (0.55 + 0.45 * (PI * t).sin()) * (0.5 * PI * d / half).cos();
                        if h > best.0 {
                            best = (h, Some((wi as u32, wj as u32)), t);
                        }
                    }
                }
            }
        }
        let fuzz = self.fuzz * (fbm3([x, y, 0.0], 24, 2, self.seed ^ 0xF0F) - 0.5);
        KnitSample {
            height: self.base + best.0 + fuzz,
            stitch: best.1,
            along: best.2,
        }
    }
}

/// Distance from `p` to segment a-b and the parameter of the closest point.
fn distance_to_segment(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> (f64, f64) {
    let d = [b[0] - a[0], b[1] - a[1]];
    let t = (((p[0] - a[0]) * d[0] + (p[1] - a[1]) * d[1]) / (d[0] * d[0] + d[1] * d[1]))
        .clamp(0.0, 1.0);
    let q = [a[0] + t * d[0] - p[0], a[1] + t * d[1] - p[1]];
    (q[0].hypot(q[1]), t)
}

/// The Pulli height field.
pub(crate) struct PulliSheet {
    pub(crate) pattern: KnitPattern,
}

impl Sheet for PulliSheet {
    fn point(&self, u: f64, v: f64) -> [f64; 3] {
        [u, v, self.pattern.sample(u, v).height]
    }
}

/// Yarn albedo: one colour per stitch (brightness and hue varied), fibre streaks, darker
/// back fabric.
#[derive(Debug, Clone, PartialEq)]
pub struct KnitAlbedo {
    /// The knit pattern (finds the stitch at a point).
    pub pattern: KnitPattern,
    /// Mean yarn colour (linear RGB).
    pub yarn: Rgb,
    /// Relative per-stitch brightness variation.
    pub variation: f32,
    /// Colour of the back fabric.
    pub back: Rgb,
}

impl KnitAlbedo {
    /// The albedo at `p`.
    pub fn at(&self, p: [f64; 3]) -> Rgb {
        let s = self.pattern.sample(p[0], p[1]);
        let Some((i, j)) = s.stitch else {
            return self.back;
        };
        let seed = self.pattern.seed ^ 0xC01;
        let b = 1.0 + self.variation * (2.0 * hash_unit(i as i64, j as i64, 3, seed) - 1.0) as f32;
        let hue = 0.08 * (2.0 * hash_unit(i as i64, j as i64, 4, seed) - 1.0) as f32;
        let fibre = (0.9 + 0.2 * value_noise3([p[0], p[1], s.along * 4.0], 40, seed)) as f32;
        let f = b * fibre;
        [
            self.yarn[0] * f * (1.0 + hue),
            self.yarn[1] * f,
            self.yarn[2] * f * (1.0 - hue),
        ]
    }
}

/// Lambertian wool, red with 15 % per-stitch variation.
pub(crate) fn material(pattern: &KnitPattern) -> Material {
    Material {
        albedo: Albedo::Knit(KnitAlbedo {
            pattern: pattern.clone(),
            yarn: [0.55, 0.10, 0.09],
            variation: 0.15,
            back: [0.12, 0.03, 0.03],
        }),
        brdf: Brdf::Lambert,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn knit_is_periodic_and_bounded() {
        let k = KnitPattern::new(5);
        for n in 0..50 {
            let (x, y) = (0.0137 * n as f64, 0.0291 * n as f64);
            let a = k.sample(x, y);
            let b = k.sample(x + 1.0, y - 1.0);
            assert!((a.height - b.height).abs() < 1e-12);
            assert_eq!(a.stitch, b.stitch);
            assert!(
                a.height >= k.base - k.fuzz && a.height <= k.base + 1.1 * k.amplitude + k.fuzz,
                "{}",
                a.height
            );
        }
    }
}
