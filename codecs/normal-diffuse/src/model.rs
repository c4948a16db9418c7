//! The shading formula of the codec: btf-core's normalized Phong ([`btf_core::brdf::phong`],
//! the one home of the formula, shared with the synthesis and the GPU decoder) with a grey
//! lobe and the macro-surface test, used by the decoder and the tests' data generators.

use btf_core::brdf;
use glam::Vec3;

/// `dot(a, b)` of two 3-vectors (glam's).
#[inline]
pub fn dot(a: [f32; 3], b: [f32; 3]) -> f32 {
    Vec3::from(a).dot(Vec3::from(b))
}

/// A normalized Phong lobe: grey specular factor `ks` and exponent `exponent`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lobe {
    /// Grey specular factor k_s (≥ 0).
    pub ks: f32,
    /// Phong exponent e (1..=1000).
    pub exponent: f32,
}

/// The value of one texel (reflectance factor, linear RGB; DESIGN §3), all vectors unit and
/// in the tile frame (z up), `l` and `v` pointing away from the surface:
///
/// ```text
/// value_c = (ρ_c + k_s · (e + 2)/2 · max(0, r·v)^e) · min(n·l, 1)   where n·l > 0,
/// r = 2 (n·l) n − l  (so r·v = 2 (n·l)(n·v) − l·v, clamped to [0, 1]),
/// ```
///
/// ([`btf_core::brdf::phong`] in f32) and 0 when the light is below the macro-surface
/// (`l.z ≤ 0`), like btf-gpu's `shade`.
#[inline]
pub fn shade(
    n: [f32; 3],
    l: [f32; 3],
    v: [f32; 3],
    albedo: [f32; 3],
    lobe: Option<Lobe>,
) -> [f32; 3] {
    if l[2] <= 0.0 {
        return [0.0; 3];
    }
    let nl = dot(n, l);
    match lobe {
        None => brdf::lambert(albedo, nl),
        Some(p) => brdf::phong(albedo, [p.ks; 3], p.exponent, nl, dot(n, v), dot(l, v)),
    }
}

/// The unit vector of a direction, as f32.
pub fn unit(d: btf_core::Direction) -> [f32; 3] {
    d.to_vec().map(|x| x as f32)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn white_lambertian_lit_from_the_zenith_is_one() {
        let z = [0.0, 0.0, 1.0];
        assert_eq!(shade(z, z, z, [1.0; 3], None), [1.0; 3]);
        // Lambert's cosine at 60°: 0.5.
        let l = unit(btf_core::Direction::from_degrees(60.0, 30.0));
        let x = shade(z, l, z, [0.8, 0.4, 0.2], None);
        for (a, b) in x.iter().zip([0.4, 0.2, 0.1]) {
            assert!((a - b).abs() < 1e-6, "{x:?}");
        }
        // Below the macro-surface or the normal: 0.
        assert_eq!(shade(z, [0.0, 0.6, -0.8], z, [1.0; 3], None), [0.0; 3]);
        assert_eq!(
            shade([1.0, 0.0, 0.0], [-0.6, 0.0, 0.8], z, [1.0; 3], None),
            [0.0; 3]
        );
    }

    #[test]
    fn phong_peak_in_the_mirror_direction() {
        // n = z, l at 30°, v its mirror: r·v = 1, lobe = ks (e + 2)/2, times n·l.
        let n = [0.0, 0.0, 1.0];
        let l = unit(btf_core::Direction::from_degrees(30.0, 0.0));
        let v = unit(btf_core::Direction::from_degrees(30.0, 180.0));
        let lobe = Lobe {
            ks: 0.1,
            exponent: 20.0,
        };
        let x = shade(n, l, v, [0.0; 3], Some(lobe));
        let expected = 0.1 * 11.0 * 30f32.to_radians().cos();
        assert!((x[0] - expected).abs() < 1e-5, "{x:?} vs {expected}");
    }
}
