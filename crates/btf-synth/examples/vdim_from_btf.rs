//! The VDIM from BTF data alone (issue 14 item 5): for the height-field models, render the
//! top view under ubo81 lights, estimate the heights (photometric stereo + Frankot–Chellappa,
//! `btf_synth::from_data`), measure their constant from the oblique views under the zenith
//! light, build the `height-map` side information from them and compare the decoder's VDIMs
//! with the exact ones over the ubo81 views (mean and p99 in texels of N).
//!
//! Rows: `estimated` (the heights from the data), `estimated + parallax refinement` (then
//! refined with the oblique views, `from_data::refine_with_parallax`), `lowest on z = 0` (the same heights with
//! the constant 0 instead of the measured one), `true heights` (the tile's own heights
//! sampled at the N texel centres through the same grid-tile code: the floor of this route).
//!
//! `cargo run --release -p btf-synth --example vdim_from_btf [-- N [MESH_RES [SUBSAMPLES
//! [CELLS [CROSSOVER]]]]]` (defaults 256, 96, 1, N, 32): MESH_RES the model's mesh resolution,
//! SUBSAMPLES per texel axis of the rendered views, CELLS per side of the grid tile built from
//! the heights, CROSSOVER the refinement's crossover frequency (cycles per tile).

#[path = "common/cpu.rs"]
mod cpu;

use btf_core::{Direction, Rgb, Sampling};
use btf_meso::models::{Model, ModelParams, build};
use btf_param::ParamMethod;
use btf_synth::Scene;
use btf_synth::flat_pipeline::FlatDecoder;
use btf_synth::from_data::{
    HeightMap, OffsetParams, PhotometricParams, RefineParams, estimate_offset, height_map_side,
    integrate_normals, photometric_normals, refine_with_parallax,
    vdim_error_in_own_parameterization,
};
use btf_synth::parallax::{RebuildParams, vdim_error};
use btf_synth::reference::{ReferenceParams, reference_view};
use btf_synth::vdim::{VdimParams, VdimView, vdim_view};
use std::time::Instant;

fn arg(k: usize, default: usize) -> usize {
    std::env::args()
        .nth(k)
        .map(|a| a.parse().expect("arguments are whole numbers"))
        .unwrap_or(default)
}

/// Seconds since `clock`, and resets it.
fn lap(clock: &mut Instant) -> f64 {
    let s = clock.elapsed().as_secs_f64();
    *clock = Instant::now();
    s
}

