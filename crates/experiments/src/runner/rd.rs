//! `rd`: rate–distortion of every codec on BTF input against Flat-BTF + VDIM input (the step
//! the report leaves open: "feed this improved dataset to some standard BTF compression
//! techniques").
//!
//! Per model: the reference BTF (f16), then [`btf_synth::flat_pipeline::prepare`]: the
//! parallax side information chosen by the file's `parallax` key (default `auto`: the
//! cheapest mode whose VDIM is within mean 0.1 / p99 1 texel of the exact one), the push-pull
//! filled Flat-BTF (f16) and mask built from the tile the decoder sees, and the decoder opened
//! from the side information alone. Then for every codec setting and representation: encode
//! (timed), decode view by view (timed; for `fbtf-vdim` this includes re-filling the masked
//! values by push-pull from the decoder's mask), reconstruct through the decoder's VDIM, and
//! compare with the reference in CIELAB, streamed over views.
//!
//! With `flat_fit = K` the Flat-BTF is fitted view by view to the reference through the decoder
//! before any codec sees it (K CIELAB-weighted least-squares steps; stage row `flat_fit`, rows
//! `flat_fit_rms_before` / `flat_fit_rms_after` with setting `flat_fit=K`).
//!
//! With `flat_shading = "geometric"` (after any fit) the codecs are given the Flat-BTF divided
//! by the geometric term `max(0, n·l) · lit` that the decoder computes from the parallax side
//! information ([`btf_synth::shading`]: for a Lambertian the albedo), and every decoded view is
//! multiplied by it before the re-fill; no byte is added. Stage row `flat_shading`, row
//! `shading_decode_seconds` (setting `flat_shading=geometric`; also counted in
//! `side_decode_seconds`). Needs a parallax mode with geometry (not `sampled`).
//!
//! Rows: per model one `fbtf-vdim` row set with an empty codec and setting `parallax=MODE`
//! (the mode chosen): `side_bytes` (everything the decoder reads besides the codec stream),
//! `vdim_err_mean` / `vdim_err_p99` (texels of N, against the exact VDIMs of the tile) and
//! `side_decode_seconds` (opening the side information: for geometric modes the whole rebuild).
//! `bytes` of every `fbtf-vdim` point is the codec stream plus `side_bytes`; `codec_bytes` the
//! codec's part; the baseline `raw8_bytes` is views · lights · N² · 3 (8-bit RGB).
//!
//! Errors of every point and of the floor: `de_mean`, `de_max`, `de_var` (ΔE76) and `psnr`
//! over every value; `de2000_mean`, `ssim` and `flip` on `image_slices` scored slices
//! ([`super::slice_metrics`], the metrics papers report).
//!

use super::figures::Canvas;
use super::model_spec::{MeasuredModel, ModelSpec};
use super::rd_inputs::{self, Data};
use super::rows::{Row, Setting};
use super::schema::{CodecSpec, Plan, Representation, Target};
use super::setup::{ModelSetup, exact_reference, setup};
use super::slice_metrics::{self, SlicePair, SliceScores};
use super::{Experiment, Job, JobContext, JobPoint, base_cost};
use anyhow::{Context, Result};
use btf_codec::{DynCodec, EncodeInput, view_len};
use btf_core::{Btf, BtfShape, Direction, Image, Rgb};
use btf_synth::flat_pipeline::{ParallaxConfig, Prepared, TileInput, prepare};
use btf_synth::parallax::ParallaxMode;
use btf_synth::pipeline::{ViewError, compare_lab};
use btf_synth::reference::reference_view;
use btf_synth::shading::FlatShading;
use btf_synth::vdim::{VdimParams, vdim_view};
use btf_synth::vdim_store;
use indicatif::ProgressBar;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;
use std::time::Instant;

/// The rate–distortion experiment.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Rd {
    /// Samples per axis of the VDIMs (default 2, quick 1).
    pub vdim_spp: usize,
    /// How the VDIMs are stored (`vdim_reference`, `vdim_bits`).
    #[serde(serialize_with = "storage_fields")]
    pub vdim: vdim_store::VdimStorage,
    /// The codecs (`[[codecs]]`), each with its sweep.
    pub codecs: Vec<CodecSpec>,
    /// How the parallax side information is coded (`parallax`, default `auto`).
    #[serde(serialize_with = "as_name")]
    pub parallax: ParallaxMode,
    /// `sampled` parallax: the sampling the VDIM is stored at (`vdim_views`, default: the
    /// experiment's views; otherwise the decoder interpolates it at them, report §3.4).
    pub vdim_views: Option<btf_core::Sampling>,
    /// `parallax = "estimated"`: the heights estimated from the reference BTF alone
    /// (photometric stereo of the top view, Frankot–Chellappa, the constant and a refinement
    /// from the oblique views; `btf_synth::from_data`), coded as a height map, and the
    /// Flat-BTF looked up in the BTF through them: the preconditioning without geometry.
    /// Height-field tiles with a θ = 0 view only. Not serialized when false, so that plans
    /// without it keep their fingerprints.
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub heights_from_data: bool,
    /// Slices scored with ΔE2000, SSIM and ꟻLIP per point (`image_slices`, default 64; 0:
    /// none, the three metrics are NaN).
    pub image_slices: usize,
    /// Least-squares steps fitting the Flat-BTF to the reference through the decoder before
    /// any codec sees it (`flat_fit`, default 0: the point-shaded Flat-BTF;
    /// [`btf_synth::flat_pipeline::FlatDecoder::fit_view`]). Not serialized when 0, so that
    /// plans without it keep their fingerprints.
    #[serde(skip_serializing_if = "super::is_zero")]
    pub flat_fit: usize,
    /// `flat_shading = "geometric"`: the codecs are given the Flat-BTF divided by the
    /// geometric term the decoder computes from the parallax side information
    /// ([`btf_synth::shading`]), and decoded views are multiplied by it. Not serialized when
    /// `none`, so that plans without it keep their fingerprints.
    #[serde(
        skip_serializing_if = "FlatShading::is_none",
        serialize_with = "shading_name"
    )]
    pub flat_shading: FlatShading,
}

fn shading_name<S: serde::Serializer>(m: &FlatShading, s: S) -> Result<S::Ok, S::Error> {
    s.serialize_str(m.name())
}

fn as_name<S: serde::Serializer>(m: &ParallaxMode, s: S) -> Result<S::Ok, S::Error> {
    s.serialize_str(m.name())
}

fn storage_fields<S: serde::Serializer>(
    v: &vdim_store::VdimStorage,
    s: S,
) -> Result<S::Ok, S::Error> {
    use serde::Serialize as _;
    let reference = match v.reference {
        vdim_store::ReferencePrecision::F16 => "f16",
        vdim_store::ReferencePrecision::U16 => "u16",
    };
    (reference, v.delta_bits).serialize(s)
}

/// One evaluated point.
struct Point {
    codec_bytes: usize,
    encode_s: f64,
    decode_s: f64,
    error: ViewError,
    mse: f64,
    slices: SliceScores,
}

fn view_rgb(b: &Btf, v: usize) -> Vec<Rgb> {
    b.view_f32(v)
        .chunks_exact(3)
        .map(|c| [c[0], c[1], c[2]])
        .collect()
}

/// Stores view `v` (`lights · size²` values, light-major) into `b`, slice by slice.
pub(crate) fn set_view(b: &mut Btf, v: usize, values: &[Rgb], size: usize) -> Result<()> {
    for l in 0..b.shape().lights {
        let img = Image::from_data(
            size,
            size,
            values[l * size * size..(l + 1) * size * size].to_vec(),
        )?;
        b.set_slice(v, l, &img)?;
    }
    Ok(())
}

/// The view and light directions of a model: a measured BTF's file directions, else the plan's.
fn directions(plan: &Plan, model: &ModelSpec) -> (Vec<Direction>, Vec<Direction>) {
    match model.measured() {
        Some(m) => m.directions(),
        None => (plan.views.directions(), plan.lights.directions()),
    }
}

