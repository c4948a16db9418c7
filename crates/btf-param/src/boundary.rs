//! The boundary loop of a tile and its arc-length map onto the sides of the unit square.

use btf_meso::Mesh;

use crate::ParamError;
use crate::mesh_check::check_mesh;

/// Absolute tolerance (tile units) for a boundary vertex to count as lying on a tile side or
/// at a tile corner.
pub const BOUNDARY_TOLERANCE: f64 = 1e-6;

/// The single boundary loop of a disk-topology sheet, as vertex indices.
///
/// The loop starts at the lowest-index boundary vertex and runs along the triangles'
/// orientation (counter-clockwise seen from above for counter-clockwise triangles); it does not
/// repeat its first vertex at the end.
///
/// Errors: no boundary edge ([`ParamError::NoBoundary`]), a boundary vertex with other than two
/// boundary edges ([`ParamError::NonManifoldBoundary`]), several loops
/// ([`ParamError::MultipleBoundaryLoops`]), and the structural errors of the mesh.
pub fn boundary_loop(mesh: &Mesh) -> Result<Vec<u32>, ParamError> {
    check_mesh(mesh, false)?;
    // Undirected edges as (min, max, from, to); an edge used once is a boundary edge.
    let mut edges: Vec<(u32, u32, u32, u32)> = Vec::with_capacity(mesh.triangles.len() * 3);
    for t in &mesh.triangles {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            edges.push((a.min(b), a.max(b), a, b));
        }
    }
    edges.sort_unstable();
    let mut boundary: Vec<(u32, u32)> = Vec::new();
    let mut i = 0;
    while i < edges.len() {
        let mut j = i + 1;
        while j < edges.len() && edges[j].0 == edges[i].0 && edges[j].1 == edges[i].1 {
            j += 1;
        }
        if j - i == 1 {
            boundary.push((edges[i].2, edges[i].3));
        }
        i = j;
    }
    if boundary.is_empty() {
        return Err(ParamError::NoBoundary);
    }
    // Undirected adjacency of the boundary vertices (each must have exactly two neighbours).
    let n = mesh.positions.len();
    let mut nbr: Vec<[u32; 2]> = vec![[u32::MAX; 2]; n];
    let mut deg: Vec<usize> = vec![0; n];
    for &(a, b) in &boundary {
        for (v, w) in [(a, b), (b, a)] {
            let d = deg[v as usize];
            if d < 2 {
                nbr[v as usize][d] = w;
            }
            deg[v as usize] += 1;
        }
    }
    for &(a, b) in &boundary {
        for v in [a, b] {
            if deg[v as usize] != 2 {
                return Err(ParamError::NonManifoldBoundary {
                    vertex: v,
                    edges: deg[v as usize],
                });
            }
        }
    }
    let start = boundary.iter().map(|&(a, b)| a.min(b)).min().unwrap_or(0);
    // Follow the directed boundary edge leaving `start` when there is one.
    let [n0, n1] = nbr[start as usize];
    let second = if boundary.iter().any(|&(a, b)| a == start && b == n1) {
        n1
    } else {
        n0
    };
    let mut lp = vec![start];
    let (mut prev, mut cur) = (start, second);
    while cur != start {
        if lp.len() > boundary.len() {
            break;
        }
        lp.push(cur);
        let [a, b] = nbr[cur as usize];
        let next = if a == prev { b } else { a };
        prev = cur;
        cur = next;
    }
    if lp.len() != boundary.len() {
        return Err(ParamError::MultipleBoundaryLoops {
            first_loop: lp.len(),
            total: boundary.len(),
        });
    }
    Ok(lp)
}

/// The four tile corners in the order (0,0), (1,0), (1,1), (0,1).
const CORNERS: [[u8; 2]; 4] = [[0, 0], [1, 0], [1, 1], [0, 1]];

/// Which tile corner a position is at, if any.
fn corner_of(p: [f64; 3]) -> Option<usize> {
    CORNERS.iter().position(|c| {
        (p[0] - f64::from(c[0])).abs() <= BOUNDARY_TOLERANCE
            && (p[1] - f64::from(c[1])).abs() <= BOUNDARY_TOLERANCE
    })
}

fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

