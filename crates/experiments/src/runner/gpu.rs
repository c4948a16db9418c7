//! `gpu`: the report's Figures 8 and 12 rendered by the GPU decoder (btf-gpu), and frames per
//! second at the plan's image size.
//!
//! Per model: the Flat-BTF at the plan's views and lights → the `normal-diffuse` codec (normal,
//! diffuse albedo and a grey Phong lobe per texel) → its decoded maps; the VDIMs of the
//! `packed` grid sampling → the packed texture of report Figure 7. Then the material on a
//! sphere, a vase and a bottle under two lights, with the VDIM on (and, for the first light,
//! off for comparison); frames per second over `frames` frames per mesh; and the GPU image of
//! the sphere checked against the CPU reference renderer (mean and 99th percentile ΔE76).
//!
//! Frames per second: every mesh with the VDIM on and off for the first model, the sphere
//! with the VDIM on for the others (the rate hardly depends on the material).
//!
//! The GPU material holds the codec's Phong lobe per texel (k_s per texel, the stream's
//! exponent) in its specular texture, so the GPU renders what `normal-diffuse` stored
//! (`ks_mean`, the mean k_s over the texels, is recorded for reference).
//!
//! [`fit`] is the whole per-model pipeline (reference setup → Flat-BTF → `normal-diffuse`
//! fit → packed VDIM); `experiments view` and `experiments fit` call it too.

use super::rows::Row;
use super::schema::Plan;
use super::{Experiment, Job, JobContext};
use anyhow::Result;
use btf_core::Sampling;
use std::fmt::Write as _;
// What only the GPU build uses, behind one cfg.
#[cfg(feature = "gpu")]
use {
    super::model_spec::ModelSpec,
    super::rows::Setting,
    super::setup::setup,
    anyhow::Context,
    btf_codec::{Codec, EncodeInput},
    btf_gpu::{
        Camera, FlatMaterial, Light, Mesh, Phong, RenderSettings, Renderer,
        Specular as GpuSpecular, VdimFormat, VdimTexture, render_cpu,
    },
    btf_synth::flat_pipeline::FlatPipeline,
    btf_synth::packed::PackedVdim,
    btf_synth::vdim::{VdimEncoding, VdimParams},
    codec_normal_diffuse::{NormalDiffuse, NormalDiffuseMaps, NormalDiffuseParams, Specular},
    indicatif::ProgressBar,
    std::time::Instant,
};

/// The GPU experiment.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Gpu {
    /// Samples per axis of the VDIMs (default 2, quick 1).
    pub vdim_spp: usize,
    /// Frames per frames-per-second measurement (default 200, quick 5).
    pub frames: usize,
    /// Image width and height in pixels (default 800, quick 128).
    pub image_size: usize,
    /// The `grid:PxA@T` view sampling of the packed VDIM (default `grid:8x16@80`, quick
    /// `grid:3x6@80`).
    pub packed: Sampling,
}

/// The two lights of the figures (θ, φ in degrees, world frame).
pub const LIGHTS: [(f32, f32); 2] = [(40.0, 30.0), (65.0, 330.0)];

#[cfg(feature = "gpu")]
fn row(plan: &Plan, model: &str, codec: &str, setting: Setting, metric: &str, value: f64) -> Row {
    Row::new(
        plan.kind(),
        model,
        "fbtf-vdim",
        codec,
        setting,
        metric,
        value,
    )
}

/// What [`fit`] gives for a model: the GPU material and VDIM, and what they were made of.
#[cfg(feature = "gpu")]
#[derive(Debug, Clone)]
pub struct Fitted {
    /// The decoder's material (the codec's maps, per-texel Phong lobes).
    pub material: FlatMaterial,
    /// The packed VDIM texture and R.
    pub vdim: VdimTexture,
    /// The `normal-diffuse` stream.
    pub stream: Vec<u8>,
    /// The packed VDIM (f32 texels, before any f16 rounding).
    pub packed: PackedVdim,
    /// R(i, j), unwrapped (s, t).
    pub reference: Vec<[f64; 2]>,
}

