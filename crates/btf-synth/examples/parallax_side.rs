//! Side bytes and decoder rebuild time of the geometric parallax modes, per model and mesh
//! resolution, at paper scale (N = M = 256, ubo81 views, 1 VDIM sample per texel).
//!
//! `cargo run --release -p btf-synth --example parallax_side [-- MESH_RES ...]` (default 96 230)

use btf_core::Sampling;
use btf_meso::models::{Model, ModelParams, build};
use btf_synth::flat_pipeline::{FlatDecoder, SideInfo};
use btf_synth::parallax::{ParallaxMode, RebuildParams, encode_geometry};
use btf_synth::vdim::VdimParams;
use std::time::Instant;

fn main() {
    let resolutions: Vec<usize> = std::env::args()
        .skip(1)
        .map(|a| a.parse().expect("mesh resolutions are whole numbers"))
        .collect();
    let resolutions = if resolutions.is_empty() {
        vec![96, 230]
    } else {
        resolutions
    };
    let params = RebuildParams {
        views: Sampling::Ubo81.directions(),
        vdim: VdimParams {
            resolution: 256,
            samples_per_axis: 1,
        },
        flat_resolution: 256,
        parameterization: btf_param::ParamMethod::Mvc,
    };
    println!("| model | mesh resolution | mode | side bytes | rebuild s (best of 3) |");
    println!("| --- | ---: | --- | ---: | ---: |");
    for res in resolutions {
        for model in [Model::Button, Model::Isba, Model::Pulli, Model::Sponge] {
            let tile = build(
                model,
                &ModelParams {
                    resolution: res,
                    seed: 1,
                },
            )
            .expect("model");
            let (mode, bytes) = [ParallaxMode::HeightMap, ParallaxMode::Mesh]
                .into_iter()
                .find_map(|m| encode_geometry(&tile.mesh, m, &params).ok().map(|b| (m, b)))
                .expect("a grid tile");
            let side = SideInfo::Geometry { mode, bytes };
            let best = (0..3)
                .map(|_| {
                    let clock = Instant::now();
                    FlatDecoder::open(&side).expect("rebuild");
                    clock.elapsed().as_secs_f64()
                })
                .fold(f64::INFINITY, f64::min);
            println!(
                "| {model} | {res} | {mode} | {} | {best:.3} |",
                side.bytes()
            );
        }
    }
}
