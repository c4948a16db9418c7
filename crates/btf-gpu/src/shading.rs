//! The shading of the decoder: the single source of truth of its formulas, in f32 as the
//! GPU evaluates them. `shaders/flat_btf.wgsl` mirrors every function here line by line;
//! the CPU reference ([`crate::cpu`]) calls them.
//!
//! Per fragment:
//! 1. Tile frame from the interpolated vertex normal N and tangent T (Gram–Schmidt),
//!    `B = w · N × T`: x along T, y along B, z along N ([`tile_frame`]).
//! 2. View v and light l (unit, pointing away from the surface) in that frame; the view
//!    angles θ = acos(v_z), φ = atan2(v_y, v_x) in [0, 2π) ([`view_angles`]).
//! 3. Tile position `(x, y) = fract(uv · repeat + offset)`; packed-VDIM coordinates
//!    [`vdim_texture_coords`] (exactly [`btf_synth::packed::PackedVdim::texture_coords`]),
//!    bilinear fetch of `[d, δ]`, `Δ = d · normalize(δ)` (δ → (cos φ, sin φ) when it
//!    vanishes), `(s, t) = R(⌊xN⌋, ⌊yN⌋) + Δ (+ the sub-texel offset)` ([`indirection`]).
//! 4. Bilinear, periodic fetch of the normal and diffuse albedo at (s, t); [`shade`].
//! 5. Clamp to [0, 1], sRGB-encode ([`btf_core::color::srgb_encode`]).

use glam::Vec3;

use crate::material::Phong;

/// Squared lengths below this count as zero when normalizing.
pub const TINY: f32 = 1e-20;

/// Largest Phong exponent (the shader clamps to it): btf-core's, as in btf-synth.
pub use btf_core::brdf::MAX_EXPONENT;

/// `v / |v|`, or `fallback` when `|v|² < TINY` (never NaN for finite input).
#[inline]
pub fn normalize_or(v: [f32; 3], fallback: [f32; 3]) -> [f32; 3] {
    let l2 = dot3(v, v);
    if l2 < TINY {
        fallback
    } else {
        let inv = 1.0 / l2.sqrt();
        [v[0] * inv, v[1] * inv, v[2] * inv]
    }
}

/// Dot product (glam's; the WGSL `dot`).
#[inline]
pub fn dot3(a: [f32; 3], b: [f32; 3]) -> f32 {
    Vec3::from(a).dot(Vec3::from(b))
}

/// The orthonormal tile frame `[T, B, N]` at a fragment.
#[inline]
pub fn tile_frame(normal: [f32; 3], tangent: [f32; 4]) -> [[f32; 3]; 3] {
    let n = normalize_or(normal, [0.0, 0.0, 1.0]);
    let t0 = [tangent[0], tangent[1], tangent[2]];
    let k = dot3(n, t0);
    let t1 = [t0[0] - n[0] * k, t0[1] - n[1] * k, t0[2] - n[2] * k];
    // any vector perpendicular to n as a fallback
    let alt = if n[0].abs() < 0.9 {
        [0.0, -n[2], n[1]]
    } else {
        [n[2], 0.0, -n[0]]
    };
    let t = normalize_or(t1, normalize_or(alt, [1.0, 0.0, 0.0]));
    let w = if tangent[3] < 0.0 { -1.0 } else { 1.0 };
    let b = (w * Vec3::from(n).cross(Vec3::from(t))).to_array();
    [t, b, n]
}

/// A world vector in the tile frame.
#[inline]
pub fn to_tile(frame: &[[f32; 3]; 3], v: [f32; 3]) -> [f32; 3] {
    [dot3(v, frame[0]), dot3(v, frame[1]), dot3(v, frame[2])]
}

/// View angles (θ, φ) in radians of a unit tile-frame view vector: θ = acos(z) in
/// [0, π], φ = atan2(y, x) in [0, 2π).
#[inline]
pub fn view_angles(v: [f32; 3]) -> (f32, f32) {
    let theta = v[2].clamp(-1.0, 1.0).acos();
    let mut phi = v[1].atan2(v[0]);
    if phi < 0.0 {
        phi += std::f32::consts::TAU;
    }
    (theta, phi)
}

/// `x − floor(x)` (WGSL `fract`).
#[inline]
pub fn fract(x: f32) -> f32 {
    x - x.floor()
}

/// Packed-VDIM parameters as the shader holds them: N, θmax, α_u, β_u, α_v, β_v.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VdimParams {
    /// N.
    pub resolution: f32,
    /// θmax (rad).
    pub theta_max: f32,
    /// α_u, β_u, α_v, β_v.
    pub alpha_beta: [f32; 4],
}

/// Normalized packed-texture coordinates of tile position `tile` and view angles, and the
/// reference texel `(⌊xN⌋, ⌊yN⌋)` (clamped to N − 1).
#[inline]
pub fn vdim_texture_coords(
    tile: [f32; 2],
    theta: f32,
    phi: f32,
    p: &VdimParams,
) -> ([f32; 2], [u32; 2]) {
    let n = p.resolution;
    let mut fphi = phi / std::f32::consts::TAU;
    if fphi >= 1.0 {
        fphi = 0.0;
    }
    let fth = (theta / p.theta_max).clamp(0.0, 1.0);
    let bi = (tile[0] * n).floor().clamp(0.0, n - 1.0);
    let bj = (tile[1] * n).floor().clamp(0.0, n - 1.0);
    let [au, bu, av, bv] = p.alpha_beta;
    (
        [(bi + au * fphi + bu) / n, (bj + av * fth + bv) / n],
        [bi as u32, bj as u32],
    )
}

