//! [`NormalDiffuseParams`]: the typed parameters of the codec (table in the crate docs).

use crate::NAME;
use btf_codec::{CodecError, Result};
use serde::{Deserialize, Serialize};

/// Whether a specular lobe is fitted and stored.
#[derive(Serialize, Deserialize, Default, Clone, Copy, Debug, PartialEq, Eq)]
#[serde(rename_all = "kebab-case")]
pub enum Specular {
    /// Diffuse only: `value = ρ · max(0, n·l)`.
    #[default]
    None,
    /// Plus a grey normalized Phong lobe `k_s (e + 2)/2 max(0, r·v)^e max(0, n·l)`.
    Phong,
}

/// How ρ and k_s are stored.
#[derive(Serialize, Deserialize, Default, Clone, Copy, Debug, PartialEq, Eq)]
#[serde(rename_all = "kebab-case")]
pub enum Precision {
    /// IEEE half floats (2 bytes per value; relative step 2⁻¹¹, largest 65504, values below
    /// 6.1e-5 lose relative precision as subnormals).
    #[default]
    F16,
    /// 8-bit sRGB codes of the value clamped to [0, 1] (1 byte per value).
    Srgb8,
}

/// Parameters of the `normal-diffuse` codec.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct NormalDiffuseParams {
    /// `"none"` (default) or `"phong"`.
    pub specular: Specular,
    /// Phong exponent e (fixed, not fitted), 1..=1000, default 20. Stored in the stream.
    pub exponent: f32,
    /// Levenberg–Marquardt iterations refining the normal, 0..=100, default 10
    /// (0: photometric stereo only).
    pub iterations: u32,
    /// Photometric-stereo threshold: a light takes part in the initialization when its mean
    /// luminance exceeds `threshold` × the texel's largest one, [0, 1), default 0.02.
    pub threshold: f32,
    /// Storage of ρ and k_s: `"f16"` (default) or `"srgb8"`.
    pub precision: Precision,
}

impl Default for NormalDiffuseParams {
    fn default() -> Self {
        NormalDiffuseParams {
            specular: Specular::None,
            exponent: 20.0,
            iterations: 10,
            threshold: 0.02,
            precision: Precision::F16,
        }
    }
}

impl NormalDiffuseParams {
    /// Checks every range ([`CodecError::Parameter`] names the parameter, value and range).
    pub fn validate(&self) -> Result<()> {
        CodecError::check_range(NAME, "exponent", self.exponent, 1.0, 1000.0)?;
        CodecError::check_range(NAME, "iterations", self.iterations, 0, 100)?;
        if !(0.0..1.0).contains(&self.threshold) {
            return Err(CodecError::parameter(
                NAME,
                "threshold",
                self.threshold,
                "0 <= threshold < 1",
            ));
        }
        Ok(())
    }
}
