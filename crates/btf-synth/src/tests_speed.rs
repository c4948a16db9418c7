//! Tests of the speed paths against the loops they replaced: the light-tiled direct-light
//! kernel (reference and Flat-BTF), the shadow-map block lookup and the shared-mask
//! push-pull plan.

use btf_core::{Direction, Filler, ImageMask, PushPull};
use btf_meso::{Brdf, Material, Model, ModelParams};
use glam::DVec3;

use crate::Scene;
use crate::fill_view::PushPullPlan;
use crate::flat::FlatBtfBuilder;
use crate::reference::{
    LightVisibility, ReferenceData, ReferenceParams, Visibility, reference_view,
    reference_view_into, render_view, view_key,
};
use crate::shadow_map::ShadowMap;
use crate::test_scenes::{geometry_image, plateau};

fn deg(t: f64, p: f64) -> Direction {
    Direction::from_degrees(t, p)
}

fn views() -> Vec<Direction> {
    vec![
        deg(0.0, 0.0),
        deg(30.0, 45.0),
        deg(60.0, 200.0),
        deg(75.0, 310.0),
    ]
}

fn lights() -> Vec<Direction> {
    vec![
        deg(0.0, 0.0),
        deg(20.0, 100.0),
        deg(45.0, 120.0),
        deg(60.0, 300.0),
        deg(80.0, 30.0),
        deg(35.0, 200.0),
    ]
}

/// The largest absolute difference of two value arrays (same length asserted).
fn max_diff(a: &[[f32; 3]], b: &[[f32; 3]]) -> f32 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .flat_map(|(x, y)| (0..3).map(move |c| (x[c] - y[c]).abs()))
        .fold(0.0, f32::max)
}

/// How many values of `a` differ from `b` by more than f32 rounding of the f32 kernel
/// (1e-5 relative to max(1, |b|)), and the largest such relative difference of the others.
fn f32_mismatches(a: &[[f32; 3]], b: &[[f32; 3]]) -> (usize, f32) {
    assert_eq!(a.len(), b.len());
    let mut count = 0;
    let mut worst = 0.0f32;
    for (x, y) in a.iter().zip(b) {
        let rel = (0..3)
            .map(|c| (x[c] - y[c]).abs() / y[c].abs().max(1.0))
            .fold(0.0, f32::max);
        if rel > 1e-5 {
            count += 1;
        } else {
            worst = worst.max(rel);
        }
    }
    (count, worst)
}

#[test]
fn reference_kernel_equals_the_per_pair_loop() {
    // A small Button (smooth normals, overhangs, Phong with an integer exponent) and a
    // plateau with a non-integer Phong exponent (powf path).
    let button = btf_meso::models::build(Model::Button, &ModelParams::new(16, 3)).unwrap();
    let (box_mesh, _) = plateau(0.2);
    let box_material = phong_grey_blue(12.5);
    let scenes = [
        Scene::new(&button.mesh, button.material.clone()).unwrap(),
        Scene::new(&box_mesh, box_material).unwrap(),
    ];
    let lights = lights();
    let lvec: Vec<DVec3> = lights
        .iter()
        .map(|l| DVec3::from_array(l.to_vec()))
        .collect();
    let mut lit_values = 0;
    for scene in &scenes {
        for visibility in [Visibility::Exact, Visibility::ShadowMap { resolution: 96 }] {
            for spp in [1, 2] {
                let params = ReferenceParams {
                    resolution: 20,
                    samples_per_axis: spp,
                    visibility,
                };
                let vis = LightVisibility::new(scene, &lvec, &params);
                // One reused buffer across views, as the streaming callers do.
                let mut fast = ReferenceData {
                    values: Vec::new(),
                    invisible_samples: 0,
                };
                for v in views() {
                    reference_view_into(scene, v, &lights, &params, &mut fast).unwrap();
                    let old = render_view(scene, v, &lvec, &params, &vis);
                    // The f32 kernel against the f64 per-pair loop: f32 rounding, and with
                    // shadow maps a few f32 feet or depths on the other side of a texel edge
                    // or of the bias (this box scene has its edges on exact map texel
                    // edges: 0.2 % of the values flip, the same ground points in every view).
                    let (count, worst) = f32_mismatches(&fast.values, &old.values);
                    let allowed = match visibility {
                        Visibility::Exact => 0,
                        Visibility::ShadowMap { .. } => fast.values.len() / 100,
                    };
                    assert!(
                        count <= allowed,
                        "{visibility:?} spp {spp}: {count} values differ (worst of the others {worst})"
                    );
                    assert_eq!(fast.invisible_samples, old.invisible_samples);
                    lit_values += old.values.iter().filter(|c| c[0] > 0.0).count();
                    assert_eq!(reference_view(scene, v, &lights, &params).unwrap(), fast);
                }
            }
        }
    }
    // The comparison is not vacuous: most values are lit.
    assert!(lit_values > 10_000, "{lit_values}");
}

