//! The [`Codec`] trait (typed parameters) and the [`Decoded`] trait (a parsed stream that
//! decodes view by view).

use crate::error::{CodecError, Result};
use crate::input::EncodeInput;
use crate::stream::{ByteWriter, read_container, write_container};
use btf_core::{Btf, BtfShape};
use rayon::prelude::*;
use serde::Serialize;
use serde::de::DeserializeOwned;

/// A parsed stream: decodes the values of one view at a time, so that reconstruction and
/// metrics stream over views instead of holding the whole decoded tensor.
pub trait Decoded: Send + Sync {
    /// The shape of the decoded values.
    fn shape(&self) -> BtfShape;

    /// Writes the values of view `v` into `out` (`lights · rows · cols · 3` f32, DESIGN §3
    /// order). Every value written must be finite.
    fn decode_view(&self, v: usize, out: &mut [f32]) -> Result<()>;
}

/// A codec: typed parameters, an encoder into a payload, a decoder of payloads.
///
/// Implement [`Codec::new`], [`Codec::params`], [`Codec::encode_payload`] and
/// [`Codec::decode_payload`]; the provided [`Codec::encode`], [`Codec::open`] and
/// [`Codec::decode`] validate the input, wrap the payload in the container of
/// [`crate::stream`] and check what comes back.
///
/// Architecture invariant: a payload holds everything its decoder needs, so
/// [`Codec::decode_payload`] takes no parameters and any registered codec can open any of its
/// streams. Architecture invariant: the size of an encoding is `encode(..).len()`.
pub trait Codec: Sized + Send + Sync + 'static {
    /// Parameters, deserialized from TOML with unknown keys rejected
    /// (`#[serde(deny_unknown_fields)]`); `Default` is the codec's recommended setting.
    type Params: Serialize
        + DeserializeOwned
        + Default
        + Clone
        + std::fmt::Debug
        + PartialEq
        + Send
        + Sync;

    /// The registry name (`[a-z0-9-]`, at most 64 bytes).
    const NAME: &'static str;

    /// One line for `--help` style listings.
    const DESCRIPTION: &'static str;

    /// The integer parameters that rate control may search by bisection: raising one never
    /// raises the error nor lowers the stream size on the data the codec is made for (e.g. the
    /// number of PCA components). Empty by default: a search on any other knob is refused.
    const MONOTONE_KNOBS: &'static [&'static str] = &[];

    /// A codec with checked parameters ([`CodecError::Parameter`] names the bad one).
    fn new(params: Self::Params) -> Result<Self>;

    /// The parameters.
    fn params(&self) -> &Self::Params;

    /// Encodes a validated input into `out` (the payload only).
    fn encode_payload(&self, input: &EncodeInput<'_>, out: &mut ByteWriter) -> Result<()>;

    /// Parses a payload of values of `shape`. Must reject truncated or inconsistent payloads
    /// with a [`CodecError`], never panic, and never allocate more than the payload justifies.
    fn decode_payload(shape: BtfShape, payload: &[u8]) -> Result<Box<dyn Decoded>>;

    /// Validates `input`, encodes it and wraps the payload in a container.
    fn encode(&self, input: &EncodeInput<'_>) -> Result<Vec<u8>> {
        input.validate()?;
        let mut w = ByteWriter::new();
        self.encode_payload(input, &mut w)?;
        Ok(write_container(Self::NAME, input.shape(), &w.into_bytes()))
    }

    /// Opens a container written by this codec.
    fn open(stream: &[u8]) -> Result<Box<dyn Decoded>> {
        let (header, payload) = read_container(stream)?;
        if header.codec != Self::NAME {
            return Err(CodecError::WrongCodec {
                found: header.codec,
                expected: Self::NAME.to_string(),
            });
        }
        Ok(Box::new(CheckedDecoded::new(
            Self::NAME,
            Self::decode_payload(header.shape, payload)?,
            header.shape,
        )))
    }

    /// Decodes a whole stream into an f32 BTF (views in parallel).
    fn decode(stream: &[u8]) -> Result<Btf> {
        decode_all(Self::open(stream)?.as_ref())
    }
}

/// Wraps a decoder: checks the view index, the output length and that every value is finite.
pub struct CheckedDecoded {
    codec: &'static str,
    inner: Box<dyn Decoded>,
    shape: BtfShape,
}

impl CheckedDecoded {
    /// Wraps `inner`, a decoder of `codec` for values of `shape`.
    pub fn new(codec: &'static str, inner: Box<dyn Decoded>, shape: BtfShape) -> Self {
        Self {
            codec,
            inner,
            shape,
        }
    }
}

impl Decoded for CheckedDecoded {
    fn shape(&self) -> BtfShape {
        self.shape
    }
    fn decode_view(&self, v: usize, out: &mut [f32]) -> Result<()> {
        decode_view_checked(self.codec, self.inner.as_ref(), self.shape, v, out)
    }
}

/// Calls `decoder.decode_view` after checking `v` and `out.len()`, then checks every value is
/// finite ([`CodecError::NonFinite`] otherwise).
pub fn decode_view_checked(
    codec: &str,
    decoder: &dyn Decoded,
    shape: BtfShape,
    v: usize,
    out: &mut [f32],
) -> Result<()> {
    check_view_buffer(shape, v, out)?;
    if decoder.shape() != shape {
        return Err(CodecError::corrupt(
            "decoded shape",
            format!("{:?}", decoder.shape()),
            format!("{shape:?} (the shape in the header)"),
        ));
    }
    decoder.decode_view(v, out)?;
    if let Some(index) = out.iter().position(|x| !x.is_finite()) {
        return Err(CodecError::NonFinite {
            codec: codec.to_string(),
            view: v,
            index,
        });
    }
    Ok(())
}

/// Checks that `v` is a view of `shape` and that `out` holds exactly one decoded view of it
/// ([`view_len`] values): the argument checks of [`Decoded::decode_view`].
pub fn check_view_buffer(shape: BtfShape, v: usize, out: &[f32]) -> Result<()> {
    if v >= shape.views {
        return Err(btf_core::ShapeError::OutOfRange {
            what: "view",
            index: v,
            len: shape.views,
        }
        .into());
    }
    let len = view_len(shape);
    if out.len() != len {
        return Err(btf_core::ShapeError::Length {
            what: "decoded view buffer",
            found: out.len(),
            expected: len,
        }
        .into());
    }
    Ok(())
}

/// The values per view of a decoded stream.
pub fn view_len(shape: BtfShape) -> usize {
    3 * shape.lights * shape.slice_texels()
}

/// Decodes every view of `decoded` into an f32 BTF, views in parallel.
pub fn decode_all(decoded: &dyn Decoded) -> Result<Btf> {
    let shape = decoded.shape();
    let len = view_len(shape);
    let mut values = vec![0.0f32; shape.values()];
    values
        .par_chunks_mut(len)
        .enumerate()
        .try_for_each(|(v, out)| decoded.decode_view(v, out))?;
    Ok(Btf::from_f32(shape, values)?)
}
