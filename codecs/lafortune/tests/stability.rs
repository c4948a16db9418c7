//! Stability (black, undefined, one-view, extreme-range texels), parameter ranges after every
//! fit, the stream layout, and payload fuzzing.

use btf_codec::stream::read_container;
use btf_codec::{Codec, EncodeInput, conformance::fuzz_payload};
use btf_core::rng::SplitMix64;
use btf_core::{Btf, BtfShape, Direction, Mask, Sampling};
use codec_lafortune::fit::RHO_MAX;
use codec_lafortune::{
    FitMode, Lafortune, LafortuneDecoded, LafortuneParams, Lobe, PairGeometry, Precision,
    TexelModel,
};

fn model(i: usize) -> TexelModel {
    let t = i as f32;
    TexelModel {
        diffuse: [0.2 + 0.01 * t, 0.3, 0.1],
        lobes: vec![Lobe {
            rho: [0.5, 0.4 + 0.02 * t, 0.3],
            cxy: -0.95 + 0.03 * t,
            cz: 1.0,
            n: 15.0 + 2.0 * t,
        }],
    }
}

/// A BTF of `rows × cols` texels, texel t following `model(t)` scaled by `scale(t)`.
fn model_btf(
    dirs: &[Direction],
    rows: usize,
    cols: usize,
    scale: impl Fn(usize) -> f32,
) -> (Btf, Vec<TexelModel>) {
    let shape = BtfShape::new(dirs.len(), dirs.len(), rows, cols).unwrap();
    let mut b = Btf::zeros_f32(shape).unwrap();
    let models: Vec<TexelModel> = (0..rows * cols)
        .map(|t| {
            let mut m = model(t);
            let s = scale(t);
            m.diffuse = m.diffuse.map(|x| x * s);
            for l in &mut m.lobes {
                l.rho = l.rho.map(|x| x * s);
            }
            m
        })
        .collect();
    for (v, &dv) in dirs.iter().enumerate() {
        for (l, &dl) in dirs.iter().enumerate() {
            let g = PairGeometry::new(dv, dl);
            for (t, m) in models.iter().enumerate() {
                b.set(v, l, t / cols, t % cols, m.evaluate(&g));
            }
        }
    }
    (b, models)
}

fn encode(
    p: LafortuneParams,
    values: &Btf,
    dirs: &[Direction],
    mask: Option<&Mask>,
) -> (Vec<u8>, LafortuneDecoded) {
    let mut input = EncodeInput::new(values, dirs, dirs).unwrap();
    if let Some(m) = mask {
        input = input.with_mask(m).unwrap();
    }
    let stream = Lafortune::new(p).unwrap().encode(&input).unwrap();
    let (h, payload) = read_container(&stream).unwrap();
    let d = Lafortune::decode_payload_typed(h.shape, payload).unwrap();
    (stream, d)
}

fn assert_in_range(m: &TexelModel, scale: f32, nmax: f32) {
    let rho_max = RHO_MAX as f32 * scale * 1.001;
    for &x in m
        .diffuse
        .iter()
        .chain(m.lobes.iter().flat_map(|l| l.rho.iter()))
    {
        assert!(
            x.is_finite() && (0.0..=rho_max).contains(&x),
            "amplitude {x} in {m:?}"
        );
    }
    for l in &m.lobes {
        assert!(
            (-1.0..=1.0).contains(&l.cxy) && (-1.0..=1.0).contains(&l.cz),
            "{m:?}"
        );
        assert!(l.cxy.abs().max(l.cz.abs()) > 0.999, "normalization {m:?}");
        assert!((1.0..=nmax * 1.001).contains(&l.n), "exponent {m:?}");
    }
}

fn rel(a: f32, b: f32) -> f32 {
    (a - b).abs() / b.abs().max(1e-30)
}

