//! Validation of a tile mesh: finite, non-degenerate, manifold, a disk-topology sheet whose
//! single boundary loop lies on the tile box with matching opposite sides.
//!
//! Checks run in a fixed order (attribute counts, finiteness, ranges, faces, duplicates,
//! edges, unused vertices, boundary, topology, tile box, sides, corners) and the first
//! failure is returned; every message names the face or vertex (0-based index) and what was
//! expected.

use crate::mesh::Mesh;
use crate::vec3::{dot, norm};
use std::collections::HashMap;

/// Distance tolerance of the tile-box checks (sides, corners, z >= 0).
pub const TILE_TOLERANCE: f64 = 1e-9;
/// Smallest accepted triangle area.
pub const MIN_FACE_AREA: f64 = 1e-12;
/// Accepted deviation of a shading normal's length from 1.
pub const NORMAL_LENGTH_TOLERANCE: f64 = 1e-6;

/// Formats a point as `(x, y, z)`.
fn p3(p: &[f64; 3]) -> String {
    format!("({}, {}, {})", p[0], p[1], p[2])
}

/// Why a mesh is not a valid tile. Indices are 0-based.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MeshError {
    /// The mesh has no triangles.
    #[error("mesh has no faces (expected at least one triangle)")]
    Empty,
    /// `normals.len() != positions.len()`.
    #[error("mesh has {normals} normals for {vertices} vertices (expected one normal per vertex)")]
    NormalsCount {
        /// Number of normals.
        normals: usize,
        /// Number of vertices.
        vertices: usize,
    },
    /// `uvs.len() != positions.len()`.
    #[error(
        "mesh has {uvs} texture coordinates for {vertices} vertices (expected one (s, t) per vertex)"
    )]
    UvsCount {
        /// Number of texture coordinates.
        uvs: usize,
        /// Number of vertices.
        vertices: usize,
    },
    /// A NaN or infinite coordinate.
    #[error("vertex {vertex} has a non-finite {attribute} {value} (expected finite coordinates)")]
    NonFinite {
        /// Vertex index.
        vertex: usize,
        /// `position`, `normal` or `texture coordinate`.
        attribute: &'static str,
        /// The offending value, formatted.
        value: String,
    },
    /// A shading normal that is not unit length.
    #[error("vertex {vertex} has a normal of length {length} (expected unit length within 1e-6)")]
    NonUnitNormal {
        /// Vertex index.
        vertex: usize,
        /// Its length.
        length: f64,
    },
    /// A vertex outside the tile's x, y range.
    #[error("vertex {vertex} at {} lies outside the tile (expected 0 <= x <= 1 and 0 <= y <= 1 within 1e-9)", p3(.position))]
    OutsideTile {
        /// Vertex index.
        vertex: usize,
        /// Its position.
        position: [f64; 3],
    },
    /// Geometry below the reference plane.
    #[error(
        "vertex {vertex} has z = {z} (expected z >= 0 within 1e-9: no geometry below the reference plane)"
    )]
    BelowBase {
        /// Vertex index.
        vertex: usize,
        /// Its height.
        z: f64,
    },
    /// A face index beyond the vertex list.
    #[error(
        "face {face} refers to vertex {index} but the mesh has {count} vertices (expected an index below {count})"
    )]
    IndexOutOfRange {
        /// Face index.
        face: usize,
        /// The offending vertex index.
        index: u32,
        /// Number of vertices.
        count: usize,
    },
    /// A face using one vertex twice.
    #[error("face {face} uses vertex {vertex} twice (expected three distinct vertices)")]
    RepeatedIndex {
        /// Face index.
        face: usize,
        /// The repeated vertex.
        vertex: u32,
    },
    /// A face of (near) zero area.
    #[error("face {face} is degenerate with area {area:e} (expected an area above 1e-12)")]
    ZeroArea {
        /// Face index.
        face: usize,
        /// Its area.
        area: f64,
    },
    /// The same three vertices used by two faces.
    #[error(
        "face {face} duplicates face {first}: both use vertices {vertices:?} (expected each triangle once)"
    )]
    DuplicateFace {
        /// The later face.
        face: usize,
        /// The earlier face.
        first: usize,
        /// Their vertices, sorted.
        vertices: [u32; 3],
    },
    /// An edge shared by more than two faces.
    #[error("edge ({a}, {b}) is shared by {} faces {faces:?} (expected at most 2: a manifold surface)", .faces.len())]
    NonManifoldEdge {
        /// First vertex of the edge (smaller index).
        a: u32,
        /// Second vertex of the edge.
        b: u32,
        /// The faces using it.
        faces: Vec<usize>,
    },
    /// Two faces traversing their shared edge in the same direction.
    #[error(
        "faces {first} and {second} both traverse edge {a} -> {b} (expected opposite directions: consistently oriented faces)"
    )]
    InconsistentOrientation {
        /// Start vertex of the edge.
        a: u32,
        /// End vertex of the edge.
        b: u32,
        /// First face.
        first: usize,
        /// Second face.
        second: usize,
    },
    /// A vertex that no face uses.
    #[error("vertex {vertex} is used by no face (expected every vertex to belong to a triangle)")]
    UnusedVertex {
        /// Vertex index.
        vertex: usize,
    },
    /// A boundary vertex where several boundary curves meet.
    #[error(
        "boundary vertex {vertex} lies on {edges} boundary edges (expected 2: a manifold boundary)"
    )]
    NonManifoldVertex {
        /// Vertex index.
        vertex: usize,
        /// Number of boundary edges at it.
        edges: usize,
    },
    /// Not exactly one boundary loop.
    #[error("mesh has {loops} boundary loops (expected exactly one: a disk-topology sheet)")]
    BoundaryLoops {
        /// Number of loops found.
        loops: usize,
    },
    /// One boundary loop but not a disk (several components or handles).
    #[error(
        "mesh is not a disk: {components} connected components and Euler characteristic {euler} (expected 1 component and V - E + F = 1)"
    )]
    NotADisk {
        /// Connected components.
        components: usize,
        /// V - E + F.
        euler: i64,
    },
    /// A boundary vertex away from the four sides of the tile box.
    #[error("boundary vertex {vertex} at {} is off the tile box (expected x or y equal to 0 or 1 within 1e-9)", p3(.position))]
    BoundaryOffBox {
        /// Vertex index.
        vertex: usize,
        /// Its position.
        position: [f64; 3],
    },
    /// A boundary vertex on one side without its translated twin on the opposite side.
    #[error("boundary vertex {vertex} at {} on side {side} has no partner on side {opposite} (expected a boundary vertex at {} within 1e-9)", p3(.position), p3(.expected))]
    UnmatchedSide {
        /// Vertex index.
        vertex: usize,
        /// Its side: `x=0`, `x=1`, `y=0` or `y=1`.
        side: &'static str,
        /// The opposite side.
        opposite: &'static str,
        /// Its position.
        position: [f64; 3],
        /// Where the partner was expected.
        expected: [f64; 3],
    },
    /// No boundary vertex at a corner of the tile.
    #[error(
        "no boundary vertex at tile corner ({x}, {y}) (expected the boundary loop to pass through all four corners)"
    )]
    MissingCorner {
        /// Corner x (0 or 1).
        x: f64,
        /// Corner y (0 or 1).
        y: f64,
    },
}

