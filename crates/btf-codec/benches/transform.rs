//! Criterion benchmark of the `sqrt` value transform on f16 storage (what a codec with
//! `transform = "sqrt"` pays once per encode: one transformed copy of its input) against the
//! per-value path it could have been (`half`'s `to_f32` / `from_f32` per value), on
//! 81 × 81 × 64² values (80 M, 1/16 of a paper-scale BTF); and the inverse on one decoded
//! paper-scale view (81 lights × 256² texels × 3).

use btf_codec::transform::Transform;
use btf_core::{Btf, BtfShape, Storage};
use criterion::{Criterion, Throughput, criterion_main};
use half::f16;
use rayon::prelude::*;
use std::hint::black_box;
use std::time::Duration;

fn transform(c: &mut Criterion) {
    let shape = BtfShape::new(81, 81, 64, 64).expect("shape");
    let values: Vec<f16> = (0..shape.values())
        .map(|i| f16::from_f32((i % 1013) as f32 * 0.003))
        .collect();
    let btf = Btf::from_storage(shape, Storage::F16(values)).expect("btf");
    let mut g = c.benchmark_group("transform-sqrt");
    g.throughput(Throughput::Elements(shape.values() as u64))
        .sample_size(10)
        .warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_secs(4));
    g.bench_function("apply, f16, 80 M values", |b| {
        b.iter(|| black_box(Transform::Sqrt.apply(&btf)))
    });
    let Storage::F16(src) = btf.storage() else {
        unreachable!()
    };
    g.bench_function("per-value half conversions, f16, 80 M values", |b| {
        b.iter(|| {
            let out: Vec<f16> = src
                .par_iter()
                .map(|v| f16::from_f32(v.to_f32().max(0.0).sqrt()))
                .collect();
            black_box(out)
        })
    });
    let mut view = vec![0.25f32; 81 * 256 * 256 * 3];
    g.throughput(Throughput::Elements(view.len() as u64));
    g.bench_function("inverse in place, one 256² view (16 M values)", |b| {
        b.iter(|| Transform::Sqrt.inverse_in_place(black_box(&mut view)))
    });
    g.finish();
}

fn benches() {
    let mut c = Criterion::default().configure_from_args();
    transform(&mut c);
}

criterion_main!(benches);
