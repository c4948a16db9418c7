//! Periodic vertex-grid tiles: the `(n + 1)²` vertex layout every built-in model uses, shared
//! by the model builders and by decoders that rebuild a tile from its grid values (btf-synth's
//! parallax side information).
//!
//! Vertex (i, j) is index `j · (n + 1) + i`; the vertices with i = n or j = n are the periodic
//! copies of (i mod n, j mod n) shifted by one period in x or y (same normal); each cell
//! (i, j) is split into the counter-clockwise triangles (a, a + 1, a + 1 + m) and
//! (a, a + 1 + m, a + m) with a = j · m + i, m = n + 1.

use crate::mesh::Mesh;

/// The two triangles of every cell of an n × n grid, cell by cell, row by row.
pub fn grid_triangles(n: usize) -> Vec<[u32; 3]> {
    let m = n + 1;
    let mut triangles = Vec::with_capacity(2 * n * n);
    for j in 0..n {
        for i in 0..n {
            let a = (j * m + i) as u32;
            let (b, c, d) = (a + 1, a + 1 + m as u32, a + m as u32);
            triangles.push([a, b, c]);
            triangles.push([a, c, d]);
        }
    }
    triangles
}

/// The grid tile whose canonical vertex (i, j), i, j < n, has position `positions[j · n + i]`
/// and normal `normals[j · n + i]`; the seam copies and the triangles follow the layout above.
///
/// Panics if the slices do not hold n² entries (a programming error of the caller).
pub fn periodic_grid(n: usize, positions: &[[f64; 3]], normals: &[[f64; 3]]) -> Mesh {
    assert!(
        positions.len() == n * n && normals.len() == n * n,
        "n² canonical vertices"
    );
    let m = n + 1;
    let mut mesh = Mesh {
        positions: vec![[0.0; 3]; m * m],
        normals: vec![[0.0; 3]; m * m],
        uvs: None,
        triangles: grid_triangles(n),
    };
    for j in 0..m {
        for i in 0..m {
            let p = positions[(j % n) * n + i % n];
            mesh.positions[j * m + i] = [p[0] + (i / n) as f64, p[1] + (j / n) as f64, p[2]];
            mesh.normals[j * m + i] = normals[(j % n) * n + i % n];
        }
    }
    mesh
}

/// The grid size n when `mesh` is a periodic grid tile of this layout (the triangles and the
/// seam copies exactly as [`periodic_grid`] makes them), else `None`.
pub fn grid_size(mesh: &Mesh) -> Option<usize> {
    let m = (mesh.positions.len() as f64).sqrt().round() as usize;
    if m < 2 || m * m != mesh.positions.len() || mesh.normals.len() != m * m {
        return None;
    }
    let n = m - 1;
    if mesh.triangles != grid_triangles(n) {
        return None;
    }
    let canonical = |k: usize| (k / n) * m + k % n;
    let positions: Vec<[f64; 3]> = (0..n * n).map(|k| mesh.positions[canonical(k)]).collect();
    let normals: Vec<[f64; 3]> = (0..n * n).map(|k| mesh.normals[canonical(k)]).collect();
    let rebuilt = periodic_grid(n, &positions, &normals);
    (rebuilt.positions == mesh.positions && rebuilt.normals == mesh.normals).then_some(n)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_built_model_is_a_grid_and_rebuilds_exactly() {
        let tile =
            crate::models::build(crate::Model::Button, &crate::ModelParams::new(8, 1)).unwrap();
        assert_eq!(grid_size(&tile.mesh), Some(8));
        let mut moved = tile.mesh.clone();
        moved.positions[9][0] += 1e-9; // a seam copy no longer matches its twin
        assert_eq!(grid_size(&moved), None);
        let mut flipped = tile.mesh.clone();
        flipped.triangles.swap(0, 1);
        assert_eq!(grid_size(&flipped), None);
    }
}
