//! Parameters of `lpca`. Its [`Precision`] and [`MaskMode`] choices are `pca-view`'s (the same
//! TOML words and payload tags; what `mask = "weighted"` means for `lpca` is in the crate docs).

use btf_codec::transform::Transform;
pub use codec_pca_view::{MaskMode, Precision};
use serde::{Deserialize, Serialize};

/// Parameters of `lpca` (see the crate docs for the table).
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct LpcaParams {
    /// Clusters, `1..=65536` and at most the texels of the input (default 32).
    pub clusters: usize,
    /// Principal components per cluster, `1..=1024` and at most views · lights · 3 (default 8).
    pub components: usize,
    /// Number format of the stored means, bases and weights (default f16).
    pub precision: Precision,
    /// Treatment of undefined texels (default weighted).
    pub mask: MaskMode,
    /// Dimension r of the reduced space in which texels are clustered, `1..=1024`, capped at
    /// `min(texels, views · lights · 3)` (default 32).
    pub reduced_dims: usize,
    /// Lloyd (k-means) iterations after the k-means++ seeding, `0..=64` (default 4).
    pub kmeans_iterations: usize,
    /// Local-PCA iterations (refit every cluster's PCA, reassign every texel to the cluster
    /// that reconstructs it best), `0..=64` (default 8); stops early when no texel moves.
    pub iterations: usize,
    /// The values clusters and PCAs are fitted to (default linear): `sqrt` fits the square
    /// roots and squares the decoded values, so the fit's error lands where CIELAB sees it.
    #[serde(skip_serializing_if = "Transform::is_linear")]
    pub transform: Transform,
}

impl Default for LpcaParams {
    fn default() -> Self {
        Self {
            clusters: 32,
            components: 8,
            precision: Precision::F16,
            mask: MaskMode::Weighted,
            reduced_dims: 32,
            kmeans_iterations: 4,
            iterations: 8,
            transform: Transform::Linear,
        }
    }
}

/// Largest `clusters` (cluster indices are stored as u8 or u16).
pub const MAX_CLUSTERS: usize = 1 << 16;
/// Largest `components`.
pub const MAX_COMPONENTS: usize = 1024;
/// Largest `reduced_dims`.
pub const MAX_REDUCED_DIMS: usize = 1024;
/// Largest `kmeans_iterations` and `iterations`.
pub const MAX_ITERATIONS: usize = 64;