/// Summary of a valid tile mesh.
#[derive(Debug, Clone, PartialEq)]
pub struct MeshReport {
    /// Number of vertices.
    pub vertices: usize,
    /// Number of triangles.
    pub faces: usize,
    /// Number of distinct edges.
    pub edges: usize,
    /// Number of vertices on the boundary loop.
    pub boundary_vertices: usize,
    /// Lowest vertex z.
    pub z_min: f64,
    /// Highest vertex z (the tile height H).
    pub z_max: f64,
    /// Total surface area.
    pub surface_area: f64,
    /// Interior vertices whose shading normal points against the area-weighted geometric
    /// normal (informative: a sign of flipped `vn` in an imported file; boundary vertices are
    /// not counted since their fan continues in the neighbouring tile).
    pub normals_against_orientation: usize,
}

/// Checks that `mesh` is a valid tile and summarizes it; see [`MeshError`] for the classes.
pub fn validate(mesh: &Mesh) -> Result<MeshReport, MeshError> {
    let nv = mesh.positions.len();
    if mesh.triangles.is_empty() {
        return Err(MeshError::Empty);
    }
    if mesh.normals.len() != nv {
        return Err(MeshError::NormalsCount {
            normals: mesh.normals.len(),
            vertices: nv,
        });
    }
    if let Some(uvs) = &mesh.uvs
        && uvs.len() != nv
    {
        return Err(MeshError::UvsCount {
            uvs: uvs.len(),
            vertices: nv,
        });
    }
    check_vertices(mesh)?;
    let surface_area = check_faces(mesh)?;
    check_duplicates(mesh)?;
    let (edges, boundary) = check_edges(mesh)?;
    let mut used = vec![false; nv];
    for t in &mesh.triangles {
        for &i in t {
            used[i as usize] = true;
        }
    }
    if let Some(v) = used.iter().position(|&u| !u) {
        return Err(MeshError::UnusedVertex { vertex: v });
    }
    let boundary_vertices = check_boundary_loop(nv, &boundary)?;
    let components = components(mesh);
    let euler = nv as i64 - edges as i64 + mesh.triangles.len() as i64;
    if components != 1 || euler != 1 {
        return Err(MeshError::NotADisk { components, euler });
    }
    check_tile_box(mesh, &boundary)?;

    let geometric = mesh.area_weighted_normals();
    let mut on_boundary = vec![false; nv];
    for &(a, _) in &boundary {
        on_boundary[a as usize] = true;
    }
    let normals_against_orientation = (0..nv)
        .filter(|&v| !on_boundary[v] && dot(mesh.normals[v], geometric[v]) < 0.0)
        .count();
    let (z_min, z_max) = mesh
        .positions
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
            (lo.min(p[2]), hi.max(p[2]))
        });
    Ok(MeshReport {
        vertices: nv,
        faces: mesh.triangles.len(),
        edges,
        boundary_vertices,
        z_min,
        z_max,
        surface_area,
        normals_against_orientation,
    })
}

