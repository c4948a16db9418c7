//! Sander's L2 / L-infinity stretch and the stretch-minimizing parameterization
//! (Yoshizawa, Belyaev and Seidel 2004).

mod common;

use btf_meso::Mesh;
use btf_meso::models::{Model, ModelParams, build};
use btf_param::{
    ParamError, ParamMethod, Parameterization, StretchParams, StretchStop, boundary_loop,
    distortion, mean_value, stretch_minimizing, stretch_minimizing_report, triangle_distortion,
};
use common::*;

fn one_triangle(p: [[f64; 3]; 3]) -> Mesh {
    Mesh {
        positions: p.to_vec(),
        normals: vec![[0.0, 0.0, 1.0]; 3],
        uvs: None,
        triangles: vec![[0, 1, 2]],
    }
}

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol * b.abs().max(1.0)
}

#[test]
fn l2_stretch_of_an_affinely_stretched_triangle_has_closed_form() {
    // 3D (x, y) = (2 s, t): singular values 2 and 1 of the map from (s, t) to 3D.
    let mesh = one_triangle([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]);
    let param = Parameterization {
        uv: vec![[0.0, 0.0], [0.5, 0.0], [0.0, 1.0]],
    };
    let d = triangle_distortion(&mesh, &param)[0];
    // Raw L2 = sqrt((4 + 1) / 2), Linf = 2; normalized by sqrt(A2 / A3) = sqrt(0.25 / 0.5).
    let norm = 0.5f64.sqrt();
    assert!(close(d.l2_stretch, 2.5f64.sqrt() * norm, 1e-14), "{d:?}");
    assert!(close(d.linf_stretch, 2.0 * norm, 1e-14), "{d:?}");
    let r = distortion(&mesh, &param);
    assert!(close(r.l2_stretch, 1.25f64.sqrt(), 1e-14), "{r}");
    assert!(close(r.linf_stretch_max, 2.0f64.sqrt(), 1e-14), "{r}");
    assert!(r.to_string().contains("Sander stretch L2 1.1180"), "{r}");

    // A shear in a tilted, rotated 3D plane: J = R [[2, 1], [0, 1]] with R orthonormal
    // 3x2, so G^2 + g^2 = 6 and G g = 2: G^2 = 3 + sqrt(5).
    let (c, s) = (0.6f64, 0.8f64);
    // Orthonormal frame: e1 = (c, s, 0), e2 = (-s c', c c', s') with c' = 0.28, s' = 0.96.
    let (cp, sp) = (0.28f64, 0.96f64);
    let e1 = [c, s, 0.0];
    let e2 = [-s * cp, c * cp, sp];
    let map = |u: f64, v: f64| {
        let (x, y) = (2.0 * u + v, v);
        [
            0.1 + x * e1[0] + y * e2[0],
            0.2 + x * e1[1] + y * e2[1],
            0.3 + x * e1[2] + y * e2[2],
        ]
    };
    let uv = [[0.1, 0.2], [0.4, 0.25], [0.15, 0.6]];
    let mesh = one_triangle([
        map(uv[0][0], uv[0][1]),
        map(uv[1][0], uv[1][1]),
        map(uv[2][0], uv[2][1]),
    ]);
    let param = Parameterization { uv: uv.to_vec() };
    let d = triangle_distortion(&mesh, &param)[0];
    // det J = 2, so A3 = 2 A2 and the normalization is 1 / sqrt(2).
    assert!(close(d.area_3d, 2.0 * d.area_2d, 1e-12));
    let norm = 0.5f64.sqrt();
    assert!(close(d.l2_stretch, 3.0f64.sqrt() * norm, 1e-12), "{d:?}");
    assert!(
        close(d.linf_stretch, (3.0 + 5.0f64.sqrt()).sqrt() * norm, 1e-12),
        "{d:?}"
    );
}

#[test]
fn l2_stretch_is_one_for_an_isometry_and_ignores_the_uv_scale() {
    let n = 8;
    let mesh = grid_tile(n, jittered(n, 0.2, 5), flat, random_diagonals(n, 6));
    let p = mean_value(&mesh).unwrap();
    let d = distortion(&mesh, &p);
    assert!(close(d.l2_stretch, 1.0, 1e-9), "{d}");
    assert!(close(d.linf_stretch_max, 1.0, 1e-9), "{d}");
    // Scaling (s, t) changes nothing (Sander's normalization), on a curved model too.
    let tile = build(Model::Button, &ModelParams::new(16, 1)).unwrap();
    let p = mean_value(&tile.mesh).unwrap();
    let scaled = Parameterization {
        uv: p.uv.iter().map(|u| [0.25 * u[0], 0.25 * u[1]]).collect(),
    };
    let (a, b) = (distortion(&tile.mesh, &p), distortion(&tile.mesh, &scaled));
    assert!(close(a.l2_stretch, b.l2_stretch, 1e-12), "{a} vs {b}");
    assert!(close(a.linf_stretch_max, b.linf_stretch_max, 1e-12));
    // Cauchy-Schwarz: never below 1.
    assert!(a.l2_stretch > 1.0, "{a}");
}

