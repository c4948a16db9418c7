//! [`LinearModel`]: the mean + basis + weights that every PCA codec of the workspace fits and
//! stores (pca-view per view, pca-global for the whole BTF, lpca per cluster).

use crate::linalg::reconstruct_view;
use faer::Mat;

/// Rows modelled as `row_t ≈ mean + Σ_q weights[t, q] · basis[q, ·]`, in f32.
#[derive(Debug, Clone, PartialEq)]
pub struct LinearModel {
    /// Mean row (`d` values; for a BTF, `views · lights · 3` in view-major column order
    /// `(v · lights + l) · 3 + ch`).
    pub mean: Vec<f32>,
    /// Components as rows (`k × d`).
    pub basis: Mat<f32>,
    /// Weights (`rows × k`).
    pub weights: Mat<f32>,
}

impl LinearModel {
    /// Components k.
    pub fn components(&self) -> usize {
        self.basis.nrows()
    }

    /// Writes columns `c0 .. c0 + d` of every row (one view's `lights · 3` columns) into `out`
    /// in DESIGN §3 view order (`lights · rows · 3`); `scratch` is reused between calls.
    pub fn reconstruct_columns(
        &self,
        c0: usize,
        d: usize,
        out: &mut [f32],
        scratch: &mut Vec<f32>,
    ) {
        reconstruct_view(
            &self.mean[c0..c0 + d],
            self.weights.as_ref(),
            self.basis.as_ref().subcols(c0, d),
            out,
            scratch,
        );
    }
}