/// [`MeshError::NonFinite`] when a coordinate of `attribute` of `vertex` is not finite.
fn check_finite(vertex: usize, attribute: &'static str, value: &[f64; 3]) -> Result<(), MeshError> {
    if value.iter().any(|c| !c.is_finite()) {
        return Err(MeshError::NonFinite {
            vertex,
            attribute,
            value: p3(value),
        });
    }
    Ok(())
}

fn check_vertices(mesh: &Mesh) -> Result<(), MeshError> {
    let tol = TILE_TOLERANCE;
    for (v, p) in mesh.positions.iter().enumerate() {
        check_finite(v, "position", p)?;
    }
    for (v, n) in mesh.normals.iter().enumerate() {
        check_finite(v, "normal", n)?;
        let length = norm(*n);
        if (length - 1.0).abs() > NORMAL_LENGTH_TOLERANCE {
            return Err(MeshError::NonUnitNormal { vertex: v, length });
        }
    }
    if let Some(uvs) = &mesh.uvs {
        for (v, t) in uvs.iter().enumerate() {
            if t.iter().any(|c| !c.is_finite()) {
                return Err(MeshError::NonFinite {
                    vertex: v,
                    attribute: "texture coordinate",
                    value: format!("({}, {})", t[0], t[1]),
                });
            }
        }
    }
    for (v, p) in mesh.positions.iter().enumerate() {
        if p[0] < -tol || p[0] > 1.0 + tol || p[1] < -tol || p[1] > 1.0 + tol {
            return Err(MeshError::OutsideTile {
                vertex: v,
                position: *p,
            });
        }
        if p[2] < -tol {
            return Err(MeshError::BelowBase { vertex: v, z: p[2] });
        }
    }
    Ok(())
}

