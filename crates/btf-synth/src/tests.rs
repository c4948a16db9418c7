//! Closed-form and invariant tests of the synthesis stage.

use btf_core::Direction;
use btf_meso::{Albedo, Brdf, Material, Mesh};
use glam::DVec3;

use crate::flat::flat_btf;
use crate::packed::PackedVdim;
use crate::reconstruct::{reconstruct_view, sample_periodic};
use crate::reference::{ReferenceParams, Visibility, reference_btf, reference_btf_all};
use crate::test_scenes::{
    BOX_HI, BOX_LO, exact_and_shadow_mapped, geometry_image, lambert, lambert_plateau, plane,
    plateau, thin_plate,
};
use crate::vdim::{VdimEncoding, VdimParams, vdim_view};
use crate::{Indirect, Scene, SynthError};

fn deg(t: f64, p: f64) -> Direction {
    Direction::from_degrees(t, p)
}

fn vecd(d: Direction) -> DVec3 {
    DVec3::from_array(d.to_vec())
}

/// Analytic first hit (global point) of the reference ray of (x, y) for view v on the
/// periodic plateau of height h.
fn box_first_hit(x: f64, y: f64, v: DVec3, h: f64) -> [f64; 3] {
    let big = (h + 1.0) / v.z;
    let o = DVec3::new(x, y, 0.0) + v * big;
    let d = -v;
    let mut best = big; // the floor z = 0 at t = big
    for oy in -3..=3 {
        for ox in -3..=3 {
            let lo = DVec3::new(ox as f64 + BOX_LO, oy as f64 + BOX_LO, 0.0);
            let hi = DVec3::new(ox as f64 + BOX_HI, oy as f64 + BOX_HI, h);
            let (mut t0, mut t1) = (0.0f64, f64::INFINITY);
            for k in 0..3 {
                if d[k].abs() < 1e-15 {
                    if o[k] < lo[k] || o[k] > hi[k] {
                        t0 = f64::INFINITY;
                    }
                    continue;
                }
                let a = (lo[k] - o[k]) / d[k];
                let b = (hi[k] - o[k]) / d[k];
                t0 = t0.max(a.min(b));
                t1 = t1.min(a.max(b));
            }
            if t0 <= t1 && t0 < best {
                best = t0;
            }
        }
    }
    (o + d * best).to_array()
}

#[test]
fn acne_flat_plane_lit_at_grazing_angles_is_unshadowed() {
    for z in [0.0, 0.3] {
        let (mesh, uv) = plane(4, z);
        let scene = Scene::new(&mesh, lambert([1.0; 3])).unwrap();
        let gi = geometry_image(&mesh, &uv, [1.0; 3], 32);
        for light in [
            deg(89.0, 0.0),
            deg(89.0, 37.0),
            deg(89.9, 200.0),
            deg(89.9, 45.0),
        ] {
            let l = vecd(light);
            let mut shadowed = 0;
            for k in 0..gi.resolution * gi.resolution {
                if !scene
                    .tracer()
                    .sees(gi.position[k], gi.triangle[k], l.to_array())
                {
                    shadowed += 1;
                }
            }
            assert_eq!(shadowed, 0, "plane z={z} light {light:?}");
        }
        // Shadow rays from vertices and edges (shared by several triangles) too.
        for (ti, t) in mesh.triangles.iter().enumerate() {
            for &vi in t {
                assert!(scene.tracer().sees(
                    mesh.positions[vi as usize],
                    ti as u32,
                    vecd(deg(89.9, 135.0)).to_array()
                ));
            }
        }
    }
}

