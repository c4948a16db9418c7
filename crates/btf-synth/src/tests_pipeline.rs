//! Tests of the parallel-ray caster and of the per-view pipeline API.

use btf_core::color::{delta_e76, rgb_to_lab};
use btf_core::{Direction, PushPull};
use btf_meso::{Model, ModelParams};
use glam::DVec3;

use crate::flat::{FlatBtfBuilder, fill_with, flat_btf};
use crate::parallel::ParallelCaster;
use crate::pipeline::{ViewError, compare_masked, compare_view, reconstruct};
use crate::reference::{ReferenceParams, Visibility, reference_btf, reference_view};
use crate::test_scenes::{geometry_image, lambert, lambert_plateau, plane, plateau};
use crate::vdim::{VdimParams, vdim_view};
use crate::{Scene, SynthError};

fn deg(t: f64, p: f64) -> Direction {
    Direction::from_degrees(t, p)
}

fn button_scene() -> Scene {
    let tile = btf_meso::models::build(Model::Button, &ModelParams::new(24, 3)).unwrap();
    Scene::new(&tile.mesh, tile.material).unwrap()
}

/// The parallel caster answers the same first hits and shadow queries as the BVH tracer on
/// a non-height-field model (overhanging rim), including a grazing 85° direction.
#[test]
fn parallel_caster_agrees_with_the_bvh_tracer() {
    let scene = button_scene();
    let tracer = scene.tracer();
    let k = 48;
    for d in [
        deg(0.0, 0.0),
        deg(30.0, 40.0),
        deg(60.0, 200.0),
        deg(75.0, 300.0),
        deg(85.0, 10.0),
    ] {
        let v = DVec3::from_array(d.to_vec());
        let caster = ParallelCaster::new(tracer, v);
        let (mut same, mut total) = (0usize, 0usize);
        let mut points = Vec::new();
        for j in 0..k {
            for i in 0..k {
                let (x, y) = ((i as f64 + 0.37) / k as f64, (j as f64 + 0.61) / k as f64);
                let a = tracer.reference_ray(x, y, v.to_array());
                let b = caster.first_hit(tracer, x, y);
                total += 1;
                match (a, b) {
                    (None, None) => same += 1,
                    (Some(a), Some(b)) => {
                        let (pa, pb) = (a.position(), b.position());
                        let dist = (0..3).map(|c| (pa[c] - pb[c]).powi(2)).sum::<f64>().sqrt();
                        if dist < 1e-5 {
                            same += 1;
                            assert!((a.t - b.t).abs() < 1e-4, "t {} vs {}", a.t, b.t);
                        }
                        points.push(scene.surface(&b));
                    }
                    _ => {}
                }
            }
        }
        assert!(same as f64 >= 0.995 * total as f64, "{d:?}: {same}/{total}");
        // Shadow queries of the hit points for a few lights.
        for l in [deg(0.0, 0.0), deg(45.0, 90.0), deg(75.0, 180.0)] {
            let lv = DVec3::from_array(l.to_vec());
            let lc = ParallelCaster::new(tracer, lv);
            let agree = points
                .iter()
                .filter(|p| lc.sees(p) == scene.sees(p, lv))
                .count();
            let lit = points.iter().filter(|p| lc.sees(p)).count();
            assert!(
                agree as f64 >= 0.995 * points.len() as f64,
                "{d:?} {l:?}: {agree}/{}",
                points.len()
            );
            // Not trivially all lit or all shadowed at 75°.
            if l.theta > 1.0 {
                assert!(lit > 0 && lit < points.len(), "{lit}/{}", points.len());
            }
        }
    }
}

