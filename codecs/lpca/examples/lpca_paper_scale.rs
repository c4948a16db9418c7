//! Encode time and one-view decode time of `lpca` at paper scale on a synthetic low-rank BTF.
//!
//! `cargo run --release -p codec-lpca --example lpca_paper_scale -- [VIEWS LIGHTS ROWS COLS] [CLUSTERS] [K] [REDUCED_DIMS] [--phases]`
//! (default 81 81 256 256, 32 clusters, k = 8, reduced_dims 32; `--phases` runs the fit once
//! more and prints the time of each phase). The input (f32, 5.2 GB at
//! the default shape) is built straight into its storage, views in parallel: four materials in
//! patches, each an albedo × cosine term plus its own Phong-like highlight, with per-texel
//! albedo and four texture factors of decaying amplitude — rank about 8 per material.

use btf_codec::conformance::bench::{Args, build_views};
use btf_codec::fixtures::directions;
use btf_codec::{Codec, EncodeInput, view_len};
use btf_core::rng::SplitMix64;
use btf_core::{Btf, BtfShape};
use codec_lpca::{Lpca, LpcaParams};
use std::time::Instant;

const MATERIALS: usize = 4;
const FACTORS: usize = 4;

fn build(shape: BtfShape, seed: u64) -> (Btf, Vec<btf_core::Direction>, Vec<btf_core::Direction>) {
    let (n, lights) = (shape.slice_texels(), shape.lights);
    let views = directions(shape.views);
    let light_dirs = directions(lights);
    let mut rng = SplitMix64::new(seed);
    let material: Vec<usize> = (0..n)
        .map(|t| {
            let (r, c) = (t / shape.cols, t % shape.cols);
            let (x, y) = (c as f64 / shape.cols as f64, r as f64 / shape.rows as f64);
            let a =
                (std::f64::consts::TAU * 2.0 * x).sin() + (std::f64::consts::TAU * 3.0 * y).cos();
            ((a + 2.0) * MATERIALS as f64 / 4.0).clamp(0.0, MATERIALS as f64 - 1.0) as usize
        })
        .collect();
    let albedo: Vec<[f32; 3]> = (0..n)
        .map(|t| {
            let a = btf_codec::fixtures::albedo(t / shape.cols, t % shape.cols);
            let m = material[t] as f32;
            [a[0] * (0.6 + 0.1 * m), a[1] * (0.9 - 0.1 * m), a[2]]
        })
        .collect();
    let u: Vec<f32> = (0..FACTORS * n).map(|_| rng.normal() as f32).collect();
    let g: Vec<f32> = (0..FACTORS * shape.views * lights * 3)
        .map(|_| rng.normal() as f32)
        .collect();
    let data = build_views(shape, |v, view| {
        let dv = views[v];
        for (l, slice) in view.chunks_exact_mut(3 * n).enumerate() {
            let dl = light_dirs[l];
            let (cl, cv) = (dl.theta.cos() as f32, dv.theta.cos() as f32);
            let cosh = ((dv.dot(dl) as f32 + 1.0) * 0.5).max(0.0);
            let base: Vec<f32> = (0..MATERIALS)
                .map(|m| (0.15 + 0.85 * cl) * (0.7 + 0.3 * cv) * (1.0 - 0.1 * m as f32))
                .collect();
            let high: Vec<f32> = (0..MATERIALS)
                .map(|m| cosh.powi(4 + 12 * m as i32) * (0.1 + 0.15 * m as f32))
                .collect();
            for ch in 0..3 {
                let col = (v * lights + l) * 3 + ch;
                let coef: Vec<f32> = (0..FACTORS)
                    .map(|f| 0.03 * 0.6f32.powi(f as i32) * g[f * shape.views * lights * 3 + col])
                    .collect();
                for t in 0..n {
                    let m = material[t];
                    let mut x = albedo[t][ch] * base[m] + high[m];
                    for (f, c) in coef.iter().enumerate() {
                        x += c * u[f * n + t];
                    }
                    slice[3 * t + ch] = x;
                }
            }
        }
    });
    (
        Btf::from_f32(shape, data).expect("shape"),
        views,
        light_dirs,
    )
}

