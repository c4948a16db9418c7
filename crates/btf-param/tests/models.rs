//! The four btf-meso models: no flips at every shipped resolution, full geometry image coverage.

use std::time::Instant;

use btf_meso::models::{Model, ModelParams, SHIPPED_RESOLUTIONS, build};
use btf_param::{boundary_loop, distortion, geometry_image, mean_value};

/// Parameterizes `model` at every shipped resolution and checks it (one test per model, so
/// the test harness runs them in parallel).
fn no_flipped_triangle_at_any_shipped_resolution(model: Model) {
    for resolution in SHIPPED_RESOLUTIONS {
        let tile = build(model, &ModelParams::new(resolution, 1)).unwrap();
        let start = Instant::now();
        let p = mean_value(&tile.mesh).unwrap();
        let secs = start.elapsed().as_secs_f64();
        let d = distortion(&tile.mesh, &p);
        println!(
            "{model} n={resolution} ({} tris) {secs:.3} s: {d}",
            tile.mesh.triangles.len()
        );
        assert_eq!(d.flipped, 0, "{model} at {resolution}: {d}");
        assert_eq!(d.degenerate_2d, 0, "{model} at {resolution}: {d}");
        // The parameter domain is exactly the unit square.
        let a2: f64 = btf_param::triangle_distortion(&tile.mesh, &p)
            .iter()
            .map(|t| t.area_2d)
            .sum();
        assert!(
            (a2 - 1.0).abs() < 1e-9,
            "{model} at {resolution}: 2D area {a2}"
        );
        // The boundary loop has the 4 n edges of the grid's border.
        assert_eq!(boundary_loop(&tile.mesh).unwrap().len(), 4 * resolution);
    }
}

/// One test per model (named after it), so the harness runs them in parallel.
macro_rules! no_flip_tests {
    ($($name:ident: $model:expr),* $(,)?) => {$(
        #[test]
        fn $name() {
            no_flipped_triangle_at_any_shipped_resolution($model);
        }
    )*};
}

no_flip_tests! {
    button_has_no_flip_at_any_shipped_resolution: Model::Button,
    isba_has_no_flip_at_any_shipped_resolution: Model::Isba,
    pulli_has_no_flip_at_any_shipped_resolution: Model::Pulli,
    sponge_has_no_flip_at_any_shipped_resolution: Model::Sponge,
}

#[test]
fn seam_parameters_match_across_opposite_sides() {
    for model in Model::ALL {
        let tile = build(model, &ModelParams::new(32, 3)).unwrap();
        let p = mean_value(&tile.mesh).unwrap();
        let lp = boundary_loop(&tile.mesh).unwrap();
        let mut checked = 0;
        for &a in &lp {
            let pa = tile.mesh.positions[a as usize];
            if pa[0] != 0.0 {
                continue;
            }
            // Twin on x = 1: same y and z.
            let twin = lp.iter().find(|&&b| {
                let pb = tile.mesh.positions[b as usize];
                pb[0] == 1.0 && pb[1] == pa[1] && pb[2] == pa[2]
            });
            let b = *twin.unwrap_or_else(|| panic!("{model}: no twin of {pa:?}"));
            assert!(
                (p.uv[a as usize][1] - p.uv[b as usize][1]).abs() <= 1e-12,
                "{model}"
            );
            checked += 1;
        }
        assert_eq!(checked, 33, "{model}");
    }
}

#[test]
fn geometry_images_of_the_models_cover_every_texel() {
    for model in Model::ALL {
        let tile = build(model, &ModelParams::new(32, 1)).unwrap();
        let p = mean_value(&tile.mesh).unwrap();
        for ss in [1, 2] {
            let start = Instant::now();
            let gi = geometry_image(&tile.mesh, &p, &tile.material.albedo, 64, ss).unwrap();
            println!(
                "{model} GI 64 ss{ss}: {:.4} s, coverage {}",
                start.elapsed().as_secs_f64(),
                gi.coverage
            );
            assert_eq!(gi.coverage, 1.0, "{model} ss {ss}");
            assert!(
                gi.position
                    .iter()
                    .all(|q| q[2] >= -1e-12 && q[2] <= tile.height + 1e-12)
            );
            assert!(
                gi.normal
                    .iter()
                    .all(
                        |n| ((n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt() - 1.0).abs() < 1e-12
                    )
            );
        }
    }
}
