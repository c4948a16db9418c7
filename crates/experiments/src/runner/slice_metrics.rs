//! The image metrics the BTF literature reports besides ΔE76 and PSNR, on a fixed subset of
//! rendered slices (one view, one light, N × N texels): mean CIEDE2000
//! ([`btf_core::delta_e2000`]), SSIM ([`btf_core::ssim()`], Wang et al. 2004) and ꟻLIP
//! (Andersson et al. 2020, NVIDIA's reference implementation through the `nv-flip` crate).
//!
//! - **Which slices.** `image_slices` (an `rd` key, default [`DEFAULT_SLICES`]) spread evenly
//!   over the view-major list of the views × lights slices ([`pick`]): every view and light
//!   region is represented and the same slices are scored for every codec of a plan. When the
//!   plan has no more slices than that, every slice is scored. A subset, because ꟻLIP costs
//!   ≈ 40 ms per 256² slice on one core here: all 6561 slices of a paper-scale point would
//!   add ≈ 4 minutes to it; 64 slices add ≈ 1.5 s.
//! - **What is compared.** ΔE2000 on the linear values (the same CIELAB as ΔE76). SSIM and
//!   ꟻLIP on the slice as a display shows it ([`btf_core::display_srgb`]: clamped to [0, 1],
//!   sRGB-encoded); ꟻLIP is LDR ꟻLIP on 8-bit sRGB at 67 pixels per degree (the crate's
//!   default: a 0.7 m wide 4K display seen from 0.7 m), one slice texel per pixel.
//! - **Rows.** `de2000_mean` and `flip` (means over the scored slices' texels), `ssim`
//!   (mean over their pixels and channels): every rd point and the preconditioning floor.

use anyhow::{Context, Result};
use btf_core::{Rgb, delta_e2000, display_srgb, rgb_to_lab, ssim};
use rayon::prelude::*;

/// Slices scored per model when the file does not say (`image_slices`).
pub const DEFAULT_SLICES: usize = 64;

/// The `count` slices `(view, light)` scored of a `views × lights` plan, in view-major order:
/// the centres of `count` equal runs of the view-major slice list (all slices when there are
/// no more than `count`).
pub fn pick(views: usize, lights: usize, count: usize) -> Vec<(usize, usize)> {
    let total = views * lights;
    let chosen: Vec<usize> = if count >= total {
        (0..total).collect()
    } else {
        (0..count)
            .map(|k| ((2 * k + 1) * total) / (2 * count))
            .collect()
    };
    chosen
        .into_iter()
        .map(|i| (i / lights, i % lights))
        .collect()
}

/// One slice kept for scoring: the reference (linear RGB) and the reconstruction.
pub struct SlicePair {
    /// The reference slice, N² linear RGB texels, row-major.
    pub reference: Vec<Rgb>,
    /// The decoded (and reconstructed) slice, the same layout.
    pub recon: Vec<Rgb>,
}

/// The means over the scored slices.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SliceScores {
    /// Mean CIEDE2000 over the slices' texels.
    pub de2000_mean: f64,
    /// Mean SSIM over the slices' pixels and channels.
    pub ssim: f64,
    /// Mean LDR ꟻLIP over the slices' pixels.
    pub flip_mean: f64,
    /// Slices scored (0: the metrics are NaN).
    pub slices: usize,
}