#[test]
fn thin_plate_shadows_the_plane_and_is_not_lit_from_below() {
    for thickness in [1e-3, 1e-4] {
        let mesh = thin_plate(0.1, thickness);
        let scene = Scene::new(&mesh, lambert([1.0; 3])).unwrap();
        let zenith = DVec3::Z;
        let n = 24;
        for j in 0..n {
            for i in 0..n {
                let x = BOX_LO + 0.001 + (BOX_HI - BOX_LO - 0.002) * (i as f64 + 0.5) / n as f64;
                let y = BOX_LO + 0.001 + (BOX_HI - BOX_LO - 0.002) * (j as f64 + 0.5) / n as f64;
                // Floor under the plate: triangle of the plane containing (x, y).
                let floor_tri = (0..8u32)
                    .find(|&t| {
                        let tri = mesh.triangles[t as usize];
                        let [a, b, c] = tri.map(|v| mesh.positions[v as usize]);
                        let s = |p: [f64; 3], q: [f64; 3]| {
                            (q[0] - p[0]) * (y - p[1]) - (q[1] - p[1]) * (x - p[0])
                        };
                        s(a, b) >= 0.0 && s(b, c) >= 0.0 && s(c, a) >= 0.0
                    })
                    .unwrap();
                assert!(
                    !scene
                        .tracer()
                        .sees([x, y, 0.0], floor_tri, zenith.to_array()),
                    "leak at ({x}, {y})"
                );
                // Plate bottom (triangles 10, 11) faces down: not lit from the zenith.
                assert!(!scene.tracer().sees([x, y, 0.1], 10, zenith.to_array()));
                // Plate top (triangles 8, 9) is lit.
                assert!(
                    scene
                        .tracer()
                        .sees([x, y, 0.1 + thickness], 8, zenith.to_array())
                );
            }
        }
    }
}

#[test]
fn ray_through_periodic_copies_hits_the_right_cell() {
    let h = 0.1;
    let (mesh, _) = plateau(h);
    let scene = Scene::new(&mesh, lambert([1.0; 3])).unwrap();
    let tan75 = 75f64.to_radians().tan();
    // Towards +x from x = 0.9: the top of copy (1, 0) at x = 0.9 + h tan 75°.
    let hit = scene
        .tracer()
        .reference_ray(0.9, 0.5, deg(75.0, 0.0).to_vec())
        .unwrap();
    assert_eq!(hit.cell, [1, 0]);
    let p = hit.position();
    assert!(
        (p[0] - (0.9 + h * tan75)).abs() < 1e-6 && (p[2] - h).abs() < 1e-6,
        "{p:?}"
    );
    assert!((hit.local_position[0] - (h * tan75 - 0.1)).abs() < 1e-6);
    // Towards -x from x = 0.1: the top of copy (-1, 0).
    let hit = scene
        .tracer()
        .reference_ray(0.1, 0.5, deg(75.0, 180.0).to_vec())
        .unwrap();
    assert_eq!(hit.cell, [-1, 0]);
    assert!((hit.position()[0] - (0.1 - h * tan75)).abs() < 1e-6);
    // At 85° the ray passes above the top of copy (1, 0) and meets its far wall x = 1.75.
    let hit = scene
        .tracer()
        .reference_ray(0.98, 0.5, deg(85.0, 0.0).to_vec())
        .unwrap();
    let p = hit.position();
    let z = (1.75 - 0.98) / 85f64.to_radians().tan();
    assert!(
        z < h && hit.cell == [1, 0] && (p[0] - 1.75).abs() < 1e-6 && (p[2] - z).abs() < 1e-6,
        "{p:?}"
    );
    // Diagonal, two cells away: every hit equals the analytic one.
    for (x, y, v) in [
        (0.95, 0.9, deg(80.0, 45.0)),
        (0.05, 0.02, deg(85.0, 225.0)),
        (0.5, 0.99, deg(88.0, 95.0)),
    ] {
        let hit = scene.tracer().reference_ray(x, y, v.to_vec()).unwrap();
        let e = box_first_hit(x, y, vecd(v), h);
        let p = hit.position();
        for k in 0..3 {
            assert!((p[k] - e[k]).abs() < 1e-5, "{p:?} vs {e:?}");
        }
        let l = hit.local_position;
        assert!((p[0] - l[0] - hit.cell[0] as f64).abs() < 1e-12);
    }
    // Closest-hit and any-hit batch APIs agree.
    let rays: Vec<_> = (0..50)
        .map(|k| crate::trace::RayQuery {
            origin: [k as f64 / 50.0, 0.3, 0.5],
            dir: deg(60.0, 180.0 + k as f64).to_vec().map(|c| -c),
            t_max: f64::INFINITY,
        })
        .collect();
    let hits = scene.tracer().closest_hits(&rays);
    let occ = scene.tracer().occluded_batch(&rays);
    assert!(hits.iter().zip(&occ).all(|(h, o)| h.is_some() == *o));
    assert!(hits.iter().all(|h| h.is_some()));
}

