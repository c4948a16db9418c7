//! The masked benchmark input shared by the `pca_global_masked` and `randomized_svd_anchor`
//! examples: built straight into the f32 storage (views in parallel), deterministic for its
//! arguments.

use btf_codec::conformance::bench::build_views;
use btf_codec::fixtures::{albedo, directions};
use btf_core::rng::SplitMix64;
use btf_core::{Btf, BtfShape, Direction, Mask};

/// Texture factors on top of the smooth BTF (amplitude `0.08 · 0.7^f`).
pub const FACTORS: usize = 12;
/// Standard deviation of the Gaussian noise added to every value.
pub const NOISE: f32 = 0.002;
/// Value stored at undefined texels ("don't care" for the codec).
pub const GARBAGE: f32 = 0.5;

/// The benchmark input.
pub struct Input {
    /// Values (f32).
    pub values: Btf,
    /// View directions.
    pub views: Vec<Direction>,
    /// Light directions.
    pub lights: Vec<Direction>,
    /// Defined texels, when holes were asked for.
    pub mask: Option<Mask>,
}

/// The hole pattern of view v at texel (x, y) ∈ [0, 1)²: blobs about a third of the tile
/// apart that move with the view (a threshold on it picks the holes).
fn pattern(v: usize, x: f64, y: f64) -> f64 {
    let ph = 2.399_963 * v as f64;
    let tau = std::f64::consts::TAU;
    (tau * 3.0 * x + ph).sin() * (tau * 2.0 * y + 1.3 * ph).cos()
}

/// The smooth fixture (btf-codec's `smooth`: albedo × cosines + a highlight) plus
/// [`FACTORS`] random texture factors with decaying amplitudes and noise σ = [`NOISE`]: a
/// full-rank matrix with a decaying spectrum. `holes = Some((lo, hi))` masks out about `lo`
/// of the texels of the zenith view up to `hi` at 75° and writes [`GARBAGE`] there.
pub fn build(shape: BtfShape, holes: Option<(f64, f64)>, seed: u64) -> Input {
    let (n, lights) = (shape.slice_texels(), shape.lights);
    let views = directions(shape.views);
    let light_dirs = directions(lights);
    let mut rng = SplitMix64::new(seed);
    let u: Vec<f32> = (0..FACTORS * n).map(|_| rng.normal() as f32).collect();
    let g: Vec<f32> = (0..FACTORS * shape.views * lights * 3)
        .map(|_| rng.normal() as f32)
        .collect();
    let amp: Vec<f32> = (0..FACTORS).map(|f| 0.08 * 0.7f32.powi(f as i32)).collect();
    let alb: Vec<[f32; 3]> = (0..n)
        .map(|t| albedo(t / shape.cols, t % shape.cols))
        .collect();
    let per_view = 3 * lights * n;
    let mut data = build_views(shape, |v, view| {
        let dv = views[v];
        let mut noise = SplitMix64::new(seed ^ (0x9e37_79b9 + v as u64));
        let mut coef = [0.0f32; FACTORS];
        for (l, slice) in view.chunks_exact_mut(3 * n).enumerate() {
            let dl = light_dirs[l];
            let (cl, cv) = (dl.theta.cos() as f32, dv.theta.cos() as f32);
            let h = ((dv.dot(dl) as f32 + 1.0) * 0.5).powi(8) * 0.3;
            for ch in 0..3 {
                let col = (v * lights + l) * 3 + ch;
                for (f, c) in coef.iter_mut().enumerate() {
                    *c = amp[f] * g[f * shape.views * lights * 3 + col];
                }
                for t in 0..n {
                    let mut x = alb[t][ch] * (0.15 + 0.85 * cl) * (0.8 + 0.2 * cv) + h;
                    for (f, c) in coef.iter().enumerate() {
                        x += c * u[f * n + t];
                    }
                    slice[3 * t + ch] = x + NOISE * noise.normal() as f32;
                }
            }
        }
    });
    let mask = holes.map(|(lo, hi)| {
        let mut m = Mask::for_shape(&shape, true).expect("mask shape");
        for (v, dv) in views.iter().enumerate() {
            // The `frac` quantile of the pattern over the view's texels is the threshold.
            let frac = lo + (hi - lo) * (dv.theta.to_degrees() / 75.0).clamp(0.0, 1.0);
            let p: Vec<f64> = (0..n)
                .map(|t| {
                    let (r, c) = (t / shape.cols, t % shape.cols);
                    pattern(
                        v,
                        c as f64 / shape.cols as f64,
                        r as f64 / shape.rows as f64,
                    )
                })
                .collect();
            let mut sorted = p.clone();
            sorted.sort_by(f64::total_cmp);
            let holes = ((frac * n as f64).round() as usize).min(n);
            for (t, &x) in p.iter().enumerate() {
                if holes > 0 && x <= sorted[holes - 1] {
                    m.set(v, t / shape.cols, t % shape.cols, false);
                    for l in 0..lights {
                        let i = v * per_view + 3 * (l * n + t);
                        data[i..i + 3].fill(GARBAGE);
                    }
                }
            }
        }
        m
    });
    Input {
        values: Btf::from_f32(shape, data).expect("fixture shape"),
        views,
        lights: light_dirs,
        mask,
    }
}
