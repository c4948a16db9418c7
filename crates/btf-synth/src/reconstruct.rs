//! Reconstruction of BTF images from a Flat-BTF and a VDIM (report eq. 1):
//! `BTF[v][l](i, j) = FBTF[v][l](VDIM_v(i, j))`, bilinear in parameter space with periodic wrap.

use btf_core::Rgb;
use rayon::prelude::*;

use crate::error::{Result, SynthError, check_len};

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

    /// The bilinear weights of the four texels of [`Tap::at`] (they sum to 1).
    #[inline]
    fn weights(&self) -> [f32; 4] {
        let (fx, fy) = (self.fx, self.fy);
        [
            (1.0 - fx) * (1.0 - fy),
            fx * (1.0 - fy),
            (1.0 - fx) * fy,
            fx * fy,
        ]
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

/// The checks of a view's lookups: a VDIM of `N · N` finite entries, and M² ≤ 2³² texels (so
/// the taps' u32 indices cannot wrap).
fn check_lookups(m: usize, vdim: &[[f64; 2]], n: usize) -> Result<()> {
    check_len("VDIM", vdim.len(), n * n)?;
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
    if u32::try_from(m * m).is_err() {
        return Err(SynthError::Length {
            what: "Flat-BTF slice texels (at most 2^32)",
            found: m * m,
            expected: u32::MAX as usize,
        });
    }
    Ok(())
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
    Lookups::new(m, vdim, n)?.reconstruct_into(flat, out)
}

/// The adjoint of [`reconstruct_view_into`]: `out[l][i] = Σ_p w_pi · residual[l][p]`, every
/// reference texel's value scattered back to the four Flat-BTF texels of its lookup with the
/// lookup's bilinear weights (`lights · M · M` values, every one written); of a residual of
/// ones it is each texel's coverage `Σ_p w_pi`. The two together make a least-squares step on
/// the Flat-BTF ([`fit_view`]). Lights in parallel; within a light the texels are summed in
/// reference-texel order.
///
/// Errors: a VDIM of other than `N · N` entries or with non-finite entries, a residual of
/// other than `lights · N · N` values, an `out` of the wrong length.
pub fn scatter_view_into(
    residual: &[Rgb],
    m: usize,
    vdim: &[[f64; 2]],
    n: usize,
    out: &mut [Rgb],
) -> Result<()> {
    Lookups::new(m, vdim, n)?.scatter_into(residual, out)
}

/// One view's bilinear lookups into its M × M Flat-BTF view (four texels and their weights
/// per reference texel), built once for the reconstruction and its adjoint, which a fit
/// runs 2K + 1 times a view.
struct Lookups {
    m: usize,
    n: usize,
    taps: Vec<Tap>,
}

impl Lookups {
    /// The lookups of `vdim` (`N · N` unwrapped (s, t)) into M × M texels.
    fn new(m: usize, vdim: &[[f64; 2]], n: usize) -> Result<Self> {
        if m == 0 {
            return Err(SynthError::Length {
                what: "Flat-BTF slice texels",
                found: 0,
                expected: 1,
            });
        }
        check_lookups(m, vdim, n)?;
        let taps = vdim.par_iter().map(|c| Tap::new(m, c[0], c[1])).collect();
        Ok(Lookups { m, n, taps })
    }

    /// [`reconstruct_view_into`] through these lookups.
    fn reconstruct_into(&self, flat: &[Rgb], out: &mut [Rgb]) -> Result<()> {
        let (m, n) = (self.m, self.n);
        let lights = flat.len() / (m * m);
        check_len("Flat-BTF view block", flat.len(), lights * m * m)?;
        check_len("reconstructed view", out.len(), lights * n * n)?;
        out.par_chunks_mut(n * n).enumerate().for_each(|(l, img)| {
            let src = &flat[l * m * m..(l + 1) * m * m];
            for (o, tap) in img.iter_mut().zip(&self.taps) {
                *o = tap.sample(src);
            }
        });
        Ok(())
    }

    /// [`scatter_view_into`] through these lookups.
    fn scatter_into(&self, residual: &[Rgb], out: &mut [Rgb]) -> Result<()> {
        let (m, n) = (self.m, self.n);
        let lights = residual.len() / (n * n).max(1);
        check_len("residual view", residual.len(), lights * n * n)?;
        check_len("scattered Flat-BTF view", out.len(), lights * m * m)?;
        out.par_chunks_mut(m * m)
            .zip(residual.par_chunks(n * n))
            .for_each(|(img, r)| {
                img.fill([0.0; 3]);
                for (t, rp) in self.taps.iter().zip(r) {
                    for (&i, wi) in t.at.iter().zip(t.weights()) {
                        let o = &mut img[i as usize];
                        for k in 0..3 {
                            o[k] += wi * rp[k];
                        }
                    }
                }
            });
        Ok(())
    }
}

/// The ε of [`fit_view`]'s CIELAB weights `(y + ε)^(-4/3)`.
const LAB_EPSILON: f32 = 0.02;

/// What [`fit_view`] fits through: a view's mask (`M · M`, true = defined), M, its VDIM
/// (`N · N` unwrapped (s, t)) and N.
#[derive(Debug, Clone, Copy)]
pub struct FitProblem<'a> {
    /// The defined texels of the view.
    pub defined: &'a [bool],
    /// M.
    pub m: usize,
    /// The view's VDIM.
    pub vdim: &'a [[f64; 2]],
    /// N.
    pub n: usize,
}

