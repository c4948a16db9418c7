//! Heights, side information and the Flat-BTF from BTF data (`from_data`).

use crate::Scene;
use crate::flat::FlatBtfBuilder;
use crate::from_data::{
    EstimateParams, FlatFromData, FromBtfParams, HeightMap, OffsetMode, OffsetParams,
    PhotometricParams, RefineParams, estimate_heights, estimate_offset, integrate_normals,
    photometric_normals, prepare_from_btf, refine_with_parallax, top_map_at, true_vdim_in,
    vdim_error_in_own_parameterization,
};
use crate::reference::{ReferenceParams, reference_btf_all, reference_view};
use crate::vdim::{VdimParams, VdimView, vdim_view};
use crate::{Result, SynthError};
use btf_core::color::{delta_e76, rgb_to_lab};
use btf_core::{Btf, BtfShape, Direction, Rgb, Sampling};
use btf_meso::models::{Model, ModelParams, build};
use btf_meso::{Albedo, Brdf, Material, Mesh};
use btf_param::ParamMethod;
use btf_param::geometry_image::geometry_image;
use std::f64::consts::PI;

/// A sum of periodic sinusoids, tile units; lowest point about 0.03 above z = 0.
fn wave(x: f64, y: f64) -> f64 {
    0.07 + 0.02 * (2.0 * PI * x).sin()
        + 0.012 * (2.0 * PI * 2.0 * y + 0.3).cos()
        + 0.008 * (2.0 * PI * (x + y)).sin()
}

fn wave_gradient(x: f64, y: f64) -> [f64; 2] {
    let c = 0.008 * 2.0 * PI * (2.0 * PI * (x + y)).cos();
    [
        0.02 * 2.0 * PI * (2.0 * PI * x).cos() + c,
        -0.012 * 4.0 * PI * (2.0 * PI * 2.0 * y + 0.3).sin() + c,
    ]
}

fn normal_of(g: [f64; 2]) -> [f64; 3] {
    let l = (g[0] * g[0] + g[1] * g[1] + 1.0).sqrt();
    [-g[0] / l, -g[1] / l, 1.0 / l]
}

/// The wave as a grid tile with exact normals, white Lambertian.
fn wave_scene(cells: usize) -> Scene {
    let material = Material {
        albedo: Albedo::Constant([0.7; 3]),
        brdf: Brdf::Lambert,
    };
    Scene::new(&wave_mesh(cells), material).unwrap()
}

/// The wave as a grid tile of `cells`² cells with exact normals.
fn wave_mesh(cells: usize) -> Mesh {
    let n = cells;
    let mut positions = Vec::new();
    let mut normals = Vec::new();
    for k in 0..n * n {
        let (x, y) = ((k % n) as f64 / n as f64, (k / n) as f64 / n as f64);
        positions.push([x, y, wave(x, y)]);
        normals.push(normal_of(wave_gradient(x, y)));
    }
    btf_meso::grid::periodic_grid(n, &positions, &normals)
}

fn ubo81() -> Vec<Direction> {
    Sampling::Ubo81.directions()
}

fn params(n: usize) -> ReferenceParams {
    ReferenceParams {
        resolution: n,
        ..ReferenceParams::default()
    }
}

fn top() -> Direction {
    Direction::from_degrees(0.0, 0.0)
}

