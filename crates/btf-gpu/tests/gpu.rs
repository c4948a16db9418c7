//! Tests that need a wgpu adapter (a GPU, or lavapipe from mesa-vulkan-drivers on CPU-only
//! machines). Without an adapter they pass after one line saying they did not run and why,
//! except under CI (`CI=true`), where they fail (`btf_gpu::test_support`).

use std::path::PathBuf;

use btf_gpu::{
    Camera, FlatMaterial, Light, Mesh, Phong, RenderSettings, RgbaImage, Specular, VdimFormat,
    VdimTexture, render_cpu,
};

/// The renderer of a test, or `return` from the test where it is skipped.
macro_rules! renderer {
    () => {
        match btf_gpu::test_support::renderer_or_skip() {
            Some(r) => r,
            None => return,
        }
    };
}

fn out_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("btf-gpu")
}

fn material() -> FlatMaterial {
    FlatMaterial::bumpy_checker(64, 0.012, 3, 8, [[0.75, 0.35, 0.2], [0.85, 0.85, 0.8]])
}

fn golden_settings(size: u32) -> RenderSettings {
    RenderSettings {
        width: size,
        height: size,
        camera: Camera {
            azimuth_deg: 25.0,
            elevation_deg: 20.0,
            distance: 3.0,
            fov_deg: 45.0,
        },
        light: Light::at(45.0, 40.0),
        repeat: [8.0, 4.0],
        ..Default::default()
    }
}

fn save_failure(name: &str, actual: &RgbaImage, expected: &RgbaImage) -> String {
    let dir = out_dir();
    let a = dir.join(format!("{name}-actual.png"));
    let e = dir.join(format!("{name}-expected.png"));
    let d = dir.join(format!("{name}-difference.png"));
    let _ = actual.save_png(&a);
    let _ = expected.save_png(&e);
    if let Ok(diff) = actual.difference_image(expected, 25.0) {
        let _ = diff.save_png(&d);
    }
    format!("{}, {}, {}", a.display(), e.display(), d.display())
}

#[test]
fn golden_gpu_matches_cpu_reference() {
    let r = renderer!();
    let mat = material();
    let vdim = VdimTexture::analytic_plane(64, 8, 16, 80.0, 0.05, VdimFormat::Rgba16Float).unwrap();
    let mesh = Mesh::sphere(1.0, 96, 48);
    let s = golden_settings(256);
    let gm = r.upload_material(&mat, &vdim).unwrap();
    let gpu = r.render(&r.upload_mesh(&mesh), &gm, &s).unwrap();
    let cpu = render_cpu(&mesh, &mat, &vdim, &s).unwrap().image;
    let d = gpu.compare(&cpu).unwrap();
    println!(
        "golden: adapter {} ({}), {} px compared, coverage mismatch {}, ΔE76 mean {:.4} p99 {:.4} max {:.3}",
        r.adapter_info().name,
        r.adapter_info().backend,
        d.compared,
        d.coverage_mismatch,
        d.mean,
        d.p99,
        d.max
    );
    let ok = d.compared > 20_000
        && d.mean < 1.0
        && d.p99 < 5.0
        && d.coverage_mismatch < d.compared / 100;
    if !ok {
        panic!(
            "golden test failed: {d:?}; images: {}",
            save_failure("golden", &gpu, &cpu)
        );
    }
}

