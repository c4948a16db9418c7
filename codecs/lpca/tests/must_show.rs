//! Must-show of issue 13 for `lpca`: one cluster is an exact PCA of rank k on a rank-≤k input;
//! as many clusters as texels is lossless within the precision; rank-deficient, all-black and
//! masked inputs; determinism on any thread count; parameter errors.

use btf_codec::conformance::{
    assert_f32_overflow_refused, assert_rank_k_exact, assert_sqrt_transform,
};
use btf_codec::{Codec, EncodeInput, compare, fixtures};
use btf_core::BtfShape;
use codec_lpca::{Lpca, LpcaParams, MaskMode, Precision};

fn params(clusters: usize, components: usize, precision: Precision, mask: MaskMode) -> LpcaParams {
    LpcaParams {
        clusters,
        components,
        precision,
        mask,
        ..Default::default()
    }
}

#[test]
fn one_cluster_is_an_exact_pca_of_rank_k_on_a_rank_k_input() {
    let shape = BtfShape::new(4, 5, 8, 7).unwrap(); // 56 texels, 60 values per ABRDF
    assert_rank_k_exact(shape, &[1, 3, 6], 1e-5, |k| {
        Lpca::new(params(1, k, Precision::F32, MaskMode::Weighted)).unwrap()
    });
}

#[test]
fn one_cluster_matches_the_exact_rank_k_pca_of_a_full_rank_input_when_k_plus_8_covers_it() {
    // The smooth fixture of 2 views × 2 lights has 12 columns: the subspace iteration's
    // k + 8 = 12 directions span everything, so the Rayleigh–Ritz step is the exact PCA. Check
    // against an exact rank-k PCA computed here in f64.
    let shape = BtfShape::new(2, 2, 6, 6).unwrap();
    let f = fixtures::smooth(shape);
    let (n, cols) = (36, 12);
    let mut x = faer::Mat::<f64>::zeros(n, cols);
    for v in 0..2 {
        for l in 0..2 {
            for t in 0..n {
                let p = f.values.get(v, l, t / 6, t % 6);
                for ch in 0..3 {
                    x[(t, (v * 2 + l) * 3 + ch)] = f64::from(p[ch]);
                }
            }
        }
    }
    let mean: Vec<f64> = (0..cols)
        .map(|j| (0..n).map(|t| x[(t, j)]).sum::<f64>() / n as f64)
        .collect();
    let xc = faer::Mat::<f64>::from_fn(n, cols, |t, j| x[(t, j)] - mean[j]);
    let svd = xc.thin_svd().unwrap();
    let k = 4;
    let vk = svd.V().subcols(0, k);
    let approx = &xc * vk * vk.transpose();
    let c = Lpca::new(params(1, k, Precision::F32, MaskMode::Weighted)).unwrap();
    let input = f.input().unwrap();
    let d = Lpca::decode(&c.encode(&input).unwrap()).unwrap();
    let mut worst = 0.0f64;
    for v in 0..2 {
        for l in 0..2 {
            for t in 0..n {
                let p = d.get(v, l, t / 6, t % 6);
                for (ch, &x) in p.iter().enumerate() {
                    let j = (v * 2 + l) * 3 + ch;
                    worst = worst.max((f64::from(x) - (approx[(t, j)] + mean[j])).abs());
                }
            }
        }
    }
    println!("smooth, 1 cluster, k = {k}: max |lpca − exact PCA| {worst:.3e}");
    assert!(worst < 1e-5, "{worst}");
}

#[test]
fn as_many_clusters_as_texels_is_lossless_within_the_precision() {
    let shape = BtfShape::new(3, 4, 5, 6).unwrap();
    for f in [
        fixtures::smooth(shape),
        fixtures::extreme_range(shape, 3),
        fixtures::rank_k(shape, 2, 1),
    ] {
        let c = Lpca::new(params(30, 3, Precision::F32, MaskMode::Weighted)).unwrap();
        let e = f.error_of(&c).unwrap();
        assert_eq!(e.max_abs, 0.0, "{}: f32", f.name);
        // f16: one scale per stored (cluster, view) mean vector, so each value is within half
        // an f16 step (2⁻¹¹) of that vector's largest magnitude; q8 within half of 1/127.
        let input = f.input().unwrap();
        for (p, bound) in [
            (Precision::F16, 4.9e-4),
            (Precision::Q8, 0.5 / 127.0 + 1e-6),
        ] {
            let c = Lpca::new(params(30, 3, p, MaskMode::Weighted)).unwrap();
            let d = Lpca::decode(&c.encode(&input).unwrap()).unwrap();
            let mut worst = 0.0f64;
            for v in 0..3 {
                for r in 0..5 {
                    for col in 0..6 {
                        let max = (0..4)
                            .flat_map(|l| f.values.get(v, l, r, col))
                            .fold(0.0f32, |m, x| m.max(x.abs()));
                        for l in 0..4 {
                            let (a, b) = (f.values.get(v, l, r, col), d.get(v, l, r, col));
                            for ch in 0..3 {
                                worst = worst.max(f64::from((a[ch] - b[ch]).abs() / max));
                            }
                        }
                    }
                }
            }
            println!("{}: {p:?} worst error / vector max {worst:.3e}", f.name);
            assert!(worst <= bound, "{} {p:?}: {worst}", f.name);
        }
    }
}

