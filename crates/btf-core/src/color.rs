//! Colour conversions and colour differences (DESIGN §3 "Colour").
//!
//! - Linear RGB has the sRGB primaries and the D65 white point (IEC 61966-2-1).
//! - [`linear_rgb_to_xyz`] uses the RGB→XYZ matrix derived in full precision from the
//!   standard's primaries (R 0.64, 0.33; G 0.30, 0.60; B 0.15, 0.06) and white (D65
//!   0.3127, 0.3290), Y of white = 1. The 4-digit matrix printed in the standard is the
//!   rounding of this one.
//! - CIELAB uses as reference white the XYZ of RGB (1, 1, 1) ([`WHITE_XYZ`]), so Lab of
//!   RGB (1, 1, 1) is exactly (100, 0, 0).
//! - Stability: before the cube-root function of CIELAB, each ratio X/Xn, Y/Yn, Z/Zn is
//!   clamped to [0, f64::MAX] and NaN is replaced by 0. Negative, huge or NaN inputs therefore
//!   give finite Lab (negative values count as black).
//! - ΔE means CIE76 ([`delta_e76`]) unless a column says `de2000` ([`delta_e2000`], Sharma,
//!   Wu and Dalal 2005, kL = kC = kH = 1).

/// RGB → XYZ matrix (rows X, Y, Z) of linear sRGB, D65, Y of white = 1.
pub const RGB_TO_XYZ: [[f64; 3]; 3] = [
    [0.4123907992659594, 0.35758433938387796, 0.1804807884018343],
    [0.2126390058715103, 0.7151686787677559, 0.07219231536073371],
    [
        0.019330818715591825,
        0.11919477979462596,
        0.9505321522496607,
    ],
];

/// The CIELAB reference white: XYZ of linear RGB (1, 1, 1) (the row sums of [`RGB_TO_XYZ`]).
pub const WHITE_XYZ: [f64; 3] = [
    RGB_TO_XYZ[0][0] + RGB_TO_XYZ[0][1] + RGB_TO_XYZ[0][2],
    RGB_TO_XYZ[1][0] + RGB_TO_XYZ[1][1] + RGB_TO_XYZ[1][2],
    RGB_TO_XYZ[2][0] + RGB_TO_XYZ[2][1] + RGB_TO_XYZ[2][2],
];

/// sRGB transfer function: linear value → encoded value (IEC 61966-2-1). Negative input
/// stays on the linear segment (12.92·x); no clamping.
pub fn srgb_encode(x: f32) -> f32 {
    if x <= 0.003_130_8 {
        12.92 * x
    } else {
        1.055 * x.powf(1.0 / 2.4) - 0.055
    }
}

/// Inverse sRGB transfer function: encoded value → linear value.
pub fn srgb_decode(x: f32) -> f32 {
    if x <= 0.04045 {
        x / 12.92
    } else {
        ((x + 0.055) / 1.055).powf(2.4)
    }
}

/// Linear RGB (sRGB primaries, D65) → CIE XYZ with Y of white = 1.
pub fn linear_rgb_to_xyz(rgb: [f32; 3]) -> [f64; 3] {
    let c = rgb.map(f64::from);
    RGB_TO_XYZ.map(|row| row[0] * c[0] + row[1] * c[1] + row[2] * c[2])
}

/// CIE XYZ → CIELAB relative to [`WHITE_XYZ`]. Ratios are clamped to [0, f64::MAX] (NaN → 0)
/// before the cube-root function, so the result is always finite.
pub fn xyz_to_lab(xyz: [f64; 3]) -> [f64; 3] {
    const D: f64 = 6.0 / 29.0;
    let f = |v: f64, white: f64| {
        let t = v / white;
        let t = if t.is_nan() {
            0.0
        } else {
            t.clamp(0.0, f64::MAX)
        };
        if t > D * D * D {
            cbrt_fast(t)
        } else {
            t / (3.0 * D * D) + 4.0 / 29.0
        }
    };
    let fx = f(xyz[0], WHITE_XYZ[0]);
    let fy = f(xyz[1], WHITE_XYZ[1]);
    let fz = f(xyz[2], WHITE_XYZ[2]);
    [116.0 * fy - 16.0, 500.0 * (fx - fy), 200.0 * (fy - fz)]
}

