//! Conformance and must-show tests of the `abrdf-image` codec.

use btf_codec::conformance::{Extreme, Kit, Promise, fuzz_payload, fuzz_shape};
use btf_codec::fixtures::{self, Fixture};
use btf_codec::stream::read_container;
use btf_codec::{Codec, compare};
use btf_core::BtfShape;
use btf_core::color::{srgb_decode, srgb_encode};
use btf_core::rng::SplitMix64;
use codec_abrdf_image::{AbrdfImage, AbrdfImageParams, Chroma, Format, Huffman, White};

fn codec(format: Format, quality: u32, k: u32) -> AbrdfImage {
    AbrdfImage::new(AbrdfImageParams {
        format,
        quality,
        texels_per_image: k,
        ..Default::default()
    })
    .unwrap()
}

fn encode(c: &AbrdfImage, f: &Fixture) -> Vec<u8> {
    c.encode(&f.input().unwrap()).unwrap()
}

const BAD: &[(&str, &str)] = &[
    ("quality = 0", "quality"),
    ("quality = 101", "quality"),
    ("texels_per_image = 0", "texels_per_image"),
    ("texels_per_image = 257", "texels_per_image"),
    ("format = \"webp\"", "webp"),
];

#[test]
fn conformance_png8() {
    Kit::<AbrdfImage>::new(AbrdfImageParams::default())
        .promise(Promise::Bounded {
            abs: 6e-3,
            rel: 0.0,
        })
        // the 6e-3 is of each texel's white, up to 1e4 here (measured rmse 0.003 × rms)
        .extreme(Extreme::Range, Promise::RelativeRmse(0.01))
        .bad_params(BAD)
        .check();
}

#[test]
fn conformance_png16_per_texel() {
    Kit::<AbrdfImage>::new(AbrdfImageParams {
        format: Format::Png16,
        texels_per_image: 1,
        ..Default::default()
    })
    .promise(Promise::Bounded {
        abs: 3e-5,
        rel: 0.0,
    })
    // the 3e-5 is of each texel's white, up to 1e4 here (measured rmse 1.1e-5 × rms)
    .extreme(Extreme::Range, Promise::RelativeRmse(1e-4))
    .check();
}

#[test]
fn conformance_jpeg() {
    Kit::<AbrdfImage>::new(AbrdfImageParams {
        format: Format::Jpeg,
        quality: 90,
        texels_per_image: 4,
        white: White::Stream,
        ..Default::default()
    })
    .promise(Promise::RelativeRmse(0.1))
    // one white for the stream: texels far below it lose their detail (measured 0.082 and
    // 0.100 × rms)
    .extreme(Extreme::Range, Promise::RelativeRmse(0.15))
    .extreme(Extreme::RankK, Promise::RelativeRmse(0.15))
    .check();
}

#[test]
fn conformance_jpeg_optimized_420() {
    Kit::<AbrdfImage>::new(AbrdfImageParams {
        format: Format::Jpeg,
        quality: 90,
        texels_per_image: 4,
        white: White::Stream,
        chroma: Chroma::Quarter,
        huffman: Huffman::Optimized,
        ..Default::default()
    })
    // 4:2:0 halves the chroma along views and lights, where an ABRDF's colour changes as fast
    // as its brightness: the rank-k fixture's error grows from 0.1 to 0.21 × rms (measured)
    .promise(Promise::RelativeRmse(0.1))
    .extreme(Extreme::Range, Promise::RelativeRmse(0.15))
    .extreme(Extreme::RankK, Promise::RelativeRmse(0.25))
    .bad_params(&[("chroma = \"411\"", "411"), ("huffman = \"best\"", "best")])
    .check();
}

/// The kit's constant fixture at its white: every level 255, so 16 × 12 mosaics whose
/// optimized Huffman tables the `image` decoder misreads (black rows). The codec must store
/// the standard tables there and decode the constant exactly (up to JPEG's ±1 level).
#[test]
fn optimized_tables_fall_back_where_the_decoder_misreads_them() {
    let shape = BtfShape::new(3, 4, 6, 5).unwrap();
    let f = fixtures::constant(shape, 0.37);
    let params = |huffman| AbrdfImageParams {
        format: Format::Jpeg,
        texels_per_image: 4,
        white: White::Stream,
        huffman,
        ..Default::default()
    };
    let opt = AbrdfImage::new(params(Huffman::Optimized)).unwrap();
    let std = AbrdfImage::new(params(Huffman::Standard)).unwrap();
    let (a, b) = (encode(&opt, &f), encode(&std, &f));
    let back = AbrdfImage::decode(&a).unwrap();
    let e = compare(&f.values, &back, None);
    assert!(e.max_abs <= 0.37 * 0.01, "max error {}", e.max_abs);
    assert!(
        a.len() <= b.len(),
        "optimized {} > standard {}",
        a.len(),
        b.len()
    );
}

