//! Typed errors of the parameterization and the geometry images.

use thiserror::Error;

/// Everything that can go wrong while parameterizing a tile or rasterizing its geometry image.
///
/// Every variant names the offending item (vertex, triangle, parameter), its value and what
/// was expected.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ParamError {
    /// The mesh has no triangles.
    #[error("mesh has no triangles (expected a disk-topology sheet with at least one triangle)")]
    NoTriangles,
    /// A triangle refers to a vertex that does not exist.
    #[error(
        "triangle {triangle} refers to vertex {index}, but the mesh has {vertex_count} vertices"
    )]
    IndexOutOfRange {
        /// Triangle id.
        triangle: usize,
        /// The offending vertex index.
        index: u32,
        /// Number of vertices of the mesh.
        vertex_count: usize,
    },
    /// The normal array does not match the position array.
    #[error(
        "mesh has {normals} normals for {positions} positions (expected one normal per vertex)"
    )]
    NormalCountMismatch {
        /// Number of normals.
        normals: usize,
        /// Number of positions.
        positions: usize,
    },
    /// A vertex position is NaN or infinite.
    #[error("vertex {vertex} has a non-finite position {position:?}")]
    NonFinitePosition {
        /// Vertex id.
        vertex: usize,
        /// Its position.
        position: [f64; 3],
    },
    /// A triangle is degenerate in 3D (repeated vertex, zero-length edge or a straight angle),
    /// so its mean value weights are undefined.
    #[error(
        "triangle {triangle} {vertices:?} is degenerate in 3D (zero-length edge or straight angle)"
    )]
    DegenerateTriangle {
        /// Triangle id.
        triangle: usize,
        /// Its vertex indices.
        vertices: [u32; 3],
    },
    /// A vertex is used by no triangle.
    #[error("vertex {vertex} is used by no triangle (expected every vertex on the sheet)")]
    IsolatedVertex {
        /// Vertex id.
        vertex: usize,
    },
    /// The mesh is closed: no edge is used by exactly one triangle.
    #[error("mesh has no boundary loop (expected a disk-topology sheet with one boundary loop)")]
    NoBoundary,
    /// A boundary vertex has more or fewer than two boundary edges (a pinched or bow-tie boundary).
    #[error(
        "boundary vertex {vertex} has {edges} boundary edges (expected 2: the boundary must be a simple loop)"
    )]
    NonManifoldBoundary {
        /// Vertex id.
        vertex: u32,
        /// Number of boundary edges incident to it.
        edges: usize,
    },
    /// The boundary edges form more than one loop (the sheet has holes or several components).
    #[error(
        "boundary has several loops: the first has {first_loop} edges of {total} boundary edges (expected a single loop)"
    )]
    MultipleBoundaryLoops {
        /// Number of edges of the loop that was walked.
        first_loop: usize,
        /// Total number of boundary edges.
        total: usize,
    },
    /// A boundary loop given to [`crate::boundary_uv`] refers to a vertex that does not exist.
    #[error("boundary loop refers to vertex {index}, but the mesh has {vertex_count} vertices")]
    BoundaryIndexOutOfRange {
        /// The offending vertex index.
        index: u32,
        /// Number of vertices of the mesh.
        vertex_count: usize,
    },
    /// The boundary loop does not hold exactly one vertex at each corner of the tile box.
    #[error(
        "boundary loop has {found} corner vertices at x, y in {{0, 1}} ({detail}); expected exactly 4, one per tile corner"
    )]
    CornerCount {
        /// Number of corner vertices found.
        found: usize,
        /// Which corners were found, e.g. `(0,0)x1 (1,0)x2 (1,1)x0 (0,1)x1`.
        detail: String,
    },
    /// Two consecutive corners along the boundary loop are not adjacent on the unit square.
    #[error(
        "boundary loop goes from corner {from:?} to corner {to:?} (expected adjacent tile corners)"
    )]
    CornerOrder {
        /// The corner the boundary segment starts at.
        from: [u8; 2],
        /// The corner it ends at.
        to: [u8; 2],
    },
    /// A boundary vertex does not lie on the tile box side its boundary segment runs along.
    #[error(
        "boundary vertex {vertex} at {position:?} is not on the tile side {side} (tolerance {tolerance})"
    )]
    BoundaryOffSide {
        /// Vertex id.
        vertex: u32,
        /// Its position.
        position: [f64; 3],
        /// The side, e.g. `x=0`.
        side: &'static str,
        /// The tolerance used.
        tolerance: f64,
    },
    /// A boundary side has zero length.
    #[error("boundary side {side} has zero arc length")]
    ZeroLengthSide {
        /// The side, e.g. `y=0`.
        side: &'static str,
    },
    /// The sparse linear system could not be factorized.
    #[error("mean value system is singular: {detail}")]
    SingularSystem {
        /// The solver's message.
        detail: String,
    },
    /// The solution holds a NaN or infinite coordinate.
    #[error("parameterization of vertex {vertex} is not finite: {uv:?}")]
    NonFiniteResult {
        /// Vertex id.
        vertex: usize,
        /// Its (s, t).
        uv: [f64; 2],
    },
    /// The parameterization has a different number of coordinates than the mesh has vertices.
    #[error(
        "parameterization has {uvs} coordinates for {vertices} vertices (expected one per vertex)"
    )]
    UvCountMismatch {
        /// Number of (s, t) entries.
        uvs: usize,
        /// Number of vertices.
        vertices: usize,
    },
    /// A parameter coordinate is NaN or infinite.
    #[error("parameter coordinate of vertex {vertex} is not finite: {uv:?}")]
    NonFiniteUv {
        /// Vertex id.
        vertex: usize,
        /// Its (s, t).
        uv: [f64; 2],
    },
    /// The geometry image resolution is out of range.
    #[error("invalid geometry image resolution {value} (expected {min}..={max})")]
    InvalidResolution {
        /// The value given.
        value: usize,
        /// Smallest allowed.
        min: usize,
        /// Largest allowed.
        max: usize,
    },
    /// The supersampling factor is out of range.
    #[error("invalid supersample factor {value} (expected {min}..={max})")]
    InvalidSupersample {
        /// The value given.
        value: usize,
        /// Smallest allowed.
        min: usize,
        /// Largest allowed.
        max: usize,
    },
    /// Every triangle has zero area in parameter space, so nothing can be rasterized.
    #[error("all {triangles} triangles are degenerate in parameter space")]
    NoValidUvTriangle {
        /// Number of triangles.
        triangles: usize,
    },
    /// A parameter of the stretch-minimizing parameterization is out of range.
    #[error("invalid stretch parameter {name} = {value} (expected {expected})")]
    InvalidStretchParam {
        /// The parameter, e.g. `exponent`.
        name: &'static str,
        /// The value given.
        value: f64,
        /// The accepted range.
        expected: &'static str,
    },
    /// An unknown parameterization method name.
    #[error("unknown parameterization {name:?} (expected \"mvc\" or \"stretch\")")]
    UnknownMethod {
        /// The name given.
        name: String,
    },
}