/// Linear RGB → CIELAB (see the module docs for the white and the clamping).
pub fn rgb_to_lab(rgb: [f32; 3]) -> [f64; 3] {
    xyz_to_lab(linear_rgb_to_xyz(rgb))
}

/// Cube root of an f64 without a libm call and without a division: a bit-trick initial
/// guess of `x^(-1/3)` (relative error below 5 %), four Newton steps `y ← y (4 − x y³) / 3`
/// (quadratic convergence: 5e-2 → 5e-3 → 5e-5 → 5e-9 → 1e-16), then `cbrt x = x y²`. The
/// relative error is a few ulps for every finite input (tested ≤ 1e-15). Zero, subnormal,
/// infinite and NaN inputs fall back to `f64::cbrt`; negative inputs give `-cbrt_fast(-x)`;
/// inputs above 2^960 are scaled by 2^-300 first so `x y³` cannot overflow.
#[inline]
pub fn cbrt_fast(x: f64) -> f64 {
    let a = x.abs();
    if !(f64::MIN_POSITIVE..=f64::MAX).contains(&a) {
        return x.cbrt();
    }
    let big = f64::from_bits(0x7BF0_0000_0000_0000); // 2^960
    let (a, scale) = if a > big {
        (
            a * f64::from_bits(0x2D30_0000_0000_0000), // 2^-300
            f64::from_bits(0x4630_0000_0000_0000),     // 2^100
        )
    } else {
        (a, 1.0)
    };
    let mut y = f64::from_bits(0x553E_F0FF_289D_D796 - a.to_bits() / 3);
    for _ in 0..4 {
        let y3 = y * y * y;
        y *= (4.0 - a * y3) * (1.0 / 3.0);
    }
    // One Newton step on the cube root itself (z ← z − (z³ − a)/(3z²), with 1/z² = y·y·...)
    // would need a division; x y² is already within a few ulps.
    (a * y * y * scale).copysign(x)
}

/// Two Halley steps `y ← y (y³ + 2a) / (2y³ + a)` towards `a^(1/3)`.
#[inline(always)]
fn halley2(a: f64, y: f64) -> f64 {
    let y3 = y * y * y;
    let y = y * (y3 + 2.0 * a) / (2.0 * y3 + a);
    let y3 = y * y * y;
    y * (y3 + 2.0 * a) / (2.0 * y3 + a)
}

/// Cube root of an f32 without a libm call: the bit-trick guess and two Halley steps in f64,
/// rounded to f32 (within 1 f32 ulp, tested ≤ 1.2e-7 relative). Same special cases as
/// [`cbrt_fast`].
#[inline]
pub fn cbrtf_fast(x: f32) -> f32 {
    let a = x.abs();
    if !(f32::MIN_POSITIVE..=f32::MAX).contains(&a) {
        return x.cbrt();
    }
    let a = f64::from(a);
    (halley2(a, f64::from_bits(a.to_bits() / 3 + 0x2A9F_7893_782D_A1CE)) as f32).copysign(x)
}

