//! The shared conformance kit on the main settings, and a fuzz-style pass over random payloads.

use btf_codec::conformance::{Extreme, Kit, Promise, fuzz_payload};
use btf_core::rng::SplitMix64;
use codec_normal_diffuse::{NormalDiffuse, NormalDiffuseParams, Precision, Specular};

const BAD: &[(&str, &str)] = &[
    ("exponent = 0.5", "exponent"),
    ("exponent = 1001.0", "1..=1000"),
    ("iterations = 101", "iterations"),
    ("threshold = 1.0", "threshold"),
    ("threshold = -0.1", "threshold"),
    ("specular = \"blinn\"", "blinn"),
    ("precision = \"u4\"", "u4"),
];

#[test]
fn conformance_diffuse_f16() {
    // The smooth fixture is not of the model's family (view falloff, a soft highlight over the
    // view–light half angle): the promise is the relative RMSE measured, with margin (measured: 0.23).
    Kit::<NormalDiffuse>::new(NormalDiffuseParams::default())
        .promise(Promise::RelativeRmse(0.3))
        // the rank-2 fixture's random ABRDFs are outside the model family (measured 0.30)
        .extreme(Extreme::RankK, Promise::RelativeRmse(0.4))
        .bad_params(BAD)
        .check();
}

#[test]
fn conformance_phong_srgb8() {
    let params = NormalDiffuseParams {
        specular: Specular::Phong,
        exponent: 8.0,
        iterations: 20,
        threshold: 0.05,
        precision: Precision::Srgb8,
    };
    Kit::<NormalDiffuse>::new(params)
        .promise(Promise::RelativeRmse(0.25))
        // sRGB8 stores albedo in [0, 1]: values up to 1e4 saturate, so the promise is only
        // "no worse than decoding zeros" (measured 0.9985 × rms).
        .extreme(Extreme::Range, Promise::RelativeRmse(1.0))
        // the rank-2 fixture's random ABRDFs are outside the model family (measured 0.28)
        .extreme(Extreme::RankK, Promise::RelativeRmse(0.4))
        .bad_params(BAD)
        .check();
}

/// A payload of the right length for the shape `fuzz_payload` picks from `dims`, with a valid
/// header and random contents after it.
fn random_payload(rng: &mut SplitMix64, dims: u8, specular: bool, srgb8: bool) -> Vec<u8> {
    let d = |shift: u8| 1 + ((dims >> shift) & 3) as usize;
    let (views, lights, rows, cols) = (d(0), d(2), d(4), d(6));
    let texels = rows * cols;
    let mut p = vec![dims, 1, u8::from(specular), u8::from(srgb8)];
    let e: f32 = if specular {
        1.0 + 999.0 * rng.uniform() as f32
    } else {
        0.0
    };
    p.extend_from_slice(&e.to_le_bytes());
    for _ in 0..2 * (views + lights) {
        let x = (rng.uniform() * 8.0 - 4.0) as f32;
        p.extend_from_slice(&x.to_le_bytes());
    }
    let per = if srgb8 { 1 } else { 2 };
    let rest = 4 * texels + per * 3 * texels + if specular { per * texels } else { 0 };
    p.extend((0..rest).map(|_| rng.next_u64() as u8));
    p
}

#[test]
fn random_payloads_never_panic() {
    let mut rng = SplitMix64::new(11);
    let mut parsed = 0;
    let mut tried = 0;
    for dims in 0..=255u8 {
        for (specular, srgb8) in [(false, false), (true, false), (false, true), (true, true)] {
            let p = random_payload(&mut rng, dims, specular, srgb8);
            parsed += usize::from(fuzz_payload::<NormalDiffuse>(&p));
            // Truncated and extended: never parse.
            assert!(!fuzz_payload::<NormalDiffuse>(&p[..p.len() - 1]));
            let mut longer = p.clone();
            longer.push(0);
            assert!(!fuzz_payload::<NormalDiffuse>(&longer));
            // Pure noise of the same length.
            let noise: Vec<u8> = (0..p.len()).map(|_| rng.next_u64() as u8).collect();
            let _ = fuzz_payload::<NormalDiffuse>(&[&[dims][..], &noise[1..]].concat());
            tried += 4;
        }
    }
    println!("random payloads: {tried} tried, {parsed} well-formed ones parsed and decoded");
    // f16 noise holds NaN/∞ codes (rejected) in about 3 % of the values; many still parse.
    assert!(parsed > 100, "only {parsed} well-formed payloads parsed");
}