/// `reference_view` gives exactly the blocks `reference_btf` streams, in both visibility modes.
#[test]
fn reference_view_matches_the_stream() {
    let (mesh, _) = plateau(0.15);
    let scene = Scene::new(&mesh, lambert([0.6; 3])).unwrap();
    let views = [deg(0.0, 0.0), deg(45.0, 30.0)];
    let lights = [deg(20.0, 0.0), deg(60.0, 250.0)];
    for visibility in [Visibility::Exact, Visibility::ShadowMap { resolution: 128 }] {
        let params = ReferenceParams {
            resolution: 16,
            samples_per_axis: 2,
            visibility,
        };
        let mut streamed = Vec::new();
        reference_btf(&scene, &views, &lights, &params, |b| {
            streamed.push((b.values.to_vec(), b.invisible_samples));
            Ok::<(), SynthError>(())
        })
        .unwrap();
        for (vi, v) in views.iter().enumerate() {
            let one = reference_view(&scene, *v, &lights, &params).unwrap();
            assert_eq!(one.values, streamed[vi].0);
            assert_eq!(one.invisible_samples, streamed[vi].1);
            assert_eq!(one.values.len(), lights.len() * 16 * 16);
        }
    }
    // Shadowed floor under the 60° light: some values are 0, lit floor is 0.6 cos 60° = 0.3.
    let one = reference_view(&scene, views[0], &lights, &ReferenceParams::default()).unwrap();
    let img = &one.values[64 * 64..];
    assert!(img.iter().any(|v| v[0] == 0.0));
    assert!(img.iter().any(|v| (v[0] - 0.3).abs() < 1e-5));
}

/// The builder's views and fills equal the streaming `flat_btf` output.
#[test]
fn flat_builder_matches_streaming_and_fills_holes() {
    let (mesh, uv, scene) = lambert_plateau(0.1, 0.5);
    let m = 32;
    let gi = geometry_image(&mesh, &uv, [0.5; 3], m);
    let lights = [deg(0.0, 0.0), deg(50.0, 180.0)];
    let views = [deg(60.0, 0.0), deg(20.0, 90.0)];
    let builder = FlatBtfBuilder::new(&scene, &gi, &lights).unwrap();
    assert_eq!((builder.resolution(), builder.light_count()), (m, 2));
    let pp = PushPull::default();
    let filler = |v: &mut [[f32; 3]], d: &[bool], m: usize| fill_with(&pp, v, d, m);
    let mut plain = Vec::new();
    flat_btf(&scene, &gi, &views, &lights, None, |fv| {
        plain.push((fv.values.to_vec(), fv.mask.to_vec()));
        Ok::<(), SynthError>(())
    })
    .unwrap();
    let mut filled = Vec::new();
    flat_btf(&scene, &gi, &views, &lights, Some(&filler), |fv| {
        filled.push(fv.values.to_vec());
        Ok::<(), SynthError>(())
    })
    .unwrap();
    for (vi, v) in views.iter().enumerate() {
        let data = builder.view(*v).unwrap();
        assert_eq!(data.values, plain[vi].0);
        assert_eq!(data.mask, plain[vi].1);
        let f = builder.fill(&data, &pp);
        assert_eq!(f, filled[vi]);
        let holes = data.mask.iter().filter(|d| !**d).count();
        if vi == 0 {
            // 0.1 tan 60° = 5.5 texels hidden behind the box over its 16 rows.
            assert!((5 * 16..=6 * 16).contains(&holes), "{holes}");
            // Filled holes lie within the range of the defined values [0, 0.5].
            for (k, val) in f.iter().enumerate().take(m * m) {
                if !data.mask[k] {
                    assert!(val[0] > 0.0 && val[0] <= 0.5 + 1e-6, "{val:?}");
                }
            }
        }
    }
    assert!(matches!(
        builder.view(deg(91.0, 0.0)),
        Err(SynthError::Direction { .. })
    ));
}

/// ΔE statistics: zero for identical views, the closed form for a constant difference, and
/// the merge of two halves equals the whole.
#[test]
fn compare_view_statistics_and_merge() {
    let a: Vec<[f32; 3]> = (0..1000).map(|k| [k as f32 / 1000.0, 0.3, 0.5]).collect();
    let e = compare_view(&a, &a).unwrap();
    assert_eq!(
        (e.de_mean, e.de_max, e.de_var, e.count),
        (0.0, 0.0, 0.0, 1000)
    );
    let b: Vec<[f32; 3]> = a.iter().map(|v| [v[0], v[1] * 0.5, v[2]]).collect();
    let e = compare_view(&a, &b).unwrap();
    let direct: Vec<f64> = a
        .iter()
        .zip(&b)
        .map(|(x, y)| delta_e76(rgb_to_lab(*x), rgb_to_lab(*y)))
        .collect();
    let mean = direct.iter().sum::<f64>() / 1000.0;
    let var = direct.iter().map(|d| (d - mean).powi(2)).sum::<f64>() / 1000.0;
    let max = direct.iter().cloned().fold(0.0, f64::max);
    assert!((e.de_mean - mean).abs() < 1e-9 && (e.de_var - var).abs() < 1e-9);
    assert_eq!(e.de_max, max);
    let mut half = compare_view(&a[..400], &b[..400]).unwrap();
    half.merge(&compare_view(&a[400..], &b[400..]).unwrap());
    assert_eq!(half.count, 1000);
    assert!((half.de_mean - mean).abs() < 1e-9 && (half.de_var - var).abs() < 1e-9);
    let mut empty = ViewError::empty();
    empty.merge(&e);
    assert_eq!(empty.count, e.count);
    // Masked: only the defined values count.
    let mask: Vec<bool> = (0..1000).map(|k| k < 10).collect();
    let m = compare_masked(&a, &b, Some(&mask)).unwrap();
    assert_eq!(m.count, 10);
    assert!(matches!(
        compare_view(&a, &b[..10]),
        Err(SynthError::Length { .. })
    ));
}

