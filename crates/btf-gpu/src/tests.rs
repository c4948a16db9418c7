//! Unit tests that need no GPU.

use btf_core::Direction;

use crate::cpu::render_cpu;
use crate::error::GpuError;
use crate::material::{FlatMaterial, Phong, Specular};
use crate::mesh::{Mesh, cross, dot};
use crate::settings::{Camera, Light, RenderSettings};
use crate::shading::{VdimParams, indirection, shade, srgb8, tile_frame, to_tile, view_angles};
use crate::vdim_texture::{VdimFormat, VdimTexture, f16_displacement_error};

fn params(v: &VdimTexture) -> VdimParams {
    VdimParams {
        resolution: v.packed.resolution as f32,
        theta_max: v.packed.theta_max as f32,
        alpha_beta: v.packed.alpha_beta().map(|x| x as f32),
    }
}

#[test]
fn meshes_have_orthonormal_frames_aligned_with_uv() {
    for mesh in [
        Mesh::sphere(1.0, 32, 16),
        Mesh::vase(32, 24),
        Mesh::bottle(32, 40),
    ] {
        let segs = 32 + 1;
        let mut checked = 0;
        for (k, v) in mesh.vertices.iter().enumerate() {
            let n = v.normal;
            let t = [v.tangent[0], v.tangent[1], v.tangent[2]];
            assert!((dot(n, n) - 1.0).abs() < 1e-5, "{} normal #{k}", mesh.name);
            assert!((dot(t, t) - 1.0).abs() < 1e-5);
            assert!(dot(n, t).abs() < 1e-5);
            // B = w N x T points along +dP/dv (next profile ring)
            if k + segs < mesh.vertices.len() {
                let q = mesh.vertices[k + segs].position;
                let d = [0, 1, 2].map(|c| q[c] - v.position[c]);
                let b = cross(n, t).map(|c| c * v.tangent[3]);
                if dot(d, d) > 1e-8 {
                    assert!(dot(b, d) > 0.0, "{} bitangent #{k}", mesh.name);
                    checked += 1;
                }
            }
        }
        assert!(checked > 100);
        assert_eq!(mesh.indices.len() % 3, 0);
        assert!(
            mesh.indices
                .iter()
                .all(|&i| (i as usize) < mesh.vertices.len())
        );
    }
    let s = Mesh::sphere(2.0, 16, 8);
    for v in &s.vertices {
        let r = dot(v.position, v.position).sqrt();
        assert!((r - 2.0).abs() < 1e-5);
    }
}

#[test]
fn texture_coords_match_packed_vdim() {
    let v = VdimTexture::analytic_plane(16, 8, 16, 80.0, 0.05, VdimFormat::Rgba32Float).unwrap();
    let p = params(&v);
    let mut worst = 0.0f64;
    for k in 0..500 {
        let x = ((k * 37) % 101) as f32 / 101.0;
        let y = ((k * 53) % 97) as f32 / 97.0;
        let th = ((k * 7) % 89) as f32;
        let ph = ((k * 31) % 360) as f32;
        let (tc, block) = vdim_texture_coords(x, y, th, ph, &p);
        let want = v.packed.texture_coords(
            f64::from(x),
            f64::from(y),
            Direction::from_degrees(f64::from(th), f64::from(ph)),
        );
        worst = worst
            .max((f64::from(tc[0]) - want[0]).abs())
            .max((f64::from(tc[1]) - want[1]).abs());
        assert_eq!(block[0], (x * 16.0).floor() as u32);
    }
    assert!(worst < 1e-5, "worst texture coordinate difference {worst}");
}

/// (x, y, θ°, φ°) → the arguments of vdim_texture_coords.
fn vdim_texture_coords(x: f32, y: f32, th: f32, ph: f32, p: &VdimParams) -> ([f32; 2], [u32; 2]) {
    super::shading::vdim_texture_coords([x, y], th.to_radians(), ph.to_radians(), p)
}

