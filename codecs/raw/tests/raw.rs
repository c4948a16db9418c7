//! Conformance and must-show tests of the `raw` codec.

use btf_codec::Codec;
use btf_codec::conformance::{Extreme, Kit, Promise, fuzz_payload, fuzz_shape};
use btf_codec::fixtures;
use btf_codec::stream::read_container;
use btf_core::color::srgb_decode;
use btf_core::rng::SplitMix64;
use btf_core::{Btf, BtfShape};
use codec_raw::{F16_MAX, Precision, Raw, RawParams};
use half::f16;

fn raw(p: Precision) -> Raw {
    Raw::new(RawParams { precision: p }).unwrap()
}

fn shape() -> BtfShape {
    BtfShape::new(3, 4, 6, 5).unwrap()
}

/// The kit for `precision` with the promise `|error| ≤ abs + rel · |x|`.
fn kit(precision: Precision, abs: f64, rel: f64) -> Kit<Raw> {
    Kit::<Raw>::new(RawParams { precision }).promise(Promise::Bounded { abs, rel })
}

#[test]
fn conformance_f16() {
    let report = kit(Precision::F16, 6e-8, 1.0 / 2048.0)
        .bad_params(&[("precision = \"f32\"", "f32")])
        .check();
    // f16 keeps 11 significant bits in its normal range (from 6.1e-5); the extreme fixture
    // reaches below it, where the error is at most half the subnormal step 2^-24.
    for c in &report.cases {
        if c.fixture == "values 1e-6..1e4" {
            assert!(c.error.max_abs <= 1e4 / 2048.0, "{}", c.error.max_abs);
        } else {
            assert!(
                c.error.max_rel <= 1.0 / 2048.0 + 1e-9,
                "{}: {}",
                c.fixture,
                c.error.max_rel
            );
        }
    }
}

#[test]
fn conformance_u8() {
    kit(Precision::U8, 6e-3, 0.0)
        // 6e-3 of the stream's white, which is about 1e4 here (measured max 15.5)
        .extreme(
            Extreme::Range,
            Promise::Bounded {
                abs: 60.0,
                rel: 0.0,
            },
        )
        .check();
}

fn encode(codec: &Raw, f: &fixtures::Fixture) -> Vec<u8> {
    codec.encode(&f.input().unwrap()).unwrap()
}

#[test]
fn f16_is_exact_to_f16_rounding_and_clamps_above_65504() {
    let s = BtfShape::new(2, 2, 3, 3).unwrap();
    let mut f = fixtures::smooth(s);
    let mut rng = SplitMix64::new(11);
    let special = [1e5f32, -1e5, 65519.0, 65520.0, 1e-8, -3e-6, 0.0, 65504.0];
    let mut i = 0;
    for v in 0..2 {
        for l in 0..2 {
            for r in 0..3 {
                for c in 0..3 {
                    let x = if i < special.len() {
                        special[i]
                    } else {
                        (10f64.powf(-7.0 + 11.0 * rng.uniform()) * (rng.uniform() - 0.3)) as f32
                    };
                    i += 1;
                    f.values.set(v, l, r, c, [x, x * 0.5, -x]);
                }
            }
        }
    }
    let back = Raw::decode(&encode(&raw(Precision::F16), &f)).unwrap();
    for v in 0..2 {
        for l in 0..2 {
            for r in 0..3 {
                for c in 0..3 {
                    let (a, b) = (f.values.get(v, l, r, c), back.get(v, l, r, c));
                    for k in 0..3 {
                        let want = f16::from_f32(a[k].clamp(-F16_MAX, F16_MAX)).to_f32();
                        assert_eq!(b[k], want, "value {} at ({v},{l},{r},{c})", a[k]);
                        assert!(b[k].is_finite());
                    }
                }
            }
        }
    }
    assert_eq!(back.get(0, 0, 0, 0)[0], 65504.0);
    assert_eq!(back.get(0, 0, 0, 1)[0], -65504.0);
}

#[test]
fn masked_stream_holds_mask_bits_and_defined_values_only() {
    let f = fixtures::one_view_texel(shape(), 1e3);
    let m = f.mask.as_ref().unwrap();
    let (views, lights, n) = (3, 4, 30);
    let defined = m.count_defined();
    assert!(defined < views * n);
    for (p, bpv, extra) in [(Precision::F16, 2, 0), (Precision::U8, 1, 4)] {
        let stream = encode(&raw(p), &f);
        let (_, payload) = read_container(&stream).unwrap();
        let expected = 2 + extra + (views * n).div_ceil(8) + defined * lights * 3 * bpv;
        assert_eq!(payload.len(), expected, "{p:?}");
        let back = Raw::decode(&stream).unwrap();
        for v in 0..views {
            for l in 0..lights {
                for r in 0..6 {
                    for c in 0..5 {
                        let b = back.get(v, l, r, c);
                        if m.get(v, r, c) {
                            if p == Precision::F16 {
                                let a = f.values.get(v, l, r, c);
                                assert_eq!(b[0], f16::from_f32(a[0]).to_f32());
                            }
                        } else {
                            assert_eq!(b, [0.0; 3], "undefined ({v},{r},{c}) decodes to 0");
                        }
                    }
                }
            }
        }
    }
    // Unmasked: every value stored.
    let full = fixtures::smooth(shape());
    let stream = encode(&raw(Precision::F16), &full);
    let (_, payload) = read_container(&stream).unwrap();
    assert_eq!(payload.len(), 2 + views * lights * n * 3 * 2);
}

