//! The old path of the workspace's deterministic generator: [`SplitMix64`] lives in btf-core
//! (`btf_core::rng::SplitMix64`, where codecs, fixtures and synthesis share it); this module
//! only re-exports it so that existing callers keep compiling. New code: use btf-core's.

pub use btf_core::rng::SplitMix64;
