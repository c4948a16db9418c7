//! Must-show: full ranks reproduce the input within 1e-5; a rank-r Tucker fixture (random core
//! × random orthogonal factors) is recovered at rank r within 1e-5; EM on a masked fixture;
//! clamped and rejected ranks; thread-count determinism; HOOI never worse than the HOSVD.

use btf_codec::{Codec, CodecError, EncodeInput, compare, fixtures};
use btf_core::rng::SplitMix64;
use btf_core::{Btf, BtfShape, Mask};
use codec_tucker::fit::{FitSettings, Ranks, fit};
use codec_tucker::linalg::orthonormal_columns;
use codec_tucker::{EmRefit, Precision, Tucker, TuckerParams};
use faer::{Mat, Par};

fn params(t: usize, v: usize, l: usize, c: usize, iterations: usize) -> TuckerParams {
    TuckerParams {
        texels: t,
        views: v,
        lights: l,
        colours: c,
        precision: Precision::F32,
        iterations,
        ..Default::default()
    }
}

#[test]
fn full_ranks_reproduce_the_input() {
    // 42 texels < 60 core columns (the YYᵀ branch) and 64 texels > 36 (the YᵀY branch).
    for shape in [BtfShape::new(4, 5, 6, 7), BtfShape::new(3, 4, 8, 8)] {
        let shape = shape.unwrap();
        let f = fixtures::smooth(shape);
        for it in [0, 2] {
            let p = params(4096, 1024, 1024, 3, it);
            let e = f.error_of(&Tucker::new(p).unwrap()).unwrap();
            println!("{shape:?} iterations {it}: max_abs {:.3e}", e.max_abs);
            assert!(e.max_abs < 1e-5, "{shape:?} iterations {it}: {}", e.max_abs);
        }
    }
}

fn orthogonal(rows: usize, cols: usize, rng: &mut SplitMix64) -> Mat<f32> {
    let g = Mat::<f32>::from_fn(rows, cols, |_, _| rng.normal() as f32);
    orthonormal_columns(g.as_ref(), Par::Seq)
}

/// `X = G ×_T U_T ×_V U_V ×_L U_L ×_C U_C` with a random core and random orthogonal factors
/// at ranks `r`, scaled to values of order 1.
fn tucker_fixture(shape: BtfShape, r: Ranks, seed: u64) -> fixtures::Fixture {
    let mut rng = SplitMix64::new(seed);
    let n = shape.slice_texels();
    let ut = orthogonal(n, r.texels, &mut rng);
    let uv = orthogonal(shape.views, r.views, &mut rng);
    let ul = orthogonal(shape.lights, r.lights, &mut rng);
    let uc = orthogonal(3, r.colours, &mut rng);
    let cols = r.core_columns();
    let core: Vec<f64> = (0..r.texels * cols).map(|_| rng.normal()).collect();
    let scale = (n as f64 * shape.views as f64 * shape.lights as f64 * 3.0).sqrt()
        / (r.texels as f64 * cols as f64).sqrt();
    let mut values = Btf::zeros_f32(shape).unwrap();
    for t in 0..n {
        for v in 0..shape.views {
            for l in 0..shape.lights {
                let mut x = [0.0f64; 3];
                for (ch, o) in x.iter_mut().enumerate() {
                    for q in 0..r.texels {
                        for a in 0..r.views {
                            for j in 0..r.lights {
                                for c in 0..r.colours {
                                    let g = core[q * cols + (a * r.lights + j) * r.colours + c];
                                    *o += g * f64::from(
                                        ut[(t, q)] * uv[(v, a)] * ul[(l, j)] * uc[(ch, c)],
                                    );
                                }
                            }
                        }
                    }
                    *o *= scale;
                }
                values.set(v, l, t / shape.cols, t % shape.cols, x.map(|x| x as f32));
            }
        }
    }
    fixtures::Fixture {
        name: "tucker-rank-r",
        values,
        views: fixtures::directions(shape.views),
        lights: fixtures::directions(shape.lights),
        mask: None,
    }
}

