//! UBO2003 (ZIP and folder) and UTIA (PNG and EXR) image sets made by test code, read back;
//! missing and duplicated directions; direction selection.
// Index loops over (view, light, row, column, channel) mirror the DESIGN §3 layout.
#![allow(clippy::needless_range_loop)]

mod common;

use btf_core::{Sampling, srgb_encode};
use btf_measured::{
    Format, ImageSet, LoadOptions, MeasuredBtf, Region, Selection, ViewRead, load, load_path, plan,
};
use common::{assert_mentions, temp_dir};
use std::io::Write;
use std::path::Path;

const VIEWS: [(u32, u32); 3] = [(0, 0), (15, 0), (15, 60)];
const LIGHTS: [(u32, u32); 3] = [(0, 0), (30, 0), (30, 90)];
const W: u32 = 8;
const H: u32 = 8;

/// The sRGB level of the uniform image of (view v, light l).
fn level(v: usize, l: usize) -> [u8; 3] {
    [
        40 + 20 * v as u8 + 7 * l as u8,
        100 + 10 * l as u8,
        200 - 15 * v as u8,
    ]
}

fn jpeg(rgb: [u8; 3]) -> Vec<u8> {
    let pixels: Vec<u8> = (0..W * H).flat_map(|_| rgb).collect();
    let mut out = Vec::new();
    image::codecs::jpeg::JpegEncoder::new_with_quality(&mut out, 100)
        .encode(&pixels, W, H, image::ExtendedColorType::Rgb8)
        .unwrap();
    out
}

fn ubo_name(v: (u32, u32), l: (u32, u32)) -> String {
    format!("tl{:03} pl{:03} tv{:03} pv{:03}.jpg", l.0, l.1, v.0, v.1)
}

/// (name, JPEG) of every image; `skip` drops one, `extra` adds one.
fn ubo_images() -> Vec<(String, Vec<u8>)> {
    let mut out = Vec::new();
    for (v, &vd) in VIEWS.iter().enumerate() {
        for (l, &ld) in LIGHTS.iter().enumerate() {
            out.push((ubo_name(vd, ld), jpeg(level(v, l))));
        }
    }
    out
}

fn make_zip(path: &Path, images: &[(String, Vec<u8>)]) {
    let f = std::fs::File::create(path).unwrap();
    let mut z = zip::ZipWriter::new(f);
    let opts = zip::write::SimpleFileOptions::default()
        .compression_method(zip::CompressionMethod::Deflated);
    z.add_directory("ubo/", opts).unwrap();
    z.start_file("ubo/readme.txt", opts).unwrap();
    z.write_all(b"not an image").unwrap();
    for (name, bytes) in images {
        z.start_file(format!("ubo/{name}"), opts).unwrap();
        z.write_all(bytes).unwrap();
    }
    z.finish().unwrap();
}

/// Checks every value of a loaded UBO2003 set against its level, in the sRGB domain (JPEG at
/// quality 100 of a uniform image: within 8-bit rounding of the colour conversion).
fn check_levels(btf: &btf_core::Btf, tolerance_levels: f32) {
    let s = btf.shape();
    let mut worst = 0.0f32;
    for v in 0..s.views {
        for l in 0..s.lights {
            for r in 0..s.rows {
                for c in 0..s.cols {
                    let got = btf.get(v, l, r, c);
                    for ch in 0..3 {
                        let lv = srgb_encode(got[ch]) * 255.0;
                        worst = worst.max((lv - f32::from(level(v, l)[ch])).abs());
                    }
                }
            }
        }
    }
    println!("worst difference {worst:.3} levels");
    assert!(worst <= tolerance_levels, "{worst} levels");
}

#[test]
fn ubo2003_zip_reads_back_within_8_bit_rounding() {
    let dir = temp_dir("zip");
    let path = dir.join("set.zip");
    make_zip(&path, &ubo_images());
    assert_eq!(btf_measured::detect(&path).unwrap(), Format::Ubo2003Zip);
    let loaded = load_path(&path, &LoadOptions::default()).unwrap();
    let s = loaded.btf.shape();
    assert_eq!((s.views, s.lights, s.rows, s.cols), (3, 3, 8, 8));
    check_levels(&loaded.btf, 1.5);
    let v = loaded.views.directions();
    assert!(
        (v[2].theta.to_degrees() - 15.0).abs() < 1e-12
            && (v[2].phi.to_degrees() - 60.0).abs() < 1e-12
    );
}

#[test]
fn ubo2003_folder_reads_back_within_8_bit_rounding() {
    let dir = temp_dir("folder");
    for (name, bytes) in ubo_images() {
        std::fs::write(dir.join(name), bytes).unwrap();
    }
    assert_eq!(btf_measured::detect(&dir).unwrap(), Format::Ubo2003Folder);
    let loaded = load_path(&dir, &LoadOptions::default()).unwrap();
    check_levels(&loaded.btf, 1.5);
}

