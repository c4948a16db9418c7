//! [`CodecError`]: every error a codec, the registry or the stream container returns.
//!
//! Errors that come from another library keep it as their [`source`](std::error::Error::source)
//! ([`CodecError::Params`]: the TOML deserializer's error; [`CodecError::Backend`]: an image
//! encoder's or a factorization's error). Their `Display` still ends with the source's message, so
//! that `to_string()` alone is a complete one-line message; a report that walks the source chain
//! should skip a cause whose text it has already printed.

use btf_core::ShapeError;

/// An error of a codec: bad parameters, bad input, a corrupt stream. Every variant names the
/// thing, the value and what was expected. Not `Clone` or `PartialEq` (it may hold another
/// library's error): tests match on the variant or its message.
#[derive(Debug, thiserror::Error)]
pub enum CodecError {
    /// No codec of that name is registered.
    #[error("unknown codec `{name}` (known codecs: {})", known.join(", "))]
    UnknownCodec {
        /// The name asked for.
        name: String,
        /// The registered names.
        known: Vec<String>,
    },
    /// The parameters do not deserialize (unknown key, wrong type).
    #[error("codec `{codec}`: bad parameters: {}", .source.message().trim())]
    Params {
        /// The codec.
        codec: String,
        /// The deserializer's error (its message names the key).
        #[source]
        source: toml::de::Error,
    },
    /// A parameter is out of its range.
    #[error("codec `{codec}`: invalid {name} = {value} (expected {expected})")]
    Parameter {
        /// The codec.
        codec: String,
        /// The parameter.
        name: &'static str,
        /// The value given.
        value: String,
        /// The allowed range.
        expected: String,
    },
    /// The input to `encode` is not acceptable.
    #[error("invalid codec input: {what}: found {found} (expected {expected})")]
    Input {
        /// What is wrong.
        what: &'static str,
        /// The value found.
        found: String,
        /// What was expected.
        expected: String,
    },
    /// A shape or length error from btf-core.
    #[error(transparent)]
    Shape(#[from] ShapeError),
    /// The stream ends before a field.
    #[error(
        "corrupt stream: truncated while reading {what} ({needed} bytes needed, {available} left)"
    )]
    Truncated {
        /// The field.
        what: &'static str,
        /// Bytes the field needs.
        needed: usize,
        /// Bytes left in the stream.
        available: usize,
    },
    /// A field of the stream holds an impossible value.
    #[error("corrupt stream: {what} = {found} (expected {expected})")]
    Corrupt {
        /// The field.
        what: &'static str,
        /// The value read.
        found: String,
        /// What a valid stream holds.
        expected: String,
    },
    /// The payload checksum does not match (flipped bytes).
    #[error("corrupt stream: checksum {found:#010x} (expected {expected:#010x})")]
    Checksum {
        /// Checksum stored in the header.
        expected: u32,
        /// Checksum of the payload read.
        found: u32,
    },
    /// The stream was written by another codec.
    #[error("stream of codec `{found}` given to codec `{expected}`")]
    WrongCodec {
        /// Codec named in the stream.
        found: String,
        /// Codec that was asked to decode it.
        expected: String,
    },
    /// A decoder produced a non-finite value (a codec bug, reported instead of passed on).
    #[error("codec `{codec}` decoded a non-finite value at view {view}, value index {index}")]
    NonFinite {
        /// The codec.
        codec: String,
        /// The view decoded.
        view: usize,
        /// The index of the value inside the view.
        index: usize,
    },
    /// An encoder's own failure: an image library's error, a factorization that failed.
    #[error("codec `{codec}`: {what}: {source}")]
    Backend {
        /// The codec.
        codec: String,
        /// What the codec was doing (e.g. "encoding a 81 × 81 PNG").
        what: String,
        /// The library's error.
        #[source]
        source: Box<dyn std::error::Error + Send + Sync>,
    },
}

/// Result alias of the crate.
pub type Result<T, E = CodecError> = std::result::Result<T, E>;

impl CodecError {
    /// A [`CodecError::Parameter`] for `codec`.
    pub fn parameter(
        codec: &str,
        name: &'static str,
        value: impl ToString,
        expected: impl ToString,
    ) -> Self {
        CodecError::Parameter {
            codec: codec.to_string(),
            name,
            value: value.to_string(),
            expected: expected.to_string(),
        }
    }

    /// `Ok` when `lo <= x <= hi`, else a [`CodecError::Parameter`] of `codec` naming `name`,
    /// the value and the range `lo..=hi` (as `Display` writes them: `0..=1` for floats `0.0`
    /// and `1.0`): the check every ranged parameter of `new` makes. A NaN is out of range.
    pub fn check_range<T: PartialOrd + std::fmt::Display>(
        codec: &str,
        name: &'static str,
        x: T,
        lo: T,
        hi: T,
    ) -> Result<(), CodecError> {
        if lo <= x && x <= hi {
            Ok(())
        } else {
            Err(CodecError::parameter(
                codec,
                name,
                x,
                format!("{lo}..={hi}"),
            ))
        }
    }

    /// A [`CodecError::Backend`] of `codec`, failing at `what` with the library error `source`.
    pub fn backend(
        codec: &str,
        what: impl ToString,
        source: impl Into<Box<dyn std::error::Error + Send + Sync>>,
    ) -> Self {
        CodecError::Backend {
            codec: codec.to_string(),
            what: what.to_string(),
            source: source.into(),
        }
    }

    /// A [`CodecError::Corrupt`].
    pub fn corrupt(what: &'static str, found: impl ToString, expected: impl ToString) -> Self {
        CodecError::Corrupt {
            what,
            found: found.to_string(),
            expected: expected.to_string(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::error::Error as _;

    #[derive(serde::Deserialize, Debug)]
    #[serde(deny_unknown_fields)]
    #[allow(dead_code)]
    struct P {
        k: u32,
    }

    #[test]
    fn params_and_backend_errors_keep_their_source() {
        let mut t = toml::Table::new();
        t.insert("q".into(), toml::Value::Integer(1));
        let source: toml::de::Error = toml::Value::Table(t).try_into::<P>().unwrap_err();
        let e = CodecError::Params {
            codec: "x".into(),
            source,
        };
        let inner = e.source().expect("Params has a source");
        assert!(inner.downcast_ref::<toml::de::Error>().is_some());
        assert!(e.to_string().contains("unknown field `q`"), "{e}");
        assert!(!e.to_string().contains('\n'), "{e:?}");

        let io = std::io::Error::other("disk on fire");
        let e = CodecError::backend("y", "encoding a 2 × 2 image", io);
        assert!(matches!(&e, CodecError::Backend { codec, .. } if codec == "y"));
        let inner = e.source().expect("Backend has a source");
        assert_eq!(inner.to_string(), "disk on fire");
        assert_eq!(
            e.to_string(),
            "codec `y`: encoding a 2 × 2 image: disk on fire"
        );
    }
}
