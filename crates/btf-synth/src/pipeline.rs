//! The per-view pipeline pieces the experiment runner chains: reconstruction of a BTF view
//! from a filled Flat-BTF view and its VDIM, and its CIELAB ΔE against the reference view.
//!
//! One view at a time: `reference::reference_view` → `flat::FlatBtfBuilder::view` →
//! `FlatBtfBuilder::fill` → `vdim::vdim_view` → [`reconstruct`] → [`compare_view`]; the
//! [`ViewError`]s of all views merge into the error of the whole BTF. A reference compared
//! with several reconstructions is converted to CIELAB once ([`lab_view`], [`compare_lab`]).
//! CIELAB uses btf-core's libm-free cube root (`btf_core::cbrt_fast`).

use btf_core::Rgb;
use btf_core::color::{delta_e76, rgb_to_lab};
use btf_core::stats::RunningStats;
use rayon::prelude::*;

use crate::error::{Result, SynthError};
use crate::reconstruct::reconstruct_view;
use crate::vdim::VdimView;

/// CIE76 ΔE statistics of a reconstruction against its reference (mergeable over views).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ViewError {
    /// Mean ΔE.
    pub de_mean: f64,
    /// Largest ΔE (0 when `count` is 0).
    pub de_max: f64,
    /// Population variance of ΔE.
    pub de_var: f64,
    /// Number of values compared.
    pub count: u64,
    /// The underlying accumulator (merge it with [`ViewError::merge`]).
    pub stats: RunningStats,
}

impl ViewError {
    /// The error of an accumulator of ΔE values.
    pub fn from_stats(stats: RunningStats) -> Self {
        Self {
            de_mean: stats.mean(),
            de_max: if stats.is_empty() { 0.0 } else { stats.max() },
            de_var: stats.variance(),
            count: stats.count(),
            stats,
        }
    }

    /// The error of nothing compared (identity of [`ViewError::merge`]).
    pub fn empty() -> Self {
        Self::from_stats(RunningStats::new())
    }

    /// Combines the error of other values into this one.
    pub fn merge(&mut self, other: &ViewError) {
        let mut s = self.stats;
        s.merge(&other.stats);
        *self = Self::from_stats(s);
    }
}

/// The ΔE76 statistics (CIELAB of linear RGB, btf-core's white) of `recon` against
/// `reference`, value by value (any layout, same length), rayon-parallel.
///
/// Errors: different lengths.
pub fn compare_view(reference: &[Rgb], recon: &[Rgb]) -> Result<ViewError> {
    compare_masked(reference, recon, None)
}

/// [`compare_view`] restricted to the values where `defined` (same length) is true.
pub fn compare_masked(
    reference: &[Rgb],
    recon: &[Rgb],
    defined: Option<&[bool]>,
) -> Result<ViewError> {
    check_lengths(reference.len(), recon, defined)?;
    compare_inner(Reference::Rgb(reference), recon, defined)
}

/// The CIELAB values of a view (e.g. a reference view compared with several reconstructions:
/// convert it once, then call [`compare_lab`] per reconstruction), rayon-parallel, as f32:
/// half the memory of f64 for a paper-scale reference, and L*, a*, b* ≤ ~100 keep 6·10⁻⁶ of
/// absolute precision, far below any ΔE a codec is judged by.
pub fn lab_view(values: &[Rgb]) -> Vec<[f32; 3]> {
    values
        .par_iter()
        .map(|&c| rgb_to_lab(c).map(|x| x as f32))
        .collect()
}

/// [`compare_masked`] against a reference given by its CIELAB values ([`lab_view`]): the same
/// statistics, without converting the reference again.
///
/// Errors: different lengths.
pub fn compare_lab(
    reference_lab: &[[f32; 3]],
    recon: &[Rgb],
    defined: Option<&[bool]>,
) -> Result<ViewError> {
    check_lengths(reference_lab.len(), recon, defined)?;
    compare_inner(Reference::Lab(reference_lab), recon, defined)
}

