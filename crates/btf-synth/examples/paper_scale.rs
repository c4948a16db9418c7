//! Paper-scale measurement of the synthesis pipeline, view by view (never the whole 6D tensor).
//!
//! ```text
//! cargo run --release -p btf-synth --example paper_scale -- [--models all|button,..]
//!   [--resolution 256] [--flat-resolution N] [--mesh-resolution 96] [--views ubo81]
//!   [--lights ubo81] [--spp 1] [--visibility exact|shadowmap[:RES]] [--vdim-spp 2]
//!   [--gi-supersample 2] [--compare-shadowmap RES] [--max-views K] [--json FILE]
//! ```
//!
//! Per model: triangles, seconds per stage (reference, flat, fill, vdim, reconstruct+metrics),
//! nominal rays and Mrays/s of the reference, ΔE of the reconstruction vs the reference over
//! all (view, light, texel), ΔE per view ring, peak RSS (VmHWM). `--compare-shadowmap RES`
//! also renders the reference with per-light shadow maps and reports its time and ΔE against
//! the `--visibility` reference. `--spp S` means S x S subsamples per texel.

use std::collections::BTreeMap;
use std::time::Instant;

use btf_core::{Direction, PushPull, Sampling};
use btf_meso::{Model, ModelParams};
use btf_synth::Scene;
use btf_synth::flat::FlatBtfBuilder;
use btf_synth::pipeline::{ViewError, compare_view, reconstruct};
use btf_synth::reference::{ReferenceParams, Visibility, reference_view};
use btf_synth::vdim::{VdimParams, vdim_view};

type AnyResult<T> = Result<T, Box<dyn std::error::Error>>;

struct Args {
    models: Vec<Model>,
    resolution: usize,
    flat_resolution: Option<usize>,
    mesh_resolution: usize,
    views: String,
    lights: String,
    spp: usize,
    visibility: Visibility,
    vdim_spp: usize,
    gi_supersample: usize,
    compare_shadowmap: Option<usize>,
    max_views: Option<usize>,
    json: Option<String>,
}

fn parse_visibility(s: &str) -> AnyResult<Visibility> {
    if s == "exact" {
        return Ok(Visibility::Exact);
    }
    if let Some(rest) = s.strip_prefix("shadowmap") {
        let resolution = match rest.strip_prefix(':') {
            Some(r) => r.parse()?,
            None if rest.is_empty() => 1024,
            None => return Err(format!("invalid --visibility {s}").into()),
        };
        return Ok(Visibility::ShadowMap { resolution });
    }
    Err(format!("invalid --visibility {s} (expected exact or shadowmap[:RES])").into())
}

fn parse_args() -> AnyResult<Args> {
    let mut a = Args {
        models: Model::ALL.to_vec(),
        resolution: 256,
        flat_resolution: None,
        mesh_resolution: 96,
        views: "ubo81".into(),
        lights: "ubo81".into(),
        spp: 1,
        visibility: Visibility::Exact,
        vdim_spp: 2,
        gi_supersample: 2,
        compare_shadowmap: None,
        max_views: None,
        json: None,
    };
    let mut it = std::env::args().skip(1);
    while let Some(flag) = it.next() {
        let mut val = || it.next().ok_or_else(|| format!("{flag} needs a value"));
        match flag.as_str() {
            "--models" => {
                let v = val()?;
                if v != "all" {
                    a.models = v
                        .split(',')
                        .map(|m| m.parse::<Model>())
                        .collect::<Result<_, _>>()?;
                }
            }
            "--resolution" => a.resolution = val()?.parse()?,
            "--flat-resolution" => a.flat_resolution = Some(val()?.parse()?),
            "--mesh-resolution" => a.mesh_resolution = val()?.parse()?,
            "--views" => a.views = val()?,
            "--lights" => a.lights = val()?,
            "--spp" => a.spp = val()?.parse()?,
            "--visibility" => a.visibility = parse_visibility(&val()?)?,
            "--vdim-spp" => a.vdim_spp = val()?.parse()?,
            "--gi-supersample" => a.gi_supersample = val()?.parse()?,
            "--compare-shadowmap" => a.compare_shadowmap = Some(val()?.parse()?),
            "--max-views" => a.max_views = Some(val()?.parse()?),
            "--json" => a.json = Some(val()?),
            other => return Err(format!("unknown argument {other}").into()),
        }
    }
    Ok(a)
}

