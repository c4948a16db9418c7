//! Self-intersection search: is the triangulated sheet embedded?
//!
//! Pairs of triangles that share no vertex are tested for intersection (an edge of one
//! crossing the interior of the other), using a uniform 3D grid over triangle bounding boxes.
//! Triangles that share a vertex are not tested; touching configurations within 1e-12 are
//! not reported.

use crate::mesh::Mesh;
use crate::vec3::{cross, dot, sub};

/// The first pair of faces found to intersect, or `None` when the mesh is embedded (up to the
/// limits above). Runs in roughly linear time for meshes with evenly sized triangles.
///
/// Panics on out-of-range indices (validate first).
pub fn find_self_intersection(mesh: &Mesh) -> Option<[usize; 2]> {
    let nf = mesh.triangles.len();
    if nf < 2 {
        return None;
    }
    let tri = |f: usize| mesh.triangles[f].map(|i| mesh.positions[i as usize]);
    let boxes: Vec<([f64; 3], [f64; 3])> = (0..nf)
        .map(|f| {
            let t = tri(f);
            let mut lo = t[0];
            let mut hi = t[0];
            for p in &t[1..] {
                for k in 0..3 {
                    lo[k] = lo[k].min(p[k]);
                    hi[k] = hi[k].max(p[k]);
                }
            }
            (lo, hi)
        })
        .collect();
    let (mut lo, mut hi) = boxes[0];
    let mut mean_extent = 0.0;
    for (a, b) in &boxes {
        for k in 0..3 {
            lo[k] = lo[k].min(a[k]);
            hi[k] = hi[k].max(b[k]);
            mean_extent += (b[k] - a[k]) / 3.0;
        }
    }
    let cell = (2.0 * mean_extent / nf as f64).max(1e-9);
    let dims: [usize; 3] =
        std::array::from_fn(|k| (((hi[k] - lo[k]) / cell).ceil() as usize).clamp(1, 256));
    let index = |p: [f64; 3], k: usize| -> usize {
        (((p[k] - lo[k]) / (hi[k] - lo[k]).max(1e-300) * dims[k] as f64) as usize).min(dims[k] - 1)
    };
    let mut grid: Vec<Vec<u32>> = vec![Vec::new(); dims[0] * dims[1] * dims[2]];
    for (f, (a, b)) in boxes.iter().enumerate() {
        for z in index(*a, 2)..=index(*b, 2) {
            for y in index(*a, 1)..=index(*b, 1) {
                for x in index(*a, 0)..=index(*b, 0) {
                    grid[(z * dims[1] + y) * dims[0] + x].push(f as u32);
                }
            }
        }
    }
    let overlap = |a: usize, b: usize| {
        (0..3).all(|k| boxes[a].0[k] <= boxes[b].1[k] && boxes[b].0[k] <= boxes[a].1[k])
    };
    for list in &grid {
        for (n, &fa) in list.iter().enumerate() {
            let (fa, ta) = (fa as usize, mesh.triangles[fa as usize]);
            for &fb in &list[n + 1..] {
                let (fb, tb) = (fb as usize, mesh.triangles[fb as usize]);
                if ta.iter().any(|i| tb.contains(i)) || !overlap(fa, fb) {
                    continue;
                }
                if triangles_intersect(tri(fa), tri(fb)) {
                    return Some([fa.min(fb), fa.max(fb)]);
                }
            }
        }
    }
    None
}

/// Whether two triangles intersect (some edge of one crosses the other's interior).
fn triangles_intersect(a: [[f64; 3]; 3], b: [[f64; 3]; 3]) -> bool {
    (0..3).any(|k| segment_hits(a[k], a[(k + 1) % 3], b))
        || (0..3).any(|k| segment_hits(b[k], b[(k + 1) % 3], a))
}

/// Segment p-q against triangle t (Moller-Trumbore, strict inside with a small margin).
fn segment_hits(p: [f64; 3], q: [f64; 3], t: [[f64; 3]; 3]) -> bool {
    const EPS: f64 = 1e-12;
    let d = sub(q, p);
    let e1 = sub(t[1], t[0]);
    let e2 = sub(t[2], t[0]);
    let h = cross(d, e2);
    let det = dot(e1, h);
    let scale = dot(d, d).sqrt() * dot(e1, e1).sqrt() * dot(e2, e2).sqrt();
    if det.abs() <= 1e-12 * scale {
        return false; // parallel or coplanar: not counted
    }
    let inv = 1.0 / det;
    let s = sub(p, t[0]);
    let u = dot(s, h) * inv;
    let qv = cross(s, e1);
    let v = dot(d, qv) * inv;
    let w = dot(e2, qv) * inv;
    u > EPS && v > EPS && u + v < 1.0 - EPS && w > EPS && w < 1.0 - EPS
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crossing_triangles_are_found_and_separate_ones_are_not() {
        let positions = vec![
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            // a triangle piercing the first one
            [0.2, 0.2, -0.5],
            [0.3, 0.2, 0.5],
            [0.2, 0.3, 0.5],
        ];
        let mut mesh = Mesh {
            normals: vec![[0.0, 0.0, 1.0]; 6],
            positions,
            uvs: None,
            triangles: vec![[0, 1, 2], [3, 4, 5]],
        };
        assert_eq!(find_self_intersection(&mesh), Some([0, 1]));
        for p in &mut mesh.positions[3..] {
            p[2] += 1.0;
        }
        assert_eq!(find_self_intersection(&mesh), None);
    }
}
