//! The reflectance formulas every crate evaluates, in one place: the value convention of
//! DESIGN §3 (`value = π · f_r · max(0, n·l) · visibility`, a white Lambertian lit from the
//! zenith is 1.0) and the energy-normalized Phong BRDF
//!
//! ```text
//! f_r = ρ/π + k_s (e + 2)/(2π) max(0, r·v)^e,   r = 2 (n·l) n − l,
//! value = (ρ + k_s (e + 2)/2 max(0, r·v)^e) · min(n·l, 1)   (0 where n·l ≤ 0).
//! ```
//!
//! Everything is written once, generic over [`Float`] (`f64` for synthesis, `f32` where the
//! GPU's precision is mirrored: btf-gpu's CPU reference and the normal + diffuse codec), and
//! takes the three dot products `n·l`, `n·v`, `l·v` (the models are isotropic), so callers
//! compute `l·v` once per (view, light). All vectors are unit and point away from the
//! surface. Whether a light below the macro-surface (`l_z ≤ 0`) or a point hidden from the
//! view contributes is the caller's business (visibility), not the BRDF's.
//!
//! Copies that deliberately stay: `shaders/flat_btf.wgsl` (GPU; checked against these
//! functions through btf-gpu's CPU reference), btf-synth's vectorized lanes and its
//! prepared `Shader` with a lobe cutoff (both tested against [`phong`]).
//!
//! Grazing guard: cosines are clamped to [0, 1], exponents to [0, [`MAX_EXPONENT`]] and a
//! lobe to [`MAX_LOBE`], so every value is finite even at θ = 89.9°.

use std::ops::{Add, Mul, Sub};

/// Largest allowed Phong / Lafortune exponent.
pub const MAX_EXPONENT: f32 = 1.0e4;

/// Largest value of one specular lobe term `π f_spec / k_s` (keeps results finite; the Phong
/// lobe never reaches it: `(e + 2)/2 ≤ 5001`).
pub const MAX_LOBE: f64 = 1.0e6;

mod sealed {
    pub trait Sealed {}
    impl Sealed for f32 {}
    impl Sealed for f64 {}
}

/// `f32` or `f64`: the arithmetic the formulas of this module need.
pub trait Float:
    sealed::Sealed + Copy + PartialOrd + Add<Output = Self> + Sub<Output = Self> + Mul<Output = Self>
{
    /// 0.
    const ZERO: Self;
    /// 1.
    const ONE: Self;
    /// The nearest value of `x`.
    fn of(x: f64) -> Self;
    /// `self^e`.
    fn pow(self, e: Self) -> Self;
}

impl Float for f32 {
    const ZERO: Self = 0.0;
    const ONE: Self = 1.0;
    #[inline]
    fn of(x: f64) -> Self {
        x as f32
    }
    #[inline]
    fn pow(self, e: Self) -> Self {
        self.powf(e)
    }
}

impl Float for f64 {
    const ZERO: Self = 0.0;
    const ONE: Self = 1.0;
    #[inline]
    fn of(x: f64) -> Self {
        x
    }
    #[inline]
    fn pow(self, e: Self) -> Self {
        self.powf(e)
    }
}

#[inline]
fn clamp<T: Float>(x: T, lo: T, hi: T) -> T {
    if x < lo {
        lo
    } else if x > hi {
        hi
    } else {
        x
    }
}

/// The cosine factor `min(n·l, 1)` where `n·l > 0`, else 0.
#[inline]
pub fn cosine<T: Float>(nl: T) -> T {
    if nl > T::ZERO {
        if nl > T::ONE { T::ONE } else { nl }
    } else {
        T::ZERO
    }
}

/// `r·v` with `r = 2 (n·l) n − l` the mirror of `l` about `n`: `2 (n·l)(n·v) − l·v`,
/// clamped to [0, 1] (symmetric in `v` and `l`).
#[inline]
pub fn mirror_cosine<T: Float>(nl: T, nv: T, lv: T) -> T {
    clamp(T::of(2.0) * nl * nv - lv, T::ZERO, T::ONE)
}