/// On a flat plane the VDIM is the identity, so reconstruction returns the Flat-BTF
/// (M = N) and reproduces the reference exactly.
#[test]
fn reconstruct_on_a_flat_plane_reproduces_the_reference() {
    let (mesh, uv) = plane(4, 0.0);
    let scene = Scene::new(&mesh, lambert([0.4, 0.5, 0.6])).unwrap();
    let n = 16;
    let gi = geometry_image(&mesh, &uv, [0.4, 0.5, 0.6], n);
    let lights = [deg(30.0, 0.0), deg(70.0, 120.0)];
    let v = deg(40.0, 60.0);
    let builder = FlatBtfBuilder::new(&scene, &gi, &lights).unwrap();
    let flat = builder.view(v).unwrap();
    assert!(flat.mask.iter().all(|d| *d));
    let filled = builder.fill(&flat, &PushPull::default());
    let vdim = vdim_view(&scene, &uv, v, &VdimParams::new(n, 1)).unwrap();
    let recon = reconstruct(&filled, n, &vdim, n, lights.len()).unwrap();
    let reference = reference_view(
        &scene,
        v,
        &lights,
        &ReferenceParams {
            resolution: n,
            ..Default::default()
        },
    )
    .unwrap();
    let e = compare_view(&reference.values, &recon).unwrap();
    assert!(e.de_max < 1e-3, "{e:?}");
    assert_eq!(e.count, (2 * n * n) as u64);
    assert!(matches!(
        reconstruct(&filled[1..], n, &vdim, n, lights.len()),
        Err(SynthError::Length { .. })
    ));
    assert!(matches!(
        reconstruct(&filled, n, &vdim, n + 1, lights.len()),
        Err(SynthError::Length { .. })
    ));
}

/// The one-texel path of the Flat-BTF builder gives the values of the whole-view path
/// (Button at mesh resolution 24: overhangs, Phong, cast shadows).
#[test]
fn flat_builder_texel_matches_the_view() {
    let tile = btf_meso::models::build(Model::Button, &ModelParams::new(24, 3)).unwrap();
    let scene = Scene::new(&tile.mesh, tile.material.clone()).unwrap();
    let param = btf_param::mvc::mean_value(&tile.mesh).unwrap();
    let m = 32;
    let gi =
        btf_param::geometry_image::geometry_image(&tile.mesh, &param, &tile.material.albedo, m, 1)
            .unwrap();
    let lights = [deg(0.0, 0.0), deg(60.0, 30.0), deg(75.0, 200.0)];
    let builder = FlatBtfBuilder::new(&scene, &gi, &lights).unwrap();
    let (mut agree, mut total, mut defined) = (0, 0, 0);
    for v in [deg(0.0, 0.0), deg(45.0, 120.0), deg(75.0, 300.0)] {
        let data = builder.view(v).unwrap();
        for k in 0..m * m {
            let (d, values) = builder.texel(v, k).unwrap();
            total += 1;
            if d == data.mask[k] {
                agree += 1;
            }
            if d && data.mask[k] {
                defined += 1;
                for (li, val) in values.iter().enumerate() {
                    let w = data.values[li * m * m + k];
                    for c in 0..3 {
                        assert!(
                            (val[c] - w[c]).abs() <= 1e-5 * (1.0 + w[c].abs()),
                            "{val:?} {w:?}"
                        );
                    }
                }
            }
        }
    }
    assert!(agree as f64 >= 0.995 * total as f64, "{agree}/{total}");
    assert!(defined > total / 2, "{defined}/{total}");
}
