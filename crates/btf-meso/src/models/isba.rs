//! The Isba model: three stacked logs per tile, along x, each standing on the base through a
//! narrow neck (not a height field).
//!
//! The sheet is an extrusion along x of a profile curve in the (y, z) plane, P(u, v) =
//! (u, Y(v), Z(v)) with v the arc length fraction of the profile at x = u. The profile runs
//! along the base z = 0 and, for each log k, turns up a concave fillet (radius 0.15 R), rises a
//! short vertical neck (0.12 R), bends through a concave 60 deg arc (radius 0.3 R) and goes
//! round 300 deg of the log's circle of radius R before coming back down symmetrically. The neck
//! (0.7 R wide) is narrower than the log (2 R), so the log's lower flanks overhang the base:
//! a vertical line there crosses the base, the log's underside and its top. The log axis is at
//! z = 1.396 R and the top at 2.396 R.
//!
//! Log k is centred at y = (k + 0.5) / 3 (jittered by up to 0.01) with radius
//! R_k = 0.115 (1 +- 8 %) chosen by the seed, and varies along x as
//! R_k (1 + 0.03 sin(2 pi x + phi_k)) (periodic), so H is about 0.25 to 0.31.

use super::{ModelParams, STREAM_ISBA};
use crate::material::{Albedo, Brdf, Material, Rgb};
use crate::noise::{Rng, fbm3, value_noise3};
use crate::profile::Profile;
use crate::sheet::Sheet;
use std::cell::RefCell;
use std::collections::HashMap;
use std::f64::consts::{FRAC_PI_2, PI, TAU};
use std::rc::Rc;

/// Base fillet radius, relative to R.
const FILLET: f64 = 0.15;
/// Vertical neck length, relative to R.
const NECK: f64 = 0.12;
/// Radius of the concave bend between neck and log, relative to R.
const BEND: f64 = 0.3;
/// Angle of the bend (radians); the log arc is 180 deg + 2 BEND_ANGLE.
const BEND_ANGLE: f64 = PI / 3.0;

/// One log of the Isba tile.
#[derive(Debug, Clone, PartialEq)]
pub struct Log {
    /// y of the log's axis.
    pub y_center: f64,
    /// Mean radius R.
    pub radius: f64,
    /// Relative amplitude of the radius variation along x.
    pub wobble: f64,
    /// Phase of the radius variation (radians).
    pub phase: f64,
}

impl Log {
    /// The radius at `x` (periodic with period 1).
    pub fn radius_at(&self, x: f64) -> f64 {
        self.radius * (1.0 + self.wobble * (TAU * x + self.phase).sin())
    }

    /// Height of the axis above the base for radius `r`.
    pub fn axis_height(r: f64) -> f64 {
        r * (FILLET + NECK + BEND * BEND_ANGLE.sin() + BEND_ANGLE.sin())
    }

    /// Half width of the log's footprint on the base (fillet to fillet) for radius `r`.
    fn half_footprint(r: f64) -> f64 {
        // The neck sits at distance R cos(BEND_ANGLE) - BEND R (1 - cos(BEND_ANGLE)) from
        // the axis; the fillet adds its radius.
        r * (BEND_ANGLE.cos() - BEND * (1.0 - BEND_ANGLE.cos()) + FILLET)
    }
}

/// The logs of an Isba tile, in increasing y.
#[derive(Debug, Clone, PartialEq)]
pub struct IsbaLayout {
    /// The logs.
    pub logs: Vec<Log>,
}

impl IsbaLayout {
    /// The layout for a seed.
    pub fn new(seed: u64) -> Self {
        let mut rng = Rng::new(seed, STREAM_ISBA);
        let logs = (0..3)
            .map(|k| Log {
                y_center: (k as f64 + 0.5) / 3.0 + 0.01 * rng.signed(),
                radius: 0.115 * (1.0 + 0.08 * rng.signed()),
                wobble: 0.03,
                phase: TAU * rng.unit(),
            })
            .collect();
        IsbaLayout { logs }
    }

    /// The (y, z) profile at `x`, from (0, 0) to (1, 0), starting and ending along +y.
    pub(crate) fn profile(&self, x: f64) -> Profile {
        let mut p = Profile::new([0.0, 0.0], 0.0);
        for log in &self.logs {
            let r = log.radius_at(x);
            let start = log.y_center - Log::half_footprint(r);
            let here = p.end()[0];
            p.line(start - here)
                .arc(FILLET * r, FRAC_PI_2)
                .line(NECK * r)
                .arc(BEND * r, BEND_ANGLE)
                .arc(r, -(PI + 2.0 * BEND_ANGLE))
                .arc(BEND * r, BEND_ANGLE)
                .line(NECK * r)
                .arc(FILLET * r, FRAC_PI_2);
        }
        let here = p.end()[0];
        p.line(1.0 - here);
        p
    }