#[test]
fn from_data_sinusoid_heights_and_normals_are_recovered() {
    const N: usize = 32;
    let scene = wave_scene(64);
    let lights = ubo81();
    let top_values = reference_view(&scene, top(), &lights, &params(N))
        .unwrap()
        .values;
    let normals =
        photometric_normals(&top_values, N, &lights, &PhotometricParams::default()).unwrap();
    // Normals: mean and largest angle to the analytic normal at the texel centres.
    let (mut sum, mut worst) = (0.0f64, 0.0f64);
    for k in 0..N * N {
        let (x, y) = (
            ((k % N) as f64 + 0.5) / N as f64,
            ((k / N) as f64 + 0.5) / N as f64,
        );
        let want = normal_of(wave_gradient(x, y));
        let got = normals.normals[k];
        let c = (want[0] * got[0] + want[1] * got[1] + want[2] * got[2]).clamp(-1.0, 1.0);
        let a = c.acos().to_degrees();
        sum += a;
        worst = worst.max(a);
        assert!(normals.used_lights[k] >= 3);
    }
    let mean = sum / (N * N) as f64;
    assert!(
        mean < 0.5 && worst < 2.0,
        "normal error mean {mean}°, max {worst}°"
    );
    // Heights: RMS error (up to the constant) against the analytic field, tile units.
    let relative = integrate_normals(&normals, 8.0).unwrap();
    assert!(relative.min().abs() < 1e-12, "lowest point at 0");
    let exact = HeightMap::new(
        N,
        (0..N * N)
            .map(|k| {
                wave(
                    ((k % N) as f64 + 0.5) / N as f64,
                    ((k / N) as f64 + 0.5) / N as f64,
                )
            })
            .collect(),
    )
    .unwrap();
    let (rms, shift) = exact.rms_difference(&relative).unwrap();
    assert!(rms < 5e-4, "height RMS error {rms} (amplitude 0.04)");
    // The constant from the oblique views, under the zenith light: within a quarter texel of
    // displacement at tan 45°.
    let light = [top()];
    let top_l = reference_view(&scene, top(), &light, &params(N))
        .unwrap()
        .values;
    let views: Vec<Direction> = ubo81().into_iter().filter(|v| v.theta > 0.0).collect();
    let images: Vec<Vec<Rgb>> = views
        .iter()
        .map(|&v| {
            reference_view(&scene, v, &light, &params(N))
                .unwrap()
                .values
        })
        .collect();
    let obs: Vec<(Direction, &[Rgb])> = views
        .iter()
        .zip(&images)
        .map(|(&v, x)| (v, x.as_slice()))
        .collect();
    let c = estimate_offset(&relative, &top_l, &obs, &OffsetParams::default()).unwrap();
    assert!(
        (c - shift).abs() < 0.25 / N as f64,
        "offset {c}, exact {shift} (error {} texels at 45°)",
        (c - shift).abs() * N as f64
    );
    // The parallax refinement keeps a consistent field where it is (normals and views agree).
    let refined = refine_with_parallax(
        &relative.shifted(c),
        &normals,
        &top_l,
        &obs,
        &RefineParams {
            crossover: 4.0,
            ..RefineParams::default()
        },
        8.0,
    )
    .unwrap();
    let (rms_r, shift_r) = exact.rms_difference(&refined).unwrap();
    assert!(
        rms_r < 5e-4 && shift_r.abs() < 0.25 / N as f64,
        "refined: RMS {rms_r}, constant {shift_r}"
    );
    let coarse = HeightMap::new(N / 2, vec![0.0; N * N / 4]).unwrap();
    assert!(matches!(
        refine_with_parallax(
            &coarse,
            &normals,
            &top_l,
            &obs,
            &RefineParams::default(),
            8.0
        ),
        Err(SynthError::Length { .. })
    ));
}