#[test]
fn flat_kernel_equals_the_per_pair_loop() {
    let (mesh, uv) = plateau(0.2);
    let material = phong_grey_blue(20.0);
    let scene = Scene::new(&mesh, material).unwrap();
    let gi = geometry_image(&mesh, &uv, [0.4, 0.5, 0.6], 24);
    let builder = FlatBtfBuilder::new(&scene, &gi, &lights()).unwrap();
    let mut reused = builder.view(views()[0]).unwrap();
    let mut filled_holes = 0;
    for v in views() {
        let fast = builder.view(v).unwrap();
        let old = builder.view_keyed_pairs(v, view_key(v));
        assert_eq!(fast.mask, old.mask);
        let (count, worst) = f32_mismatches(&fast.values, &old.values);
        assert_eq!(count, 0, "values differ (worst {worst})");
        assert!(old.values.iter().filter(|c| c[0] > 0.0).count() > 500);
        builder.view_into(v, &mut reused).unwrap();
        assert_eq!(reused, fast);
        // The shared-mask fill equals the per-image btf-core fill.
        let pp = PushPull::default();
        let a = builder.fill(&fast, &pp);
        let b = builder.fill_push_pull(&fast, &pp);
        let d = max_diff(&a, &b);
        assert!(d <= 1e-6, "fills differ by {d}");
        filled_holes += a.iter().zip(&fast.values).filter(|(x, y)| x != y).count();
    }
    // The oblique views have holes (texels hidden by the box), which the fill changed.
    assert!(filled_holes > 100, "{filled_holes}");
}

#[test]
fn shadow_map_lane_lookup_agrees_with_the_f64_point_test() {
    let button = btf_meso::models::build(Model::Button, &ModelParams::new(16, 5)).unwrap();
    let scene = Scene::new(&button.mesh, button.material.clone()).unwrap();
    let v = DVec3::from_array(deg(40.0, 70.0).to_vec());
    let points = crate::reference::primaries(&scene, v, 40, 1);
    let samples: Vec<crate::direct::Sample> = points
        .iter()
        .map(|p| crate::direct::Sample::new(p.as_ref(), v))
        .collect();
    let mut lanes = crate::lanes::Lanes::default();
    lanes.fill_from(&samples);
    let ln = lanes.slice(0..samples.len());
    let (mut lit, mut shadowed, mut differ, mut tested) = (0, 0, 0, 0);
    let mut idx = Vec::new();
    for l in lights() {
        let l = DVec3::from_array(l.to_vec());
        let map = scene.shadow_map(l, 64);
        let mut code = vec![0.0f32; samples.len()];
        map.code_lanes(&ln, &mut idx, &mut code);
        let param = map.lane_params();
        for (k, p) in points.iter().enumerate() {
            let Some(p) = p else { continue };
            let gl = p.geometric_normal.dot(l);
            let expected = map.lit_full(p);
            assert_eq!(map.lit(p), expected);
            if gl <= 0.0 {
                continue;
            }
            let z = ln.p[2][k];
            let got = ShadowMap::lit_from_code(code[k], gl as f32, z, ln.ng[2][k], param);
            assert!(got == 0.0 || got == 1.0);
            tested += 1;
            differ += usize::from((got == 1.0) != expected);
            lit += usize::from(expected);
            shadowed += usize::from(!expected);
        }
    }
    assert!(lit > 1000 && shadowed > 50, "lit {lit} shadowed {shadowed}");
    // f32 feet and depths may move a lookup across a texel edge or the bias: rarely.
    assert!(
        differ * 1000 <= tested,
        "{differ} of {tested} lookups differ"
    );
}

