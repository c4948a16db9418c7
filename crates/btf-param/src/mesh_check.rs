//! Structural checks of an input mesh shared by the parameterization and the rasterizer.

use btf_meso::Mesh;

use crate::ParamError;

/// Checks that the mesh has triangles, that every index is in range, that every position is
/// finite and (when `require_used`) that every vertex is used by some triangle.
pub(crate) fn check_mesh(mesh: &Mesh, require_used: bool) -> Result<(), ParamError> {
    if mesh.triangles.is_empty() {
        return Err(ParamError::NoTriangles);
    }
    let n = mesh.positions.len();
    for (vertex, p) in mesh.positions.iter().enumerate() {
        if !p.iter().all(|c| c.is_finite()) {
            return Err(ParamError::NonFinitePosition {
                vertex,
                position: *p,
            });
        }
    }
    let mut used = vec![false; n];
    for (triangle, tri) in mesh.triangles.iter().enumerate() {
        for &index in tri {
            let i = index as usize;
            if i >= n {
                return Err(ParamError::IndexOutOfRange {
                    triangle,
                    index,
                    vertex_count: n,
                });
            }
            used[i] = true;
        }
    }
    if require_used && let Some(vertex) = used.iter().position(|u| !u) {
        return Err(ParamError::IsolatedVertex { vertex });
    }
    Ok(())
}