#[test]
fn from_data_true_vdim_in_a_parameterization_is_that_parameterizations_vdim() {
    const N: usize = 32;
    let mesh = wave_mesh(48);
    let scene = wave_scene(48);
    let vp = VdimParams::new(N, 1);
    let views = ubo81();
    // Two parameterizations of one tile: MVC and the vertices' own (x, y).
    let mvc = ParamMethod::Mvc.parameterize(&mesh).unwrap().uv;
    let xy: Vec<[f64; 2]> = mesh.positions.iter().map(|p| [p[0], p[1]]).collect();
    let exact = |uv: &[[f64; 2]]| -> Vec<VdimView> {
        views
            .iter()
            .map(|&v| vdim_view(&scene, uv, v, &vp).unwrap())
            .collect()
    };
    let (exact_mvc, exact_xy) = (exact(&mvc), exact(&xy));
    let refs = |maps: &[VdimView]| -> Vec<Vec<[f64; 2]>> {
        maps.iter().map(|m| m.coords.clone()).collect()
    };
    let top_index = views.iter().position(|v| v.theta == 0.0).unwrap();
    for (uv_exact, other) in [(&exact_mvc, &exact_xy), (&exact_xy, &exact_mvc)] {
        let top_map = &uv_exact[top_index];
        // The periodic lookup: one tile copy over adds (1, 0).
        let (a, b) = (
            top_map_at(top_map, 0.3, 0.99),
            top_map_at(top_map, 1.3, 0.99),
        );
        assert!((b[0] - a[0] - 1.0).abs() < 1e-12 && (b[1] - a[1]).abs() < 1e-12);
        let own = true_vdim_in(&scene, top_map, &views, &vp).unwrap();
        // The top view reads the map at its texel centres: exact.
        for (p, q) in own[top_index].coords.iter().zip(&top_map.coords) {
            assert!((p[0] - q[0]).abs() < 1e-12 && (p[1] - q[1]).abs() < 1e-12);
        }
        // Every view: the VDIM of that parameterization, up to the bilinear lookup.
        let own_coords = refs(&own);
        let as_slices: Vec<&[[f64; 2]]> = own_coords.iter().map(Vec::as_slice).collect();
        let (mean, p99) = crate::parallax::vdim_error(uv_exact, &as_slices);
        assert!(
            mean < 2e-3 && p99 < 1e-2,
            "same parameterization: {mean}, {p99}"
        );
        // ... and not the other parameterization's VDIM (they differ by 0.03 texels).
        let (cross, _) = crate::parallax::vdim_error(other, &as_slices);
        assert!(cross > 0.01, "other parameterization: {cross}");
    }
    // Bad arguments are typed errors.
    let oblique = exact_mvc.iter().find(|m| m.direction.theta > 0.5).unwrap();
    assert!(matches!(
        true_vdim_in(&scene, oblique, &views, &vp),
        Err(SynthError::Parameter { name: "top", .. })
    ));
    assert!(matches!(
        true_vdim_in(
            &scene,
            &exact_mvc[top_index],
            &views,
            &VdimParams::new(16, 1)
        ),
        Err(SynthError::Length { .. })
    ));
}

/// Pulli at mesh resolution `res` with its MVC (s, t) and geometry image at `m`.
struct Tile {
    scene: Scene,
    uv: Vec<[f64; 2]>,
    gi: btf_param::GeometryImage,
}

fn pulli(res: usize, m: usize) -> Tile {
    let tile = build(Model::Pulli, &ModelParams::new(res, 1)).unwrap();
    let param = ParamMethod::Mvc.parameterize(&tile.mesh).unwrap();
    let gi = geometry_image(&tile.mesh, &param, &tile.material.albedo, m, 2).unwrap();
    Tile {
        scene: Scene::new(&tile.mesh, tile.material.clone()).unwrap(),
        uv: param.uv,
        gi,
    }
}

/// The Pulli mesh with a constant Lambertian (no albedo detail finer than the BTF's texels:
/// what differs is the lookup, not the texture's sampling).
fn pulli_grey(res: usize, m: usize) -> Tile {
    let tile = build(Model::Pulli, &ModelParams::new(res, 1)).unwrap();
    let param = ParamMethod::Mvc.parameterize(&tile.mesh).unwrap();
    let albedo = Albedo::Constant([0.6, 0.5, 0.4]);
    let gi = geometry_image(&tile.mesh, &param, &albedo, m, 2).unwrap();
    let material = Material {
        albedo,
        brdf: Brdf::Lambert,
    };
    Tile {
        scene: Scene::new(&tile.mesh, material).unwrap(),
        uv: param.uv,
        gi,
    }
}

fn mean_de(a: &[Rgb], b: &[Rgb], defined: &[bool], mm: usize) -> f64 {
    let (mut sum, mut count) = (0.0, 0usize);
    for (k, (x, y)) in a.iter().zip(b).enumerate() {
        if defined[k % mm] {
            sum += delta_e76(rgb_to_lab(*x), rgb_to_lab(*y));
            count += 1;
        }
    }
    assert!(count > 0);
    sum / count as f64
}