#[test]
fn rank_r_fixtures_are_recovered_at_rank_r() {
    let shape = BtfShape::new(6, 7, 8, 8).unwrap();
    for (i, r) in [
        Ranks {
            texels: 5,
            views: 3,
            lights: 4,
            colours: 2,
        },
        Ranks {
            texels: 1,
            views: 1,
            lights: 1,
            colours: 1,
        },
        Ranks {
            texels: 12,
            views: 2,
            lights: 5,
            colours: 3,
        },
    ]
    .into_iter()
    .enumerate()
    {
        let f = tucker_fixture(shape, r, 40 + i as u64);
        let rms = compare(&f.values, &Btf::zeros_f32(shape).unwrap(), None).rmse;
        for it in [0, 2] {
            let p = params(r.texels, r.views, r.lights, r.colours, it);
            let e = f.error_of(&Tucker::new(p).unwrap()).unwrap();
            println!(
                "{r:?} iterations {it}: max_abs {:.3e} (rms {rms:.3})",
                e.max_abs
            );
            assert!(e.max_abs < 1e-5, "{r:?} iterations {it}: {}", e.max_abs);
        }
        // One rank lower in the view mode is lossy.
        if r.views > 1 {
            let p = params(r.texels, r.views - 1, r.lights, r.colours, 2);
            let e = f.error_of(&Tucker::new(p).unwrap()).unwrap();
            assert!(
                e.rmse > 1e-2 * rms,
                "{r:?} at one view rank less: {}",
                e.rmse
            );
        }
    }
}

/// Masks about `fraction` of the texel-views at random (garbage 1e3 there).
fn mask_random(f: &mut fixtures::Fixture, fraction: f64, seed: u64) {
    let s = f.values.shape();
    let mut rng = SplitMix64::new(seed);
    let holes: Vec<bool> = (0..s.views * s.slice_texels())
        .map(|_| rng.uniform() < fraction)
        .collect();
    f.mask_out(|v, r, c| holes[v * s.slice_texels() + r * s.cols + c], 1e3);
}

/// A rank-(4, 2, 3, 2) Tucker fixture of 8 views × 9 lights × 10² texels, clean and with 20 %
/// of its texel-views masked out.
fn masked_low_rank() -> (BtfShape, Ranks, fixtures::Fixture, fixtures::Fixture) {
    let shape = BtfShape::new(8, 9, 10, 10).unwrap();
    let r = Ranks {
        texels: 4,
        views: 2,
        lights: 3,
        colours: 2,
    };
    let clean = tucker_fixture(shape, r, 5);
    let mut f = clean.clone();
    mask_random(&mut f, 0.2, 6);
    (shape, r, clean, f)
}

#[test]
fn em_fills_masked_texel_views_of_a_low_rank_tensor() {
    let (shape, r, clean, f) = masked_low_rank();
    let rms = compare(&clean.values, &Btf::zeros_f32(shape).unwrap(), None).rmse;
    let mut errors = Vec::new();
    for em in [0, 4, 32] {
        let p = TuckerParams {
            em_iterations: em,
            em_tolerance: 0.0,
            ..params(r.texels, r.views, r.lights, r.colours, 1)
        };
        let codec = Tucker::new(p).unwrap();
        let stream = codec.encode(&f.input().unwrap()).unwrap();
        let decoded = Tucker::decode(&stream).unwrap();
        let defined = compare(&f.values, &decoded, f.mask.as_ref());
        // Against the clean tensor everywhere: the masked texel-views are predicted.
        let all = compare(&clean.values, &decoded, None);
        println!(
            "em {em}: defined rmse {:.3e}, all rmse {:.3e} (rms {rms:.3})",
            defined.rmse, all.rmse
        );
        errors.push((defined.rmse, all.rmse));
    }
    assert!(errors[1].0 < 0.5 * errors[0].0, "{errors:?}");
    assert!(errors[2].0 < errors[1].0, "{errors:?}");
    assert!(
        errors[2].0 < 1e-3 * rms && errors[2].1 < 1e-2 * rms,
        "{errors:?}"
    );
}

