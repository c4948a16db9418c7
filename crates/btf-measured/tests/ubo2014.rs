//! UBO2014 DFMF / FMF: hand-written files, the writers' round trips, and bad input.
// Index loops over (view, light, row, column, channel) mirror the DESIGN §3 layout.
#![allow(clippy::needless_range_loop)]

mod common;

use btf_core::{Btf, BtfShape, Direction};
use btf_measured::ubo2014::Body;
use btf_measured::{
    ColorModel, FactorOptions, LoadOptions, MeasuredBtf, MeasuredError, Model, OutputFormat,
    Region, Ubo2014, ViewRead, encode_dfmf, encode_fmf, load_path, write_as,
};
use common::{HandDfmf, assert_mentions, temp_dir};
use std::path::Path;

fn write(dir: &Path, name: &str, bytes: &[u8]) -> std::path::PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, bytes).unwrap();
    p
}

#[test]
fn hand_written_dfmf_reads_as_the_dense_tensor_it_encodes() {
    let hand = HandDfmf::small();
    let dir = temp_dir("hand");
    let path = write(&dir, "hand.btf", &hand.bytes());
    let loaded = load_path(&path, &LoadOptions::default()).unwrap();
    let s = loaded.btf.shape();
    assert_eq!((s.views, s.lights, s.rows, s.cols), (2, 3, 2, 4));
    let btf_core::Storage::F32(values) = loaded.btf.storage() else {
        panic!("f32 expected")
    };
    // Quarters: every product and sum is exact in f32, whatever the summation order.
    assert_eq!(values, &hand.dense());
    let d = loaded.lights.directions();
    assert_eq!(d[2].theta, f64::from(0.75f32));
    assert_eq!(d[2].phi, f64::from(4.0f32));
    let mut src = Ubo2014::open(&path).unwrap();
    assert_eq!(src.header().body, Body::Dfmf);
    assert_eq!(
        src.body()
            .blocks
            .iter()
            .map(|b| b.scalar_size)
            .collect::<Vec<_>>(),
        [2, 4, 8]
    );
    // A crop and a light subset read the same values as the full tensor.
    let region = Region {
        x: 1,
        y: 1,
        width: 3,
        height: 1,
        step: 2,
    };
    let mut out = vec![0.0; 3 * 2 * region.rows() * region.cols()];
    src.read_view(ViewRead::new(1, &[2, 0], &region), &mut out)
        .unwrap();
    let full = &loaded.btf;
    assert_eq!(&out[0..3], &full.get(1, 2, 1, 1));
    assert_eq!(&out[3..6], &full.get(1, 2, 1, 3));
    assert_eq!(&out[6..9], &full.get(1, 0, 1, 1));
}

#[test]
fn hand_written_log_luma_chroma_decodes_by_the_formula() {
    let mut hand = HandDfmf::small();
    hand.color_model = 11;
    // k = 1, U = 1, SV = the channel value: c0 = ln(0.25 + ε), c1 = 0.5, c2 = -0.25.
    let cols = (hand.width * hand.height) as usize;
    let rows = hand.views.len() * hand.lights.len();
    let c = [(0.25f32 + 1e-5).ln(), 0.5, -0.25];
    for (ch, chan) in hand.channels.iter_mut().enumerate() {
        *chan = (common::Scalar::F32, 1, vec![1.0; rows], vec![c[ch]; cols]);
    }
    let dir = temp_dir("yuv");
    let path = write(&dir, "yuv.btf", &hand.bytes());
    let loaded = load_path(&path, &LoadOptions::default()).unwrap();
    let y = c[0].exp() - 1e-5;
    let (u, v) = (c[1] * y + 1e-5, c[2] * y + 1e-5);
    let expect = [
        y + 1.13983 * v,
        y - 0.39465 * u - 0.5806 * v,
        y + 2.03211 * u,
    ];
    let got = loaded.btf.get(1, 2, 1, 3);
    for ch in 0..3 {
        assert!(
            (got[ch] - expect[ch].clamp(0.0, 1.0)).abs() < 1e-6,
            "{got:?} vs {expect:?}"
        );
    }
    // B = Y + 2.03 U = 0.25 + 0.254 > 0.5: inside [0, 1]; the clamp is exercised by 1.5.
    assert!(expect[2] > 0.5 && expect[2] < 1.0);
}

