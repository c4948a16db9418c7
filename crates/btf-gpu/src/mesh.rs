//! Triangle meshes with tangent frames, generated in code: a UV sphere and lathe-built
//! (surface of revolution) vase and bottle.
//!
//! Every mesh carries per vertex a position, a unit normal, a unit tangent `T = ∂P/∂u`
//! (xyz) with handedness w such that `B = w · N × T` points along `∂P/∂v`, and uv. World
//! frame: z up.

use std::f32::consts::{PI, TAU};

/// One vertex as uploaded to the GPU (48 bytes, interleaved).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct Vertex {
    /// Position (world units).
    pub position: [f32; 3],
    /// Unit shading normal.
    pub normal: [f32; 3],
    /// Unit tangent along ∂P/∂u, w = handedness (±1) of the bitangent `w N × T`.
    pub tangent: [f32; 4],
    /// Texture coordinates (u, v).
    pub uv: [f32; 2],
}

/// An indexed triangle mesh.
#[derive(Debug, Clone, PartialEq)]
pub struct Mesh {
    /// A short name (used in file names).
    pub name: String,
    /// The vertices.
    pub vertices: Vec<Vertex>,
    /// Triangles, three indices each.
    pub indices: Vec<u32>,
}

/// Names of the meshes of the report's figures, in the order of [`Mesh::figures`].
pub const FIGURE_MESHES: [&str; 3] = ["sphere", "vase", "bottle"];

impl Mesh {
    /// The meshes of the report's Figures 8 and 12 at the resolution the `gpu` experiment and
    /// the viewer use: a unit sphere, a vase and a bottle ([`FIGURE_MESHES`]).
    pub fn figures() -> [Mesh; 3] {
        [
            Mesh::sphere(1.0, 128, 64),
            Mesh::vase(128, 64),
            Mesh::bottle(128, 64),
        ]
    }

    /// A UV sphere of the given radius centred at the origin: `segments` around z,
    /// `rings` from the south pole (v = 0) to the north pole (v = 1).
    pub fn sphere(radius: f32, segments: usize, rings: usize) -> Self {
        let profile: Vec<[f32; 2]> = (0..=rings.max(2))
            .map(|k| {
                let b = PI * k as f32 / rings.max(2) as f32;
                [radius * b.sin(), -radius * b.cos()]
            })
            .collect();
        Self::lathe("sphere", &profile, segments)
    }

    /// A flat square of side `size` in the plane z = 0 centred at the origin, normal +z,
    /// tangent +x, uv = (x / size + 1/2, y / size + 1/2), `cells × cells` quads.
    pub fn plane(size: f32, cells: usize) -> Self {
        let c = cells.max(1);
        let mut vertices = Vec::with_capacity((c + 1) * (c + 1));
        for j in 0..=c {
            for i in 0..=c {
                let (u, v) = (i as f32 / c as f32, j as f32 / c as f32);
                vertices.push(Vertex {
                    position: [(u - 0.5) * size, (v - 0.5) * size, 0.0],
                    normal: [0.0, 0.0, 1.0],
                    tangent: [1.0, 0.0, 0.0, 1.0],
                    uv: [u, v],
                });
            }
        }
        let row = (c + 1) as u32;
        let mut indices = Vec::with_capacity(c * c * 6);
        for j in 0..c as u32 {
            for i in 0..c as u32 {
                let a = j * row + i;
                indices.extend_from_slice(&[a, a + 1, a + row + 1, a, a + row + 1, a + row]);
            }
        }
        Self {
            name: "plane".to_string(),
            vertices,
            indices,
        }
    }

    /// A vase: a bulging body, a narrow neck and a flared lip (height ≈ 2, radius ≤ 0.75,
    /// centred on z = 0).
    pub fn vase(segments: usize, rings: usize) -> Self {
        let n = rings.max(4);
        let profile: Vec<[f32; 2]> = (0..=n)
            .map(|k| {
                let s = k as f32 / n as f32;
                let r = 0.35 + 0.4 * (PI * s * 1.1).sin().max(0.0) * (1.0 - s) + 0.25 * s.powi(6);
                [r, 2.0 * s - 1.0]
            })
            .collect();
        Self::lathe("vase", &profile, segments)
    }