fn peak_rss_mb() -> f64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines().find(|l| l.starts_with("VmHWM:")).and_then(|l| {
                l.split_whitespace()
                    .nth(1)
                    .and_then(|k| k.parse::<f64>().ok())
            })
        })
        .map_or(f64::NAN, |kb| kb / 1024.0)
}

#[derive(Default)]
struct Times {
    setup: f64,
    reference: f64,
    shadowmap: f64,
    flat_setup: f64,
    flat: f64,
    fill: f64,
    vdim: f64,
    recon: f64,
}

fn main() -> AnyResult<()> {
    let args = parse_args()?;
    let mut views: Vec<Direction> = Sampling::parse(&args.views)?.directions();
    if let Some(k) = args.max_views {
        views.truncate(k);
    }
    let lights: Vec<Direction> = Sampling::parse(&args.lights)?.directions();
    let n = args.resolution;
    let m = args.flat_resolution.unwrap_or(n);
    let params = ReferenceParams {
        resolution: n,
        samples_per_axis: args.spp,
        visibility: args.visibility,
    };
    let mut json_models = Vec::new();
    for &model in &args.models {
        let mut t = Times::default();
        let t0 = Instant::now();
        let tile = btf_meso::models::build(
            model,
            &ModelParams {
                resolution: args.mesh_resolution,
                seed: 1,
            },
        )?;
        let param = btf_param::mean_value(&tile.mesh)?;
        let gi = btf_param::geometry_image(
            &tile.mesh,
            &param,
            &tile.material.albedo,
            m,
            args.gi_supersample,
        )?;
        let scene = Scene::new(&tile.mesh, tile.material.clone())?;
        t.setup = t0.elapsed().as_secs_f64();
        let t0 = Instant::now();
        let builder = FlatBtfBuilder::new(&scene, &gi, &lights)?;
        t.flat_setup = t0.elapsed().as_secs_f64();
        let filler = PushPull::default();
        let vparams = VdimParams {
            resolution: n,
            samples_per_axis: args.vdim_spp,
        };
        let mut total = ViewError::empty();
        let mut sm_total = ViewError::empty();
        let mut rings: BTreeMap<i64, ViewError> = BTreeMap::new();
        let mut invisible = 0usize;
        let mut holes = 0usize;
        for &v in &views {
            let t0 = Instant::now();
            let reference = reference_view(&scene, v, &lights, &params)?;
            t.reference += t0.elapsed().as_secs_f64();
            invisible += reference.invisible_samples;
            if let Some(res) = args.compare_shadowmap {
                let t0 = Instant::now();
                let sm = reference_view(
                    &scene,
                    v,
                    &lights,
                    &ReferenceParams {
                        visibility: Visibility::ShadowMap { resolution: res },
                        ..params
                    },
                )?;
                t.shadowmap += t0.elapsed().as_secs_f64();
                sm_total.merge(&compare_view(&reference.values, &sm.values)?);
            }
            let t0 = Instant::now();
            let flat = builder.view(v)?;
            t.flat += t0.elapsed().as_secs_f64();
            holes += flat.mask.iter().filter(|d| !**d).count();
            let t0 = Instant::now();
            let filled = builder.fill(&flat, &filler);
            t.fill += t0.elapsed().as_secs_f64();
            drop(flat);
            let t0 = Instant::now();
            let vdim = vdim_view(&scene, &param.uv, v, &vparams)?;
            t.vdim += t0.elapsed().as_secs_f64();
            let t0 = Instant::now();
            let recon = reconstruct(&filled, m, &vdim, n, lights.len())?;
            let err = compare_view(&reference.values, &recon)?;
            t.recon += t0.elapsed().as_secs_f64();
            total.merge(&err);
            rings
                .entry(v.theta.to_degrees().round() as i64)
                .or_insert_with(ViewError::empty)
                .merge(&err);
        }
        let s2 = args.spp * args.spp;
        let rays = (views.len() * n * n * s2 * (1 + lights.len())) as f64;
        let mrays = rays / t.reference / 1e6;
        let rss = peak_rss_mb();
        println!(
            "model {} triangles {} N {} M {} views {} lights {} spp {}x{} visibility {:?} vdim-spp {} gi-ss {}",
            model,
            scene.triangle_count(),
            n,
            m,
            views.len(),
            lights.len(),
            args.spp,
            args.spp,
            args.visibility,
            args.vdim_spp,
            args.gi_supersample
        );
        println!(
            "  seconds: setup {:.2} reference {:.2} flat-setup {:.2} flat {:.2} fill {:.2} vdim {:.2} reconstruct+metrics {:.2}",
            t.setup, t.reference, t.flat_setup, t.flat, t.fill, t.vdim, t.recon
        );
        println!(
            "  reference rays {:.3e} (nominal: primaries + 1 shadow per light) {:.2} Mrays/s; invisible samples {}; flat holes {:.2}%",
            rays,
            mrays,
            invisible,
            100.0 * holes as f64 / (views.len() * m * m) as f64
        );
        println!(
            "  dE recon vs reference: mean {:.3} max {:.2} var {:.3} count {}",
            total.de_mean, total.de_max, total.de_var, total.count
        );
        if args.compare_shadowmap.is_some() {
            println!(
                "  shadowmap {:?}: {:.2} s, dE vs reference mean {:.4} max {:.2} var {:.4}",
                args.compare_shadowmap,
                t.shadowmap,
                sm_total.de_mean,
                sm_total.de_max,
                sm_total.de_var
            );
        }
        for (th, e) in &rings {
            println!(
                "    view theta {:>2}: dE mean {:.3} max {:.2} var {:.3}",
                th, e.de_mean, e.de_max, e.de_var
            );
        }
        println!("  peak RSS {rss:.0} MB");
        let ring_json: Vec<String> = rings
            .iter()
            .map(|(th, e)| {
                format!(
                    "{{\"theta\":{th},\"de_mean\":{},\"de_max\":{},\"de_var\":{}}}",
                    e.de_mean, e.de_max, e.de_var
                )
            })
            .collect();
        json_models.push(format!(
            "{{\"model\":\"{model}\",\"triangles\":{},\"resolution\":{n},\"flat_resolution\":{m},\"views\":{},\"lights\":{},\"spp\":{},\"visibility\":\"{:?}\",\"vdim_spp\":{},\"gi_supersample\":{},\
\"seconds\":{{\"setup\":{},\"reference\":{},\"shadowmap\":{},\"flat_setup\":{},\"flat\":{},\"fill\":{},\"vdim\":{},\"reconstruct_metrics\":{}}},\
\"rays\":{rays},\"mrays_per_s\":{mrays},\"de_mean\":{},\"de_max\":{},\"de_var\":{},\"count\":{},\"shadowmap_de_mean\":{},\"shadowmap_de_max\":{},\"peak_rss_mb\":{rss},\"rings\":[{}]}}",
            scene.triangle_count(),
            views.len(),
            lights.len(),
            args.spp,
            args.visibility,
            args.vdim_spp,
            args.gi_supersample,
            t.setup,
            t.reference,
            t.shadowmap,
            t.flat_setup,
            t.flat,
            t.fill,
            t.vdim,
            t.recon,
            total.de_mean,
            total.de_max,
            total.de_var,
            total.count,
            sm_total.de_mean,
            sm_total.de_max,
            ring_json.join(",")
        ));
    }
    if let Some(path) = &args.json {
        std::fs::write(path, format!("[{}]\n", json_models.join(",\n")))?;
    }
    Ok(())
}
