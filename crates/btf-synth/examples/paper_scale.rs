//! Paper-scale measurement of the synthesis pipeline, view by view (never the whole 6D tensor).
//!
//! ```text
//! cargo run --release -p btf-synth --example paper_scale -- [--models all|button,..]
//!   [--resolution 256] [--flat-resolution N] [--mesh-resolution 96] [--views ubo81]
//!   [--lights ubo81] [--spp 1] [--visibility exact|shadowmap[:RES, default 256]] [--vdim-spp 2]
//!   [--gi-supersample 2] [--compare-shadowmap RES] [--max-views K] [--json FILE]
//!   [--reference-only]
//! ```
//!
//! Per model: triangles, seconds per stage (reference, flat, fill, vdim, reconstruct+metrics),
//! nominal rays and Mrays/s of the reference, ΔE of the reconstruction vs the reference over
//! all (view, light, texel), ΔE per view ring, peak RSS (VmHWM). `--compare-shadowmap RES`
//! also renders the reference with per-light shadow maps and reports its time and ΔE against
//! the `--visibility` reference. `--reference-only` times the reference alone (no Flat-BTF,
//! VDIM or reconstruction), from cold caches: the figure to compare with another renderer. `--spp S` means S x S subsamples per texel.

use std::collections::BTreeMap;
use std::time::Instant;

use btf_core::{Direction, PushPull, Sampling};
use btf_meso::{Model, ModelParams};
use btf_synth::Scene;
use btf_synth::flat::{FlatBtfBuilder, FlatViewData};
use btf_synth::pipeline::{ViewError, compare_lab, compare_view, lab_view, reconstruct};
use btf_synth::reference::{ReferenceData, ReferenceParams, Visibility, reference_view_into};
use btf_synth::vdim::{VdimParams, vdim_view};

#[path = "common/cpu.rs"]
mod cpu;
use cpu::cpu_seconds;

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
    reference_only: bool,
}

