//! [`CodecError`]: every error a codec, the registry or the stream container returns.

use btf_core::ShapeError;

/// An error of a codec: bad parameters, bad input, a corrupt stream. Every variant names the
/// thing, the value and what was expected.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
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
    #[error("codec `{codec}`: bad parameters: {message}")]
    Params {
        /// The codec.
        codec: String,
        /// What the deserializer said (it names the key).
        message: String,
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
    /// An encoder's own failure (e.g. an image library error).
    #[error("codec `{codec}`: {message}")]
    Backend {
        /// The codec.
        codec: String,
        /// The message.
        message: String,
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

    /// A [`CodecError::Corrupt`].
    pub fn corrupt(what: &'static str, found: impl ToString, expected: impl ToString) -> Self {
        CodecError::Corrupt {
            what,
            found: found.to_string(),
            expected: expected.to_string(),
        }
    }
}
