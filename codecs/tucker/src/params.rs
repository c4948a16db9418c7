//! Parameters of `tucker`. Its [`Precision`] is `pca-view`'s (the same TOML words, payload
//! tags and stored-vector layout).

use btf_codec::transform::Transform;
pub use codec_pca_view::Precision;
use serde::{Deserialize, Serialize};

/// Parameters of `tucker` (see the crate docs for the table).
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct TuckerParams {
    /// Rank of the texel mode, `1..=4096` (default 32); clamped to
    /// `min(texels, views · lights · colours ranks)` of the input.
    pub texels: usize,
    /// Rank of the view mode, `1..=1024` (default 8); clamped to the views of the input.
    pub views: usize,
    /// Rank of the light mode, `1..=1024` (default 16); clamped to the lights of the input.
    pub lights: usize,
    /// Rank of the colour mode, `1..=3` (default 3).
    pub colours: usize,
    /// Number format of the stored factors, core and weights (default f16).
    pub precision: Precision,
    /// HOOI sweeps after the truncated HOSVD, `0..=16` (default 1; 0: truncated HOSVD).
    pub iterations: usize,
    /// Most EM rounds with a mask, `0..=32` (default 8): undefined values re-imputed by the
    /// current model and the decomposition refitted. No cost without a mask.
    pub em_iterations: usize,
    /// EM stops after a round that lowered the residual of the completed tensor by less than
    /// this fraction, `0..=1` (default 0.001; 0: until a round no longer lowers it).
    pub em_tolerance: f64,
    /// Which factors an EM round refits (default `all`). Not written into settings when it is
    /// the default, so the settings (and plan fingerprints) of earlier runs stay as they were.
    #[serde(skip_serializing_if = "EmRefit::is_all")]
    pub em_refit: EmRefit,
    /// The values the decomposition is fitted to (default linear): `sqrt` fits the square
    /// roots and squares the decoded values, so the fit's error lands where CIELAB sees it.
    #[serde(skip_serializing_if = "Transform::is_linear")]
    pub transform: Transform,
}

/// Which factors an EM round refits.
#[derive(Serialize, Deserialize, Clone, Copy, Debug, PartialEq, Eq, Default)]
#[serde(rename_all = "lowercase")]
pub enum EmRefit {
    /// All four: `iterations` HOOI sweeps over the completed tensor (2 passes over the data
    /// each), or a new truncated HOSVD with `iterations = 0`.
    #[default]
    All,
    /// The texel mode and the core only: the view, light and colour factors of the first fit
    /// are kept, the defined values are projected on them once (1 pass), and each round adds
    /// the projection of the imputation, computed from the model without reading the data.
    Texels,
}

impl EmRefit {
    /// Whether this is [`EmRefit::All`] (the default).
    pub fn is_all(&self) -> bool {
        *self == EmRefit::All
    }
}

impl Default for TuckerParams {
    fn default() -> Self {
        Self {
            texels: 32,
            views: 8,
            lights: 16,
            colours: 3,
            precision: Precision::F16,
            iterations: 1,
            em_iterations: 8,
            em_tolerance: 1e-3,
            em_refit: EmRefit::All,
            transform: Transform::Linear,
        }
    }
}

/// Largest `texels` rank.
pub const MAX_TEXEL_RANK: usize = 4096;
/// Largest `views` and `lights` rank.
pub const MAX_MODE_RANK: usize = 1024;
/// Largest product of the (clamped) view, light and colour ranks: the columns of the
/// projected `texels × (r_v · r_l · r_c)` matrix the texel mode is factored from.
pub const MAX_CORE_COLUMNS: usize = 4096;
/// Largest `iterations`.
pub const MAX_ITERATIONS: usize = 16;
/// Largest `em_iterations`.
pub const MAX_EM_ITERATIONS: usize = 32;