/// Fits the filled Flat-BTF view `values` (`lights · M · M`) to the BTF view `reference`
/// (`lights · N · N`) it is to reconstruct: `iterations` projected SIRT steps on the weighted
/// least squares `min Σ_p ω_p |A f − b|²_p` over the defined texels, A being the VDIM's
/// bilinear lookups of the re-filled view and `ω = (b + ε)^(-4/3)` per value (CIELAB: L*
/// grows like Y^(1/3), so an error at a dark value costs more ΔE; ε = 0.02). A step adds to
/// each defined texel the weighted residuals scattered back by the lookups' weights over the
/// weight it receives ([`scatter_view_into`]: a weighted mean of the residuals of the
/// reference texels that read it, so a step is bounded by the largest residual), clamps at 0
/// (radiance), then re-fills the undefined texels with `refill` (as the decoder will); texels
/// no lookup reaches keep their values. The point-shaded Flat-BTF is sampled at M where the
/// lookups interpolate it, so its reconstruction is blurred and aliased; the fit moves it to
/// values whose reconstruction is nearer the reference (the encoder knows the decoder).
/// Unweighted, a linear-RGB fit raised Button's ΔE floor while lowering its RMS (BENCHMARKS.md).
/// Returns the weighted residual RMS, `sqrt(Σ ω e² / values)`, before the first step and
/// after the last.
///
/// Errors: lengths unlike the problem's (see [`scatter_view_into`]), a failed re-fill.
pub fn fit_view(
    values: &mut [Rgb],
    problem: FitProblem<'_>,
    reference: &[Rgb],
    iterations: usize,
    mut refill: impl FnMut(&mut [Rgb]) -> Result<()>,
) -> Result<[f64; 2]> {
    let FitProblem {
        defined,
        m,
        vdim,
        n,
    } = problem;
    check_len("Flat-BTF mask", defined.len(), m * m)?;
    let lights = values.len() / (m * m).max(1);
    check_len("Flat-BTF view", values.len(), lights * m * m)?;
    check_len("reference view", reference.len(), lights * n * n)?;
    // CIELAB weights: an error at value y counts like (y + ε)^(-2/3) in ΔE, its square weighs
    // the residual (ε caps the weight of black at about 190× that of white).
    let weights: Vec<Rgb> = reference
        .par_iter()
        .map(|b| b.map(|y| (y.max(0.0) + LAB_EPSILON).powf(-4.0 / 3.0)))
        .collect();
    let lookups = Lookups::new(m, vdim, n)?;
    let mut denominator = vec![[0.0f32; 3]; lights * m * m];
    lookups.scatter_into(&weights, &mut denominator)?;
    let mut residual = vec![[0.0f32; 3]; lights * n * n];
    let mut step = vec![[0.0f32; 3]; lights * m * m];
    let mut rms = [0.0f64; 2];
    for it in 0..=iterations {
        lookups.reconstruct_into(values, &mut residual)?;
        let se: f64 = residual
            .par_iter_mut()
            .zip(reference)
            .zip(&weights)
            .map(|((r, b), w)| {
                (0..3)
                    .map(|k| {
                        let e = b[k] - r[k];
                        r[k] = w[k] * e;
                        f64::from(w[k]) * f64::from(e).powi(2)
                    })
                    .sum::<f64>()
            })
            .sum();
        let now = (se / (3 * residual.len()).max(1) as f64).sqrt();
        if it == 0 {
            rms[0] = now;
        }
        rms[1] = now;
        if it == iterations {
            break;
        }
        lookups.scatter_into(&residual, &mut step)?;
        values
            .par_chunks_mut(m * m)
            .zip(step.par_chunks(m * m).zip(denominator.par_chunks(m * m)))
            .for_each(|(img, (g, den))| {
                for (i, ((x, g), d)) in img.iter_mut().zip(g).zip(den).enumerate() {
                    if defined[i] {
                        for k in 0..3 {
                            if d[k] > 0.0 {
                                x[k] = (x[k] + g[k] / d[k]).max(0.0);
                            }
                        }
                    }
                }
            });
        refill(values)?;
    }
    Ok(rms)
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

    #[test]
    fn scatter_is_the_adjoint_of_reconstruction() {
        // <A f, r> = <f, Aᵀ r> for the periodic bilinear lookups, and the coverage is Aᵀ 1.
        let (m, n, lights) = (6, 5, 2);
        let flat: Vec<Rgb> = (0..lights * m * m)
            .map(|i| {
                let x = i as f32;
                [(x * 0.31).sin(), (x * 0.17).cos(), 0.01 * x]
            })
            .collect();
        let r: Vec<Rgb> = (0..lights * n * n)
            .map(|i| {
                let x = i as f32;
                [(x * 0.23).cos(), 0.5 - 0.02 * x, (x * 0.41).sin()]
            })
            .collect();
        let vdim: Vec<[f64; 2]> = (0..n * n)
            .map(|k| [k as f64 * 0.113 - 0.4, 1.7 - k as f64 * 0.067])
            .collect();
        let af = reconstruct_view(&flat, m, &vdim, n).unwrap();
        let mut atr = vec![[0.0f32; 3]; lights * m * m];
        scatter_view_into(&r, m, &vdim, n, &mut atr).unwrap();
        let dot = |a: &[Rgb], b: &[Rgb]| -> f64 {
            a.iter()
                .zip(b)
                .map(|(x, y)| {
                    (0..3)
                        .map(|k| f64::from(x[k]) * f64::from(y[k]))
                        .sum::<f64>()
                })
                .sum()
        };
        let (lhs, rhs) = (dot(&af, &r), dot(&flat, &atr));
        assert!(
            (lhs - rhs).abs() < 1e-5 * lhs.abs().max(1.0),
            "{lhs} against {rhs}"
        );
        // Every lookup's weights sum to 1: the coverage Aᵀ 1 sums to N² in every light and
        // channel, and is the same in every light.
        let ones = vec![[1.0f32; 3]; lights * n * n];
        let mut cov = vec![[0.0f32; 3]; lights * m * m];
        scatter_view_into(&ones, m, &vdim, n, &mut cov).unwrap();
        for l in 0..lights {
            for k in 0..3 {
                let total: f64 = cov[l * m * m..(l + 1) * m * m]
                    .iter()
                    .map(|c| f64::from(c[k]))
                    .sum();
                assert!((total - (n * n) as f64).abs() < 1e-4, "{total}");
            }
        }
        assert_eq!(cov[..m * m], cov[m * m..]);
        // Wrong lengths are errors.
        assert!(scatter_view_into(&r[1..], m, &vdim, n, &mut atr).is_err());
        assert!(scatter_view_into(&r, m, &vdim[1..], n, &mut atr).is_err());
        assert!(scatter_view_into(&r, m, &vdim, n, &mut atr[1..]).is_err());
        assert!(scatter_view_into(&r, 0, &vdim, n, &mut atr).is_err());
    }
}
