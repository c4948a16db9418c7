//! GPU decoder and renderer of the normal + diffuse Flat-BTF through the packed VDIM
//! (report §3.5, Figures 7, 8 and 12), and a CPU reference renderer of exactly the same
//! shading.
//!
//! A mesh (positions, normals, tangents, uv; [`mesh`]) is covered by a repeated Flat-BTF
//! tile, tile position `(x, y) = fract(uv · repeat + offset)`. Per fragment the view
//! direction in the tile frame picks, with hardware bilinear filtering, the displacement
//! `Δ = d · normalize(δ)` from the packed VDIM texture ([`VdimTexture`], layout of
//! [`btf_synth::packed::PackedVdim`]); `(s, t) = R(⌊xN⌋, ⌊yN⌋) + Δ` (+ sub-texel offset)
//! addresses the normal, diffuse and specular maps ([`FlatMaterial`]; the Phong lobe per
//! texel or uniform, [`Specular`]), shaded under a directional light by [`shading::shade`]
//! and sRGB-encoded. `RenderSettings::vdim = false` gives plain
//! normal mapping `(s, t) = (x, y)`.
//!
//! Architecture invariant: [`shading`] is the single source of truth of the formulas;
//! `shaders/flat_btf.wgsl` mirrors it function by function and the CPU reference
//! ([`cpu::render_cpu`]) calls it, so the golden test compares two implementations of one
//! specification.
//!
//! Architecture invariant: texel values are what the GPU stores: the CPU reference reads
//! the f16-rounded normal/diffuse maps and the VDIM texels as uploaded.
//!
//! Architecture invariant: alpha of every rendered image is coverage (255 on the mesh,
//! 0 on the background); pixels whose interpolated normal faces away from the eye are
//! discarded on both renderers.
//!
//! Architecture invariant: no codec dependency: the decoder's inputs are its own types.
//!
//! With the feature `window`, [`window::run`] opens the interactive viewer (winit + a wgpu
//! surface, the same pipeline), which `experiments view` drives.
//!
//! ```no_run
//! use btf_gpu::{FlatMaterial, Mesh, RenderSettings, Renderer, VdimFormat, VdimTexture};
//! # fn main() -> Result<(), btf_gpu::GpuError> {
//! let renderer = Renderer::new()?; // needs a GPU or lavapipe (mesa-vulkan-drivers)
//! let material = FlatMaterial::bumpy_checker(64, 0.01, 4, 8, [[0.8, 0.3, 0.2], [0.9, 0.9, 0.8]]);
//! let vdim = VdimTexture::analytic_plane(64, 8, 16, 80.0, 0.05, VdimFormat::Rgba16Float)?;
//! let mesh = renderer.upload_mesh(&Mesh::sphere(1.0, 96, 48));
//! let gm = renderer.upload_material(&material, &vdim)?;
//! renderer.render_png(&mesh, &gm, &RenderSettings::default(), "sphere.png".as_ref())?;
//! let fps = renderer.measure_fps(&mesh, &gm, &RenderSettings::default(), 200)?;
//! println!("{:.1} fps on {} ({})", fps.fps, fps.adapter, fps.backend);
//! # Ok(()) }
//! ```

pub mod cpu;
pub mod error;
pub mod gpu;
pub mod image;
pub mod material;
pub mod mesh;
pub mod set;
pub mod settings;
pub mod shading;
#[doc(hidden)]
pub mod test_support;
pub mod vdim_texture;
#[cfg(feature = "window")]
pub mod window;

#[cfg(test)]
mod tests;

pub use cpu::{CpuFrame, render_cpu};
pub use error::{GpuError, Result};
pub use gpu::{FpsStat, GpuMaterial, GpuMesh, Renderer, SHADER_SOURCE};
pub use image::{ImageDiff, RgbaImage};
pub use material::{FlatMaterial, Phong, Specular};
pub use mesh::{FIGURE_MESHES, Mesh, Vertex};
pub use set::{FrameStat, Job, SetMaterial, render_set};
pub use settings::{Camera, FrameUniform, Light, MaterialParams, RenderSettings};
pub use vdim_texture::{VdimFormat, VdimTexture, f16_displacement_error};
