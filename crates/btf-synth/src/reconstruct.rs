//! Reconstruction of BTF images from a Flat-BTF and a VDIM (report eq. 1):
//! `BTF[v][l](i, j) = FBTF[v][l](VDIM_v(i, j))`, bilinear in parameter space with periodic wrap.

use btf_core::Rgb;
use rayon::prelude::*;

use crate::error::{Result, SynthError};

/// Bilinear sample of an M x M periodic image (row-major, texel (c, r) centred at
/// ((c + 0.5) / M, (r + 0.5) / M)) at unwrapped (s, t); wraps across the seam.
pub fn sample_periodic(image: &[Rgb], m: usize, s: f64, t: f64) -> Rgb {
    Tap::new(m, s, t).sample(image)
}

/// The four texels and weights of one periodic bilinear lookup, computed once per VDIM entry
/// and applied to every light of a view (the lookups differ only in the image).
#[derive(Debug, Clone, Copy)]
struct Tap {
    /// Row-major indices of the texels (x0, y0), (x1, y0), (x0, y1), (x1, y1).
    at: [u32; 4],
    fx: f32,
    fy: f32,
}

impl Tap {
    fn new(m: usize, s: f64, t: f64) -> Tap {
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
        let at = |c: usize, r: usize| (r * m + c) as u32;
        Tap {
            at: [at(xi, yi), at(x1, yi), at(xi, y1), at(x1, y1)],
            fx,
            fy,
        }
    }

    #[inline]
    fn sample(&self, image: &[Rgb]) -> Rgb {
        let [a, b, c, d] = self.at.map(|i| image[i as usize]);
        let (fx, fy) = (self.fx, self.fy);
        let mut out = [0.0f32; 3];
        for k in 0..3 {
            out[k] =
                (a[k] * (1.0 - fx) + b[k] * fx) * (1.0 - fy) + (c[k] * (1.0 - fx) + d[k] * fx) * fy;
        }
        out
    }
}

/// Reconstructs the `lights * N * N` BTF block of one view from its `lights * M * M` (filled)
/// Flat-BTF block and its N x N VDIM (unwrapped (s, t) per reference texel).
pub fn reconstruct_view(flat: &[Rgb], m: usize, vdim: &[[f64; 2]], n: usize) -> Result<Vec<Rgb>> {
    let lights = if m == 0 { 0 } else { flat.len() / (m * m) };
    let mut out = vec![[0.0f32; 3]; lights * n * n];
    reconstruct_view_into(flat, m, vdim, n, &mut out)?;
    Ok(out)
}

/// [`reconstruct_view`] into `out` (`lights · N · N` values, every one written): no
/// allocation of the view, for loops over many views.
pub fn reconstruct_view_into(
    flat: &[Rgb],
    m: usize,
    vdim: &[[f64; 2]],
    n: usize,
    out: &mut [Rgb],
) -> Result<()> {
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
    // M² ≤ 2³² texels: checked so the taps' u32 indices cannot wrap.
    if u32::try_from(m * m).is_err() {
        return Err(SynthError::Length {
            what: "Flat-BTF slice texels (at most 2^32)",
            found: m * m,
            expected: u32::MAX as usize,
        });
    }
    let lights = flat.len() / (m * m);
    if out.len() != lights * n * n {
        return Err(SynthError::Length {
            what: "reconstructed view",
            found: out.len(),
            expected: lights * n * n,
        });
    }
    let taps: Vec<Tap> = vdim.par_iter().map(|c| Tap::new(m, c[0], c[1])).collect();
    out.par_chunks_mut(n * n).enumerate().for_each(|(l, img)| {
        let src = &flat[l * m * m..(l + 1) * m * m];
        for (o, tap) in img.iter_mut().zip(&taps) {
            *o = tap.sample(src);
        }
    });
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reconstruct_into_a_buffer_equals_the_allocating_form_and_checks_its_length() {
        let (m, n, lights) = (5, 4, 3);
        let flat: Vec<Rgb> = (0..lights * m * m)
            .map(|i| {
                let x = i as f32;
                [x, 0.5 * x, (x * 0.37).sin()]
            })
            .collect();
        // Unwrapped coordinates, some outside [0, 1) (wrapping across the seam).
        let vdim: Vec<[f64; 2]> = (0..n * n)
            .map(|k| [k as f64 * 0.173 - 0.6, 1.3 - k as f64 * 0.091])
            .collect();
        let want = reconstruct_view(&flat, m, &vdim, n).unwrap();
        let mut out = vec![[f32::NAN; 3]; lights * n * n];
        reconstruct_view_into(&flat, m, &vdim, n, &mut out).unwrap();
        assert_eq!(out, want);
        // Texel centre of (0, 0) in the tile copy (−1, 2): light 1's texel 0 exactly.
        let at = [(0.5 / m as f64) - 1.0, (0.5 / m as f64) + 2.0];
        let one = reconstruct_view(&flat[m * m..2 * m * m], m, &[at; 1], 1).unwrap();
        assert_eq!(one[0], flat[m * m]);
        let mut short = vec![[0.0f32; 3]; lights * n * n - 1];
        assert!(matches!(
            reconstruct_view_into(&flat, m, &vdim, n, &mut short),
            Err(SynthError::Length { .. })
        ));
    }
}