#[test]
fn analytic_plane_decodes_h_tan_theta_at_samples() {
    let h = 0.05;
    for format in [VdimFormat::Rgba32Float, VdimFormat::Rgba16Float] {
        let v = VdimTexture::analytic_plane(8, 8, 16, 80.0, h, format).unwrap();
        let p = params(&v);
        let tol = if format == VdimFormat::Rgba32Float {
            2e-6
        } else {
            3e-4
        };
        for prow in 0..8 {
            for a in 0..16 {
                let th = prow as f64 * 80.0 / 7.0;
                let ph = 360.0 * a as f64 / 16.0;
                let tile = [0.3f32, 0.71];
                let (tc, block) = vdim_texture_coords(tile[0], tile[1], th as f32, ph as f32, &p);
                let texel = v.packed.sample_bilinear(f64::from(tc[0]), f64::from(tc[1]));
                let r = v.reference[block[1] as usize * 8 + block[0] as usize];
                let st = indirection(texel, r, block, tile, (ph as f32).to_radians(), 8.0, true);
                let d = h * th.to_radians().tan();
                let want = [
                    0.3 + d * ph.to_radians().cos(),
                    0.71 + d * ph.to_radians().sin(),
                ];
                for c in 0..2 {
                    assert!(
                        (f64::from(st[c]) - want[c]).abs() < tol,
                        "{format:?} θ {th} φ {ph}: {st:?} vs {want:?}"
                    );
                }
            }
        }
    }
    // the f16 error of the plane's texture, in parameter units
    let v32 = VdimTexture::analytic_plane(8, 8, 16, 80.0, h, VdimFormat::Rgba32Float).unwrap();
    let e = f16_displacement_error(&v32.packed);
    assert!(e > 0.0 && e < 2e-4, "f16 displacement error {e}");
}

#[test]
fn zero_height_is_identity_and_subtexel_switch_quantizes() {
    let v = VdimTexture::analytic_plane(16, 4, 8, 80.0, 0.0, VdimFormat::Rgba16Float).unwrap();
    let p = params(&v);
    for k in 0..200 {
        let tile = [(k as f32 * 0.137) % 1.0, (k as f32 * 0.291) % 1.0];
        let (tc, block) = vdim_texture_coords(tile[0], tile[1], 70.0, 123.0, &p);
        let texel = v.packed.sample_bilinear(f64::from(tc[0]), f64::from(tc[1]));
        let r = v.reference[block[1] as usize * 16 + block[0] as usize];
        let st = indirection(texel, r, block, tile, 2.0, 16.0, true);
        assert!((st[0] - tile[0]).abs() < 1e-6 && (st[1] - tile[1]).abs() < 1e-6);
        let q = indirection(texel, r, block, tile, 2.0, 16.0, false);
        assert!((q[0] - (block[0] as f32 + 0.5) / 16.0).abs() < 1e-6);
    }
}

#[test]
fn shading_closed_forms() {
    let l = [60f32.to_radians().sin(), 0.0, 60f32.to_radians().cos()];
    let v = [0.0, 0.0, 1.0];
    let n = [0.0, 0.0, 1.0];
    let c = shade(n, l, v, [0.5, 0.2, 1.0], None, 2.0);
    assert!((c[0] - 0.5).abs() < 1e-6 && (c[1] - 0.2).abs() < 1e-6 && (c[2] - 1.0).abs() < 1e-6);
    // Phong at the mirror direction: (kd + ks (e + 2)/2) n.l
    let mirror = [-l[0], 0.0, l[2]];
    let p = Phong {
        ks: [0.1; 3],
        exponent: 20.0,
    };
    let c = shade(n, l, mirror, [0.3; 3], Some(p), 1.0);
    assert!((c[0] - (0.3 + 0.1 * 11.0) * 0.5).abs() < 1e-5, "{c:?}");
    // light below the macro surface or the mapped normal
    assert_eq!(
        shade(n, [0.0, 0.6, -0.8], v, [1.0; 3], Some(p), 1.0),
        [0.0; 3]
    );
    let tilted = [0.8, 0.0, 0.6];
    assert_eq!(
        shade(tilted, [-0.8, 0.0, 0.6], v, [1.0; 3], None, 1.0),
        [0.0; 3]
    );
    assert_eq!(
        (srgb8(0.0), srgb8(1.0), srgb8(0.5), srgb8(2.0)),
        (0, 255, 188, 255)
    );
}

