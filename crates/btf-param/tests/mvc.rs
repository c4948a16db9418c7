//! Mean value parameterization and distortion on meshes built in code.

mod common;

use btf_meso::Mesh;
use btf_param::{
    ParamError, StretchParams, boundary_loop, distortion, mean_value, stretch_minimizing_report,
};
use common::*;

fn max_identity_error(mesh: &Mesh, uv: &[[f64; 2]]) -> f64 {
    mesh.positions
        .iter()
        .zip(uv)
        .map(|(p, u)| (p[0] - u[0]).abs().max((p[1] - u[1]).abs()))
        .fold(0.0, f64::max)
}

#[test]
fn flat_grid_with_perturbed_interior_is_identity() {
    let n = 16;
    // Regular grid with every third interior vertex pushed off the grid.
    let coord = move |i: usize, j: usize| {
        let (mut a, mut b) = (i as f64 / n as f64, j as f64 / n as f64);
        if i > 0 && i < n && j > 0 && j < n && (i + 2 * j).is_multiple_of(3) {
            a += 0.013 * ((i * 7 + j) % 5) as f64 / 5.0;
            b -= 0.011 * ((i + 3 * j) % 4) as f64 / 4.0;
        }
        (a, b)
    };
    let mesh = grid_tile(n, coord, flat, |_, _| true);
    let p = mean_value(&mesh).unwrap();
    let err = max_identity_error(&mesh, &p.uv);
    println!("perturbed grid: identity error {err:e}");
    assert!(err < 1e-9, "identity error {err}");
    let d = distortion(&mesh, &p);
    assert_eq!(d.flipped, 0);
    assert!((d.area_stretch_min - 1.0).abs() < 1e-9 && (d.area_stretch_max - 1.0).abs() < 1e-9);
    assert!((d.angle_distortion_max - 1.0).abs() < 1e-9, "{d}");
}

#[test]
fn flat_random_triangulation_is_identity() {
    for seed in [1u64, 7, 12345] {
        let n = 20;
        let mesh = grid_tile(
            n,
            jittered(n, 0.2, seed),
            flat,
            random_diagonals(n, seed + 99),
        );
        assert!(
            mesh.triangles
                .iter()
                .all(|&t| projected_area(&mesh, t) > 0.0)
        );
        let p = mean_value(&mesh).unwrap();
        let err = max_identity_error(&mesh, &p.uv);
        println!("random triangulation seed {seed}: identity error {err:e}");
        assert!(err < 1e-9, "seed {seed}: identity error {err}");
        // The random triangulation really is irregular: the map is not trivially a grid.
        assert!(
            mesh.positions
                .iter()
                .any(|q| ((q[0] * n as f64).fract()).abs() > 0.05)
        );
    }
}

#[test]
fn ridge_boundary_is_arc_length_and_periodic() {
    let n = 20;
    let (h0, w) = (0.3, 0.2);
    let mesh = grid_tile(n, regular(n), ridge(h0, w), random_diagonals(n, 5));
    let p = mean_value(&mesh).unwrap();
    // x = 0 side vs x = 1 side: identical t; y = 0 vs y = 1: identical s.
    for j in 0..=n {
        let (a, b) = (vid(n, 0, j) as usize, vid(n, n, j) as usize);
        assert_eq!(p.uv[a][0], 0.0);
        assert_eq!(p.uv[b][0], 1.0);
        assert!((p.uv[a][1] - p.uv[b][1]).abs() <= 1e-12, "row {j}");
    }
    for i in 0..=n {
        let (a, b) = (vid(n, i, 0) as usize, vid(n, i, n) as usize);
        assert_eq!(p.uv[a][1], 0.0);
        assert_eq!(p.uv[b][1], 1.0);
        assert!((p.uv[a][0] - p.uv[b][0]).abs() <= 1e-12, "column {i}");
        // The y sides are flat (z = 0 there), so arc length is x.
        assert!((p.uv[a][0] - i as f64 / n as f64).abs() < 1e-12);
    }
    // Closed form of the arc length along x = 0: flat 0.3, slope sqrt(w^2 + h0^2) twice, flat 0.3.
    let slope = (w * w + h0 * h0).sqrt();
    let total = 2.0 * (0.5 - w) + 2.0 * slope;
    let j_foot = ((0.5 - w) * n as f64).round() as usize;
    let t_foot = p.uv[vid(n, 0, j_foot) as usize][1];
    assert!(
        (t_foot - (0.5 - w) / total).abs() < 1e-12,
        "t at ridge foot {t_foot}"
    );
    let t_crest = p.uv[vid(n, 0, n / 2) as usize][1];
    assert!((t_crest - 0.5).abs() < 1e-12);
    // Arc length is not the projection: the foot's t differs from its y = 0.3.
    assert!((t_foot - 0.3).abs() > 0.05);
    let d = distortion(&mesh, &p);
    assert_eq!(d.flipped, 0);
    assert!(d.area_stretch_mean > 1.0);
}