#[test]
fn em_rounds_lower_the_residual_and_tolerance_stops_them() {
    let shape = BtfShape::new(6, 6, 8, 8).unwrap();
    let mut f = fixtures::smooth(shape);
    mask_random(&mut f, 0.25, 9);
    let input = f.input().unwrap();
    for iterations in [0, 1] {
        let st = FitSettings {
            ranks: Ranks {
                texels: 6,
                views: 3,
                lights: 3,
                colours: 2,
            },
            iterations,
            em_iterations: 12,
            em_tolerance: 0.0,
            em_refit: EmRefit::All,
        };
        let (_, rep) = fit(&input, st).unwrap();
        println!("iterations {iterations}: residuals {:?}", rep.residuals);
        let r = &rep.residuals;
        // Every kept round lowered the residual; only a last, discarded one may raise it.
        for w in r[..r.len() - 1].windows(2) {
            assert!(w[1] <= w[0], "{r:?}");
        }
        assert!(r[r.len() - 1] < 0.8 * r[0], "{r:?}");
        let (_, fast) = fit(
            &input,
            FitSettings {
                em_tolerance: 0.01,
                ..st
            },
        )
        .unwrap();
        println!("  em_tolerance 0.01: {} rounds", fast.em_rounds);
        assert!(fast.em_rounds < rep.em_rounds, "{}", fast.em_rounds);
    }
}

#[test]
fn ranks_above_a_mode_are_clamped_and_too_large_cores_rejected() {
    let shape = BtfShape::new(3, 4, 4, 5).unwrap();
    let f = fixtures::smooth(shape);
    let input = f.input().unwrap();
    let exact = Tucker::new(params(20, 3, 4, 3, 1)).unwrap();
    let huge = Tucker::new(params(4096, 1024, 1024, 3, 1)).unwrap();
    assert_eq!(
        huge.ranks_for(shape).unwrap(),
        Ranks {
            texels: 20,
            views: 3,
            lights: 4,
            colours: 3
        }
    );
    assert_eq!(exact.encode(&input).unwrap(), huge.encode(&input).unwrap());
    // r_v r_l r_c = 40 · 40 · 3 = 4800 > 4096 core columns.
    let big = BtfShape::new(40, 40, 1, 2).unwrap();
    let g = fixtures::constant(big, 0.5);
    let err = huge.encode(&g.input().unwrap()).unwrap_err();
    assert!(matches!(err, CodecError::Parameter { .. }), "{err}");
    assert!(
        err.to_string().contains("views · lights · colours"),
        "{err}"
    );
    println!("{err}");
    // Rank 0 and colour rank 4 are parameter errors at construction.
    assert!(matches!(
        Tucker::new(params(0, 1, 1, 1, 0)),
        Err(CodecError::Parameter { name: "texels", .. })
    ));
    assert!(matches!(
        Tucker::new(params(1, 1, 1, 4, 0)),
        Err(CodecError::Parameter {
            name: "colours",
            ..
        })
    ));
}

#[test]
fn one_texel_one_view_one_light_is_fine() {
    let shape = BtfShape::new(1, 1, 1, 1).unwrap();
    let f = fixtures::smooth(shape);
    let e = f
        .error_of(&Tucker::new(TuckerParams::default()).unwrap())
        .unwrap();
    assert!(e.max_abs < 1e-3, "{}", e.max_abs);
    let mut all_masked = fixtures::smooth(BtfShape::new(2, 2, 2, 2).unwrap());
    all_masked.mask_out(|_, _, _| true, 7.0);
    let mut m = Mask::for_shape(&all_masked.values.shape(), false).unwrap();
    m.set(0, 0, 0, true);
    all_masked.mask = Some(m);
    let e = all_masked
        .error_of(&Tucker::new(TuckerParams::default()).unwrap())
        .unwrap();
    assert!(e.rmse.is_finite());
}