#[test]
fn u8_uses_the_largest_value_as_white_and_is_nearest_in_srgb() {
    let f = fixtures::smooth(shape());
    let stream = encode(&raw(Precision::U8), &f);
    let (_, payload) = read_container(&stream).unwrap();
    let white = f32::from_le_bytes([payload[2], payload[3], payload[4], payload[5]]);
    let s = shape();
    let mut max = 0.0f32;
    for v in 0..s.views {
        for l in 0..s.lights {
            for r in 0..s.rows {
                for c in 0..s.cols {
                    max = max.max(f.values.get(v, l, r, c).into_iter().fold(0.0, f32::max));
                }
            }
        }
    }
    assert_eq!(white, max);
    let back = Raw::decode(&stream).unwrap();
    let enc = |x: f32| btf_core::color::srgb_encode(x / white) * 255.0;
    let mut worst = 0.0f32;
    for v in 0..s.views {
        for l in 0..s.lights {
            for r in 0..s.rows {
                for c in 0..s.cols {
                    let (a, b) = (f.values.get(v, l, r, c), back.get(v, l, r, c));
                    for k in 0..3 {
                        // Decoded value is a level, and the nearest level in encoded space.
                        let q = enc(b[k]).round();
                        assert!((white * srgb_decode(q / 255.0) - b[k]).abs() <= 1e-6 * white);
                        let d = (enc(a[k]) - q).abs();
                        worst = worst.max(d);
                        assert!(d <= 0.5 + 1e-3, "value {} level {q}", a[k]);
                    }
                }
            }
        }
    }
    println!("u8: white {white}, worst encoded-space distance {worst:.4} levels");
    // All black: white falls back to 1 and every value decodes to 0.
    let black = fixtures::black(shape());
    let stream = encode(&raw(Precision::U8), &black);
    let (_, payload) = read_container(&stream).unwrap();
    assert_eq!(
        f32::from_le_bytes([payload[2], payload[3], payload[4], payload[5]]),
        1.0
    );
    assert_eq!(
        Raw::decode(&stream).unwrap(),
        Btf::zeros_f32(shape()).unwrap()
    );
}

#[test]
fn random_and_mutated_payloads_never_panic() {
    let mut rng = SplitMix64::new(5);
    let mut parsed = 0;
    let mut tried = 0;
    // Valid payloads of the fuzz shapes, then mutated.
    for dims in [0u8, 0x55, 0xAA, 0xFF, 0x1B] {
        let s = fuzz_shape(dims);
        for p in [Precision::F16, Precision::U8] {
            for f in [fixtures::smooth(s), fixtures::one_view_texel(s, 7.0)] {
                let stream = encode(&raw(p), &f);
                let (_, payload) = read_container(&stream).unwrap();
                let mut data = vec![dims];
                data.extend_from_slice(payload);
                assert!(fuzz_payload::<Raw>(&data), "valid payload rejected");
                for _ in 0..200 {
                    let mut d = data.clone();
                    let flips = 1 + (rng.next_u64() % 4) as usize;
                    for _ in 0..flips {
                        let at = 1 + (rng.next_u64() as usize) % (d.len() - 1).max(1);
                        if at < d.len() {
                            d[at] ^= 1 << (rng.next_u64() % 8);
                        }
                    }
                    if rng.next_u64().is_multiple_of(4) {
                        let cut = (rng.next_u64() as usize) % d.len();
                        d.truncate(cut);
                    }
                    parsed += usize::from(fuzz_payload::<Raw>(&d));
                    tried += 1;
                }
            }
        }
    }
    for _ in 0..2000 {
        let len = (rng.next_u64() % 64) as usize;
        let d: Vec<u8> = (0..len).map(|_| rng.next_u64() as u8).collect();
        parsed += usize::from(fuzz_payload::<Raw>(&d));
        tried += 1;
    }
    println!("{tried} fuzzed payloads, {parsed} parsed");
    assert!(parsed > 0 && parsed < tried);
}
