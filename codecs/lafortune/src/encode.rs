//! The encoder: gathers each texel's samples (row by row, so memory stays at one row of ABRDFs
//! per thread) and fits them with [`crate::fit`].

use crate::fit::{FitSettings, ScaledFit, fit_scaled};
use crate::model::PairGeometry;
use crate::params::FitMode;
use btf_codec::EncodeInput;
use rayon::prelude::*;

/// Reads the `3 · cols` values of row `r` of slice `(v, l)` into `out`, non-finite values as 0.
fn read_row(input: &EncodeInput<'_>, v: usize, l: usize, r: usize, out: &mut [f32]) {
    let s = input.shape();
    debug_assert_eq!(out.len(), 3 * s.cols);
    input.values.read_f32(3 * s.index(v, l, r, 0), out);
    for x in out.iter_mut() {
        if !x.is_finite() {
            *x = 0.0;
        }
    }
}

/// The geometry of every (view, light) pair, view-major.
pub fn pair_geometry(input: &EncodeInput<'_>) -> Vec<PairGeometry> {
    input
        .views
        .iter()
        .flat_map(|&v| input.lights.iter().map(move |&l| PairGeometry::new(v, l)))
        .collect()
}

/// Fits every unit of `input` (texels for `all`, (view, texel) pairs for `per-view`), in
/// stream order.
pub fn fit_all(input: &EncodeInput<'_>, fit: FitMode, settings: &FitSettings) -> Vec<ScaledFit> {
    let s = input.shape();
    let geometry = pair_geometry(input);
    let (nl, cols) = (s.lights, s.cols);
    match fit {
        FitMode::All => (0..s.rows)
            .into_par_iter()
            .flat_map_iter(|r| {
                // row[(v·L + l)·3·cols + 3c + ch]
                let mut row = vec![0.0f32; s.views * nl * 3 * cols];
                for v in 0..s.views {
                    for l in 0..nl {
                        let at = (v * nl + l) * 3 * cols;
                        read_row(input, v, l, r, &mut row[at..at + 3 * cols]);
                    }
                }
                let mut fits = Vec::with_capacity(cols);
                let mut g = Vec::with_capacity(s.views * nl);
                let mut x = Vec::with_capacity(s.views * nl);
                for c in 0..cols {
                    g.clear();
                    x.clear();
                    for v in (0..s.views).filter(|&v| input.defined(v, r, c)) {
                        for l in 0..nl {
                            let at = (v * nl + l) * 3 * cols + 3 * c;
                            g.push(geometry[v * nl + l]);
                            x.push([row[at], row[at + 1], row[at + 2]]);
                        }
                    }
                    fits.push(fit_scaled(&g, &x, settings));
                }
                fits
            })
            .collect(),
        FitMode::PerView => (0..s.views * s.rows)
            .into_par_iter()
            .flat_map_iter(|vr| {
                let (v, r) = (vr / s.rows, vr % s.rows);
                let mut row = vec![0.0f32; nl * 3 * cols];
                for l in 0..nl {
                    read_row(input, v, l, r, &mut row[l * 3 * cols..(l + 1) * 3 * cols]);
                }
                let g = &geometry[v * nl..(v + 1) * nl];
                let mut x = Vec::with_capacity(nl);
                (0..cols)
                    .map(|c| {
                        if !input.defined(v, r, c) {
                            return fit_scaled(&[], &[], settings);
                        }
                        x.clear();
                        for l in 0..nl {
                            let at = l * 3 * cols + 3 * c;
                            x.push([row[at], row[at + 1], row[at + 2]]);
                        }
                        fit_scaled(g, &x, settings)
                    })
                    .collect::<Vec<_>>()
            })
            .collect(),
    }
}