impl SliceScores {
    /// The rows' metric names and values.
    pub fn metrics(&self) -> [(&'static str, f64); 3] {
        [
            ("de2000_mean", self.de2000_mean),
            ("ssim", self.ssim),
            ("flip", self.flip_mean),
        ]
    }
}

/// Scores `pairs` of `n × n` slices, in parallel over slices (ꟻLIP runs on one core a slice).
pub fn score(pairs: &[SlicePair], n: usize) -> Result<SliceScores> {
    let per_slice: Vec<[f64; 3]> = pairs
        .par_iter()
        .map(|p| score_slice(p, n))
        .collect::<Result<_>>()?;
    let k = per_slice.len();
    let mean = |i: usize| {
        if k == 0 {
            f64::NAN
        } else {
            per_slice.iter().map(|s| s[i]).sum::<f64>() / k as f64
        }
    };
    Ok(SliceScores {
        de2000_mean: mean(0),
        ssim: mean(1),
        flip_mean: mean(2),
        slices: k,
    })
}

/// ΔE2000 mean, SSIM and ꟻLIP mean of one slice.
fn score_slice(p: &SlicePair, n: usize) -> Result<[f64; 3]> {
    let texels = n * n;
    anyhow::ensure!(
        p.reference.len() == texels && p.recon.len() == texels,
        "slice metrics: slices of {} and {} texels, expected {n} x {n} = {texels}",
        p.reference.len(),
        p.recon.len()
    );
    let de2000 = p
        .reference
        .iter()
        .zip(&p.recon)
        .map(|(&a, &b)| delta_e2000(rgb_to_lab(a), rgb_to_lab(b)))
        .sum::<f64>()
        / texels.max(1) as f64;
    let a: Vec<[f32; 3]> = p.reference.iter().map(|&c| display_srgb(c)).collect();
    let b: Vec<[f32; 3]> = p.recon.iter().map(|&c| display_srgb(c)).collect();
    let s = ssim(&a, &b, n, n).context("slice metrics: SSIM")?;
    Ok([de2000, s, flip_mean(&a, &b, n)])
}

/// LDR ꟻLIP mean of two `n × n` display images (values in [0, 1]).
fn flip_mean(a: &[[f32; 3]], b: &[[f32; 3]], n: usize) -> f64 {
    if n == 0 {
        return 0.0;
    }
    let to8 = |img: &[[f32; 3]]| -> Vec<u8> {
        img.iter()
            .flat_map(|p| p.map(|x| (x * 255.0).round().clamp(0.0, 255.0) as u8))
            .collect()
    };
    let side = n as u32;
    let map = nv_flip::flip(
        nv_flip::FlipImageRgb8::with_data(side, side, &to8(a)),
        nv_flip::FlipImageRgb8::with_data(side, side, &to8(b)),
        nv_flip::DEFAULT_PIXELS_PER_DEGREE,
    );
    f64::from(nv_flip::FlipPool::from_image(&map).mean())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn picks_spread_over_views_and_lights() {
        let s = pick(81, 81, 64);
        assert_eq!(s.len(), 64);
        assert!(s.windows(2).all(|w| w[0] < w[1]), "view-major, no repeats");
        let views: std::collections::BTreeSet<_> = s.iter().map(|p| p.0).collect();
        let lights: std::collections::BTreeSet<_> = s.iter().map(|p| p.1).collect();
        assert!(
            views.len() >= 60 && lights.len() >= 40,
            "{views:?} {lights:?}"
        );
        assert!(s.first().unwrap().0 <= 1 && s.last().unwrap().0 >= 79);
        assert_eq!(pick(3, 4, 64).len(), 12);
        assert_eq!(pick(3, 4, 0).len(), 0);
    }

    fn pair(n: usize, noise: f32) -> SlicePair {
        let mut rng = btf_core::rng::SplitMix64::new(3);
        let reference: Vec<Rgb> = (0..n * n)
            .map(|i| {
                let v = 0.2 + 0.6 * ((i % n) as f32 / n as f32);
                [v, 0.5 * v, 0.3]
            })
            .collect();
        let recon = reference
            .iter()
            .map(|c| c.map(|x| (x + noise * (rng.uniform() as f32 - 0.5)).max(0.0)))
            .collect();
        SlicePair { reference, recon }
    }

    #[test]
    fn identical_slices_score_perfectly_and_noise_scores_worse() {
        let same = score(&[pair(24, 0.0)], 24).unwrap();
        assert_eq!(same.slices, 1);
        assert!(same.de2000_mean.abs() < 1e-9 && same.flip_mean.abs() < 1e-9);
        assert!((same.ssim - 1.0).abs() < 1e-12);
        let a = score(&[pair(24, 0.05)], 24).unwrap();
        let b = score(&[pair(24, 0.3)], 24).unwrap();
        assert!(
            a.de2000_mean > 0.0 && b.de2000_mean > a.de2000_mean,
            "{a:?} {b:?}"
        );
        assert!(a.ssim < 1.0 && b.ssim < a.ssim, "{a:?} {b:?}");
        assert!(a.flip_mean > 0.0 && b.flip_mean > a.flip_mean && b.flip_mean <= 1.0);
    }

    #[test]
    fn a_uniform_shift_has_the_closed_form_de2000() {
        // A grey slice against a lighter grey one: every texel has the same ΔE2000, so the
        // mean equals the formula on one pair (the slice mean adds nothing).
        let n = 8;
        let p = SlicePair {
            reference: vec![[0.2; 3]; n * n],
            recon: vec![[0.25; 3]; n * n],
        };
        let s = score(&[p], n).unwrap();
        // Neutral colours: ΔE2000 = |ΔL*| / S_L, S_L = 1 + 0.015 (L̄ − 50)² / √(20 + (L̄ − 50)²).
        let (l1, l2) = (rgb_to_lab([0.2; 3])[0], rgb_to_lab([0.25; 3])[0]);
        let d = 0.5 * (l1 + l2) - 50.0;
        let expected = (l2 - l1) / (1.0 + 0.015 * d * d / (20.0 + d * d).sqrt());
        assert!(
            (s.de2000_mean - expected).abs() < 1e-6,
            "{} vs {expected}",
            s.de2000_mean
        );
        assert!(score(&[], n).unwrap().ssim.is_nan());
    }
}
