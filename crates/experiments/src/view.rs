//! `experiments view`: the interactive viewer of the GPU decoder, and `experiments fit`: its
//! stored input.
//!
//! The viewer runs, per model, exactly the `gpu` experiment's pipeline
//! ([`crate::runner::gpu::fit`]: reference setup → Flat-BTF → `normal-diffuse` fit → packed
//! VDIM) at the `gpu` experiment's paper settings (views `grid:4x8@60`, lights `ubo81`, VDIM
//! `grid:8x16@80` with 1 × 1 samples, mesh resolution 96, seed 1) and the chosen N = M
//! (`--resolution`), and renders it as the experiment does (btf-gpu, same camera, light and
//! tiling). Models are fitted when first shown (progress on stdout) and kept.
//! `experiments fit --out FILE` writes what the viewer needs (the `normal-diffuse` stream and
//! the packed VDIM with R), so `view --stream FILE` starts at once.
//!
//! Stream file (`.fbview`, little-endian): magic `FBVW`, u32 version 1, block model name
//! (UTF-8), u32 N, block `normal-diffuse` stream (its own container and CRC), u32 P, u32 A,
//! u64 θmax (f64 bits, rad), f32 texels `N (A + 1) × N P × 3`, u64 R (f64 bits, `N² × 2`),
//! u32 CRC-32 of everything before it.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use btf_codec::stream::{ByteReader, ByteWriter, crc32};
use btf_core::Sampling;
use btf_gpu::window::{Materials, ViewerOptions};
use btf_gpu::{FIGURE_MESHES, FlatMaterial, RenderSettings, VdimFormat, VdimTexture};
use btf_meso::models::Model;
use btf_synth::packed::PackedVdim;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

use crate::runner::gpu::{Gpu, fit, flat_material};
use crate::runner::model_spec::ModelSpec;
use crate::runner::rows::Row;
use crate::runner::schema::{ExperimentConfig, Parameterization, Plan, Scale};

/// The meshes of `--mesh`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum MeshName {
    /// The unit sphere.
    Sphere,
    /// The vase.
    Vase,
    /// The bottle.
    Bottle,
}

/// `experiments view`.
#[derive(Debug, clap::Args)]
#[command(
    after_help = "Keys: V VDIM on/off, S sub-texel offset on/off, M next mesh, \
N/B next/previous model, 1-9 model k, P screenshot, Esc/Q quit. Left drag orbits the camera, \
right drag moves the light. The title shows the model, mesh, settings and frames per second."
)]
pub struct ViewArgs {
    /// Model to fit and show first: button, isba, pulli, sponge or mesh:PATH (the built-in
    /// models are one key away).
    #[arg(long, conflicts_with = "stream")]
    pub model: Option<String>,
    /// Show a stored fit (`experiments fit --out FILE`) instead of fitting.
    #[arg(long, value_name = "FILE")]
    pub stream: Option<PathBuf>,
    /// The mesh shown first.
    #[arg(long, value_enum, default_value = "sphere")]
    pub mesh: MeshName,
    /// BTF and Flat-BTF resolution N = M of the fits (8..=1024).
    #[arg(long, default_value_t = 64)]
    pub resolution: usize,
    /// Window width and height in pixels.
    #[arg(long, default_value_t = 800)]
    pub size: u32,
    /// Write the screenshots (P, and the last frame with --exit-after-frames) here (PNG).
    #[arg(long, value_name = "FILE")]
    pub screenshot: Option<PathBuf>,
    /// Close the window after this many frames (and print the frame rate).
    #[arg(long, value_name = "K")]
    pub exit_after_frames: Option<u64>,
    /// Keys applied before the first frame, e.g. `v` to start with the VDIM off.
    #[arg(long, default_value = "")]
    pub keys: String,
    /// Wait for vertical sync (default: draw as fast as the window allows).
    #[arg(long)]
    pub vsync: bool,
}

/// `experiments fit`.
#[derive(Debug, clap::Args)]
pub struct FitArgs {
    /// Model: button, isba, pulli, sponge or mesh:PATH.
    #[arg(long)]
    pub model: String,
    /// BTF and Flat-BTF resolution N = M (8..=1024).
    #[arg(long, default_value_t = 64)]
    pub resolution: usize,
    /// The stream file to write (read by `experiments view --stream FILE`).
    #[arg(long, value_name = "FILE")]
    pub out: PathBuf,
}

/// The `gpu` experiment's paper settings with `resolution` for N and M.
pub fn viewer_plan(models: Vec<ModelSpec>, resolution: usize) -> Result<(Gpu, Plan)> {
    if !(8..=1024).contains(&resolution) {
        bail!("invalid resolution {resolution} (expected 8..=1024)");
    }
    let grid = |s: &str| Sampling::parse(s).map_err(|e| anyhow::anyhow!("{s}: {e}"));
    let cfg = Gpu {
        vdim_spp: 1,
        frames: 200,
        image_size: 800,
        packed: grid("grid:8x16@80")?,
    };
    let plan = Plan {
        file: PathBuf::from("view"),
        name: "view".into(),
        models,
        seed: 1,
        mesh_resolution: 96,
        resolution,
        flat_resolution: resolution,
        views: grid("grid:4x8@60")?,
        lights: grid("ubo81")?,
        spp: 1,
        parameterization: Parameterization::Mvc,
        scale: Scale::Paper,
        experiment: ExperimentConfig::Gpu(cfg.clone()),
    };
    Ok((cfg, plan))
}