/// The GPU material of decoded `normal-diffuse` maps: normals, albedo and, when the stream
/// has a lobe, one grey Phong lobe per texel (k_s per texel, the stream's exponent).
#[cfg(feature = "gpu")]
pub fn flat_material(maps: &NormalDiffuseMaps) -> Result<FlatMaterial> {
    if maps.rows != maps.cols {
        anyhow::bail!(
            "normal-diffuse maps of {}x{} texels (expected a square Flat-BTF)",
            maps.rows,
            maps.cols
        );
    }
    let specular = match &maps.specular {
        Some(sp) => GpuSpecular::PerTexel(
            sp.ks
                .iter()
                .map(|&k| Phong {
                    ks: [k; 3],
                    exponent: sp.exponent,
                })
                .collect(),
        ),
        None => GpuSpecular::None,
    };
    Ok(FlatMaterial {
        resolution: maps.rows,
        normals: maps.normals.clone(),
        diffuse: maps.albedo.clone(),
        specular,
    })
}

/// The whole per-model pipeline of the experiment: setup → Flat-BTF at the plan's views and
/// lights → `normal-diffuse` fit (Phong, exponent 40) → VDIMs of `cfg.packed` → packed
/// texture. Appends stage times, `bytes` and `ks_mean` rows to `rows`; progress on `bar`.
#[cfg(feature = "gpu")]
pub fn fit(
    cfg: &Gpu,
    plan: &Plan,
    model: &ModelSpec,
    rows: &mut Vec<Row>,
    bar: &ProgressBar,
) -> Result<Fitted> {
    let name = model.to_string();
    let s = setup(plan, model, rows)?;
    let views = plan.views.directions();
    let lights = plan.lights.directions();
    let vparams = VdimParams {
        resolution: plan.resolution,
        samples_per_axis: cfg.vdim_spp,
    };
    let pipeline = FlatPipeline::new(&s.scene, &s.gi, &s.param.uv, &lights, vparams)?;
    let mut push = |codec: &str, setting: Setting, metric: &str, value: f64| {
        rows.push(row(plan, &name, codec, setting, metric, value));
    };
    bar.set_length(views.len() as u64);
    bar.set_position(0);
    bar.set_message("Flat-BTF");
    let clock = Instant::now();
    let (values, mask) = pipeline.encode_flat(&views, |_, _, _| {
        bar.inc(1);
        Ok(())
    })?;
    push(
        "",
        Setting::of("stage", "flat_btf"),
        "seconds",
        clock.elapsed().as_secs_f64(),
    );
    bar.set_message("normal-diffuse fit");
    let clock = Instant::now();
    let params = NormalDiffuseParams {
        specular: Specular::Phong,
        exponent: 40.0,
        ..Default::default()
    };
    let codec = NormalDiffuse::new(params)?;
    let input = EncodeInput::new(&values, &views, &lights)?.with_mask(&mask)?;
    let stream = codec.encode(&input)?;
    let maps = codec_normal_diffuse::maps(&stream)?;
    push(
        "normal-diffuse",
        Setting::of("stage", "fit"),
        "seconds",
        clock.elapsed().as_secs_f64(),
    );
    push(
        "normal-diffuse",
        Setting::new(),
        "bytes",
        stream.len() as f64,
    );
    let ks = maps.specular.as_ref().map_or(0.0, |sp| {
        sp.ks.iter().map(|&k| f64::from(k)).sum::<f64>() / sp.ks.len().max(1) as f64
    });
    push("normal-diffuse", Setting::new(), "ks_mean", ks);
    let mat = flat_material(&maps)?;

    let clock = Instant::now();
    let Sampling::Grid {
        polar,
        azimuth,
        theta_max_deg,
    } = cfg.packed
    else {
        anyhow::bail!("the packed VDIM needs a grid sampling, got {}", cfg.packed);
    };
    let r = pipeline.reference_indirection()?;
    let dirs = cfg.packed.directions();
    bar.set_length(dirs.len() as u64);
    bar.set_position(0);
    bar.set_message("VDIM");
    let mut maps_v = Vec::with_capacity(dirs.len());
    for &d in &dirs {
        maps_v.push(pipeline.vdim_view(d)?);
        bar.inc(1);
    }
    let enc = VdimEncoding::encode(&r, &maps_v)?;
    let packed = PackedVdim::pack(&enc, polar, azimuth, theta_max_deg)?;
    let vdim = VdimTexture::new(&packed, &enc.reference, VdimFormat::Rgba16Float)?;
    push(
        "",
        Setting::of("stage", "packed_vdim"),
        "seconds",
        clock.elapsed().as_secs_f64(),
    );
    Ok(Fitted {
        material: mat,
        vdim,
        stream,
        packed,
        reference: enc.reference,
    })
}

