//! The Button model: one raised button per tile whose rim overhangs its stem (not a height
//! field).
//!
//! The button is a surface of revolution about a vertical axis at the tile centre (jittered by
//! up to 0.01). Its profile curve (radius rho, height z) runs from the base at rho = 0.46 inward
//! along z = 0, up a concave fillet (radius 0.025) into the stem (rho ~ 0.16), up the stem,
//! through a concave fillet (0.025) out along the flat underside of the rim (z ~ 0.11), around
//! the rim edge (a half circle of radius ~0.045, outermost rho ~ 0.35), and back inward over the
//! flat cap (z ~ 0.20) to the axis. Under the rim (0.19 < rho < 0.35) a vertical line crosses
//! the base, the rim underside and the cap. The parameter disk of radius 0.46 is mapped to the
//! profile by arc length; outside it the sheet is the flat base z = 0. The seed jitters each
//! dimension by a few percent.

use super::{ModelParams, STREAM_BUTTON, noise_material};
use crate::material::{Brdf, Material};
use crate::noise::Rng;
use crate::profile::Profile;
use crate::sheet::Sheet;
use std::f64::consts::PI;

/// The button's sheet.
pub(crate) struct ButtonSheet {
    center: [f64; 2],
    outer: f64,
    profile: Profile,
}

impl ButtonSheet {
    pub(crate) fn new(params: &ModelParams) -> Self {
        let mut rng = Rng::new(params.seed, STREAM_BUTTON);
        let mut jitter = |x: f64, rel: f64| x * (1.0 + rel * rng.signed());
        let outer = 0.46;
        let stem = jitter(0.16, 0.04);
        let base_fillet = 0.025;
        let stem_height = jitter(0.06, 0.06);
        let under_fillet = 0.025;
        let rim_width = jitter(0.12, 0.05);
        let rim_radius = jitter(0.045, 0.05);
        let center = [0.5 + 0.01 * rng.signed(), 0.5 + 0.01 * rng.signed()];
        let mut profile = Profile::new([outer, 0.0], PI);
        profile
            .line(outer - stem - base_fillet)
            .arc(base_fillet, -0.5 * PI)
            .line(stem_height)
            .arc(under_fillet, -0.5 * PI)
            .line(rim_width)
            .arc(rim_radius, PI);
        let cap = profile.end()[0];
        profile.line(cap);
        ButtonSheet {
            center,
            outer,
            profile,
        }
    }
}

impl Sheet for ButtonSheet {
    fn point(&self, u: f64, v: f64) -> [f64; 3] {
        let d = [u - self.center[0], v - self.center[1]];
        let r = d[0].hypot(d[1]);
        if r >= self.outer {
            return [u, v, 0.0];
        }
        let s = self.profile.length() * (1.0 - r / self.outer);
        let [rho, z] = self.profile.point(s);
        let dir = if r > 0.0 {
            [d[0] / r, d[1] / r]
        } else {
            [1.0, 0.0]
        };
        [
            self.center[0] + rho * dir[0],
            self.center[1] + rho * dir[1],
            z,
        ]
    }
}

/// Quasi-uniform Phong plastic: a blue albedo with 4 % noise, white highlight.
pub(crate) fn material(params: &ModelParams) -> Material {
    let brdf = Brdf::Phong {
        ks: [0.25, 0.25, 0.25],
        exponent: 40.0,
    };
    let seed = params.seed ^ STREAM_BUTTON;
    noise_material([0.18, 0.30, 0.55], 0.04, 16, seed, brdf)
}
