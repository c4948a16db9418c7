#![no_main]
//! Fuzzes the tucker decoder.
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = btf_codec::conformance::fuzz_payload::<codec_tucker::Tucker>(data);
});
