//! Ours against scikit-learn's `randomized_svd` on the same matrix: the Rust side of
//! `scripts/randomized_svd/run.sh` (see `scripts/randomized_svd/bench.py`).
//!
//! `cargo run --release -p codec-pca-global --example randomized_svd_anchor -- [VIEWS LIGHTS ROWS COLS] [K [OUT_DIR]]`
//! (default 81 81 64 64, K = 16, OUT_DIR = `target/randomized_svd`).
//!
//! Builds the unmasked benchmark input of `pca_global_masked` (examples/common: the smooth BTF
//! plus 12 decaying texture factors and noise σ = 0.002, f32), runs `codec_pca_global::fit`
//! with the codec's default oversampling and power iterations (best of 3), and writes `X.npy`
//! (`texels × views·lights·3`, f32, column `(v · lights + l) · 3 + ch`: the codec's matrix
//! before centering), our model (`mean.npy`, `basis.npy` k × cols, `weights.npy` texels × k)
//! and `rust.txt` (k, p, q, seconds of the best run, the other runs).

mod common;

use btf_codec::EncodeInput;
use btf_codec::conformance::bench::Args;
use codec_pca_global::PcaGlobalParams;
use codec_pca_global::fit::fit;
use std::path::Path;
use std::time::Instant;

/// Writes a row-major f32 matrix as `.npy`: `value(row, column)`.
fn write_npy(
    path: &Path,
    rows: usize,
    cols: usize,
    value: impl Fn(usize, usize) -> f32,
) -> Result<(), btf_core::IoError> {
    btf_core::write_npy_f32(path, &[rows, cols], |i| value(i / cols, i % cols))
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args = Args::from_env()?;
    let shape = args.shape;
    let k = args.number(0, 16usize)?;
    let out = std::path::PathBuf::from(args.option(1).unwrap_or("target/randomized_svd"));
    std::fs::create_dir_all(&out)?;
    let input = common::build(shape, None, 7);
    assert!(input.mask.is_none(), "the anchor matrix has no holes");
    let enc = EncodeInput::new(&input.values, &input.views, &input.lights)?;
    let p = PcaGlobalParams::default();
    let settings = p.fit_settings(k, 0);
    let mut runs = Vec::new();
    let mut model = None;
    for _ in 0..3 {
        let t = Instant::now();
        model = Some(fit(&enc, settings)?);
        runs.push(t.elapsed().as_secs_f64());
    }
    let model = model.expect("three runs").linear;
    let best = runs.iter().cloned().fold(f64::INFINITY, f64::min);
    println!(
        "ours: k {k}, p {}, q {}: best of 3 {best:.3} s (runs {runs:.3?})",
        p.oversampling, p.power_iterations
    );
    let (n, lights) = (shape.slice_texels(), shape.lights);
    let d = 3 * lights;
    let views: Vec<Vec<f32>> = (0..shape.views)
        .map(|v| input.values.view_f32(v).into_owned())
        .collect();
    write_npy(&out.join("X.npy"), n, shape.views * d, |t, j| {
        let (v, l, ch) = (j / d, (j % d) / 3, j % 3);
        views[v][3 * (l * n + t) + ch]
    })?;
    drop(views);
    let cols = shape.views * d;
    write_npy(&out.join("mean.npy"), 1, cols, |_, j| model.mean[j])?;
    write_npy(&out.join("basis.npy"), model.basis.nrows(), cols, |q, j| {
        model.basis[(q, j)]
    })?;
    write_npy(
        &out.join("weights.npy"),
        n,
        model.weights.ncols(),
        |t, q| model.weights[(t, q)],
    )?;
    std::fs::write(
        out.join("rust.txt"),
        format!(
            "{k} {} {} {best} {}\n",
            p.oversampling,
            p.power_iterations,
            runs.iter()
                .map(|r| r.to_string())
                .collect::<Vec<_>>()
                .join(" ")
        ),
    )?;
    println!("wrote {}", out.display());
    Ok(())
}
