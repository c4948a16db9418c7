//! Criterion benchmarks of the hot kernels on the button tile (mesh resolution 48, 4608
//! triangles) at 64 x 64 texels: primary rays of one view, shadow rays of one light,
//! one Flat-BTF view, one VDIM view, one reconstruction; one 256² push-pull image, one
//! rasterized 1024² shadow map, one ΔE comparison. Small enough for about 1 minute.

use btf_core::{Direction, PushPull};
use btf_meso::{Model, ModelParams};
use btf_synth::Scene;
use btf_synth::flat::FlatBtfBuilder;
use btf_synth::parallel::ParallelCaster;
use btf_synth::pipeline::reconstruct;
use btf_synth::reference::{ReferenceParams, reference_view};
use btf_synth::vdim::{VdimParams, vdim_view};
use criterion::{Criterion, criterion_main};
use glam::DVec3;
use std::hint::black_box;
use std::time::Duration;

fn kernels(c: &mut Criterion) {
    let tile = btf_meso::models::build(Model::Button, &ModelParams::new(48, 1)).unwrap();
    let param = btf_param::mean_value(&tile.mesh).unwrap();
    let n = 64;
    let gi = btf_param::geometry_image(&tile.mesh, &param, &tile.material.albedo, n, 2).unwrap();
    let scene = Scene::new(&tile.mesh, tile.material.clone()).unwrap();
    let view = Direction::from_degrees(45.0, 30.0);
    let light = Direction::from_degrees(60.0, 200.0);
    let lights: Vec<Direction> = (0..9)
        .map(|k| Direction::from_degrees(10.0 * (k % 8) as f64, 40.0 * k as f64))
        .collect();
    let tracer = scene.tracer();
    let v = DVec3::from_array(view.to_vec());
    let l = DVec3::from_array(light.to_vec());
    let mut g = c.benchmark_group("btf-synth");
    g.sample_size(10)
        .warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_secs(2));
    g.bench_function(
        "primary rays of one view (64x64, caster build included)",
        |b| {
            b.iter(|| {
                let caster = ParallelCaster::new(tracer, v);
                let mut hits = 0;
                for k in 0..n * n {
                    let x = ((k % n) as f64 + 0.5) / n as f64;
                    let y = ((k / n) as f64 + 0.5) / n as f64;
                    hits += usize::from(caster.first_hit(tracer, x, y).is_some());
                }
                black_box(hits)
            })
        },
    );
    let caster = ParallelCaster::new(tracer, v);
    let points: Vec<_> = (0..n * n)
        .filter_map(|k| {
            let x = ((k % n) as f64 + 0.5) / n as f64;
            let y = ((k / n) as f64 + 0.5) / n as f64;
            caster.first_hit(tracer, x, y).map(|h| scene.surface(&h))
        })
        .collect();
    let lc = ParallelCaster::new(tracer, l);
    g.bench_function(
        "shadow rays of one light (64x64 points, parallel caster)",
        |b| b.iter(|| black_box(points.iter().filter(|p| lc.sees(p)).count())),
    );
    g.bench_function("shadow rays of one light (64x64 points, BVH tracer)", |b| {
        b.iter(|| black_box(points.iter().filter(|p| scene.sees(p, l)).count()))
    });
    let params = ReferenceParams {
        resolution: n,
        ..Default::default()
    };
    g.bench_function("reference view (64x64, 9 lights)", |b| {
        b.iter(|| black_box(reference_view(&scene, view, &lights, &params).unwrap()))
    });
    let builder = FlatBtfBuilder::new(&scene, &gi, &lights).unwrap();
    g.bench_function("Flat-BTF view (64x64, 9 lights)", |b| {
        b.iter(|| black_box(builder.view(view).unwrap()))
    });
    let flat = builder.view(view).unwrap();
    let pp = PushPull::default();
    g.bench_function("push-pull fill of one Flat-BTF view (9 lights)", |b| {
        b.iter(|| black_box(builder.fill(&flat, &pp)))
    });
    let vp = VdimParams {
        resolution: n,
        samples_per_axis: 2,
    };
    g.bench_function("VDIM view (64x64, 2x2 samples)", |b| {
        b.iter(|| black_box(vdim_view(&scene, &param.uv, view, &vp).unwrap()))
    });
    let filled = builder.fill(&flat, &pp);
    let vdim = vdim_view(&scene, &param.uv, view, &vp).unwrap();
    g.bench_function("reconstruction (64x64, 9 lights)", |b| {
        b.iter(|| black_box(reconstruct(&filled, n, &vdim, n, lights.len()).unwrap()))
    });
    // One 256² push-pull image with 43 % holes (the paper-scale Flat-BTF hole fraction),
    // in blobs so every pyramid level has work.
    let big = 256;
    let mask: Vec<bool> = (0..big * big)
        .map(|k| {
            let (x, y) = ((k % big) as f64, (k / big) as f64);
            ((x * 0.07).sin() * (y * 0.05).cos() + 0.2 * (x * 0.9 + y * 1.3).sin()) > -0.15
        })
        .collect();
    let image: Vec<[f32; 3]> = (0..big * big)
        .map(|k| [(k % 97) as f32 / 97.0, 0.5, (k % 13) as f32 / 13.0])
        .collect();
    let mask_bits = btf_core::ImageMask::from_bools(big, big, &mask).unwrap();
    g.bench_function("push-pull of one 256x256 image (43% holes)", |b| {
        b.iter(|| {
            let mut img = image.clone();
            btf_core::Filler::fill_slice(&pp, big, big, &mut img, &mask_bits).unwrap();
            black_box(img)
        })
    });
    g.bench_function("shadow map 1024x1024 by rasterization (one light)", |b| {
        b.iter(|| black_box(lc.heights(tracer, 1024)))
    });
    let other: Vec<[f32; 3]> = image.iter().map(|c| c.map(|x| x * 0.97 + 0.01)).collect();
    g.bench_function("compare_view dE76 of 65536 values", |b| {
        b.iter(|| black_box(btf_synth::pipeline::compare_view(&image, &other).unwrap()))
    });
    g.bench_function("rgb_to_lab (f64, one colour a call) of 65536 values", |b| {
        b.iter(|| {
            let lab: Vec<[f64; 3]> = other.iter().map(|&c| btf_core::rgb_to_lab(c)).collect();
            black_box(lab)
        })
    });
    g.bench_function("rgb_to_lab_f32 (vectorized block) of 65536 values", |b| {
        let mut lab = vec![[0.0f32; 3]; other.len()];
        b.iter(|| {
            btf_core::rgb_to_lab_f32(&other, &mut lab);
            black_box(lab[7])
        })
    });
    let lab = btf_synth::pipeline::lab_view(&image);
    g.bench_function(
        "compare_lab dE76 of 65536 values (cached reference Lab)",
        |b| b.iter(|| black_box(btf_synth::pipeline::compare_lab(&lab, &other, None).unwrap())),
    );
    g.finish();
}

// The macro generates an undocumented public function.
#[allow(missing_docs)]
mod group {
    criterion::criterion_group!(benches, super::kernels);
}
use group::benches;
criterion_main!(benches);
