//! Value-space error statistics between two BTFs over the defined texels (the conformance kit's
//! measure; the runner's CIELAB metrics live in the experiments crate and btf-synth).

use btf_core::{Btf, Mask};

/// Errors over the defined values.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ErrorStats {
    /// Number of values compared.
    pub count: usize,
    /// Largest absolute difference.
    pub max_abs: f64,
    /// Largest `|a − b| / max(|a|, floor)` with floor = 1e-6.
    pub max_rel: f64,
    /// Root mean square difference.
    pub rmse: f64,
    /// Root mean square of the reference values.
    pub rms_reference: f64,
    /// PSNR in dB with peak 1 (∞ when identical).
    pub psnr: f64,
}

/// Compares `decoded` with `reference` at the values `mask` defines (all when `None`).
/// Panics if the shapes differ (callers check shapes first).
pub fn compare(reference: &Btf, decoded: &Btf, mask: Option<&Mask>) -> ErrorStats {
    let s = reference.shape();
    assert_eq!(s, decoded.shape(), "compare: shapes differ");
    let n = s.slice_texels();
    let (mut count, mut max_abs, mut max_rel, mut se, mut sr) = (0usize, 0.0f64, 0.0f64, 0.0, 0.0);
    for v in 0..s.views {
        let (a, b) = (reference.view_f32(v), decoded.view_f32(v));
        for (k, (&x, &y)) in a.iter().zip(b.iter()).enumerate() {
            let texel = (k / 3) % n;
            if let Some(m) = mask
                && !m.get(v, texel / s.cols, texel % s.cols)
            {
                continue;
            }
            let (x, y) = (f64::from(x), f64::from(y));
            let d = (x - y).abs();
            count += 1;
            max_abs = max_abs.max(d);
            max_rel = max_rel.max(d / x.abs().max(1e-6));
            se += d * d;
            sr += x * x;
        }
    }
    let c = count.max(1) as f64;
    let rmse = (se / c).sqrt();
    ErrorStats {
        count,
        max_abs,
        max_rel,
        rmse,
        rms_reference: (sr / c).sqrt(),
        psnr: if rmse > 0.0 {
            -20.0 * rmse.log10()
        } else {
            f64::INFINITY
        },
    }
}
