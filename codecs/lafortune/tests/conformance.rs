//! The shared conformance kit on the main settings.

use btf_codec::conformance::{Extreme, Kit, Promise};
use codec_lafortune::{FitMode, Lafortune, LafortuneParams, Precision};

const BAD: &[(&str, &str)] = &[
    ("lobes = 0", "lobes"),
    ("lobes = 4", "lobes"),
    ("iterations = 1001", "iterations"),
    ("exponent_max = 0.5", "exponent_max"),
    ("exponent_max = 1e9", "exponent_max"),
    ("fit = \"sometimes\"", "fit"),
    ("precision = \"f8\"", "precision"),
];

fn run(params: LafortuneParams, promise: f64) {
    println!("{params:?}");
    Kit::<Lafortune>::new(params)
        .promise(Promise::RelativeRmse(promise))
        // A constant ABRDF (not proportional to l.z) and the rank-2 fixture's random ABRDFs are
        // outside the model family (measured 0.30–0.32 and 0.32–0.35 × rms for every setting).
        .extreme(Extreme::Constant, Promise::RelativeRmse(0.4))
        .extreme(Extreme::RankK, Promise::RelativeRmse(0.45))
        .bad_params(BAD)
        .check();
}

#[test]
fn conformance_default() {
    // The kit's smooth fixture (a constant term not proportional to l.z, a highlight
    // ((v·l + 1)/2)^8) is outside the model family: ~7.9% relative RMSE is model error (300 LM
    // iterations give the same), hence the promise of 10%.
    run(LafortuneParams::default(), 0.1);
}

#[test]
fn conformance_two_lobes_f32() {
    run(
        LafortuneParams {
            lobes: 2,
            precision: Precision::F32,
            ..LafortuneParams::default()
        },
        0.1,
    );
}

#[test]
fn conformance_per_view_three_lobes() {
    run(
        LafortuneParams {
            lobes: 3,
            fit: FitMode::PerView,
            exponent_max: 100.0,
            ..LafortuneParams::default()
        },
        0.05,
    );
}
