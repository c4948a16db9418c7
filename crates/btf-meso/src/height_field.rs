//! Height-field tests: how often a vertical line crosses the tile's surface.
//!
//! A height field z = h(x, y) is crossed exactly once by every vertical line; an overhang
//! (a button's rim, a log's underside) makes some line cross three times or more.

use crate::mesh::Mesh;

/// Offsets of the sample lattice inside its cells, irrational-looking so that samples avoid
/// grid vertices, grid edges and cell diagonals of the procedural meshes.
const OFFSET: [f64; 2] = [0.512_345_678_9, 0.468_137_592_1];

/// Number of crossings of the vertical line through each point of a `samples` x `samples`
/// lattice of (x, y) in [0, 1]^2 (row-major, row = y). Points sit at
/// `((i + ox) / samples, (j + oy) / samples)` with offsets near 0.5 chosen to avoid mesh
/// edges; a triangle is counted when the point lies strictly inside its projection (vertical
/// triangles never count).
pub fn vertical_crossings(mesh: &Mesh, samples: usize) -> Vec<usize> {
    let s = samples.max(1);
    let mut counts = vec![0usize; s * s];
    // Bin the projected triangles on a g x g grid over [0, 1]^2.
    let g = ((mesh.triangles.len() as f64).sqrt() as usize).clamp(1, 1024);
    let mut bins: Vec<Vec<u32>> = vec![Vec::new(); g * g];
    let cell = |c: f64| ((c * g as f64).floor().max(0.0) as usize).min(g - 1);
    let tris: Vec<[[f64; 2]; 3]> = mesh
        .triangles
        .iter()
        .map(|t| {
            t.map(|i| {
                let p = mesh.positions[i as usize];
                [p[0], p[1]]
            })
        })
        .collect();
    for (f, t) in tris.iter().enumerate() {
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for p in t {
            for k in 0..2 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        if !(lo[0].is_finite() && lo[1].is_finite() && hi[0].is_finite() && hi[1].is_finite()) {
            continue;
        }
        for by in cell(lo[1])..=cell(hi[1]) {
            for bx in cell(lo[0])..=cell(hi[0]) {
                bins[by * g + bx].push(f as u32);
            }
        }
    }
    for j in 0..s {
        for i in 0..s {
            let q = [
                (i as f64 + OFFSET[0]) / s as f64,
                (j as f64 + OFFSET[1]) / s as f64,
            ];
            counts[j * s + i] = bins[cell(q[1]) * g + cell(q[0])]
                .iter()
                .filter(|&&f| strictly_inside(&tris[f as usize], q))
                .count();
        }
    }
    counts
}

/// The largest number of surface crossings of a vertical line over a `samples` x `samples`
/// lattice (see [`vertical_crossings`]).
pub fn max_vertical_crossings(mesh: &Mesh, samples: usize) -> usize {
    vertical_crossings(mesh, samples)
        .into_iter()
        .max()
        .unwrap_or(0)
}

/// Whether the mesh is a height field over the tile: every triangle projects onto the xy
/// plane with positive (counter-clockwise) area, and no vertical line of a 128 x 128 lattice
/// crosses the surface more than once.
///
/// For a valid tile (a disk whose boundary runs once around the tile box) positive projected
/// areas alone imply a one-to-one projection; the lattice test is a cheap cross-check.
pub fn is_height_field(mesh: &Mesh) -> bool {
    let upward = mesh
        .triangles
        .iter()
        .enumerate()
        .all(|(f, _)| mesh.face_cross(f)[2] > 0.0);
    upward && max_vertical_crossings(mesh, 128) <= 1
}

fn strictly_inside(t: &[[f64; 2]; 3], q: [f64; 2]) -> bool {
    let edge =
        |a: [f64; 2], b: [f64; 2]| (b[0] - a[0]) * (q[1] - a[1]) - (b[1] - a[1]) * (q[0] - a[0]);
    let (e0, e1, e2) = (edge(t[0], t[1]), edge(t[1], t[2]), edge(t[2], t[0]));
    (e0 > 0.0 && e1 > 0.0 && e2 > 0.0) || (e0 < 0.0 && e1 < 0.0 && e2 < 0.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Unit square as two triangles at height z, optionally with the second copy folded back.
    fn square(z: f64) -> (Vec<[f64; 3]>, Vec<[u32; 3]>) {
        (
            vec![[0.0, 0.0, z], [1.0, 0.0, z], [1.0, 1.0, z], [0.0, 1.0, z]],
            vec![[0, 1, 2], [0, 2, 3]],
        )
    }

    #[test]
    fn a_flat_square_is_crossed_once_and_three_layers_three_times() {
        let (p, t) = square(0.0);
        let flat = Mesh {
            normals: vec![[0.0, 0.0, 1.0]; 4],
            positions: p,
            uvs: None,
            triangles: t,
        };
        let counts = vertical_crossings(&flat, 16);
        assert_eq!(counts.len(), 256);
        assert!(counts.iter().all(|&c| c == 1));
        assert!(is_height_field(&flat));

        // Three stacked squares, the middle one facing down.
        let mut positions = Vec::new();
        let mut triangles = Vec::new();
        for (k, z) in [0.0, 0.1, 0.2].into_iter().enumerate() {
            let (p, t) = square(z);
            let base = positions.len() as u32;
            positions.extend(p);
            triangles.extend(t.into_iter().map(|tri| {
                let tri = tri.map(|i| i + base);
                if k == 1 {
                    [tri[0], tri[2], tri[1]]
                } else {
                    tri
                }
            }));
        }
        let layers = Mesh {
            normals: vec![[0.0, 0.0, 1.0]; 12],
            positions,
            uvs: None,
            triangles,
        };
        assert_eq!(max_vertical_crossings(&layers, 16), 3);
        assert!(!is_height_field(&layers));
    }
}