/// `(s, t)` from the filtered texel `[d, δx, δy]`, the reference value `r = R(i, j)` of
/// block `block`, the tile position and the view azimuth.
#[inline]
pub fn indirection(
    texel: [f32; 3],
    r: [f32; 2],
    block: [u32; 2],
    tile: [f32; 2],
    phi: f32,
    resolution: f32,
    subtexel: bool,
) -> [f32; 2] {
    let d = texel[0];
    let l2 = texel[1] * texel[1] + texel[2] * texel[2];
    let delta = if l2 < TINY {
        [phi.cos(), phi.sin()]
    } else {
        let inv = 1.0 / l2.sqrt();
        [texel[1] * inv, texel[2] * inv]
    };
    let mut st = [r[0] + d * delta[0], r[1] + d * delta[1]];
    if subtexel {
        st[0] += tile[0] - (block[0] as f32 + 0.5) / resolution;
        st[1] += tile[1] - (block[1] as f32 + 0.5) / resolution;
    }
    st
}

/// The shading formula (linear RGB).
///
/// `value = intensity · (kd + ks (e + 2)/2 · max(0, r·v)^e) · min(n·l, 1)`, i.e.
/// `intensity · π f_r · max(0, n·l)` with the normalized Phong BRDF
/// `f_r = kd/π + ks (e + 2)/(2π) (r·v)^e`, `r·v = 2 (n·l)(n·v) − l·v` clamped to [0, 1]:
/// btf-core's [`btf_core::brdf::phong`] in f32 (the one CPU home of the formula, which
/// btf-synth's `Brdf::Phong` and the normal + diffuse codec call too; the WGSL `shade`
/// mirrors it, and the golden GPU test holds the GPU to the CPU reference that calls this).
/// All vectors are unit and in the tile frame; the value is 0 when the light is below the
/// macro-surface (`l_z ≤ 0`) or below the mapped normal (`n·l ≤ 0`).
#[inline]
pub fn shade(
    n: [f32; 3],
    l: [f32; 3],
    v: [f32; 3],
    kd: [f32; 3],
    specular: Option<Phong>,
    intensity: f32,
) -> [f32; 3] {
    if l[2] <= 0.0 {
        return [0.0; 3];
    }
    let nl = dot3(n, l);
    let value = match specular {
        None => btf_core::brdf::lambert(kd, nl),
        Some(p) => btf_core::brdf::phong(kd, p.ks, p.exponent, nl, dot3(n, v), dot3(l, v)),
    };
    value.map(|c| intensity * c)
}

/// Linear value → 8-bit sRGB code (clamped to [0, 1], rounded to nearest).
#[inline]
pub fn srgb8(x: f32) -> u8 {
    let e = btf_core::color::srgb_encode(x.clamp(0.0, 1.0));
    (e * 255.0 + 0.5).floor().clamp(0.0, 255.0) as u8
}

#[cfg(test)]
mod tests {
    use super::*;
    use btf_core::rng::SplitMix64;

    fn unit(rng: &mut SplitMix64, min_z: f64) -> [f32; 3] {
        loop {
            let v = [
                rng.range(-1.0, 1.0),
                rng.range(-1.0, 1.0),
                rng.range(min_z, 1.0),
            ];
            let n = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
            if (0.1..=1.0).contains(&n) {
                return v.map(|c| (c / n) as f32);
            }
        }
    }

    /// `shade` (the CPU reference's and, mirrored, the WGSL's formula) is btf-core's one
    /// normalized Phong times the light intensity, 0 below the macro-surface.
    #[test]
    fn shade_is_the_core_phong() {
        let mut rng = SplitMix64::new(17);
        let mut lit = 0;
        for k in 0..4000 {
            let n = unit(&mut rng, 0.2);
            let l = unit(&mut rng, -0.3);
            let v = unit(&mut rng, 0.0);
            let kd = [0.8, 0.5, 0.2];
            let p = Phong {
                ks: [0.3, 0.2, 0.1],
                exponent: [1.0, 20.0, 40.0, 333.0][k % 4],
            };
            let (nl, nv, lv) = (dot3(n, l), dot3(n, v), dot3(l, v));
            let want = if l[2] <= 0.0 {
                [0.0; 3]
            } else {
                btf_core::brdf::phong(kd, p.ks, p.exponent, nl, nv, lv)
            };
            assert_eq!(shade(n, l, v, kd, Some(p), 1.0), want);
            let twice = shade(n, l, v, kd, Some(p), 2.0);
            assert_eq!(twice, want.map(|c| 2.0 * c));
            let diffuse = shade(n, l, v, kd, None, 1.0);
            let no_lobe = if l[2] <= 0.0 {
                [0.0; 3]
            } else {
                btf_core::brdf::phong(kd, [0.0; 3], 1.0, nl, nv, lv)
            };
            assert_eq!(diffuse, no_lobe);
            lit += usize::from(want[0] > 0.0);
        }
        assert!(lit > 1000, "{lit}");
        // A white Lambertian lit from the zenith is 1.0 (DESIGN §3).
        let z = [0.0, 0.0, 1.0];
        assert_eq!(shade(z, z, z, [1.0; 3], None, 1.0), [1.0; 3]);
    }
}
