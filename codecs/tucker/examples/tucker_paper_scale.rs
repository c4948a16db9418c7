//! Encode time of `tucker` at paper scale and the decode time of one view.
//!
//! `cargo run --release -p codec-tucker --example tucker_paper_scale -- [VIEWS LIGHTS ROWS COLS]
//! [TEXELS VIEW_RANK LIGHT_RANK COLOUR_RANK ITERATIONS] [--f16] [--holes] [--texel-em]` (defaults 81 81 256 256, the
//! default ranks 32 8 16 3 and 1 HOOI sweep; `--f16` stores the input as f16, half the memory; `--holes` adds a
//! Flat-BTF-like mask, encoded with EM; `--texel-em`: EM with `em_refit = "texels"`).
//!
//! The input is cheap to build straight into the storage (views in parallel) and of low
//! multilinear rank: btf-codec's smooth BTF without its highlight (albedo × light and view
//! cosines) plus 6 separable texture terms `u_f(t) g_f(v) h_f(l) k_f(ch)` with decaying
//! amplitudes, so the default ranks capture it up to f32 and f16 rounding.

use btf_codec::conformance::bench::{Args, build_views};
use btf_codec::fixtures::{albedo, directions};
use btf_codec::{Codec, EncodeInput, view_len};
use btf_core::rng::SplitMix64;
use btf_core::{Btf, BtfShape, Mask, Storage};
use codec_tucker::{EmRefit, Tucker, TuckerParams};
use rayon::prelude::*;
use std::time::Instant;

const TERMS: usize = 6;

