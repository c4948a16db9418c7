//! The shared conformance kit on the main settings of `tucker` (kit shape: 3 views × 4 lights
//! × 6 × 5 texels, so full ranks are 30 × 3 × 4 × 3).

use btf_codec::conformance::{Extreme, Kit, Promise, check_random_payloads};
use codec_tucker::{Precision, Tucker, TuckerParams};

const BAD: &[(&str, &str)] = &[
    ("texels = 0", "texels"),
    ("texels = 5000", "texels"),
    ("views = 0", "views"),
    ("lights = 2000", "lights"),
    ("colours = 4", "colours"),
    ("colours = 0", "colours"),
    ("iterations = 17", "iterations"),
    ("em_iterations = 33", "em_iterations"),
    ("em_tolerance = 1.5", "em_tolerance"),
    ("em_tolerance = -0.1", "em_tolerance"),
    ("precision = \"bf16\"", "bf16"),
    ("transform = \"log\"", "log"),
];

#[test]
fn conformance_full_ranks_f32_is_lossless() {
    // Ranks above the kit's mode sizes are clamped to them: complete bases, so every fixture,
    // the 1e-6..1e4 range included (no mean mixes texels), is reproduced to f32 rounding.
    let p = TuckerParams {
        texels: 64,
        views: 64,
        lights: 64,
        precision: Precision::F32,
        ..Default::default()
    };
    Kit::<Tucker>::new(p)
        .promise(Promise::F32_FULL_RANK)
        .bad_params(BAD)
        .check();
}

#[test]
fn conformance_full_ranks_of_the_square_roots_f32_is_lossless() {
    // Complete bases of the square roots: the squares come back within f32 rounding.
    let p = TuckerParams {
        texels: 64,
        views: 64,
        lights: 64,
        precision: Precision::F32,
        transform: btf_codec::transform::Transform::Sqrt,
        ..Default::default()
    };
    Kit::<Tucker>::new(p)
        .promise(Promise::F32_FULL_RANK)
        .bad_params(BAD)
        .check();
}

#[test]
fn conformance_default_f16() {
    // Defaults clamp to full ranks on the kit shape; f16 factors, core and weights.
    Kit::<Tucker>::new(TuckerParams::default())
        .promise(Promise::RelativeRmse(2e-3))
        .bad_params(BAD)
        .check();
}

/// A lossy point: truncated `ranks` (texels, views, lights, colours), `iterations` HOOI sweeps,
/// factors in `precision`. Measured relative rmse on the smooth and the 1e-6..1e4 fixtures
/// 0.075–0.078 at both points below, hence 0.09; `rank_k` is the rank-k fixture's promise.
fn truncated(ranks: [usize; 4], iterations: usize, precision: Precision, rank_k: f64) {
    let [texels, views, lights, colours] = ranks;
    let p = TuckerParams {
        texels,
        views,
        lights,
        colours,
        iterations,
        precision,
        ..Default::default()
    };
    Kit::<Tucker>::new(p)
        .promise(Promise::RelativeRmse(0.09))
        .extreme(Extreme::Range, Promise::RelativeRmse(0.09))
        // mean + rank 2 in the texel × ABRDF sense is not of multilinear rank (·, 2, 2, ·).
        .extreme(Extreme::RankK, Promise::RelativeRmse(rank_k))
        .check();
}

#[test]
fn conformance_truncated_hosvd() {
    // Ranks 6 × 2 × 2 × 3 without HOOI, f16. Measured relative rmse: smooth 0.078,
    // 1e-6..1e4 0.077, rank-k 0.177.
    truncated([6, 2, 2, 3], 0, Precision::F16, 0.2);
}

#[test]
fn conformance_truncated_hooi_f32() {
    // Ranks 8 × 2 × 3 × 3, 3 HOOI sweeps, f32. Measured: smooth 0.075, 1e-6..1e4 0.075,
    // rank-k 0.140.
    truncated([8, 2, 3, 3], 3, Precision::F32, 0.16);
}

#[test]
fn fuzzed_payloads_never_panic() {
    // Odd tries: random lengths; even tries: the exact length of a 1×1×1×1 f32 stream with all
    // ranks 1 (1 shape byte + 18 header bytes + 7 values · 4), random values after the header.
    let header = [0, 1, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0];
    check_random_payloads::<Tucker>(13, 400, 47, &header, 150);
}

#[test]
fn conformance_default_q8() {
    // Full ranks on the kit shape, every factor, the core and the weights in 8 bits.
    let p = TuckerParams {
        precision: Precision::Q8,
        ..Default::default()
    };
    Kit::<Tucker>::new(p)
        .promise(Promise::RelativeRmse(PROMISE_Q8))
        .extreme(Extreme::Range, Promise::RelativeRmse(PROMISE_Q8_RANGE))
        .bad_params(BAD)
        .check();
}

/// Full ranks in q8 on the smooth fixture (measured 1.2e-2: the core and every factor are
/// rounded, and their errors multiply).
const PROMISE_Q8: f64 = 0.03;
/// The same on 1e-6..1e4 per-texel scales (measured 1.2e-2).
const PROMISE_Q8_RANGE: f64 = 0.03;