/// The normalization `(e + 2)/2` of the Phong lobe (`π` times `(e + 2)/(2π)`), `e` clamped
/// to [0, [`MAX_EXPONENT`]].
#[inline]
pub fn phong_norm<T: Float>(exponent: T) -> T {
    (clamp(exponent, T::ZERO, T::of(MAX_EXPONENT.into())) + T::of(2.0)) * T::of(0.5)
}

/// The normalized Phong lobe `π f_spec / k_s = (e + 2)/2 · rv^e` for `rv = r·v > 0`
/// (from [`mirror_cosine`]), 0 for `rv ≤ 0`; `e` clamped to [0, [`MAX_EXPONENT`]], the result
/// to [`MAX_LOBE`]. Its hemispherical integral `∫ lobe/π · cos θ dω` is 1 for `l = n`.
#[inline]
pub fn phong_lobe<T: Float>(rv: T, exponent: T) -> T {
    if rv > T::ZERO {
        let e = clamp(exponent, T::ZERO, T::of(MAX_EXPONENT.into()));
        let lobe = phong_norm(e) * rv.pow(e);
        let max = T::of(MAX_LOBE);
        if lobe > max { max } else { lobe }
    } else {
        T::ZERO
    }
}

/// `π f_r` (no cosine) of the normalized Phong BRDF with diffuse albedo `albedo` and specular
/// albedo `ks`, from the dot products `n·l`, `n·v`, `l·v`: `albedo + ks · lobe` per channel.
/// `ks = 0` is Lambert.
#[inline]
pub fn phong_pi_f<T: Float>(
    albedo: [T; 3],
    ks: [T; 3],
    exponent: T,
    nl: T,
    nv: T,
    lv: T,
) -> [T; 3] {
    let lobe = phong_lobe(mirror_cosine(nl, nv, lv), exponent);
    [0, 1, 2].map(|c| albedo[c] + ks[c] * lobe)
}

/// The value `π f_r · min(n·l, 1)` (DESIGN §3) of the normalized Phong BRDF, 0 where
/// `n·l ≤ 0`: the one CPU implementation of the formula the synthesis, the normal + diffuse
/// codec and the GPU decoder share.
#[inline]
pub fn phong<T: Float>(albedo: [T; 3], ks: [T; 3], exponent: T, nl: T, nv: T, lv: T) -> [T; 3] {
    let c = cosine(nl);
    if c > T::ZERO {
        phong_pi_f(albedo, ks, exponent, nl, nv, lv).map(|x| x * c)
    } else {
        [T::ZERO; 3]
    }
}