fn sample_btf(
    views: usize,
    lights: usize,
    rows: usize,
    cols: usize,
) -> (Btf, Vec<Direction>, Vec<Direction>) {
    let shape = BtfShape::new(views, lights, rows, cols).unwrap();
    let vd: Vec<Direction> = (0..views)
        .map(|i| Direction::from_degrees(10.0 * i as f64, 40.0 * i as f64))
        .collect();
    let ld: Vec<Direction> = (0..lights)
        .map(|i| Direction::from_degrees(12.0 * i as f64, 70.0 * i as f64))
        .collect();
    let mut values = Vec::with_capacity(shape.values());
    for dv in &vd {
        for dl in &ld {
            let cl = dl.theta.cos() as f32;
            for r in 0..rows {
                for c in 0..cols {
                    let a = 0.3 + 0.2 * ((r * 3 + c) as f32 * 0.7).sin();
                    let cv = 0.8 + 0.2 * dv.theta.cos() as f32;
                    values.extend([a * cl * cv, 0.5 * a * cl, 0.2 + 0.1 * cl * cv]);
                }
            }
        }
    }
    (Btf::from_f32(shape, values).unwrap(), vd, ld)
}

#[test]
fn dfmf_writer_and_reader_agree_bit_for_bit() {
    let (btf, vd, ld) = sample_btf(3, 4, 5, 6);
    let dir = temp_dir("writer");
    for model in [ColorModel::Rgb, ColorModel::LogLumaChroma] {
        let opts = FactorOptions {
            components: 12,
            color_model: model,
            ..Default::default()
        };
        let bytes = encode_dfmf(&btf, &vd, &ld, &opts).unwrap();
        let path = dir.join(format!("w{}.btf", model.code()));
        write_as(OutputFormat::Dfmf, &path, &btf, &vd, &ld, &opts).unwrap();
        assert_eq!(
            std::fs::read(&path).unwrap(),
            bytes,
            "file = encode_dfmf bytes (deterministic)"
        );
        assert!(!dir.join(format!("w{}.btf.tmp", model.code())).exists());
        // The factors the reader loads are the f16 values in the file, bit for bit.
        let model_in_memory = Model::from_bytes(&bytes, &path).unwrap();
        for (ch, (block, f)) in model_in_memory
            .body
            .blocks
            .iter()
            .zip(&model_in_memory.factors)
            .enumerate()
        {
            assert_eq!(block.scalar_size, 2);
            let at = block.u_offset as usize;
            for (i, x) in f.u.iter().enumerate() {
                let stored = u16::from_le_bytes([bytes[at + 2 * i], bytes[at + 2 * i + 1]]);
                assert_eq!(
                    half::f16::from_f32(*x).to_bits(),
                    stored,
                    "channel {ch} U {i}"
                );
            }
        }
        // Streaming from the file decodes what the in-memory model decodes, bit for bit.
        let loaded = load_path(&path, &LoadOptions::default()).unwrap();
        let s = btf.shape();
        let mut view = vec![0.0; 3 * s.lights * s.slice_texels()];
        let lights: Vec<usize> = (0..s.lights).collect();
        for v in 0..s.views {
            let region = Region::full(s.cols, s.rows);
            model_in_memory.decode_view(ViewRead::new(v, &lights, &region), &mut view);
            assert_eq!(&view[..], &loaded.btf.view_f32(v)[..]);
        }
        // Directions and size survive exactly (as f32).
        assert_eq!(
            loaded.views.directions()[2].theta,
            f64::from(vd[2].theta as f32)
        );
        // 12 = views · lights components: exact up to f16 rounding.
        let mut max = 0.0f32;
        for (a, b) in btf.view_f32(0).iter().zip(loaded.btf.view_f32(0).iter()) {
            max = max.max((a - b).abs());
        }
        println!("colour model {}: max |error| {max:.2e}", model.code());
        assert!(max < 3e-3, "colour model {}: max error {max}", model.code());
    }
}

#[test]
fn fmf_writer_round_trips() {
    let (btf, vd, ld) = sample_btf(2, 3, 4, 5);
    let opts = FactorOptions {
        components: 18,
        ..Default::default()
    };
    let bytes = encode_fmf(&btf, &vd, &ld, &opts).unwrap();
    assert_eq!(&bytes[..9], b"!FMF12FCE");
    let m = Model::from_bytes(&bytes, Path::new("mem.btf")).unwrap();
    assert_eq!(m.header.body, Body::Fmf1);
    assert_eq!(m.body.blocks[0].rows, 2 * 3 * 3);
    let mut out = vec![0.0; 3 * 3 * 20];
    m.decode_view(ViewRead::new(1, &[0, 1, 2], &Region::full(5, 4)), &mut out);
    let max = btf
        .view_f32(1)
        .iter()
        .zip(&out)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0f32, f32::max);
    assert!(max < 2e-3, "{max}");
}

