//! The triangle mesh of one periodic meso-geometry tile.

use crate::vec3::{add, cross, normalize, sub};

/// A triangle mesh of one tile: x, y in [0, 1], z up, geometry in 0 <= z <= H.
///
/// Architecture invariant: a validated mesh is a disk-topology sheet whose single
/// boundary loop lies on the sides of the tile box, and whose opposite sides match
/// (the x = 0 side is the x = 1 side translated by one period, likewise for y).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Mesh {
    /// Vertex positions.
    pub positions: Vec<[f64; 3]>,
    /// Per-vertex shading normals (unit length), same length as `positions`.
    pub normals: Vec<[f64; 3]>,
    /// Optional per-vertex texture coordinates (s, t), e.g. read from an OBJ `vt`.
    pub uvs: Option<Vec<[f64; 2]>>,
    /// Counter-clockwise triangles (seen from the outside/upper side), vertex indices.
    pub triangles: Vec<[u32; 3]>,
}

impl Mesh {
    /// The unit square [0, 1]² at z = 0 as two counter-clockwise triangles with +z normals and
    /// no texture coordinates: the smallest open tile, a fixture for tests and examples.
    pub fn unit_square() -> Mesh {
        let corners = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
        Mesh::fixture(
            corners.map(|[x, y]| [x, y, 0.0]).to_vec(),
            vec![[0, 1, 2], [0, 2, 3]],
        )
    }

    /// A closed tetrahedron (outward faces, no boundary): a fixture for the errors of
    /// parameterizations that need an open disc.
    pub fn tetrahedron() -> Mesh {
        let positions = vec![
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, 0.0, 1.0],
        ];
        Mesh::fixture(positions, vec![[0, 2, 1], [0, 1, 3], [1, 2, 3], [0, 3, 2]])
    }

    /// A fixture mesh: `positions` and `triangles` with +z vertex normals and no texture
    /// coordinates.
    fn fixture(positions: Vec<[f64; 3]>, triangles: Vec<[u32; 3]>) -> Mesh {
        let normals = vec![[0.0, 0.0, 1.0]; positions.len()];
        Mesh {
            positions,
            normals,
            uvs: None,
            triangles,
        }
    }

    /// Twice the area times the unit normal of triangle `face` (the cross product of its
    /// edges); its direction is the geometric normal implied by the vertex order.
    ///
    /// Panics if `face` or one of its indices is out of range (validate first).
    pub fn face_cross(&self, face: usize) -> [f64; 3] {
        let [a, b, c] = self.triangles[face].map(|i| self.positions[i as usize]);
        cross(sub(b, a), sub(c, a))
    }

    /// The area of triangle `face` (panics on out-of-range indices, like [`Mesh::face_cross`]).
    pub fn face_area(&self, face: usize) -> f64 {
        let c = self.face_cross(face);
        0.5 * (c[0] * c[0] + c[1] * c[1] + c[2] * c[2]).sqrt()
    }

    /// Area-weighted vertex normals: the normalized sum of the geometric normals of the faces
    /// around each vertex, weighted by face area. A vertex used by no face gets +z.
    ///
    /// Panics on out-of-range indices (validate first).
    pub fn area_weighted_normals(&self) -> Vec<[f64; 3]> {
        let mut acc = vec![[0.0; 3]; self.positions.len()];
        for (f, tri) in self.triangles.iter().enumerate() {
            let c = self.face_cross(f);
            for &i in tri {
                acc[i as usize] = add(acc[i as usize], c);
            }
        }
        acc.into_iter()
            .map(|n| normalize(n).unwrap_or([0.0, 0.0, 1.0]))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn area_and_normals_of_a_unit_square() {
        let mesh = Mesh::unit_square();
        assert!((mesh.face_area(0) + mesh.face_area(1) - 1.0).abs() < 1e-15);
        for n in mesh.area_weighted_normals() {
            assert_eq!(n, [0.0, 0.0, 1.0]);
        }
    }
}