/// A measured model's inputs: its values, and with a height map (`height_scale`) the
/// Flat-BTF looked up in them through its heights (not periodic: texels whose lookup leaves
/// the crop are masked; the side information is the sampled VDIM with that mask).
fn build_measured(
    cfg: &Rd,
    plan: &Plan,
    job: &Job,
    m: &MeasuredModel,
    bar: &ProgressBar,
) -> Result<Data> {
    bar.set_message(format!("reading {}", m.spec));
    let clock = Instant::now();
    let btf = m.read().map_err(anyhow::Error::msg)?;
    let mut rows = vec![stage_row(plan, job, "btf", "read", clock)];
    let (views, lights) = m.directions();
    let prepared = match m.height_map()? {
        None => None,
        Some(heights) => {
            bar.set_message("Flat-BTF from the measured heights");
            let clock = Instant::now();
            let params = btf_synth::from_data::FromBtfParams {
                vdim_samples: cfg.vdim_spp,
                periodic: false,
                storage: cfg.vdim,
                ..Default::default()
            };
            let mut p = btf_synth::from_data::prepare_from_btf(
                &btf, &views, &lights, &heights, &params, None,
            )
            .with_context(|| format!("{}: the Flat-BTF from its height map", m.spec))?;
            rows.push(stage_row(plan, job, "fbtf-vdim", "flat_btf", clock));
            fit_flat(cfg, plan, job, &mut p, &btf, &mut rows, bar)?;
            Some(p)
        }
    };
    Ok(Data::new((views, lights), btf, prepared, rows))
}

fn build(cfg: &Rd, plan: &Plan, job: &Job, bar: &ProgressBar) -> Result<Data> {
    if let Some(m) = job.model.measured() {
        return build_measured(cfg, plan, job, m, bar);
    }
    let mut build_rows = Vec::new();
    let rows = &mut build_rows;
    let s = setup(plan, &job.model, rows)?;
    let n = plan.resolution;
    let views = plan.views.directions();
    let lights = plan.lights.directions();
    let vparams = VdimParams {
        resolution: n,
        samples_per_axis: cfg.vdim_spp,
    };
    let rparams = exact_reference(plan);
    let mut btf = Btf::zeros_f16(BtfShape::new(views.len(), lights.len(), n, n)?)?;
    bar.set_length(views.len() as u64);
    bar.set_message("reference");
    let clock = Instant::now();
    for (vi, &v) in views.iter().enumerate() {
        let reference = reference_view(&s.scene, v, &lights, &rparams)?;
        set_view(&mut btf, vi, &reference.values, n)?;
        bar.inc(1);
    }
    rows.push(stage_row(plan, job, "btf", "reference", clock));
    if cfg.heights_from_data {
        let mut prepared =
            prepare_estimated(cfg, plan, job, &s, (&btf, &views, &lights), rows, bar)?;
        fit_flat(cfg, plan, job, &mut prepared, &btf, rows, bar)?;
        normalize_shading(cfg, plan, job, &mut prepared, &lights, rows, bar)?;
        return Ok(Data::new((views, lights), btf, Some(prepared), build_rows));
    }
    bar.set_message("Flat-BTF and parallax side information");
    let clock = Instant::now();
    let tile = TileInput {
        mesh: &s.tile.mesh,
        material: &s.tile.material,
        scene: &s.scene,
        gi: &s.gi,
        uv: &s.param.uv,
    };
    let config = ParallaxConfig {
        mode: cfg.parallax,
        storage: cfg.vdim,
        sampled_views: cfg.vdim_views.as_ref().map(|s| s.directions()),
        parameterization: plan.parameterization.method(),
        ..ParallaxConfig::default()
    };
    let mut prepared = prepare(tile, &views, &lights, vparams, &config)?;
    rows.push(stage_row(plan, job, "fbtf-vdim", "flat_btf", clock));
    fit_flat(cfg, plan, job, &mut prepared, &btf, rows, bar)?;
    normalize_shading(cfg, plan, job, &mut prepared, &lights, rows, bar)?;
    Ok(Data::new((views, lights), btf, Some(prepared), build_rows))
}

/// `flat_fit = K`: the Flat-BTF fitted view by view to the reference through the decoder
/// (K least-squares steps, [`btf_synth::flat_pipeline::FlatDecoder::fit_view`]), with a
/// stage row `flat_fit` and the residual RMS over all views before and after
/// (`flat_fit_rms_before`, `flat_fit_rms_after`: the CIELAB-weighted RMS of the fit). Nothing
/// when K = 0.
fn fit_flat(
    cfg: &Rd,
    plan: &Plan,
    job: &Job,
    p: &mut Prepared,
    btf: &Btf,
    rows: &mut Vec<Row>,
    bar: &ProgressBar,
) -> Result<()> {
    if cfg.flat_fit == 0 {
        return Ok(());
    }
    bar.set_message("Flat-BTF fitted to the reference");
    let clock = Instant::now();
    let m = p.fbtf.shape().rows;
    let (mut before, mut after) = (0.0f64, 0.0f64);
    for v in 0..p.fbtf.shape().views {
        let mut values = view_rgb(&p.fbtf, v);
        let reference = view_rgb(btf, v);
        let [b, a] = p
            .decoder
            .fit_view(v, &mut values, &reference, cfg.flat_fit)
            .with_context(|| format!("fitting view {v} of the Flat-BTF"))?;
        before += b * b;
        after += a * a;
        set_view(&mut p.fbtf, v, &values, m)?;
    }
    let views = p.fbtf.shape().views.max(1) as f64;
    rows.push(stage_row(plan, job, "fbtf-vdim", "flat_fit", clock));
    for (metric, value) in [
        ("flat_fit_rms_before", (before / views).sqrt()),
        ("flat_fit_rms_after", (after / views).sqrt()),
    ] {
        rows.push(row(
            plan,
            job,
            "fbtf-vdim",
            "",
            Setting::of("flat_fit", cfg.flat_fit),
            metric,
            value,
        ));
    }
    Ok(())
}

/// `flat_shading = "geometric"`: the Flat-BTF divided by the decoder's geometric term
/// ([`Prepared::normalize_shading`]), with a stage row `flat_shading` and a row
/// `shading_decode_seconds` (the term's time at the decoder, also added to
/// `side_decode_seconds`). Nothing for `none`.
fn normalize_shading(
    cfg: &Rd,
    plan: &Plan,
    job: &Job,
    p: &mut Prepared,
    lights: &[Direction],
    rows: &mut Vec<Row>,
    bar: &ProgressBar,
) -> Result<()> {
    if cfg.flat_shading.is_none() {
        return Ok(());
    }
    bar.set_message("Flat-BTF divided by the geometric term");
    let clock = Instant::now();
    let seconds = p
        .normalize_shading(lights)
        .with_context(|| format!("{}: flat_shading = \"geometric\"", job.model))?;
    p.side_decode_seconds += seconds;
    rows.push(stage_row(plan, job, "fbtf-vdim", "flat_shading", clock));
    rows.push(row(
        plan,
        job,
        "fbtf-vdim",
        "",
        Setting::of("flat_shading", cfg.flat_shading.name()),
        "shading_decode_seconds",
        seconds,
    ));
    Ok(())
}

/// `parallax = "estimated"`: the Flat-BTF + VDIM from the reference BTF and heights
/// estimated from it; the true tile only gives the exact VDIMs the error is measured against,
/// the true heights (row `height_rms`, tile units) and the true geometry filed under the
/// estimated tile's own parameterization (rows `vdim_own_err_mean` / `vdim_own_err_p99`,
/// texels of N: the lookup error without the difference of the two parameterizations).
fn prepare_estimated(
    cfg: &Rd,
    plan: &Plan,
    job: &Job,
    s: &ModelSetup,
    (btf, views, lights): (&Btf, &[Direction], &[Direction]),
    rows: &mut Vec<Row>,
    bar: &ProgressBar,
) -> Result<Prepared> {
    use btf_synth::from_data::{
        EstimateParams, FromBtfParams, HeightMap, RefineParams, estimate_heights, prepare_from_btf,
        vdim_error_in_own_parameterization,
    };
    bar.set_message("heights from the BTF");
    let clock = Instant::now();
    let params = EstimateParams {
        refine: Some(RefineParams::default()),
        ..EstimateParams::default()
    };
    let est = estimate_heights(btf, views, lights, &params).with_context(|| {
        format!(
            "{}: heights from the BTF (parallax = \"estimated\")",
            job.model
        )
    })?;
    rows.push(stage_row(plan, job, "fbtf-vdim", "estimate_heights", clock));
    let truth = HeightMap::of_scene(&s.scene, plan.resolution)?;
    let (rms, _) = truth.rms_difference(&est.heights)?;
    let setting = Setting::of("parallax", "estimated");
    let side_row =
        |metric: &str, value: f64| row(plan, job, "fbtf-vdim", "", setting.clone(), metric, value);
    rows.push(side_row("height_rms", rms));
    bar.set_message("Flat-BTF from the BTF");
    let clock = Instant::now();
    let vparams = VdimParams {
        resolution: plan.resolution,
        samples_per_axis: cfg.vdim_spp,
    };
    let exact = views
        .iter()
        .map(|&v| vdim_view(&s.scene, &s.param.uv, v, &vparams))
        .collect::<Result<Vec<_>, _>>()?;
    let from = FromBtfParams {
        flat_resolution: plan.flat_resolution,
        vdim_samples: cfg.vdim_spp,
        parameterization: plan
            .parameterization
            .method()
            .unwrap_or(btf_param::ParamMethod::Mvc),
        storage: cfg.vdim,
        ..FromBtfParams::default()
    };
    let prepared = prepare_from_btf(btf, views, lights, &est.heights, &from, Some(&exact))?;
    rows.push(stage_row(plan, job, "fbtf-vdim", "flat_btf", clock));
    // The parameterizations of the true and the estimated tile differ; this error leaves the
    // difference out (the true geometry filed under the decoder's parameterization).
    let (own_mean, own_p99) =
        vdim_error_in_own_parameterization(&s.scene, &prepared.decoder, views, &vparams)?;
    rows.push(side_row("vdim_own_err_mean", own_mean));
    rows.push(side_row("vdim_own_err_p99", own_p99));
    Ok(prepared)
}