/// On a smooth fixture the optimized tables are kept and make the stream smaller at the same
/// error (the same coefficients), and 4:2:0 smaller still at a larger error.
#[test]
fn optimized_tables_and_subsampling_shrink_jpeg_streams() {
    let shape = BtfShape::new(9, 9, 32, 32).unwrap();
    let f = fixtures::smooth(shape);
    let run = |huffman, chroma| {
        let c = AbrdfImage::new(AbrdfImageParams {
            format: Format::Jpeg,
            huffman,
            chroma,
            ..Default::default()
        })
        .unwrap();
        let s = encode(&c, &f);
        let e = compare(&f.values, &AbrdfImage::decode(&s).unwrap(), None);
        (s.len(), e.rmse / e.rms_reference)
    };
    let (standard, e_std) = run(Huffman::Standard, Chroma::Full);
    let (optimized, e_opt) = run(Huffman::Optimized, Chroma::Full);
    let (quarter, e_quarter) = run(Huffman::Optimized, Chroma::Quarter);
    eprintln!(
        "bytes {standard} {optimized} {quarter}, relative rmse {e_std:.4} {e_opt:.4} {e_quarter:.4}"
    );
    assert!(optimized < standard, "{optimized} !< {standard}");
    assert_eq!(e_opt, e_std);
    assert!(
        e_std <= 0.07,
        "4:4:4 relative rmse {e_std} (measured 0.060)"
    );
    assert!(quarter < optimized, "{quarter} !< {optimized}");
    assert!(
        e_quarter > e_std && e_quarter <= 0.1,
        "4:2:0 relative rmse {e_quarter} (measured 0.086)"
    );
}

/// |decoded − x| ≤ half a level of the tone mapping, computed per value.
fn check_quantization_bound(f: &Fixture, m: f32, k: u32, format: Format) {
    let back = AbrdfImage::decode(&encode(&codec(format, 90, k), f)).unwrap();
    let s = f.values.shape();
    let h = 0.5 / m;
    let mut worst = 0.0f64;
    for r in 0..s.rows {
        for c in 0..s.cols {
            let mut w = 0.0f32;
            for v in 0..s.views {
                for l in 0..s.lights {
                    w = w.max(f.values.get(v, l, r, c).into_iter().fold(0.0, f32::max));
                }
            }
            for v in 0..s.views {
                for l in 0..s.lights {
                    let (a, b) = (f.values.get(v, l, r, c), back.get(v, l, r, c));
                    for ch in 0..3 {
                        let e = srgb_encode(a[ch] / w);
                        let up = srgb_decode((e + h).min(1.0)) - srgb_decode(e);
                        let down = srgb_decode(e) - srgb_decode((e - h).max(0.0));
                        let bound = w * up.max(down) + 1e-6 * w;
                        let d = (a[ch] - b[ch]).abs();
                        worst = worst.max(f64::from(d / bound));
                        assert!(
                            d <= bound,
                            "({v},{l},{r},{c}) {} → {} (bound {bound})",
                            a[ch],
                            b[ch]
                        );
                    }
                }
            }
        }
    }
    println!("{format:?} k={k}: worst error / bound = {worst:.3}");
}

#[test]
fn png_round_trip_is_within_half_a_tone_level() {
    let f = fixtures::smooth(BtfShape::new(4, 5, 7, 6).unwrap());
    check_quantization_bound(&f, 65535.0, 3, Format::Png16);
    check_quantization_bound(&f, 255.0, 16, Format::Png8);
    let x = fixtures::extreme_range(BtfShape::new(4, 5, 7, 6).unwrap(), 3);
    check_quantization_bound(&x, 65535.0, 2, Format::Png16);
}

#[test]
fn mosaic_and_per_texel_decode_identically_for_png() {
    let f = fixtures::smooth(BtfShape::new(4, 5, 7, 6).unwrap());
    for format in [Format::Png8, Format::Png16] {
        let one = encode(&codec(format, 90, 1), &f);
        let reference = AbrdfImage::decode(&one).unwrap();
        for k in [2, 3, 16] {
            let s = encode(&codec(format, 90, k), &f);
            assert_eq!(
                AbrdfImage::decode(&s).unwrap(),
                reference,
                "{format:?} k = {k}"
            );
            println!("{format:?}: k=1 {} B, k={k} {} B", one.len(), s.len());
        }
    }
}

