//! Frame rate of the decoder at 800 × 800 over 200 frames (sphere), and a small figure set
//! (sphere, vase, bottle; VDIM on and off; two lights) written as PNGs.
//!
//! `cargo run --release -p btf-gpu --example fps [OUT_DIR] [FRAMES]`

use std::path::PathBuf;

use btf_gpu::{
    FlatMaterial, Job, Light, Mesh, RenderSettings, Renderer, SetMaterial, VdimFormat, VdimTexture,
    render_set,
};

fn main() -> Result<(), btf_gpu::GpuError> {
    let out = std::env::args()
        .nth(1)
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from("target/btf-gpu-figures"));
    let frames: usize = std::env::args()
        .nth(2)
        .and_then(|a| a.parse().ok())
        .unwrap_or(200);
    let r = Renderer::new()?;
    let info = r.adapter_info();
    println!(
        "adapter: {} ({}, {:?})",
        info.name, info.backend, info.device_type
    );
    let material =
        FlatMaterial::bumpy_checker(128, 0.01, 4, 8, [[0.75, 0.35, 0.2], [0.85, 0.85, 0.8]]);
    let vdim = VdimTexture::analytic_plane(128, 16, 16, 80.0, 0.05, VdimFormat::Rgba16Float)?;
    let sphere = Mesh::sphere(1.0, 128, 64);
    let gm = r.upload_material(&material, &vdim)?;
    let gmesh = r.upload_mesh(&sphere);
    let settings = RenderSettings::default();
    for vdim_on in [true, false] {
        let s = RenderSettings {
            vdim: vdim_on,
            ..settings
        };
        let f = r.measure_fps(&gmesh, &gm, &s, frames)?;
        println!(
            "sphere {}x{} VDIM {}: {} frames in {:.3} s = {:.1} fps",
            f.width,
            f.height,
            if vdim_on { "on " } else { "off" },
            f.frames,
            f.seconds,
            f.fps
        );
    }
    let lights = vec![Light::default(), Light::at(70.0, -30.0)];
    let mut jobs = Vec::new();
    for (tag, on) in [("vdim", true), ("plain", false)] {
        jobs.push(Job {
            materials: vec![SetMaterial {
                name: format!("checker-h0.05-{tag}"),
                material: material.clone(),
                vdim: vdim.clone(),
            }],
            meshes: vec![sphere.clone(), Mesh::vase(128, 96), Mesh::bottle(128, 128)],
            lights: lights.clone(),
            settings: RenderSettings {
                vdim: on,
                camera: btf_gpu::Camera {
                    distance: 3.6,
                    ..Default::default()
                },
                ..settings
            },
            out_dir: out.clone(),
            fps_frames: 0,
        });
    }
    for row in render_set(&r, &jobs)? {
        println!("wrote {} ({} px covered)", row.png.display(), row.coverage);
    }
    Ok(())
}
