#![no_main]
//! Fuzzes geometric parallax side information (height-map and mesh streams): decoding, and
//! for small streams the decoder's whole rebuild (validation, parameterization, VDIMs, masks)
//! and its geometric term (`flat_shading = "geometric"`: the shadows of the decoded tile).
use btf_synth::flat_pipeline::{FlatDecoder, SideInfo};
use btf_synth::parallax::{ParallaxMode, decode_geometry};
use btf_synth::shading::GeometricTerm;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok((_, params)) = decode_geometry(data) {
        let small =
            params.views.len() <= 4 && params.vdim.resolution <= 32 && params.flat_resolution <= 32;
        if small {
            let side = SideInfo::Geometry {
                mode: ParallaxMode::Mesh,
                bytes: data.to_vec(),
            };
            if FlatDecoder::open(&side).is_ok() {
                // The stream's first view as the one light (any direction it decodes).
                let lights = &params.views[..params.views.len().min(1)];
                let _ = GeometricTerm::of_side(&side, lights);
            }
        }
    }
});