fn build(shape: BtfShape, f16: bool) -> Btf {
    let (n, lights) = (shape.slice_texels(), shape.lights);
    let views = directions(shape.views);
    let light_dirs = directions(lights);
    let mut rng = SplitMix64::new(7);
    let u: Vec<f32> = (0..TERMS * n).map(|_| rng.normal() as f32).collect();
    let g: Vec<f32> = (0..TERMS * shape.views)
        .map(|_| rng.normal() as f32)
        .collect();
    let h: Vec<f32> = (0..TERMS * lights).map(|_| rng.normal() as f32).collect();
    let k: Vec<f32> = (0..TERMS * 3).map(|_| rng.normal() as f32).collect();
    let alb: Vec<[f32; 3]> = (0..n)
        .map(|t| albedo(t / shape.cols, t % shape.cols))
        .collect();
    let per_view = 3 * lights * n;
    let view = |v: usize, out: &mut [f32]| {
        let cv = views[v].theta.cos() as f32;
        for (l, dl) in light_dirs.iter().enumerate() {
            let cl = dl.theta.cos() as f32;
            let s = (0.15 + 0.85 * cl) * (0.8 + 0.2 * cv);
            let amp: Vec<f32> = (0..TERMS)
                .map(|f| 0.05 * 0.6f32.powi(f as i32) * g[f * shape.views + v] * h[f * lights + l])
                .collect();
            for t in 0..n {
                let mut tex = [0.0f32; 3];
                for (f, a) in amp.iter().enumerate() {
                    let x = a * u[f * n + t];
                    for (ch, y) in tex.iter_mut().enumerate() {
                        *y += x * k[f * 3 + ch];
                    }
                }
                for ch in 0..3 {
                    out[3 * (l * n + t) + ch] = alb[t][ch] * s + tex[ch];
                }
            }
        }
    };
    if f16 {
        let mut data = vec![half::f16::ZERO; shape.values()];
        data.par_chunks_mut(per_view)
            .enumerate()
            .for_each(|(v, o)| {
                let mut buf = vec![0.0f32; per_view];
                view(v, &mut buf);
                for (d, x) in o.iter_mut().zip(&buf) {
                    *d = half::f16::from_f32(*x);
                }
            });
        Btf::from_storage(shape, Storage::F16(data)).unwrap()
    } else {
        Btf::from_f32(shape, build_views(shape, view)).unwrap()
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args = Args::from_env()?;
    let shape = if std::env::args()
        .nth(1)
        .and_then(|a| a.parse::<usize>().ok())
        .is_some()
    {
        args.shape
    } else {
        BtfShape::new(81, 81, 256, 256)?
    };
    let d = TuckerParams::default();
    let p = TuckerParams {
        texels: args.number(0, d.texels)?,
        views: args.number(1, d.views)?,
        lights: args.number(2, d.lights)?,
        colours: args.number(3, d.colours)?,
        iterations: args.number(4, d.iterations)?,
        em_refit: if args.flag("texel-em") {
            EmRefit::Texels
        } else {
            EmRefit::All
        },
        ..d
    };
    let f16 = args.flag("f16");
    let t = Instant::now();
    let values = build(shape, f16);
    println!(
        "input {shape:?} ({} storage, {:.2} GB) built in {:.1} s on {} threads",
        if f16 { "f16" } else { "f32" },
        (shape.values() * if f16 { 2 } else { 4 }) as f64 / 1e9,
        t.elapsed().as_secs_f64(),
        rayon::current_num_threads()
    );
    let (views, lights) = (directions(shape.views), directions(shape.lights));
    // --holes: blobs of undefined texels (more at grazing views; the share is printed) that move with the view,
    // as in a Flat-BTF's mask.
    let mask = args.flag("holes").then(|| {
        let mut m = Mask::for_shape(&shape, true).unwrap();
        for v in 0..shape.views {
            let frac = 0.03 + 0.07 * v as f64 / (shape.views.max(2) - 1) as f64;
            let ph = 2.399_963 * v as f64;
            let tau = std::f64::consts::TAU;
            for r in 0..shape.rows {
                for c in 0..shape.cols {
                    let (x, y) = (c as f64 / shape.cols as f64, r as f64 / shape.rows as f64);
                    let p = (tau * 3.0 * x + ph).sin() * (tau * 2.0 * y + 1.3 * ph).cos();
                    if p > 1.0 - 2.0 * frac.sqrt() {
                        m.set(v, r, c, false);
                    }
                }
            }
        }
        m
    });
    let input = EncodeInput::new(&values, &views, &lights)?;
    let input = match &mask {
        Some(m) => {
            let undefined = (0..shape.views)
                .map(|v| {
                    (0..shape.rows * shape.cols)
                        .filter(|&t| !m.get(v, t / shape.cols, t % shape.cols))
                        .count()
                })
                .sum::<usize>();
            println!(
                "mask: {:.1} % of the texel-views undefined",
                100.0 * undefined as f64 / (shape.views * shape.rows * shape.cols) as f64
            );
            input.with_mask(m)?
        }
        None => input,
    };
    let codec = Tucker::new(p.clone())?;
    let t = Instant::now();
    let (_, report) = codec_tucker::fit::fit(&input, codec.fit_settings(shape)?)?;
    println!(
        "fit alone: {:.1} s, {} passes, {} EM rounds (Gram {:.1} s, projection + texel mode {:.1} s, HOOI contraction + small modes {:.1} s)",
        t.elapsed().as_secs_f64(),
        report.passes,
        report.em_rounds,
        report.seconds[0],
        report.seconds[1],
        report.seconds[2]
    );
    let t = Instant::now();
    let stream = codec.encode(&input)?;
    let encode_s = t.elapsed().as_secs_f64();
    let raw8 = shape.values() as f64;
    println!(
        "tucker {:?} iterations {}: encode {encode_s:.1} s, {} bytes (1:{:.0} of raw 8-bit)",
        codec.ranks_for(shape)?,
        p.iterations,
        stream.len(),
        raw8 / stream.len() as f64
    );
    let t = Instant::now();
    let decoded = Tucker::open(&stream)?;
    let open_s = t.elapsed().as_secs_f64();
    let mut out = vec![0.0f32; view_len(shape)];
    let mut times = Vec::new();
    let (mut se, mut ss) = (0.0f64, 0.0f64);
    for v in (0..shape.views).step_by((shape.views / 8).max(1)) {
        let t = Instant::now();
        decoded.decode_view(v, &mut out)?;
        times.push(t.elapsed().as_secs_f64() * 1e3);
        let reference = values.view_f32(v);
        for (a, b) in reference.iter().zip(&out) {
            se += f64::from(a - b).powi(2);
            ss += f64::from(*a).powi(2);
        }
    }
    times.sort_by(f64::total_cmp);
    println!(
        "open {:.1} ms; decode one view: median {:.1} ms, max {:.1} ms over {} views; relative rmse {:.2e}",
        open_s * 1e3,
        times[times.len() / 2],
        times[times.len() - 1],
        times.len(),
        (se / ss).sqrt()
    );
    Ok(())
}