#[test]
fn fold_is_not_a_height_field_and_has_no_flip() {
    let n = 40;
    let mesh = grid_tile(n, regular(n), fold, random_diagonals(n, 3));
    let overhang = mesh
        .triangles
        .iter()
        .filter(|&&t| projected_area(&mesh, t) < 0.0)
        .count();
    assert!(overhang > 0, "fixture must fold over");
    let p = mean_value(&mesh).unwrap();
    let d = distortion(&mesh, &p);
    assert_eq!(d.flipped, 0, "{d}");
    assert_eq!(d.degenerate_2d, 0);
    assert!(
        p.uv.iter()
            .all(|u| (0.0..=1.0).contains(&u[0]) && (0.0..=1.0).contains(&u[1]))
    );
    // Parameter area sums to the unit square.
    let a2: f64 = btf_param::triangle_distortion(&mesh, &p)
        .iter()
        .map(|t| t.area_2d)
        .sum();
    assert!((a2 - 1.0).abs() < 1e-12);
}

#[test]
fn tilted_plane_has_closed_form_distortion() {
    // z = c x: arc length map is s = x, t = y; stretch uniform, sigma1/sigma2 = sqrt(1 + c^2).
    let c = 0.75;
    let n = 10;
    let mesh = grid_tile(
        n,
        jittered(n, 0.2, 4),
        |a, b| [a, b, c * a],
        random_diagonals(n, 8),
    );
    let p = mean_value(&mesh).unwrap();
    assert!(max_identity_error(&mesh, &p.uv) < 1e-9);
    let d = distortion(&mesh, &p);
    let expect = (1.0f64 + c * c).sqrt();
    assert!((d.angle_distortion_mean - expect).abs() < 1e-9, "{d}");
    assert!((d.angle_distortion_max - expect).abs() < 1e-9);
    assert!((d.area_stretch_mean - 1.0).abs() < 1e-9);
    assert!(d.to_string().contains("0 flipped"));
    // Sander's L2 stretch: J has singular values sqrt(1 + c^2) and 1, A3 / A2 = sqrt(1 + c^2);
    // the stretch-minimizing map cannot improve on a uniform stretch and keeps MVC's map.
    let l2 = ((2.0 + c * c) / 2.0).sqrt() / (1.0f64 + c * c).powf(0.25);
    assert!((d.l2_stretch - l2).abs() < 1e-9, "{d}");
    let r = stretch_minimizing_report(&mesh, &StretchParams::default()).unwrap();
    assert!(max_identity_error(&mesh, &r.param.uv) < 1e-9);
    assert!((r.report.l2_stretch - l2).abs() < 1e-9);
}

#[test]
fn flipped_triangles_are_counted() {
    let n = 4;
    let mesh = grid_tile(n, regular(n), flat, |_, _| true);
    let mut p = mean_value(&mesh).unwrap();
    // Swap the s of two interior vertices far apart... instead mirror one interior vertex
    // across its neighbourhood so that exactly the triangles around it change sign.
    let v = vid(n, 1, 1) as usize;
    p.uv[v] = [p.uv[v][0] + 0.3, p.uv[v][1] + 0.3];
    let d = distortion(&mesh, &p);
    let expected = mesh
        .triangles
        .iter()
        .filter(|t| {
            let u = |k: usize| p.uv[t[k] as usize];
            btf_param::distortion::signed_area_2d(u(0), u(1), u(2)) <= 0.0
        })
        .count();
    assert!(expected > 0);
    assert_eq!(d.flipped, expected);
}

#[test]
fn boundary_loop_walks_the_whole_border() {
    let n = 6;
    let mesh = grid_tile(n, regular(n), flat, random_diagonals(n, 2));
    let lp = boundary_loop(&mesh).unwrap();
    assert_eq!(lp.len(), 4 * n);
    assert_eq!(lp[0], 0);
    // Counter-clockwise triangles: the loop goes along y = 0 first, towards +x.
    assert_eq!(lp[1], vid(n, 1, 0));
}

#[test]
fn errors_name_the_problem() {
    // Closed tetrahedron: no boundary.
    let tet = Mesh::tetrahedron();
    assert_eq!(mean_value(&tet), Err(ParamError::NoBoundary));
    // A tile shifted off the box: no corners.
    let n = 3;
    let mut shifted = grid_tile(n, regular(n), flat, |_, _| true);
    for p in &mut shifted.positions {
        p[0] += 0.1;
    }
    match mean_value(&shifted) {
        Err(ParamError::CornerCount { found, .. }) => assert_eq!(found, 0),
        other => panic!("expected CornerCount, got {other:?}"),
    }
    // Out-of-range index.
    let mut bad = grid_tile(n, regular(n), flat, |_, _| true);
    bad.triangles[0][1] = 999;
    let e = mean_value(&bad).unwrap_err();
    assert!(e.to_string().contains("999"), "{e}");
    // Degenerate triangle (repeated vertex).
    let mut deg = grid_tile(n, regular(n), flat, |_, _| true);
    deg.triangles[4] = [5, 5, 6];
    assert!(mean_value(&deg).is_err());
    // Isolated vertex.
    let mut iso = grid_tile(n, regular(n), flat, |_, _| true);
    iso.positions.push([0.5, 0.5, 0.5]);
    iso.normals.push([0.0, 0.0, 1.0]);
    assert_eq!(
        mean_value(&iso),
        Err(ParamError::IsolatedVertex { vertex: 16 })
    );
    // Non-finite position.
    let mut nan = grid_tile(n, regular(n), flat, |_, _| true);
    nan.positions[5][2] = f64::NAN;
    assert!(matches!(
        mean_value(&nan),
        Err(ParamError::NonFinitePosition { vertex: 5, .. })
    ));
}