/// Parses a model spec (relative paths against the working directory).
fn model_spec(spec: &str) -> Result<ModelSpec> {
    ModelSpec::parse(spec, Path::new(".")).map_err(|e| anyhow::anyhow!("--model {e}"))
}

/// Fits `model` at `resolution` with progress on stdout (stage lines) and stderr (bar).
fn fit_model(model: &ModelSpec, resolution: usize) -> Result<crate::runner::gpu::Fitted> {
    let (cfg, plan) = viewer_plan(vec![model.clone()], resolution)?;
    println!(
        "{model}: fitting at N = M = {resolution} (Flat-BTF at {} views x {} lights, \
         normal-diffuse, packed VDIM {}) ...",
        plan.views.len(),
        plan.lights.len(),
        cfg.packed
    );
    let bar = ProgressBar::with_draw_target(Some(0), ProgressDrawTarget::stderr()).with_style(
        ProgressStyle::with_template("  {prefix:<8} [{bar:30}] {pos}/{len} {msg} {elapsed}")
            .map_err(|e| anyhow::anyhow!("{e}"))?
            .progress_chars("=> "),
    );
    bar.set_prefix(model.to_string());
    let mut rows: Vec<Row> = Vec::new();
    let fitted = fit(&cfg, &plan, model, &mut rows, &bar)?;
    bar.finish_and_clear();
    let stages: Vec<String> = rows
        .iter()
        .filter(|r| r.metric == "seconds")
        .map(|r| format!("{} {:.2} s", r.setting.get("stage").unwrap_or("?"), r.value))
        .collect();
    println!(
        "{model}: fitted ({}); normal-diffuse stream {} bytes",
        stages.join(", "),
        fitted.stream.len()
    );
    Ok(fitted)
}

/// `experiments fit`: fits and writes the stream file.
pub fn run_fit(args: &FitArgs) -> Result<()> {
    let model = model_spec(&args.model)?;
    viewer_plan(vec![model.clone()], args.resolution)?;
    let f = fit_model(&model, args.resolution)?;
    let bytes = write_stream(
        &model.to_string(),
        args.resolution,
        &f.stream,
        &f.packed,
        &f.reference,
    );
    let tmp = args.out.with_extension("fbview.tmp");
    std::fs::write(&tmp, &bytes)
        .and_then(|()| std::fs::rename(&tmp, &args.out))
        .with_context(|| format!("cannot write {}", args.out.display()))?;
    println!("wrote {} ({} bytes)", args.out.display(), bytes.len());
    Ok(())
}

const MAGIC: &[u8; 4] = b"FBVW";

/// The stream file's bytes.
pub fn write_stream(
    model: &str,
    resolution: usize,
    stream: &[u8],
    packed: &PackedVdim,
    reference: &[[f64; 2]],
) -> Vec<u8> {
    let mut w = ByteWriter::new();
    w.bytes(MAGIC);
    w.u32(1);
    w.block(model.as_bytes());
    w.u32(resolution as u32);
    w.block(stream);
    w.u32(packed.rows as u32);
    w.u32(packed.azimuths as u32);
    w.u64(packed.theta_max.to_bits());
    let texels: Vec<f32> = packed.texels.iter().flatten().copied().collect();
    w.f32s(&texels);
    for r in reference.iter().flatten() {
        w.u64(r.to_bits());
    }
    let mut bytes = w.into_bytes();
    let crc = crc32(&bytes);
    bytes.extend_from_slice(&crc.to_le_bytes());
    bytes
}

/// A stored fit: model name, N, the decoder's material and VDIM.
#[derive(Debug, Clone)]
pub struct Stored {
    /// The model's name.
    pub model: String,
    /// N (= M).
    pub resolution: usize,
    /// The decoder's material.
    pub material: FlatMaterial,
    /// The decoder's VDIM.
    pub vdim: VdimTexture,
}

/// Reads a stream file; errors name the file and what is wrong.
pub fn read_stream(path: &Path) -> Result<Stored> {
    let bytes = std::fs::read(path)
        .with_context(|| format!("cannot read the viewer stream {}", path.display()))?;
    parse_stream(&bytes).with_context(|| {
        format!(
            "{}: not a viewer stream of `experiments fit`",
            path.display()
        )
    })
}