/// User + system CPU seconds of this process so far (Linux `/proc/self/stat`, 100 ticks per
/// second), or NaN where that is not readable: on a shared machine wall time alone says
/// little.
fn cpu_seconds() -> f64 {
    let Ok(stat) = std::fs::read_to_string("/proc/self/stat") else {
        return f64::NAN;
    };
    // Fields after the parenthesized command name: state is field 3, utime 14, stime 15.
    let Some(rest) = stat.rsplit_once(')').map(|(_, r)| r) else {
        return f64::NAN;
    };
    let f: Vec<&str> = rest.split_whitespace().collect();
    let tick = |i: usize| {
        f.get(i)
            .and_then(|x| x.parse::<f64>().ok())
            .unwrap_or(f64::NAN)
    };
    (tick(11) + tick(12)) / 100.0
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args = Args::from_env()?;
    // Args' default shape is 64²; without an explicit shape this example runs paper scale.
    let explicit = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with("--"))
        .take(4)
        .filter(|a| a.parse::<usize>().is_ok())
        .count()
        == 4;
    let shape = if explicit {
        args.shape
    } else {
        BtfShape::new(81, 81, 256, 256)?
    };
    let params = LpcaParams {
        clusters: args.number(0, 32)?,
        components: args.number(1, 8)?,
        reduced_dims: args.number(2, 32)?,
        ..Default::default()
    };
    let t = Instant::now();
    let (values, views, lights) = build(shape, 1);
    println!(
        "input {shape:?} ({:.2} GB f32) built in {:.1} s",
        shape.values() as f64 * 4e-9,
        t.elapsed().as_secs_f64()
    );
    let input = EncodeInput::new(&values, &views, &lights)?;
    let codec = Lpca::new(params.clone())?;
    let (t, cpu) = (Instant::now(), cpu_seconds());
    let stream = codec.encode(&input)?;
    let encode_s = t.elapsed().as_secs_f64();
    let encode_cpu = cpu_seconds() - cpu;
    let raw8 = shape.values() as f64;
    println!(
        "lpca clusters={} k={} r={} f16: encode {encode_s:.1} s wall ({encode_cpu:.1} s CPU on {} threads), {} bytes (1:{:.0} of raw 8-bit)",
        params.clusters,
        params.components,
        params.reduced_dims,
        rayon::current_num_threads(),
        stream.len(),
        raw8 / stream.len() as f64
    );
    if args.flag("phases") {
        // The fit alone once more, for its phase times and the clustering's progress.
        let m = codec_lpca::fit::fit(
            &input,
            codec_lpca::FitSettings {
                clusters: params.clusters,
                components: params.components,
                mask: params.mask,
                reduced_dims: params.reduced_dims,
                kmeans_iterations: params.kmeans_iterations,
                iterations: params.iterations,
                seed: input.seed,
            },
        )?;
        let sizes: Vec<usize> = m.clusters.iter().map(|c| c.members.len()).collect();
        println!(
            "fit phases: sketch {:.1} s, reduced coordinates {:.1} s, clustering {:.1} s, full-space fit {:.1} s; texels moved per local-PCA round {:?}; cluster sizes {} .. {}",
            m.seconds[0],
            m.seconds[1],
            m.seconds[2],
            m.seconds[3],
            m.moved,
            sizes.iter().min().unwrap_or(&0),
            sizes.iter().max().unwrap_or(&0)
        );
    }
    let t = Instant::now();
    let decoded = Lpca::open(&stream)?;
    println!("open {:.2} s", t.elapsed().as_secs_f64());
    let mut out = vec![0.0f32; view_len(shape)];
    let mut times = Vec::new();
    let (mut se, mut ss, mut count) = (0.0f64, 0.0f64, 0usize);
    for v in (0..shape.views).step_by((shape.views / 8).max(1)) {
        let t = Instant::now();
        decoded.decode_view(v, &mut out)?;
        times.push(t.elapsed().as_secs_f64());
        let reference = values.view_f32(v);
        for (a, b) in out.iter().zip(reference.iter()) {
            se += f64::from(a - b).powi(2);
            ss += f64::from(*b).powi(2);
        }
        count += out.len();
    }
    times.sort_by(f64::total_cmp);
    // The same view again (warm caches, pages of `out` touched): the decoder's own cost, and a
    // fill of the buffer for the memory-bandwidth floor.
    let mut again = Vec::new();
    let mut fill = Vec::new();
    for _ in 0..5 {
        let t = Instant::now();
        decoded.decode_view(0, &mut out)?;
        again.push(t.elapsed().as_secs_f64());
        let t = Instant::now();
        out.fill(std::hint::black_box(0.5));
        fill.push(t.elapsed().as_secs_f64());
    }
    println!(
        "decode view 0 five times: min {:.1} ms (filling the {:.0} MB view buffer: min {:.1} ms)",
        1e3 * again.iter().copied().fold(f64::INFINITY, f64::min),
        out.len() as f64 * 4e-6,
        1e3 * fill.iter().copied().fold(f64::INFINITY, f64::min)
    );
    println!(
        "decode one view: median {:.1} ms, max {:.1} ms over {} views (one thread); rmse {:.3e} = {:.2e} × rms",
        1e3 * times[times.len() / 2],
        1e3 * times[times.len() - 1],
        times.len(),
        (se / count as f64).sqrt(),
        (se / ss).sqrt()
    );
    Ok(())
}
