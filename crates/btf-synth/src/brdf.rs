//! BRDF evaluation: the value `pi * f_r(v, l) * max(0, n.l)` (DESIGN §3 "Values") of the
//! Lambert, normalized Phong and multi-lobe Lafortune models with a per-texel albedo.
//!
//! All models are isotropic, so they need only the shading normal (no tangent frame).
//! Lambert and normalized Phong are btf-core's [`btf_core::brdf`] (the one home of the
//! formula, shared with the normal + diffuse codec and the GPU decoder); Lafortune lives here.
//! Grazing guard: cosines are clamped to [0, 1], exponents must lie in [0, MAX_EXPONENT] and
//! each specular lobe is clamped to MAX_LOBE, so every value is finite even at theta = 89.9°.

use btf_core::Rgb;
use btf_core::brdf as core;
use btf_meso::Brdf;
use glam::DVec3;

use crate::error::{Result, SynthError};

pub use btf_core::brdf::{MAX_EXPONENT, MAX_LOBE};

/// Checks the parameters of a BRDF: finite colours and coefficients, exponents in [0, MAX_EXPONENT].
pub fn validate(brdf: &Brdf) -> Result<()> {
    let finite = |c: &Rgb| c.iter().all(|x| x.is_finite());
    let bad = |name: &'static str, value: String, expected: &'static str| {
        Err(SynthError::Parameter {
            name,
            value,
            expected,
        })
    };
    match brdf {
        Brdf::Lambert => Ok(()),
        Brdf::Phong { ks, exponent } => {
            if !finite(ks) {
                return bad("phong ks", format!("{ks:?}"), "finite numbers");
            }
            if !(0.0..=MAX_EXPONENT).contains(exponent) {
                return bad("phong exponent", exponent.to_string(), "0..=10000");
            }
            Ok(())
        }
        Brdf::Lafortune { lobes } => {
            for lobe in lobes {
                if !finite(&lobe.rho) || !lobe.cxy.is_finite() || !lobe.cz.is_finite() {
                    return bad("lafortune lobe", format!("{lobe:?}"), "finite rho, cxy, cz");
                }
                if !(0.0..=MAX_EXPONENT).contains(&lobe.n) {
                    return bad("lafortune exponent", lobe.n.to_string(), "0..=10000");
                }
            }
            Ok(())
        }
    }
}

/// `pi * f_r(v, l) * max(0, n.l)` for unit vectors `n` (shading normal), `v` (towards the
/// viewer) and `l` (towards the light). Returns 0 when `n.l <= 0`. Does not test `n.v`
/// (visibility is the caller's business).
pub fn value(brdf: &Brdf, albedo: Rgb, n: DVec3, v: DVec3, l: DVec3) -> Rgb {
    Shader::exact(brdf).value(albedo, n.dot(l), n.dot(v), l.dot(v))
}

/// `pi * f_r(v, l)` (no cosine), in f64, for unit vectors.
pub fn pi_f(brdf: &Brdf, albedo: Rgb, n: DVec3, v: DVec3, l: DVec3) -> [f64; 3] {
    pi_f_dots(brdf, albedo, n.dot(l), n.dot(v), l.dot(v))
}

/// `pi * f_r(v, l)` from the three dot products `n.l`, `n.v`, `l.v` (all isotropic models
/// depend on nothing else), so a caller can compute `l.v` once per (view, light) and `n.v`
/// once per (view, point).
#[inline]
pub fn pi_f_dots(brdf: &Brdf, albedo: Rgb, nl: f64, nv: f64, lv: f64) -> [f64; 3] {
    Shader::exact(brdf).pi_f(albedo, nl, nv, lv)
}

/// Phong lobe values below this are dropped by [`Shader::new`] (far below the f32 resolution
/// of the albedo term they are added to): `pow` is skipped where `(e + 2)/2 · rv^e < 1e-9`.
pub const LOBE_CUTOFF: f64 = 1e-9;

/// A BRDF prepared for many evaluations: the Phong `r.v` below which the lobe is under
/// [`LOBE_CUTOFF`] is computed once, so most evaluations far from the highlight skip `pow`.
#[derive(Debug, Clone, Copy)]
pub struct Shader<'a> {
    brdf: &'a Brdf,
    /// Phong: lobe taken as 0 for `r.v <= rv_min` (0 = exact).
    rv_min: f64,
    /// Phong: the exponent when it is a whole number in 1..=64 (then `r.v^e` is computed by
    /// repeated squaring, within a few f64 ulps of `powf`), else 0 (`powf`).
    int_exp: u32,
}

impl<'a> Shader<'a> {
    /// The exact evaluator (no cutoff).
    pub fn exact(brdf: &'a Brdf) -> Self {
        Self {
            brdf,
            rv_min: 0.0,
            int_exp: 0,
        }
    }