#[test]
fn from_data_flat_btf_on_pulli_matches_the_geometric_one() {
    // The BTF at twice the Flat-BTF resolution, looked up on the tile's own geometry image.
    // Measured: ΔE76 4.1–5.7 per view (bilinear lookups across shadow edges and steep yarn
    // flanks), 8.7–11.7 when projected along the opposite azimuth.
    let (n, m) = (48, 24);
    let tile = pulli_grey(24, m);
    let views = "grid:3x4@60".parse::<Sampling>().unwrap().directions();
    let lights = "grid:2x3@45".parse::<Sampling>().unwrap().directions();
    let btf = reference_btf_all(&tile.scene, &views, &lights, &params(n)).unwrap();
    let geometric = FlatBtfBuilder::new(&tile.scene, &tile.gi, &lights).unwrap();
    let data = FlatFromData::new(&tile.scene, &tile.gi).unwrap();
    let per_view = lights.len() * n * n;
    let mut des = Vec::new();
    let mut wrong_des = Vec::new();
    for (vi, &v) in views.iter().enumerate() {
        let images = &btf[vi * per_view..(vi + 1) * per_view];
        let flat = data.view(v, images, n, true).unwrap();
        let want = geometric.view(v).unwrap();
        assert_eq!(flat.mask, want.mask, "view {vi}: the tile's own visibility");
        des.push(mean_de(&flat.values, &want.values, &want.mask, m * m));
        if v.theta > 0.5 {
            // Control: the projection along the opposite azimuth is clearly worse.
            let opposite = Direction {
                theta: v.theta,
                phi: v.phi + PI,
            };
            let wrong = data
                .view_with_mask(opposite, &want.mask, images, n, true)
                .unwrap();
            wrong_des.push((
                des[vi],
                mean_de(&wrong.values, &want.values, &want.mask, m * m),
            ));
        }
        // Not periodic: a subset of the periodic mask, all of it at the top view's centre.
        let crop = data.view(v, images, n, false).unwrap();
        assert!(crop.mask.iter().zip(&flat.mask).all(|(&c, &f)| !c || f));
        if v.theta == 0.0 {
            let lost = flat
                .mask
                .iter()
                .zip(&crop.mask)
                .filter(|(f, c)| **f && !**c)
                .count();
            assert!(
                lost <= 4 * m,
                "{lost} texels lost at the border of the top view"
            );
        }
    }
    let mean = des.iter().sum::<f64>() / des.len() as f64;
    let worst = des.iter().copied().fold(0.0, f64::max);
    assert_eq!(wrong_des.len(), 8);
    for (right, wrong) in &wrong_des {
        assert!(
            wrong > &(1.5 * right),
            "ΔE76 {right}, opposite azimuth {wrong}"
        );
    }
    // Oblique views no worse than the top view (all visible, the steepest walls included).
    assert!(
        worst < 1.3 * des[0],
        "worst view {worst}, top view {}",
        des[0]
    );
    assert!(
        mean < 5.5 && worst < 6.5,
        "ΔE76 mean {mean}, worst view {worst}: {des:?}"
    );
}

