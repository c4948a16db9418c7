//! RGBA8 images (sRGB-encoded colour, alpha = coverage) and their comparison in CIELAB.

use std::path::Path;

use btf_core::color::{delta_e76, rgb_to_lab, srgb_decode};

use crate::error::{GpuError, Result};

/// An 8-bit RGBA image, row 0 at the top. Colour is sRGB-encoded; alpha is 255 where the
/// mesh covers the pixel and 0 on the background.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RgbaImage {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Row-major pixels.
    pub pixels: Vec<[u8; 4]>,
}

/// Statistics of the per-pixel CIELAB ΔE76 between two images over the pixels both cover.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImageDiff {
    /// Pixels covered in both images.
    pub compared: usize,
    /// Pixels covered in exactly one of them.
    pub coverage_mismatch: usize,
    /// Mean ΔE76.
    pub mean: f64,
    /// 99th percentile ΔE76.
    pub p99: f64,
    /// Largest ΔE76.
    pub max: f64,
}

impl RgbaImage {
    /// Whether pixel (x, y) is covered by the mesh.
    pub fn covered(&self, x: u32, y: u32) -> bool {
        self.pixels[(y * self.width + x) as usize][3] >= 128
    }

    /// Linear RGB of a pixel (decoded from sRGB).
    pub fn linear(&self, x: u32, y: u32) -> [f32; 3] {
        let p = self.pixels[(y * self.width + x) as usize];
        [0, 1, 2].map(|c| srgb_decode(f32::from(p[c]) / 255.0))
    }

    /// Number of covered pixels.
    pub fn coverage(&self) -> usize {
        self.pixels.iter().filter(|p| p[3] >= 128).count()
    }

    /// Writes an opaque RGB PNG (the background colour stays as rendered).
    pub fn save_png(&self, path: &Path) -> Result<()> {
        if let Some(dir) = path.parent()
            && !dir.as_os_str().is_empty()
        {
            std::fs::create_dir_all(dir).map_err(|source| GpuError::Io {
                path: dir.display().to_string(),
                source,
            })?;
        }
        let rgb: Vec<u8> = self
            .pixels
            .iter()
            .flat_map(|p| [p[0], p[1], p[2]])
            .collect();
        image::save_buffer(
            path,
            &rgb,
            self.width,
            self.height,
            image::ExtendedColorType::Rgb8,
        )
        .map_err(|e| GpuError::Image {
            path: path.display().to_string(),
            message: e.to_string(),
        })
    }

    /// ΔE76 between `self` and `other` (same size) over the pixels both cover.
    pub fn compare(&self, other: &RgbaImage) -> Result<ImageDiff> {
        let (de, mismatch) = self.delta_e_map(other)?;
        let mut v: Vec<f64> = de.iter().flatten().copied().collect();
        v.sort_by(f64::total_cmp);
        let n = v.len();
        let mean = if n == 0 {
            0.0
        } else {
            v.iter().sum::<f64>() / n as f64
        };
        let p99 = if n == 0 {
            0.0
        } else {
            v[((n as f64 * 0.99).ceil() as usize).clamp(1, n) - 1]
        };
        Ok(ImageDiff {
            compared: n,
            coverage_mismatch: mismatch,
            mean,
            p99,
            max: v.last().copied().unwrap_or(0.0),
        })
    }

    /// Per-pixel ΔE76 (None where either image is uncovered) and the coverage mismatch.
    pub fn delta_e_map(&self, other: &RgbaImage) -> Result<(Vec<Option<f64>>, usize)> {
        if self.width != other.width || self.height != other.height {
            return Err(GpuError::Parameter {
                name: "image size to compare",
                value: format!("{}x{}", other.width, other.height),
                expected: "the same size as the first image",
            });
        }
        let mut mismatch = 0;
        let mut out = Vec::with_capacity(self.pixels.len());
        for y in 0..self.height {
            for x in 0..self.width {
                let (a, b) = (self.covered(x, y), other.covered(x, y));
                if a != b {
                    mismatch += 1;
                }
                out.push(if a && b {
                    Some(delta_e76(
                        rgb_to_lab(self.linear(x, y)),
                        rgb_to_lab(other.linear(x, y)),
                    ))
                } else {
                    None
                });
            }
        }
        Ok((out, mismatch))
    }

    /// A difference image: ΔE76 × `gain` as grey (red where coverage differs).
    pub fn difference_image(&self, other: &RgbaImage, gain: f64) -> Result<RgbaImage> {
        let (de, _) = self.delta_e_map(other)?;
        let pixels = de
            .iter()
            .enumerate()
            .map(|(k, d)| match d {
                Some(d) => {
                    let g = (d * gain).clamp(0.0, 255.0) as u8;
                    [g, g, g, 255]
                }
                None => {
                    if self.pixels[k][3] != other.pixels[k][3] {
                        [255, 0, 0, 255]
                    } else {
                        [0, 0, 40, 255]
                    }
                }
            })
            .collect();
        Ok(RgbaImage {
            width: self.width,
            height: self.height,
            pixels,
        })
    }
}