fn row(
    plan: &Plan,
    job: &Job,
    representation: &str,
    codec: &str,
    setting: Setting,
    metric: &str,
    value: f64,
) -> Row {
    Row::new(
        plan.kind(),
        &job.model.to_string(),
        representation,
        codec,
        setting,
        metric,
        value,
    )
}

/// What [`measure`] found for one decoded input.
struct Measured {
    /// Decoding (and, for Flat-BTF input, re-filling) every view.
    decode_s: f64,
    /// ΔE76 over every value.
    error: ViewError,
    /// Mean squared error over every value (linear RGB).
    mse: f64,
    /// ΔE2000, SSIM and ꟻLIP on the plan's scored slices.
    slices: SliceScores,
}

/// The row of a build stage's time since `clock`.
fn stage_row(plan: &Plan, job: &Job, representation: &str, stage: &str, clock: Instant) -> Row {
    let secs = clock.elapsed().as_secs_f64();
    row(
        plan,
        job,
        representation,
        "",
        Setting::of("stage", stage),
        "seconds",
        secs,
    )
}

/// Decodes `decode(v)` for every view, re-fills and reconstructs through the VDIM for
/// Flat-BTF input (the decode side, timed with decoding), and compares with the reference:
/// ΔE76 and squared error over every value, streamed over views, and the image metrics on
/// the slices `scored` (view-major; see [`slice_metrics`](super::slice_metrics)).
fn measure(
    d: &Data,
    rep: Representation,
    scored: &[(usize, usize)],
    mut decode: impl FnMut(usize, &mut [f32]) -> Result<()>,
) -> Result<Measured> {
    let flat = match rep {
        Representation::Btf => None,
        Representation::FbtfVdim => Some(d.flat()?),
    };
    let shape = flat.map_or(d.btf.shape(), |p| p.fbtf.shape());
    // Every view's buffers are reused: fresh ones of a paper-scale view (64 MB each) cost a
    // fifth of a point's time in page faults (perf, BENCHMARKS.md).
    let mut buf = vec![0.0f32; view_len(shape)];
    let texels = d.n * d.n;
    let mut recon_buf = vec![[0.0f32; 3]; flat.map_or(0, |_| d.lights.len() * texels)];
    let mut reference = vec![0.0f32; view_len(d.btf.shape())];
    let (mut decode_s, mut total, mut se, mut count) = (0.0, ViewError::empty(), 0.0f64, 0usize);
    let mut pairs = Vec::with_capacity(scored.len());
    for v in 0..d.views.len() {
        let clock = Instant::now();
        decode(v, &mut buf)?;
        let decoded = buf.as_chunks_mut::<3>().0;
        if let Some(p) = flat {
            p.decoder.finish(v, decoded)?;
        }
        decode_s += clock.elapsed().as_secs_f64();
        let recon: &[Rgb] = match flat {
            None => decoded,
            Some(p) => {
                p.decoder.reconstruct_into(v, decoded, &mut recon_buf)?;
                &recon_buf
            }
        };
        total.merge(&compare_lab(d.view_lab(v), recon, None)?);
        d.btf.read_f32(v * reference.len(), &mut reference);
        se += squared_error(&reference, recon.as_flattened());
        count += 3 * recon.len();
        for &(_, l) in scored.iter().filter(|s| s.0 == v) {
            let slice = l * texels..(l + 1) * texels;
            pairs.push(SlicePair {
                reference: reference[3 * slice.start..3 * slice.end]
                    .as_chunks::<3>()
                    .0
                    .to_vec(),
                recon: recon[slice].to_vec(),
            });
        }
    }
    Ok(Measured {
        decode_s,
        error: total,
        mse: se / count.max(1) as f64,
        slices: slice_metrics::score(&pairs, d.n)?,
    })
}

/// Σ (a − b)² over two equally long value slices, rayon-parallel, in f64.
fn squared_error(a: &[f32], b: &[f32]) -> f64 {
    use rayon::prelude::*;
    a.par_chunks(1 << 14)
        .zip(b.par_chunks(1 << 14))
        .map(|(x, y)| {
            x.iter()
                .zip(y)
                .map(|(p, q)| f64::from(p - q).powi(2))
                .sum::<f64>()
        })
        .sum()
}

fn evaluate(
    d: &Data,
    codec: &dyn DynCodec,
    rep: Representation,
    seed: u64,
    scored: &[(usize, usize)],
) -> Result<Point> {
    let input = match rep {
        Representation::Btf => EncodeInput::new(&d.btf, &d.views, &d.lights)?,
        Representation::FbtfVdim => {
            let p = d.flat()?;
            EncodeInput::new(&p.fbtf, &d.views, &d.lights)?.with_mask(&p.mask)?
        }
    }
    .with_seed(seed);
    let clock = Instant::now();
    let stream = codec.encode(&input)?;
    let encode_s = clock.elapsed().as_secs_f64();
    let clock = Instant::now();
    let decoded = codec.open(&stream)?;
    let open_s = clock.elapsed().as_secs_f64();
    let m = measure(d, rep, scored, |v, out| Ok(decoded.decode_view(v, out)?))?;
    Ok(Point {
        codec_bytes: stream.len(),
        encode_s,
        decode_s: open_s + m.decode_s,
        error: m.error,
        mse: m.mse,
        slices: m.slices,
    })
}

fn psnr(mse: f64) -> f64 {
    if mse > 0.0 {
        -10.0 * mse.log10()
    } else {
        f64::INFINITY
    }
}

/// The encodes a job of `spec` runs: one, or a bisection's over the target's range.
fn evaluations(spec: &CodecSpec) -> f64 {
    match &spec.target {
        None => 1.0,
        Some(t) => 1.0 + ((t.hi - t.lo + 1) as f64).log2().ceil(),
    }
}

/// The estimated cost of one codec point relative to the reference of a model (per value
/// and sample): a PCA's work grows with its rank, a per-texel fit with its lobes.
fn point_cost(spec: &CodecSpec, setting: &toml::Table) -> f64 {
    let int = |key: &str, default: i64| {
        setting
            .get(key)
            .and_then(toml::Value::as_integer)
            .unwrap_or(default) as f64
    };
    match spec.name.as_str() {
        "pca-global" => 0.5 + int("components", 8) / 8.0,
        "pca-view" => 0.5 + int("components", 8) / 16.0,
        "lafortune" => 4.0 * int("lobes", 1),
        "lpca" => 1.0 + int("components", 8) / 8.0,
        "tucker" => 1.0,
        _ => 0.5,
    }
}

impl Rd {
    /// The slices every point of a model is scored on with the image metrics.
    fn scored_slices(&self, d: &Data) -> Vec<(usize, usize)> {
        slice_metrics::pick(d.views.len(), d.lights.len(), self.image_slices)
    }