#[test]
fn flat_tiles_are_fixed_points() {
    // Two triangles: no interior vertex.
    let two = Mesh::unit_square();
    let r = stretch_minimizing_report(&two, &StretchParams::default()).unwrap();
    assert_eq!(r.param, mean_value(&two).unwrap());
    assert_eq!(r.stop, StretchStop::NotIterated);
    assert!(close(r.report.l2_stretch, 1.0, 1e-12));
    // A jittered flat grid with random diagonals: the identity has L2 = 1, the minimum.
    let n = 12;
    let mesh = grid_tile(n, jittered(n, 0.25, 9), flat, random_diagonals(n, 10));
    let r = stretch_minimizing_report(&mesh, &StretchParams::default()).unwrap();
    let err = mesh
        .positions
        .iter()
        .zip(&r.param.uv)
        .map(|(p, u)| (p[0] - u[0]).abs().max((p[1] - u[1]).abs()))
        .fold(0.0, f64::max);
    assert!(err < 1e-12, "identity error {err}");
    assert!(close(r.report.l2_stretch, 1.0, 1e-12), "{}", r.report);
    assert!(r.iterations_used >= 1);
}

/// Stretch against mean value on one model: lower L2, no flip, the same boundary bit for bit,
/// deterministic. Returns (MVC L2, stretch L2).
fn check_model(model: Model, resolution: usize) -> (f64, f64) {
    let tile = build(model, &ModelParams::new(resolution, 1)).unwrap();
    let mesh = &tile.mesh;
    let mvc = mean_value(mesh).unwrap();
    let d_mvc = distortion(mesh, &mvc);
    let r = stretch_minimizing_report(mesh, &StretchParams::default()).unwrap();
    let d = distortion(mesh, &r.param);
    println!(
        "{model} n={resolution}: L2 {:.4} -> {:.4}, area stretch max {:.3} -> {:.3}, Linf max \
         {:.3} -> {:.3}; history {:?}, stop {}",
        d_mvc.l2_stretch,
        d.l2_stretch,
        d_mvc.area_stretch_max,
        d.area_stretch_max,
        d_mvc.linf_stretch_max,
        d.linf_stretch_max,
        r.l2_history,
        r.stop
    );
    assert_eq!(d, r.report);
    assert!(d.l2_stretch < d_mvc.l2_stretch, "{model}: {d} vs {d_mvc}");
    assert_eq!(r.l2_history[0], d_mvc.l2_stretch);
    assert_eq!(r.l2_history[r.best_iteration], d.l2_stretch);
    assert!(r.best_iteration >= 1);
    assert_eq!((d.flipped, d.degenerate_2d), (0, 0), "{model}: {d}");
    // The parameter domain is still exactly the unit square.
    let a2: f64 = triangle_distortion(mesh, &r.param)
        .iter()
        .map(|t| t.area_2d)
        .sum();
    assert!((a2 - 1.0).abs() < 1e-9, "{model}: 2D area {a2}");
    // Boundary bit-identical to the mean value map's; interior moved.
    let lp = boundary_loop(mesh).unwrap();
    for &v in &lp {
        let (a, b) = (r.param.uv[v as usize], mvc.uv[v as usize]);
        assert_eq!(
            (a[0].to_bits(), a[1].to_bits()),
            (b[0].to_bits(), b[1].to_bits()),
            "{model}: boundary vertex {v}"
        );
    }
    assert_ne!(r.param, mvc);
    // Deterministic: a second run is bit-identical.
    let again = stretch_minimizing(mesh, &StretchParams::default()).unwrap();
    let bits = |p: &Parameterization| -> Vec<u64> {
        p.uv.iter()
            .flat_map(|u| [u[0].to_bits(), u[1].to_bits()])
            .collect()
    };
    assert_eq!(bits(&again), bits(&r.param), "{model}");
    (d_mvc.l2_stretch, d.l2_stretch)
}

#[test]
fn stretch_lowers_l2_on_the_four_models() {
    // Resolution 24 (1 152 triangles), default parameters; measured L2 (MVC -> stretch):
    // button 1.912 -> 1.192, isba 1.2311 -> 1.2306, pulli 1.125 -> 1.088,
    // sponge 1.059 -> 1.043 (area stretch max 9.43 -> 1.69, 1.17 -> 1.12, 2.38 -> 1.58,
    // 2.59 -> 1.71).
    let mut gains = Vec::new();
    for model in Model::ALL {
        let (a, b) = check_model(model, 24);
        gains.push((model, a, b));
    }
    // Button's tall cap is the known worst case of mean value coordinates: a large gain.
    let (_, a, b) = gains[0];
    assert!(b < 0.7 * a, "button L2 {a} -> {b}");
}