/// Per-texel Phong lobes (k_s and exponent varying over the tile): the GPU samples the
/// specular texture as the CPU reference does, and the lobes show (the image differs from
/// the same material with one lobe of the mean k_s, and from no lobe).
#[test]
fn per_texel_specular_matches_cpu_reference_and_shows() {
    let r = renderer!();
    let mut mat = material();
    let m = mat.resolution;
    let lobes: Vec<Phong> = (0..m * m)
        .map(|k| {
            let (i, j) = (k % m, k / m);
            // stripes of shiny and matte texels, exponent growing along t
            let ks = if (i / 8) % 2 == 0 { 0.6 } else { 0.0 };
            Phong {
                ks: [ks, ks * 0.9, ks * 0.8],
                exponent: 10.0 + 60.0 * j as f32 / m as f32,
            }
        })
        .collect();
    let mean_ks = lobes.iter().map(|p| p.ks[0]).sum::<f32>() / lobes.len() as f32;
    mat.specular = Specular::PerTexel(lobes);
    let vdim = VdimTexture::analytic_plane(64, 8, 16, 80.0, 0.05, VdimFormat::Rgba16Float).unwrap();
    let mesh = Mesh::sphere(1.0, 96, 48);
    // the light near the eye, so highlights cover the sphere's centre
    let s = RenderSettings {
        light: Light::at(70.0, 25.0),
        ..golden_settings(256)
    };
    let gmesh = r.upload_mesh(&mesh);
    let gpu = r
        .render(&gmesh, &r.upload_material(&mat, &vdim).unwrap(), &s)
        .unwrap();
    let cpu = render_cpu(&mesh, &mat, &vdim, &s).unwrap().image;
    let d = gpu.compare(&cpu).unwrap();
    println!("per-texel specular: GPU vs CPU {d:?}");
    if !(d.compared > 20_000
        && d.mean < 1.0
        && d.p99 < 5.0
        && d.coverage_mismatch < d.compared / 100)
    {
        panic!(
            "per-texel specular: GPU vs CPU {d:?}; images: {}",
            save_failure("specular", &gpu, &cpu)
        );
    }
    let mut uniform = mat.clone();
    uniform.specular = Specular::Uniform(Phong {
        ks: [mean_ks; 3],
        exponent: 40.0,
    });
    let gpu_u = r
        .render(&gmesh, &r.upload_material(&uniform, &vdim).unwrap(), &s)
        .unwrap();
    let cpu_u = render_cpu(&mesh, &uniform, &vdim, &s).unwrap().image;
    let du = gpu_u.compare(&cpu_u).unwrap();
    assert!(du.mean < 1.0 && du.p99 < 5.0, "uniform lobe: {du:?}");
    let mut none = mat.clone();
    none.specular = Specular::None;
    let gpu_n = r
        .render(&gmesh, &r.upload_material(&none, &vdim).unwrap(), &s)
        .unwrap();
    let vs_uniform = gpu.compare(&gpu_u).unwrap();
    let vs_none = gpu.compare(&gpu_n).unwrap();
    println!("per-texel vs uniform {vs_uniform:?}, vs none {vs_none:?}");
    assert!(vs_uniform.mean > 1.0, "{vs_uniform:?}");
    assert!(vs_none.mean > 1.0, "{vs_none:?}");
    // a wrong-length map is a named error
    let mut bad = mat.clone();
    bad.specular = Specular::PerTexel(vec![Phong {
        ks: [0.1; 3],
        exponent: 10.0,
    }]);
    assert!(
        r.upload_material(&bad, &vdim)
            .unwrap_err()
            .to_string()
            .contains("specular")
    );
}

#[test]
fn every_wgsl_file_validates_with_naga() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../shaders");
    let mut count = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().and_then(|e| e.to_str()) != Some("wgsl") {
            continue;
        }
        let src = std::fs::read_to_string(&path).unwrap();
        let module = naga::front::wgsl::parse_str(&src)
            .unwrap_or_else(|e| panic!("{}: {}", path.display(), e.emit_to_string(&src)));
        naga::valid::Validator::new(
            naga::valid::ValidationFlags::all(),
            naga::valid::Capabilities::empty(),
        )
        .validate(&module)
        .unwrap_or_else(|e| panic!("{}: {}", path.display(), e.emit_to_string(&src)));
        assert!(module.entry_points.len() >= 2, "{}", path.display());
        count += 1;
    }
    assert!(count >= 1, "no WGSL file in {}", dir.display());
    assert_eq!(
        btf_gpu::SHADER_SOURCE,
        std::fs::read_to_string(dir.join("flat_btf.wgsl")).unwrap()
    );
}

