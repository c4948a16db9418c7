//! Reconstruction of BTF images from a Flat-BTF and a VDIM (report eq. 1):
//! `BTF[v][l](i, j) = FBTF[v][l](VDIM_v(i, j))`, bilinear in parameter space with periodic wrap.

use btf_core::Rgb;
use rayon::prelude::*;

use crate::error::{Result, SynthError};

/// Bilinear sample of an M x M periodic image (row-major, texel (c, r) centred at
/// ((c + 0.5) / M, (r + 0.5) / M)) at unwrapped (s, t); wraps across the seam.
pub fn sample_periodic(image: &[Rgb], m: usize, s: f64, t: f64) -> Rgb {
    let x = s * m as f64 - 0.5;
    let y = t * m as f64 - 0.5;
    // libm-free floor (the baseline x86-64 target has no SSE4.1 `roundsd`).
    let (x0, y0) = (
        crate::parallel::fast_floor(x),
        crate::parallel::fast_floor(y),
    );
    let (fx, fy) = ((x - x0) as f32, (y - y0) as f32);
    let mi = m as i64;
    let xi = (x0 as i64).rem_euclid(mi) as usize;
    let yi = (y0 as i64).rem_euclid(mi) as usize;
    let x1 = (xi + 1) % m;
    let y1 = (yi + 1) % m;
    let p = |c: usize, r: usize| image[r * m + c];
    let (a, b, c, d) = (p(xi, yi), p(x1, yi), p(xi, y1), p(x1, y1));
    let mut out = [0.0f32; 3];
    for k in 0..3 {
        out[k] =
            (a[k] * (1.0 - fx) + b[k] * fx) * (1.0 - fy) + (c[k] * (1.0 - fx) + d[k] * fx) * fy;
    }
    out
}

/// Reconstructs the `lights * N * N` BTF block of one view from its `lights * M * M` (filled)
/// Flat-BTF block and its N x N VDIM (unwrapped (s, t) per reference texel).
pub fn reconstruct_view(flat: &[Rgb], m: usize, vdim: &[[f64; 2]], n: usize) -> Result<Vec<Rgb>> {
    if m == 0 || !flat.len().is_multiple_of(m * m) {
        return Err(SynthError::Length {
            what: "Flat-BTF view block",
            found: flat.len(),
            expected: m * m,
        });
    }
    if vdim.len() != n * n {
        return Err(SynthError::Length {
            what: "VDIM",
            found: vdim.len(),
            expected: n * n,
        });
    }
    if let Some((k, c)) = vdim
        .iter()
        .enumerate()
        .find(|(_, c)| !c[0].is_finite() || !c[1].is_finite())
    {
        return Err(SynthError::NonFinite {
            vertex: k,
            what: "uv",
            value: [c[0], c[1], 0.0],
        });
    }
    let lights = flat.len() / (m * m);
    let mut out = vec![[0.0f32; 3]; lights * n * n];
    out.par_chunks_mut(n * n).enumerate().for_each(|(l, img)| {
        let src = &flat[l * m * m..(l + 1) * m * m];
        for (k, o) in img.iter_mut().enumerate() {
            *o = sample_periodic(src, m, vdim[k][0], vdim[k][1]);
        }
    });
    Ok(out)
}