/// The reconstruction and the mask of a comparison have the reference's length `len`.
fn check_lengths(len: usize, recon: &[Rgb], defined: Option<&[bool]>) -> Result<()> {
    if recon.len() != len {
        return Err(SynthError::Length {
            what: "reconstructed view",
            found: recon.len(),
            expected: len,
        });
    }
    if let Some(d) = defined
        && d.len() != len
    {
        return Err(SynthError::Length {
            what: "comparison mask",
            found: d.len(),
            expected: len,
        });
    }
    Ok(())
}

/// The reference of a comparison: linear RGB or its precomputed CIELAB.
#[derive(Clone, Copy)]
enum Reference<'a> {
    Rgb(&'a [Rgb]),
    Lab(&'a [[f32; 3]]),
}

/// ΔE76 statistics in chunks: the chunk's ΔE values in a stack buffer, then two-pass
/// statistics per chunk, merged (no division per value). Against a cached f32 Lab reference
/// the reconstruction is converted with the vectorized f32 [`btf_core::rgb_to_lab_f32`]
/// (within 2·10⁻⁴ of the f64 path up to white): the hot path of rd's metrics.
fn compare_inner(
    reference: Reference<'_>,
    recon: &[Rgb],
    defined: Option<&[bool]>,
) -> Result<ViewError> {
    const CHUNK: usize = 4096;
    let stats = recon
        .par_chunks(CHUNK)
        .enumerate()
        .map(|(c, b)| {
            let base = c * CHUNK;
            let mut de = [0.0f64; CHUNK];
            let mut k = 0;
            let keep = |i: usize| defined.is_none_or(|d| d[base + i]);
            match reference {
                Reference::Rgb(r) => {
                    for (i, y) in b.iter().enumerate().filter(|&(i, _)| keep(i)) {
                        de[k] = delta_e76(rgb_to_lab(r[base + i]), rgb_to_lab(*y));
                        k += 1;
                    }
                }
                Reference::Lab(l) => {
                    let mut lab = [[0.0f32; 3]; CHUNK];
                    btf_core::rgb_to_lab_f32(b, &mut lab[..b.len()]);
                    for (i, y) in lab[..b.len()].iter().enumerate().filter(|&(i, _)| keep(i)) {
                        // delta_e76 in f32, on the vectorized Lab of the block.
                        let x = &l[base + i];
                        let d2 =
                            (x[0] - y[0]).powi(2) + (x[1] - y[1]).powi(2) + (x[2] - y[2]).powi(2);
                        de[k] = f64::from(d2.sqrt());
                        k += 1;
                    }
                }
            }
            RunningStats::from_values(&de[..k])
        })
        .reduce(RunningStats::new, RunningStats::merged);
    Ok(ViewError::from_stats(stats))
}

/// Reconstructs the `lights * N * N` BTF block of one view (light-major) from the filled
/// `lights * M * M` Flat-BTF block `flat_filled` and the view's VDIM (N x N): periodic
/// bilinear lookup of the Flat-BTF at the unwrapped (s, t) of every reference texel.
///
/// Errors: `flat_filled` is not `lights * M * M` long, or the VDIM is not N x N.
pub fn reconstruct(
    flat_filled: &[Rgb],
    m: usize,
    vdim: &VdimView,
    n: usize,
    lights: usize,
) -> Result<Vec<Rgb>> {
    if flat_filled.len() != lights * m * m {
        return Err(SynthError::Length {
            what: "filled Flat-BTF view",
            found: flat_filled.len(),
            expected: lights * m * m,
        });
    }
    if vdim.resolution != n {
        return Err(SynthError::Length {
            what: "VDIM resolution",
            found: vdim.resolution,
            expected: n,
        });
    }
    reconstruct_view(flat_filled, m, &vdim.coords, n)
}