fn luminance(p: [f32; 3]) -> f32 {
    0.2126 * p[0] + 0.7152 * p[1] + 0.0722 * p[2]
}

#[test]
fn grazing_views_have_no_speckles_or_cracks() {
    let r = renderer!();
    let mat = FlatMaterial::bumpy_checker(64, 0.004, 4, 8, [[0.25, 0.3, 0.35], [0.75, 0.7, 0.6]]);
    let vdim = VdimTexture::analytic_plane(64, 8, 16, 80.0, 0.05, VdimFormat::Rgba16Float).unwrap();
    let mesh = Mesh::sphere(1.0, 96, 48);
    let s = RenderSettings {
        width: 200,
        height: 200,
        camera: Camera {
            azimuth_deg: 0.0,
            elevation_deg: 10.0,
            distance: 2.4,
            fov_deg: 55.0,
        },
        light: Light::at(90.0, 90.0),
        ..Default::default()
    };
    let gm = r.upload_material(&mat, &vdim).unwrap();
    let img = r.render(&r.upload_mesh(&mesh), &gm, &s).unwrap();
    let cpu = render_cpu(&mesh, &mat, &vdim, &s).unwrap();
    let (w, h) = (s.width as i64, s.height as i64);
    let cov = img.coverage();
    assert!(
        cov as f64 > 0.4 * (w * h) as f64,
        "sphere covers only {cov} px"
    );
    let (mut speckles, mut cracks, mut lit) = (0, 0, 0);
    for y in 1..h - 1 {
        for x in 1..w - 1 {
            let (xu, yu) = (x as u32, y as u32);
            let nb4 = [(1, 0), (-1, 0), (0, 1), (0, -1)]
                .iter()
                .all(|(dx, dy)| img.covered((x + dx) as u32, (y + dy) as u32));
            if !img.covered(xu, yu) {
                if nb4 {
                    cracks += 1;
                }
                continue;
            }
            let k = (y * w + x) as usize;
            if cpu.geometric_nl[k] <= 0.2 || !cpu.image.covered(xu, yu) {
                continue;
            }
            lit += 1;
            let mut nb: Vec<f32> = Vec::new();
            for dy in -1..=1 {
                for dx in -1..=1 {
                    if img.covered((x + dx) as u32, (y + dy) as u32) {
                        nb.push(luminance(img.linear((x + dx) as u32, (y + dy) as u32)));
                    }
                }
            }
            nb.sort_by(f32::total_cmp);
            let median = nb[nb.len() / 2];
            if luminance(img.linear(xu, yu)) < 0.01 * median {
                speckles += 1;
            }
        }
    }
    println!("grazing: {cov} covered, {lit} lit checked, {speckles} speckles, {cracks} cracks");
    assert!(lit > 3000, "too few lit pixels checked: {lit}");
    if speckles > 0 || cracks > 0 {
        panic!(
            "{speckles} speckles, {cracks} cracks; images: {}",
            save_failure("grazing", &img, &cpu.image)
        );
    }
    // and the CPU reference agrees at grazing angles too
    let d = img.compare(&cpu.image).unwrap();
    assert!(d.mean < 1.0 && d.p99 < 5.0, "grazing GPU vs CPU {d:?}");
}

/// A far, narrow camera over a large plane: the view direction is nearly constant, so
/// the VDIM of a plane at height h shifts the texture by h tan θ (cos φ, sin φ).
fn plane_settings(theta_deg: f32, phi_deg: f32) -> RenderSettings {
    RenderSettings {
        width: 160,
        height: 160,
        camera: Camera {
            azimuth_deg: phi_deg,
            elevation_deg: 90.0 - theta_deg,
            distance: 100.0,
            fov_deg: 1.0,
        },
        light: Light::at(30.0, 200.0),
        repeat: [6.0, 6.0],
        ..Default::default()
    }
}