#[test]
fn codec_round_trip_recovers_parameters_at_any_scale() {
    // 81 ubo81 directions; texels scaled from 1e-6 to 1e4: the per-texel scaling makes the fit
    // scale-free, f32 storage keeps the recovered parameters within 1e-3.
    let dirs = Sampling::parse("ubo81").unwrap().directions();
    let scales = [1e-6f32, 1e-3, 1.0, 1e4];
    let (b, models) = model_btf(&dirs, 2, 2, |t| scales[t]);
    let p = LafortuneParams {
        precision: Precision::F32,
        ..LafortuneParams::default()
    };
    let (_, d) = encode(p, &b, &dirs, None);
    let mut worst = 0.0f32;
    for (t, want) in models.iter().enumerate() {
        let got = d.texel_model(0, t / 2, t % 2).unwrap();
        for c in 0..3 {
            worst = worst.max(rel(got.diffuse[c], want.diffuse[c]));
            worst = worst.max(rel(got.lobes[0].rho[c], want.lobes[0].rho[c]));
        }
        worst = worst.max((got.lobes[0].cxy - want.lobes[0].cxy).abs());
        worst = worst.max((got.lobes[0].cz - want.lobes[0].cz).abs());
        worst = worst.max(rel(got.lobes[0].n, want.lobes[0].n));
        assert_in_range(&got, scales[t], 500.0);
    }
    println!("worst relative parameter error over scales 1e-6..1e4: {worst:.2e}");
    assert!(worst <= 1e-3, "worst {worst}");
}

#[test]
fn black_undefined_and_one_view_texels_stay_finite_and_in_range() {
    let dirs = btf_codec::fixtures::directions(9);
    let (mut b, _) = model_btf(&dirs, 2, 2, |_| 1.0);
    // texel (0, 0) black everywhere.
    for v in 0..9 {
        for l in 0..9 {
            b.set(v, l, 0, 0, [0.0; 3]);
        }
    }
    let mut mask = Mask::new(9, 2, 2, true).unwrap();
    for v in 0..9 {
        mask.set(v, 0, 1, false); // (0, 1): defined in no view
        mask.set(v, 1, 0, v == 4); // (1, 0): defined in view 4 only
        for l in 0..9 {
            b.set(v, l, 0, 1, [1e3; 3]); // garbage at undefined texels
            if v != 4 {
                b.set(v, l, 1, 0, [-7.0, 1e4, 3.0]);
            }
        }
    }
    for (lobes, fit) in [(1, FitMode::All), (3, FitMode::All), (2, FitMode::PerView)] {
        let p = LafortuneParams {
            lobes,
            fit,
            ..LafortuneParams::default()
        };
        let (stream, d) = encode(p, &b, &dirs, Some(&mask));
        let black = d.texel_model(3, 0, 0).unwrap();
        assert_eq!(black, TexelModel::zero(lobes), "black texel");
        let none = d.texel_model(2, 0, 1).unwrap();
        assert_eq!(none, TexelModel::zero(lobes), "undefined texel");
        for v in 0..9 {
            for t in 0..4 {
                assert_in_range(&d.texel_model(v, t / 2, t % 2).unwrap(), 1.0, 500.0);
            }
        }
        let decoded = Lafortune::decode(&stream).unwrap();
        assert!(
            matches!(decoded.storage(), btf_core::Storage::F32(_)),
            "decode gives f32"
        );
        let x = decoded.values_f32(0..decoded.shape().values());
        assert!(x.iter().all(|x| x.is_finite()), "decoded values finite");
        // The one-view texel reproduces its own view (data from the model, f16 storage).
        let mut worst = 0.0f32;
        for l in 0..9 {
            let (a, r) = (b.get(4, l, 1, 0), decoded.get(4, l, 1, 0));
            for c in 0..3 {
                worst = worst.max((a[c] - r[c]).abs());
            }
        }
        println!("K={lobes} {fit:?}: one-view texel max |error| in its view {worst:.2e}");
        assert!(worst < 0.02, "one-view texel error {worst}");
    }
}

