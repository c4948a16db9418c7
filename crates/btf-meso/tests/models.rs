//! Procedural models: validity, determinism, size, (non-)height-field property, embedding.

use btf_meso::embedding::find_self_intersection;
use btf_meso::height_field::{is_height_field, vertical_crossings};
use btf_meso::models::{Model, ModelParams, RESOLUTION_RANGE, SHIPPED_RESOLUTIONS, build};
use btf_meso::validate::validate;
use glam::DVec3;

#[test]
fn every_model_validates_at_every_shipped_resolution() {
    for model in Model::ALL {
        for n in SHIPPED_RESOLUTIONS {
            let tile = build(model, &ModelParams::new(n, 1)).unwrap();
            let r = validate(&tile.mesh).unwrap();
            assert_eq!(r.faces, 2 * n * n, "{model} {n}");
            assert_eq!(r.vertices, (n + 1) * (n + 1));
            assert_eq!(r.boundary_vertices, 4 * n);
            assert!(
                r.z_min.abs() < 1e-9 || r.z_min > 0.0,
                "{model} z_min {}",
                r.z_min
            );
            assert!((0.1..=0.35).contains(&r.z_max), "{model} H = {}", r.z_max);
            assert_eq!(tile.height, r.z_max);
            assert_eq!(tile.name, model.to_string());
            // Shading normals agree with the triangle orientation (interior vertices) ...
            assert_eq!(r.normals_against_orientation, 0, "{model} {n}");
            // ... and with the area-weighted normal within 60 degrees everywhere, seams
            // included (the seam copies carry the same normal as their twins).
            let geometric = tile.mesh.area_weighted_normals();
            let m = n + 1;
            for j in 0..m {
                for i in 0..m {
                    let v = j * m + i;
                    let twin = (j % n) * m + i % n;
                    assert_eq!(tile.mesh.normals[v], tile.mesh.normals[twin]);
                    if i > 0 && i < n && j > 0 && j < n {
                        let d = DVec3::from(tile.mesh.normals[v]).dot(DVec3::from(geometric[v]));
                        assert!(
                            d >= 0.5 - 1e-12,
                            "{model} {n}: vertex {v} deviates, cos {d}"
                        );
                    }
                }
            }
            if n == SHIPPED_RESOLUTIONS[2] {
                assert!(r.faces >= 100_000, "{model}: {} faces", r.faces);
            }
        }
    }
}

#[test]
fn builds_are_deterministic_for_a_seed() {
    for model in Model::ALL {
        let a = build(model, &ModelParams::new(24, 5)).unwrap();
        let b = build(model, &ModelParams::new(24, 5)).unwrap();
        let c = build(model, &ModelParams::new(24, 6)).unwrap();
        assert_eq!(a, b, "{model}");
        let moved = a
            .mesh
            .positions
            .iter()
            .zip(&c.mesh.positions)
            .filter(|(p, q)| p != q)
            .count();
        assert!(
            moved > 10,
            "{model}: only {moved} vertices differ between seeds"
        );
        let pa = a.material.albedo.at([0.3, 0.6, 0.05]);
        let pb = b.material.albedo.at([0.3, 0.6, 0.05]);
        assert_eq!(pa, pb);
    }
}

#[test]
fn button_and_isba_overhang_pulli_and_sponge_are_height_fields() {
    for model in Model::ALL {
        for n in [SHIPPED_RESOLUTIONS[0], SHIPPED_RESOLUTIONS[1]] {
            let tile = build(model, &ModelParams::new(n, 2)).unwrap();
            let counts = vertical_crossings(&tile.mesh, 200);
            let max = *counts.iter().max().unwrap();
            let min = *counts.iter().min().unwrap();
            match model {
                Model::Button | Model::Isba => {
                    assert!(max >= 3, "{model} {n}: max crossings {max}");
                    assert!(!is_height_field(&tile.mesh));
                }
                Model::Pulli | Model::Sponge => {
                    assert_eq!((min, max), (1, 1), "{model} {n}");
                    assert!(is_height_field(&tile.mesh));
                }
            }
            // Every vertical line hits the sheet an odd number of times (it separates the
            // space above from the base below).
            assert!(
                counts.iter().all(|c| c % 2 == 1),
                "{model} {n}: even crossing count"
            );
        }
    }
}

#[test]
fn coarse_meshes_are_embedded() {
    for model in Model::ALL {
        for seed in [1, 2] {
            let tile = build(model, &ModelParams::new(SHIPPED_RESOLUTIONS[0], seed)).unwrap();
            assert_eq!(
                find_self_intersection(&tile.mesh),
                None,
                "{model} seed {seed}"
            );
        }
    }
}

#[test]
fn medium_meshes_are_embedded() {
    for model in [Model::Button, Model::Isba] {
        let tile = build(model, &ModelParams::new(SHIPPED_RESOLUTIONS[1], 1)).unwrap();
        assert_eq!(find_self_intersection(&tile.mesh), None, "{model}");
    }
}

#[test]
fn albedo_is_periodic_and_in_range() {
    for model in Model::ALL {
        let tile = build(model, &ModelParams::new(8, 3)).unwrap();
        for p in tile.mesh.positions.iter().take(200) {
            let a = tile.material.albedo.at(*p);
            let b = tile.material.albedo.at([p[0] + 1.0, p[1] - 1.0, p[2]]);
            for k in 0..3 {
                assert!(
                    (a[k] - b[k]).abs() < 1e-6,
                    "{model} at {p:?}: {a:?} vs {b:?}"
                );
                assert!((0.0..=1.0).contains(&a[k]), "{model}: {a:?}");
            }
        }
    }
}

#[test]
fn spatially_varying_albedo_varies_and_quasi_uniform_does_not_vary_much() {
    for model in Model::ALL {
        let tile = build(model, &ModelParams::new(32, 4)).unwrap();
        let g: Vec<f32> = tile
            .mesh
            .positions
            .iter()
            .map(|p| tile.material.albedo.at(*p)[1])
            .collect();
        let mean = g.iter().sum::<f32>() / g.len() as f32;
        let cv = (g.iter().map(|x| (x - mean).powi(2)).sum::<f32>() / g.len() as f32).sqrt() / mean;
        match model {
            Model::Button | Model::Sponge => assert!(cv < 0.05, "{model}: relative std {cv}"),
            Model::Isba | Model::Pulli => assert!(cv > 0.10, "{model}: relative std {cv}"),
        }
    }
}

#[test]
fn names_and_resolutions_are_checked() {
    for model in Model::ALL {
        assert_eq!(model.to_string().parse::<Model>().unwrap(), model);
    }
    let err = "velvet".parse::<Model>().unwrap_err().to_string();
    assert!(
        err.contains("velvet") && err.contains("button, isba, pulli, sponge"),
        "{err}"
    );
    for bad in [*RESOLUTION_RANGE.start() - 1, *RESOLUTION_RANGE.end() + 1] {
        let err = build(Model::Sponge, &ModelParams::new(bad, 0))
            .unwrap_err()
            .to_string();
        assert!(
            err.contains(&bad.to_string()) && err.contains("8..=1024"),
            "{err}"
        );
    }
}
