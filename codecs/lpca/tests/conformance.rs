//! The shared conformance kit on the main settings of `lpca` (kit fixture: 3 views × 4 lights ×
//! 6 × 5 texels, 36 values per ABRDF).

use btf_codec::conformance::{Extreme, Kit, Promise, check_random_payloads};
use btf_codec::transform::Transform;
use codec_lpca::{Lpca, LpcaParams, MaskMode, Precision};

const BAD: &[(&str, &str)] = &[
    ("clusters = 0", "clusters"),
    ("components = 0", "components"),
    ("components = 1025", "components"),
    ("reduced_dims = 0", "reduced_dims"),
    ("iterations = 65", "iterations"),
    ("kmeans_iterations = 65", "kmeans_iterations"),
    ("precision = \"f64\"", "f64"),
    ("mask = \"none\"", "none"),
    ("transform = \"log\"", "log"),
];

fn params(clusters: usize, components: usize, precision: Precision) -> LpcaParams {
    LpcaParams {
        clusters,
        components,
        precision,
        ..Default::default()
    }
}

#[test]
fn conformance_four_clusters_four_components_f16() {
    Kit::<Lpca>::new(params(4, 4, Precision::F16))
        .promise(Promise::RelativeRmse(PROMISE_F16))
        .extreme(Extreme::Range, Promise::RelativeRmse(PROMISE_F16_RANGE))
        .masked_promise(Promise::RelativeRmse(PROMISE_F16_MASKED))
        .bad_params(BAD)
        .check();
}

#[test]
fn conformance_as_many_clusters_as_texels_f32_is_exact() {
    // 30 texels, 30 clusters: every cluster holds one texel, stored as its mean in f32.
    Kit::<Lpca>::new(params(30, 2, Precision::F32))
        .promise(Promise::Bounded { abs: 0.0, rel: 0.0 })
        .bad_params(BAD)
        .check();
}

#[test]
fn conformance_root_transforms_as_many_clusters_as_texels_f32() {
    // One texel per cluster, stored as its mean: the squares (cubes) of the f32 roots come back
    // within f32 rounding (not bit-exact, unlike linear).
    for transform in [Transform::Sqrt, Transform::Cbrt] {
        let p = LpcaParams {
            transform,
            ..params(30, 2, Precision::F32)
        };
        Kit::<Lpca>::new(p)
            .promise(Promise::Bounded {
                abs: 1e-30,
                rel: 1e-6,
            })
            .bad_params(BAD)
            .check();
    }
}

#[test]
fn conformance_one_cluster_f32_full_rank() {
    // One cluster with 30 texels: rank ≤ 29 after centering, 29 components reproduce it.
    Kit::<Lpca>::new(params(1, 29, Precision::F32))
        .f32_full_rank()
        .check();
}

#[test]
fn conformance_fill_f16() {
    let p = LpcaParams {
        mask: MaskMode::Fill,
        ..params(4, 4, Precision::F16)
    };
    // fill takes the kit's 1e3 garbage at undefined texels as data, by design.
    Kit::<Lpca>::new(p)
        .promise(Promise::RelativeRmse(PROMISE_F16))
        .extreme(Extreme::Range, Promise::RelativeRmse(PROMISE_F16_RANGE))
        .masked_promise(Promise::RelativeRmse(PROMISE_FILL_MASKED))
        .check();
}

/// Promised relative rmse of 4 clusters × 4 components in f16 on the smooth fixture (measured
/// 1.7e-4 in weighted and fill mode; the report is printed by the tests).
const PROMISE_F16: f64 = 1e-3;
/// The same on the masked fixture (weighted: undefined values imputed by the cluster mean in
/// the fit, least-squares weights).
/// Measured 1.5e-2: the imputed values of the partly undefined texels pull the PCAs (no EM).
const PROMISE_F16_MASKED: f64 = 0.03;
/// The same on 1e-6..1e4 per-texel scales (measured 1.9e-4).
const PROMISE_F16_RANGE: f64 = 1e-3;
/// fill on the masked fixture: the 1e3 garbage texels are data and form clusters of their own
/// here (measured 1.7e-4); promised loosely because that depends on the clustering.
const PROMISE_FILL_MASKED: f64 = 0.01;

#[test]
fn fuzzed_payloads_never_panic() {
    // Even tries: the exact length of a 1×1×1×1 f32 stream with one cluster and k = 1 (1 shape
    // byte + 10 header bytes + 1 index + mean 12 + basis 12 + weight 4), random values after
    // the header: format 1, f32, C = 1, k = 1, index 0.
    check_random_payloads::<Lpca>(11, 400, 40, &[0, 1, 0, 1, 0, 0, 0, 1, 0, 0, 0, 0], 100);
}

#[test]
fn conformance_four_clusters_four_components_q8() {
    Kit::<Lpca>::new(params(4, 4, Precision::Q8))
        .promise(Promise::RelativeRmse(PROMISE_Q8))
        .extreme(Extreme::Range, Promise::RelativeRmse(PROMISE_Q8_RANGE))
        .masked_promise(Promise::RelativeRmse(PROMISE_F16_MASKED))
        .bad_params(BAD)
        .check();
}

/// 4 clusters × 4 components in q8 on the smooth fixture (measured 8.9e-4).
const PROMISE_Q8: f64 = 3e-3;
/// The same on 1e-6..1e4 per-texel scales (measured 8.5e-4).
const PROMISE_Q8_RANGE: f64 = 3e-3;
