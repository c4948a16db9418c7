//! Tests of the fast paths: rasterized height maps, the shadow-map (FAST) visibility mode
//! against exact shadows, and the cached-Lab comparison.

use btf_core::Direction;
use glam::DVec3;

use crate::Scene;
use crate::parallel::ParallelCaster;
use crate::pipeline::{compare_lab, compare_masked, compare_view, lab_view};
use crate::test_scenes::{exact_and_shadow_mapped, lambert, plateau, thin_plate};

fn deg(t: f64, p: f64) -> Direction {
    Direction::from_degrees(t, p)
}

#[test]
fn rasterized_heights_equal_one_exact_ray_per_texel() {
    let meshes = [plateau(0.2).0, thin_plate(0.3, 0.1)];
    for mesh in &meshes {
        let scene = Scene::new(mesh, lambert([1.0; 3])).unwrap();
        let tracer = scene.tracer();
        for d in [deg(0.0, 0.0), deg(35.0, 20.0), deg(70.0, 200.0)] {
            let dir = DVec3::from_array(d.to_vec());
            let caster = ParallelCaster::new(tracer, dir);
            let m = 64;
            let h = caster.heights(tracer, m);
            let mut differ = 0;
            for b in 0..m {
                for a in 0..m {
                    let x = (a as f64 + 0.5) / m as f64;
                    let y = (b as f64 + 0.5) / m as f64;
                    let z = caster
                        .first_hit(tracer, x, y)
                        .map_or(f32::NEG_INFINITY, |hit| hit.local_position[2] as f32);
                    let r = h[b * m + a];
                    if !(r == z || (r - z).abs() < 1e-5) {
                        differ += 1;
                    }
                }
            }
            // Only ties on the vertical walls' edges may differ.
            assert!(differ * 100 <= m * m, "{differ} of {} texels differ", m * m);
        }
    }
}

#[test]
fn fast_visibility_delta_e_is_small_on_a_box_scene() {
    let (mesh, _) = plateau(0.15);
    let scene = Scene::new(&mesh, lambert([0.6, 0.5, 0.4])).unwrap();
    let views = [deg(0.0, 0.0), deg(30.0, 45.0), deg(60.0, 200.0)];
    let lights = [
        deg(15.0, 0.0),
        deg(45.0, 120.0),
        deg(60.0, 300.0),
        deg(75.0, 30.0),
    ];
    let (a, b) = exact_and_shadow_mapped(&scene, &views, &lights, 48, 192);
    let e = compare_view(&a, &b).unwrap();
    eprintln!(
        "fast vs exact: dE mean {:.4} max {:.2} over {}",
        e.de_mean, e.de_max, e.count
    );
    // Shadows are blurred by about one map texel: a thin band of shadow edges differs.
    assert!(e.de_mean < 1.0, "mean dE {}", e.de_mean);
    let differ = a.iter().zip(&b).filter(|(x, y)| x != y).count();
    assert!(
        differ * 50 < a.len(),
        "{differ} of {} values differ",
        a.len()
    );
    // The fast mode really is another visibility (the box casts shadows the map resolves
    // differently at their edges), and it changes visibility only: one sample per texel and no
    // indirect light, so a value that differs is lit in one mode and black in the other.
    assert!(
        differ > 0,
        "the shadow-map mode rendered exactly the exact mode"
    );
    let black = |x: &[f32; 3]| x.iter().all(|&c| c == 0.0);
    let not_visibility = a
        .iter()
        .zip(&b)
        .filter(|(x, y)| x != y && !black(x) && !black(y))
        .count();
    assert_eq!(
        not_visibility, 0,
        "{not_visibility} values differ between the modes with both lit"
    );
}

#[test]
fn cached_lab_comparison_equals_the_direct_one() {
    let mut s = 12345u64;
    let mut rnd = || {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (s >> 40) as f32 / (1u64 << 24) as f32 * 1.5
    };
    let n = 10_000;
    let a: Vec<[f32; 3]> = (0..n).map(|_| [rnd(), rnd(), rnd()]).collect();
    let b: Vec<[f32; 3]> = a.iter().map(|c| c.map(|x| x * 0.9 + 0.01)).collect();
    let mask: Vec<bool> = (0..n).map(|k| k % 3 != 0).collect();
    let lab = lab_view(&a);
    for d in [None, Some(mask.as_slice())] {
        let x = compare_masked(&a, &b, d).unwrap();
        let y = compare_lab(&lab, &b, d).unwrap();
        assert_eq!(x.count, y.count);
        // The cached Lab is f32: equal to the f64 path within its rounding.
        assert!((x.de_mean - y.de_mean).abs() < 1e-5, "{x:?} vs {y:?}");
        assert!((x.de_max - y.de_max).abs() < 1e-4, "{x:?} vs {y:?}");
        // Two-pass chunk statistics equal Welford's pushes up to rounding.
        let welford: btf_core::RunningStats = a
            .iter()
            .zip(&b)
            .zip(0..n)
            .filter(|(_, k)| d.is_none_or(|m| m[*k]))
            .map(|((p, q), _)| {
                btf_core::delta_e76(btf_core::rgb_to_lab(*p), btf_core::rgb_to_lab(*q))
            })
            .collect();
        assert!((welford.mean() - x.de_mean).abs() < 1e-12 * welford.mean());
        assert!((welford.variance() - x.de_var).abs() < 1e-9 * welford.variance());
    }
    assert!(compare_lab(&lab[1..], &b, None).is_err());
}
