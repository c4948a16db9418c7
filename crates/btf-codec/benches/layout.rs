//! Criterion benchmark of the f16 de-interleave that every `pca-global` and `tucker` pass runs
//! ([`btf_codec::layout::deinterleave_rgb_f16`]), on one thread, in the order a pass reads a
//! paper-scale view (81 lights × 256² texels × 3, f16, 32 MB): spans of 1024 texels, per light
//! a run of 3 · 1024 values de-interleaved into one 1 MB span buffer; four views (128 MB, out
//! of the caches). The anchor is a read of the same bytes (an OR over their bits): the memory
//! floor of the pass.

use btf_codec::layout::deinterleave_rgb_f16;
use criterion::{Criterion, Throughput, criterion_main};
use half::f16;
use std::hint::black_box;
use std::time::Duration;

const LIGHTS: usize = 81;
const TEXELS: usize = 256 * 256;
const SPAN: usize = 1024;
const VIEWS: usize = 4;

fn layout(c: &mut Criterion) {
    let view = 3 * LIGHTS * TEXELS;
    let src: Vec<f16> = (0..VIEWS * view)
        .map(|i| f16::from_f32((i % 1013) as f32 * 0.003))
        .collect();
    let mut buf = vec![0.0f32; 3 * LIGHTS * SPAN];
    let mut g = c.benchmark_group("layout");
    g.throughput(Throughput::Bytes((2 * src.len()) as u64))
        .sample_size(10)
        .warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_secs(4));
    g.bench_function("deinterleave_rgb_f16, 4 paper-scale views by spans", |b| {
        b.iter(|| {
            for v in 0..VIEWS {
                let x = &src[v * view..(v + 1) * view];
                for t0 in (0..TEXELS).step_by(SPAN) {
                    for (l, cols) in buf.chunks_exact_mut(3 * SPAN).enumerate() {
                        let s = &x[3 * (l * TEXELS + t0)..3 * (l * TEXELS + t0 + SPAN)];
                        let (c0, rest) = cols.split_at_mut(SPAN);
                        let (c1, c2) = rest.split_at_mut(SPAN);
                        deinterleave_rgb_f16(s, [c0, c1, c2], [0.1, 0.2, 0.3]);
                    }
                    black_box(&buf);
                }
            }
        })
    });
    g.bench_function("read the same bytes (OR of the bits)", |b| {
        b.iter(|| black_box(src.iter().fold(0u16, |a, x| a | x.to_bits())))
    });
    g.finish();
}

fn benches() {
    let mut c = Criterion::default().configure_from_args();
    layout(&mut c);
}

criterion_main!(benches);
