//! Per-stage speed of the per-view synthesis kernels, with the per-light set-up (casters,
//! shadow maps, Flat-BTF shadow masks) done before timing: for profiling the shading loops.
//!
//! ```text
//! cargo run --release -p btf-synth --example stage_speed -- [--model button] [--views K]
//!   [--resolution 256] [--stage exact|shadowmap|flat|fill|all] [--lights L (first L of ubo81)]
//!   [--map RES (shadow-map resolution, 256)]
//! ```

use std::time::Instant;

use btf_core::{Direction, PushPull, Sampling};
use btf_meso::{Model, ModelParams};
use btf_synth::Scene;
use btf_synth::flat::FlatBtfBuilder;
use btf_synth::reference::{ReferenceData, ReferenceParams, Visibility, reference_view_into};

#[path = "common/cpu.rs"]
mod cpu;
use cpu::cpu_seconds;

type AnyResult<T> = Result<T, Box<dyn std::error::Error>>;

fn timed<T>(name: &str, pairs: f64, f: impl FnOnce() -> AnyResult<T>) -> AnyResult<T> {
    let (t0, c0) = (Instant::now(), cpu_seconds());
    let r = f()?;
    let (wall, cpu) = (t0.elapsed().as_secs_f64(), cpu_seconds() - c0);
    println!(
        "{name:>10}: wall {wall:.3} s cpu {cpu:.3} s  ({:.1} ns cpu per (texel, light))",
        cpu / pairs * 1e9
    );
    Ok(r)
}

fn main() -> AnyResult<()> {
    let mut model = Model::Button;
    let mut k = 4usize;
    let mut n = 256usize;
    let mut stage = "all".to_string();
    let mut nlights = 81usize;
    let mut map = 256usize;
    let mut it = std::env::args().skip(1);
    while let Some(flag) = it.next() {
        let val = it.next().ok_or_else(|| format!("{flag} needs a value"))?;
        match flag.as_str() {
            "--model" => model = val.parse()?,
            "--views" => k = val.parse()?,
            "--resolution" => n = val.parse()?,
            "--stage" => stage = val,
            "--lights" => nlights = val.parse()?,
            "--map" => map = val.parse()?,
            other => return Err(format!("unknown argument {other}").into()),
        }
    }
    let all = |s: &str| stage == "all" || stage == s;
    let views: Vec<Direction> = Sampling::parse("ubo81")?.directions();
    let mut lights: Vec<Direction> = Sampling::parse("ubo81")?.directions();
    lights.truncate(nlights);
    // Views spread over the rings.
    let views: Vec<Direction> = (0..k).map(|i| views[(i * 81 / k.max(1)) % 81]).collect();
    let tile = btf_meso::models::build(model, &ModelParams::new(96, 1))?;
    let scene = Scene::new(&tile.mesh, tile.material.clone())?;
    let pairs = (k * n * n * lights.len()) as f64;
    for (name, visibility) in [
        ("exact", Visibility::Exact),
        ("shadowmap", Visibility::ShadowMap { resolution: map }),
    ] {
        if !all(name) {
            continue;
        }
        let params = ReferenceParams {
            resolution: n,
            samples_per_axis: 1,
            visibility,
        };
        // Warm the per-light caches.
        let mut r = ReferenceData {
            values: Vec::new(),
            invisible_samples: 0,
        };
        timed(&format!("{name}-setup"), pairs, || {
            Ok(reference_view_into(
                &scene, views[0], &lights, &params, &mut r,
            )?)
        })?;
        let sum = timed(name, pairs, || {
            let mut sum = 0.0f64;
            for &v in &views {
                reference_view_into(&scene, v, &lights, &params, &mut r)?;
                sum += r.values.iter().map(|c| f64::from(c[1])).sum::<f64>();
            }
            Ok(sum)
        })?;
        println!("{name:>10}: checksum {sum:.6}");
    }
    if all("flat") || all("fill") {
        let param = btf_param::mean_value(&tile.mesh)?;
        let gi = btf_param::geometry_image(&tile.mesh, &param, &tile.material.albedo, n, 2)?;
        let builder = FlatBtfBuilder::new(&scene, &gi, &lights)?;
        let mut data = timed("flat", pairs, || {
            let mut out = Vec::new();
            for &v in &views {
                out.push(builder.view(v)?);
            }
            Ok(out)
        })?;
        let filler = PushPull::default();
        let sum = timed("fill", pairs, || {
            if stage == "flat" {
                return Ok(0.0);
            }
            let mut sum = 0.0f64;
            for d in &data {
                let f = builder.fill(d, &filler);
                sum += f.iter().map(|c| f64::from(c[1])).sum::<f64>();
            }
            Ok(sum)
        })?;
        println!("      fill: checksum {sum:.6}");
        let sum = timed("fill-plan", pairs, || {
            for d in &mut data {
                builder.fill_push_pull_in_place(d, &filler);
            }
            Ok(data
                .iter()
                .flat_map(|d| d.values.iter())
                .map(|c| f64::from(c[1]))
                .sum::<f64>())
        })?;
        println!(" fill-plan: checksum {sum:.6}");
    }
    Ok(())
}
