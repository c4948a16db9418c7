//! Parallax side information: mode choice, bit-identical encoder and decoder maps, damaged
//! streams.

use crate::Scene;
use crate::flat_pipeline::{
    FlatDecoder, FlatPipeline, ParallaxConfig, Prepared, SideInfo, TileInput, prepare,
};
use crate::parallax::{self, ParallaxMode, RebuildParams, decode_geometry, encode_geometry};
use crate::test_scenes;
use crate::vdim::VdimParams;
use btf_core::{Direction, Sampling};
use btf_meso::models::{Model, ModelParams, build};
use btf_param::geometry_image::geometry_image;

pub(crate) const N: usize = 16;

pub(crate) fn views() -> Vec<Direction> {
    "grid:3x4@60".parse::<Sampling>().unwrap().directions()
}

fn vdim() -> VdimParams {
    VdimParams {
        resolution: N,
        samples_per_axis: 1,
    }
}

/// A model tile at mesh resolution 12 and what `prepare` chooses for it.
/// Asserts that `a`'s side information takes fewer bytes than `b`'s (`context` starts the
/// message).
fn assert_fewer_side_bytes(a: &Prepared, b: &Prepared, context: &str) {
    let (x, y) = (a.side.bytes(), b.side.bytes());
    assert!(x < y, "{context}{x} vs {y}");
}

fn prepared(model: Model, mode: ParallaxMode) -> (crate::flat_pipeline::Prepared, btf_meso::Mesh) {
    prepared_with(
        model,
        &ParallaxConfig {
            mode,
            ..ParallaxConfig::default()
        },
    )
}

/// [`prepared`] with a whole configuration.
fn prepared_with(
    model: Model,
    config: &ParallaxConfig,
) -> (crate::flat_pipeline::Prepared, btf_meso::Mesh) {
    let lights = [Direction::from_degrees(30.0, 40.0)];
    let (p, mesh, _) = prepared_lit(model, config, &lights);
    (p, mesh)
}

/// [`prepared_with`] under `lights`, with the tile's scene.
pub(crate) fn prepared_lit(
    model: Model,
    config: &ParallaxConfig,
    lights: &[Direction],
) -> (crate::flat_pipeline::Prepared, btf_meso::Mesh, Scene) {
    let tile = build(
        model,
        &ModelParams {
            resolution: 12,
            seed: 1,
        },
    )
    .unwrap();
    let method = config.parameterization.unwrap_or_default();
    let param = method.parameterize(&tile.mesh).unwrap();
    let gi = geometry_image(&tile.mesh, &param, &tile.material.albedo, N, 2).unwrap();
    let scene = Scene::new(&tile.mesh, tile.material.clone()).unwrap();
    let input = TileInput {
        mesh: &tile.mesh,
        material: &tile.material,
        scene: &scene,
        gi: &gi,
        uv: &param.uv,
    };
    let p = prepare(input, &views(), lights, vdim(), config).unwrap();
    (p, tile.mesh, scene)
}

#[test]
fn auto_codes_height_fields_as_heights_and_sheets_as_meshes() {
    for (model, want) in [
        (Model::Pulli, ParallaxMode::HeightMap),
        (Model::Sponge, ParallaxMode::HeightMap),
        (Model::Button, ParallaxMode::Mesh),
        (Model::Isba, ParallaxMode::Mesh),
    ] {
        let (p, _) = prepared(model, ParallaxMode::Auto);
        assert_eq!(p.side.mode(), want, "{model}: {:?}", p.notes);
        // Within the default tolerance (mean 0.1, p99 1 texel), and far below it.
        assert!(
            p.vdim_error.0 < 0.01 && p.vdim_error.1 < 0.05,
            "{model}: {:?}",
            p.vdim_error
        );
        // Cheaper than the sampled VDIM it replaces.
        let (sampled, _) = prepared(model, ParallaxMode::Sampled);
        assert_fewer_side_bytes(&p, &sampled, &format!("{model}: "));
        // The sampled VDIM's error is its quantization only.
        assert!(
            sampled.vdim_error.1 < 0.05,
            "{model}: {:?}",
            sampled.vdim_error
        );
    }
    // Sheets with undercuts are not height fields: an explicit height map falls back, and says so.
    let (p, _) = prepared(Model::Button, ParallaxMode::HeightMap);
    assert_eq!(p.side.mode(), ParallaxMode::Sampled);
    assert!(
        p.notes.iter().any(|n| n.contains("not a height field")),
        "{:?}",
        p.notes
    );
}

