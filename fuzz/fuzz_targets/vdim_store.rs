#![no_main]
//! Fuzzes stored VDIM and mask streams.
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = btf_synth::vdim_store::load(data);
    let _ = btf_synth::vdim_store::load_mask(data);
});
