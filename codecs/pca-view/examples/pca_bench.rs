//! PCA of one view matrix, timed against numpy/LAPACK by `scripts/pca_bench/bench.py`.
//!
//! `cargo run --release -p codec-pca-view --example pca_bench -- [OUT_DIR [texels lights k]]`
//! (default `target/pca_bench`, 65536 texels, 81 lights → 243 columns, k = 8).
//!
//! Builds X (`texels × lights·3`, f32): the one view of a 1-view smooth fixture (rows × cols =
//! texels, lights from `fixtures::directions`) plus Gaussian noise σ = 0.01; writes it as `X.npy`; times, best of 3, the same
//! computation as the script: mean removal + Gram `XcᵀXc` + symmetric eigen (top k) + the
//! projection `Xc V_k`; writes the eigenvalues (decreasing, one per line) to `eig_rust.txt`.

use btf_codec::{EncodeInput, fixtures};
use btf_core::BtfShape;
use btf_core::rng::SplitMix64;
use codec_pca_view::linalg::{center_rows, gram, project, row_mean, to_f32, top_eigen, view_rows};
use faer::Par;
use std::time::Instant;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let out = std::path::PathBuf::from(args.first().map_or("target/pca_bench", |s| s.as_str()));
    let num = |i: usize, d: usize| args.get(i).map_or(Ok(d), |s| s.parse::<usize>());
    let (texels, lights, k) = (num(1, 65536)?, num(2, 81)?, num(3, 8)?);
    let side = (texels as f64).sqrt() as usize;
    let (rows, cols) = if side * side == texels {
        (side, side)
    } else {
        (1, texels)
    };
    std::fs::create_dir_all(&out)?;

    let f = fixtures::smooth(BtfShape::new(1, lights, rows, cols)?);
    let input = EncodeInput::new(&f.values, &f.views, &f.lights)?;
    let d = 3 * lights;
    let mut x = view_rows(&input.view_f32(0, None), lights, texels);
    let mut rng = SplitMix64::new(2024);
    for v in &mut x {
        *v += 0.01 * rng.normal() as f32;
    }
    btf_core::write_npy_f32(out.join("X.npy"), &[texels, d], |i| x[i])?;

    let par = Par::rayon(0);
    let mut best = f64::INFINITY;
    let mut result = None;
    for _ in 0..3 {
        let mut xc = x.clone();
        let t = Instant::now();
        let mean = row_mean(&xc, d, |_| true);
        center_rows(&mut xc, &mean, |_| true);
        let t_center = t.elapsed().as_secs_f64();
        let g = gram(&xc, d, par);
        let t_gram = t.elapsed().as_secs_f64();
        let (values, basis) = top_eigen(&g, d)?;
        let t_eigen = t.elapsed().as_secs_f64();
        let b = to_f32(basis.as_ref().subrows(0, k));
        let w = project(&xc, d, b.as_ref(), par);
        let s = t.elapsed().as_secs_f64();
        eprintln!(
            "  rust run: mean+center {t_center:.4} s, Gram {:.4} s, eigen {:.4} s, projection {:.4} s",
            t_gram - t_center,
            t_eigen - t_gram,
            s - t_eigen
        );
        best = best.min(s);
        result = Some((values, w));
    }
    let (values, w) = result.expect("three runs");
    let mut txt = String::new();
    for v in &values {
        txt.push_str(&format!("{v:.17e}\n"));
    }
    std::fs::write(out.join("eig_rust.txt"), txt)?;
    println!(
        "rust  faer  f32 Gram (f64 sum) + f64 eigen + f32 projection  {texels} x {d}, k {k}: {best:.4} s (best of 3, {} threads)",
        rayon::current_num_threads()
    );
    println!(
        "rust  leading eigenvalues: {:.6e} {:.6e} {:.6e}; weights {} x {}",
        values[0],
        values[1],
        values[2],
        w.nrows(),
        w.ncols()
    );
    Ok(())
}
