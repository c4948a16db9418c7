#![no_main]
//! Fuzzes the dfmf decoder (its payload is a whole UBO2014 .btf file).
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = btf_codec::conformance::fuzz_payload::<codec_dfmf::Dfmf>(data);
});
