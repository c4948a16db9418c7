#![no_main]
//! Fuzzes the UTIA reader's name parsing and PNG decoding (its folders are files on disk).
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = btf_measured::fuzz::utia(data);
});