    /// The evaluator with the Phong lobe cutoff [`LOBE_CUTOFF`].
    pub fn new(brdf: &'a Brdf) -> Self {
        let rv_min = match brdf {
            Brdf::Phong { exponent, .. } => {
                let e = f64::from(exponent.clamp(0.0, MAX_EXPONENT));
                if e > 0.0 {
                    (LOBE_CUTOFF / core::phong_norm(e)).powf(1.0 / e)
                } else {
                    0.0
                }
            }
            _ => 0.0,
        };
        let int_exp = match brdf {
            Brdf::Phong { exponent, .. }
                if exponent.fract() == 0.0 && (1.0..=64.0).contains(exponent) =>
            {
                *exponent as u32
            }
            _ => 0,
        };
        Self {
            brdf,
            rv_min,
            int_exp,
        }
    }

    /// `pi * f_r` from the dot products `n.l`, `n.v`, `l.v`.
    #[inline]
    pub fn pi_f(&self, albedo: Rgb, nl: f64, nv: f64, lv: f64) -> [f64; 3] {
        let a = albedo.map(f64::from);
        match self.brdf {
            Brdf::Lambert => a,
            Brdf::Phong { ks, exponent } => {
                let (ks, e) = (ks.map(f64::from), f64::from(*exponent));
                if self.rv_min == 0.0 && self.int_exp == 0 {
                    // Exact: btf-core's formula as it is.
                    return core::phong_pi_f(a, ks, e, nl, nv, lv);
                }
                // Prepared: the same lobe, 0 under the cutoff, whole exponents by squaring
                // (within a few ulps of `powf`; `shader_with_cutoff_matches_exact_values`).
                let rv = core::mirror_cosine(nl, nv, lv);
                let lobe = if rv <= self.rv_min {
                    0.0
                } else if self.int_exp > 0 {
                    (core::phong_norm(e) * pow_int(rv, self.int_exp)).min(MAX_LOBE)
                } else {
                    core::phong_lobe(rv, e)
                };
                [0, 1, 2].map(|c| a[c] + ks[c] * lobe)
            }
            Brdf::Lafortune { lobes } => {
                let tangential = lv - nv * nl;
                let normal = nv * nl;
                let mut out = a;
                for lobe in lobes {
                    let base = f64::from(lobe.cxy) * tangential + f64::from(lobe.cz) * normal;
                    if base <= 0.0 {
                        continue;
                    }
                    let n_exp = f64::from(lobe.n.clamp(0.0, MAX_EXPONENT));
                    let term = (std::f64::consts::PI * base.powf(n_exp)).min(MAX_LOBE);
                    for c in 0..3 {
                        out[c] += f64::from(lobe.rho[c]) * term;
                    }
                }
                out
            }
        }
    }

    /// `pi f_r max(0, n.l)` from the dot products (0 when `n.l <= 0`), as [`value`] does.
    #[inline]
    pub fn value(&self, albedo: Rgb, nl: f64, nv: f64, lv: f64) -> Rgb {
        let cos_l = core::cosine(nl);
        if cos_l <= 0.0 {
            return [0.0; 3];
        }
        self.pi_f(albedo, nl, nv, lv).map(|c| (c * cos_l) as f32)
    }
}