fn err_of(bytes: &[u8], name: &str) -> String {
    let dir = temp_dir(&format!("bad-{name}"));
    let path = write(&dir, &format!("{name}.btf"), bytes);
    let e = match load_path(&path, &LoadOptions::default()) {
        Ok(_) => panic!("{name}: accepted"),
        Err(e) => e,
    };
    let msg = e.to_string();
    println!("{name}: {msg}");
    assert!(
        msg.contains(&format!("{name}.btf")),
        "{name}: message lacks the file: {msg}"
    );
    msg
}

/// [`err_of`] the small hand-made DFMF file after `edit`.
fn hand_err(name: &str, edit: impl FnOnce(&mut HandDfmf)) -> String {
    let mut hand = HandDfmf::small();
    edit(&mut hand);
    err_of(&hand.bytes(), name)
}

#[test]
fn truncated_files_are_errors_naming_file_offset_and_field() {
    let full = HandDfmf::small().bytes();
    assert!(err_of(&[], "cut").contains("magic at byte 0"));
    for cut in [1, 5, 9, 100, 280, 300, full.len() / 2, full.len() - 1] {
        let msg = err_of(&full[..cut], "cut");
        assert!(
            msg.contains("truncated at byte") && msg.contains("while reading"),
            "cut {cut}: {msg}"
        );
    }
    let msg = err_of(&full[..full.len() - 1], "truncated");
    assert!(
        msg.contains("channel 2 S·Vᵀ") && msg.contains("left)"),
        "{msg}"
    );
}

#[test]
fn a_wrong_signature_is_an_error_naming_the_expected_ones() {
    let mut b = HandDfmf::small().bytes();
    b[3] = b'X';
    let msg = err_of(&b, "signature");
    assert_mentions(&msg, &["DFMF08FC, FMF12FCE or FMF06FC", "at byte 1"]);
}

#[test]
fn rows_other_than_views_times_lights_are_an_error() {
    let msg = hand_err("rows", |h| h.rows_override = Some(7));
    assert_mentions(
        &msg,
        &["channel 0 rows", "= 7", "6 (views · lights = 2 · 3)"],
    );
}

#[test]
fn a_header_size_mismatch_is_an_error() {
    let msg = hand_err("header", |h| h.header_size = 268);
    assert_mentions(&msg, &["header size at byte 9 = 268", "expected 264"]);
}

#[test]
fn nan_factors_are_an_error_naming_the_entry() {
    // channel 1 (f32) U entry (2, 1)
    let msg = hand_err("nan", |h| h.channels[1].2[5] = f32::NAN);
    assert_mentions(&msg, &["channel 1 U entry (2, 1)", "NaN"]);
}

#[test]
fn trailing_bytes_and_bad_colour_models_are_errors() {
    let mut b = HandDfmf::small().bytes();
    b.push(0);
    let msg = err_of(&b, "trailing");
    assert_mentions(&msg, &["1 more bytes"]);
    let msg = hand_err("model", |h| h.color_model = 5);
    assert_mentions(&msg, &["colour model", "0 (RGB) or 11"]);
}

#[test]
fn too_large_plans_are_refused_before_reading() {
    let dir = temp_dir("large");
    let path = write(&dir, "big.btf", &HandDfmf::small().bytes());
    let opts = LoadOptions {
        memory_limit: 100,
        ..Default::default()
    };
    match load_path(&path, &opts) {
        Err(MeasuredError::TooLarge { needed, limit }) => {
            // tensor 2·3·2·4·12 = 576 B + factors 4·2·(6 + 8)·3 = 336 B
            assert_eq!((needed, limit), (576 + 336, 100));
        }
        other => panic!("{other:?}"),
    }
    let src = btf_measured::open(&path).unwrap();
    assert_eq!(
        btf_measured::estimate_bytes(src.info(), &opts).unwrap(),
        912
    );
}