#[test]
fn flat_plane_identity_vdim_and_exact_reconstruction() {
    let (mesh, uv) = plane(3, 0.0);
    let albedo = [0.8, 0.5, 0.2];
    let scene = Scene::new(&mesh, lambert(albedo)).unwrap();
    let n = 16;
    let views = [
        deg(0.0, 0.0),
        deg(30.0, 60.0),
        deg(75.0, 300.0),
        deg(89.0, 10.0),
        deg(89.9, 190.0),
    ];
    let lights = [
        deg(0.0, 0.0),
        deg(45.0, 90.0),
        deg(89.0, 0.0),
        deg(89.9, 270.0),
    ];
    let params = VdimParams::new(n, 2);
    let reference = vdim_view(&scene, &uv, views[0], &params).unwrap();
    let maps: Vec<_> = views
        .iter()
        .map(|v| vdim_view(&scene, &uv, *v, &params).unwrap())
        .collect();
    let mut worst: f64 = 0.0;
    for map in &maps {
        for (k, c) in map.coords.iter().enumerate() {
            let e = [
                ((k % n) as f64 + 0.5) / n as f64,
                ((k / n) as f64 + 0.5) / n as f64,
            ];
            worst = worst.max((c[0] - e[0]).abs()).max((c[1] - e[1]).abs());
            assert!(map.hit[k]);
        }
    }
    assert!(worst < 1e-6, "identity VDIM error {worst}");
    let enc = VdimEncoding::encode(&reference, &maps).unwrap();
    assert!(enc.distance.iter().all(|&d| d < 1e-6));
    // Reference BTF = reconstruction = albedo cos θ_l.
    let rp = ReferenceParams {
        resolution: n,
        samples_per_axis: 2,
        visibility: Visibility::Exact,
    };
    let btf = reference_btf_all(&scene, &views, &lights, &rp).unwrap();
    let gi = geometry_image(&mesh, &uv, albedo, n);
    let mut vi = 0;
    let mut worst_ref: f32 = 0.0;
    let mut worst_rec: f32 = 0.0;
    flat_btf(&scene, &gi, &views, &lights, None, |fv| {
        assert!(fv.mask.iter().all(|&m| m));
        let rec = reconstruct_view(fv.values, fv.resolution, &maps[vi].coords, n).unwrap();
        for (li, l) in lights.iter().enumerate() {
            let cos = l.theta.cos() as f32;
            for k in 0..n * n {
                let r = btf[(vi * lights.len() + li) * n * n + k];
                let c = rec[li * n * n + k];
                for ch in 0..3 {
                    worst_ref = worst_ref.max((r[ch] - albedo[ch] * cos).abs());
                    worst_rec = worst_rec.max((c[ch] - albedo[ch] * cos).abs());
                }
            }
        }
        vi += 1;
        Ok::<(), SynthError>(())
    })
    .unwrap();
    assert_eq!(vi, views.len());
    assert!(
        worst_ref < 1e-6 && worst_rec < 1e-6,
        "reference {worst_ref}, reconstruction {worst_rec}"
    );
}

/// The white Lambertian plateau of height `h` (its UVs and scene) and the VDIM parameters of
/// N = `n`, one ray per texel.
fn plateau_vdim(h: f64, n: usize) -> (Vec<[f64; 2]>, Scene, VdimParams) {
    let (_, uv, scene) = lambert_plateau(h, 1.0);
    (uv, scene, VdimParams::new(n, 1))
}