#[test]
fn vdim_on_off_shift_and_identity() {
    let r = renderer!();
    let mat = material();
    let mesh = r.upload_mesh(&Mesh::plane(6.0, 4));
    let theta = 4.0 * 80.0 / 7.0; // a sampled polar angle of grid:8x16@80
    let phi = 45.0;
    let h = 0.05f32;
    let on = plane_settings(theta, phi);
    let off = RenderSettings { vdim: false, ..on };
    let raised = r
        .upload_material(
            &mat,
            &VdimTexture::analytic_plane(64, 8, 16, 80.0, h.into(), VdimFormat::Rgba16Float)
                .unwrap(),
        )
        .unwrap();
    let flat = r
        .upload_material(
            &mat,
            &VdimTexture::analytic_plane(64, 8, 16, 80.0, 0.0, VdimFormat::Rgba16Float).unwrap(),
        )
        .unwrap();
    let img_on = r.render(&mesh, &raised, &on).unwrap();
    let img_off = r.render(&mesh, &raised, &off).unwrap();
    assert_eq!(img_on.coverage(), (160 * 160) as usize);
    // the expected shift, applied to the plain normal mapping as a tile offset
    let d = h * theta.to_radians().tan();
    let shifted = RenderSettings {
        uv_offset: [d * phi.to_radians().cos(), d * phi.to_radians().sin()],
        ..off
    };
    let img_shift = r.render(&mesh, &raised, &shifted).unwrap();
    let on_off = img_on.compare(&img_off).unwrap();
    let on_shift = img_on.compare(&img_shift).unwrap();
    let flat_on = r.render(&mesh, &flat, &on).unwrap();
    let flat_id = flat_on.compare(&img_off).unwrap();
    println!("on vs off {on_off:?}\non vs shifted off {on_shift:?}\nh=0 on vs off {flat_id:?}");
    let dir = out_dir();
    let _ = img_on.save_png(&dir.join("plane-vdim-on.png"));
    let _ = img_off.save_png(&dir.join("plane-vdim-off.png"));
    let _ = img_shift.save_png(&dir.join("plane-vdim-off-shifted.png"));
    assert!(
        on_off.mean > 5.0,
        "VDIM on and off should differ: {on_off:?}"
    );
    assert!(
        on_shift.mean < 0.6 && on_shift.p99 < 4.0,
        "VDIM on should equal off shifted by h tanθ: {on_shift:?}"
    );
    assert!(
        flat_id.mean < 0.05 && flat_id.max < 1.0,
        "h = 0: VDIM on and off should be identical: {flat_id:?}"
    );
}

/// Checks an fps measurement of `frames` frames of `width × height`: every frame finished
/// (counted by the GPU's completion callbacks, so a measurement that stops the clock before
/// the GPU is done reads fewer), and fps, frames and seconds agree.
fn check_fps(f: &btf_gpu::FpsStat, frames: usize, width: u32, height: u32) {
    assert_eq!(
        f.frames, frames,
        "frames finished within the measurement: {f:?}"
    );
    assert_eq!((f.width, f.height), (width, height), "{f:?}");
    assert!(
        f.seconds.is_finite() && f.seconds > 0.0 && f.seconds < 600.0,
        "{f:?}"
    );
    assert!(
        (f.fps * f.seconds - frames as f64).abs() <= 1e-9 * frames as f64,
        "fps × seconds should be the frame count: {f:?}"
    );
    assert!(!f.adapter.is_empty() && !f.backend.is_empty() && !f.device_type.is_empty());
}

#[test]
fn fps_counts_every_finished_frame() {
    let r = renderer!();
    let mat = material();
    let vdim = VdimTexture::analytic_plane(32, 8, 16, 80.0, 0.05, VdimFormat::Rgba16Float).unwrap();
    let gm = r.upload_material(&mat, &vdim).unwrap();
    let mesh = r.upload_mesh(&Mesh::sphere(1.0, 48, 24));
    let f = r
        .measure_fps(&mesh, &gm, &golden_settings(256), 20)
        .unwrap();
    println!("fps {f:?}");
    check_fps(&f, 20, 256, 256);
    assert!(r.measure_fps(&mesh, &gm, &golden_settings(256), 0).is_err());
}

