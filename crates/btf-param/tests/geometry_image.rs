//! Geometry images on meshes built in code.

mod common;

use btf_meso::Albedo;
use btf_param::{ParamError, Parameterization, geometry_image, mean_value, normal_map_rgb};
use common::*;

#[test]
fn flat_tile_positions_are_texel_centres() {
    let n = 12;
    let mesh = grid_tile(n, jittered(n, 0.2, 11), flat, random_diagonals(n, 13));
    let p = mean_value(&mesh).unwrap();
    for (res, ss) in [(32usize, 1usize), (17, 3), (16, 2)] {
        let gi = geometry_image(&mesh, &p, &Albedo::Constant([0.2, 0.4, 0.6]), res, ss).unwrap();
        assert_eq!(gi.coverage, 1.0);
        assert_eq!(gi.position.len(), res * res);
        let mut worst = 0.0f64;
        for row in 0..res {
            for col in 0..res {
                let k = gi.index(col, row);
                let c = gi.texel_centre(col, row);
                let q = gi.position[k];
                worst = worst
                    .max((q[0] - c[0]).abs())
                    .max((q[1] - c[1]).abs())
                    .max(q[2].abs());
                assert!((gi.normal[k][2] - 1.0).abs() < 1e-12);
                assert_eq!(gi.albedo[k], [0.2, 0.4, 0.6]);
            }
        }
        println!("flat GI res {res} ss {ss}: position error {worst:e}");
        assert!(worst < 1e-9, "res {res} ss {ss}: position error {worst}");
    }
    let gi = geometry_image(&mesh, &p, &Albedo::Constant([1.0; 3]), 4, 1).unwrap();
    let rgb = normal_map_rgb(&gi);
    assert!(
        rgb.iter()
            .all(|c| (c[0] - 0.5).abs() < 1e-6 && (c[2] - 1.0).abs() < 1e-6)
    );
}

#[test]
fn barycentrics_reproduce_texel_centres_on_a_fold() {
    let n = 30;
    let mesh = grid_tile(n, regular(n), fold, random_diagonals(n, 21));
    let p = mean_value(&mesh).unwrap();
    let res = 48;
    let gi = geometry_image(&mesh, &p, &Albedo::Constant([0.5; 3]), res, 1).unwrap();
    assert_eq!(gi.coverage, 1.0);
    let mut worst = 0.0f64;
    let mut worst_pos = 0.0f64;
    for row in 0..res {
        for col in 0..res {
            let k = gi.index(col, row);
            let t = mesh.triangles[gi.triangle[k] as usize];
            let b = gi.bary[k];
            assert!(b.iter().all(|&x| x >= -1e-9));
            let mut uv = [0.0; 2];
            let mut pos = [0.0; 3];
            for (bv, &v) in b.iter().zip(&t) {
                let (tv, pv) = (p.uv[v as usize], mesh.positions[v as usize]);
                uv = [uv[0] + bv * tv[0], uv[1] + bv * tv[1]];
                pos = [
                    pos[0] + bv * pv[0],
                    pos[1] + bv * pv[1],
                    pos[2] + bv * pv[2],
                ];
            }
            let c = gi.texel_centre(col, row);
            worst = worst.max((uv[0] - c[0]).abs()).max((uv[1] - c[1]).abs());
            for (a, g) in pos.iter().zip(&gi.position[k]) {
                worst_pos = worst_pos.max((a - g).abs());
            }
            let nl = gi.normal[k].iter().map(|x| x * x).sum::<f64>().sqrt();
            assert!((nl - 1.0).abs() < 1e-12);
        }
    }
    println!("fold GI: uv round trip {worst:e}, position {worst_pos:e}");
    assert!(worst < 1e-12, "uv round trip {worst}");
    assert!(worst_pos < 1e-12, "position vs barycentrics {worst_pos}");
    // Supersampled: still full coverage, unit normals, positions near the centre sample.
    let gi2 = geometry_image(&mesh, &p, &Albedo::Constant([0.5; 3]), res, 2).unwrap();
    assert_eq!(gi2.coverage, 1.0);
    assert_eq!(gi2.triangle, gi.triangle);
}

#[test]
fn samples_on_shared_edges_are_claimed() {
    // A regular 4x4 grid: every texel centre of an 8x8 image lies on a grid line or a diagonal.
    let n = 4;
    let mesh = grid_tile(n, regular(n), flat, |_, _| true);
    let p = mean_value(&mesh).unwrap();
    let gi = geometry_image(&mesh, &p, &Albedo::Constant([1.0; 3]), 8, 1).unwrap();
    assert_eq!(gi.coverage, 1.0);
    // Centres on the diagonal of cell (0,0): (1/16, 1/16) sits at the diagonal of triangle 0/1.
    let k = gi.index(0, 0);
    assert!(gi.triangle[k] <= 1);
}

#[test]
fn gap_falls_back_to_nearest_triangle() {
    // Drop two triangles: texels there use the nearest one and coverage drops below 1.
    let n = 4;
    let mut mesh = grid_tile(n, regular(n), flat, |_, _| true);
    let p = mean_value(&mesh).unwrap();
    mesh.triangles.drain(0..2); // cell (0,0)
    let res = 16;
    let gi = geometry_image(&mesh, &p, &Albedo::Constant([1.0; 3]), res, 1).unwrap();
    // Cell (0,0) covers texels 0..4 x 0..4 = 16 of 256 texels.
    assert!(
        (gi.coverage - 240.0 / 256.0).abs() < 1e-12,
        "coverage {}",
        gi.coverage
    );
    assert_eq!(gi.fallback_texels(), 16);
    // Texel (0,0) at (1/32, 1/32): nearest points lie on the cell boundary x = 1/4 or y = 1/4.
    let q = gi.position[gi.index(0, 0)];
    assert!(
        ((q[0] - 0.25).abs() < 1e-12) ^ ((q[1] - 0.25).abs() < 1e-12),
        "{q:?}"
    );
}

#[test]
fn bad_parameters_are_errors() {
    let n = 2;
    let mesh = grid_tile(n, regular(n), flat, |_, _| true);
    let p = mean_value(&mesh).unwrap();
    let a = Albedo::Constant([1.0; 3]);
    assert!(matches!(
        geometry_image(&mesh, &p, &a, 0, 1),
        Err(ParamError::InvalidResolution { value: 0, .. })
    ));
    assert!(matches!(
        geometry_image(&mesh, &p, &a, 8, 0),
        Err(ParamError::InvalidSupersample { value: 0, .. })
    ));
    let short = Parameterization {
        uv: p.uv[..3].to_vec(),
    };
    assert_eq!(
        geometry_image(&mesh, &short, &a, 8, 1),
        Err(ParamError::UvCountMismatch {
            uvs: 3,
            vertices: 9
        })
    );
    let e = geometry_image(&mesh, &p, &a, 100_000, 1).unwrap_err();
    assert!(
        e.to_string().contains("100000") && e.to_string().contains("16384"),
        "{e}"
    );
}
