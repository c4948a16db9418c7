//! `experiments convert IN OUT --format dfmf|fmf|utia-exr`: any model spec to a measured-BTF
//! file format another tool reads (issue: measured BTFs, item 2).
//!
//! IN is a built-in model (`button`, …), `mesh:PATH` (an OBJ tile), or a measured file or
//! folder (`ubo2014:PATH`, `ubo2003:PATH`, `utia:PATH`, or a bare path whose format is
//! detected). Synthetic inputs are rendered as rd's references are (exact visibility, S × S
//! samples per texel) at `--resolution` over `--views` × `--lights`; measured inputs are read
//! whole (or cropped with `--crop`, the nearest file directions to `--views` / `--lights` when
//! given). The writer is atomic: on any error nothing is left at OUT.

use anyhow::{Context, Result, bail};
use btf_core::{Btf, BtfShape, Direction, Sampling};
use btf_measured::{FactorOptions, LoadOptions, OutputFormat, Region, Selection};
use btf_synth::Scene;
use btf_synth::reference::{ReferenceParams, Visibility, reference_view};
use std::path::{Path, PathBuf};

/// Arguments of `experiments convert`.
#[derive(clap::Args)]
pub struct ConvertArgs {
    /// The input: a built-in model (button, isba, pulli, sponge), mesh:PATH, or a measured
    /// file or folder (ubo2014:PATH, ubo2003:PATH, utia:PATH, or a bare path: detected).
    input: String,
    /// The output: a `.btf` file (dfmf, fmf) or a folder (utia-exr).
    output: PathBuf,
    /// Output format: dfmf, fmf or utia-exr.
    #[arg(long)]
    format: String,
    /// Components per colour channel of the factorization (dfmf, fmf).
    #[arg(long, default_value_t = 16)]
    components: usize,
    /// Colour model of the factorization: 0 (RGB) or 11 (log-luminance + chroma, Bonn's).
    #[arg(long = "color-model", default_value_t = 11)]
    color_model: i32,
    /// N of a synthetic input: N × N texels.
    #[arg(long, default_value_t = 64)]
    resolution: usize,
    /// View sampling (synthetic input: rendered; measured input: the nearest file views;
    /// default: ubo81 for synthetic, all file views for measured).
    #[arg(long)]
    views: Option<Sampling>,
    /// Light sampling (as --views).
    #[arg(long)]
    lights: Option<Sampling>,
    /// S × S samples per texel of a synthetic input's reference.
    #[arg(long, default_value_t = 3)]
    spp: usize,
    /// Mesh resolution of a built-in model.
    #[arg(long = "mesh-resolution", default_value_t = 96)]
    mesh_resolution: usize,
    /// Crop X,Y,W,H of a measured input (texels, the project's frame: row 0 at the bottom).
    #[arg(long, value_parser = parse_crop)]
    crop: Option<[usize; 4]>,
}

fn parse_crop(text: &str) -> Result<[usize; 4], String> {
    let v: Vec<usize> = text
        .split(',')
        .map(|p| p.trim().parse::<usize>())
        .collect::<Result<_, _>>()
        .map_err(|_| format!("invalid crop {text:?} (expected X,Y,W,H in texels)"))?;
    <[usize; 4]>::try_from(v).map_err(|_| format!("invalid crop {text:?} (expected X,Y,W,H)"))
}

/// The values and directions to write.
struct Source {
    btf: Btf,
    views: Vec<Direction>,
    lights: Vec<Direction>,
}