/// Index range, repeated indices and zero area; returns the total area.
fn check_faces(mesh: &Mesh) -> Result<f64, MeshError> {
    let nv = mesh.positions.len();
    let mut total = 0.0;
    for (f, t) in mesh.triangles.iter().enumerate() {
        if let Some(&index) = t.iter().find(|&&i| i as usize >= nv) {
            return Err(MeshError::IndexOutOfRange {
                face: f,
                index,
                count: nv,
            });
        }
        if t[0] == t[1] || t[0] == t[2] {
            return Err(MeshError::RepeatedIndex {
                face: f,
                vertex: t[0],
            });
        }
        if t[1] == t[2] {
            return Err(MeshError::RepeatedIndex {
                face: f,
                vertex: t[1],
            });
        }
        let area = mesh.face_area(f);
        if area.is_nan() || area <= MIN_FACE_AREA {
            return Err(MeshError::ZeroArea { face: f, area });
        }
        total += area;
    }
    Ok(total)
}

fn check_duplicates(mesh: &Mesh) -> Result<(), MeshError> {
    let mut seen: HashMap<[u32; 3], usize> = HashMap::with_capacity(mesh.triangles.len());
    for (f, t) in mesh.triangles.iter().enumerate() {
        let mut key = *t;
        key.sort_unstable();
        if let Some(&first) = seen.get(&key) {
            return Err(MeshError::DuplicateFace {
                face: f,
                first,
                vertices: key,
            });
        }
        seen.insert(key, f);
    }
    Ok(())
}

/// Manifold and orientation checks. Returns the number of distinct edges and the directed
/// boundary edges (as they run in their face).
fn check_edges(mesh: &Mesh) -> Result<(usize, Vec<(u32, u32)>), MeshError> {
    // (min, max, face, forward)
    let mut half: Vec<(u32, u32, u32, bool)> = Vec::with_capacity(3 * mesh.triangles.len());
    for (f, t) in mesh.triangles.iter().enumerate() {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            half.push((a.min(b), a.max(b), f as u32, a < b));
        }
    }
    half.sort_unstable();
    let mut edges = 0;
    let mut boundary = Vec::new();
    let mut i = 0;
    while i < half.len() {
        let mut j = i + 1;
        while j < half.len() && half[j].0 == half[i].0 && half[j].1 == half[i].1 {
            j += 1;
        }
        let group = &half[i..j];
        let (a, b) = (group[0].0, group[0].1);
        match group.len() {
            1 => {
                let (_, _, _, fwd) = group[0];
                boundary.push(if fwd { (a, b) } else { (b, a) });
            }
            2 => {
                if group[0].3 == group[1].3 {
                    let (s, e) = if group[0].3 { (a, b) } else { (b, a) };
                    return Err(MeshError::InconsistentOrientation {
                        a: s,
                        b: e,
                        first: group[0].2 as usize,
                        second: group[1].2 as usize,
                    });
                }
            }
            _ => {
                return Err(MeshError::NonManifoldEdge {
                    a,
                    b,
                    faces: group.iter().map(|g| g.2 as usize).collect(),
                });
            }
        }
        edges += 1;
        i = j;
    }
    Ok((edges, boundary))
}

/// Counts boundary loops; returns the number of boundary vertices when there is exactly one.
fn check_boundary_loop(nv: usize, boundary: &[(u32, u32)]) -> Result<usize, MeshError> {
    let mut next = vec![u32::MAX; nv];
    let mut degree = vec![0usize; nv];
    for &(a, b) in boundary {
        degree[a as usize] += 1;
        degree[b as usize] += 1;
        next[a as usize] = b;
    }
    if let Some(v) = degree.iter().position(|&d| d != 0 && d != 2) {
        return Err(MeshError::NonManifoldVertex {
            vertex: v,
            edges: degree[v],
        });
    }
    // Every boundary vertex now has one outgoing and one incoming edge: `next` is a permutation
    // of the boundary vertices, and its cycles are the loops.
    let mut visited = vec![false; nv];
    let mut loops = 0;
    for &(start, _) in boundary {
        if visited[start as usize] {
            continue;
        }
        loops += 1;
        let mut v = start;
        while !visited[v as usize] {
            visited[v as usize] = true;
            v = next[v as usize];
        }
    }
    if loops != 1 {
        return Err(MeshError::BoundaryLoops { loops });
    }
    Ok(boundary.len())
}

