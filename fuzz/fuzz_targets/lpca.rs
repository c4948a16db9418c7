#![no_main]
//! Fuzzes the lpca decoder.
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = btf_codec::conformance::fuzz_payload::<codec_lpca::Lpca>(data);
});
