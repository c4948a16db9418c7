//! Mean value coordinates parameterization (Floater 2003).

/// Per-vertex parameter coordinates (s, t) in [0, 1]^2 of a mesh.
///
/// Architecture invariant: boundary vertices lie on the unit square's sides (by arc length,
/// corners on corners), so (s, t) is continuous across the periodic seam of the tile.
#[derive(Debug, Clone, PartialEq)]
pub struct Parameterization {
    /// (s, t) per vertex of the mesh.
    pub uv: Vec<[f64; 2]>,
}