#[test]
fn plateau_vdim_matches_the_analytic_first_hit() {
    let (h, n) = (0.1, 32);
    let (uv, scene, params) = plateau_vdim(h, n);
    let zen = vdim_view(&scene, &uv, deg(0.0, 0.0), &params).unwrap();
    let mut on_top = 0;
    for v in [
        deg(0.0, 0.0),
        deg(30.0, 0.0),
        deg(45.0, 120.0),
        deg(60.0, 250.0),
        deg(75.0, 33.0),
    ] {
        let map = vdim_view(&scene, &uv, v, &params).unwrap();
        let enc = VdimEncoding::encode(&zen, std::slice::from_ref(&map)).unwrap();
        let vb = vecd(v);
        let tan = v.theta.tan();
        for k in 0..n * n {
            let x = ((k % n) as f64 + 0.5) / n as f64;
            let y = ((k / n) as f64 + 0.5) / n as f64;
            let e = box_first_hit(x, y, vb, h);
            let c = map.coords[k];
            assert!(
                (c[0] - e[0]).abs() < 1e-5 && (c[1] - e[1]).abs() < 1e-5,
                "view {v:?} texel {k}: {c:?} vs {e:?}"
            );
            let d = f64::from(enc.distance[k]);
            if (e[2] - h).abs() < 1e-9 && (x - 0.5).abs() < 0.25 && (y - 0.5).abs() < 0.25 {
                // Reference point and hit both on the top: displacement h tan θ along v̄.
                on_top += 1;
                assert!((d - h * tan).abs() < 1e-5, "d {d} vs {}", h * tan);
                if d > 1e-6 {
                    let dl = enc.delta[k];
                    assert!(
                        (f64::from(dl[0]) - v.phi.cos()).abs() < 1e-4
                            && (f64::from(dl[1]) - v.phi.sin()).abs() < 1e-4
                    );
                }
            }
            if e[2].abs() < 1e-9 {
                assert!(d < 1e-6, "floor hit must have d = 0, got {d}");
            }
            if v.theta == 0.0 {
                assert_eq!(d, 0.0);
            }
        }
    }
    assert!(on_top > 100);
}

#[test]
fn plateau_cast_shadow_has_length_h_tan_theta() {
    let h = 0.1;
    let (mesh, _) = plateau(h);
    let albedo = 0.6f32;
    let scene = Scene::new(&mesh, lambert([albedo; 3])).unwrap();
    let n = 32;
    let rp = ReferenceParams {
        resolution: n,
        samples_per_axis: 1,
        visibility: Visibility::Exact,
    };
    let lights = [deg(45.0, 0.0), deg(60.0, 90.0)];
    let btf = reference_btf_all(&scene, &[deg(0.0, 0.0)], &lights, &rp).unwrap();
    let mut shadowed = [0usize; 2];
    for (li, l) in lights.iter().enumerate() {
        let len = h * l.theta.tan();
        let cos = l.theta.cos() as f32;
        for k in 0..n * n {
            let x = ((k % n) as f64 + 0.5) / n as f64;
            let y = ((k / n) as f64 + 0.5) / n as f64;
            let in_box = |a: f64| a > BOX_LO && a < BOX_HI;
            // The light comes from +x (li 0) or +y (li 1): shadow on the -x / -y side.
            let (along, across) = if li == 0 { (x, y) } else { (y, x) };
            let shadow = !in_box(along) && in_box(across) && along > BOX_LO - len && along < BOX_LO;
            let expect = if shadow { 0.0 } else { albedo * cos };
            let got = btf[li * n * n + k][0];
            assert!(
                (got - expect).abs() < 1e-5,
                "light {li} texel ({x}, {y}): {got} vs {expect}"
            );
            shadowed[li] += usize::from(shadow);
        }
    }
    // 0.1 tan 45° = 3.2 texels (3 texel centres) x 16 rows; 0.1 tan 60° = 5.5 texels (5-6).
    assert_eq!(shadowed[0], 3 * 16);
    assert!(shadowed[1] >= 5 * 16);
}

