#![no_main]
//! Fuzzes whole streams through the registry: container header, checksum, dispatch by name.
use btf_codec::{Codec, Registry};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let mut r = Registry::new();
    r.register::<codec_raw::Raw>();
    r.register::<codec_pca_view::PcaView>();
    r.register::<codec_pca_global::PcaGlobal>();
    r.register::<codec_lafortune::Lafortune>();
    r.register::<codec_abrdf_image::AbrdfImage>();
    r.register::<codec_normal_diffuse::NormalDiffuse>();
    if let Ok(d) = r.open(data) {
        let _ = btf_codec::conformance::decode_every_view("any", d.as_ref(), d.shape());
    }
    let _ = codec_raw::Raw::open(data);
});
