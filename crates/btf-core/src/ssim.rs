//! SSIM, the structural similarity index of Wang, Bovik, Sheikh and Simoncelli (2004), on
//! display-encoded RGB images: the image-quality number BTF compression papers report next
//! to ΔE and PSNR.
//!
//! Conventions (those of the paper's reference implementation, stated so that numbers can be
//! compared): values in [0, 1] (dynamic range L = 1), K1 = 0.01, K2 = 0.03, an 11 × 11
//! Gaussian window with σ = 1.5, SSIM computed per channel and averaged over every pixel and
//! the three channels. At the image border the window is cut and its weights renormalized
//! (every pixel gets a value, so small test images work), where the reference implementation
//! drops a 5-pixel border. [`display_srgb`] turns linear RGB into the values compared:
//! clamped to [0, 1], then sRGB-encoded, as a display shows them.

use crate::color::srgb_encode;
use thiserror::Error;

/// K1 of the luminance term.
pub const K1: f64 = 0.01;
/// K2 of the contrast–structure term.
pub const K2: f64 = 0.03;
/// σ of the Gaussian window, in pixels.
pub const SIGMA: f64 = 1.5;
/// Radius of the window: 11 × 11 pixels.
pub const RADIUS: usize = 5;

/// A failed SSIM.
#[derive(Debug, Error, PartialEq, Eq)]
pub enum SsimError {
    /// An image does not hold `width · height` pixels.
    #[error("{what} image: {found} pixels, expected {width} x {height} = {}", width * height)]
    Size {
        /// Which image: `reference` or `test`.
        what: &'static str,
        /// Pixels it holds.
        found: usize,
        /// The width given.
        width: usize,
        /// The height given.
        height: usize,
    },
}

/// Linear RGB as a display shows it: each channel clamped to [0, 1] and sRGB-encoded.
pub fn display_srgb(rgb: [f32; 3]) -> [f32; 3] {
    rgb.map(|x| srgb_encode(if x.is_nan() { 0.0 } else { x.clamp(0.0, 1.0) }).min(1.0))
}

/// The mean SSIM of `test` against `reference`, both `width × height` row-major RGB images
/// of display values in [0, 1]: 1 for identical images, lower for worse.
///
/// Errors: an image of another size.
pub fn ssim(
    reference: &[[f32; 3]],
    test: &[[f32; 3]],
    width: usize,
    height: usize,
) -> Result<f64, SsimError> {
    for (what, img) in [("reference", reference), ("test", test)] {
        if img.len() != width * height {
            return Err(SsimError::Size {
                what,
                found: img.len(),
                width,
                height,
            });
        }
    }
    if width == 0 || height == 0 {
        return Ok(1.0);
    }
    let window = gaussian_window();
    let (c1, c2) = ((K1 * K1), (K2 * K2));
    let mut total = 0.0;
    for ch in 0..3 {
        let x: Vec<f64> = reference.iter().map(|p| f64::from(p[ch])).collect();
        let y: Vec<f64> = test.iter().map(|p| f64::from(p[ch])).collect();
        let products = |f: &dyn Fn(f64, f64) -> f64| -> Vec<f64> {
            x.iter().zip(&y).map(|(&a, &b)| f(a, b)).collect()
        };
        let mx = blur(&x, width, height, &window);
        let my = blur(&y, width, height, &window);
        let mxx = blur(&products(&|a, _| a * a), width, height, &window);
        let myy = blur(&products(&|_, b| b * b), width, height, &window);
        let mxy = blur(&products(&|a, b| a * b), width, height, &window);
        for i in 0..x.len() {
            let (ux, uy) = (mx[i], my[i]);
            // Variances may round a hair below zero in flat regions.
            let sxx = (mxx[i] - ux * ux).max(0.0);
            let syy = (myy[i] - uy * uy).max(0.0);
            let sxy = mxy[i] - ux * uy;
            total += ((2.0 * ux * uy + c1) * (2.0 * sxy + c2))
                / ((ux * ux + uy * uy + c1) * (sxx + syy + c2));
        }
    }
    Ok(total / (3 * width * height) as f64)
}

/// The 1D Gaussian weights of the separable window (unnormalized: [`blur`] normalizes).
fn gaussian_window() -> [f64; 2 * RADIUS + 1] {
    std::array::from_fn(|i| {
        let d = i as f64 - RADIUS as f64;
        (-d * d / (2.0 * SIGMA * SIGMA)).exp()
    })
}