#[test]
fn grazing_views_and_lights_are_finite_and_masks_consistent() {
    let h = 0.15;
    let (mesh, uv) = plateau(h);
    let brdf = Brdf::Phong {
        ks: [0.5; 3],
        exponent: 200.0,
    };
    let scene = Scene::new(
        &mesh,
        Material {
            albedo: Albedo::Constant([0.7; 3]),
            brdf,
        },
    )
    .unwrap();
    let m = 24;
    let gi = geometry_image(&mesh, &uv, [0.7; 3], m);
    let dirs = [
        deg(89.0, 0.0),
        deg(89.9, 30.0),
        deg(89.0, 225.0),
        deg(60.0, 90.0),
    ];
    let rp = ReferenceParams {
        resolution: 16,
        samples_per_axis: 2,
        visibility: Visibility::Exact,
    };
    let btf = reference_btf_all(&scene, &dirs, &dirs, &rp).unwrap();
    assert!(
        btf.iter()
            .all(|c| c.iter().all(|x| x.is_finite() && *x >= 0.0))
    );
    for d in dirs {
        // With l = v, a defined Flat-BTF value is lit exactly when visible: value > 0 <=> mask.
        flat_btf(&scene, &gi, &[d], &[d], None, |fv| {
            for (k, &vis) in fv.mask.iter().enumerate() {
                let val = fv.values[k];
                assert!(val.iter().all(|x| x.is_finite()));
                if gi.triangle[k] != u32::MAX {
                    assert_eq!(vis, val[0] > 0.0, "texel {k} dir {d:?}");
                }
            }
            Ok::<(), SynthError>(())
        })
        .unwrap();
        let map = vdim_view(&scene, &uv, d, &VdimParams::new(16, 1)).unwrap();
        assert!(map.hit.iter().all(|&x| x));
        assert!(
            map.coords
                .iter()
                .all(|c| c[0].is_finite() && c[1].is_finite())
        );
    }
}