    /// A bottle: a cylindrical body with a rounded shoulder and a neck (height ≈ 2.2).
    pub fn bottle(segments: usize, rings: usize) -> Self {
        let n = rings.max(8);
        let profile: Vec<[f32; 2]> = (0..=n)
            .map(|k| {
                let s = k as f32 / n as f32;
                let (r, z) = if s < 0.05 {
                    // bottom: from the axis to the body radius
                    (0.6 * s / 0.05, -1.1)
                } else if s < 0.6 {
                    (0.6, -1.1 + 1.4 * (s - 0.05) / 0.55)
                } else if s < 0.8 {
                    let a = (s - 0.6) / 0.2;
                    let w = 0.5 - 0.5 * (PI * a).cos();
                    (0.6 - 0.4 * w, 0.3 + 0.45 * a)
                } else {
                    (0.2, 0.75 + 0.35 * (s - 0.8) / 0.2)
                };
                [r, z]
            })
            .collect();
        Self::lathe("bottle", &profile, segments)
    }

    /// Revolves the profile `(r, z)` (r ≥ 0, ordered along increasing v) about the z axis.
    /// u = angle / 2π, v = normalized arc length along the profile.
    pub fn lathe(name: &str, profile: &[[f32; 2]], segments: usize) -> Self {
        let segs = segments.max(3);
        let m = profile.len();
        // arc length
        let mut arc = vec![0.0f32; m];
        for k in 1..m {
            let dr = profile[k][0] - profile[k - 1][0];
            let dz = profile[k][1] - profile[k - 1][1];
            arc[k] = arc[k - 1] + (dr * dr + dz * dz).sqrt();
        }
        let total = arc.last().copied().unwrap_or(0.0).max(1e-12);
        let mut vertices = Vec::with_capacity(m * (segs + 1));
        for k in 0..m {
            // profile tangent by central differences
            let a = profile[k.saturating_sub(1)];
            let b = profile[(k + 1).min(m - 1)];
            let (mut dr, mut dz) = (b[0] - a[0], b[1] - a[1]);
            let l = (dr * dr + dz * dz).sqrt().max(1e-12);
            dr /= l;
            dz /= l;
            // outward normal in the (r, z) half plane
            let (nr, nz) = (dz, -dr);
            for c in 0..=segs {
                let u = c as f32 / segs as f32;
                let ang = TAU * u;
                let (sa, ca) = ang.sin_cos();
                let p = [profile[k][0] * ca, profile[k][0] * sa, profile[k][1]];
                let n = [nr * ca, nr * sa, nz];
                let t = [-sa, ca, 0.0];
                let dpdv = [dr * ca, dr * sa, dz];
                let b = cross(n, t);
                let w = if dot(b, dpdv) >= 0.0 { 1.0 } else { -1.0 };
                vertices.push(Vertex {
                    position: p,
                    normal: n,
                    tangent: [t[0], t[1], t[2], w],
                    uv: [u, arc[k] / total],
                });
            }
        }
        let mut indices = Vec::with_capacity((m - 1) * segs * 6);
        let row = (segs + 1) as u32;
        for k in 0..m.saturating_sub(1) as u32 {
            for c in 0..segs as u32 {
                let a = k * row + c;
                let b = a + 1;
                let d = a + row;
                let e = d + 1;
                indices.extend_from_slice(&[a, b, e, a, e, d]);
            }
        }
        Self {
            name: name.to_string(),
            vertices,
            indices,
        }
    }
}

/// glam's `a × b` on the vertex arrays.
pub(crate) fn cross(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    glam::Vec3::from(a).cross(glam::Vec3::from(b)).to_array()
}

/// glam's `a · b` on the vertex arrays.
pub(crate) fn dot(a: [f32; 3], b: [f32; 3]) -> f32 {
    glam::Vec3::from(a).dot(glam::Vec3::from(b))
}