/// The separable Gaussian mean of `v` around every pixel, the window cut at the border and
/// its weights renormalized.
fn blur(v: &[f64], width: usize, height: usize, w: &[f64; 2 * RADIUS + 1]) -> Vec<f64> {
    let pass = |src: &[f64], len: usize, stride: usize, lines: usize, line_stride: usize| {
        let mut out = vec![0.0; src.len()];
        for line in 0..lines {
            let base = line * line_stride;
            for i in 0..len {
                let lo = i.saturating_sub(RADIUS);
                let hi = (i + RADIUS).min(len - 1);
                let (mut s, mut ws) = (0.0, 0.0);
                for j in lo..=hi {
                    let wt = w[j + RADIUS - i];
                    s += wt * src[base + j * stride];
                    ws += wt;
                }
                out[base + i * stride] = s / ws;
            }
        }
        out
    };
    let rows = pass(v, width, 1, height, width);
    pass(&rows, height, width, width, 1)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn image(width: usize, height: usize, f: impl Fn(usize, usize) -> [f32; 3]) -> Vec<[f32; 3]> {
        (0..width * height)
            .map(|i| f(i % width, i / width))
            .collect()
    }

    #[test]
    fn identical_images_score_one() {
        let a = image(23, 17, |x, y| {
            let v = ((x * 7 + y * 13) % 11) as f32 / 10.0;
            [v, 1.0 - v, 0.5 * v]
        });
        assert!((ssim(&a, &a, 23, 17).unwrap() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn constant_images_follow_the_luminance_term() {
        // No variance: the contrast–structure term is C2 / C2 = 1 and SSIM is the luminance
        // term (2ab + C1) / (a² + b² + C1) everywhere.
        let (a, b) = (0.7f32, 0.2f32);
        let x = image(12, 9, |_, _| [a; 3]);
        let y = image(12, 9, |_, _| [b; 3]);
        let (a, b) = (f64::from(a), f64::from(b));
        let expected = (2.0 * a * b + K1 * K1) / (a * a + b * b + K1 * K1);
        let got = ssim(&x, &y, 12, 9).unwrap();
        assert!((got - expected).abs() < 1e-9, "{got} vs {expected}");
    }

    #[test]
    fn inverted_structure_scores_below_zero_and_is_symmetric() {
        // A zero-mean-offset checkerboard against its negative: σxy = −σx σy, so the
        // structure term is negative wherever the window sees contrast.
        let x = image(16, 16, |x, y| [if (x + y) % 2 == 0 { 0.8 } else { 0.2 }; 3]);
        let y = image(16, 16, |x, y| [if (x + y) % 2 == 0 { 0.2 } else { 0.8 }; 3]);
        let s = ssim(&x, &y, 16, 16).unwrap();
        assert!(s < -0.5, "{s}");
        assert!((s - ssim(&y, &x, 16, 16).unwrap()).abs() < 1e-12);
    }

    #[test]
    fn more_noise_scores_lower() {
        let base = image(32, 32, |x, y| {
            let v = 0.5 + 0.3 * ((x as f32 * 0.4).sin() * (y as f32 * 0.3).cos());
            [v, v * 0.8, v * 0.6]
        });
        let noisy = |amp: f32| -> Vec<[f32; 3]> {
            let mut rng = crate::rng::SplitMix64::new(1);
            base.iter()
                .map(|p| p.map(|c| (c + amp * (rng.uniform() as f32 - 0.5)).clamp(0.0, 1.0)))
                .collect()
        };
        let scores: Vec<f64> = [0.02, 0.1, 0.4]
            .iter()
            .map(|&a| ssim(&base, &noisy(a), 32, 32).unwrap())
            .collect();
        assert!(
            scores[0] < 1.0 && scores[0] > scores[1] && scores[1] > scores[2],
            "{scores:?}"
        );
    }

    #[test]
    fn display_values_clamp_and_encode() {
        let d = display_srgb([-1.0, f32::NAN, 7.0]);
        assert_eq!(&d[..2], &[0.0, 0.0]);
        assert!(d[2] <= 1.0 && d[2] > 1.0 - 1e-6, "{}", d[2]);
        assert!((display_srgb([0.5; 3])[0] - srgb_encode(0.5)).abs() < 1e-7);
    }

    #[test]
    fn wrong_sizes_are_errors() {
        let a = vec![[0.0f32; 3]; 12];
        assert_eq!(
            ssim(&a, &a[..11], 4, 3),
            Err(SsimError::Size {
                what: "test",
                found: 11,
                width: 4,
                height: 3
            })
        );
    }
}