    /// The first job of a model: its inputs' rows, the side information and the floor.
    fn model_rows(&self, plan: &Plan, job: &Job, d: &Data) -> Result<Vec<Row>> {
        let mut rows = d.build_rows.clone();
        let raw8 = (d.views.len() * d.lights.len() * d.n * d.n * 3) as f64;
        rows.push(row(
            plan,
            job,
            "btf",
            "",
            Setting::new(),
            "raw8_bytes",
            raw8,
        ));
        let Some(p) = &d.prepared else {
            return Ok(rows);
        };
        // The parallax side information: one row per metric, setting = the mode chosen.
        let mode = if self.heights_from_data {
            Setting::of("parallax", "estimated")
        } else {
            Setting::of("parallax", p.side.mode())
        };
        for (metric, value) in [
            ("side_bytes", p.side.bytes() as f64),
            ("vdim_err_mean", p.vdim_error.0),
            ("vdim_err_p99", p.vdim_error.1),
            ("side_decode_seconds", p.side_decode_seconds),
        ] {
            rows.push(row(plan, job, "fbtf-vdim", "", mode.clone(), metric, value));
        }
        // The preconditioning alone: the uncompressed (f16) Flat-BTF through the stored VDIM.
        let fb = &p.fbtf;
        let scored = self.scored_slices(d);
        let m = measure(d, Representation::FbtfVdim, &scored, |v, out| {
            let vals = view_rgb(fb, v);
            for (o, x) in out.chunks_exact_mut(3).zip(vals) {
                o.copy_from_slice(&x);
            }
            Ok(())
        })?;
        let floor = m.error;
        for (metric, value) in [
            ("de_mean", floor.de_mean),
            ("de_max", floor.de_max),
            ("de_var", floor.de_var),
            ("psnr", psnr(m.mse)),
        ]
        .into_iter()
        .chain(m.slices.metrics())
        {
            rows.push(row(
                plan,
                job,
                "fbtf-vdim",
                "none",
                Setting::new(),
                metric,
                value,
            ));
        }
        Ok(rows)
    }

    /// One codec point of a model: its setting, or the setting a rate-control search chose.
    fn point_rows(
        &self,
        plan: &Plan,
        job: &Job,
        point: JobPoint,
        d: &Data,
        cx: &JobContext<'_>,
    ) -> Result<Vec<Row>> {
        let spec = &self.codecs[point.codec];
        let rep = point.representation;
        let base = &spec.settings[point.setting];
        let scored = self.scored_slices(d);
        let run = |params: toml::Table| -> Result<(Setting, Point)> {
            let codec = cx
                .registry
                .create(&spec.name, params)
                .with_context(|| format!("codec {}", spec.name))?;
            let key = Setting::of_params(&codec.params_toml());
            cx.bar
                .set_message(format!("{} {} {key}", spec.name, rep.name()));
            let p = evaluate(d, codec.as_ref(), rep, plan.seed, &scored)
                .with_context(|| format!("codec {} ({key}) on {}", spec.name, rep.name()))?;
            Ok((key, p))
        };
        let (key, p, search) = match &spec.target {
            None => {
                let (key, p) = run(base.clone())?;
                (key, p, None)
            }
            Some(t) => {
                let s = search(t, |k| {
                    let mut params = base.clone();
                    params.insert(t.knob.clone(), toml::Value::Integer(k));
                    run(params)
                })?;
                let key = s.key.with("target_de_mean", t.de_mean);
                (key, s.point, Some((s.met, s.evaluations)))
            }
        };
        let side = match rep {
            Representation::FbtfVdim => d.flat()?.side.bytes(),
            Representation::Btf => 0,
        };
        let mut metrics = vec![
            ("bytes", (p.codec_bytes + side) as f64),
            ("codec_bytes", p.codec_bytes as f64),
            ("encode_seconds", p.encode_s),
            ("decode_seconds", p.decode_s),
            ("de_mean", p.error.de_mean),
            ("de_max", p.error.de_max),
            ("de_var", p.error.de_var),
            ("psnr", psnr(p.mse)),
        ];
        metrics.extend(p.slices.metrics());
        if let Some((met, evaluations)) = search {
            metrics.push(("target_met", if met { 1.0 } else { 0.0 }));
            metrics.push(("evaluations", evaluations as f64));
        }
        Ok(metrics
            .into_iter()
            .map(|(metric, value)| {
                row(
                    plan,
                    job,
                    rep.name(),
                    &spec.name,
                    key.clone(),
                    metric,
                    value,
                )
            })
            .collect())
    }
}

/// What a rate-control search found.
struct Search {
    /// The setting of the point chosen: the smallest knob value that meets the target, or the
    /// largest of the range (the best error found) when none does.
    key: Setting,
    point: Point,
    met: bool,
    /// Encodes the search ran.
    evaluations: usize,
}

/// Bisection on a knob the codec declares monotone: the largest value first (if even it
/// misses the target, no value does), then halving the interval between the largest value
/// known to miss (or `lo - 1`) and the smallest known to meet.
fn search(t: &Target, mut eval: impl FnMut(i64) -> Result<(Setting, Point)>) -> Result<Search> {
    let meets = |p: &Point| p.error.de_mean <= t.de_mean;
    let mut evaluations = 1;
    let (key, point) = eval(t.hi)?;
    if !meets(&point) {
        return Ok(Search {
            key,
            point,
            met: false,
            evaluations,
        });
    }
    let (mut miss, mut best) = (t.lo - 1, (t.hi, key, point));
    while best.0 - miss > 1 {
        let mid = miss + (best.0 - miss) / 2;
        let (key, point) = eval(mid)?;
        evaluations += 1;
        if meets(&point) {
            best = (mid, key, point);
        } else {
            miss = mid;
        }
    }
    Ok(Search {
        key: best.1,
        point: best.2,
        met: true,
        evaluations,
    })
}

impl Experiment for Rd {
    /// Per model: one job for its inputs (reference, Flat-BTF, side information, floor), then
    /// one job per codec setting and representation, all sharing the model's cached inputs.
    fn jobs(&self, plan: &Plan) -> Vec<Job> {
        let mut jobs = Vec::new();
        for m in &plan.models {
            let (views, lights) = directions(plan, m);
            let n = m
                .measured()
                .map_or(plan.resolution, MeasuredModel::resolution);
            let values = (views.len() * lights.len() * n * n) as f64 * 3.0;
            jobs.push(Job {
                id: format!("{}/{m}", plan.name),
                model: m.clone(),
                cost: base_cost(plan) + values * (self.vdim_spp * self.vdim_spp) as f64,
                point: None,
            });
            for (ci, spec) in self.codecs.iter().enumerate() {
                for (si, setting) in spec.settings.iter().enumerate() {
                    // A measured BTF without a height map has no Flat-BTF input.
                    let measured = m.measured().is_some_and(|m| m.heights.is_none());
                    for &rep in spec
                        .representations
                        .iter()
                        .filter(|&&r| !measured || r == Representation::Btf)
                    {
                        let mut key = Setting::of_params(setting);
                        if let Some(t) = &spec.target {
                            key = key.with("target_de_mean", t.de_mean);
                        }
                        jobs.push(Job {
                            id: format!("{}/{m}/{}/{key}/{}", plan.name, spec.name, rep.name()),
                            model: m.clone(),
                            cost: values * point_cost(spec, setting) * evaluations(spec),
                            point: Some(JobPoint {
                                codec: ci,
                                setting: si,
                                representation: rep,
                            }),
                        });
                    }
                }
            }
        }
        jobs
    }

    fn run(&self, plan: &Plan, job: &Job, cx: &JobContext<'_>) -> Result<Vec<Row>> {
        let (views, lights) = directions(plan, &job.model);
        let d = rd_inputs::get(
            cx.inputs,
            &plan.fingerprint(),
            &job.model.to_string(),
            &views,
            &lights,
            || build(self, plan, job, cx.bar),
        )?;
        match job.point {
            None => {
                for note in d.prepared.iter().flat_map(|p| &p.notes) {
                    eprintln!("  {}: parallax {note}", job.id);
                }
                self.model_rows(plan, job, &d)
            }
            Some(point) => self.point_rows(plan, job, point, &d, cx),
        }
    }