    /// The log nearest to `y` (periodically), its signed y offset and its axis (y, z, R) at x.
    fn nearest(&self, x: f64, y: f64) -> Option<(usize, f64, f64, f64)> {
        self.logs
            .iter()
            .enumerate()
            .map(|(k, log)| {
                let dy = (y - log.y_center) - (y - log.y_center).round();
                let r = log.radius_at(x);
                (k, dy, Log::axis_height(r), r)
            })
            .min_by(|a, b| a.1.abs().total_cmp(&b.1.abs()))
    }
}

/// The Isba sheet, with the profiles of the columns already evaluated (the grid asks for
/// the same few values of u many times).
pub(crate) struct IsbaSheet {
    layout: IsbaLayout,
    profiles: RefCell<HashMap<u64, Rc<Profile>>>,
}

impl IsbaSheet {
    pub(crate) fn new(layout: IsbaLayout) -> Self {
        IsbaSheet {
            layout,
            profiles: RefCell::new(HashMap::new()),
        }
    }
}

impl Sheet for IsbaSheet {
    fn point(&self, u: f64, v: f64) -> [f64; 3] {
        let profile = self
            .profiles
            .borrow_mut()
            .entry(u.to_bits())
            .or_insert_with(|| Rc::new(self.layout.profile(u)))
            .clone();
        let [y, z] = profile.point(v * profile.length());
        [u, y, z.max(0.0)]
    }
}

/// Wood albedo of the Isba logs: per-log tint, grain streaks along the log, darker gaps.
#[derive(Debug, Clone, PartialEq)]
pub struct WoodAlbedo {
    /// The log layout (to find the log and the angle around its axis).
    pub layout: IsbaLayout,
    /// Tint of each log (linear RGB).
    pub tints: Vec<Rgb>,
    /// Colour of the base and the necks between logs.
    pub gap: Rgb,
    /// Noise seed.
    pub seed: u64,
}

impl WoodAlbedo {
    /// The albedo at `p`.
    pub fn at(&self, p: [f64; 3]) -> Rgb {
        let Some((k, dy, zc, r)) = self.layout.nearest(p[0], p[1]) else {
            return self.gap;
        };
        let dz = p[2] - zc;
        let dist = dy.hypot(dz);
        if dist < 1.06 * r && !self.tints.is_empty() {
            // Angle around the axis from the top (seam at the bottom, hidden by the neck).
            let alpha = dy.atan2(dz) / TAU + 0.5;
            let warp = fbm3([p[0], 0.0, alpha * 2.0 + k as f64 * 7.0], 2, 2, self.seed);
            let streaks = (TAU * (9.0 * alpha + 1.5 * warp)).sin();
            let fine = value_noise3(
                [p[0], 0.0, alpha * 24.0 + k as f64 * 31.0],
                6,
                self.seed ^ 0x77,
            );
            let f = (0.80 + 0.10 * streaks + 0.20 * (fine - 0.5)) as f32;
            let t = self.tints[k % self.tints.len()];
            [t[0] * f, t[1] * f, t[2] * f]
        } else {
            let f = (0.85 + 0.3 * (fbm3(p, 8, 2, self.seed ^ 0x99) - 0.5)) as f32;
            [self.gap[0] * f, self.gap[1] * f, self.gap[2] * f]
        }
    }
}

/// Lambertian wood with a per-log tint drawn from the seed.
pub(crate) fn material(params: &ModelParams, layout: &IsbaLayout) -> Material {
    let mut rng = Rng::new(params.seed, STREAM_ISBA ^ 0xC0105);
    let tints = layout
        .logs
        .iter()
        .map(|_| {
            let b = 1.0 + 0.15 * rng.signed();
            let warm = 0.06 * rng.signed();
            [
                (0.58 * b * (1.0 + warm)) as f32,
                (0.40 * b) as f32,
                (0.22 * b * (1.0 - warm)) as f32,
            ]
        })
        .collect();
    Material {
        albedo: Albedo::Wood(WoodAlbedo {
            layout: layout.clone(),
            tints,
            gap: [0.20, 0.17, 0.13],
            seed: params.seed ^ STREAM_ISBA,
        }),
        brdf: Brdf::Lambert,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn profile_closes_on_the_far_side_and_reaches_the_log_top() {
        let layout = IsbaLayout::new(3);
        for x in [0.0, 0.3, 0.77] {
            let p = layout.profile(x);
            let e = p.end();
            assert!(
                (e[0] - 1.0).abs() < 1e-12 && e[1].abs() < 1e-12,
                "end {e:?}"
            );
            let top = (0..4000)
                .map(|k| p.point(p.length() * k as f64 / 4000.0)[1])
                .fold(0.0, f64::max);
            let expected = layout
                .logs
                .iter()
                .map(|l| Log::axis_height(l.radius_at(x)) + l.radius_at(x))
                .fold(0.0, f64::max);
            assert!((top - expected).abs() < 1e-4, "top {top} vs {expected}");
        }
    }
}
