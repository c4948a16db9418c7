//! The 8-bit sRGB mapping of `precision = "u8"`: level `q` stands for `white · srgb⁻¹(q / 255)`;
//! a value goes to the level nearest in sRGB-encoded space.

use btf_core::color::srgb_decode;

/// Quantizer and dequantizer of 8-bit sRGB levels over `[0, 1]`.
#[derive(Debug, Clone)]
pub struct Srgb8 {
    /// Linear value of each level.
    levels: [f32; 256],
    /// `thresholds[i]`: the linear value half-way (in encoded space) between levels i and i + 1.
    thresholds: [f32; 255],
}

impl Default for Srgb8 {
    fn default() -> Self {
        Self::new()
    }
}

impl Srgb8 {
    /// The tables.
    pub fn new() -> Self {
        let mut levels = [0.0f32; 256];
        for (i, l) in levels.iter_mut().enumerate() {
            *l = srgb_decode(i as f32 / 255.0);
        }
        let mut thresholds = [0.0f32; 255];
        for (i, t) in thresholds.iter_mut().enumerate() {
            *t = srgb_decode((i as f32 + 0.5) / 255.0);
        }
        Srgb8 { levels, thresholds }
    }

    /// The level of a linear value `y` (clamped to `[0, 1]`; NaN gives 0).
    pub fn quantize(&self, y: f32) -> u8 {
        if y.is_nan() || y <= 0.0 {
            return 0;
        }
        self.thresholds.partition_point(|&t| t < y) as u8
    }

    /// The linear value of level `q` in `[0, 1]`.
    pub fn level(&self, q: u8) -> f32 {
        self.levels[q as usize]
    }

    /// The 256 linear values of the levels.
    pub fn levels(&self) -> &[f32; 256] {
        &self.levels
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use btf_core::color::srgb_encode;

    #[test]
    fn quantize_picks_the_nearest_level_in_encoded_space() {
        let s = Srgb8::new();
        for i in 0..=4000 {
            let y = i as f32 / 4000.0;
            let q = s.quantize(y);
            let e = srgb_encode(y) * 255.0;
            // Nearest level up to float rounding at the exact mid-points.
            assert!(
                (e - f32::from(q)).abs() <= 0.5 + 1e-3,
                "y {y}: level {q}, encoded {e}"
            );
        }
        assert_eq!(s.quantize(-1.0), 0);
        assert_eq!(s.quantize(2.0), 255);
        assert_eq!(s.quantize(f32::NAN), 0);
        assert_eq!(s.level(255), 1.0);
        assert_eq!(s.level(0), 0.0);
    }
}
