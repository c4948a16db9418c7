//! Must-show: a rank-k fixture is reproduced within 1e-5 by k components in f32; components
//! beyond the rank stay finite; the mask modes behave as documented.

use btf_codec::conformance::{assert_f32_overflow_refused, assert_rank_k_exact};
use btf_codec::{Codec, CodecError, EncodeInput, compare, fixtures};
use btf_core::BtfShape;
use codec_pca_view::linalg::LinalgError;
use codec_pca_view::{MaskMode, PcaView, PcaViewParams, Precision};

fn params(k: usize, precision: Precision, mask: MaskMode) -> PcaViewParams {
    PcaViewParams {
        components: k,
        precision,
        mask,
        transform: Default::default(),
    }
}

#[test]
fn rank_k_fixture_is_reproduced_with_k_components() {
    let shape = BtfShape::new(3, 5, 8, 7).unwrap();
    assert_rank_k_exact(shape, &[1, 3, 6], 1e-5, |k| {
        PcaView::new(params(k, Precision::F32, MaskMode::Weighted)).unwrap()
    });
}

#[test]
fn components_beyond_the_rank_are_finite_and_exact() {
    let shape = BtfShape::new(2, 4, 5, 5).unwrap();
    let f = fixtures::rank_k(shape, 2, 5);
    let input = EncodeInput::new(&f.values, &f.views, &f.lights).unwrap();
    let c = PcaView::new(params(12, Precision::F32, MaskMode::Fill)).unwrap();
    let d = PcaView::decode(&c.encode(&input).unwrap()).unwrap();
    let e = compare(&f.values, &d, None);
    assert!(e.max_abs < 1e-5, "{}", e.max_abs);
    let black = fixtures::black(shape);
    let input = EncodeInput::new(&black.values, &black.views, &black.lights).unwrap();
    let d = PcaView::decode(&c.encode(&input).unwrap()).unwrap();
    assert_eq!(compare(&black.values, &d, None).max_abs, 0.0);
}

#[test]
fn weighted_mask_ignores_garbage_and_decodes_undefined_texels_to_the_mean() {
    let shape = BtfShape::new(2, 4, 6, 6).unwrap();
    let mut f = fixtures::rank_k(shape, 2, 9);
    f.mask_out(|v, r, c| v == 1 && r < 3 && c == 2, 1e4);
    let (input, mask) = (f.input().unwrap(), f.mask.as_ref().unwrap());
    let weighted = PcaView::new(params(2, Precision::F32, MaskMode::Weighted)).unwrap();
    let d = PcaView::decode(&weighted.encode(&input).unwrap()).unwrap();
    let e = compare(&f.values, &d, Some(mask));
    assert!(e.max_abs < 1e-5, "weighted: {}", e.max_abs);
    // Undefined texels decode to the mean of the defined rows of view 1.
    let mut mean = [0.0f64; 3];
    let mut count = 0.0;
    for r in 0..6 {
        for c in 0..6 {
            if mask.get(1, r, c) {
                let x = f.values.get(1, 0, r, c);
                for ch in 0..3 {
                    mean[ch] += f64::from(x[ch]);
                }
                count += 1.0;
            }
        }
    }
    let got = d.get(1, 0, 0, 2);
    for ch in 0..3 {
        assert!((f64::from(got[ch]) - mean[ch] / count).abs() < 1e-5);
    }
    // fill: the garbage enters the PCA, so 2 components no longer reproduce the defined values.
    let fill = PcaView::new(params(2, Precision::F32, MaskMode::Fill)).unwrap();
    let d = PcaView::decode(&fill.encode(&input).unwrap()).unwrap();
    let e = compare(&f.values, &d, Some(mask));
    assert!(e.max_abs > 1e-2, "fill: {}", e.max_abs);
}

#[test]
fn too_many_components_for_the_input_is_a_parameter_error() {
    let f = fixtures::smooth(BtfShape::new(1, 2, 3, 3).unwrap());
    let input = EncodeInput::new(&f.values, &f.views, &f.lights).unwrap();
    let c = PcaView::new(params(7, Precision::F16, MaskMode::Weighted)).unwrap();
    let e = c.encode(&input).unwrap_err().to_string();
    assert!(e.contains("components = 7") && e.contains("1..=6"), "{e}");
}

#[test]
fn input_that_overflows_the_f32_gram_is_an_error() {
    // 1e30² overflows f32: the Gram is not finite, and the encoder says so instead of
    // writing an arbitrary basis.
    let e = assert_f32_overflow_refused(
        &PcaView::new(params(2, Precision::F32, MaskMode::Weighted)).unwrap(),
    );
    // The factorization's error is kept as the source, not flattened into a string.
    let CodecError::Backend { source, .. } = &e else {
        panic!("expected a backend error, got {e:?}");
    };
    assert!(
        matches!(
            source.downcast_ref::<LinalgError>(),
            Some(LinalgError::NonFinite { .. })
        ),
        "{source:?}"
    );
}

#[test]
fn sqrt_transform_fits_the_square_roots_and_keeps_linear_streams_unchanged() {
    let shape = BtfShape::new(3, 5, 8, 7).unwrap();
    btf_codec::conformance::assert_sqrt_transform(shape, 3, 0, |transform| {
        PcaView::new(PcaViewParams {
            transform,
            ..params(3, Precision::F32, MaskMode::Weighted)
        })
        .unwrap()
    });
}
