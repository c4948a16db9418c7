//! The codec interface of flatbtf (DESIGN §5): the [`Codec`] trait with typed parameters, its
//! type-erased twin [`DynCodec`], the [`Registry`] that builds codecs by name from TOML, the
//! stream [container](stream) whose length is the size of an encoding, and the
//! [conformance kit](conformance) every codec crate runs on itself.
//!
//! btf-codec knows no codec: codecs live in their own crates (`codecs/*`) and depend on
//! btf-core and btf-codec only; the runner registers them.
//!
//! # Invariants
//!
//! - Architecture invariant: the size of an encoding is the length of its stream
//!   ([`Codec::encode`]`(..).len()`), header included — never a number a codec reports.
//! - Architecture invariant: a payload holds everything its decoder needs
//!   ([`Codec::decode_payload`] takes no parameters).
//! - Architecture invariant: masked-out values are "don't care" for `encode`; every decoded
//!   value is finite ([`CheckedDecoded`] turns a non-finite one into [`CodecError::NonFinite`]).
//! - Architecture invariant: no stream, however damaged, makes a decoder panic; the container's
//!   CRC-32 catches flipped bytes, and payload parsers check every length before use.
//!
//! # Writing a codec in your own crate
//!
//! 1. Depend on `btf-core` and `btf-codec`. Define `Params` as a struct with
//!    `#[derive(Serialize, Deserialize, Default, Clone, Debug, PartialEq)]` and
//!    `#[serde(deny_unknown_fields, default)]`; document every field with its default and unit
//!    in a parameter table in your crate docs.
//! 2. Implement [`Codec`]: `new` checks the parameters ([`CodecError::parameter`] names the
//!    parameter, the value and the range), `encode_payload` writes with a
//!    [`ByteWriter`](stream::ByteWriter), `decode_payload` parses with a
//!    [`ByteReader`](stream::ByteReader) (bounds-checked; `finish` rejects trailing bytes) and
//!    returns a [`Decoded`] that fills one view at a time.
//! 3. Honour the mask: [`EncodeInput::defined`] tells which texels matter; use
//!    [`EncodeInput::view_f32`] or [`EncodeInput::abrdf`] to read values.
//! 4. Add a test that runs the [`conformance::Kit`] with the error your codec promises, and a
//!    fuzz target that calls [`conformance::fuzz_payload`].
//! 5. Register it: `registry.register::<YourCodec>()`.
//!
//! ```
//! use btf_codec::{Codec, Decoded, EncodeInput, Result, stream::{ByteReader, ByteWriter}};
//! use btf_core::BtfShape;
//! use serde::{Deserialize, Serialize};
//!
//! /// Stores the mean of all values.
//! struct Mean(MeanParams);
//! #[derive(Serialize, Deserialize, Default, Clone, Debug, PartialEq)]
//! #[serde(deny_unknown_fields, default)]
//! struct MeanParams {}
//! struct MeanDecoded(BtfShape, f32);
//! impl Decoded for MeanDecoded {
//!     fn shape(&self) -> BtfShape { self.0 }
//!     fn decode_view(&self, _v: usize, out: &mut [f32]) -> Result<()> { out.fill(self.1); Ok(()) }
//! }
//! impl Codec for Mean {
//!     type Params = MeanParams;
//!     const NAME: &'static str = "mean";
//!     const DESCRIPTION: &'static str = "one number";
//!     fn new(p: MeanParams) -> Result<Self> { Ok(Mean(p)) }
//!     fn params(&self) -> &MeanParams { &self.0 }
//!     fn encode_payload(&self, input: &EncodeInput<'_>, out: &mut ByteWriter) -> Result<()> {
//!         let (mut sum, mut n) = (0.0f64, 0usize);
//!         for v in 0..input.shape().views {
//!             let x = input.view_f32(v, None);
//!             sum += x.iter().map(|&x| f64::from(x)).sum::<f64>();
//!             n += x.len();
//!         }
//!         out.f32((sum / n as f64) as f32);
//!         Ok(())
//!     }
//!     fn decode_payload(shape: BtfShape, payload: &[u8]) -> Result<Box<dyn Decoded>> {
//!         let mut r = ByteReader::new(payload);
//!         let m = r.f32("mean")?;
//!         r.finish("mean payload")?;
//!         Ok(Box::new(MeanDecoded(shape, m)))
//!     }
//! }
//!
//! let report = btf_codec::conformance::Kit::<Mean>::new(MeanParams {}).run();
//! assert_eq!(report.cases[2].error.max_abs, 0.0); // the all-black fixture
//! ```

// One public path per item: the interface types live in private modules and are re-exported
// at the root; `stream`, `conformance` and `fixtures` are public modules whose items are
// reached through them only.
mod codec;
pub mod conformance;
mod erased;
mod error;
pub mod fixtures;
mod input;
pub mod layout;
mod metrics;
pub mod stream;
pub mod transform;

pub use codec::{
    CheckedDecoded, Codec, Decoded, check_view_buffer, decode_all, decode_view_checked, view_len,
};
pub use erased::{DynCodec, Registry, codec_from_toml, params_to_toml};
pub use error::{CodecError, Result};
pub use input::EncodeInput;
pub use metrics::{ErrorStats, compare};
