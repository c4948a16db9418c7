//! Geometric shading normalization: closed forms on Lambertian and Phong tiles, the round
//! trip of the encoder and the decoder, and the errors.

use crate::flat::FlatBtfBuilder;
use crate::flat_pipeline::ParallaxConfig;
use crate::parallax::{self, ParallaxMode};
use crate::scene::Scene;
use crate::shading::{G_MIN, GeometricTerm};
use crate::test_scenes::{geometry_image, lambert_plateau};
use btf_core::{Direction, Rgb};
use btf_meso::models::{Model, ModelParams, build};

fn deg(t: f64, p: f64) -> Direction {
    Direction::from_degrees(t, p)
}

fn lights() -> Vec<Direction> {
    vec![
        deg(0.0, 0.0),
        deg(45.0, 30.0),
        deg(75.0, 200.0),
        deg(89.5, 10.0),
    ]
}

/// On a Lambertian plateau (walls, shadows at 75° and 89.5°)
/// the reflectance of every defined texel lit by some light is the albedo, and shading it again
/// gives the Flat-BTF back.
#[test]
fn a_lambertian_flat_btf_normalizes_to_its_albedo_and_back() {
    let a = 0.6;
    let (mesh, uv, scene) = lambert_plateau(0.3, a);
    let m = 32;
    let gi = geometry_image(&mesh, &uv, [a; 3], m);
    let builder = FlatBtfBuilder::new(&scene, &gi, &lights()).unwrap();
    let term = GeometricTerm::from_builder(&builder);
    let mm = m * m;
    let mut shadowed = 0;
    for view in [deg(0.0, 0.0), deg(60.0, 120.0)] {
        let flat = builder.view(view).unwrap();
        let mut r = flat.values.clone();
        term.normalize_view(&mut r, &flat.mask).unwrap();
        for k in (0..mm).filter(|&k| flat.mask[k]) {
            let lit_by_some = (0..4).any(|l| term.value(l, k) > 0.0);
            for l in 0..4 {
                let g = term.value(l, k);
                shadowed += usize::from(g == 0.0 && lit_by_some);
                if lit_by_some {
                    for c in 0..3 {
                        let x = r[l * mm + k][c];
                        assert!((x - a).abs() < 1e-5, "texel {k} light {l}: {x} (g {g})");
                    }
                }
            }
        }
        let mut back = r.clone();
        term.shade_view(&mut back, &flat.mask).unwrap();
        for (i, (x, y)) in back.iter().zip(&flat.values).enumerate() {
            if flat.mask[i % mm] {
                for c in 0..3 {
                    assert!(
                        (x[c] - y[c]).abs() <= 1e-6 * y[c].max(1.0),
                        "{i}: {x:?} {y:?}"
                    );
                }
            }
        }
    }
    // The fixture exercises the shadows (the fallback is tested on the flat term).
    assert!(shadowed > 0, "{shadowed}");
}

/// For a Phong tile the reflectance is π f_r: the BRDF without the cosine.
#[test]
fn a_phong_flat_btf_normalizes_to_pi_f() {
    let tile = build(Model::Button, &ModelParams::new(24, 3)).unwrap();
    let param = btf_param::ParamMethod::Mvc
        .parameterize(&tile.mesh)
        .unwrap();
    let m = 24;
    let gi =
        btf_param::geometry_image::geometry_image(&tile.mesh, &param, &tile.material.albedo, m, 2)
            .unwrap();
    let scene = Scene::new(&tile.mesh, tile.material.clone()).unwrap();
    let lights = lights();
    let builder = FlatBtfBuilder::new(&scene, &gi, &lights).unwrap();
    let term = GeometricTerm::from_builder(&builder);
    let view = deg(30.0, 60.0);
    let flat = builder.view(view).unwrap();
    let mut r = flat.values.clone();
    term.normalize_view(&mut r, &flat.mask).unwrap();
    let vv = glam::DVec3::from_array(view.to_vec());
    let mut checked = 0;
    let mm = m * m;
    for k in (0..mm).filter(|&k| flat.mask[k]) {
        let n = glam::DVec3::from_array(gi.normal[k]).normalize();
        for (li, l) in lights.iter().enumerate() {
            if term.value(li, k) < G_MIN {
                continue;
            }
            let lv = glam::DVec3::from_array(l.to_vec());
            let want = crate::brdf::pi_f(&tile.material.brdf, gi.albedo[k], n, vv, lv);
            for c in 0..3 {
                let got = f64::from(r[li * mm + k][c]);
                assert!(
                    (got - want[c]).abs() <= 1e-4 * want[c].max(1.0),
                    "{k} {li}: {got} {want:?}"
                );
            }
            checked += 1;
        }
    }
    assert!(checked > mm / 2, "{checked}");
}

