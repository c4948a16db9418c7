//! Rendering a figure set: every (material, mesh, light) combination to PNG, with its
//! frame rate.

use std::path::{Path, PathBuf};

use crate::error::Result;
use crate::gpu::{FpsStat, Renderer};
use crate::material::FlatMaterial;
use crate::mesh::Mesh;
use crate::settings::{Light, RenderSettings};
use crate::vdim_texture::VdimTexture;

/// One material of a figure set.
#[derive(Debug, Clone)]
pub struct SetMaterial {
    /// Name used in the file names.
    pub name: String,
    /// The normal + diffuse Flat-BTF.
    pub material: FlatMaterial,
    /// Its VDIM.
    pub vdim: VdimTexture,
}

/// A figure set: materials × meshes × lights, rendered with `settings` (whose light is
/// replaced by each of `lights`).
#[derive(Debug, Clone)]
pub struct Job {
    /// The materials.
    pub materials: Vec<SetMaterial>,
    /// The meshes.
    pub meshes: Vec<Mesh>,
    /// The light directions (typically two).
    pub lights: Vec<Light>,
    /// Camera, size, tile repeat, VDIM switch.
    pub settings: RenderSettings,
    /// Folder of the PNGs `{material}-{mesh}-light{k}.png`.
    pub out_dir: PathBuf,
    /// Frames of the fps measurement per image (0 = no measurement).
    pub fps_frames: usize,
}

/// One rendered image of a set.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameStat {
    /// Material name.
    pub material: String,
    /// Mesh name.
    pub mesh: String,
    /// Index into the job's lights.
    pub light: usize,
    /// The PNG written.
    pub png: PathBuf,
    /// Covered pixels.
    pub coverage: usize,
    /// The frame rate (None when `fps_frames` is 0).
    pub fps: Option<FpsStat>,
}

/// Renders every job and returns one row per image.
pub fn render_set(renderer: &Renderer, jobs: &[Job]) -> Result<Vec<FrameStat>> {
    let mut out = Vec::new();
    for job in jobs {
        let meshes: Vec<_> = job.meshes.iter().map(|m| renderer.upload_mesh(m)).collect();
        for mat in &job.materials {
            let gm = renderer.upload_material(&mat.material, &mat.vdim)?;
            for mesh in &meshes {
                for (k, light) in job.lights.iter().enumerate() {
                    let mut s = job.settings;
                    s.light = *light;
                    let png = file_name(&job.out_dir, &mat.name, &mesh.name, k);
                    let img = renderer.render_png(mesh, &gm, &s, &png)?;
                    let fps = if job.fps_frames > 0 {
                        Some(renderer.measure_fps(mesh, &gm, &s, job.fps_frames)?)
                    } else {
                        None
                    };
                    out.push(FrameStat {
                        material: mat.name.clone(),
                        mesh: mesh.name.clone(),
                        light: k,
                        png,
                        coverage: img.coverage(),
                        fps,
                    });
                }
            }
        }
    }
    Ok(out)
}

fn file_name(dir: &Path, material: &str, mesh: &str, light: usize) -> PathBuf {
    let clean = |s: &str| -> String {
        s.chars()
            .map(|c| {
                if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                    c
                } else {
                    '_'
                }
            })
            .collect()
    };
    dir.join(format!(
        "{}-{}-light{light}.png",
        clean(material),
        clean(mesh)
    ))
}