#[test]
fn a_zip_with_a_missing_direction_is_an_error_naming_it() {
    let dir = temp_dir("missing");
    let path = dir.join("missing.zip");
    let mut images = ubo_images();
    images.remove(4); // view (15, 0), light (30, 0)
    make_zip(&path, &images);
    let msg = ImageSet::open_ubo2003_zip(&path).err().unwrap().to_string();
    assert_mentions(&msg, &["missing.zip", "tl030 pl000 tv015 pv000.jpg"]);
    assert_mentions(&msg, &["3 views × 3 lights"]);
}

#[test]
fn a_zip_with_a_duplicated_direction_is_an_error_naming_both() {
    let dir = temp_dir("dup");
    let path = dir.join("dup.zip");
    let mut images = ubo_images();
    let again = images[1].clone();
    images.push((format!("copy/{}", again.0), again.1));
    make_zip(&path, &images);
    let msg = ImageSet::open_ubo2003_zip(&path).err().unwrap().to_string();
    let (copy, first) = (
        "ubo/copy/tl030 pl000 tv000 pv000.jpg",
        "ubo/tl030 pl000 tv000 pv000.jpg",
    );
    assert_mentions(
        &msg,
        &["dup.zip", "duplicates the direction of", copy, first],
    );
}

#[test]
fn a_corrupt_zip_and_a_bad_jpeg_are_errors_naming_the_entry() {
    let dir = temp_dir("corrupt");
    let path = dir.join("corrupt.zip");
    std::fs::write(&path, b"PK\x03\x04 this is not a zip").unwrap();
    let msg = ImageSet::open_ubo2003_zip(&path).err().unwrap().to_string();
    assert_mentions(&msg, &["corrupt.zip", "ZIP"]);
    let mut images = ubo_images();
    images[3].1.truncate(20);
    let path = dir.join("badjpeg.zip");
    make_zip(&path, &images);
    let mut set = ImageSet::open_ubo2003_zip(&path).unwrap();
    let mut out = vec![0.0; 3 * 3 * 64];
    let msg = set
        .read_view(ViewRead::new(1, &[0, 1, 2], &Region::full(8, 8)), &mut out)
        .err()
        .unwrap()
        .to_string();
    assert_mentions(&msg, &["tl000 pl000 tv015 pv000.jpg", "JPEG"]);
}

/// UTIA folder of PNGs: line `y` of image (v, l) has levels depending on (v, l, y, x).
fn utia_png_level(v: usize, l: usize, line: usize, x: usize) -> [u8; 3] {
    [
        (10 * v + 3 * l + 20 * line) as u8,
        (5 * x + 7 * l) as u8,
        (250 - 30 * v - line) as u8,
    ]
}

fn make_utia_png(dir: &Path) {
    for (v, &(tv, pv)) in VIEWS.iter().enumerate() {
        let sub = dir.join(format!("tv{tv:03}_pv{pv:03}"));
        std::fs::create_dir_all(&sub).unwrap();
        for (l, &(tl, pl)) in LIGHTS.iter().enumerate() {
            let px: Vec<[u8; 3]> = (0..H as usize)
                .flat_map(|y| (0..W as usize).map(move |x| utia_png_level(v, l, y, x)))
                .collect();
            let name = format!("tl{tl:03}_pl{pl:03}_tv{tv:03}_pv{pv:03}.png");
            btf_core::write_png_rgb8(sub.join(name), W as usize, H as usize, &px).unwrap();
        }
    }
}

#[test]
fn utia_png_folder_reads_back_within_8_bit_rounding() {
    let dir = temp_dir("utia-png");
    make_utia_png(&dir);
    assert_eq!(btf_measured::detect(&dir).unwrap(), Format::Utia);
    let loaded = load_path(&dir, &LoadOptions::default()).unwrap();
    let b = &loaded.btf;
    let mut worst = 0.0f32;
    for v in 0..3 {
        for l in 0..3 {
            for r in 0..H as usize {
                for c in 0..W as usize {
                    let want = utia_png_level(v, l, H as usize - 1 - r, c);
                    let got = b.get(v, l, r, c);
                    for ch in 0..3 {
                        worst =
                            worst.max((srgb_encode(got[ch]) * 255.0 - f32::from(want[ch])).abs());
                    }
                }
            }
        }
    }
    assert!(
        worst < 0.01,
        "{worst} levels (8-bit PNG: exact up to f32 rounding)"
    );
}