#[test]
fn rank_deficient_black_and_constant_inputs_are_exact() {
    let shape = BtfShape::new(2, 4, 5, 5).unwrap();
    // Rank 2 with 6 components in each of 3 clusters: components beyond the rank are finite.
    let f = fixtures::rank_k(shape, 2, 5);
    let c = Lpca::new(params(3, 6, Precision::F32, MaskMode::Fill)).unwrap();
    let e = f.error_of(&c).unwrap();
    assert!(e.max_abs < 1e-5, "rank 2: {}", e.max_abs);
    for f in [fixtures::black(shape), fixtures::constant(shape, 0.37)] {
        for p in [Precision::F32, Precision::F16, Precision::Q8] {
            let c = Lpca::new(params(4, 3, p, MaskMode::Weighted)).unwrap();
            assert_eq!(f.error_of(&c).unwrap().max_abs, 0.0, "{} {p:?}", f.name);
        }
    }
}

#[test]
fn weighted_mask_ignores_garbage_and_fill_does_not() {
    let shape = BtfShape::new(3, 4, 6, 6).unwrap();
    let mut f = fixtures::rank_k(shape, 2, 9);
    // Whole texels undefined in view 1, and texel (5, 5) undefined everywhere.
    f.mask_out(
        |v, r, c| (v == 1 && r < 3 && c == 2) || (r == 5 && c == 5),
        1e4,
    );
    let (input, mask) = (f.input().unwrap(), f.mask.as_ref().unwrap());
    let weighted = Lpca::new(params(2, 2, Precision::F32, MaskMode::Weighted)).unwrap();
    let d = Lpca::decode(&weighted.encode(&input).unwrap()).unwrap();
    let e = compare(&f.values, &d, Some(mask));
    println!(
        "weighted, garbage 1e4: max_abs {:.3e} over defined values",
        e.max_abs
    );
    assert!(e.max_abs < 1e-4, "weighted: {}", e.max_abs);
    // The undefined views decode to finite values near the data (not the garbage).
    let x = d.get(1, 0, 0, 2);
    assert!(x.iter().all(|x| x.is_finite() && x.abs() < 10.0), "{x:?}");
    let fill = Lpca::new(params(2, 2, Precision::F32, MaskMode::Fill)).unwrap();
    let d = Lpca::decode(&fill.encode(&input).unwrap()).unwrap();
    let e = compare(&f.values, &d, Some(mask));
    assert!(e.max_abs > 1e-2, "fill: {}", e.max_abs);
}

#[test]
fn streams_are_identical_on_any_thread_count_and_seed_dependent() {
    let shape = BtfShape::new(9, 4, 8, 8).unwrap();
    let mut f = fixtures::smooth(shape);
    f.mask_out(|v, r, c| v > 2 && (r + c + v) % 5 == 0, 7.0);
    let input = f.input().unwrap();
    let c = Lpca::new(params(5, 3, Precision::F16, MaskMode::Weighted)).unwrap();
    let run = |threads: usize, seed: u64| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| c.encode(&input.with_seed(seed)).unwrap())
    };
    let a = run(1, 4);
    assert_eq!(a, run(3, 4));
    assert_ne!(a, run(1, 5));
}

#[test]
fn too_many_clusters_or_components_for_the_input_are_parameter_errors() {
    let f = fixtures::smooth(BtfShape::new(1, 2, 3, 3).unwrap());
    let input = EncodeInput::new(&f.values, &f.views, &f.lights).unwrap();
    let c = Lpca::new(params(10, 2, Precision::F16, MaskMode::Weighted)).unwrap();
    let e = c.encode(&input).unwrap_err().to_string();
    assert!(e.contains("clusters = 10") && e.contains("1..=9"), "{e}");
    let c = Lpca::new(params(2, 7, Precision::F16, MaskMode::Weighted)).unwrap();
    let e = c.encode(&input).unwrap_err().to_string();
    assert!(e.contains("components = 7") && e.contains("1..=6"), "{e}");
}

#[test]
fn input_that_overflows_f32_products_is_an_error() {
    assert_f32_overflow_refused(
        &Lpca::new(params(2, 2, Precision::F32, MaskMode::Weighted)).unwrap(),
    );
}

#[test]
fn thousands_of_clusters_use_u16_indices_and_decode_over_several_blocks() {
    // 2500 texels, one cluster each: u16 cluster indices, and more texels than one decode
    // block; still lossless in f32.
    let shape = BtfShape::new(1, 2, 50, 50).unwrap();
    let f = fixtures::smooth(shape);
    let c = Lpca::new(LpcaParams {
        iterations: 1,
        ..params(2500, 2, Precision::F32, MaskMode::Weighted)
    })
    .unwrap();
    assert_eq!(f.error_of(&c).unwrap().max_abs, 0.0);
    // 300 clusters of about 8 texels with 2 components: u16 indices and a lossy fit.
    let c = Lpca::new(params(300, 2, Precision::F16, MaskMode::Weighted)).unwrap();
    let e = f.error_of(&c).unwrap();
    println!(
        "300 clusters, k = 2, f16: rmse {:.3e} × rms",
        e.rmse / e.rms_reference
    );
    assert!(e.rmse < 1e-2 * e.rms_reference, "{e:?}");
}

#[test]
fn sqrt_transform_fits_the_square_roots_and_keeps_linear_streams_unchanged() {
    assert_sqrt_transform(BtfShape::new(4, 5, 8, 7).unwrap(), 3, 0, |transform| {
        Lpca::new(LpcaParams {
            transform,
            ..params(1, 3, Precision::F32, MaskMode::Weighted)
        })
        .unwrap()
    });
}