/// Runs `experiments convert`.
pub fn run(args: &ConvertArgs) -> Result<()> {
    let format: OutputFormat = args.format.parse()?;
    let opts = FactorOptions::new(args.components, args.color_model)?;
    if args.output.exists() {
        bail!(
            "{}: output exists (expected a new path; convert never overwrites)",
            args.output.display()
        );
    }
    let source = match measured_path(&args.input) {
        Some((family, path)) => read_measured(args, family, &path)?,
        None => render_synthetic(args)?,
    };
    let extra = format.memory_bytes(source.btf.shape());
    const LIMIT: u64 = 2 << 30;
    if extra > LIMIT {
        bail!(
            "{}: the {} writer would hold {:.2} GB besides the input (expected at most 2 GB: \
             crop or subsample the input)",
            args.output.display(),
            args.format,
            extra as f64 / 1e9
        );
    }
    btf_measured::write_as(
        format,
        &args.output,
        &source.btf,
        &source.views,
        &source.lights,
        &opts,
    )
    .with_context(|| format!("cannot write {}", args.output.display()))?;
    eprintln!(
        "wrote {} ({} views × {} lights, {} × {} texels)",
        args.output.display(),
        source.views.len(),
        source.lights.len(),
        source.btf.shape().rows,
        source.btf.shape().cols
    );
    Ok(())
}

/// `(family, path)` of a measured input: a `family:` prefix, or a bare path that exists and
/// is not a built-in model's name (the family then detected).
fn measured_path(input: &str) -> Option<(Option<&'static str>, PathBuf)> {
    for family in ["ubo2014", "ubo2003", "utia"] {
        if let Some(rest) = input.strip_prefix(family).and_then(|r| r.strip_prefix(':')) {
            return Some((Some(family), PathBuf::from(rest)));
        }
    }
    let is_model = input.parse::<btf_meso::models::Model>().is_ok() || input.starts_with("mesh:");
    (!is_model && Path::new(input).exists()).then(|| (None, PathBuf::from(input)))
}

fn read_measured(args: &ConvertArgs, family: Option<&str>, path: &Path) -> Result<Source> {
    let mut src = match family {
        Some(f) => btf_measured::open_family(f, path)?,
        None => btf_measured::open(path)?,
    };
    let select = |s: &Option<Sampling>| s.clone().map_or(Selection::All, Selection::Nearest);
    let opts = LoadOptions {
        region: args.crop.map(|[x, y, width, height]| Region {
            x,
            y,
            width,
            height,
            step: 1,
        }),
        views: select(&args.views),
        lights: select(&args.lights),
        ..LoadOptions::default()
    };
    let plan = btf_measured::plan(src.info(), &opts).with_context(|| path.display().to_string())?;
    let loaded = btf_measured::load(src.as_mut(), &plan)?;
    Ok(Source {
        btf: loaded.btf,
        views: plan.view_directions,
        lights: plan.light_directions,
    })
}

fn render_synthetic(args: &ConvertArgs) -> Result<Source> {
    if args.crop.is_some() {
        bail!("--crop applies to measured input only (got {})", args.input);
    }
    crate::check_flag("resolution", args.resolution, 8..=1024)?;
    crate::check_flag("spp", args.spp, 1..=16)?;
    let spec = crate::runner::model_spec::ModelSpec::parse(&args.input, Path::new("."))
        .map_err(|e| anyhow::anyhow!("invalid input {:?}: {e}", args.input))?;
    let tile = spec.tile(&btf_meso::models::ModelParams {
        resolution: args.mesh_resolution,
        seed: 1,
    })?;
    let scene = Scene::new(&tile.mesh, tile.material.clone())?;
    let ubo81 = || "ubo81".parse::<Sampling>().expect("ubo81 is a sampling");
    let views = args.views.clone().unwrap_or_else(ubo81).directions();
    let lights = args.lights.clone().unwrap_or_else(ubo81).directions();
    let n = args.resolution;
    let params = ReferenceParams {
        resolution: n,
        samples_per_axis: args.spp,
        visibility: Visibility::Exact,
    };
    let mut btf = Btf::zeros_f16(BtfShape::new(views.len(), lights.len(), n, n)?)?;
    for (vi, &v) in views.iter().enumerate() {
        let r = reference_view(&scene, v, &lights, &params)?;
        crate::runner::rd::set_view(&mut btf, vi, &r.values, n)?;
        eprint!("\r  rendering {}: view {}/{}", spec, vi + 1, views.len());
    }
    eprintln!();
    Ok(Source { btf, views, lights })
}