#[test]
fn vdim_interpolation_is_directional_over_azimuth() {
    let (h, n) = (0.05, 16);
    let (uv, scene, params) = plateau_vdim(h, n);
    // grid:4x8@60: rows 0, 20, 40, 60 degrees; the pole row repeated.
    let (p, a, tmax) = (4usize, 8usize, 60.0);
    let grid: Vec<Direction> = (0..p)
        .flat_map(|r| {
            (0..a).map(move |c| {
                deg(
                    r as f64 * tmax / (p - 1) as f64,
                    c as f64 * 360.0 / a as f64,
                )
            })
        })
        .collect();
    let zen = vdim_view(&scene, &uv, deg(0.0, 0.0), &params).unwrap();
    let maps: Vec<_> = grid
        .iter()
        .map(|d| vdim_view(&scene, &uv, *d, &params).unwrap())
        .collect();
    let enc = VdimEncoding::encode(&zen, &maps).unwrap();
    let packed = PackedVdim::pack(&enc, p, a, tmax).unwrap();
    assert_eq!((packed.width, packed.height), (n * (a + 1), n * p));
    // Central texel (on the top, far from the walls).
    let centre = (n / 2) * n + n / 2;
    let (s, t) = (0.5 + 0.5 / n as f64, 0.5 + 0.5 / n as f64);
    // At sampled directions the evaluation returns the stored samples.
    for (vi, d) in grid.iter().enumerate() {
        let e = enc.evaluate(centre, *d);
        let sm = enc.sample(vi, centre);
        assert!((e[0] - sm[0]).abs() < 1e-6 && (e[1] - sm[1]).abs() < 1e-6);
        let g = packed.displacement(s, t, *d);
        let r = enc.reference[centre];
        assert!((r[0] + g[0] - sm[0]).abs() < 1e-6 && (r[1] + g[1] - sm[1]).abs() < 1e-6);
    }
    // Between azimuth samples on a ring the directional interpolation is exact on the top
    // (d constant, δ = v̄), and the packed GPU path agrees to its nlerp approximation.
    for phi in [10.0, 22.5, 100.0, 350.0] {
        let d = deg(40.0, phi);
        let e = enc.evaluate(centre, d);
        let r = enc.reference[centre];
        let ex = h * d.theta.tan();
        let want = [r[0] + ex * d.phi.cos(), r[1] + ex * d.phi.sin()];
        assert!(
            (e[0] - want[0]).abs() < 1e-6 && (e[1] - want[1]).abs() < 1e-6,
            "phi {phi}: {e:?} vs {want:?}"
        );
        let g = packed.displacement(s, t, d);
        assert!(((g[0] * g[0] + g[1] * g[1]).sqrt() - ex).abs() < 1e-6);
        // nlerp vs slerp over a 45° span: angle error below 1°.
        let ang = g[1].atan2(g[0]) - d.phi;
        assert!(crate::vdim::projected_view(d)[0].is_finite());
        assert!(
            ang.sin().abs() < 1f64.to_radians().sin(),
            "phi {phi}: angle error {ang} g {g:?} uv {:?} fp {:?}",
            packed.texture_coords(s, t, d),
            {
                let [u, v] = packed.texture_coords(s, t, d);
                packed.footprint(u, v)
            }
        );
    }
    // Linear in θ between rings: at 30° (between 20° and 40°), d is the mean of the ring values.
    let d = enc.interpolate(centre, deg(30.0, 0.0)).0;
    let want = 0.5 * h * (20f64.to_radians().tan() + 40f64.to_radians().tan());
    assert!((d - want).abs() < 1e-6);
    // The bilinear footprint never leaves the texel's block.
    for (bi, bj) in [(0usize, 0usize), (n - 1, n - 1), (3, 7)] {
        let (s, t) = (
            (bi as f64 + 0.999) / n as f64,
            (bj as f64 + 0.001) / n as f64,
        );
        for d in [
            deg(0.0, 0.0),
            deg(60.0, 359.999),
            deg(89.0, 180.0),
            deg(60.0, 0.0),
            deg(35.0, 44.0),
        ] {
            let [u, v] = packed.texture_coords(s, t, d);
            for ((x, y), w) in packed.footprint(u, v) {
                if w > 0.0 {
                    assert!(
                        x / (a + 1) == bi && y / p == bj,
                        "block ({bi},{bj}) dir {d:?} reads ({x},{y})"
                    );
                }
            }
        }
    }
}

#[test]
fn periodic_bilinear_wraps_across_the_seam() {
    let m = 4;
    let img: Vec<[f32; 3]> = (0..m * m).map(|k| [k as f32, 0.0, 1.0]).collect();
    // s = 1.0 lies halfway between the last column (centre 7/8) and the first (centre 1/8 + 1).
    let v = sample_periodic(&img, m, 1.0, 0.125);
    assert!((v[0] - 0.5 * (3.0 + 0.0)).abs() < 1e-6);
    // Unwrapped coordinates: s + 1 samples the same as s.
    let a = sample_periodic(&img, m, 0.3, 0.7);
    let b = sample_periodic(&img, m, 1.3, -0.3);
    assert_eq!(a, b);
    // Texel centres are exact.
    assert_eq!(sample_periodic(&img, m, 2.5 / 4.0, 1.5 / 4.0)[0], 6.0);
}

#[test]
fn shadow_map_agrees_with_exact_shadows() {
    let h = 0.1;
    let (mesh, _) = plateau(h);
    let scene = Scene::new(&mesh, lambert([1.0; 3])).unwrap();
    let n = 32;
    let views = [deg(0.0, 0.0), deg(45.0, 200.0)];
    let lights = [deg(30.0, 0.0), deg(60.0, 135.0), deg(75.0, 270.0)];
    let (a, b) = exact_and_shadow_mapped(&scene, &views, &lights, n, 128);
    let differ = a
        .iter()
        .zip(&b)
        .filter(|(x, y)| (x[0] - y[0]).abs() > 1e-5)
        .count();
    let frac = differ as f64 / a.len() as f64;
    eprintln!("shadow-map mismatch fraction {frac}");
    assert!(frac < 0.03, "shadow-map mismatch fraction {frac}");
}

