//! Octahedral encoding of unit vectors into two u16 (Meyer et al. 2010, "On floating-point
//! normal vectors"; Cigolle et al. 2014), with the "precise" rounding that tries the four
//! neighbouring codes and keeps the one closest to the input.
//!
//! The sphere is projected onto the octahedron `|x| + |y| + |z| = 1`, the lower half folded
//! over the upper one, and the square `[-1, 1]²` quantized with 65535 levels per axis
//! (code `q` ↔ `(q − 32767) / 32767`, clamped to [-1, 1]; code 65535 reads as 1), so that 0 —
//! the axes, flat surfaces — is exact. The measured largest angular error is below 0.003°
//! (see the tests).

/// The code of 0, and the scale between the square `[-1, 1]` and the code.
const HALF: f64 = 32767.0;

fn sign_not_zero(x: f64) -> f64 {
    if x >= 0.0 { 1.0 } else { -1.0 }
}

/// The point of `[-1, 1]²` of a non-zero vector (its octahedral projection).
fn project(n: [f64; 3]) -> [f64; 2] {
    let l1 = n[0].abs() + n[1].abs() + n[2].abs();
    let (x, y) = (n[0] / l1, n[1] / l1);
    if n[2] >= 0.0 {
        [x, y]
    } else {
        [
            (1.0 - y.abs()) * sign_not_zero(x),
            (1.0 - x.abs()) * sign_not_zero(y),
        ]
    }
}

/// The unit vector of a point of `[-1, 1]²`.
fn unproject(p: [f64; 2]) -> [f64; 3] {
    let (mut x, mut y) = (p[0], p[1]);
    let z = 1.0 - x.abs() - y.abs();
    if z < 0.0 {
        let (ox, oy) = (x, y);
        x = (1.0 - oy.abs()) * sign_not_zero(ox);
        y = (1.0 - ox.abs()) * sign_not_zero(oy);
    }
    let r = (x * x + y * y + z * z).sqrt();
    [x / r, y / r, z / r]
}

fn code_to_unit(q: u16) -> f64 {
    ((f64::from(q) - HALF) / HALF).clamp(-1.0, 1.0)
}

/// The unit vector of a code (always finite and unit, for every code).
pub fn decode(code: [u16; 2]) -> [f32; 3] {
    let n = unproject([code_to_unit(code[0]), code_to_unit(code[1])]);
    n.map(|x| x as f32)
}

/// The code of a vector (normalized first); a zero or non-finite vector encodes +z.
pub fn encode(n: [f64; 3]) -> [u16; 2] {
    let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
    let n = if len.is_finite() && len > 0.0 {
        n.map(|x| x / len)
    } else {
        [0.0, 0.0, 1.0]
    };
    let p = project(n);
    let base = p.map(|x| (x * HALF + HALF).floor().clamp(0.0, 2.0 * HALF) as u16);
    let mut best = base;
    let mut best_dot = f64::NEG_INFINITY;
    for dx in 0..=1u16 {
        for dy in 0..=1u16 {
            let q = [base[0].saturating_add(dx), base[1].saturating_add(dy)];
            let m = unproject([code_to_unit(q[0]), code_to_unit(q[1])]);
            let d = m[0] * n[0] + m[1] * n[1] + m[2] * n[2];
            if d > best_dot {
                best_dot = d;
                best = q;
            }
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    fn angle_deg(a: [f64; 3], b: [f32; 3]) -> f64 {
        // atan2 of |a×b| and a·b: accurate for small angles, unlike acos.
        let (a, b) = (glam::DVec3::from(a), glam::DVec3::from(b.map(f64::from)));
        a.cross(b).length().atan2(a.dot(b)).to_degrees()
    }

    #[test]
    fn quantization_error_is_below_three_thousandths_of_a_degree() {
        // A Fibonacci sphere of 200 000 directions, both hemispheres.
        let n = 200_000;
        let mut worst = 0.0f64;
        for i in 0..n {
            let z = 1.0 - 2.0 * (i as f64 + 0.5) / n as f64;
            let r = (1.0 - z * z).sqrt();
            let phi = 2.399_963_229_728_653 * i as f64;
            let d = [r * phi.cos(), r * phi.sin(), z];
            worst = worst.max(angle_deg(d, decode(encode(d))));
        }
        println!("octahedral 2 × u16: max angular error {worst:.5}°");
        assert!(worst < 0.003, "max angular error {worst}°");
        assert!(worst > 1e-4, "suspiciously exact: {worst}°");
    }

    #[test]
    fn axes_and_degenerate_vectors() {
        for d in [
            [0.0, 0.0, 1.0],
            [0.0, 0.0, -1.0],
            [1.0, 0.0, 0.0],
            [0.0, -1.0, 0.0],
        ] {
            assert_eq!(decode(encode(d)).map(f64::from), d);
        }
        assert_eq!(decode(encode([0.0; 3]))[2], 1.0);
        assert_eq!(decode(encode([f64::NAN, 0.0, 1.0]))[2], 1.0);
        // Every code decodes to a finite unit vector.
        for a in (0..=u16::MAX).step_by(251) {
            for b in (0..=u16::MAX).step_by(253) {
                let n = decode([a, b]);
                let len = n.iter().map(|x| x * x).sum::<f32>().sqrt();
                assert!((len - 1.0).abs() < 1e-5, "code ({a}, {b}) -> {n:?}");
            }
        }
    }
}
