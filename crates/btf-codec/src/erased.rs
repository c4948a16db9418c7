//! The type-erased twin of [`Codec`] ([`DynCodec`]) and the [`Registry`] that builds codecs by
//! name from TOML parameters, so the runner holds `Box<dyn DynCodec>` while each codec sees its
//! own typed `Params`.

use crate::codec::{Codec, Decoded};
use crate::error::{CodecError, Result};
use crate::input::EncodeInput;
use crate::stream::read_container;
use btf_core::BtfShape;
use std::collections::BTreeMap;

/// A codec with its parameters bound, behind a trait object.
pub trait DynCodec: Send + Sync {
    /// The registry name.
    fn name(&self) -> &'static str;
    /// The parameters as a TOML table (every key, defaults included).
    fn params_toml(&self) -> toml::Table;
    /// Encodes (see [`Codec::encode`]).
    fn encode(&self, input: &EncodeInput<'_>) -> Result<Vec<u8>>;
    /// Opens a stream of this codec (see [`Codec::open`]).
    fn open(&self, stream: &[u8]) -> Result<Box<dyn Decoded>>;
}

impl<C: Codec> DynCodec for C {
    fn name(&self) -> &'static str {
        C::NAME
    }
    fn params_toml(&self) -> toml::Table {
        params_to_toml::<C>(self.params())
    }
    fn encode(&self, input: &EncodeInput<'_>) -> Result<Vec<u8>> {
        Codec::encode(self, input)
    }
    fn open(&self, stream: &[u8]) -> Result<Box<dyn Decoded>> {
        C::open(stream)
    }
}

/// Serializes typed parameters to a TOML table (panics only if a codec's `Params` is not a
/// struct, a programming error the conformance kit catches).
pub fn params_to_toml<C: Codec>(p: &C::Params) -> toml::Table {
    match toml::Table::try_from(p) {
        Ok(t) => t,
        Err(e) => panic!(
            "codec `{}`: Params must serialize to a TOML table: {e}",
            C::NAME
        ),
    }
}

/// Deserializes typed parameters from a TOML table (unknown keys are rejected by the codec's
/// `deny_unknown_fields`) and checks them with [`Codec::new`].
pub fn codec_from_toml<C: Codec>(table: toml::Table) -> Result<C> {
    let params: C::Params =
        toml::Value::Table(table)
            .try_into()
            .map_err(|source: toml::de::Error| CodecError::Params {
                codec: C::NAME.to_string(),
                source,
            })?;
    C::new(params)
}

type Make = fn(toml::Table) -> Result<Box<dyn DynCodec>>;
type Open = fn(BtfShape, &[u8]) -> Result<Box<dyn Decoded>>;

#[derive(Clone, Copy)]
struct Entry {
    description: &'static str,
    monotone: &'static [&'static str],
    make: Make,
    open: Open,
}

fn make<C: Codec>(t: toml::Table) -> Result<Box<dyn DynCodec>> {
    Ok(Box::new(codec_from_toml::<C>(t)?))
}

/// Codecs by name.
#[derive(Clone, Default)]
pub struct Registry {
    entries: BTreeMap<&'static str, Entry>,
}

impl std::fmt::Debug for Registry {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_list().entries(self.entries.keys()).finish()
    }
}

impl Registry {
    /// An empty registry.
    pub fn new() -> Self {
        Self::default()
    }

    /// Registers `C` under [`Codec::NAME`] (a later registration of the same name replaces it).
    pub fn register<C: Codec>(&mut self) -> &mut Self {
        self.entries.insert(
            C::NAME,
            Entry {
                description: C::DESCRIPTION,
                monotone: C::MONOTONE_KNOBS,
                make: make::<C>,
                open: C::decode_payload,
            },
        );
        self
    }

    /// The registered names, sorted.
    pub fn names(&self) -> Vec<&'static str> {
        self.entries.keys().copied().collect()
    }

    /// The one-line description of a codec.
    pub fn description(&self, name: &str) -> Option<&'static str> {
        self.entries.get(name).map(|e| e.description)
    }

    /// The knobs a codec declares monotone ([`Codec::MONOTONE_KNOBS`]).
    pub fn monotone_knobs(&self, name: &str) -> Option<&'static [&'static str]> {
        self.entries.get(name).map(|e| e.monotone)
    }

    fn entry(&self, name: &str) -> Result<&Entry> {
        self.entries
            .get(name)
            .ok_or_else(|| CodecError::UnknownCodec {
                name: name.to_string(),
                known: self.names().iter().map(|s| s.to_string()).collect(),
            })
    }

    /// Builds codec `name` from a parameter table (an empty table gives the defaults).
    pub fn create(&self, name: &str, params: toml::Table) -> Result<Box<dyn DynCodec>> {
        (self.entry(name)?.make)(params)
    }

    /// Opens any stream of a registered codec (dispatching on the name in its header).
    pub fn open(&self, stream: &[u8]) -> Result<Box<dyn Decoded>> {
        let (header, payload) = read_container(stream)?;
        let entry = self.entry(&header.codec)?;
        let inner = (entry.open)(header.shape, payload)?;
        Ok(Box::new(crate::codec::CheckedDecoded::new(
            self.entries
                .get_key_value(header.codec.as_str())
                .map(|(k, _)| *k)
                .unwrap_or("?"),
            inner,
            header.shape,
        )))
    }
}
