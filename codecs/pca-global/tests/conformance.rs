//! The shared conformance kit on the main settings of `pca-global`.

use btf_codec::conformance::{Kit, Promise, check_random_payloads};
use codec_pca_global::{PcaGlobal, PcaGlobalParams};
use codec_pca_view::{MaskMode, Precision};

const BAD: &[(&str, &str)] = &[
    ("components = 0", "components"),
    ("components = 5000", "components"),
    ("oversampling = 1000", "oversampling"),
    ("power_iterations = 99", "power_iterations"),
    ("em_iterations = 33", "em_iterations"),
    ("em_tolerance = 1.5", "em_tolerance"),
    ("em_tolerance = -0.1", "em_tolerance"),
    ("precision = \"bf16\"", "bf16"),
    ("transform = \"log\"", "log"),
];

#[test]
fn conformance_default_f16_weighted() {
    // Kit shape 3 views × 4 lights × 6 × 5: 30 texels, so k = 16 of at most 30.
    Kit::<PcaGlobal>::new(PcaGlobalParams::default())
        .promise(Promise::RelativeRmse(0.01))
        .bad_params(BAD)
        .check();
}

#[test]
fn conformance_f32_full_rank_is_near_lossless() {
    // Weighted: with `fill` the kit's 1e3 garbage enters the SVD as data (see the fill test).
    let p = PcaGlobalParams {
        components: 30,
        precision: Precision::F32,
        ..Default::default()
    };
    // On the 1e-6..1e4 range fixture: measured rmse 8.9e-8 × rms.
    Kit::<PcaGlobal>::new(p).f32_full_rank().check();
}

#[test]
fn conformance_few_components_no_power_iterations() {
    let p = PcaGlobalParams {
        components: 2,
        oversampling: 0,
        power_iterations: 0,
        ..Default::default()
    };
    Kit::<PcaGlobal>::new(p)
        .promise(Promise::RelativeRmse(0.15))
        .check();
}

#[test]
fn conformance_sqrt_transform_f32_full_rank_is_near_lossless() {
    // Full rank in the square roots: the squares come back within f32 rounding, the blinding
    // and the tiny values of the range fixture included.
    let p = PcaGlobalParams {
        components: 30,
        precision: Precision::F32,
        transform: btf_codec::transform::Transform::Sqrt,
        ..Default::default()
    };
    Kit::<PcaGlobal>::new(p).f32_full_rank().check();
}

#[test]
fn conformance_fill_f16() {
    let p = PcaGlobalParams {
        mask: MaskMode::Fill,
        ..Default::default()
    };
    // fill uses the kit's 1e3 garbage at undefined texels as data, by design: only finiteness is
    // promised on the masked fixture. The smooth fixture and the extremes carry no mask, so
    // there fill fits like weighted (measured ≤ 2.1e-4 × rms).
    Kit::<PcaGlobal>::new(p)
        .promise(Promise::RelativeRmse(0.01))
        .masked_promise(Promise::Finite)
        .check();
}

#[test]
fn fuzzed_payloads_never_panic() {
    // Odd tries: random lengths; even tries: the exact length of a 1×1×1×1 f32 stream with
    // k = 1 (1 shape byte + 6 header bytes + mean 12 + basis 12 + weight 4), random values
    // after the header: shape 1 × 1 × 1 × 1, format 1, f32, k = 1.
    check_random_payloads::<PcaGlobal>(12, 400, 35, &[0, 1, 0, 1, 0, 0, 0], 150);
}

#[test]
fn conformance_q8_full_rank() {
    // All 30 components: only the 8-bit basis and weights (and the f16 means) are lost.
    let p = PcaGlobalParams {
        components: 30,
        precision: Precision::Q8,
        ..Default::default()
    };
    Kit::<PcaGlobal>::new(p)
        .promise(Promise::RelativeRmse(PROMISE_Q8))
        .extreme(
            btf_codec::conformance::Extreme::Range,
            Promise::RelativeRmse(PROMISE_Q8_RANGE),
        )
        .bad_params(BAD)
        .check();
}

/// Promised relative rmse of the full-rank q8 model (measured 1.9e-3 on the smooth fixture).
const PROMISE_Q8: f64 = 5e-3;
/// The same on 1e-6..1e4 per-texel scales (measured 8.7e-3).
const PROMISE_Q8_RANGE: f64 = 0.02;