#[test]
fn from_data_prepare_from_estimated_heights_on_pulli() {
    let (n, res) = (32, 32);
    let tile = pulli(res, n);
    let views = "grid:3x4@60".parse::<Sampling>().unwrap().directions();
    let lights = ubo81();
    let values = reference_btf_all(&tile.scene, &views, &lights, &params(n)).unwrap();
    let shape = BtfShape::new(views.len(), lights.len(), n, n).unwrap();
    let flat: Vec<f32> = values.iter().flatten().copied().collect();
    let btf = Btf::from_f32(shape, flat).unwrap();
    let estimate = estimate_heights(&btf, &views, &lights, &EstimateParams::default()).unwrap();
    let truth = HeightMap::of_scene(&tile.scene, n).unwrap();
    let (rms, shift) = truth.rms_difference(&estimate.heights).unwrap();
    assert!(rms < 0.016, "height RMS error {rms} (H about 0.11)");
    assert!(shift.abs() < 0.008, "constant off by {shift}");
    let exact: Vec<VdimView> = views
        .iter()
        .map(|&v| vdim_view(&tile.scene, &tile.uv, v, &VdimParams::new(n, 1)).unwrap())
        .collect();
    let prepared = prepare_from_btf(
        &btf,
        &views,
        &lights,
        &estimate.heights,
        &FromBtfParams::default(),
        Some(&exact),
    )
    .unwrap();
    assert_eq!(prepared.fbtf.shape(), shape);
    assert!(prepared.notes.is_empty());
    let (mean, p99) = prepared.vdim_error;
    assert!(
        mean < 0.7 && p99 < 3.0,
        "VDIM error mean {mean}, p99 {p99} texels"
    );
    // In the decoder's own parameterization the difference of the two tiles' (s, t) is left
    // out: 0.23 against 0.49 texels (measured).
    let vp = VdimParams::new(n, 1);
    let own = |views: &[Direction], vp: &VdimParams| {
        vdim_error_in_own_parameterization(&tile.scene, &prepared.decoder, views, vp)
    };
    let (own_mean, own_p99) = own(&views, &vp).unwrap();
    assert!(
        own_mean < 0.35 && own_mean < mean && own_p99 >= own_mean,
        "own parameterization: mean {own_mean}, p99 {own_p99} (exact maps: {mean})"
    );
    // A view list unlike the decoder's, one without the top view, another resolution.
    assert!(matches!(
        own(&views[1..], &vp),
        Err(SynthError::Length { .. })
    ));
    let no_top: Vec<Direction> = views
        .iter()
        .map(|&v| {
            if v.theta == 0.0 {
                Direction::from_degrees(5.0, 0.0)
            } else {
                v
            }
        })
        .collect();
    assert!(matches!(
        own(&no_top, &vp),
        Err(SynthError::Parameter { name: "views", .. })
    ));
    assert!(matches!(
        own(&views, &VdimParams::new(2 * n, 1)),
        Err(SynthError::Length { .. })
    ));
    // Against the geometric Flat-BTF of the true tile: masks agree on most texels; values
    // where both are defined differ by about 13 ΔE76 (measured): the two tiles' (s, t) differ,
    // so a texel holds a nearby, not the same, point (a wrong lookup gives far more).
    let geometric = FlatBtfBuilder::new(&tile.scene, &tile.gi, &lights).unwrap();
    let mm = n * n;
    let mut agree = 0usize;
    let mut des = Vec::new();
    for (vi, &v) in views.iter().enumerate() {
        let want = geometric.view(v).unwrap();
        let got = prepared.mask.view_bools(vi);
        agree += got.iter().zip(&want.mask).filter(|(a, b)| a == b).count();
        let both: Vec<bool> = got.iter().zip(&want.mask).map(|(a, b)| *a && *b).collect();
        let decoded: Vec<Rgb> = (0..lights.len())
            .flat_map(|l| {
                let s = prepared.fbtf.slice_values_f32(vi, l);
                s.chunks_exact(3)
                    .map(|c| [c[0], c[1], c[2]])
                    .collect::<Vec<_>>()
            })
            .collect();
        des.push(mean_de(&decoded, &want.values, &both, mm));
    }
    let fraction = agree as f64 / (views.len() * mm) as f64;
    assert!(fraction > 0.8, "mask agreement {fraction}");
    let de_mean = des.iter().sum::<f64>() / des.len() as f64;
    assert!(de_mean < 17.0, "ΔE76 mean {de_mean}: {des:?}");
    // The decoder reconstructs the top view close to the BTF.
    let mut top_values: Vec<Rgb> = (0..lights.len())
        .flat_map(|l| {
            let s = prepared.fbtf.slice_values_f32(0, l);
            s.chunks_exact(3)
                .map(|c| [c[0], c[1], c[2]])
                .collect::<Vec<_>>()
        })
        .collect();
    let rec = prepared.decoder.decode_view(0, &mut top_values).unwrap();
    let all_defined = vec![true; mm];
    let de = mean_de(&rec, &values[..lights.len() * mm], &all_defined, mm);
    assert!(de < 7.0, "top view reconstruction ΔE76 {de}");
}