#[test]
fn encoder_and_decoder_maps_are_bit_identical() {
    let stretch = btf_param::ParamMethod::Stretch(btf_param::StretchParams::default());
    for (model, method) in [
        (Model::Pulli, btf_param::ParamMethod::Mvc),
        (Model::Button, btf_param::ParamMethod::Mvc),
        (Model::Pulli, stretch),
        (Model::Button, stretch),
    ] {
        let config = ParallaxConfig {
            parameterization: Some(method),
            ..ParallaxConfig::default()
        };
        let (p, _) = prepared_with(model, &config);
        let SideInfo::Geometry { bytes, .. } = &p.side else {
            panic!("{model}: {:?}", p.side.mode());
        };
        // The encoder's own maps: its pipeline on the decoded tile, as `prepare` builds it.
        let (mesh, params) = decode_geometry(bytes).unwrap();
        assert_eq!(params.parameterization, method);
        let tile = parallax::DecodedTile::new(&mesh, N, None, method).unwrap();
        let lights = [Direction::from_degrees(30.0, 40.0)];
        let pipeline = FlatPipeline::new(&tile.scene, &tile.gi, &tile.uv, &lights, vdim()).unwrap();
        // The decoder's: from the bytes alone.
        let decoder = FlatDecoder::open(&p.side).unwrap();
        assert_eq!(params.views, views());
        for (v, &d) in views().iter().enumerate() {
            let enc = pipeline.vdim_view(d).unwrap();
            let same =
                enc.coords.iter().zip(decoder.coords(v)).all(|(a, b)| {
                    a[0].to_bits() == b[0].to_bits() && a[1].to_bits() == b[1].to_bits()
                });
            assert!(same, "{model} ({method}) view {v}: VDIMs differ");
            assert_eq!(
                pipeline.builder().visibility(d).unwrap(),
                decoder.defined(v)
            );
            assert_eq!(p.mask.view_bools(v), decoder.defined(v));
        }
    }
}

/// `prepare` on a test scene with (x, y) texture coordinates, lit from the zenith.
pub(crate) fn prepare_scene(
    (mesh, uv): (btf_meso::Mesh, Vec<[f64; 2]>),
    mode: ParallaxMode,
) -> crate::Result<crate::flat_pipeline::Prepared> {
    let material = test_scenes::lambert([0.5; 3]);
    let scene = Scene::new(&mesh, material.clone()).unwrap();
    let gi = test_scenes::geometry_image(&mesh, &uv, [0.5; 3], N);
    let input = TileInput {
        mesh: &mesh,
        material: &material,
        scene: &scene,
        gi: &gi,
        uv: &uv,
    };
    let config = ParallaxConfig {
        mode,
        ..ParallaxConfig::default()
    };
    let lights = [Direction::from_degrees(0.0, 0.0)];
    prepare(input, &views(), &lights, vdim(), &config)
}

#[test]
fn a_flat_tile_needs_no_side_information() {
    let p = prepare_scene(test_scenes::plane(4, 0.0), ParallaxMode::Auto).unwrap();
    assert_eq!((p.side.mode(), p.side.bytes()), (ParallaxMode::Identity, 0));
    assert!(p.vdim_error.1 < 1e-9, "{:?}", p.vdim_error);
    assert!(p.mask.view_bools(0).iter().all(|&d| d));
    // A raised plateau has parallax: identity is refused when asked for, and `auto` does not
    // take it (the plateau is no grid tile: its VDIM is sampled).
    let e = prepare_scene(test_scenes::plateau(0.2), ParallaxMode::Identity).unwrap_err();
    assert!(e.to_string().contains("parallax"), "{e}");
    let p = prepare_scene(test_scenes::plateau(0.2), ParallaxMode::Auto).unwrap();
    assert_eq!(p.side.mode(), ParallaxMode::Sampled, "{:?}", p.notes);
}

