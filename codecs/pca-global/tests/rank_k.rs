//! Must-show: the rank-k fixture is reproduced within 1e-5 with k components (f32); the
//! randomized error against the exact truncated SVD; seeds; masks.

use btf_codec::{Codec, EncodeInput, compare, fixtures};
use btf_core::rng::SplitMix64;
use btf_core::{Btf, BtfShape};
use codec_pca_global::{PcaGlobal, PcaGlobalParams};
use codec_pca_view::{MaskMode, Precision};
use faer::Mat;

fn params(k: usize, p: usize, q: usize) -> PcaGlobalParams {
    PcaGlobalParams {
        components: k,
        oversampling: p,
        power_iterations: q,
        precision: Precision::F32,
        mask: MaskMode::Weighted,
        em_iterations: 2,
    }
}

#[test]
fn rank_k_fixture_is_reproduced_with_k_components() {
    let shape = BtfShape::new(4, 5, 8, 8).unwrap();
    for k in [1, 4, 9] {
        let f = fixtures::rank_k(shape, k, 77);
        for (p, q) in [(8, 2), (0, 0)] {
            let e = f
                .error_of(&PcaGlobal::new(params(k, p, q)).unwrap())
                .unwrap();
            println!("rank {k}, p {p}, q {q}: max_abs {:.3e}", e.max_abs);
            assert!(e.max_abs < 1e-5, "rank {k} p {p} q {q}: {}", e.max_abs);
        }
    }
}

/// Smooth fixture plus Gaussian noise: a full-rank matrix with a decaying spectrum.
fn noisy(shape: BtfShape, sigma: f32) -> btf_codec::fixtures::Fixture {
    let mut f = fixtures::smooth(shape);
    let mut rng = SplitMix64::new(3);
    for v in 0..shape.views {
        for l in 0..shape.lights {
            for r in 0..shape.rows {
                for c in 0..shape.cols {
                    let x = f.values.get(v, l, r, c);
                    f.values
                        .set(v, l, r, c, x.map(|x| x + sigma * rng.normal() as f32));
                }
            }
        }
    }
    f
}

/// The exact rank-k truncation error ‖X − X_k‖_F of the centered ABRDF matrix (faer SVD).
fn exact_truncation_error(values: &Btf, k: usize) -> f64 {
    let s = values.shape();
    let (n, cols) = (s.slice_texels(), s.views * s.lights * 3);
    let mut x = Mat::<f64>::from_fn(n, cols, |t, j| {
        let (v, l, ch) = (j / (3 * s.lights), (j / 3) % s.lights, j % 3);
        f64::from(values.get(v, l, t / s.cols, t % s.cols)[ch])
    });
    for j in 0..cols {
        let m = (0..n).map(|t| x[(t, j)]).sum::<f64>() / n as f64;
        for t in 0..n {
            x[(t, j)] -= m;
        }
    }
    let sv = x.thin_svd().unwrap();
    let s = sv.S().column_vector();
    (k..s.nrows()).map(|i| s[i] * s[i]).sum::<f64>().sqrt()
}

#[test]
fn randomized_error_is_close_to_the_exact_svd() {
    let shape = BtfShape::new(4, 6, 10, 10).unwrap(); // 100 × 72
    let f = noisy(shape, 0.02);
    let input = EncodeInput::new(&f.values, &f.views, &f.lights).unwrap();
    let k = 6;
    let exact = exact_truncation_error(&f.values, k);
    for (p, q, bound) in [(8, 2, 1.01), (8, 0, 1.5), (0, 0, 3.0)] {
        let c = PcaGlobal::new(params(k, p, q)).unwrap();
        let d = PcaGlobal::decode(&c.encode(&input).unwrap()).unwrap();
        let e = compare(&f.values, &d, None);
        let fro = e.rmse * (e.count as f64).sqrt();
        let ratio = fro / exact;
        println!(
            "k {k}, p {p}, q {q}: randomized ‖X − X̂‖ {fro:.5e}, exact {exact:.5e}, ratio {ratio:.5}"
        );
        assert!(ratio >= 1.0 - 1e-4, "better than the optimum: {ratio}");
        assert!(ratio < bound, "p {p} q {q}: ratio {ratio} ≥ {bound}");
    }
}

#[test]
fn seeds_change_the_stream_but_not_an_exact_fit() {
    let shape = BtfShape::new(3, 4, 6, 6).unwrap();
    let f = fixtures::rank_k(shape, 3, 8);
    let input = EncodeInput::new(&f.values, &f.views, &f.lights).unwrap();
    let c = PcaGlobal::new(params(3, 4, 1)).unwrap();
    let a = c.encode(&input.with_seed(1)).unwrap();
    let b = c.encode(&input.with_seed(2)).unwrap();
    assert_eq!(a, c.encode(&input.with_seed(1)).unwrap());
    let (da, db) = (
        PcaGlobal::decode(&a).unwrap(),
        PcaGlobal::decode(&b).unwrap(),
    );
    assert!(compare(&da, &db, None).max_abs < 1e-5);
}

#[test]
fn weighted_mask_fits_defined_views_by_least_squares() {
    let shape = BtfShape::new(4, 4, 6, 6).unwrap();
    let mut f = fixtures::rank_k(shape, 2, 21);
    // Texels (r, 1) undefined in views 1 and 2, with garbage there.
    f.mask_out(|v, _, c| c == 1 && (v == 1 || v == 2), 500.0);
    let (input, mask) = (f.input().unwrap(), f.mask.as_ref());
    let mut errors = Vec::new();
    for em in [0, 1, 2, 8] {
        let c = PcaGlobal::new(PcaGlobalParams {
            em_iterations: em,
            ..params(2, 8, 2)
        })
        .unwrap();
        let d = PcaGlobal::decode(&c.encode(&input).unwrap()).unwrap();
        let e = compare(&f.values, &d, mask);
        println!(
            "weighted, 12 of 144 texel-views undefined, {em} EM rounds: max_abs {:.3e}",
            e.max_abs
        );
        errors.push(e.max_abs);
    }
    assert!(errors.windows(2).all(|w| w[1] <= w[0] * 1.01), "{errors:?}");
    assert!(errors[3] < 1e-3, "{errors:?}");
    let fill = PcaGlobal::new(PcaGlobalParams {
        mask: MaskMode::Fill,
        ..params(2, 8, 2)
    })
    .unwrap();
    let d = PcaGlobal::decode(&fill.encode(&input).unwrap()).unwrap();
    assert!(compare(&f.values, &d, mask).max_abs > 1e-2);
}

#[test]
fn input_that_overflows_the_f32_products_is_an_error() {
    let shape = BtfShape::new(2, 3, 4, 5).unwrap();
    let mut f = fixtures::smooth(shape);
    f.values.set(1, 2, 3, 4, [3e38, -3e38, 3e38]);
    let c = PcaGlobal::new(params(2, 4, 1)).unwrap();
    let e = c.encode(&f.input().unwrap()).unwrap_err().to_string();
    assert!(e.contains("pca-global") && e.contains("non-finite"), "{e}");
}