#[test]
fn streams_do_not_depend_on_the_thread_count() {
    let shape = BtfShape::new(5, 6, 20, 20).unwrap(); // 400 texels: 4 chunks
    let mut f = fixtures::smooth(shape);
    let plain = f.clone();
    mask_random(&mut f, 0.2, 3);
    for (fx, em_refit) in [
        (&plain, EmRefit::All),
        (&f, EmRefit::All),
        (&f, EmRefit::Texels),
    ] {
        let input: EncodeInput<'_> = fx.input().unwrap();
        let p = TuckerParams {
            em_refit,
            ..params(7, 3, 4, 2, 2)
        };
        let codec = Tucker::new(p).unwrap();
        let run = |threads: usize| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| codec.encode(&input).unwrap())
        };
        assert_eq!(run(1), run(3));
    }
}

#[test]
fn hooi_is_never_worse_than_the_hosvd() {
    let shape = BtfShape::new(6, 8, 12, 12).unwrap();
    let mut f = fixtures::smooth(shape);
    f.add_noise(0.05, 11);
    let input = f.input().unwrap();
    let mut last = f64::INFINITY;
    for it in [0, 1, 4] {
        let st = FitSettings {
            ranks: Ranks {
                texels: 5,
                views: 2,
                lights: 3,
                colours: 2,
            },
            iterations: it,
            em_iterations: 0,
            em_tolerance: 0.0,
            em_refit: EmRefit::All,
        };
        let (_, rep) = fit(&input, st).unwrap();
        let r = rep.residuals[0];
        println!(
            "iterations {it}: residual {r:.6e} of energy {:.6e}",
            rep.energy
        );
        assert!(r <= last * (1.0 + 1e-6), "{r} after {last}");
        last = r;
    }
}

#[test]
fn texel_em_needs_one_pass_lowers_the_residual_and_fills_the_holes() {
    let (_, r, clean, f) = masked_low_rank();
    let input = f.input().unwrap();
    let st = |em_iterations, em_refit| FitSettings {
        ranks: r,
        iterations: 1,
        em_iterations,
        em_tolerance: 0.0,
        em_refit,
    };
    let (_, first) = fit(&input, st(0, EmRefit::Texels)).unwrap();
    let (_, rep) = fit(&input, st(16, EmRefit::Texels)).unwrap();
    println!(
        "texels: passes {} → {}, residuals {:?}",
        first.passes, rep.passes, rep.residuals
    );
    // One pass for every round together: the projection of the defined values.
    assert_eq!(rep.passes, first.passes + 1);
    assert!(rep.em_rounds >= 2, "{}", rep.em_rounds);
    let res = &rep.residuals;
    for w in res[..res.len() - 1].windows(2) {
        assert!(w[1] <= w[0] * (1.0 + 1e-6), "{res:?}");
    }
    assert!(res[res.len() - 1] < 0.5 * res[0], "{res:?}");
    // The same rounds through the codec: the holes are predicted far better than by the means
    // of the first fit, if less well than by refitting every factor.
    let error = |em_iterations, em_refit| {
        let p = TuckerParams {
            em_iterations,
            em_tolerance: 0.0,
            em_refit,
            ..params(r.texels, r.views, r.lights, r.colours, 1)
        };
        let stream = Tucker::new(p).unwrap().encode(&input).unwrap();
        let decoded = Tucker::decode(&stream).unwrap();
        compare(&clean.values, &decoded, None).rmse
    };
    let (none, texels, all) = (
        error(0, EmRefit::Texels),
        error(16, EmRefit::Texels),
        error(16, EmRefit::All),
    );
    println!("rmse against the clean tensor: no EM {none:.3e}, texels {texels:.3e}, all {all:.3e}");
    assert!(texels < 0.5 * none, "{texels} vs {none}");
    assert!(all <= texels * (1.0 + 1e-3), "{all} vs {texels}");
}

#[test]
fn em_refit_is_left_out_of_default_settings_and_parsed() {
    let d = btf_codec::params_to_toml::<Tucker>(&TuckerParams::default());
    assert!(!d.contains_key("em_refit"), "{d}");
    let p: TuckerParams = toml::from_str("em_refit = \"texels\"").unwrap();
    assert_eq!(p.em_refit, EmRefit::Texels);
    let t = btf_codec::params_to_toml::<Tucker>(&p);
    assert_eq!(t["em_refit"].as_str(), Some("texels"), "{t}");
    assert!(toml::from_str::<TuckerParams>("em_refit = \"views\"").is_err());
}