#[test]
fn indirect_bounces_add_light_only_where_geometry_reflects() {
    // Flat plane: nothing to bounce off, indirect = 0 exactly.
    let (mesh, _) = plane(2, 0.0);
    let ind = Indirect {
        bounces: 2,
        samples: 4,
        seed: 7,
    };
    let scene = Scene::new(&mesh, lambert([0.8; 3]))
        .unwrap()
        .with_indirect(ind)
        .unwrap();
    let rp = ReferenceParams {
        resolution: 8,
        samples_per_axis: 1,
        visibility: Visibility::Exact,
    };
    let v = reference_btf_all(&scene, &[deg(20.0, 0.0)], &[deg(40.0, 0.0)], &rp).unwrap();
    assert!(
        v.iter()
            .all(|c| (c[0] - 0.8 * 40f32.to_radians().cos()).abs() < 1e-6)
    );
    // Plateau: the shadowed floor next to a lit wall receives indirect light; deterministic.
    let (mesh, _) = plateau(0.2);
    let direct = Scene::new(&mesh, lambert([0.8; 3])).unwrap();
    let bounced = direct
        .clone()
        .with_indirect(Indirect {
            bounces: 1,
            samples: 16,
            seed: 3,
        })
        .unwrap();
    let views = [deg(0.0, 0.0)];
    let lights = [deg(60.0, 180.0)];
    let d = reference_btf_all(&direct, &views, &lights, &rp).unwrap();
    let b1 = reference_btf_all(&bounced, &views, &lights, &rp).unwrap();
    let b2 = reference_btf_all(&bounced, &views, &lights, &rp).unwrap();
    assert_eq!(b1, b2);
    assert!(d.iter().zip(&b1).all(|(x, y)| y[0] >= x[0] - 1e-6));
    let gain: f32 = d.iter().zip(&b1).map(|(x, y)| y[0] - x[0]).sum();
    assert!(gain > 0.0);
    assert!(
        Scene::new(&mesh, lambert([0.8; 3]))
            .unwrap()
            .with_indirect(Indirect {
                bounces: 1,
                samples: 0,
                seed: 0
            })
            .is_err()
    );
}

