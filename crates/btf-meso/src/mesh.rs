//! The triangle mesh of one periodic meso-geometry tile.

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