/// Maps every vertex of the boundary loop onto the sides of the unit square by 3D arc length,
/// corners to corners: the side y = 0 goes to t = 0 with s from the x = 0 corner, the side
/// x = 1 to s = 1 with t from the y = 0 corner, and so on. Returns `(vertex, [s, t])`, one
/// entry per loop vertex, side by side.
///
/// Arc length along each side is accumulated from the side's lower corner (x = 0 or y = 0)
/// whatever the loop direction, so two sides that are translates of each other (x = 0 and
/// x = 1, or y = 0 and y = 1) get bit-identical parameters.
pub fn boundary_uv(mesh: &Mesh, boundary: &[u32]) -> Result<Vec<(u32, [f64; 2])>, ParamError> {
    if let Some(&index) = boundary
        .iter()
        .find(|&&v| v as usize >= mesh.positions.len())
    {
        return Err(ParamError::BoundaryIndexOutOfRange {
            index,
            vertex_count: mesh.positions.len(),
        });
    }
    let pos = |v: u32| mesh.positions[v as usize];
    let mut counts = [0usize; 4];
    let mut corner_at: Vec<(usize, usize)> = Vec::new(); // (loop position, corner id)
    for (k, &v) in boundary.iter().enumerate() {
        if let Some(c) = corner_of(pos(v)) {
            counts[c] += 1;
            corner_at.push((k, c));
        }
    }
    if corner_at.len() != 4 || counts.iter().any(|&c| c != 1) {
        let detail = CORNERS
            .iter()
            .zip(counts)
            .map(|(c, n)| format!("({},{})x{}", c[0], c[1], n))
            .collect::<Vec<_>>()
            .join(" ");
        return Err(ParamError::CornerCount {
            found: corner_at.len(),
            detail,
        });
    }
    let len = boundary.len();
    let mut out: Vec<(u32, [f64; 2])> = Vec::with_capacity(len);
    for seg in 0..4 {
        let (ka, ca) = corner_at[seg];
        let (kb, cb) = corner_at[(seg + 1) % 4];
        let (a, b) = (CORNERS[ca], CORNERS[cb]);
        // Loop positions from corner a to corner b inclusive.
        let steps = (kb + len - ka) % len;
        let mut verts: Vec<u32> = (0..=steps).map(|d| boundary[(ka + d) % len]).collect();
        // Side geometry: fixed axis, its value, the varying axis.
        let (fixed_axis, fixed_value, side): (usize, u8, &'static str) =
            if a[1] == b[1] && a[0] != b[0] {
                (1, a[1], if a[1] == 0 { "y=0" } else { "y=1" })
            } else if a[0] == b[0] && a[1] != b[1] {
                (0, a[0], if a[0] == 0 { "x=0" } else { "x=1" })
            } else {
                return Err(ParamError::CornerOrder { from: a, to: b });
            };
        let var_axis = 1 - fixed_axis;
        if a[var_axis] == 1 {
            verts.reverse();
        }
        let mut cum = Vec::with_capacity(verts.len());
        let mut acc = 0.0;
        cum.push(0.0);
        for w in verts.windows(2) {
            acc += dist(pos(w[0]), pos(w[1]));
            cum.push(acc);
        }
        if acc <= 0.0 || !acc.is_finite() {
            return Err(ParamError::ZeroLengthSide { side });
        }
        let last = verts.len() - 1;
        // Each segment contributes its vertices except the one at its end corner in loop
        // order, so that every loop vertex appears exactly once.
        let end_corner_vertex = boundary[kb];
        for (idx, &v) in verts.iter().enumerate() {
            let p = pos(v);
            if (p[fixed_axis] - f64::from(fixed_value)).abs() > BOUNDARY_TOLERANCE {
                return Err(ParamError::BoundaryOffSide {
                    vertex: v,
                    position: p,
                    side,
                    tolerance: BOUNDARY_TOLERANCE,
                });
            }
            if v == end_corner_vertex {
                continue;
            }
            let along = if idx == 0 {
                0.0
            } else if idx == last {
                1.0
            } else {
                cum[idx] / acc
            };
            let mut uv = [0.0; 2];
            uv[fixed_axis] = f64::from(fixed_value);
            uv[var_axis] = along;
            out.push((v, uv));
        }
    }
    Ok(out)
}