#[test]
fn zero_iterations_is_mean_value_bit_for_bit() {
    let tile = build(Model::Pulli, &ModelParams::new(16, 2)).unwrap();
    let params = StretchParams {
        iterations: 0,
        ..StretchParams::default()
    };
    let r = stretch_minimizing_report(&tile.mesh, &params).unwrap();
    assert_eq!(r.param, mean_value(&tile.mesh).unwrap());
    assert_eq!((r.iterations_used, r.stop), (0, StretchStop::NotIterated));
    // A fixed iteration count without early stop runs exactly that many re-solves.
    let params = StretchParams {
        iterations: 2,
        exponent: 0.1,
        min_improvement: 0.0,
    };
    let r = stretch_minimizing_report(&tile.mesh, &params).unwrap();
    assert_eq!(r.iterations_used, 2);
    assert_eq!(r.l2_history.len(), 3);
    assert!(r.l2_history[2] < r.l2_history[1] && r.l2_history[1] < r.l2_history[0]);
}

#[test]
fn degenerate_geometry_is_an_error_not_a_panic() {
    let n = 4;
    // An interior vertex collapsed onto its neighbour: zero-length edge.
    let mut deg = grid_tile(n, regular(n), flat, |_, _| true);
    deg.positions[vid(n, 1, 1) as usize] = deg.positions[vid(n, 2, 1) as usize];
    let e = stretch_minimizing(&deg, &StretchParams::default()).unwrap_err();
    assert!(matches!(e, ParamError::DegenerateTriangle { .. }), "{e}");
    assert_eq!(Err(e), mean_value(&deg));
    // No boundary.
    let tet = Mesh::tetrahedron();
    assert_eq!(
        stretch_minimizing(&tet, &StretchParams::default()),
        Err(ParamError::NoBoundary)
    );
}

#[test]
fn parameters_and_method_names_are_checked() {
    let mesh = grid_tile(3, regular(3), flat, |_, _| true);
    for (params, name) in [
        (
            StretchParams {
                exponent: -1.0,
                ..StretchParams::default()
            },
            "exponent",
        ),
        (
            StretchParams {
                exponent: f64::NAN,
                ..StretchParams::default()
            },
            "exponent",
        ),
        (
            StretchParams {
                iterations: 5000,
                ..StretchParams::default()
            },
            "iterations",
        ),
        (
            StretchParams {
                min_improvement: 1.0,
                ..StretchParams::default()
            },
            "min_improvement",
        ),
    ] {
        let e = stretch_minimizing(&mesh, &params).unwrap_err();
        assert!(
            matches!(e, ParamError::InvalidStretchParam { name: n, .. } if n == name),
            "{e}"
        );
        assert!(e.to_string().contains("expected"), "{e}");
    }
    assert_eq!("mvc".parse::<ParamMethod>(), Ok(ParamMethod::Mvc));
    assert_eq!(
        "stretch".parse::<ParamMethod>(),
        Ok(ParamMethod::Stretch(StretchParams::default()))
    );
    let e = "lscm".parse::<ParamMethod>().unwrap_err();
    assert!(e.to_string().contains("\"mvc\" or \"stretch\""), "{e}");
    for name in ParamMethod::NAMES {
        let m: ParamMethod = name.parse().unwrap();
        assert_eq!(m.to_string(), name);
    }
    let tile = build(Model::Sponge, &ModelParams::new(12, 1)).unwrap();
    assert_eq!(
        ParamMethod::Mvc.parameterize(&tile.mesh),
        mean_value(&tile.mesh)
    );
    assert_eq!(
        ParamMethod::Stretch(StretchParams::default()).parameterize(&tile.mesh),
        stretch_minimizing(&tile.mesh, &StretchParams::default())
    );
}

/// The speed target: at most 5 s at about 100k triangles. Release only:
/// `cargo test -p btf-param --release --test stretch -- --ignored --nocapture`.
#[test]
#[ignore = "timing at 100k triangles: run in --release"]
fn stretch_at_100k_triangles_takes_under_5_s() {
    for model in Model::ALL {
        let tile = build(model, &ModelParams::new(224, 1)).unwrap();
        assert_eq!(tile.mesh.triangles.len(), 100_352);
        let start = std::time::Instant::now();
        let r = stretch_minimizing_report(&tile.mesh, &StretchParams::default()).unwrap();
        let secs = start.elapsed().as_secs_f64();
        println!(
            "{model}: {secs:.3} s, {} re-solves, L2 {:.4} -> {:.4}, {} flipped",
            r.iterations_used, r.l2_history[0], r.report.l2_stretch, r.report.flipped
        );
        assert_eq!(r.report.flipped, 0);
        assert!(secs < 5.0, "{model}: {secs} s");
    }
}