fn components(mesh: &Mesh) -> usize {
    let n = mesh.positions.len();
    let mut parent: Vec<u32> = (0..n as u32).collect();
    fn find(parent: &mut [u32], mut x: u32) -> u32 {
        while parent[x as usize] != x {
            parent[x as usize] = parent[parent[x as usize] as usize];
            x = parent[x as usize];
        }
        x
    }
    for t in &mesh.triangles {
        for k in 1..3 {
            let (a, b) = (find(&mut parent, t[0]), find(&mut parent, t[k]));
            if a != b {
                parent[a as usize] = b;
            }
        }
    }
    (0..n as u32).filter(|&v| find(&mut parent, v) == v).count()
}

fn check_tile_box(mesh: &Mesh, boundary: &[(u32, u32)]) -> Result<(), MeshError> {
    let tol = TILE_TOLERANCE;
    let near = |a: f64, b: f64| (a - b).abs() <= tol;
    let mut verts: Vec<usize> = boundary.iter().map(|e| e.0 as usize).collect();
    verts.sort_unstable();
    for &v in &verts {
        let p = mesh.positions[v];
        if !(near(p[0], 0.0) || near(p[0], 1.0) || near(p[1], 0.0) || near(p[1], 1.0)) {
            return Err(MeshError::BoundaryOffBox {
                vertex: v,
                position: p,
            });
        }
    }
    // axis: 0 for the x sides (compare y, z), 1 for the y sides (compare x, z).
    for (axis, lo, hi) in [(0usize, "x=0", "x=1"), (1, "y=0", "y=1")] {
        let side = |value: f64| -> Vec<usize> {
            verts
                .iter()
                .copied()
                .filter(|&v| near(mesh.positions[v][axis], value))
                .collect()
        };
        let (low, high) = (side(0.0), side(1.0));
        match_side(mesh, axis, &low, &high, lo, hi, 1.0)?;
        match_side(mesh, axis, &high, &low, hi, lo, -1.0)?;
    }
    for (x, y) in [(0.0, 0.0), (1.0, 0.0), (0.0, 1.0), (1.0, 1.0)] {
        if !verts
            .iter()
            .any(|&v| near(mesh.positions[v][0], x) && near(mesh.positions[v][1], y))
        {
            return Err(MeshError::MissingCorner { x, y });
        }
    }
    Ok(())
}

/// Every vertex of `from` must have a vertex of `to` at its position shifted by `shift` along
/// `axis`.
fn match_side(
    mesh: &Mesh,
    axis: usize,
    from: &[usize],
    to: &[usize],
    side: &'static str,
    opposite: &'static str,
    shift: f64,
) -> Result<(), MeshError> {
    let tol = TILE_TOLERANCE;
    let other = 1 - axis;
    let mut sorted: Vec<(f64, f64)> = to
        .iter()
        .map(|&v| (mesh.positions[v][other], mesh.positions[v][2]))
        .collect();
    sorted.sort_by(|a, b| a.0.total_cmp(&b.0));
    for &v in from {
        let p = mesh.positions[v];
        let (t, z) = (p[other], p[2]);
        let start = sorted.partition_point(|q| q.0 < t - tol);
        let found = sorted[start..]
            .iter()
            .take_while(|q| q.0 <= t + tol)
            .any(|q| (q.1 - z).abs() <= tol);
        if !found {
            let mut expected = p;
            expected[axis] += shift;
            return Err(MeshError::UnmatchedSide {
                vertex: v,
                side,
                opposite,
                position: p,
                expected,
            });
        }
    }
    Ok(())
}