/// The figures' frame settings: `image_size` square, the default camera and tiling, `light`
/// (θ, φ in degrees), the VDIM on or off.
#[cfg(feature = "gpu")]
pub fn settings(cfg: &Gpu, light: (f32, f32), vdim: bool) -> RenderSettings {
    RenderSettings {
        width: cfg.image_size as u32,
        height: cfg.image_size as u32,
        camera: Camera::default(),
        light: Light::at(light.0, light.1),
        vdim,
        ..RenderSettings::default()
    }
}

impl Experiment for Gpu {
    #[cfg(not(feature = "gpu"))]
    fn run(&self, _plan: &Plan, _job: &Job, _cx: &JobContext<'_>) -> Result<Vec<Row>> {
        anyhow::bail!(
            "experiment `gpu`: built without the gpu feature (rebuild experiments with it)"
        )
    }

    #[cfg(feature = "gpu")]
    fn run(&self, plan: &Plan, job: &Job, cx: &JobContext<'_>) -> Result<Vec<Row>> {
        let (figures, bar) = (cx.figures, cx.bar);
        let mut rows = Vec::new();
        let Fitted {
            material: mat,
            vdim,
            ..
        } = fit(self, plan, &job.model, &mut rows, bar)?;
        let model = job.model.to_string();
        let mut push = |codec: &str, setting: Setting, metric: &str, value: f64| {
            rows.push(row(plan, &model, codec, setting, metric, value));
        };
        let renderer = Renderer::new()
            .context("no GPU adapter (on CPU-only machines install mesa-vulkan-drivers)")?;
        let info = renderer.adapter_info();
        let adapter = format!("{} ({:?})", info.name.replace(',', " "), info.backend);
        let gm = renderer.upload_material(&mat, &vdim)?;
        let meshes = Mesh::figures();
        bar.set_length(meshes.len() as u64);
        bar.set_position(0);
        bar.set_message("render");
        for mesh in &meshes {
            let gmesh = renderer.upload_mesh(mesh);
            for (k, &light) in LIGHTS.iter().enumerate() {
                for on in [true, false] {
                    if !on && k > 0 {
                        continue;
                    }
                    let s = settings(self, light, on);
                    let name = format!(
                        "{model}-{}-light{k}{}.png",
                        mesh.name,
                        if on { "" } else { "-novdim" }
                    );
                    renderer.render_png(&gmesh, &gm, &s, &figures.join(&name))?;
                }
            }
            // The frame rate hardly depends on the material: every mesh, VDIM on and off, on the
            // first model; the sphere with the VDIM on for the others.
            let first = plan.models.first() == Some(&job.model);
            for on in [true, false] {
                if !first && (!on || mesh.name != meshes[0].name) {
                    continue;
                }
                let fps = renderer.measure_fps(
                    &gmesh,
                    &gm,
                    &settings(self, LIGHTS[0], on),
                    self.frames,
                )?;
                let setting = Setting::of("mesh", &mesh.name)
                    .with("vdim", on)
                    .with("size", self.image_size)
                    .with("frames", fps.frames)
                    .with("adapter", &adapter);
                push("normal-diffuse", setting, "fps", fps.fps);
            }
            bar.inc(1);
        }
        // GPU against the CPU reference renderer (same formulas and filtering).
        let size = self.image_size.min(256) as u32;
        let mut s = settings(self, LIGHTS[0], true);
        s.width = size;
        s.height = size;
        let gmesh = renderer.upload_mesh(&meshes[0]);
        let gpu = renderer.render(&gmesh, &gm, &s)?;
        let cpu = render_cpu(&meshes[0], &mat, &vdim, &s)?;
        let diff = gpu.compare(&cpu.image)?;
        let setting = Setting::of("mesh", "sphere").with("size", size);
        push(
            "normal-diffuse",
            setting.clone(),
            "gpu_vs_cpu_de_mean",
            diff.mean,
        );
        push(
            "normal-diffuse",
            setting.clone(),
            "gpu_vs_cpu_de_p99",
            diff.p99,
        );
        push(
            "normal-diffuse",
            setting,
            "gpu_vs_cpu_coverage_mismatch",
            diff.coverage_mismatch as f64,
        );
        Ok(rows)
    }