/// Through `prepare` and the decoder: the term the decoder computes from the height map gives
/// the decoded tile's albedo as reflectance (so it is the term the Flat-BTF was shaded with),
/// and `finish` gives the point-shaded Flat-BTF back within f16.
#[test]
fn the_decoder_term_undoes_the_encoder_normalization() {
    let n = crate::tests_parallax::N;
    let views = crate::tests_parallax::views();
    let lights = lights();
    let config = ParallaxConfig {
        mode: ParallaxMode::HeightMap,
        ..ParallaxConfig::default()
    };
    let (mut p, _, scene) = crate::tests_parallax::prepared_lit(Model::Pulli, &config, &lights);
    let shaded: Vec<Vec<f32>> = (0..views.len())
        .map(|v| p.fbtf.view_f32(v).into_owned())
        .collect();
    p.normalize_shading(&lights).unwrap();
    // A second normalization is refused.
    assert!(p.normalize_shading(&lights).is_err());
    let parallax::DecodedTile { gi: decoded, .. } = {
        let crate::flat_pipeline::SideInfo::Geometry { bytes, .. } = &p.side else {
            panic!("height-map side information expected")
        };
        let (mesh, params) = parallax::decode_geometry(bytes).unwrap();
        parallax::DecodedTile::new(&mesh, n, Some(scene.material()), params.parameterization)
            .unwrap()
    };
    let term = p.decoder.shading().unwrap();
    let mm = n * n;
    let (mut compared, mut lit) = (0, 0);
    for v in 0..views.len() {
        let defined = p.decoder.defined(v).to_vec();
        let r: Vec<Rgb> = p.fbtf.view_f32(v).as_chunks::<3>().0.to_vec();
        for k in (0..mm).filter(|&k| defined[k]) {
            if !(0..lights.len()).any(|l| term.value(l, k) > 0.0) {
                continue;
            }
            for l in 0..lights.len() {
                for c in 0..3 {
                    let (got, want) = (r[l * mm + k][c], decoded.albedo[k][c]);
                    assert!(
                        (got - want).abs() <= 2e-3 * want,
                        "view {v} texel {k}: {got} {want}"
                    );
                }
                lit += usize::from(term.value(l, k) >= G_MIN);
            }
        }
        let mut back = r.clone();
        p.decoder.finish(v, &mut back).unwrap();
        for (i, x) in back.iter().enumerate() {
            if defined[i % mm] {
                for c in 0..3 {
                    let y = shaded[v][3 * i + c];
                    assert!(
                        (x[c] - y).abs() <= 2e-3 * y.max(1e-3),
                        "view {v} value {i}: {} {y}",
                        x[c]
                    );
                    compared += 1;
                }
            }
        }
    }
    assert!(compared > 1000 && lit > 100, "{compared} {lit}");
}

/// `sampled` side information holds no geometry: the term is an error, not a guess; the
/// identity's term is the flat one, cos θ of the light.
#[test]
fn sampled_side_information_has_no_geometric_term() {
    let plateau = crate::test_scenes::plateau(0.3);
    let mut p = crate::tests_parallax::prepare_scene(plateau, ParallaxMode::Sampled).unwrap();
    let e = p
        .normalize_shading(&[deg(0.0, 0.0)])
        .unwrap_err()
        .to_string();
    assert!(e.contains("flat_shading") && e.contains("sampled"), "{e}");
    assert!(p.decoder.shading().is_none());
    let flat = GeometricTerm::flat(&lights(), 4);
    for (l, d) in lights().iter().enumerate() {
        let want = d.to_vec()[2] as f32;
        assert!((flat.value(l, 5) - want).abs() < 1e-7, "{l}");
    }
    // Below G_MIN (the light at 89.5°) the reflectance is the least-squares one over the
    // lights: for a Lambertian the albedo again, and shading gives the value back.
    assert!(flat.value(3, 0) > 0.0 && flat.value(3, 0) < G_MIN);
    let albedo = [0.2f32, 0.5, 0.7];
    let mut values: Vec<Rgb> = (0..4 * 16)
        .map(|i| albedo.map(|a| a * flat.value(i / 16, i % 16)))
        .collect();
    let original = values.clone();
    let defined = vec![true; 16];
    flat.normalize_view(&mut values, &defined).unwrap();
    for x in &values {
        for c in 0..3 {
            assert!((x[c] - albedo[c]).abs() < 1e-6, "{x:?}");
        }
    }
    flat.shade_view(&mut values, &defined).unwrap();
    for (x, y) in values.iter().zip(&original) {
        for c in 0..3 {
            assert!((x[c] - y[c]).abs() < 1e-7, "{x:?} {y:?}");
        }
    }
    // A view of another size is an error.
    assert!(flat.normalize_view(&mut values[..15], &defined).is_err());
}