#[test]
fn flat_btf_hole_filling_and_streaming() {
    let (mesh, uv, scene) = lambert_plateau(0.1, 0.5);
    let m = 32;
    let gi = geometry_image(&mesh, &uv, [0.5; 3], m);
    // A filler that writes the mean of the defined values into the holes.
    let fill = |img: &mut [[f32; 3]], def: &[bool], _m: usize| {
        let (sum, cnt) = img
            .iter()
            .zip(def)
            .filter(|p| *p.1)
            .fold((0.0f32, 0usize), |a, p| (a.0 + p.0[0], a.1 + 1));
        let mean = sum / cnt.max(1) as f32;
        for (v, d) in img.iter_mut().zip(def) {
            if !d {
                *v = [mean; 3];
            }
        }
    };
    let views = [deg(60.0, 0.0), deg(0.0, 0.0)];
    let mut holes = Vec::new();
    flat_btf(&scene, &gi, &views, &[deg(0.0, 0.0)], Some(&fill), |fv| {
        assert!(fv.filled);
        let h = fv.mask.iter().filter(|&&x| !x).count();
        holes.push(h);
        for (k, v) in fv.values.iter().enumerate() {
            if !fv.mask[k] {
                assert!(v[0] > 0.4);
            }
        }
        Ok::<(), SynthError>(())
    })
    .unwrap();
    // From 60° at azimuth 0 the floor strip in front of the -x... hidden behind the box:
    // 0.1 tan 60° = 0.173 = 5.5 texels deep x 16 rows.
    assert!(holes[0] >= 5 * 16 && holes[0] <= 6 * 16, "{holes:?}");
    assert_eq!(holes[1], 0);
    // btf-core's periodic push-pull through the adapter: holes get values within the range
    // of the defined ones (here 0 in shadow ... 0.5 lit), defined texels unchanged.
    let pp = btf_core::fill::PushPull::default();
    let filler = |v: &mut [[f32; 3]], d: &[bool], m: usize| crate::flat::fill_with(&pp, v, d, m);
    let mut unfilled = Vec::new();
    flat_btf(&scene, &gi, &views[..1], &[deg(30.0, 180.0)], None, |fv| {
        unfilled = fv.values.to_vec();
        Ok::<(), SynthError>(())
    })
    .unwrap();
    flat_btf(
        &scene,
        &gi,
        &views[..1],
        &[deg(30.0, 180.0)],
        Some(&filler),
        |fv| {
            let mut filled_holes = 0;
            for (k, v) in fv.values.iter().enumerate() {
                if fv.mask[k] {
                    assert_eq!(*v, unfilled[k]);
                } else {
                    assert!(v[0] >= 0.0 && v[0] <= 0.5 + 1e-6);
                    filled_holes += usize::from(v[0] > 0.0);
                }
            }
            assert!(filled_holes > 0);
            Ok::<(), SynthError>(())
        },
    )
    .unwrap();
    // A failing consumer stops the stream with a typed error naming the view.
    let err = flat_btf(&scene, &gi, &views, &[deg(0.0, 0.0)], None, |fv| {
        if fv.view == 1 {
            Err("disk full")
        } else {
            Ok(())
        }
    })
    .unwrap_err();
    assert_eq!(
        err,
        SynthError::Consumer {
            view: 1,
            message: "disk full".into()
        }
    );
    // Reference streaming yields views in order, one block of lights x N x N each.
    let mut seen = Vec::new();
    reference_btf(
        &scene,
        &views,
        &[deg(10.0, 0.0), deg(20.0, 0.0)],
        &ReferenceParams {
            resolution: 8,
            ..Default::default()
        },
        |b| {
            seen.push((b.view, b.values.len()));
            Ok::<(), SynthError>(())
        },
    )
    .unwrap();
    assert_eq!(seen, vec![(0, 128), (1, 128)]);
}

#[test]
fn bad_inputs_give_typed_errors() {
    let (mut mesh, _) = plane(1, 0.0);
    mesh.positions[0] = [1.5, 0.0, 0.0];
    assert!(matches!(
        Scene::new(&mesh, lambert([1.0; 3])),
        Err(SynthError::OutsideTile { vertex: 0, .. })
    ));
    let (mut mesh, _) = plane(1, 0.0);
    mesh.triangles[0][1] = 99;
    assert!(matches!(
        Scene::new(&mesh, lambert([1.0; 3])),
        Err(SynthError::VertexIndex { vertex: 99, .. })
    ));
    assert_eq!(
        Scene::new(&Mesh::default(), lambert([1.0; 3])).unwrap_err(),
        SynthError::EmptyMesh
    );
    let (mesh, uv) = plane(1, 0.0);
    let scene = Scene::new(&mesh, lambert([1.0; 3])).unwrap();
    let rp = ReferenceParams {
        resolution: 0,
        ..Default::default()
    };
    assert!(matches!(
        reference_btf_all(&scene, &[deg(0.0, 0.0)], &[deg(0.0, 0.0)], &rp),
        Err(SynthError::Parameter { .. })
    ));
    let rp = ReferenceParams {
        resolution: 4,
        ..Default::default()
    };
    let e = reference_btf_all(&scene, &[deg(95.0, 0.0)], &[deg(0.0, 0.0)], &rp).unwrap_err();
    assert!(e.to_string().contains("theta=95"), "{e}");
    let e = vdim_view(&scene, &uv[..2], deg(0.0, 0.0), &VdimParams::new(4, 1)).unwrap_err();
    assert!(matches!(e, SynthError::VertexIndex { .. }));
    let v = vdim_view(&scene, &uv, deg(10.0, 0.0), &VdimParams::new(4, 1)).unwrap();
    assert!(VdimEncoding::encode(&v, std::slice::from_ref(&v)).is_err());
}