    fn report(&self, plan: &Plan, rows: &[Row]) -> String {
        let mut md = String::new();
        let _ = writeln!(
            md,
            "# GPU decoder: normal + diffuse Flat-BTF through the packed VDIM\n\n\
             Flat-BTF {m} × {m} fitted by `normal-diffuse` (Phong exponent 40, k_s per texel on the \
             GPU too), VDIM {n} × {n} packed at `{}`, images {s} × {s}, {} frames per measurement. \
             Figures: `{}/MODEL-MESH-lightK.png` (VDIM on) and `-novdim` (plain normal mapping).\n\n\
             | model | mesh | VDIM | fps | setting |\n| --- | --- | --- | ---: | --- |",
            self.packed,
            self.frames,
            plan.name,
            m = plan.flat_resolution,
            n = plan.resolution,
            s = self.image_size,
        );
        for r in rows.iter().filter(|r| r.metric == "fps") {
            let get = |k: &str| r.setting.get(k).unwrap_or("").to_string();
            let _ = writeln!(
                md,
                "| {} | {} | {} | {:.1} | {} |",
                r.model,
                get("mesh"),
                get("vdim"),
                r.value,
                r.setting
            );
        }
        let _ = writeln!(
            md,
            "\n| model | GPU vs CPU ΔE mean | ΔE p99 | coverage mismatches |\n| --- | ---: | ---: | ---: |"
        );
        let mut models: Vec<&String> = rows.iter().map(|r| &r.model).collect();
        models.dedup();
        for m in models {
            let g = |metric: &str| {
                rows.iter()
                    .find(|r| &r.model == m && r.metric == metric)
                    .map_or(f64::NAN, |r| r.value)
            };
            let _ = writeln!(
                md,
                "| {m} | {:.3} | {:.3} | {:.0} |",
                g("gpu_vs_cpu_de_mean"),
                g("gpu_vs_cpu_de_p99"),
                g("gpu_vs_cpu_coverage_mismatch")
            );
        }
        md
    }
}

#[cfg(all(test, feature = "gpu"))]
mod tests {
    #[test]
    fn quick_run_renders_matches_the_cpu_reference_and_measures_fps() {
        if !btf_gpu::test_support::gpu_or_skip() {
            return;
        }
        let (out, rows) = crate::runner::run_quick("gpu.toml");
        let get = |metric: &str| {
            rows.iter()
                .find(|r| r.metric == metric)
                .map(|r| r.value)
                .unwrap()
        };
        assert!(
            get("gpu_vs_cpu_de_mean") < 1.0,
            "{}",
            get("gpu_vs_cpu_de_mean")
        );
        assert!(
            get("gpu_vs_cpu_de_p99") < 5.0,
            "{}",
            get("gpu_vs_cpu_de_p99")
        );
        let fps: Vec<f64> = rows
            .iter()
            .filter(|r| r.metric == "fps")
            .map(|r| r.value)
            .collect();
        assert_eq!(fps.len(), 6);
        assert!(fps.iter().all(|f| f.is_finite() && *f > 0.0));
        assert!(out.join("gpu").join("pulli-sphere-light0.png").exists());
        assert!(
            out.join("gpu")
                .join("pulli-vase-light0-novdim.png")
                .exists()
        );
        let _ = std::fs::remove_dir_all(out);
    }
}
