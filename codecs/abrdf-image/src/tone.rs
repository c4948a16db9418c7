//! The tone mapping: value `x` of a texel with white `w` becomes the level nearest (in
//! sRGB-encoded space) to `srgb_encode(clamp(x / w, 0, 1)) · M` with M = 255 or 65535; level q
//! decodes to `w · srgb_decode(q / M)`.

use btf_core::color::srgb_decode;

/// Quantizer and dequantizer of the levels 0..=M over `[0, 1]`.
#[derive(Debug, Clone)]
pub struct Tone {
    levels: Vec<f32>,
    thresholds: Vec<f32>,
}

impl Tone {
    /// The tables for levels 0..=`max_level`.
    pub fn new(max_level: u32) -> Self {
        let m = max_level as f64;
        let dec = |e: f64| f64::from(srgb_decode(e as f32));
        let levels = (0..=max_level)
            .map(|q| dec(f64::from(q) / m) as f32)
            .collect();
        let thresholds = (0..max_level)
            .map(|q| dec((f64::from(q) + 0.5) / m) as f32)
            .collect();
        Tone { levels, thresholds }
    }

    /// Largest level M.
    pub fn max_level(&self) -> u32 {
        self.thresholds.len() as u32
    }

    /// The level of `y = x / w` (clamped to `[0, 1]`, NaN gives 0).
    pub fn quantize(&self, y: f32) -> u16 {
        if y.is_nan() || y <= 0.0 {
            return 0;
        }
        self.thresholds.partition_point(|&t| t < y) as u16
    }

    /// The linear value in `[0, 1]` of each level.
    pub fn levels(&self) -> &[f32] {
        &self.levels
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use btf_core::color::srgb_encode;

    #[test]
    fn levels_are_nearest_in_encoded_space() {
        for m in [255u32, 65535] {
            let t = Tone::new(m);
            assert_eq!(t.max_level(), m);
            for i in 0..=2000 {
                let y = i as f32 / 2000.0;
                let q = t.quantize(y);
                let e = srgb_encode(y) * m as f32;
                assert!(
                    (e - f32::from(q)).abs() <= 0.5 + 1e-2,
                    "M {m} y {y} q {q} e {e}"
                );
            }
            assert_eq!(t.quantize(1.5), m as u16);
            assert_eq!(t.levels()[m as usize], 1.0);
        }
    }
}