/// [`rgb_to_lab`] of a block of colours in f32, for metrics over 10⁸–10⁹ values (rd at paper
/// scale): branch-free and on structure-of-arrays lanes so it vectorizes. The same matrix,
/// white, clamping (negative and NaN ratios → 0) and formula; the ratios are also clamped
/// above at 10³⁷ so nothing overflows in f32. The cube root is the bit-trick guess of
/// `x^(-1/3)` and three Newton steps (relative error ~1e-7), so every output is within
/// 2·10⁻⁴ of [`rgb_to_lab`] up to white and within 5·10⁻⁶ · L* above it (tested up to
/// 10⁶), far below a ΔE anyone reports.
/// `out` must have `rgb`'s length (panics otherwise: a caller's bug, not input).
///
/// A deliberate lane copy of [`linear_rgb_to_xyz`] + [`xyz_to_lab`] (like btf-synth's lane
/// kernels): change the formula there and here together; the test below holds them equal.
pub fn rgb_to_lab_f32(rgb: &[[f32; 3]], out: &mut [[f32; 3]]) {
    assert_eq!(rgb.len(), out.len(), "rgb_to_lab_f32: lengths differ");
    const LANES: usize = 64;
    // The matrix rows divided by the white: ratios X/Xn, Y/Yn, Z/Zn straight from RGB.
    let m: [[f32; 3]; 3] =
        std::array::from_fn(|i| RGB_TO_XYZ[i].map(|x| (x / WHITE_XYZ[i]) as f32));
    const D3: f32 = (6.0 * 6.0 * 6.0) / (29.0 * 29.0 * 29.0);
    const SLOPE: f32 = (29.0 * 29.0) / (3.0 * 6.0 * 6.0);
    const OFFSET: f32 = 4.0 / 29.0;
    // Not `clamp`: `clamp` keeps NaN, `max` replaces it by the other operand (0).
    #[allow(clippy::manual_clamp)]
    let f = |t: f32| {
        let t = t.max(0.0).min(1e37);
        let a = t.max(D3); // the cube root's input stays normal; the linear part is chosen below
        let mut y = f32::from_bits(0x54A2_FA8C_u32.wrapping_sub(a.to_bits() / 3));
        for _ in 0..3 {
            y *= (4.0 - a * y * y * y) * (1.0 / 3.0);
        }
        let cube = a * y * y;
        if t > D3 { cube } else { t * SLOPE + OFFSET }
    };
    for (src, dst) in rgb.chunks(LANES).zip(out.chunks_mut(LANES)) {
        let mut fx = [0.0f32; LANES];
        let mut fy = [0.0f32; LANES];
        let mut fz = [0.0f32; LANES];
        for (k, c) in src.iter().enumerate() {
            fx[k] = f(m[0][0] * c[0] + m[0][1] * c[1] + m[0][2] * c[2]);
            fy[k] = f(m[1][0] * c[0] + m[1][1] * c[1] + m[1][2] * c[2]);
            fz[k] = f(m[2][0] * c[0] + m[2][1] * c[1] + m[2][2] * c[2]);
        }
        for (k, o) in dst.iter_mut().enumerate() {
            *o = [
                116.0 * fy[k] - 16.0,
                500.0 * (fx[k] - fy[k]),
                200.0 * (fy[k] - fz[k]),
            ];
        }
    }
}