#[test]
fn damaged_geometry_streams_are_errors_never_panics() {
    let (p, mesh) = prepared(Model::Pulli, ParallaxMode::HeightMap);
    let SideInfo::Geometry { bytes, .. } = &p.side else {
        panic!("{:?}", p.side.mode());
    };
    assert!(decode_geometry(bytes).is_ok());
    for len in 0..bytes.len() {
        assert!(
            decode_geometry(&bytes[..len]).is_err(),
            "truncated to {len}"
        );
    }
    let mut seed = 7u64;
    for _ in 0..200 {
        let mut b = bytes.clone();
        seed = btf_core::rng::mix64(seed);
        let at = (seed % b.len() as u64) as usize;
        b[at] ^= 1 << (seed >> 61);
        // Either refused or a tile (a flipped height code is a valid height map).
        if let Ok((m, _)) = decode_geometry(&b) {
            assert_eq!(m.triangles.len(), mesh.triangles.len());
        }
    }
    let mut extended = bytes.clone();
    extended.push(0);
    assert!(decode_geometry(&extended).is_err());
    // Not a grid tile: the geometric modes do not apply.
    let (plane, _) = test_scenes::plane(2, 0.0);
    let params = RebuildParams {
        views: views(),
        vdim: vdim(),
        flat_resolution: N,
        parameterization: btf_param::ParamMethod::Mvc,
    };
    assert!(encode_geometry(&plane, ParallaxMode::Mesh, &params).is_err());
}

#[test]
fn a_sampled_vdim_at_fewer_views_costs_fewer_bytes_and_interpolation_error() {
    let config = |sampled_views: Option<&str>| ParallaxConfig {
        mode: ParallaxMode::Sampled,
        sampled_views: sampled_views.map(|s| s.parse::<Sampling>().unwrap().directions()),
        ..ParallaxConfig::default()
    };
    let (own, _) = prepared_with(Model::Pulli, &config(None));
    let (fewer, _) = prepared_with(Model::Pulli, &config(Some("grid:2x3@60")));
    assert_fewer_side_bytes(&fewer, &own, "");
    // Interpolated between 6 stored views (report Figure 10's price): worse than the views'
    // own maps, but a map of every experiment view, finite and within a few texels.
    assert!(
        fewer.vdim_error.0 > own.vdim_error.0,
        "{:?} vs {:?}",
        fewer.vdim_error,
        own.vdim_error
    );
    assert!(fewer.vdim_error.1 < 4.0, "{:?}", fewer.vdim_error);
    assert_eq!(fewer.decoder.views(), views().len());
}

#[test]
fn fitting_the_flat_btf_to_the_reference_lowers_the_reconstruction_error() {
    use crate::reference::{ReferenceParams, reference_view};
    use btf_core::Rgb;
    let lights = [
        Direction::from_degrees(30.0, 40.0),
        Direction::from_degrees(60.0, 200.0),
    ];
    let (p, _, scene) = prepared_lit(Model::Pulli, &ParallaxConfig::default(), &lights);
    let rp = ReferenceParams {
        resolution: N,
        samples_per_axis: 3,
        ..ReferenceParams::default()
    };
    let rgb = |x: Vec<f32>| -> Vec<Rgb> { x.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect() };
    for (v, &dir) in views().iter().enumerate() {
        let reference = reference_view(&scene, dir, &lights, &rp).unwrap().values;
        let shaded = rgb(p.fbtf.view_f32(v).into_owned());
        // No step: the values stay, before and after are the same residual.
        let mut same = shaded.clone();
        let [a, b] = p.decoder.fit_view(v, &mut same, &reference, 0).unwrap();
        assert_eq!(same, shaded);
        assert_eq!(a, b);
        let mut fitted = shaded.clone();
        let [before, after] = p.decoder.fit_view(v, &mut fitted, &reference, 8).unwrap();
        assert!(after < 0.8 * before, "view {v}: rms {before} -> {after}");
        assert!(fitted.iter().flatten().all(|x| x.is_finite() && *x >= 0.0));
        // The undefined texels are the decoder's re-fill of the defined ones.
        let mut refilled = fitted.clone();
        p.decoder.refill(v, &mut refilled).unwrap();
        assert_eq!(refilled, fitted, "view {v}");
        // The reconstruction of what it returns has the residual it reports (weighted by
        // (y + 0.02)^(-4/3), as the fit's CIELAB weights).
        let recon = p.decoder.reconstruct(v, &fitted).unwrap();
        let weight = |y: f32| f64::from((y.max(0.0) + 0.02).powf(-4.0 / 3.0));
        let se: f64 = recon
            .iter()
            .zip(&reference)
            .flat_map(|(x, y)| (0..3).map(move |k| weight(y[k]) * f64::from(y[k] - x[k]).powi(2)))
            .sum();
        let rms = (se / (3 * recon.len()) as f64).sqrt();
        assert!(
            (rms - after).abs() < 1e-6 * before.max(1e-3),
            "{rms} against {after}"
        );
    }
    // A reference of another light count is an error, not a panic.
    let mut x = rgb(p.fbtf.view_f32(0).into_owned());
    let short = vec![[0.0f32; 3]; N * N];
    assert!(p.decoder.fit_view(0, &mut x, &short, 2).is_err());
}