#[test]
fn frames_and_angles_never_nan() {
    for (n, t) in [
        ([0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]),
        ([0.0, 0.0, 1.0], [0.0, 0.0, 1.0, -1.0]),
        ([1.0, 0.0, 0.0], [1.0, 0.0, 0.0, 1.0]),
    ] {
        let f = tile_frame(n, t);
        for row in f {
            assert!(row.iter().all(|c| c.is_finite()));
            assert!((dot(row, row) - 1.0).abs() < 1e-5);
        }
        let v = to_tile(&f, [0.0, 0.0, 0.0]);
        let (th, ph) = view_angles(v);
        assert!(th.is_finite() && ph.is_finite() && (0.0..std::f32::consts::TAU).contains(&ph));
    }
}

#[test]
fn cpu_lambert_sphere_centre_pixel() {
    // flat normals, white-ish diffuse, light from the eye: centre pixel = kd (n.l = 1)
    let m = 4;
    let mat = FlatMaterial {
        resolution: m,
        normals: vec![[0.0, 0.0, 1.0]; m * m],
        diffuse: vec![[0.5, 0.25, 0.125]; m * m],
        specular: Specular::None,
    };
    let vdim = VdimTexture::analytic_plane(4, 2, 4, 80.0, 0.0, VdimFormat::Rgba16Float).unwrap();
    let settings = RenderSettings {
        width: 65,
        height: 65,
        camera: Camera {
            azimuth_deg: 0.0,
            elevation_deg: 0.0,
            distance: 4.0,
            fov_deg: 40.0,
        },
        light: Light::at(90.0, 0.0),
        ..Default::default()
    };
    let f = render_cpu(&Mesh::sphere(1.0, 64, 32), &mat, &vdim, &settings).unwrap();
    assert!(f.image.covered(32, 32) && !f.image.covered(0, 0));
    let p = f.image.pixels[32 * 65 + 32];
    assert_eq!([p[0], p[1], p[2]], [srgb8(0.5), srgb8(0.25), srgb8(0.125)]);
    // the disc covers about π r² pixels, r = 4 tan(asin(1/4)) ... projected radius
    let r_px = (1.0f64 / 15f64.sqrt()) / 20f64.to_radians().tan() * 32.5;
    let area = std::f64::consts::PI * r_px * r_px;
    let cov = f.image.coverage() as f64;
    assert!((cov - area).abs() / area < 0.03, "coverage {cov} vs {area}");
}

#[test]
fn bad_inputs_are_named_errors() {
    let mut mat = FlatMaterial::bumpy_checker(8, 0.01, 1, 2, [[0.2; 3], [0.8; 3]]);
    mat.diffuse.pop();
    match mat.validate() {
        Err(GpuError::Length {
            what: "diffuse",
            found: 63,
            expected: 64,
        }) => {}
        other => panic!("{other:?}"),
    }
    assert!(VdimTexture::analytic_plane(8, 1, 4, 80.0, 0.1, VdimFormat::Rgba16Float).is_err());
    assert!(VdimTexture::analytic_plane(8, 4, 4, 95.0, 0.1, VdimFormat::Rgba16Float).is_err());
    let v = VdimTexture::analytic_plane(4, 2, 2, 80.0, 0.1, VdimFormat::Rgba16Float).unwrap();
    let e = VdimTexture::new(&v.packed, &[[0.0, 0.0]; 3], VdimFormat::Rgba16Float).unwrap_err();
    assert!(e.to_string().contains("reference"), "{e}");
    let s = RenderSettings {
        width: 0,
        ..Default::default()
    };
    assert!(s.validate().unwrap_err().to_string().contains("image size"));
}