/// `x^k` by repeated squaring (k >= 1).
#[inline]
fn pow_int(x: f64, mut k: u32) -> f64 {
    let mut base = x;
    let mut acc = 1.0;
    loop {
        if k & 1 == 1 {
            acc *= base;
        }
        k >>= 1;
        if k == 0 {
            return acc;
        }
        base *= base;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use btf_core::Direction;
    use btf_meso::LafortuneLobe;

    fn dir(t: f64, p: f64) -> DVec3 {
        DVec3::from_array(Direction::from_degrees(t, p).to_vec())
    }

    #[test]
    fn white_lambert_from_zenith_is_one() {
        let v = value(
            &Brdf::Lambert,
            [1.0; 3],
            DVec3::Z,
            dir(40.0, 10.0),
            DVec3::Z,
        );
        assert_eq!(v, [1.0; 3]);
        let v = value(
            &Brdf::Lambert,
            [0.5, 0.25, 1.0],
            DVec3::Z,
            dir(40.0, 10.0),
            dir(60.0, 0.0),
        );
        assert!(
            (v[0] - 0.25).abs() < 1e-6 && (v[1] - 0.125).abs() < 1e-6 && (v[2] - 0.5).abs() < 1e-6
        );
        // Light below the horizon of the shading normal gives 0.
        assert_eq!(
            value(
                &Brdf::Lambert,
                [1.0; 3],
                DVec3::Z,
                DVec3::Z,
                -dir(30.0, 0.0)
            ),
            [0.0; 3]
        );
    }

    #[test]
    fn phong_is_reciprocal_and_peaks_at_mirror() {
        let brdf = Brdf::Phong {
            ks: [0.3, 0.4, 0.5],
            exponent: 50.0,
        };
        let n = dir(10.0, 30.0);
        for (a, b) in [
            ((20.0, 0.0), (50.0, 200.0)),
            ((35.0, 90.0), (30.0, 265.0)),
            ((70.0, 10.0), (5.0, 0.0)),
        ] {
            let v = dir(a.0, a.1);
            let l = dir(b.0, b.1);
            let f1 = pi_f(&brdf, [0.2; 3], n, v, l);
            let f2 = pi_f(&brdf, [0.2; 3], n, l, v);
            for c in 0..3 {
                assert!(
                    (f1[c] - f2[c]).abs() < 1e-12 * f1[c].max(1.0),
                    "{f1:?} vs {f2:?}"
                );
            }
        }
        // At the mirror direction the lobe is ks (e + 2) / 2 on top of the albedo.
        let l = dir(30.0, 0.0);
        let v = dir(30.0, 180.0);
        let f = pi_f(&brdf, [0.2; 3], DVec3::Z, v, l);
        assert!((f[0] - (0.2 + 0.3 * 26.0)).abs() < 1e-5, "{f:?}");
        // Energy sanity: the directional albedo of the normalized lobe, integral of
        // f_spec cos over the hemisphere, is at most ks for a normal light.
        let mut e = 0.0;
        let m = 400;
        for i in 0..m {
            for j in 0..m {
                let th = (i as f64 + 0.5) / m as f64 * std::f64::consts::FRAC_PI_2;
                let ph = (j as f64 + 0.5) / m as f64 * std::f64::consts::TAU;
                let w = dir(th.to_degrees(), ph.to_degrees());
                let spec = pi_f(&brdf, [0.0; 3], DVec3::Z, w, DVec3::Z)[0] / std::f64::consts::PI;
                e += spec * th.cos() * th.sin();
            }
        }
        e *= std::f64::consts::FRAC_PI_2 / m as f64 * std::f64::consts::TAU / m as f64;
        // Closed form for l = n: ks (e + 2) / (e + 2) ... = ks * (e+2)/(e+2) = ks.
        assert!((e - 0.3).abs() < 0.01, "directional albedo {e}");
    }

    #[test]
    fn shader_with_cutoff_matches_exact_values() {
        let brdf = Brdf::Phong {
            ks: [0.25; 3],
            exponent: 40.0,
        };
        let sh = Shader::new(&brdf);
        assert!(sh.rv_min > 0.3 && sh.rv_min < 0.9, "{}", sh.rv_min);
        let mut worst = 0.0f64;
        for i in 0..40 {
            for j in 0..40 {
                let v = dir(i as f64 * 2.2, j as f64 * 9.0);
                let l = dir(j as f64 * 2.2, 180.0 + i as f64 * 7.0);
                let n = dir(10.0, 30.0);
                let a = value(&brdf, [0.2, 0.3, 0.4], n, v, l);
                let b = sh.value([0.2, 0.3, 0.4], n.dot(l), n.dot(v), l.dot(v));
                for c in 0..3 {
                    worst = worst.max(f64::from((a[c] - b[c]).abs()));
                }
            }
        }
        assert!(worst <= 1e-8, "cutoff changed a value by {worst}");
    }

    #[test]
    fn lafortune_known_lobe() {
        // One lobe rho (cz uz vz)^n with cz = 1, n = 2: at v = l = n, pi f = a + pi rho.
        let lobe = LafortuneLobe {
            rho: [0.1, 0.2, 0.3],
            cxy: -1.0,
            cz: 1.0,
            n: 2.0,
        };
        let brdf = Brdf::Lafortune { lobes: vec![lobe] };
        let f = pi_f(&brdf, [0.5; 3], DVec3::Z, DVec3::Z, DVec3::Z);
        assert!((f[1] - (0.5 + std::f64::consts::PI * 0.2)).abs() < 1e-6);
        // Mirror configuration at 60°: base = -(ux vx + uy vy) + uz vz = sin²60 + cos²60 = 1.
        let v = dir(60.0, 0.0);
        let l = dir(60.0, 180.0);
        let f = pi_f(&brdf, [0.0; 3], DVec3::Z, v, l);
        assert!((f[2] - std::f64::consts::PI * 0.3).abs() < 1e-6, "{f:?}");
        // Retro configuration: base = -sin² + cos² = -0.5 < 0, lobe off.
        let f = pi_f(&brdf, [0.0; 3], DVec3::Z, v, v);
        assert_eq!(f, [0.0; 3]);
    }

    #[test]
    fn grazing_is_finite_and_bad_params_rejected() {
        let brdf = Brdf::Phong {
            ks: [1.0; 3],
            exponent: MAX_EXPONENT,
        };
        for t in [89.0, 89.9] {
            let v = value(&brdf, [1.0; 3], DVec3::Z, dir(t, 0.0), dir(t, 180.0));
            assert!(v.iter().all(|x| x.is_finite() && *x >= 0.0), "{v:?}");
        }
        let huge = Brdf::Lafortune {
            lobes: vec![LafortuneLobe {
                rho: [1.0; 3],
                cxy: 5.0,
                cz: 5.0,
                n: 1.0e4,
            }],
        };
        let v = value(&huge, [1.0; 3], DVec3::Z, DVec3::Z, DVec3::Z);
        assert!(v.iter().all(|x| x.is_finite()));
        assert!(
            validate(&Brdf::Phong {
                ks: [1.0; 3],
                exponent: -1.0
            })
            .is_err()
        );
        assert!(
            validate(&Brdf::Phong {
                ks: [f32::NAN; 3],
                exponent: 1.0
            })
            .is_err()
        );
        assert!(validate(&huge).is_ok());
    }
}
