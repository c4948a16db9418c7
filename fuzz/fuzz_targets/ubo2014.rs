#![no_main]
//! Fuzzes the UBO2014 .btf reader (header, DFMF / FMF bodies, factors) and its decoder.
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = btf_measured::fuzz::ubo2014(data);
});