fn main() {
    let n = arg(1, 256);
    let res = arg(2, 96);
    let subsamples = arg(3, 1);
    let cells = arg(4, n);
    let crossover = arg(5, RefineParams::default().crossover as usize) as f64;
    let views = Sampling::Ubo81.directions();
    let lights = Sampling::Ubo81.directions();
    let top = Direction::from_degrees(0.0, 0.0);
    let rp = ReferenceParams {
        resolution: n,
        samples_per_axis: subsamples,
        ..ReferenceParams::default()
    };
    let vdim = VdimParams::new(n, 1);
    let rebuild = RebuildParams {
        views: views.clone(),
        vdim,
        flat_resolution: n,
        parameterization: ParamMethod::Mvc,
    };
    println!(
        "N = {n}, mesh resolution {res}, {subsamples}² subsamples per texel, {} lights, {} views, \
         height tile of {cells}² cells, refinement crossover {crossover}",
        lights.len(),
        views.len()
    );
    let mut rows = Vec::new();
    for model in [Model::Pulli, Model::Sponge] {
        let cpu0 = cpu::cpu_seconds();
        let mut clock = Instant::now();
        let tile = build(model, &ModelParams::new(res, 1)).expect("model");
        let param = ParamMethod::Mvc.parameterize(&tile.mesh).expect("MVC");
        let scene = Scene::new(&tile.mesh, tile.material.clone()).expect("scene");
        let exact: Vec<VdimView> = views
            .iter()
            .map(|&v| vdim_view(&scene, &param.uv, v, &vdim).expect("exact VDIM"))
            .collect();
        let t_exact = lap(&mut clock);
        let top_values = reference_view(&scene, top, &lights, &rp)
            .expect("top view")
            .values;
        let t_top = lap(&mut clock);
        let pp = PhotometricParams::default();
        let normals = photometric_normals(&top_values, n, &lights, &pp).expect("normals");
        let t_normals = lap(&mut clock);
        let relative = integrate_normals(&normals, pp.max_slope).expect("integration");
        let t_integrate = lap(&mut clock);
        let zenith = [top];
        let top_l = reference_view(&scene, top, &zenith, &rp)
            .expect("top view")
            .values;
        let oblique: Vec<(Direction, Vec<Rgb>)> = views
            .iter()
            .filter(|v| v.theta > 0.0)
            .map(|&v| {
                (
                    v,
                    reference_view(&scene, v, &zenith, &rp)
                        .expect("oblique view")
                        .values,
                )
            })
            .collect();
        let t_oblique = lap(&mut clock);
        let obs: Vec<(Direction, &[Rgb])> =
            oblique.iter().map(|(d, x)| (*d, x.as_slice())).collect();
        let c = estimate_offset(&relative, &top_l, &obs, &OffsetParams::default()).expect("offset");
        let t_offset = lap(&mut clock);
        let heights = relative.shifted(c);
        clock = Instant::now();
        let refined = refine_with_parallax(
            &heights,
            &normals,
            &top_l,
            &obs,
            &RefineParams {
                crossover,
                ..RefineParams::default()
            },
            pp.max_slope,
        )
        .expect("refinement");
        let t_refine = lap(&mut clock);
        let truth = HeightMap::of_scene(&scene, n).expect("true heights");
        let (rms, shift) = truth.rms_difference(&heights).expect("sizes");
        let (rms_refined, shift_refined) = truth.rms_difference(&refined).expect("sizes");
        clock = Instant::now();
        let side = height_map_side(&heights, cells, &rebuild).expect("side information");
        let decoder = FlatDecoder::open(&side).expect("decoder");
        let t_rebuild = lap(&mut clock);
        // The VDIM error of a decoder against the exact maps (the true tile's MVC) and against
        // the true geometry filed under the decoder's own parameterization.
        let errors = |decoder: &FlatDecoder| {
            let coords: Vec<&[[f64; 2]]> = (0..views.len()).map(|v| decoder.coords(v)).collect();
            let own = vdim_error_in_own_parameterization(&scene, decoder, &views, &vdim)
                .expect("true VDIM");
            (vdim_error(&exact, &coords), own)
        };
        let est = errors(&decoder);
        let cpu_total = cpu::cpu_seconds() - cpu0;
        let mut others = Vec::new();
        for (name, h) in [
            ("estimated + parallax refinement", refined.clone()),
            ("lowest on z = 0", relative.clone()),
            ("true heights", truth.clone()),
        ] {
            let side = height_map_side(&h, cells, &rebuild).expect("side information");
            let decoder = FlatDecoder::open(&side).expect("decoder");
            others.push((name, errors(&decoder)));
        }
        println!(
            "{model}: heights RMS error {rms:.5} (constant removed), constant error {shift:+.5} \
             tile units (refined: {rms_refined:.5}, {shift_refined:+.5}); offset {c:.5}, true \
             lowest {:.5}; side {} bytes",
            truth.min(),
            side.bytes()
        );
        println!(
            "{model}: seconds: exact VDIM {t_exact:.2}, top view render {t_top:.2}, normals \
             {t_normals:.3}, integration {t_integrate:.3}, oblique renders {t_oblique:.2}, offset \
             {t_offset:.2}, refinement {t_refine:.2}, side + rebuild {t_rebuild:.2}; process CPU \
             {cpu_total:.1} s"
        );
        rows.push((model, "estimated", est));
        for (name, e) in others {
            rows.push((model, name, e));
        }
    }
    println!();
    println!(
        "| model | heights | against the exact VDIM (true tile's MVC): mean | p99 | against the \
         true geometry in the decoder's parameterization: mean | p99 |"
    );
    println!("| --- | --- | ---: | ---: | ---: | ---: |");
    for (model, name, ((mean, p99), (own_mean, own_p99))) in rows {
        println!("| {model} | {name} | {mean:.3} | {p99:.3} | {own_mean:.3} | {own_p99:.3} |");
    }
}