/// A deterministic pseudo-random sequence in [0, 1) (btf-core's SplitMix64).
fn lcg(seed: u64) -> impl FnMut() -> f32 {
    let mut rng = btf_core::rng::SplitMix64::new(seed);
    move || rng.uniform() as f32
}

#[test]
fn push_pull_plan_equals_btf_core_push_pull_on_random_masks() {
    let mut rnd = lcg(99);
    let mut compared = 0usize;
    for (w, h) in [(1, 1), (5, 3), (16, 16), (17, 9), (33, 40), (64, 64)] {
        for density in [0.02f32, 0.3, 0.7, 0.97] {
            let defined: Vec<bool> = (0..w * h).map(|_| rnd() < density).collect();
            if !defined.iter().any(|d| *d) {
                continue;
            }
            let mask = ImageMask::from_bools(w, h, &defined).unwrap();
            for filler in [
                PushPull::default(),
                PushPull::new(false, None),
                PushPull::new(true, Some(2)),
                PushPull::new(false, Some(0)),
            ] {
                let plan = PushPullPlan::new(&filler, w, h, &defined).unwrap();
                let lights = 3;
                let values: Vec<[f32; 3]> = (0..lights * w * h)
                    .map(|i| {
                        if defined[i % (w * h)] {
                            [rnd() * 2.0, rnd(), rnd() * 0.5]
                        } else {
                            [0.0; 3]
                        }
                    })
                    .collect();
                let mut ours = values.clone();
                plan.fill_slices(&mut ours).unwrap();
                for (li, slice) in values.chunks(w * h).enumerate() {
                    let mut theirs = slice.to_vec();
                    filler.fill_slice(w, h, &mut theirs, &mask).unwrap();
                    let d = max_diff(&theirs, &ours[li * w * h..(li + 1) * w * h]);
                    assert!(d <= 1e-6, "{w}x{h} {density} {filler:?}: differ by {d}");
                    compared += theirs.len();
                }
            }
        }
    }
    assert!(compared > 50_000, "{compared}");
    // Errors: no defined texel, wrong lengths, a non-finite defined value (slice unchanged).
    assert!(PushPullPlan::new(&PushPull::default(), 4, 4, &[false; 16]).is_err());
    assert!(PushPullPlan::new(&PushPull::default(), 4, 4, &[true; 15]).is_err());
    let mut defined = [false; 16];
    defined[3] = true;
    let plan = PushPullPlan::new(&PushPull::default(), 4, 4, &defined).unwrap();
    let mut bad = vec![[0.0f32; 3]; 16];
    bad[3] = [f32::NAN, 0.0, 0.0];
    let copy = bad.clone();
    assert!(plan.fill_slice(&mut bad, &mut Vec::new()).is_err());
    assert!(
        bad.iter()
            .zip(&copy)
            .all(|(a, b)| a[1] == b[1] && a[2] == b[2])
    );
    assert!(plan.fill_slices(&mut vec![[0.0f32; 3]; 17]).is_err());
    // One defined texel: every hole gets its value (a convex combination of one value).
    let mut one = vec![[0.0f32; 3]; 16];
    one[3] = [0.25, 0.5, 0.75];
    plan.fill_slice(&mut one, &mut Vec::new()).unwrap();
    assert!(
        one.iter()
            .all(|c| (c[0] - 0.25).abs() < 1e-6 && (c[2] - 0.75).abs() < 1e-6)
    );
}

/// A constant (0.4, 0.5, 0.6) albedo with a Phong lobe of k_s 0.3 and `exponent`.
fn phong_grey_blue(exponent: f32) -> Material {
    Material {
        albedo: btf_meso::Albedo::Constant([0.4, 0.5, 0.6]),
        brdf: Brdf::Phong {
            ks: [0.3; 3],
            exponent,
        },
    }
}
