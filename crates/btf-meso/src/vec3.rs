//! `[f64; 3]` adapters over glam's `DVec3` (the mesh stores plain arrays; the arithmetic is
//! glam's, bit for bit what the hand-written formulas gave: same products, same order).

use glam::DVec3;

#[inline]
fn v(a: [f64; 3]) -> DVec3 {
    DVec3::from_array(a)
}

pub(crate) fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    (v(a) - v(b)).to_array()
}

pub(crate) fn add(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    (v(a) + v(b)).to_array()
}

pub(crate) fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    v(a).cross(v(b)).to_array()
}

pub(crate) fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    v(a).dot(v(b))
}

pub(crate) fn norm(a: [f64; 3]) -> f64 {
    v(a).length()
}

/// `a / |a|`, or `None` when `|a|` is zero or not finite.
pub(crate) fn normalize(a: [f64; 3]) -> Option<[f64; 3]> {
    let n = norm(a);
    (n > 0.0 && n.is_finite()).then(|| (v(a) / n).to_array())
}
