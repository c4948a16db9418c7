//! The codecs the runner knows: every crate of `codecs/`, registered by name.

use btf_codec::Registry;

/// A registry of every codec of the workspace.
pub fn registry() -> Registry {
    let mut r = Registry::new();
    r.register::<codec_raw::Raw>()
        .register::<codec_pca_view::PcaView>()
        .register::<codec_pca_global::PcaGlobal>()
        .register::<codec_lafortune::Lafortune>()
        .register::<codec_abrdf_image::AbrdfImage>()
        .register::<codec_normal_diffuse::NormalDiffuse>()
        .register::<codec_lpca::Lpca>()
        .register::<codec_tucker::Tucker>()
        .register::<codec_dfmf::Dfmf>();
    r
}

#[cfg(test)]
mod tests {
    #[test]
    fn every_codec_is_registered_and_unknown_names_list_them() {
        let r = super::registry();
        assert_eq!(
            r.names(),
            [
                "abrdf-image",
                "dfmf",
                "lafortune",
                "lpca",
                "normal-diffuse",
                "pca-global",
                "pca-view",
                "raw",
                "tucker"
            ]
        );
        let e = r
            .create("zip", toml::Table::new())
            .err()
            .unwrap()
            .to_string();
        assert!(
            e.contains("unknown codec `zip`") && e.contains("pca-view, raw, tucker"),
            "{e}"
        );
        for name in r.names() {
            let c = r.create(name, toml::Table::new()).unwrap();
            assert_eq!(c.name(), name);
        }
    }
}
