//! Must-show: the rank-k fixture is reproduced within 1e-5 with k components (f32); the
//! randomized error against the exact truncated SVD; seeds; masks.

use btf_codec::transform::Transform;
use btf_codec::{Codec, EncodeInput, compare, fixtures};
use btf_core::{Btf, BtfShape};
use codec_pca_global::fit::{FitSettings, fit_profiled};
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
        em_tolerance: 0.0,
        transform: Transform::Linear,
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
    f.add_noise(sigma, 3);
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

#[test]
fn stream_is_identical_on_any_thread_count() {
    // 130 texels (a short chunk), 6 views (two batches), masked and not.
    let shape = BtfShape::new(6, 3, 10, 13).unwrap();
    let mut f = noisy(shape, 0.02);
    let plain = f.clone();
    f.mask_out(|v, r, c| (r + 2 * c + 3 * v) % 5 == 0, 7.0);
    for fixture in [&plain, &f] {
        let input = fixture.input().unwrap();
        let c = PcaGlobal::new(PcaGlobalParams {
            components: 5,
            ..Default::default()
        })
        .unwrap();
        let streams: Vec<Vec<u8>> = [1, 3]
            .iter()
            .map(|&threads| {
                rayon::ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .build()
                    .unwrap()
                    .install(|| c.encode(&input).unwrap())
            })
            .collect();
        assert_eq!(streams[0], streams[1], "mask {}", fixture.mask.is_some());
    }
}

#[test]
fn em_stops_on_the_tolerance_near_the_converged_error() {
    // About 20 % of the texel-views undefined, garbage there.
    let shape = BtfShape::new(8, 6, 12, 12).unwrap();
    let mut f = noisy(shape, 0.01);
    f.mask_out(|v, r, c| (r * 5 + c * 3 + v * 7) % 5 == 0, 50.0);
    let (input, mask) = (f.input().unwrap(), f.mask.as_ref());
    let settings = |em_iterations, em_tolerance| FitSettings {
        components: 6,
        oversampling: 8,
        power_iterations: 2,
        mask: MaskMode::Weighted,
        em_iterations,
        em_tolerance,
        seed: 0,
    };
    let (_, converged) = fit_profiled(&input, settings(32, 0.0)).unwrap();
    let (_, stopped) = fit_profiled(&input, settings(32, 1e-3)).unwrap();
    println!("converged {converged:?}\nstopped {stopped:?}");
    assert_eq!(converged.em_residuals.len(), converged.em_rounds + 1);
    assert!(stopped.em_rounds < converged.em_rounds, "{stopped:?}");
    // Every EM round lowers the residual over the defined entries.
    let r = &converged.em_residuals;
    assert!(r.windows(2).all(|w| w[1] <= w[0] * (1.0 + 1e-9)), "{r:?}");
    let last = |p: &codec_pca_global::fit::FitProfile| *p.em_residuals.last().unwrap();
    // This fixture converges slowly (regular holes, k at the noise level): stopping at a gain
    // under 0.1 % takes 22 rounds and leaves 0.3 % of the residual (measured).
    assert!(last(&stopped) <= 1.01 * last(&converged), "{stopped:?}");
    // Through the codec, the default (at most 8 rounds: here all 8) stops near the converged
    // error (measured 1.0 %) and below the error of 2 rounds.
    let error = |em_iterations, em_tolerance| {
        let c = PcaGlobal::new(PcaGlobalParams {
            components: 6,
            em_iterations,
            em_tolerance,
            ..params(6, 8, 2)
        })
        .unwrap();
        compare(
            &f.values,
            &PcaGlobal::decode(&c.encode(&input).unwrap()).unwrap(),
            mask,
        )
        .rmse
    };
    let defaults = PcaGlobalParams::default();
    let (e_default, e_two, e_converged) = (
        error(defaults.em_iterations, defaults.em_tolerance),
        error(2, 0.0),
        error(32, 0.0),
    );
    println!("rmse: default EM {e_default:.5e}, 2 rounds {e_two:.5e}, 32 rounds {e_converged:.5e}");
    assert!(e_default <= e_two, "{e_default} vs {e_two}");
    assert!(
        e_default <= 1.03 * e_converged,
        "{e_default} vs {e_converged}"
    );
}

#[test]
fn sqrt_transform_fits_the_square_roots_and_keeps_linear_streams_unchanged() {
    let shape = BtfShape::new(4, 5, 8, 8).unwrap();
    btf_codec::conformance::assert_sqrt_transform(shape, 3, 0, |transform| {
        PcaGlobal::new(PcaGlobalParams {
            transform,
            ..params(3, 8, 2)
        })
        .unwrap()
    });
}
