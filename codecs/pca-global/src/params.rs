//! Parameters of `pca-global`.

use btf_codec::transform::Transform;
use codec_pca_view::{MaskMode, Precision};
use serde::{Deserialize, Serialize};

/// Parameters of `pca-global` (see the crate docs for the table).
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct PcaGlobalParams {
    /// Principal components, `1..=1024` and at most `min(texels, views · lights · 3)`
    /// (default 16).
    pub components: usize,
    /// Extra random directions of the range finder, `0..=256` (default 8).
    pub oversampling: usize,
    /// Power iterations of the range finder, `0..=16` (default 2).
    pub power_iterations: usize,
    /// Number format of the stored mean, basis and weights (default f16).
    pub precision: Precision,
    /// Treatment of undefined texels (default weighted).
    pub mask: MaskMode,
    /// Most EM-PCA rounds (Roweis 1998) for weighted masks, `0..=32` (default 8): each
    /// re-imputes the undefined entries by the current reconstruction and refits (2 passes over
    /// the data). No cost without a mask.
    pub em_iterations: usize,
    /// EM stops after a round that lowered the squared residual over the defined entries by
    /// less than this fraction, `0..=1` (default 0.001; 0 runs all `em_iterations` rounds).
    pub em_tolerance: f64,
    /// The values the PCA is fitted to (default linear): `sqrt` fits the square roots and
    /// squares the decoded values, so the fit's error lands where CIELAB sees it.
    #[serde(skip_serializing_if = "Transform::is_linear")]
    pub transform: Transform,
}

impl Default for PcaGlobalParams {
    fn default() -> Self {
        Self {
            components: 16,
            oversampling: 8,
            power_iterations: 2,
            precision: Precision::F16,
            mask: MaskMode::Weighted,
            em_iterations: 8,
            em_tolerance: 1e-3,
            transform: Transform::Linear,
        }
    }
}

/// Largest `components`.
pub const MAX_COMPONENTS: usize = 1024;
/// Largest `oversampling`.
pub const MAX_OVERSAMPLING: usize = 256;
/// Largest `power_iterations`.
pub const MAX_POWER_ITERATIONS: usize = 16;
/// Largest `em_iterations`.
pub const MAX_EM_ITERATIONS: usize = 32;
/// Largest `em_tolerance`.
pub const MAX_EM_TOLERANCE: f64 = 1.0;

impl PcaGlobalParams {
    /// The fit's settings for these parameters at rank `components` and `seed`.
    pub fn fit_settings(&self, components: usize, seed: u64) -> crate::fit::FitSettings {
        crate::fit::FitSettings {
            components,
            oversampling: self.oversampling,
            power_iterations: self.power_iterations,
            mask: self.mask,
            em_iterations: self.em_iterations,
            em_tolerance: self.em_tolerance,
            seed,
        }
    }
}