fn parse_stream(bytes: &[u8]) -> Result<Stored> {
    if bytes.len() < 8 || &bytes[..4] != MAGIC {
        bail!("bad magic (expected FBVW)");
    }
    let (body, crc) = bytes.split_at(bytes.len() - 4);
    let crc = u32::from_le_bytes([crc[0], crc[1], crc[2], crc[3]]);
    if crc32(body) != crc {
        bail!("CRC mismatch (the file is damaged)");
    }
    let mut r = ByteReader::new(&body[4..]);
    let version = r.u32("version")?;
    if version != 1 {
        bail!("version {version} (expected 1)");
    }
    let model = String::from_utf8_lossy(r.block("model name")?).into_owned();
    let n = r.u32_in("resolution", 8..=1024)? as usize;
    let stream = r.block("normal-diffuse stream")?;
    let rows = r.u32_in("packed rows", 2..=1024)? as usize;
    let azimuths = r.u32_in("packed azimuths", 1..=1024)? as usize;
    let theta_max = f64::from_bits(r.u64("theta max")?);
    let (width, height) = PackedVdim::size(n, rows, azimuths);
    let texels = r.f32s(width * height * 3, "packed texels")?;
    let mut reference = Vec::with_capacity(n * n);
    for _ in 0..n * n {
        let a = f64::from_bits(r.u64("reference map")?);
        let b = f64::from_bits(r.u64("reference map")?);
        if !(a.is_finite() && b.is_finite()) {
            bail!("non-finite reference map value");
        }
        reference.push([a, b]);
    }
    r.finish("viewer stream")?;
    let texels = texels.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect();
    let packed = PackedVdim::new(n, rows, azimuths, theta_max, texels);
    let vdim = VdimTexture::new(&packed, &reference, VdimFormat::Rgba16Float)?;
    let maps = codec_normal_diffuse::maps(stream)?;
    let material = flat_material(&maps)?;
    Ok(Stored {
        model,
        resolution: n,
        material,
        vdim,
    })
}

/// The viewer's materials: optionally a stored fit first, then the built-in models (and a
/// `mesh:` model if one was asked for), fitted on first use.
struct Catalogue {
    stored: Option<Stored>,
    models: Vec<ModelSpec>,
    resolution: usize,
}

impl Materials for Catalogue {
    fn names(&self) -> Vec<String> {
        let stored = self.stored.iter().map(|s| format!("{} (stored)", s.model));
        stored
            .chain(self.models.iter().map(|m| m.to_string()))
            .collect()
    }

    fn load(&mut self, index: usize) -> std::result::Result<(FlatMaterial, VdimTexture), String> {
        let index = match (&self.stored, index) {
            (Some(s), 0) => return Ok((s.material.clone(), s.vdim.clone())),
            (Some(_), k) => k - 1,
            (None, k) => k,
        };
        let model = self
            .models
            .get(index)
            .ok_or_else(|| format!("no model {index}"))?;
        let f = fit_model(model, self.resolution).map_err(|e| crate::one_line(&e))?;
        Ok((f.material, f.vdim))
    }
}

/// `experiments view`.
pub fn run_view(args: &ViewArgs) -> Result<()> {
    if let Some(k) = args.exit_after_frames
        && k == 0
    {
        bail!("invalid --exit-after-frames 0 (expected >= 1)");
    }
    crate::check_flag("size", args.size as usize, 16..=8192)?;
    let mut models: Vec<ModelSpec> = Model::ALL.into_iter().map(ModelSpec::Builtin).collect();
    let (stored, first) = match (&args.stream, &args.model) {
        (Some(path), _) => (Some(read_stream(path)?), 0),
        (None, spec) => {
            let spec = model_spec(spec.as_deref().unwrap_or("pulli"))?;
            let k = match models.iter().position(|m| *m == spec) {
                Some(k) => k,
                None => {
                    models.push(spec);
                    models.len() - 1
                }
            };
            (None, k)
        }
    };
    let resolution = stored.as_ref().map_or(args.resolution, |s| s.resolution);
    viewer_plan(Vec::new(), resolution)?;
    let options = ViewerOptions {
        width: args.size,
        height: args.size,
        settings: viewer_settings(args.size)?,
        material: first,
        mesh: args.mesh as usize,
        keys: args.keys.clone(),
        screenshot: args.screenshot.clone(),
        exit_after_frames: args.exit_after_frames,
        vsync: args.vsync,
    };
    debug_assert_eq!(FIGURE_MESHES[MeshName::Bottle as usize], "bottle");
    let mut catalogue = Catalogue {
        stored,
        models,
        resolution,
    };
    let report = btf_gpu::window::run(options, &mut catalogue).map_err(|e| anyhow::anyhow!(e))?;
    println!(
        "viewer: {} frames, {:.1} fps (frames 2..{}), {}, surface {}; last title: {}",
        report.frames, report.fps, report.frames, report.adapter, report.surface, report.title
    );
    Ok(())
}

/// The first frame's settings of a `size × size` window: the `gpu` experiment's figure
/// settings (camera, tiling, first light, VDIM on), so a screenshot compares with them.
pub fn viewer_settings(size: u32) -> Result<RenderSettings> {
    let (mut cfg, _) = viewer_plan(Vec::new(), 64)?;
    cfg.image_size = size as usize;
    Ok(crate::runner::gpu::settings(
        &cfg,
        crate::runner::gpu::LIGHTS[0],
        true,
    ))
}