fn err_name(r: Result<impl std::fmt::Debug>) -> String {
    match r.unwrap_err() {
        SynthError::Parameter { name, .. } => name.to_string(),
        SynthError::Length { what, .. } => what.to_string(),
        other => format!("{other:?}"),
    }
}

/// The zenith and two lights at 45° (azimuths 0° and 90°): the fewest photometric stereo
/// takes.
fn three_lights() -> Vec<Direction> {
    vec![
        Direction::from_degrees(0.0, 0.0),
        Direction::from_degrees(45.0, 0.0),
        Direction::from_degrees(45.0, 90.0),
    ]
}

/// A BTF of views × lights × rows × cols, 0.5 everywhere.
fn grey_btf(v: usize, l: usize, r: usize, c: usize) -> Btf {
    Btf::from_f32(
        BtfShape::new(v, l, r, c).unwrap(),
        vec![0.5; v * l * r * c * 3],
    )
    .unwrap()
}

/// The top view and one at θ = `theta` degrees (φ = 0), [`three_lights`] and the
/// [`grey_btf`] of these views and lights at N = `n`.
fn grey_fixture(n: usize, theta: f64) -> (Vec<Direction>, Vec<Direction>, Btf) {
    let views = vec![top(), Direction::from_degrees(theta, 0.0)];
    (views, three_lights(), grey_btf(2, 3, n, n))
}

