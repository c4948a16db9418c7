//! How many samples per texel a reference BTF needs (issue 11 item 5): the mean CIELAB ΔE76 of
//! the reference at S × S samples against the one at 8 × 8, per model, at paper scale
//! (N = 256, mesh resolution 96, exact visibility) over a regular subset of the ubo81 views and
//! lights (every STRIDE-th of each; every texel), with the time each S takes.
//!
//! `cargo run --release -p btf-synth --example antialias [-- N STRIDE S...]`
//! (default 256 8 1 2 3 4)

use btf_core::color::{delta_e76, rgb_to_lab};
use btf_core::{Direction, Rgb, Sampling};
use btf_meso::models::{Model, ModelParams, build};
use btf_synth::Scene;
use btf_synth::reference::{ReferenceParams, Visibility, reference_view};
use rayon::prelude::*;
use std::time::Instant;

const TRUTH: usize = 8;

fn main() {
    let args: Vec<usize> = std::env::args()
        .skip(1)
        .map(|a| {
            a.parse()
                .expect("arguments are whole numbers: N STRIDE S...")
        })
        .collect();
    let n = args.first().copied().unwrap_or(256);
    let stride = args.get(1).copied().unwrap_or(8).max(1);
    let ss: Vec<usize> = if args.len() > 2 {
        args[2..].to_vec()
    } else {
        vec![1, 2, 3, 4]
    };
    let pick = |d: Vec<Direction>| d.into_iter().step_by(stride).collect::<Vec<_>>();
    let views = pick(Sampling::Ubo81.directions());
    let lights = pick(Sampling::Ubo81.directions());
    println!(
        "N = {n}, {} views x {} lights (every {stride}th of ubo81), mesh resolution 96, \
         against {TRUTH}x{TRUTH} samples; {} threads",
        views.len(),
        lights.len(),
        rayon::current_num_threads()
    );
    let head: Vec<String> = ss.iter().map(|s| format!("S = {s}")).collect();
    println!(
        "| model | {} | s at S = {} |",
        head.join(" | "),
        ss.join_text()
    );
    println!("| --- |{}", " ---: |".repeat(ss.len() + 1));
    let render = |scene: &Scene, s: usize| -> (Vec<Vec<Rgb>>, f64) {
        let params = ReferenceParams {
            resolution: n,
            samples_per_axis: s,
            visibility: Visibility::Exact,
        };
        let clock = Instant::now();
        let out = views
            .iter()
            .map(|&v| reference_view(scene, v, &lights, &params).unwrap().values)
            .collect();
        (out, clock.elapsed().as_secs_f64())
    };
    for model in [Model::Button, Model::Isba, Model::Pulli, Model::Sponge] {
        let tile = build(
            model,
            &ModelParams {
                resolution: 96,
                seed: 1,
            },
        )
        .unwrap();
        let scene = Scene::new(&tile.mesh, tile.material.clone()).unwrap();
        let (truth, _) = render(&scene, TRUTH);
        let truth_lab: Vec<Vec<[f64; 3]>> = truth
            .iter()
            .map(|v| v.par_iter().map(|&c| rgb_to_lab(c)).collect())
            .collect();
        let mut errors = Vec::new();
        let mut times = Vec::new();
        for &s in &ss {
            let (vals, secs) = render(&scene, s);
            let (sum, count) = vals
                .iter()
                .zip(&truth_lab)
                .map(|(a, b)| {
                    let e: f64 = a
                        .par_iter()
                        .zip(b)
                        .map(|(&x, &y)| delta_e76(rgb_to_lab(x), y))
                        .sum();
                    (e, a.len())
                })
                .fold((0.0, 0usize), |(s, c), (e, k)| (s + e, c + k));
            errors.push(format!("{:.3}", sum / count as f64));
            times.push(format!("{secs:.1}"));
        }
        println!(
            "| {model} | {} | {} |",
            errors.join(" | "),
            times.join(" / ")
        );
    }
}

trait JoinText {
    fn join_text(&self) -> String;
}

impl JoinText for Vec<usize> {
    fn join_text(&self) -> String {
        self.iter()
            .map(|s| s.to_string())
            .collect::<Vec<_>>()
            .join(" / ")
    }
}