#[test]
fn converter_options_and_formats_are_checked() {
    assert!(FactorOptions::new(8, 11).is_ok());
    let e = FactorOptions::new(8, 3).err().unwrap().to_string();
    assert!(
        e.contains("colour model: 3") && e.contains("0 (RGB) or 11"),
        "{e}"
    );
    assert!(FactorOptions::new(0, 0).is_err());
    assert_eq!(
        "utia-exr".parse::<OutputFormat>().unwrap(),
        OutputFormat::UtiaExr
    );
    let e = "png".parse::<OutputFormat>().err().unwrap().to_string();
    assert!(e.contains("dfmf, fmf, utia-exr"), "{e}");
    // DFMF of 2 × 3 views·lights × 20 texels: plane + copy 8·6·20 B, Gram 8·6² B.
    let s = BtfShape::new(2, 3, 4, 5).unwrap();
    assert_eq!(OutputFormat::Dfmf.memory_bytes(s), 8 * 6 * 20 + 8 * 36);
    assert_eq!(OutputFormat::Fmf.memory_bytes(s), 8 * 18 * 20 + 8 * 18 * 18);
    let (btf, vd, ld) = sample_btf(2, 3, 4, 5);
    let dir = temp_dir("write-as");
    let opts = FactorOptions::new(4, 0).unwrap();
    btf_measured::write_as(OutputFormat::Fmf, dir.join("a.btf"), &btf, &vd, &ld, &opts).unwrap();
    assert_eq!(
        btf_measured::detect(dir.join("a.btf")).unwrap(),
        btf_measured::Format::Ubo2014Fmf
    );
}

#[test]
fn version_4_headers_with_rotations_read_like_version_1() {
    let plain = HandDfmf::small();
    let mut hand = HandDfmf::small();
    hand.version = 4;
    hand.header_size = 0; // computed
    hand.rotations = Some(vec![[1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]; 2]);
    let bytes = hand.bytes();
    assert_eq!(&bytes[..10], b"!DFMF08FCR");
    let m = Model::from_bytes(&bytes, Path::new("v4.btf")).unwrap();
    let h = &m.header;
    assert!(h.has_rotations && h.rotations.len() == 2 && h.rotations[1][4] == 1.0);
    assert_eq!(
        (h.version, h.cosine_flag, &h.xml[..]),
        (4, 1, &b"<btf/>"[..])
    );
    assert_eq!(h.channels.as_ref().unwrap()[2], b"V");
    let p = Model::from_bytes(&plain.bytes(), Path::new("v1.btf")).unwrap();
    let (mut a, mut b) = (vec![0.0; 3 * 3 * 8], vec![0.0; 3 * 3 * 8]);
    let region = Region::full(4, 2);
    m.decode_view(ViewRead::new(1, &[0, 1, 2], &region), &mut a);
    p.decode_view(ViewRead::new(1, &[0, 1, 2], &region), &mut b);
    assert_eq!(a, b);
}

#[test]
fn hand_written_fmf_with_dynamic_range_reduction_and_height_map() {
    // FMF1, FMF header version 2: DRR flag 1, a 3 × 2 height map, then k0 = 3, f32, k1 = 2
    // (k = 2), rows = views · lights · 3, columns = width · height.
    let hand = HandDfmf::small();
    let mut b = hand.common(b"!FMF12FCE");
    b.push(2);
    common::u32le(&mut b, 1);
    common::u32le(&mut b, 3);
    common::u32le(&mut b, 2);
    for hgt in [0u16, 100, 200, 300, 400, 65535] {
        b.extend_from_slice(&hgt.to_le_bytes());
    }
    common::u32le(&mut b, 3);
    b.push(4);
    common::u32le(&mut b, 2);
    let (rows, cols) = (2 * 3 * 3, 8);
    common::u32le(&mut b, rows as u32);
    common::u32le(&mut b, cols as u32);
    let k = 2;
    let u: Vec<f32> = (0..rows * k).map(|i| (i % 5) as f32 * 0.25).collect();
    let sv: Vec<f32> = (0..cols * k).map(|i| (i % 3) as f32 * 0.5).collect();
    for x in [2.0f32, 1.0].iter().chain(&u).chain(&sv) {
        common::f32le(&mut b, *x);
    }
    let dir = temp_dir("fmf");
    let path = write(&dir, "hand.btf", &b);
    let mut src = Ubo2014::open(&path).unwrap();
    let body = src.body().clone();
    assert!(body.dynamic_range_reduction);
    assert_eq!(
        body.height_map,
        Some((3, 2, vec![0, 100, 200, 300, 400, 65535]))
    );
    let plan = btf_measured::plan(src.info(), &LoadOptions::default()).unwrap();
    let loaded = btf_measured::load(&mut src, &plan).unwrap();
    // value (v 1, l 2, row 1, col 3, channel ch): row (1 · 3 + 2) · 3 + ch, column 1 · 4 + 3.
    let got = loaded.btf.get(1, 2, 1, 3);
    for ch in 0..3 {
        let row = (3 + 2) * 3 + ch;
        let x: f32 = (0..k).map(|j| u[row * k + j] * sv[7 * k + j]).sum();
        assert_eq!(got[ch], x.exp() - 1e-5, "channel {ch}");
    }
}
