//! The shared conformance kit on the main settings of `pca-view`.

use btf_codec::conformance::{Extreme, Kit, Promise, check_random_payloads};
use codec_pca_view::{MaskMode, PcaView, PcaViewParams, Precision};

const BAD: &[(&str, &str)] = &[
    ("components = 0", "components"),
    ("precision = \"f64\"", "f64"),
    ("mask = \"none\"", "none"),
    ("transform = \"log\"", "log"),
];

#[test]
fn conformance_default_f16_weighted() {
    Kit::<PcaView>::new(PcaViewParams::default())
        .promise(Promise::RelativeRmse(0.01))
        .bad_params(BAD)
        .check();
}

#[test]
fn conformance_f32_all_components_is_near_lossless() {
    // Kit shape: 4 lights → 12 columns; 12 components span everything. (Weighted: with `fill`
    // the kit's 1e3 garbage enters the Gram and f32 rounding at that scale exceeds 1e-5.)
    let p = PcaViewParams {
        components: 12,
        precision: Precision::F32,
        mask: MaskMode::Weighted,
        ..Default::default()
    };
    Kit::<PcaView>::new(p.clone())
        // On the 1e-6..1e4 range fixture: measured rmse 1.1e-7 × rms.
        .f32_full_rank()
        .bad_params(BAD)
        .check();
    // The same full-rank fit of the square roots: the squares come back within f32 rounding.
    let sqrt = PcaViewParams {
        transform: btf_codec::transform::Transform::Sqrt,
        ..p
    };
    Kit::<PcaView>::new(sqrt).f32_full_rank().check();
}

#[test]
fn conformance_fill_f16() {
    let p = PcaViewParams {
        mask: MaskMode::Fill,
        ..Default::default()
    };
    // fill uses the kit's 1e3 garbage at undefined texels as data, by design: only finiteness is
    // promised on the masked fixture. The smooth fixture and the extremes carry no mask, so
    // there fill fits like weighted (measured ≤ 2.2e-4 × rms).
    Kit::<PcaView>::new(p)
        .promise(Promise::RelativeRmse(0.01))
        .masked_promise(Promise::Finite)
        .check();
}

#[test]
fn conformance_one_component_f16() {
    let p = PcaViewParams {
        components: 1,
        ..Default::default()
    };
    Kit::<PcaView>::new(p)
        .promise(Promise::RelativeRmse(0.25))
        // one component cannot follow seven decades of per-texel scale (measured 0.29 × rms)
        .extreme(Extreme::Range, Promise::RelativeRmse(0.4))
        .check();
}

#[test]
fn fuzzed_payloads_never_panic() {
    // Odd tries: random lengths; even tries: the exact length of a 1×1×1×1 f32 stream with
    // k = 1 (1 shape byte + 6 header bytes + mean 12 + basis 12 + weight 4), random values
    // after the header: shape 1 × 1 × 1 × 1, format 1, f32, k = 1.
    check_random_payloads::<PcaView>(11, 400, 35, &[0, 1, 0, 1, 0, 0, 0], 150);
    // The same in q8 (precision tag 2): an f16 mean (scale + 3 values, 10 bytes), a q8 basis
    // row (scale + 3 bytes) and a q8 weight (scale + 1 byte): 1 + 6 + 10 + 7 + 5 bytes.
    check_random_payloads::<PcaView>(12, 400, 29, &[0, 1, 2, 1, 0, 0, 0], 150);
}

#[test]
fn conformance_q8_all_components() {
    // Every component kept: only the 8-bit basis and weights (and the f16 means) are lost;
    // each value is within 1/254 of its vector's largest magnitude.
    let p = PcaViewParams {
        components: 12,
        precision: Precision::Q8,
        ..Default::default()
    };
    Kit::<PcaView>::new(p)
        .promise(Promise::RelativeRmse(PROMISE_Q8))
        .extreme(Extreme::Range, Promise::RelativeRmse(PROMISE_Q8_RANGE))
        .bad_params(BAD)
        .check();
}

/// Promised relative rmse of all 12 components in q8 (measured 1.9e-3 on the smooth fixture).
const PROMISE_Q8: f64 = 5e-3;
/// The same on 1e-6..1e4 per-texel scales (measured 9.0e-3).
const PROMISE_Q8_RANGE: f64 = 0.02;
