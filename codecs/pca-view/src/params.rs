//! Parameters of `pca-view` and the [`Precision`] / [`MaskMode`] choices shared with
//! `pca-global`, `lpca` (both) and `tucker` (`Precision`).

use btf_codec::transform::Transform;
use serde::{Deserialize, Serialize};

/// Number format of the stored mean, basis and weights.
#[derive(Serialize, Deserialize, Default, Clone, Copy, Debug, PartialEq, Eq)]
#[serde(rename_all = "kebab-case")]
pub enum Precision {
    /// IEEE half floats, each vector scaled by its largest magnitude (one f32 per vector), so any
    /// finite f32 range fits.
    #[default]
    F16,
    /// IEEE single floats, stored as they are.
    F32,
    /// Signed 8-bit integers, each vector scaled by its largest magnitude (one f32 per vector):
    /// `round(127 · x / max)`, so the error of a value is at most `max / 254`. Half the bytes
    /// of f16, as the published BTF codecs store their factors; the means of the PCA codecs
    /// stay f16 ([`Precision::of_means`]).
    Q8,
}

impl Precision {
    /// The tag written in payloads.
    pub fn tag(self) -> u8 {
        match self {
            Precision::F32 => 0,
            Precision::F16 => 1,
            Precision::Q8 => 2,
        }
    }

    /// The precision of a payload tag.
    pub fn from_tag(tag: u8) -> Option<Self> {
        match tag {
            0 => Some(Precision::F32),
            1 => Some(Precision::F16),
            2 => Some(Precision::Q8),
            _ => None,
        }
    }

    /// The precision of the mean vectors of a model stored in `self`: a q8 model keeps its
    /// means in f16 (they carry the signal itself, not a variation of it: 1/127 of a view's
    /// peak is visible in its shadows), which costs `views · lights · 3` bytes more per mean.
    pub fn of_means(self) -> Self {
        match self {
            Precision::Q8 => Precision::F16,
            p => p,
        }
    }

    /// Bytes a stored vector of `n` values takes.
    pub fn vector_bytes(self, n: usize) -> usize {
        match self {
            Precision::F32 => n.saturating_mul(4),
            Precision::F16 => n.saturating_mul(2).saturating_add(4),
            Precision::Q8 => n.saturating_add(4),
        }
    }
}

/// How undefined texels (the Flat-BTF mask) enter the PCA.
#[derive(Serialize, Deserialize, Default, Clone, Copy, Debug, PartialEq, Eq)]
#[serde(rename_all = "kebab-case")]
pub enum MaskMode {
    /// Mean and principal components from the defined values only; see each codec for what the
    /// undefined texels decode to.
    #[default]
    Weighted,
    /// Use the provided values of undefined texels as they are (e.g. push-pull filled).
    Fill,
}

/// Parameters of `pca-view` (see the crate docs for the table).
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct PcaViewParams {
    /// Principal components per view, `1..=lights · 3` (default 8).
    pub components: usize,
    /// Number format of the stored mean, basis and weights (default f16).
    pub precision: Precision,
    /// Treatment of undefined texels (default weighted).
    pub mask: MaskMode,
    /// The values each view's PCA is fitted to (default linear): `sqrt` fits the square roots
    /// and squares the decoded values, so the fit's error lands where CIELAB sees it.
    #[serde(skip_serializing_if = "Transform::is_linear")]
    pub transform: Transform,
}

impl Default for PcaViewParams {
    fn default() -> Self {
        Self {
            components: 8,
            precision: Precision::F16,
            mask: MaskMode::Weighted,
            transform: Transform::Linear,
        }
    }
}