#[test]
fn from_data_bad_inputs_are_typed_errors() {
    let n = 4;
    let (views, lights, ok) = grey_fixture(n, 30.0);
    let p = EstimateParams::default();
    assert!(estimate_heights(&ok, &views, &lights, &p).is_ok());
    // No top view.
    let oblique = vec![Direction::from_degrees(15.0, 0.0), views[1]];
    assert_eq!(
        err_name(estimate_heights(&ok, &oblique, &lights, &p)),
        "views"
    );
    // Fewer than 3 lights, lights in one plane.
    assert_eq!(
        err_name(estimate_heights(
            &grey_btf(2, 2, n, n),
            &views,
            &lights[..2],
            &p
        )),
        "light count"
    );
    let same = vec![lights[1]; 3];
    assert_eq!(err_name(estimate_heights(&ok, &views, &same, &p)), "lights");
    // Shapes that do not match.
    assert_eq!(
        err_name(estimate_heights(&ok, &views[..1], &lights, &p)),
        "view directions (BTF views)"
    );
    assert_eq!(
        err_name(estimate_heights(
            &grey_btf(2, 3, n, n + 1),
            &views,
            &lights,
            &p
        )),
        "BTF rows (a square N x N BTF)"
    );
    // Non-finite data, an invalid light, parameters out of range.
    let nan = Btf::from_f32(BtfShape::new(2, 3, n, n).unwrap(), {
        let mut v = vec![0.5; 2 * 3 * n * n * 3];
        v[5] = f32::NAN;
        v
    })
    .unwrap();
    assert_eq!(
        err_name(estimate_heights(&nan, &views, &lights, &p)),
        "BTF value"
    );
    let below = vec![lights[0], lights[1], Direction::from_degrees(95.0, 0.0)];
    assert!(matches!(
        estimate_heights(&ok, &views, &below, &p),
        Err(SynthError::Direction { .. })
    ));
    let bad = EstimateParams {
        photometric: PhotometricParams {
            shadow_threshold: 1.5,
            ..PhotometricParams::default()
        },
        ..p
    };
    assert_eq!(
        err_name(estimate_heights(&ok, &views, &lights, &bad)),
        "shadow threshold"
    );
    let negative = EstimateParams {
        offset: OffsetMode::Lowest(-1.0),
        ..p
    };
    assert_eq!(
        err_name(estimate_heights(&ok, &views, &lights, &negative)),
        "lowest height"
    );
    // The offset needs an oblique view.
    let only_top = grey_btf(1, 3, n, n);
    assert_eq!(
        err_name(estimate_heights(&only_top, &views[..1], &lights, &p)),
        "views"
    );
    let lowest = EstimateParams {
        offset: OffsetMode::LowestOnBase,
        ..p
    };
    assert!(estimate_heights(&only_top, &views[..1], &lights, &lowest).is_ok());
    // Height maps and the Flat-BTF lookup.
    assert_eq!(err_name(HeightMap::new(4, vec![0.0; 15])), "height map");
    assert_eq!(err_name(HeightMap::new(1, vec![f64::INFINITY])), "height");
    let flat = HeightMap::new(n, vec![0.0; n * n]).unwrap();
    assert_eq!(err_name(flat.to_mesh(0)), "mesh cells");
    let hm = HeightMap::new(n, vec![0.05; n * n]).unwrap();
    assert_eq!(
        err_name(prepare_from_btf(
            &ok,
            &views,
            &lights[..2],
            &hm,
            &FromBtfParams::default(),
            None
        )),
        "light directions (BTF lights)"
    );
    let too_many: Vec<VdimView> = Vec::new();
    assert_eq!(
        err_name(prepare_from_btf(
            &ok,
            &views,
            &lights,
            &hm,
            &FromBtfParams::default(),
            Some(&too_many)
        )),
        "exact VDIMs"
    );
    let mesh = hm.to_mesh(n).unwrap();
    let material = Material {
        albedo: Albedo::Constant([0.5; 3]),
        brdf: Brdf::Lambert,
    };
    let scene = Scene::new(&mesh, material).unwrap();
    let param = ParamMethod::Mvc.parameterize(&mesh).unwrap();
    let gi = geometry_image(&mesh, &param, &Albedo::Constant([0.5; 3]), n, 1).unwrap();
    let data = FlatFromData::new(&scene, &gi).unwrap();
    assert_eq!(
        err_name(data.view(top(), &vec![[0.0; 3]; n * n - 1], n, true)),
        "BTF view values (lights x N x N)"
    );
    assert_eq!(
        err_name(data.view_with_mask(top(), &[true; 3], &vec![[0.0; 3]; n * n], n, true)),
        "visibility mask (M x M)"
    );
}

#[test]
fn from_data_prepare_without_exact_vdim_and_for_a_crop() {
    // A flat sample at z = 0.05: every texel visible; the crop masks the border in oblique
    // views and stores the sampled VDIM; no exact VDIM means NaN errors and a note.
    let n = 8;
    let (views, lights, btf) = grey_fixture(n, 45.0);
    let hm = HeightMap::new(n, vec![0.05; n * n]).unwrap();
    let periodic =
        prepare_from_btf(&btf, &views, &lights, &hm, &FromBtfParams::default(), None).unwrap();
    assert!(periodic.vdim_error.0.is_nan() && periodic.notes.len() == 1);
    assert_eq!(
        periodic.side.mode(),
        crate::parallax::ParallaxMode::HeightMap
    );
    assert_eq!(periodic.mask.count_defined(), 2 * n * n);
    let crop = prepare_from_btf(
        &btf,
        &views,
        &lights,
        &hm,
        &FromBtfParams {
            periodic: false,
            ..FromBtfParams::default()
        },
        None,
    )
    .unwrap();
    assert_eq!(crop.side.mode(), crate::parallax::ParallaxMode::Sampled);
    // Top view: only the half texel outside the outer centres is lost (none: the lookups of
    // texel centres stay inside); 45°: a shift of 0.05 tile = 0.4 texel leaves the image on
    // one column.
    assert_eq!(crop.mask.count_defined_view(0), n * n);
    assert_eq!(crop.mask.count_defined_view(1), n * (n - 1));
    for v in 0..2 {
        assert_eq!(crop.mask.view_bools(v), crop.decoder.defined(v));
    }
}