fn parse_visibility(s: &str) -> AnyResult<Visibility> {
    if s == "exact" {
        return Ok(Visibility::Exact);
    }
    if let Some(rest) = s.strip_prefix("shadowmap") {
        let resolution = match rest.strip_prefix(':') {
            Some(r) => r.parse().map_err(|_| {
                format!("invalid --visibility {s}: map resolution {r:?} (expected a whole number)")
            })?,
            None if rest.is_empty() => 256,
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
        reference_only: false,
    };
    let mut it = std::env::args().skip(1);
    while let Some(flag) = it.next() {
        if flag == "--reference-only" {
            a.reference_only = true;
            continue;
        }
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

/// Wall and CPU seconds of one stage.
#[derive(Default, Clone, Copy)]
struct Stage {
    wall: f64,
    cpu: f64,
}

/// A running stopwatch of wall and CPU time.
struct Watch(Instant, f64);

impl Watch {
    fn start() -> Self {
        Watch(Instant::now(), cpu_seconds())
    }
    fn add_to(self, s: &mut Stage) {
        s.wall += self.0.elapsed().as_secs_f64();
        s.cpu += cpu_seconds() - self.1;
    }
}

#[derive(Default)]
struct Times {
    setup: Stage,
    reference: Stage,
    shadowmap: Stage,
    flat_setup: Stage,
    flat: Stage,
    fill: Stage,
    vdim: Stage,
    recon: Stage,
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
        let t0 = Watch::start();
        let tile = btf_meso::models::build(model, &ModelParams::new(args.mesh_resolution, 1))?;
        let param = btf_param::mean_value(&tile.mesh)?;
        let gi = btf_param::geometry_image(
            &tile.mesh,
            &param,
            &tile.material.albedo,
            m,
            args.gi_supersample,
        )?;
        let scene = Scene::new(&tile.mesh, tile.material.clone())?;
        t0.add_to(&mut t.setup);
        let t0 = Watch::start();
        let builder = if args.reference_only {
            None
        } else {
            Some(FlatBtfBuilder::new(&scene, &gi, &lights)?)
        };
        t0.add_to(&mut t.flat_setup);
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
        // Buffers reused across views.
        let mut reference = ReferenceData {
            values: Vec::new(),
            invisible_samples: 0,
        };
        let mut sm = reference.clone();
        let mut flat = FlatViewData {
            direction: views[0],
            values: Vec::new(),
            mask: Vec::new(),
        };
        for &v in &views {
            let t0 = Watch::start();
            reference_view_into(&scene, v, &lights, &params, &mut reference)?;
            t0.add_to(&mut t.reference);
            invisible += reference.invisible_samples;
            let mut ref_lab = None;
            if let Some(res) = args.compare_shadowmap {
                let t0 = Watch::start();
                reference_view_into(
                    &scene,
                    v,
                    &lights,
                    &ReferenceParams {
                        visibility: Visibility::ShadowMap { resolution: res },
                        ..params
                    },
                    &mut sm,
                )?;
                t0.add_to(&mut t.shadowmap);
                let t0 = Watch::start();
                let lab = lab_view(&reference.values);
                sm_total.merge(&compare_lab(&lab, &sm.values, None)?);
                t0.add_to(&mut t.recon);
                ref_lab = Some(lab);
            }
            let Some(builder) = &builder else {
                continue;
            };
            let t0 = Watch::start();
            builder.view_into(v, &mut flat)?;
            t0.add_to(&mut t.flat);
            holes += flat.mask.iter().filter(|d| !**d).count();
            let t0 = Watch::start();
            builder.fill_push_pull_in_place(&mut flat, &filler);
            t0.add_to(&mut t.fill);
            let filled = &flat.values;
            let t0 = Watch::start();
            let vdim = vdim_view(&scene, &param.uv, v, &vparams)?;
            t0.add_to(&mut t.vdim);
            let t0 = Watch::start();
            let recon = reconstruct(filled, m, &vdim, n, lights.len())?;
            let err = match &ref_lab {
                Some(lab) => compare_lab(lab, &recon, None)?,
                None => compare_view(&reference.values, &recon)?,
            };
            t0.add_to(&mut t.recon);
            total.merge(&err);
            rings
                .entry(v.theta.to_degrees().round() as i64)
                .or_insert_with(ViewError::empty)
                .merge(&err);
        }
        let s2 = args.spp * args.spp;
        let rays = (views.len() * n * n * s2 * (1 + lights.len())) as f64;
        let mrays = rays / t.reference.wall / 1e6;
        let mrays_cpu = rays / t.reference.cpu / 1e6;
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
            "  seconds wall/cpu: setup {:.2}/{:.2} reference {:.2}/{:.2} flat-setup {:.2}/{:.2} flat {:.2}/{:.2} fill {:.2}/{:.2} vdim {:.2}/{:.2} reconstruct+metrics {:.2}/{:.2}",
            t.setup.wall,
            t.setup.cpu,
            t.reference.wall,
            t.reference.cpu,
            t.flat_setup.wall,
            t.flat_setup.cpu,
            t.flat.wall,
            t.flat.cpu,
            t.fill.wall,
            t.fill.cpu,
            t.vdim.wall,
            t.vdim.cpu,
            t.recon.wall,
            t.recon.cpu
        );
        println!(
            "  reference rays {:.3e} (nominal: primaries + 1 shadow per light) {:.2} Mrays/s wall, {:.2} Mrays per CPU-second; invisible samples {}; flat holes {:.2}%",
            rays,
            mrays,
            mrays_cpu,
            invisible,
            100.0 * holes as f64 / (views.len() * m * m) as f64
        );
        println!(
            "  dE recon vs reference: mean {:.3} max {:.2} var {:.3} count {}",
            total.de_mean, total.de_max, total.de_var, total.count
        );
        if args.compare_shadowmap.is_some() {
            println!(
                "  shadowmap {:?}: {:.2} s wall {:.2} s cpu, dE vs reference mean {:.4} max {:.2} var {:.4}",
                args.compare_shadowmap,
                t.shadowmap.wall,
                t.shadowmap.cpu,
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
\"cpu_seconds\":{{\"setup\":{},\"reference\":{},\"shadowmap\":{},\"flat_setup\":{},\"flat\":{},\"fill\":{},\"vdim\":{},\"reconstruct_metrics\":{}}},\
\"rays\":{rays},\"mrays_per_s\":{mrays},\"de_mean\":{},\"de_max\":{},\"de_var\":{},\"count\":{},\"shadowmap_de_mean\":{},\"shadowmap_de_max\":{},\"peak_rss_mb\":{rss},\"rings\":[{}]}}",
            scene.triangle_count(),
            views.len(),
            lights.len(),
            args.spp,
            args.visibility,
            args.vdim_spp,
            args.gi_supersample,
            t.setup.wall,
            t.reference.wall,
            t.shadowmap.wall,
            t.flat_setup.wall,
            t.flat.wall,
            t.fill.wall,
            t.vdim.wall,
            t.recon.wall,
            t.setup.cpu,
            t.reference.cpu,
            t.shadowmap.cpu,
            t.flat_setup.cpu,
            t.flat.cpu,
            t.fill.cpu,
            t.vdim.cpu,
            t.recon.cpu,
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