/// The Lambert value `albedo · min(n·l, 1)`, 0 where `n·l ≤ 0`.
#[inline]
pub fn lambert<T: Float>(albedo: [T; 3], nl: T) -> [T; 3] {
    let c = cosine(nl);
    albedo.map(|a| a * c)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Direction;

    fn dots(n: [f64; 3], v: Direction, l: Direction) -> (f64, f64, f64) {
        let dot = |a: [f64; 3], b: [f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
        let (v, l) = (v.to_vec(), l.to_vec());
        (dot(n, l), dot(n, v), dot(l, v))
    }

    #[test]
    fn white_lambertian_from_the_zenith_is_one() {
        assert_eq!(lambert([1.0f64; 3], 1.0), [1.0; 3]);
        assert_eq!(phong([1.0f32; 3], [0.0; 3], 40.0, 1.0, 0.7, 0.7), [1.0; 3]);
        // Cosine at 60°, and nothing from below the normal.
        let x = lambert([0.8f64, 0.4, 0.2], 0.5);
        assert_eq!(x, [0.4, 0.2, 0.1]);
        assert_eq!(phong([1.0f64; 3], [1.0; 3], 10.0, -0.1, 0.5, 0.2), [0.0; 3]);
        // Slightly over 1 (rounding of unit vectors) counts as 1.
        assert_eq!(lambert([1.0f32; 3], 1.0 + 1e-7), [1.0; 3]);
    }

    #[test]
    fn phong_peaks_at_the_mirror_and_is_reciprocal() {
        let n = Direction::from_degrees(0.0, 0.0).to_vec();
        let l = Direction::from_degrees(30.0, 0.0);
        let v = Direction::from_degrees(30.0, 180.0);
        let (nl, nv, lv) = dots(n, v, l);
        assert!((mirror_cosine(nl, nv, lv) - 1.0).abs() < 1e-12);
        let f = phong_pi_f([0.2; 3], [0.3; 3], 50.0, nl, nv, lv);
        assert!((f[0] - (0.2 + 0.3 * 26.0)).abs() < 1e-9, "{f:?}");
        let n = Direction::from_degrees(10.0, 30.0).to_vec();
        for (a, b) in [((20.0, 0.0), (50.0, 200.0)), ((70.0, 10.0), (5.0, 0.0))] {
            let v = Direction::from_degrees(a.0, a.1);
            let l = Direction::from_degrees(b.0, b.1);
            let (nl, nv, lv) = dots(n, v, l);
            let f1 = phong_pi_f([0.2; 3], [0.3, 0.4, 0.5], 50.0, nl, nv, lv);
            let f2 = phong_pi_f([0.2; 3], [0.3, 0.4, 0.5], 50.0, nv, nl, lv);
            assert_eq!(f1, f2);
        }
    }

    #[test]
    fn phong_lobe_is_energy_normalized() {
        // ∫ lobe/π cos θ dω over the hemisphere for l = n is 1 (then r·v = cos θ).
        for e in [1.0f64, 20.0, 100.0] {
            let m = 2000;
            let mut sum = 0.0;
            for i in 0..m {
                let th = (i as f64 + 0.5) / m as f64 * std::f64::consts::FRAC_PI_2;
                sum += phong_lobe(th.cos(), e) / std::f64::consts::PI * th.cos() * th.sin();
            }
            sum *= std::f64::consts::FRAC_PI_2 / m as f64 * std::f64::consts::TAU;
            assert!((sum - 1.0).abs() < 1e-3, "e = {e}: {sum}");
        }
    }

    #[test]
    fn guards_keep_values_finite() {
        assert_eq!(
            phong_lobe(0.0f64, 0.0),
            0.0,
            "no lobe where r·v ≤ 0, even for e = 0"
        );
        assert_eq!(phong_lobe(0.5f64, 0.0), 1.0);
        assert_eq!(phong_lobe(1.0f64, 1e9), phong_norm(f64::from(MAX_EXPONENT)));
        assert_eq!(
            phong_lobe(1.0f64, -3.0),
            1.0,
            "negative exponents clamp to 0"
        );
        for x in phong([1.0f32; 3], [1.0; 3], 1e4, 0.0017, 0.0017, -1.0) {
            assert!(x.is_finite() && x >= 0.0);
        }
    }

    #[test]
    fn f32_and_f64_agree() {
        let n = Direction::from_degrees(12.0, 40.0).to_vec();
        let mut worst = 0.0f64;
        for i in 0..30 {
            for j in 0..30 {
                let v = Direction::from_degrees(i as f64 * 2.9, j as f64 * 12.0);
                let l = Direction::from_degrees(j as f64 * 2.9, 180.0 + i as f64 * 11.0);
                let (nl, nv, lv) = dots(n, v, l);
                let a = phong([0.2, 0.3, 0.4], [0.25; 3], 40.0, nl, nv, lv);
                let b = phong(
                    [0.2f32, 0.3, 0.4],
                    [0.25; 3],
                    40.0,
                    nl as f32,
                    nv as f32,
                    lv as f32,
                );
                for c in 0..3 {
                    worst = worst.max((a[c] - f64::from(b[c])).abs() / a[c].max(1e-3));
                }
            }
        }
        assert!(worst < 1e-4, "{worst}");
    }
}
