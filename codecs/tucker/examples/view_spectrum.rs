//! The view-mode singular value spectrum of a model's BTF against its Flat-BTF, at small
//! scale: how much lower the view rank of the Flat-BTF is (issue 13: a Flat-BTF texel is one
//! surface point, so on Lambertian regions its view mode has rank one).
//!
//! `cargo run --release -p codec-tucker --example view_spectrum -- [MODEL] [RESOLUTION]
//! [SAMPLING]` (defaults `button`, 32, `ubo81`; the same sampling for views and lights).
//!
//! Both tensors go through [`codec_tucker::mode_spectra`] (the Flat-BTF with its mask, holes
//! imputed by their defined means); the table prints, per rank k, the fraction of the energy
//! `Σ σ²` outside the k leading view components, `1 − Σ_{i<k} σ_i² / Σ σ²`, for the view and
//! the light modes.

use btf_codec::EncodeInput;
use btf_core::{Btf, BtfShape, Sampling};
use btf_meso::{Model, ModelParams};
use btf_synth::Scene;
use btf_synth::flat_pipeline::{ParallaxConfig, TileInput, prepare};
use btf_synth::reference::{ReferenceParams, Visibility, reference_view};
use btf_synth::vdim::VdimParams;

type AnyResult<T> = Result<T, Box<dyn std::error::Error>>;

fn tail(s: &[f64]) -> Vec<f64> {
    let total: f64 = s.iter().sum::<f64>().max(f64::MIN_POSITIVE);
    let mut acc = 0.0;
    s.iter()
        .map(|x| {
            acc += x;
            (1.0 - acc / total).max(0.0)
        })
        .collect()
}

fn main() -> AnyResult<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let model: Model = match args.first() {
        Some(m) => Model::ALL
            .into_iter()
            .find(|x| x.to_string() == *m)
            .ok_or_else(|| format!("unknown model {m} (button, isba, pulli, sponge)"))?,
        None => Model::Button,
    };
    let n: usize = args.get(1).map_or(Ok(32), |a| a.parse())?;
    let sampling: Sampling = args.get(2).map_or("ubo81", |s| s.as_str()).parse()?;
    let dirs = sampling.directions();
    let tile = btf_meso::models::build(model, &ModelParams::new(48, 1))?;
    let param = btf_param::mean_value(&tile.mesh)?;
    let gi = btf_param::geometry_image(&tile.mesh, &param, &tile.material.albedo, n, 2)?;
    let scene = Scene::new(&tile.mesh, tile.material.clone())?;
    let shape = BtfShape::new(dirs.len(), dirs.len(), n, n)?;
    let mut btf = Btf::zeros_f32(shape)?;
    let rparams = ReferenceParams {
        resolution: n,
        samples_per_axis: 3,
        visibility: Visibility::Exact,
    };
    for (v, &d) in dirs.iter().enumerate() {
        let r = reference_view(&scene, d, &dirs, &rparams)?;
        for (i, &x) in r.values.iter().enumerate() {
            let (l, t) = (i / (n * n), i % (n * n));
            btf.set(v, l, t / n, t % n, x);
        }
    }
    let input_tile = TileInput {
        mesh: &tile.mesh,
        material: &tile.material,
        scene: &scene,
        gi: &gi,
        uv: &param.uv,
    };
    let vdim = VdimParams {
        resolution: n,
        samples_per_axis: 2,
    };
    let prepared = prepare(input_tile, &dirs, &dirs, vdim, &ParallaxConfig::default())?;
    let b = codec_tucker::mode_spectra(&EncodeInput::new(&btf, &dirs, &dirs)?)?;
    let flat_input = EncodeInput::new(&prepared.fbtf, &dirs, &dirs)?.with_mask(&prepared.mask)?;
    let f = codec_tucker::mode_spectra(&flat_input)?;
    println!(
        "{model} at {n}², {} views × {} lights: energy outside the k leading components",
        dirs.len(),
        dirs.len()
    );
    for (name, t) in [("BTF", &btf), ("Flat-BTF", &prepared.fbtf)] {
        let mut x = vec![0.0f32; t.shape().values()];
        t.read_f32(0, &mut x);
        let rms =
            (x.iter().map(|&a| f64::from(a) * f64::from(a)).sum::<f64>() / x.len() as f64).sqrt();
        let max = x.iter().fold(0.0f32, |m, &a| m.max(a));
        println!("  {name}: rms {rms:.3}, max {max:.3}");
    }
    println!("   k | view BTF   view FBTF  | light BTF  light FBTF");
    let (bv, fv, bl, fl) = (tail(&b[0]), tail(&f[0]), tail(&b[1]), tail(&f[1]));
    for k in [1, 2, 3, 4, 6, 8, 12, 16, 24, 32] {
        if k > bv.len() {
            break;
        }
        println!(
            "{k:>4} | {:>9.3e}  {:>9.3e}  | {:>9.3e}  {:>9.3e}",
            bv[k - 1],
            fv[k - 1],
            bl[k - 1],
            fl[k - 1]
        );
    }
    Ok(())
}
