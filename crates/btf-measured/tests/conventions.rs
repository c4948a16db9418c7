//! The conventions of the crate docs: which image line is row 0, channel order, sRGB
//! decoding, each format's direction frame, UBO2014's column order.
// Index loops over (view, light, row, column, channel) mirror the DESIGN §3 layout.
#![allow(clippy::needless_range_loop)]

mod common;

use btf_core::{Direction, srgb_decode};
use btf_measured::{LoadOptions, load_path};
use common::{HandDfmf, Scalar, temp_dir};

/// A 2 × 3 UTIA PNG: the file's first line is red, its last line blue, middle line grey 128.
fn utia_one(dir: &std::path::Path) {
    let sub = dir.join("tv045_pv090");
    std::fs::create_dir_all(&sub).unwrap();
    let lines = [[255u8, 0, 0], [128, 128, 128], [0, 0, 255]];
    let px: Vec<[u8; 3]> = lines.iter().flat_map(|&p| [p, p]).collect();
    btf_core::write_png_rgb8(sub.join("tl030_pl180_tv045_pv090.png"), 2, 3, &px).unwrap();
}

#[test]
fn image_files_top_line_is_the_last_row_rgb_order_and_srgb_decoded() {
    let dir = temp_dir("conv-png");
    utia_one(&dir);
    let b = load_path(&dir, &LoadOptions::default()).unwrap();
    // Row 0 (y ≈ 0) is the file's last line; the file's first line is the last row.
    assert_eq!(b.btf.get(0, 0, 0, 0), [0.0, 0.0, 1.0]);
    assert_eq!(b.btf.get(0, 0, 2, 1), [1.0, 0.0, 0.0], "RGB, not BGR");
    let g = srgb_decode(128.0 / 255.0);
    assert!((g - 0.215_861).abs() < 1e-5);
    assert_eq!(
        b.btf.get(0, 0, 1, 0),
        [g, g, g],
        "8-bit sRGB decoded to linear"
    );
}

#[test]
fn image_names_give_theta_and_phi_in_the_project_frame() {
    let dir = temp_dir("conv-dir");
    utia_one(&dir);
    let b = load_path(&dir, &LoadOptions::default()).unwrap();
    // tv045 pv090: 45° from +z towards +y (φ from +x towards +y).
    let v = b.views.directions()[0].to_vec();
    let s = 0.5f64.sqrt();
    assert!(
        v[0].abs() < 1e-12 && (v[1] - s).abs() < 1e-12 && (v[2] - s).abs() < 1e-12,
        "{v:?}"
    );
    // tl030 pl180: towards −x.
    let l = b.lights.directions()[0].to_vec();
    assert!((l[0] + 0.5).abs() < 1e-12 && l[1].abs() < 1e-12, "{l:?}");
}

#[test]
fn ubo2014_column_blocks_are_rows_from_y_0_and_angles_are_radians() {
    // SV nonzero only for file column 1 · width + 2: the project's (row 1, col 2), i.e. Bonn's
    // pixel (x 2, y H − 1 − 1) counted from the top.
    let mut hand = HandDfmf::small();
    let (w, h) = (hand.width as usize, hand.height as usize);
    let rows = hand.views.len() * hand.lights.len();
    for ch in hand.channels.iter_mut() {
        let mut sv = vec![0.0; w * h];
        sv[w + 2] = 0.5;
        *ch = (Scalar::F32, 1, vec![1.0; rows], sv);
    }
    let dir = temp_dir("conv-btf");
    let path = dir.join("col.btf");
    std::fs::write(&path, hand.bytes()).unwrap();
    let b = load_path(&path, &LoadOptions::default()).unwrap();
    for r in 0..h {
        for c in 0..w {
            let want = if (r, c) == (1, 2) { 0.5 } else { 0.0 };
            assert_eq!(b.btf.get(1, 2, r, c), [want; 3], "({r}, {c})");
        }
    }
    // View 1 is stored as θ 0.5 rad, φ 1.0 rad and kept as is.
    assert_eq!(
        b.views.directions()[1],
        Direction {
            theta: 0.5,
            phi: 1.0
        }
    );
}