/// CIE76 colour difference: Euclidean distance in CIELAB.
pub fn delta_e76(a: [f64; 3], b: [f64; 3]) -> f64 {
    let d = [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
    (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt()
}

/// CIEDE2000 colour difference (kL = kC = kH = 1), following the implementation notes of
/// Sharma, Wu and Dalal (2005), including their hue conventions (hue 0 for a neutral colour,
/// mean hue and hue difference taken on the shorter arc).
pub fn delta_e2000(lab1: [f64; 3], lab2: [f64; 3]) -> f64 {
    let [l1, a1, b1] = lab1;
    let [l2, a2, b2] = lab2;
    let c1 = a1.hypot(b1);
    let c2 = a2.hypot(b2);
    let c_bar = 0.5 * (c1 + c2);
    let c_bar7 = c_bar.powi(7);
    let g = 0.5 * (1.0 - (c_bar7 / (c_bar7 + 25f64.powi(7))).sqrt());
    let a1p = (1.0 + g) * a1;
    let a2p = (1.0 + g) * a2;
    let c1p = a1p.hypot(b1);
    let c2p = a2p.hypot(b2);
    let hue = |b: f64, a: f64| {
        if a == 0.0 && b == 0.0 {
            0.0
        } else {
            let h = b.atan2(a).to_degrees();
            if h < 0.0 { h + 360.0 } else { h }
        }
    };
    let h1p = hue(b1, a1p);
    let h2p = hue(b2, a2p);

    let dl = l2 - l1;
    let dc = c2p - c1p;
    let cc = c1p * c2p;
    let dh_angle = if cc == 0.0 {
        0.0
    } else {
        let d = h2p - h1p;
        if d > 180.0 {
            d - 360.0
        } else if d < -180.0 {
            d + 360.0
        } else {
            d
        }
    };
    let dh = 2.0 * cc.sqrt() * (0.5 * dh_angle).to_radians().sin();

    let l_bar = 0.5 * (l1 + l2);
    let c_bar_p = 0.5 * (c1p + c2p);
    let h_bar = if cc == 0.0 {
        h1p + h2p
    } else if (h1p - h2p).abs() <= 180.0 {
        0.5 * (h1p + h2p)
    } else if h1p + h2p < 360.0 {
        0.5 * (h1p + h2p + 360.0)
    } else {
        0.5 * (h1p + h2p - 360.0)
    };
    let cosd = |deg: f64| deg.to_radians().cos();
    let t =
        1.0 - 0.17 * cosd(h_bar - 30.0) + 0.24 * cosd(2.0 * h_bar) + 0.32 * cosd(3.0 * h_bar + 6.0)
            - 0.20 * cosd(4.0 * h_bar - 63.0);
    let d_theta = 30.0 * (-((h_bar - 275.0) / 25.0).powi(2)).exp();
    let c_bar_p7 = c_bar_p.powi(7);
    let rc = 2.0 * (c_bar_p7 / (c_bar_p7 + 25f64.powi(7))).sqrt();
    let l50 = (l_bar - 50.0).powi(2);
    let sl = 1.0 + 0.015 * l50 / (20.0 + l50).sqrt();
    let sc = 1.0 + 0.045 * c_bar_p;
    let sh = 1.0 + 0.015 * c_bar_p * t;
    let rt = -(2.0 * d_theta).to_radians().sin() * rc;
    let (xl, xc, xh) = (dl / sl, dc / sc, dh / sh);
    (xl * xl + xc * xc + xh * xh + rt * xc * xh).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lab_f32_agrees_with_lab_from_black_to_blinding() {
        let mut rgb: Vec<[f32; 3]> = Vec::new();
        let mut s = crate::rng::SplitMix64::new(5);
        for e in -12..=6 {
            for _ in 0..200 {
                let u = |s: &mut crate::rng::SplitMix64| (s.uniform() as f32) * 10f32.powi(e);
                rgb.push([u(&mut s), u(&mut s), u(&mut s)]);
            }
        }
        rgb.extend([
            [0.0; 3],
            [1.0; 3],
            [-1.0, 0.5, 2.0],
            [f32::NAN, 0.2, 0.3],
            [0.008, 0.0089, 0.009],
        ]);
        let mut out = vec![[0.0f32; 3]; rgb.len()];
        rgb_to_lab_f32(&rgb, &mut out);
        for (c, o) in rgb.iter().zip(&out) {
            let want = rgb_to_lab(*c);
            for k in 0..3 {
                let tol = (5e-6 * want[0].abs()).max(2e-4);
                assert!(
                    (f64::from(o[k]) - want[k]).abs() <= tol,
                    "{c:?}: {o:?} vs {want:?}"
                );
            }
        }
        // Overflow-free at the extremes: finite, and white is (100, 0, 0).
        let mut ext = [[0.0f32; 3]; 3];
        rgb_to_lab_f32(&[[f32::MAX; 3], [f32::INFINITY; 3], [1.0; 3]], &mut ext);
        assert!(ext.iter().flatten().all(|x| x.is_finite()), "{ext:?}");
        assert!(
            (ext[2][0] - 100.0).abs() < 1e-4 && ext[2][1].abs() < 1e-4,
            "{ext:?}"
        );
    }

    /// Table 1 of Sharma, Wu and Dalal (2005): L1 a1 b1 L2 a2 b2 ΔE00.
    const SHARMA: [[f64; 7]; 34] = [
        [50.0000, 2.6772, -79.7751, 50.0000, 0.0000, -82.7485, 2.0425],
        [50.0000, 3.1571, -77.2803, 50.0000, 0.0000, -82.7485, 2.8615],
        [50.0000, 2.8361, -74.0200, 50.0000, 0.0000, -82.7485, 3.4412],
        [
            50.0000, -1.3802, -84.2814, 50.0000, 0.0000, -82.7485, 1.0000,
        ],
        [
            50.0000, -1.1848, -84.8006, 50.0000, 0.0000, -82.7485, 1.0000,
        ],
        [
            50.0000, -0.9009, -85.5211, 50.0000, 0.0000, -82.7485, 1.0000,
        ],
        [50.0000, 0.0000, 0.0000, 50.0000, -1.0000, 2.0000, 2.3669],
        [50.0000, -1.0000, 2.0000, 50.0000, 0.0000, 0.0000, 2.3669],
        [50.0000, 2.4900, -0.0010, 50.0000, -2.4900, 0.0009, 7.1792],
        [50.0000, 2.4900, -0.0010, 50.0000, -2.4900, 0.0010, 7.1792],
        [50.0000, 2.4900, -0.0010, 50.0000, -2.4900, 0.0011, 7.2195],
        [50.0000, 2.4900, -0.0010, 50.0000, -2.4900, 0.0012, 7.2195],
        [50.0000, -0.0010, 2.4900, 50.0000, 0.0009, -2.4900, 4.8045],
        [50.0000, -0.0010, 2.4900, 50.0000, 0.0010, -2.4900, 4.8045],
        [50.0000, -0.0010, 2.4900, 50.0000, 0.0011, -2.4900, 4.7461],
        [50.0000, 2.5000, 0.0000, 50.0000, 0.0000, -2.5000, 4.3065],
        [50.0000, 2.5000, 0.0000, 73.0000, 25.0000, -18.0000, 27.1492],
        [50.0000, 2.5000, 0.0000, 61.0000, -5.0000, 29.0000, 22.8977],
        [50.0000, 2.5000, 0.0000, 56.0000, -27.0000, -3.0000, 31.9030],
        [50.0000, 2.5000, 0.0000, 58.0000, 24.0000, 15.0000, 19.4535],
        [50.0000, 2.5000, 0.0000, 50.0000, 3.1736, 0.5854, 1.0000],
        [50.0000, 2.5000, 0.0000, 50.0000, 3.2972, 0.0000, 1.0000],
        [50.0000, 2.5000, 0.0000, 50.0000, 1.8634, 0.5757, 1.0000],
        [50.0000, 2.5000, 0.0000, 50.0000, 3.2592, 0.3350, 1.0000],
        [
            60.2574, -34.0099, 36.2677, 60.4626, -34.1751, 39.4387, 1.2644,
        ],
        [
            63.0109, -31.0961, -5.8663, 62.8187, -29.7946, -4.0864, 1.2630,
        ],
        [61.2901, 3.7196, -5.3901, 61.4292, 2.2480, -4.9620, 1.8731],
        [35.0831, -44.1164, 3.7933, 35.0232, -40.0716, 1.5901, 1.8645],
        [
            22.7233, 20.0904, -46.6940, 23.0331, 14.9730, -42.5619, 2.0373,
        ],
        [36.4612, 47.8580, 18.3852, 36.2715, 50.5065, 21.2231, 1.4146],
        [90.8027, -2.0831, 1.4410, 91.1528, -1.6435, 0.0447, 1.4441],
        [90.9257, -0.5406, -0.9208, 88.6381, -0.8985, -0.7239, 1.5381],
        [6.7747, -0.2908, -2.4247, 5.8714, -0.0985, -2.2286, 0.6377],
        [2.0776, 0.0795, -1.1350, 0.9033, -0.0636, -0.5514, 0.9082],
    ];

    #[test]
    fn ciede2000_sharma_table() {
        for (i, r) in SHARMA.iter().enumerate() {
            let a = [r[0], r[1], r[2]];
            let b = [r[3], r[4], r[5]];
            let d = delta_e2000(a, b);
            assert!((d - r[6]).abs() <= 1e-4, "pair {}: {d} != {}", i + 1, r[6]);
            // symmetric
            assert!(
                (delta_e2000(b, a) - d).abs() < 1e-12,
                "pair {} not symmetric",
                i + 1
            );
        }
        assert_eq!(delta_e2000([50.0, 10.0, -3.0], [50.0, 10.0, -3.0]), 0.0);
    }

    #[test]
    fn lab_of_white_black_and_primaries() {
        let w = rgb_to_lab([1.0, 1.0, 1.0]);
        assert!(
            (w[0] - 100.0).abs() < 1e-9 && w[1].abs() < 1e-9 && w[2].abs() < 1e-9,
            "{w:?}"
        );
        assert_eq!(rgb_to_lab([0.0, 0.0, 0.0]), [0.0, 0.0, 0.0]);
        let expect = [
            ([1.0, 0.0, 0.0], [53.24, 80.09, 67.20]),
            ([0.0, 1.0, 0.0], [87.73, -86.18, 83.18]),
            ([0.0, 0.0, 1.0], [32.30, 79.19, -107.86]),
        ];
        for (rgb, lab) in expect {
            let got = rgb_to_lab(rgb);
            for k in 0..3 {
                assert!(
                    (got[k] - lab[k]).abs() <= 0.01,
                    "{rgb:?}: {got:?} != {lab:?}"
                );
            }
        }
        // mid grey is neutral
        let g = rgb_to_lab([0.18, 0.18, 0.18]);
        assert!(g[1].abs() < 1e-9 && g[2].abs() < 1e-9);
    }

    #[test]
    fn matrix_matches_srgb_chromaticities() {
        // each primary's xy chromaticity, and white's
        let xy = |c: [f64; 3]| (c[0] / (c[0] + c[1] + c[2]), c[1] / (c[0] + c[1] + c[2]));
        let col = |j: usize| [RGB_TO_XYZ[0][j], RGB_TO_XYZ[1][j], RGB_TO_XYZ[2][j]];
        for (j, (x, y)) in [(0.64, 0.33), (0.30, 0.60), (0.15, 0.06)]
            .into_iter()
            .enumerate()
        {
            let (cx, cy) = xy(col(j));
            assert!(
                (cx - x).abs() < 1e-12 && (cy - y).abs() < 1e-12,
                "primary {j}: ({cx}, {cy})"
            );
        }
        let (wx, wy) = xy(WHITE_XYZ);
        assert!((wx - 0.3127).abs() < 1e-12 && (wy - 0.3290).abs() < 1e-12);
        assert!((WHITE_XYZ[1] - 1.0).abs() < 1e-12);
    }

    #[test]
    fn lab_is_finite_for_hostile_input() {
        for rgb in [
            [-1.0f32, -5.0, -0.5],
            [f32::MAX, f32::MAX, f32::MAX],
            [f32::INFINITY, 0.0, 1.0],
            [f32::NAN, 0.5, 0.5],
            [1e30, -1e30, 0.0],
        ] {
            let lab = rgb_to_lab(rgb);
            assert!(lab.iter().all(|v| v.is_finite()), "{rgb:?} -> {lab:?}");
        }
        // negatives count as black
        assert_eq!(rgb_to_lab([-1.0, -1.0, -1.0]), [0.0, 0.0, 0.0]);
    }

    #[test]
    fn srgb_round_trip_and_known_values() {
        for i in 0..=1000 {
            let x = i as f32 / 1000.0;
            let y = srgb_decode(srgb_encode(x));
            assert!((x - y).abs() <= 2e-6, "{x} -> {y}");
        }
        assert!((srgb_encode(0.18) - 0.461_356).abs() < 1e-5);
        assert!((srgb_encode(1.0) - 1.0).abs() < 1e-6);
        assert!((srgb_decode(0.5) - 0.214_041).abs() < 1e-5);
        assert_eq!(srgb_encode(0.0), 0.0);
    }

    #[test]
    fn fast_cube_roots_are_accurate() {
        // Sweep 60 decades (and the Lab range) with an irrational step; compare y³ with x
        // in exact-ish arithmetic: relative error of y is (y³/x - 1)/3.
        let mut worst = 0.0f64;
        let mut worst32 = 0.0f64;
        let mut x = 1e-30f64;
        while x < 1e30 {
            for s in [1.0, -1.0] {
                let v = s * x;
                let y = cbrt_fast(v);
                let r = v.cbrt();
                worst = worst.max(((y - r) / r).abs());
                let v32 = v as f32;
                if v32.is_normal() {
                    let y32 = f64::from(cbrtf_fast(v32));
                    let r32 = f64::from(v32).cbrt();
                    worst32 = worst32.max(((y32 - r32) / r32).abs());
                }
            }
            x *= 1.000_731_9;
        }
        assert!(worst <= 1e-15, "f64 fast cbrt relative error {worst:e}");
        assert!(
            worst32 <= 1.2e-7,
            "f32 fast cbrt relative error {worst32:e}"
        );
        // Exact cubes and special values.
        assert!((cbrt_fast(27.0) - 3.0).abs() < 3e-15);
        assert!((cbrt_fast(-8.0) + 2.0).abs() < 2e-15);
        assert_eq!(cbrt_fast(0.0), 0.0);
        assert!(cbrt_fast(f64::NAN).is_nan());
        assert_eq!(cbrt_fast(f64::INFINITY), f64::INFINITY);
        assert!((cbrt_fast(1e-310) - 1e-310f64.cbrt()).abs() < 1e-118);
        assert_eq!(cbrtf_fast(64.0), 4.0);
        for big in [f64::MAX, 1e300, 2e289] {
            assert!(((cbrt_fast(big) - big.cbrt()) / big.cbrt()).abs() < 1e-15);
        }
    }

    #[test]
    fn delta_e76_is_euclidean() {
        assert!((delta_e76([50.0, 0.0, 0.0], [53.0, 4.0, 0.0]) - 5.0).abs() < 1e-12);
    }
}