#[test]
fn random_inputs_give_parameters_in_range() {
    let dirs = btf_codec::fixtures::directions(6);
    let shape = BtfShape::new(6, 6, 3, 3).unwrap();
    let mut rng = SplitMix64::new(11);
    let mut b = Btf::zeros_f32(shape).unwrap();
    let mut mask = Mask::for_shape(&shape, true).unwrap();
    for v in 0..6 {
        for r in 0..3 {
            for c in 0..3 {
                mask.set(v, r, c, rng.uniform() < 0.6);
                let e = -6.0 + 10.0 * rng.uniform();
                for l in 0..6 {
                    let x = [0; 3].map(|_| (rng.uniform() * 10f64.powf(e)) as f32);
                    b.set(v, l, r, c, x);
                }
            }
        }
    }
    for precision in [Precision::F16, Precision::F32] {
        let p = LafortuneParams {
            lobes: 2,
            exponent_max: 50.0,
            precision,
            ..LafortuneParams::default()
        };
        let (stream, d) = encode(p, &b, &dirs, Some(&mask));
        for t in 0..9 {
            // scale ≤ 1e4: amplitudes ≤ RHO_MAX · 1e4.
            assert_in_range(&d.texel_model(0, t / 3, t % 3).unwrap(), 1e4, 50.0);
        }
        assert!(Lafortune::decode(&stream).is_ok());
    }
}

#[test]
fn stream_size_is_the_documented_layout() {
    let dirs = btf_codec::fixtures::directions(5);
    let (b, _) = model_btf(&dirs, 3, 4, |_| 1.0);
    let header = 4 + 2 + 1 + "lafortune".len() + 16 + 8 + 4;
    for (lobes, fit, precision, units, bytes) in [
        (1, FitMode::All, Precision::F16, 12, 2),
        (3, FitMode::All, Precision::F32, 12, 4),
        (2, FitMode::PerView, Precision::F16, 5 * 12, 2),
    ] {
        let p = LafortuneParams {
            lobes,
            fit,
            precision,
            ..LafortuneParams::default()
        };
        let (stream, d) = encode(p, &b, &dirs, None);
        let want = header + 3 + 8 * (5 + 5) + units * (4 + bytes * (3 + 6 * lobes));
        assert_eq!(stream.len(), want, "K={lobes} {fit:?} {precision:?}");
        assert_eq!((d.lobes(), d.fit()), (lobes, fit));
    }
}

#[test]
fn payload_fuzzing_never_panics() {
    let mut rng = SplitMix64::new(5);
    // Random bytes, and valid payloads for small shapes with bytes changed.
    let mut parsed = 0;
    for len in [0usize, 1, 3, 10, 50, 200, 1000] {
        for _ in 0..20 {
            let data: Vec<u8> = (0..len).map(|_| rng.next_u64() as u8).collect();
            parsed += usize::from(fuzz_payload::<Lafortune>(&data));
        }
    }
    let dirs = btf_codec::fixtures::directions(2);
    let (b, _) = model_btf(&dirs, 2, 2, |_| 1.0);
    let (stream, _) = encode(LafortuneParams::default(), &b, &dirs, None);
    let (_, payload) = read_container(&stream).unwrap();
    // shape byte for 2 views, 2 lights, 2 rows, 2 cols: 1 + (b & 3) etc.
    let mut data = vec![0b0101_0101u8];
    data.extend_from_slice(payload);
    assert!(fuzz_payload::<Lafortune>(&data), "the valid payload parses");
    for i in 0..2000 {
        let mut d = data.clone();
        let at = 1 + (rng.next_u64() as usize) % (d.len() - 1);
        d[at] = rng.next_u64() as u8;
        if i % 3 == 0 {
            let cut = 1 + (rng.next_u64() as usize) % (d.len() - 1);
            d.truncate(cut);
        }
        parsed += usize::from(fuzz_payload::<Lafortune>(&d));
    }
    println!("fuzz: {parsed} of 2140 damaged payloads parsed (and decoded finitely)");
}
