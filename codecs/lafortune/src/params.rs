//! [`LafortuneParams`]: the typed, validated parameters of the codec.

use btf_codec::{CodecError, Result};
use serde::{Deserialize, Deserializer, Serialize};

/// Largest number of lobes per texel.
pub const MAX_LOBES: usize = 3;
/// Largest accepted `exponent_max`.
pub const EXPONENT_LIMIT: f64 = 10_000.0;
/// Largest accepted `iterations`.
pub const ITERATION_LIMIT: usize = 1000;

/// Which (view, light) samples one parameter set covers (TOML: `"all"` or `"per-view"`).
#[derive(Serialize, Clone, Copy, Debug, PartialEq, Eq, Default)]
#[serde(rename_all = "kebab-case")]
pub enum FitMode {
    /// One parameter set per texel over every (v, l) with v defined at the texel.
    #[default]
    All,
    /// One parameter set per (texel, view) over the lights (views × larger stream).
    PerView,
}

/// Precision of the stored parameters (TOML: `"f16"` or `"f32"`).
#[derive(Serialize, Clone, Copy, Debug, PartialEq, Eq, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Precision {
    /// IEEE half precision (2 bytes a parameter; per-texel scale stays f32).
    #[default]
    F16,
    /// IEEE single precision (4 bytes a parameter).
    F32,
}

/// Deserializes a lowercase string among `names` (the error names `key` and the choices).
fn named_choice<'de, D: Deserializer<'de>, T: Copy>(
    d: D,
    key: &str,
    names: &[(&str, T)],
) -> std::result::Result<T, D::Error> {
    let text = String::deserialize(d)?;
    names
        .iter()
        .find(|(n, _)| *n == text)
        .map(|(_, t)| *t)
        .ok_or_else(|| {
            let choices: Vec<String> = names.iter().map(|(n, _)| format!("\"{n}\"")).collect();
            serde::de::Error::custom(format!(
                "invalid {key} = \"{text}\" (expected {})",
                choices.join(" or ")
            ))
        })
}

impl<'de> Deserialize<'de> for FitMode {
    fn deserialize<D: Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        named_choice(
            d,
            "fit",
            &[("all", FitMode::All), ("per-view", FitMode::PerView)],
        )
    }
}

impl<'de> Deserialize<'de> for Precision {
    fn deserialize<D: Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        named_choice(
            d,
            "precision",
            &[("f16", Precision::F16), ("f32", Precision::F32)],
        )
    }
}

/// Parameters of the `lafortune` codec (see the crate docs for the table).
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct LafortuneParams {
    /// Number of lobes K per texel, 1..=3.
    pub lobes: usize,
    /// `all` or `per-view`.
    pub fit: FitMode,
    /// Most Levenberg–Marquardt iterations per lobe stage (0..=1000; 0: best grid start only).
    pub iterations: usize,
    /// Upper bound of the lobe exponents, 1..=10000 (exponents lie in [1, exponent_max]).
    pub exponent_max: f64,
    /// `f16` or `f32` storage of the parameters.
    pub precision: Precision,
}

impl Default for LafortuneParams {
    fn default() -> Self {
        LafortuneParams {
            lobes: 1,
            fit: FitMode::All,
            iterations: 30,
            exponent_max: 500.0,
            precision: Precision::F16,
        }
    }
}

impl LafortuneParams {
    /// Checks every range; the error names the parameter, its value and the range.
    pub fn validate(&self) -> Result<()> {
        let name = crate::NAME;
        CodecError::check_range(name, "lobes", self.lobes, 1, MAX_LOBES)?;
        CodecError::check_range(name, "iterations", self.iterations, 0, ITERATION_LIMIT)?;
        if !(self.exponent_max.is_finite() && (1.0..=EXPONENT_LIMIT).contains(&self.exponent_max)) {
            return Err(CodecError::parameter(
                name,
                "exponent_max",
                self.exponent_max,
                format!("a number in [1, {EXPONENT_LIMIT}]"),
            ));
        }
        Ok(())
    }
}
