#![no_main]
//! Fuzzes the UBO2003 ZIP reader: archive, names, completeness, JPEG decoding of view 0.
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = btf_measured::fuzz::ubo2003_zip(data);
});