    fn figures(&self, _plan: &Plan, rows: &[Row], dir: &Path) -> Result<()> {
        let curves = curves_of(rows);
        let mut models: Vec<&String> = curves.keys().map(|k| &k.0).collect();
        models.dedup();
        for m in models {
            let mine: Curves = curves
                .iter()
                .filter(|(k, _)| &k.0 == m)
                .map(|(k, v)| (k.clone(), v.clone()))
                .collect();
            plot(&dir.join(format!("{m}.png")), &mine)?;
        }
        // The speed/accuracy plots: one colour per codec, the same in every model's plot.
        let pts = super::pareto::points(rows);
        let mut names: Vec<&str> = pts.iter().map(|p| p.codec.as_str()).collect();
        names.sort_unstable();
        names.dedup();
        let colors = |c: &str| color(names.iter().position(|n| *n == c).unwrap_or(0));
        std::fs::create_dir_all(dir.join("pareto"))?;
        let mut models: Vec<&str> = pts.iter().map(|p| p.model.as_str()).collect();
        models.dedup();
        for m in models {
            let mine: Vec<&super::pareto::Point> = pts.iter().filter(|p| p.model == m).collect();
            super::pareto::plot(&dir.join("pareto").join(format!("{m}.png")), &mine, &colors)?;
        }
        Ok(())
    }

    fn report(&self, plan: &Plan, rows: &[Row]) -> String {
        let views = plan.views.len();
        let raw = (views * plan.lights.len() * plan.resolution * plan.resolution * 3) as f64;
        report(plan, rows) + &super::pareto::markdown(&super::pareto::points(rows), raw, views)
    }
}

/// (model, codec, representation) → points (bytes, de_mean, setting), sorted by bytes.
type Curves = BTreeMap<(String, String, String), Vec<(f64, f64, String)>>;

fn curves_of(rows: &[Row]) -> Curves {
    let mut curves: Curves = BTreeMap::new();
    for p in super::pareto::points(rows) {
        curves
            .entry((p.model, p.codec, p.input))
            .or_default()
            .push((p.bytes, p.de_mean, p.setting));
    }
    for c in curves.values_mut() {
        c.sort_by(|a, b| a.0.total_cmp(&b.0));
    }
    curves
}

/// The de_mean of a curve at `bytes`, linear in log(bytes) between its points (None outside).
fn at_bytes(curve: &[(f64, f64, String)], bytes: f64) -> Option<f64> {
    let lb = bytes.ln();
    curve.windows(2).find_map(|w| {
        let (a, b) = (w[0].0.ln(), w[1].0.ln());
        (lb >= a && lb <= b).then(|| {
            let t = if b > a { (lb - a) / (b - a) } else { 0.0 };
            w[0].1 + t * (w[1].1 - w[0].1)
        })
    })
}

/// The palette of codecs in plots (by order of appearance), as 0xRRGGBB.
const COLORS: [u32; 8] = [
    0xd62728, 0x1f77b4, 0x2ca02c, 0x9467bd, 0xff7f0e, 0x17becf, 0x8c564b, 0x7f7f7f,
];

/// Colour `i` of [`COLORS`] (wrapping) as RGB bytes.
fn color(i: usize) -> [u8; 3] {
    let [_, r, g, b] = COLORS[i % COLORS.len()].to_be_bytes();
    [r, g, b]
}

/// de_mean against bytes (log axis), one colour per codec; Flat-BTF solid with filled dots,
/// BTF dashed with hollow squares.
fn plot(path: &Path, curves: &Curves) -> Result<()> {
    let frame = super::figures::Frame {
        width: 900,
        height: 480,
        left: 84.0,
        right: 276.0,
        top: 28.0,
        bottom: 56.0,
    };
    let pts: Vec<(f64, f64)> = curves.values().flatten().map(|p| (p.0, p.1)).collect();
    let mut c = Canvas::new(frame.width, frame.height, [255; 3]);
    if pts.is_empty() {
        return c.save(path);
    }
    let axes = super::figures::bytes_axes(&mut c, frame, &pts);
    let (px, py) = (|b: f64| axes.x(b), |y: f64| axes.y(y));
    let black = [0u8; 3];
    let mut codecs: Vec<&String> = curves.keys().map(|k| &k.1).collect();
    codecs.dedup();
    let mut legend_y = frame.top as i64;
    for ((_, codec, rep), pts) in curves {
        let color = color(codecs.iter().position(|c| *c == codec).unwrap_or(0));
        let flat = rep == "fbtf-vdim";
        let p: Vec<(f64, f64)> = pts.iter().map(|q| (px(q.0), py(q.1))).collect();
        for w in p.windows(2) {
            if flat {
                c.line(w[0], w[1], color, 2);
            } else {
                dashed(&mut c, w[0], w[1], color);
            }
        }
        for &q in &p {
            if flat {
                c.dot(q, 3, color);
            } else {
                square(&mut c, q, color);
            }
        }
        let lx = frame.width as i64 - frame.right as i64 + 12;
        if flat {
            c.line(
                (lx as f64, legend_y as f64 + 4.0),
                (lx as f64 + 20.0, legend_y as f64 + 4.0),
                color,
                2,
            );
        } else {
            dashed(
                &mut c,
                (lx as f64, legend_y as f64 + 4.0),
                (lx as f64 + 20.0, legend_y as f64 + 4.0),
                color,
            );
        }
        c.text(lx + 26, legend_y, &format!("{codec} {rep}"), 2, black);
        legend_y += 16;
    }
    c.save(path)
}

fn dashed(c: &mut Canvas, a: (f64, f64), b: (f64, f64), color: [u8; 3]) {
    let len = ((b.0 - a.0).powi(2) + (b.1 - a.1).powi(2)).sqrt();
    let steps = (len / 6.0).ceil().max(1.0) as usize;
    for k in (0..steps).step_by(2) {
        let t0 = k as f64 / steps as f64;
        let t1 = ((k + 1) as f64 / steps as f64).min(1.0);
        let p = |t: f64| (a.0 + t * (b.0 - a.0), a.1 + t * (b.1 - a.1));
        c.line(p(t0), p(t1), color, 2);
    }
}

fn square(c: &mut Canvas, (x, y): (f64, f64), color: [u8; 3]) {
    let r = 3.0;
    for (a, b) in [
        ((-r, -r), (r, -r)),
        ((r, -r), (r, r)),
        ((r, r), (-r, r)),
        ((-r, r), (-r, -r)),
    ] {
        c.line((x + a.0, y + a.1), (x + b.0, y + b.1), color, 1);
    }
}

fn value(
    rows: &[Row],
    model: &str,
    rep: &str,
    codec: &str,
    setting: &str,
    metric: &str,
) -> Option<f64> {
    rows.iter()
        .find(|r| {
            r.model == model
                && r.representation == rep
                && r.codec == codec
                && r.setting.to_string() == setting
                && r.metric == metric
        })
        .map(|r| r.value)
}

/// "btf below 5e5 B, fbtf-vdim from 5e5 B" from (bytes, fbtf wins) pairs sorted by bytes.
fn crossover_text(signs: &[(f64, bool)]) -> String {
    let name = |w: bool| if w { "fbtf-vdim" } else { "btf" };
    let Some(&(_, first)) = signs.first() else {
        return "no common size range".into();
    };
    let mut parts = vec![format!("{} at {:.0}", name(first), signs[0].0)];
    for w in signs.windows(2) {
        if w[0].1 != w[1].1 {
            parts.push(format!("{} from {:.0}", name(w[1].1), w[1].0));
        }
    }
    if parts.len() == 1 {
        format!(
            "{} everywhere ({:.0}..{:.0})",
            name(first),
            signs[0].0,
            signs[signs.len() - 1].0
        )
    } else {
        parts.join(", ")
    }
}

/// The `side_bytes` of a model's parallax side information (whatever mode was chosen); CSVs
/// written before the parallax modes have `vdim_bytes` (stored VDIM + mask) instead.
fn side_bytes(rows: &[Row], model: &str) -> f64 {
    ["side_bytes", "vdim_bytes"]
        .iter()
        .find_map(|m| rows.iter().find(|r| r.model == model && r.metric == *m))
        .map_or(f64::NAN, |r| r.value)
}

