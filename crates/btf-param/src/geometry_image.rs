//! Geometry images: per Flat-BTF texel, the surface point it stands for.

/// Per-texel maps in parameter space, `resolution x resolution`, index `row * resolution + col`,
/// texel centre at s = (col + 0.5) / N, t = (row + 0.5) / N.
#[derive(Debug, Clone, PartialEq)]
pub struct GeometryImage {
    /// N (the image is N x N).
    pub resolution: usize,
    /// 3D surface position per texel.
    pub position: Vec<[f64; 3]>,
    /// Unit interpolated shading normal per texel.
    pub normal: Vec<[f64; 3]>,
    /// Linear RGB albedo per texel.
    pub albedo: Vec<[f32; 3]>,
    /// Triangle id per texel.
    pub triangle: Vec<u32>,
}
