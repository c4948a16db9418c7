//! Criterion benchmark of the image metrics one rd point adds (ΔE2000, SSIM, ꟻLIP): one
//! paper-scale slice (256² texels) and the default 64 slices of a point, on a smooth
//! reference against a noisy reconstruction.

use criterion::{Criterion, criterion_main};
use experiments::runner::slice_metrics::{DEFAULT_SLICES, SlicePair, score};
use std::hint::black_box;
use std::time::Duration;

fn slice(n: usize, seed: u64) -> SlicePair {
    let mut rng = btf_core::rng::SplitMix64::new(seed);
    let reference: Vec<[f32; 3]> = (0..n * n)
        .map(|i| {
            let (x, y) = ((i % n) as f32 / n as f32, (i / n) as f32 / n as f32);
            let v = 0.3 + 0.25 * (9.0 * x).sin() * (7.0 * y).cos();
            [v, 0.8 * v, 0.5 * v]
        })
        .collect();
    let recon = reference
        .iter()
        .map(|c| c.map(|x| (x + 0.05 * (rng.uniform() as f32 - 0.5)).max(0.0)))
        .collect();
    SlicePair { reference, recon }
}

fn metrics(c: &mut Criterion) {
    let n = 256;
    let one = [slice(n, 1)];
    let point: Vec<SlicePair> = (0..DEFAULT_SLICES as u64).map(|s| slice(n, s)).collect();
    let mut g = c.benchmark_group("slice-metrics");
    g.sample_size(10)
        .warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_secs(3));
    g.bench_function("one 256² slice (ΔE2000 + SSIM + FLIP)", |b| {
        b.iter(|| black_box(score(&one, n).unwrap()))
    });
    g.bench_function("64 slices of 256² (one rd_paper point)", |b| {
        b.iter(|| black_box(score(&point, n).unwrap()))
    });
    g.finish();
}

fn benches() {
    let mut c = Criterion::default().configure_from_args();
    metrics(&mut c);
}

criterion_main!(benches);