#[test]
fn jpeg_quality_orders_error_and_size() {
    let f = fixtures::smooth(BtfShape::new(6, 8, 8, 8).unwrap());
    let mut last: Option<(f64, usize)> = None;
    for q in [50, 75, 90, 100] {
        let s = encode(&codec(Format::Jpeg, q, 8), &f);
        let e = compare(&f.values, &AbrdfImage::decode(&s).unwrap(), None);
        println!("jpeg q{q}: {} B, rmse {:.3e}", s.len(), e.rmse);
        if let Some((rmse, bytes)) = last {
            assert!(s.len() > bytes, "size grows with quality ({q})");
            assert!(e.rmse < rmse, "rmse falls with quality ({q})");
        }
        last = Some((e.rmse, s.len()));
    }
}

#[test]
fn undefined_views_are_filled_with_the_mean_of_defined_views() {
    let s = BtfShape::new(3, 4, 6, 5).unwrap();
    let f = fixtures::one_view_texel(s, 1e3);
    let back = AbrdfImage::decode(&encode(&codec(Format::Png16, 90, 16), &f)).unwrap();
    // Texel (0, 0) is defined in view 1 only: views 0 and 2 decode to view 1's values.
    for l in 0..4 {
        let want = f.values.get(1, l, 0, 0);
        for v in [0, 2] {
            let got = back.get(v, l, 0, 0);
            for ch in 0..3 {
                assert!(
                    (got[ch] - want[ch]).abs() < 1e-4,
                    "view {v} light {l}: {got:?} vs {want:?}"
                );
            }
        }
    }
    // Texel (1, 2) is undefined in view 1 only ((r + v) % cols == c): mean of views 0 and 2.
    let m = f.mask.as_ref().unwrap();
    assert!(!m.get(1, 1, 2) && m.get(0, 1, 2) && m.get(2, 1, 2));
    for l in 0..4 {
        let (a, b, got) = (
            f.values.get(0, l, 1, 2),
            f.values.get(2, l, 1, 2),
            back.get(1, l, 1, 2),
        );
        for ch in 0..3 {
            assert!((got[ch] - 0.5 * (a[ch] + b[ch])).abs() < 1e-4);
        }
    }
}

#[test]
fn malformed_images_are_errors() {
    let s = BtfShape::new(2, 3, 4, 4).unwrap();
    let f = fixtures::smooth(s);
    let stream = encode(&codec(Format::Png8, 90, 4), &f);
    let (_, payload) = read_container(&stream).unwrap();
    // A valid PNG of the wrong size (the 2 × 2 block image of k = 2) in place of the 4 × 4 one.
    let small = encode(
        &codec(Format::Png8, 90, 2),
        &fixtures::smooth(BtfShape::new(2, 3, 2, 2).unwrap()),
    );
    let (_, small_payload) = read_container(&small).unwrap();
    let head = 1 + 4 + 1 + 4 * 16;
    let mut forged = payload[..head].to_vec();
    forged.extend_from_slice(&small_payload[1 + 4 + 1 + 4 * 4..]);
    let err = AbrdfImage::decode_payload(s, &forged)
        .err()
        .expect("wrong-size image accepted");
    assert!(err.to_string().contains("pixels"), "{err}");
    // Garbage bytes in place of the PNG.
    let mut garbage = payload[..head].to_vec();
    garbage.extend_from_slice(&8u32.to_le_bytes());
    garbage.extend_from_slice(b"notapng!");
    let err = AbrdfImage::decode_payload(s, &garbage)
        .err()
        .expect("garbage accepted");
    assert!(err.to_string().contains("image #0"), "{err}");
}

#[test]
fn random_and_mutated_payloads_never_panic() {
    let mut rng = SplitMix64::new(9);
    let (mut parsed, mut tried) = (0, 0);
    for dims in [0x55u8, 0xFF, 0x1B] {
        let s = fuzz_shape(dims);
        for format in [Format::Png8, Format::Png16, Format::Jpeg] {
            let stream = encode(&codec(format, 80, 2), &fixtures::smooth(s));
            let (_, payload) = read_container(&stream).unwrap();
            let mut data = vec![dims];
            data.extend_from_slice(payload);
            assert!(fuzz_payload::<AbrdfImage>(&data));
            for _ in 0..100 {
                let mut d = data.clone();
                for _ in 0..1 + rng.next_u64() % 4 {
                    let at = 1 + (rng.next_u64() as usize) % (d.len() - 1);
                    d[at] ^= 1 << (rng.next_u64() % 8);
                }
                parsed += usize::from(fuzz_payload::<AbrdfImage>(&d));
                tried += 1;
            }
        }
    }
    println!("{tried} mutated payloads, {parsed} parsed");
    assert!(parsed < tried);
}
