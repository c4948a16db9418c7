//! [`RawParams`]: the parameters of the `raw` codec.

use serde::{Deserialize, Serialize};

/// How each value is stored.
#[derive(Serialize, Deserialize, Clone, Copy, Debug, PartialEq, Eq, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Precision {
    /// IEEE binary16, exact to f16 rounding; magnitudes above 65504 are clamped to ±65504.
    #[default]
    F16,
    /// 8-bit sRGB-encoded `x / white` (white = the largest defined value, 1 if none is > 0).
    U8,
}

impl Precision {
    /// Bytes per stored value.
    pub fn bytes_per_value(self) -> usize {
        match self {
            Precision::F16 => 2,
            Precision::U8 => 1,
        }
    }

    /// The tag written in the payload.
    pub(crate) fn tag(self) -> u8 {
        match self {
            Precision::F16 => 0,
            Precision::U8 => 1,
        }
    }

    /// The precision of a payload tag.
    pub(crate) fn from_tag(tag: u8) -> Option<Self> {
        match tag {
            0 => Some(Precision::F16),
            1 => Some(Precision::U8),
            _ => None,
        }
    }
}

/// Parameters of [`crate::Raw`] (see the crate docs for the table).
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq, Default)]
#[serde(deny_unknown_fields, default)]
pub struct RawParams {
    /// Storage of each value: `"f16"` (default) or `"u8"`.
    pub precision: Precision,
}