fn report(plan: &Plan, rows: &[Row]) -> String {
    let curves = curves_of(rows);
    let mut md = String::new();
    let _ = writeln!(
        md,
        "# Rate–distortion: codecs on BTF vs Flat-BTF + VDIM input\n\n\
         {} × {} texels (Flat-BTF {} × {}), {} views × {} lights. Error: CIELAB ΔE76 against the \
         reference BTF after decoding (and, for `fbtf-vdim`, reconstruction through the stored \
         VDIM). `bytes` of `fbtf-vdim` include the parallax side information (`side_bytes`; \
         the mode in the CSV's `parallax=` setting). Plots: `{}/MODEL.png` (de_mean \
         against bytes, log axis; solid = Flat-BTF + VDIM, dashed = BTF).\n",
        plan.resolution,
        plan.resolution,
        plan.flat_resolution,
        plan.flat_resolution,
        plan.views.len(),
        plan.lights.len(),
        plan.name
    );
    let mut models: Vec<&String> = rows.iter().map(|r| &r.model).collect();
    models.sort();
    models.dedup();
    let _ = writeln!(
        md,
        "## Preconditioning alone\n\n| model | raw 8-bit bytes | side bytes | ΔE mean of uncompressed Flat-BTF ∘ VDIM | ΔE max |\n| --- | ---: | ---: | ---: | ---: |"
    );
    for m in &models {
        let g = |rep: &str, codec: &str, metric: &str| {
            value(rows, m, rep, codec, "", metric).unwrap_or(f64::NAN)
        };
        let _ = writeln!(
            md,
            "| {m} | {:.0} | {:.0} | {:.3} | {:.2} |",
            g("btf", "", "raw8_bytes"),
            side_bytes(rows, m),
            g("fbtf-vdim", "none", "de_mean"),
            g("fbtf-vdim", "none", "de_max")
        );
    }
    let _ = writeln!(
        md,
        "\n## Every point\n\nΔE2000, SSIM and ꟻLIP are means over the scored slices (the file's `image_slices`, spread over views × lights), SSIM and ꟻLIP on the slices as a display shows them (clamped, sRGB).\n\n| model | codec | setting | input | bytes | ratio vs raw 8-bit | ΔE mean | ΔE max | PSNR dB | ΔE2000 | SSIM | ꟻLIP | encode s | decode s |\n| --- | --- | --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |"
    );
    for ((m, codec, rep), pts) in &curves {
        let raw8 = value(rows, m, "btf", "", "", "raw8_bytes").unwrap_or(f64::NAN);
        for (b, e, setting) in pts {
            let g = |metric: &str| value(rows, m, rep, codec, setting, metric).unwrap_or(f64::NAN);
            let _ = writeln!(
                md,
                "| {m} | {codec} | {setting} | {rep} | {b:.0} | {:.1} | {e:.3} | {:.2} | {:.2} | {:.3} | {:.4} | {:.4} | {:.2} | {:.2} |",
                raw8 / b,
                g("de_max"),
                g("psnr"),
                g("de2000_mean"),
                g("ssim"),
                g("flip"),
                g("encode_seconds"),
                g("decode_seconds")
            );
        }
    }
    let _ = writeln!(
        md,
        "\n## Flat-BTF + VDIM against BTF at equal bytes\n\nFor each Flat-BTF point, the BTF curve's ΔE mean at the same size (linear in log bytes between BTF points; `—` outside the BTF curve's range) and the ratio fbtf / btf (< 1: the preconditioning wins). The crossover table below names, by size, which input has the lower error.\n\n| model | codec | setting | bytes | ΔE fbtf-vdim | ΔE btf at equal bytes | ratio |\n| --- | --- | --- | ---: | ---: | ---: | ---: |"
    );
    let mut crossovers = Vec::new();
    for ((m, codec, rep), pts) in &curves {
        if rep != "fbtf-vdim" {
            continue;
        }
        let Some(btf) = curves.get(&(m.clone(), codec.clone(), "btf".to_string())) else {
            continue;
        };
        let mut signs: Vec<(f64, bool)> = Vec::new();
        for (b, e, setting) in pts {
            match at_bytes(btf, *b) {
                Some(eb) => {
                    let _ = writeln!(
                        md,
                        "| {m} | {codec} | {setting} | {b:.0} | {e:.3} | {eb:.3} | {:.2} |",
                        e / eb
                    );
                    signs.push((*b, *e < eb));
                }
                None => {
                    let _ = writeln!(
                        md,
                        "| {m} | {codec} | {setting} | {b:.0} | {e:.3} | — | — |"
                    );
                }
            }
        }
        crossovers.push((m.clone(), codec.clone(), crossover_text(&signs)));
    }
    let _ = writeln!(
        md,
        "\n## Crossover\n\nWhich input has the lower error at equal size, over the sizes where both curves exist (Flat-BTF points, in bytes).\n\n| model | codec | winner by size |\n| --- | --- | --- |"
    );
    for (m, codec, text) in crossovers {
        let _ = writeln!(md, "| {m} | {codec} | {text} |");
    }
    md
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::PathBuf;

    #[test]
    fn quick_run_measures_every_codec_on_both_inputs() {
        let (out, rows) = crate::runner::run_quick("rd.toml");
        let get = |rep: &str, codec: &str, setting: &str, metric: &str| {
            value(&rows, "pulli", rep, codec, setting, metric)
                .unwrap_or_else(|| panic!("no row {rep} {codec} {setting} {metric}"))
        };
        // f16 raw storage of the BTF itself: only f16 rounding (ΔE far below 1).
        assert!(get("btf", "raw", "precision=f16", "de_mean") < 0.05);
        // Pulli is a height field: `auto` codes its parallax as heights, within tolerance.
        let side = |metric: &str| get("fbtf-vdim", "", "parallax=height-map", metric);
        let vdim = side("side_bytes");
        assert!(vdim > 1000.0 && vdim < 20_000.0, "{vdim}");
        assert!(side("vdim_err_mean") <= 0.1 && side("vdim_err_p99") <= 1.0);
        assert_eq!(
            get("fbtf-vdim", "raw", "precision=f16", "bytes"),
            get("fbtf-vdim", "raw", "precision=f16", "codec_bytes") + vdim
        );
        // Raw f16 of the Flat-BTF is no better than the preconditioning floor (within f16).
        let floor = get("fbtf-vdim", "none", "", "de_mean");
        let f16 = get("fbtf-vdim", "raw", "precision=f16", "de_mean");
        assert!(
            (f16 - floor).abs() < 0.05 + 0.05 * floor,
            "{f16} vs {floor}"
        );
        // More PCA components: more bytes, less error, on both inputs.
        for rep in ["btf", "fbtf-vdim"] {
            let s1 = "components=1;mask=weighted;precision=f16";
            let s32 = "components=32;mask=weighted;precision=f16";
            assert!(get(rep, "pca-view", s32, "bytes") > get(rep, "pca-view", s1, "bytes"));
            assert!(get(rep, "pca-view", s32, "de_mean") < get(rep, "pca-view", s1, "de_mean"));
            // The literature's metrics move with ΔE76: less ΔE2000 and ꟻLIP, more SSIM.
            let m = |s: &str, metric: &str| get(rep, "pca-view", s, metric);
            assert!(m(s32, "de2000_mean") < m(s1, "de2000_mean"), "{rep}");
            assert!(m(s32, "flip") < m(s1, "flip"), "{rep}");
            assert!(
                m(s32, "ssim") > m(s1, "ssim") && m(s32, "ssim") <= 1.0,
                "{rep}"
            );
            // ΔE2000 compresses large differences: below ΔE76 for the coarse point.
            assert!(m(s1, "de2000_mean") < m(s1, "de_mean"), "{rep}");
        }
        // f16 raw storage: near-perfect on every image metric.
        let raw = |metric: &str| get("btf", "raw", "precision=f16", metric);
        assert!(raw("ssim") > 0.999 && raw("flip") < 0.01 && raw("de2000_mean") < 0.05);
        assert!(get("fbtf-vdim", "none", "", "ssim") <= 1.0);
        assert!(out.join("rd").join("pulli.png").exists());
        let md = std::fs::read_to_string(out.join("rd.md")).unwrap();
        assert!(md.contains("at equal bytes") && md.contains("| pulli | pca-view |"));
        let _ = std::fs::remove_dir_all(out);
    }

    #[test]
    fn a_fitted_flat_btf_lowers_the_floor_and_reports_its_residual() {
        let text = |fit: usize| {
            format!(
                "experiment = 'rd'\nmodels = ['pulli']\nresolution = 16\nmesh_resolution = 16\n\
                 views = 'grid:3x6@60'\nlights = 'grid:2x4@45'\nvdim_spp = 1\nflat_fit = {fit}\n\
                 [[codecs]]\nname = 'raw'\nparams = {{ precision = 'f16' }}\n"
            )
        };
        let (out0, shaded) = crate::runner::run_text("rd_fit0", &text(0));
        let (out8, fitted) = crate::runner::run_text("rd_fit8", &text(8));
        let floor =
            |rows: &[Row]| value(rows, "pulli", "fbtf-vdim", "none", "", "de_mean").unwrap();
        let (a, b) = (floor(&shaded), floor(&fitted));
        assert!(b < 0.8 * a, "floor fitted {b} against shaded {a}");
        let rms = |metric: &str| value(&fitted, "pulli", "fbtf-vdim", "", "flat_fit=8", metric);
        let (before, after) = (
            rms("flat_fit_rms_before").unwrap(),
            rms("flat_fit_rms_after").unwrap(),
        );
        assert!(after < before && after > 0.0, "{before} -> {after}");
        assert!(!shaded.iter().any(|r| r.metric.starts_with("flat_fit")));
        // The codec sees the fitted Flat-BTF: its point is as near the reference as the floor.
        let raw = value(
            &fitted,
            "pulli",
            "fbtf-vdim",
            "raw",
            "precision=f16",
            "de_mean",
        )
        .unwrap();
        assert!(
            (raw - b).abs() < 0.05 * b,
            "raw f16 {raw} against the floor {b}"
        );
        std::fs::remove_dir_all(&out0).ok();
        std::fs::remove_dir_all(&out8).ok();
    }

    #[test]
    fn geometric_shading_brings_three_global_components_to_the_floor() {
        let text = |shading: &str| {
            format!(
                "experiment = 'rd'\nmodels = ['pulli']\nresolution = 16\nmesh_resolution = 16\n\
                 views = 'grid:3x6@60'\nlights = 'grid:2x4@45'\nvdim_spp = 1\n\
                 flat_shading = '{shading}'\n\
                 [[codecs]]\nname = 'pca-global'\nsweep = {{ components = [3] }}\n\
                 representations = ['fbtf-vdim']\n"
            )
        };
        let (out0, plain) = crate::runner::run_text("rd_shading_none", &text("none"));
        let (out1, shaded) = crate::runner::run_text("rd_shading_geometric", &text("geometric"));
        let get = |rows: &[Row], codec: &str, metric: &str| {
            rows.iter()
                .find(|r| {
                    r.representation == "fbtf-vdim"
                        && r.codec == codec
                        && r.metric == metric
                        && (codec == "none" || r.setting.to_string().starts_with("components=3"))
                })
                .map(|r| r.value)
                .unwrap_or_else(|| panic!("no {codec} {metric}"))
        };
        // The geometric term costs no byte and does not move the floor (the decoder multiplies
        // back what the encoder divided out).
        let (f0, f1) = (
            get(&plain, "none", "de_mean"),
            get(&shaded, "none", "de_mean"),
        );
        assert!((f1 - f0).abs() < 0.02 * f0, "floor {f0} -> {f1}");
        assert_eq!(
            get(&plain, "pca-global", "bytes"),
            get(&shaded, "pca-global", "bytes")
        );
        // Pulli is Lambertian: once divided by the term, what is left is the albedo (two yarn
        // colours with a per-stitch variation) and three components reach the floor; without
        // it they are far from it.
        let (k0, k1) = (
            get(&plain, "pca-global", "de_mean"),
            get(&shaded, "pca-global", "de_mean"),
        );
        assert!(
            k1 < 1.005 * f1 && k0 > 1.1 * f0,
            "k = 3: {k0} -> {k1}, floor {f0}"
        );
        assert!(
            shaded
                .iter()
                .any(|r| r.metric == "shading_decode_seconds" && r.value > 0.0)
        );
        assert!(!plain.iter().any(|r| r.metric == "shading_decode_seconds"));
        std::fs::remove_dir_all(&out0).ok();
        std::fs::remove_dir_all(&out1).ok();
    }

    #[test]
    fn a_flat_obj_tile_needs_no_side_information() {
        // A flat grid tile written as an OBJ next to the experiment file (models = mesh:PATH).
        let dir = std::env::temp_dir().join(format!("flatbtf-rd-obj-{}", std::process::id()));
        std::fs::create_dir_all(dir.join("tiles")).unwrap();
        let n = 4;
        let grid: Vec<[f64; 3]> = (0..n * n)
            .map(|k| [(k % n) as f64 / n as f64, (k / n) as f64 / n as f64, 0.0])
            .collect();
        let flat = btf_meso::grid::periodic_grid(n, &grid, &vec![[0.0, 0.0, 1.0]; n * n]);
        btf_meso::obj::write_obj(dir.join("tiles/flat.obj"), &flat).unwrap();
        let text = "experiment = 'rd'\nmodels = ['mesh:tiles/flat.obj', 'pulli']\n\
                    resolution = 16\nmesh_resolution = 16\nviews = 'grid:3x6@60'\n\
                    lights = 'grid:2x4@45'\nvdim_spp = 1\n\
                    [[codecs]]\nname = 'raw'\nparams = { precision = 'u8' }\n";
        std::fs::write(dir.join("obj.toml"), text).unwrap();
        let registry = crate::codecs::registry();
        let options = crate::runner::RunOptions {
            print_report: false,
            ..crate::runner::RunOptions::new(dir.join("out"))
        };
        let (_, rows) =
            crate::runner::run_file(&dir.join("obj.toml"), &options, &registry).unwrap();
        let side = |model: &str, mode: &str| {
            value(
                &rows,
                model,
                "fbtf-vdim",
                "",
                &format!("parallax={mode}"),
                "side_bytes",
            )
        };
        assert_eq!(side("flat", "identity"), Some(0.0));
        assert!(side("pulli", "height-map").is_some_and(|b| b > 0.0));
        // Identity reconstructs a flat tile exactly but for the codec: raw u8 on both inputs
        // gives about the same error.
        let de = |rep: &str| value(&rows, "flat", rep, "raw", "precision=u8", "de_mean").unwrap();
        assert!(
            (de("fbtf-vdim") - de("btf")).abs() < 0.2,
            "{} vs {}",
            de("fbtf-vdim"),
            de("btf")
        );
        std::fs::remove_dir_all(&dir).ok();
    }

    /// Runs `file` at `scale` into `dir/out`: its plan and rows.
    fn run_into(file: &Path, dir: &Path, scale: crate::runner::schema::Scale) -> (Plan, Vec<Row>) {
        let options = crate::runner::RunOptions {
            out: dir.join("out"),
            resume: false,
            scale,
            print_report: false,
            shard: None,
        };
        crate::runner::run_file(file, &options, &crate::codecs::registry()).unwrap()
    }

    /// A small DFMF file (full rank: exact up to f16) of 4 views × 5 lights × 8 × 8 texels,
    /// and an rd file that reads a 6 × 6 crop of it.
    fn measured_fixture(dir: &Path, model: &str) -> PathBuf {
        use btf_core::Direction;
        let shape = BtfShape::new(4, 5, 8, 8).unwrap();
        let values: Vec<f32> = (0..shape.values())
            .map(|i| 0.1 + 0.6 * (((i * 37) % 101) as f32 / 101.0))
            .collect();
        let btf = Btf::from_f32(shape, values).unwrap();
        let views = [0.0, 30.0, 45.0, 60.0].map(|t| Direction::from_degrees(t, 90.0));
        let lights = [0.0, 15.0, 30.0, 45.0, 60.0].map(|t| Direction::from_degrees(t, 0.0));
        let opts = btf_measured::FactorOptions {
            components: 20,
            color_model: btf_measured::ColorModel::Rgb,
            ..Default::default()
        };
        std::fs::create_dir_all(dir).unwrap();
        let dfmf = btf_measured::OutputFormat::Dfmf;
        btf_measured::write_as(dfmf, dir.join("tiny.btf"), &btf, &views, &lights, &opts).unwrap();
        let file = dir.join("measured.toml");
        std::fs::write(
            &file,
            format!(
                "experiment = 'rd'\nmodels = [{model}]\n\
                 [[codecs]]\nname = 'raw'\nsweep = {{ precision = ['f16'] }}\n\
                 [[codecs]]\nname = 'pca-view'\nparams = {{ precision = 'f16' }}\n\
                 sweep = {{ components = [1, 4] }}\n"
            ),
        )
        .unwrap();
        file
    }

    #[test]
    fn a_measured_btf_runs_every_codec_on_btf_input() {
        use crate::runner::schema::Scale;
        let dir = std::env::temp_dir().join(format!("flatbtf-rd-measured-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let file = measured_fixture(&dir, "{ model = 'ubo2014:tiny.btf', crop = [1, 2, 6, 6] }");
        let (_, rows) = run_into(&file, &dir, Scale::Paper);
        let get = |codec: &str, setting: &str, metric: &str| {
            value(&rows, "tiny", "btf", codec, setting, metric)
                .unwrap_or_else(|| panic!("no row {codec} {setting} {metric}"))
        };
        // 4 views × 5 lights × 6² texels × RGB of the crop.
        assert_eq!(get("", "", "raw8_bytes"), (4 * 5 * 36 * 3) as f64);
        // The reference is the file's values in f16: f16 storage of them is exact (ΔE within
        // the vectorized f32 CIELAB path's 2·10⁻⁴).
        assert!(get("raw", "precision=f16", "de_mean") < 1e-3);
        assert!(get("raw", "precision=f16", "ssim") > 1.0 - 1e-9);
        let c = |k: usize, metric: &str| {
            get(
                "pca-view",
                &format!("components={k};mask=weighted;precision=f16"),
                metric,
            )
        };
        assert!(c(4, "de_mean") < c(1, "de_mean") && c(4, "bytes") > c(1, "bytes"));
        assert!(c(4, "ssim") > c(1, "ssim"));
        // No Flat-BTF input for a BTF without meso-geometry.
        assert!(
            rows.iter().all(|r| r.representation != "fbtf-vdim"),
            "fbtf rows"
        );
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn a_measured_height_map_gives_the_flat_btf_input() {
        use crate::runner::schema::Scale;
        let dir = std::env::temp_dir().join(format!("flatbtf-rd-heights-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        // The DFMF fixture's values, written again as an FMF file with a flat height map.
        let file = measured_fixture(
            &dir,
            "{ model = 'ubo2014:heights.btf', height_scale = 1e-4 }",
        );
        let src = crate::runner::model_spec::ModelSpec::parse("ubo2014:tiny.btf", &dir).unwrap();
        let m = src.measured().unwrap();
        let btf = m.read().unwrap();
        let (views, lights) = m.directions();
        let opts = btf_measured::FactorOptions {
            components: 60,
            color_model: btf_measured::ColorModel::Rgb,
            ..Default::default()
        };
        let codes = vec![1000u16; 64];
        let bytes = btf_measured::encode_fmf_with_heights(
            &btf,
            &views,
            &lights,
            &opts,
            Some((8, 8, &codes)),
        )
        .unwrap();
        std::fs::write(dir.join("heights.btf"), bytes).unwrap();
        assert_eq!(
            btf_measured::height_map(dir.join("heights.btf")).unwrap(),
            Some((8, 8, codes.clone()))
        );
        let (_, rows) = run_into(&file, &dir, Scale::Paper);
        let floor = value(&rows, "heights", "fbtf-vdim", "none", "", "de_mean").unwrap();
        // Flat heights: the VDIM is the identity and every lookup hits a texel centre, so the
        // preconditioning alone is exact up to f16 (the crop's border is masked and refilled).
        assert!(floor < 0.05, "{floor}");
        let raw = value(
            &rows,
            "heights",
            "fbtf-vdim",
            "raw",
            "precision=f16",
            "de_mean",
        )
        .unwrap();
        assert!(raw < 0.05, "{raw}");
        let side = rows
            .iter()
            .find(|r| r.model == "heights" && r.metric == "side_bytes")
            .unwrap();
        assert!(side.value > 0.0 && side.setting.to_string() == "parallax=sampled");
        // A height scale on a file without a height map is refused when the plan loads.
        let bad = measured_fixture(&dir, "{ model = 'ubo2014:tiny.btf', height_scale = 1e-4 }");
        let e = crate::runner::schema::load(&bad, Scale::Paper, &crate::codecs::registry())
            .map(|_| ())
            .unwrap_err()
            .to_string();
        assert!(e.contains("no height map"), "{e}");
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn measured_entries_are_checked_when_the_plan_loads() {
        let dir =
            std::env::temp_dir().join(format!("flatbtf-rd-measured-bad-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let load = |model: &str| {
            let file = measured_fixture(&dir, model);
            crate::runner::schema::load(
                &file,
                crate::runner::schema::Scale::Paper,
                &crate::codecs::registry(),
            )
            .map(|_| ())
            .unwrap_err()
            .to_string()
        };
        let e = load("{ model = 'ubo2014:tiny.btf', crop = [0, 0, 6, 5] }");
        assert!(e.contains("not square"), "{e}");
        let e = load("{ model = 'ubo2014:tiny.btf', crop = [4, 4, 6, 6] }");
        assert!(e.contains("tiny.btf"), "{e}");
        let e = load("{ model = 'button', crop = [0, 0, 4, 4] }");
        assert!(e.contains("measured models only"), "{e}");
        let e = load("'ubo2014:missing.btf'");
        assert!(e.contains("missing.btf"), "{e}");
        let e = load("{ model = 'ubo2014:tiny.btf', directions = 'ubo82' }");
        assert!(e.contains("ubo82"), "{e}");
        // Another kind refuses a measured model.
        let file = measured_fixture(&dir, "'ubo2014:tiny.btf'");
        let text = std::fs::read_to_string(&file).unwrap();
        let table3 = dir.join("t3.toml");
        std::fs::write(
            &table3,
            "experiment = 'table3'\nmodels = ['ubo2014:tiny.btf']\n",
        )
        .unwrap();
        let e = crate::runner::schema::load(
            &table3,
            crate::runner::schema::Scale::Paper,
            &crate::codecs::registry(),
        )
        .map(|_| ())
        .unwrap_err()
        .to_string();
        assert!(e.contains("only experiment 'rd'"), "{e}");
        assert!(text.contains("tiny.btf"));
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn estimated_parallax_codes_heights_found_in_the_btf() {
        use crate::runner::schema::Scale;
        let dir = std::env::temp_dir().join(format!("flatbtf-rd-estimated-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let file = dir.join("estimated.toml");
        std::fs::write(
            &file,
            "experiment = 'rd'\nmodels = ['pulli']\nparallax = 'estimated'\n\
             [[codecs]]\nname = 'raw'\nsweep = { precision = ['f16'] }\n",
        )
        .unwrap();
        let (plan, rows) = run_into(&file, &dir, Scale::Quick);
        let side = |metric: &str| {
            value(
                &rows,
                "pulli",
                "fbtf-vdim",
                "",
                "parallax=estimated",
                metric,
            )
            .unwrap_or_else(|| panic!("no row {metric}"))
        };
        // Quick scale (16², 3 × 6 views and lights): heights within a few hundredths of the
        // tile, the VDIM within a few texels, the side information a height map.
        let rms = side("height_rms");
        assert!(rms.is_finite() && rms < 0.05, "{rms}");
        let (mean, p99) = (side("vdim_err_mean"), side("vdim_err_p99"));
        assert!(
            mean.is_finite() && mean < 3.0 && p99 >= mean,
            "{mean} {p99}"
        );
        let (own_mean, own_p99) = (side("vdim_own_err_mean"), side("vdim_own_err_p99"));
        assert!(
            own_mean.is_finite() && own_mean <= mean && own_p99 >= own_mean,
            "{own_mean} {own_p99} (against the exact maps {mean})"
        );
        assert!(side("side_bytes") > 0.0);
        let f16 = value(
            &rows,
            "pulli",
            "fbtf-vdim",
            "raw",
            "precision=f16",
            "de_mean",
        )
        .unwrap();
        assert!(f16.is_finite() && f16 < 40.0, "{f16}");
        // The canonical plan names the mode; a plan without it keeps its old canonical text.
        assert!(plan.canonical().contains("heights_from_data"));
        let plain = crate::runner::schema::load(
            &Path::new(env!("CARGO_MANIFEST_DIR")).join("../../experiments/rd.toml"),
            Scale::Quick,
            &crate::codecs::registry(),
        )
        .unwrap();
        assert!(!plain.canonical().contains("heights_from_data"));
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn crossover_names_each_change_of_winner() {
        assert_eq!(crossover_text(&[]), "no common size range");
        assert_eq!(
            crossover_text(&[(10.0, false), (20.0, false)]),
            "btf everywhere (10..20)"
        );
        assert_eq!(
            crossover_text(&[(10.0, false), (20.0, true), (40.0, true)]),
            "btf at 10, fbtf-vdim from 20"
        );
    }

    #[test]
    fn equal_bytes_interpolates_in_log_size() {
        let c = vec![(100.0, 4.0, String::new()), (10000.0, 2.0, String::new())];
        assert!((at_bytes(&c, 1000.0).unwrap() - 3.0).abs() < 1e-12);
        assert_eq!(at_bytes(&c, 50.0), None);
        assert_eq!(at_bytes(&c, 100.0), Some(4.0));
    }
}