#[test]
fn rgba32_vdim_matches_rgba16_within_f16_error() {
    let r = renderer!();
    let mat = material();
    let s = golden_settings(128);
    let sphere = Mesh::sphere(1.0, 64, 32);
    let mesh = r.upload_mesh(&sphere);
    let v16 = VdimTexture::analytic_plane(64, 8, 16, 80.0, 0.05, VdimFormat::Rgba16Float).unwrap();
    let v32 = VdimTexture::analytic_plane(64, 8, 16, 80.0, 0.05, VdimFormat::Rgba32Float).unwrap();
    let a = r
        .render(&mesh, &r.upload_material(&mat, &v16).unwrap(), &s)
        .unwrap();
    // The f32 VDIM rendered by the CPU reference: compared on every adapter, with
    // FLOAT32_FILTERABLE or without.
    let cpu32 = render_cpu(&sphere, &mat, &v32, &s).unwrap().image;
    let d_cpu = a.compare(&cpu32).unwrap();
    println!(
        "GPU Rgba16Float vs CPU Rgba32Float VDIM: {d_cpu:?}; f16 displacement error {:.3e}",
        btf_gpu::f16_displacement_error(&v32.packed)
    );
    assert!(d_cpu.compared > 5000, "{d_cpu:?}");
    assert!(d_cpu.mean < 0.5 && d_cpu.p99 < 5.0, "{d_cpu:?}");
    let filterable = r
        .device()
        .features()
        .contains(wgpu::Features::FLOAT32_FILTERABLE);
    match r.upload_material(&mat, &v32) {
        Ok(g32) => {
            assert!(
                filterable,
                "an Rgba32Float VDIM uploaded without FLOAT32_FILTERABLE"
            );
            let b = r.render(&mesh, &g32, &s).unwrap();
            let d = a.compare(&b).unwrap();
            println!("GPU Rgba16Float vs GPU Rgba32Float VDIM: {d:?}");
            assert!(d.compared > 5000 && d.mean < 0.5, "{d:?}");
            let d = b.compare(&cpu32).unwrap();
            assert!(
                d.mean < 1.0 && d.p99 < 5.0,
                "GPU vs CPU, Rgba32Float: {d:?}"
            );
        }
        Err(e) => {
            println!("no FLOAT32_FILTERABLE: compared with the CPU reference only ({e})");
            assert!(
                !filterable && e.to_string().contains("FLOAT32_FILTERABLE"),
                "{e}"
            );
        }
    }
}

#[test]
fn render_set_writes_pngs_and_rows() {
    let r = renderer!();
    let dir = out_dir().join("set");
    let job = btf_gpu::Job {
        materials: vec![btf_gpu::SetMaterial {
            name: "checker".into(),
            material: material(),
            vdim: VdimTexture::analytic_plane(32, 4, 8, 80.0, 0.05, VdimFormat::Rgba16Float)
                .unwrap(),
        }],
        meshes: vec![Mesh::vase(32, 24), Mesh::bottle(32, 40)],
        lights: vec![Light::default(), Light::at(70.0, 200.0)],
        settings: RenderSettings {
            width: 96,
            height: 96,
            camera: Camera {
                distance: 4.0,
                ..Default::default()
            },
            ..Default::default()
        },
        out_dir: dir.clone(),
        fps_frames: 2,
    };
    let rows = btf_gpu::render_set(&r, &[job]).unwrap();
    assert_eq!(rows.len(), 4);
    for row in &rows {
        let img = image::open(&row.png).unwrap();
        assert_eq!((img.width(), img.height()), (96, 96));
        assert!(row.coverage > 500, "{row:?}");
        // the PNG shows the mesh: at least its coverage differs from the background corner
        let rgb = img.to_rgb8();
        let corner = *rgb.get_pixel(0, 0);
        let shown = rgb.pixels().filter(|p| **p != corner).count();
        assert!(shown * 10 >= row.coverage * 9, "{shown} shown px, {row:?}");
        check_fps(row.fps.as_ref().expect("fps measured"), 2, 96, 96);
    }
}