#[test]
fn utia_exr_writer_and_reader_round_trip_exactly() {
    let dir = temp_dir("utia-exr");
    let png = dir.join("png");
    std::fs::create_dir_all(&png).unwrap();
    make_utia_png(&png);
    let loaded = load_path(&png, &LoadOptions::default()).unwrap();
    let out = dir.join("exr");
    btf_measured::write_utia_exr(
        &out,
        &loaded.btf,
        &loaded.views.directions(),
        &loaded.lights.directions(),
    )
    .unwrap();
    assert!(
        out.join("tv015_pv060/tl030_pl090_tv015_pv060.exr")
            .is_file()
    );
    assert!(!dir.join("exr.tmp").exists());
    let back = load_path(&out, &LoadOptions::default()).unwrap();
    assert_eq!(back.btf, loaded.btf);
    assert_eq!(back.views, loaded.views);
    // Writing onto an existing folder is refused.
    let e = btf_measured::write_utia_exr(
        &out,
        &loaded.btf,
        &loaded.views.directions(),
        &loaded.lights.directions(),
    );
    assert!(e.err().unwrap().to_string().contains("does not exist yet"));
}

#[test]
fn a_utia_file_in_the_wrong_view_folder_is_an_error() {
    let dir = temp_dir("utia-wrong");
    make_utia_png(&dir);
    let from = dir.join("tv000_pv000/tl000_pl000_tv000_pv000.png");
    std::fs::rename(&from, dir.join("tv015_pv000/tl000_pl000_tv000_pv000.png")).unwrap();
    let msg = ImageSet::open_utia(&dir).err().unwrap().to_string();
    assert_mentions(
        &msg,
        &[
            "tv015_pv000/tl000_pl000_tv000_pv000.png",
            "the folder's view θ 15°, φ 0°",
        ],
    );
}

#[test]
fn crops_subsampling_and_nearest_directions() {
    let dir = temp_dir("plan");
    make_utia_png(&dir);
    let mut src = btf_measured::open(&dir).unwrap();
    let opts = LoadOptions {
        region: Some(Region {
            x: 1,
            y: 2,
            width: 5,
            height: 4,
            step: 2,
        }),
        // nearest file views of (14°, 5°) and (16°, 55°): views 1 and 2; lights all
        views: Selection::Nearest("list:14,5;16,55".parse::<Sampling>().unwrap()),
        lights: Selection::Indices(vec![2, 0]),
        ..Default::default()
    };
    let p = plan(src.info(), &opts).unwrap();
    assert_eq!(p.views, [1, 2]);
    assert!(
        p.max_match_deg > 1.0 && p.max_match_deg < 6.0,
        "{}",
        p.max_match_deg
    );
    let loaded = load(src.as_mut(), &p).unwrap();
    let s = loaded.btf.shape();
    assert_eq!((s.views, s.lights, s.rows, s.cols), (2, 2, 2, 3));
    let full = load_path(&dir, &LoadOptions::default()).unwrap().btf;
    // output (view 1, light 0, row 1, col 2) = file view 2, light 0, row 2 + 2, col 1 + 4
    assert_eq!(loaded.btf.get(1, 0, 1, 2), full.get(2, 2, 4, 5));
    assert_eq!(loaded.btf.get(0, 1, 0, 0), full.get(1, 0, 2, 1));
    // ubo81 on three file views picks the nearest of each of its 81 directions.
    let p = plan(
        src.info(),
        &LoadOptions {
            views: Selection::Nearest(Sampling::Ubo81),
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(p.views.len(), 81);
    assert_eq!(p.views[0], 0);
    // A crop outside the image is refused, naming the bounds.
    let bad = LoadOptions {
        region: Some(Region {
            x: 4,
            y: 0,
            width: 5,
            height: 1,
            step: 1,
        }),
        ..Default::default()
    };
    let msg = plan(src.info(), &bad).err().unwrap().to_string();
    assert_mentions(&msg, &["x + width <= 8"]);
}

#[test]
fn utia_half_float_exr_reads_exactly() {
    let dir = temp_dir("utia-half");
    let sub = dir.join("tv000_pv000");
    std::fs::create_dir_all(&sub).unwrap();
    let value = |x: usize, y: usize| half::f16::from_f32(0.125 * x as f32 + 2.0 * y as f32 + 0.01);
    exr::prelude::write_rgb_file(sub.join("tl010_pl020_tv000_pv000.exr"), 3, 2, |x, y| {
        (value(x, y), value(x, y), half::f16::from_f32(7.5))
    })
    .unwrap();
    let b = load_path(&dir, &LoadOptions::default()).unwrap().btf;
    // Row 0 is the file's last line (y = 1); linear values as stored (no sRGB decoding).
    assert_eq!(
        b.get(0, 0, 0, 2),
        [value(2, 1).to_f32(), value(2, 1).to_f32(), 7.5]
    );
    assert_eq!(b.get(0, 0, 1, 0)[0], value(0, 0).to_f32());
}
