//! The viewer's pipeline on every built-in model: the GPU renders what `normal-diffuse`
//! stored (per-texel Phong lobes) within the golden tolerance of the CPU reference
//! (ΔE76 mean < 1, p99 < 5), and the stored stream file round-trips. Needs a wgpu adapter
//! (`btf_gpu::test_support`: skipped with a note without one, failing under CI=true).
//!
//! `FLATBTF_VIEW_TEST_RES` sets N = M (default 16, the size CI affords).
#![cfg(feature = "gpu")]

use btf_gpu::{Mesh, Specular, render_cpu};
use btf_meso::models::Model;
use experiments::runner::gpu::fit;
use experiments::runner::model_spec::ModelSpec;
use experiments::view::{read_stream, viewer_plan, viewer_settings, write_stream};
use indicatif::ProgressBar;

#[test]
fn every_model_gpu_matches_cpu_with_per_texel_specular() {
    let Some(renderer) = btf_gpu::test_support::renderer_or_skip() else {
        return;
    };
    let n: usize = std::env::var("FLATBTF_VIEW_TEST_RES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(16);
    let dir = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("view_models");
    std::fs::create_dir_all(&dir).unwrap();
    let mesh = Mesh::sphere(1.0, 128, 64);
    let gmesh = renderer.upload_mesh(&mesh);
    let mut failures = Vec::new();
    for model in Model::ALL {
        let spec = ModelSpec::Builtin(model);
        let (cfg, plan) = viewer_plan(vec![spec.clone()], n).unwrap();
        let f = fit(&cfg, &plan, &spec, &mut Vec::new(), &ProgressBar::hidden()).unwrap();
        let Specular::PerTexel(lobes) = &f.material.specular else {
            panic!(
                "{model}: expected per-texel lobes, got {:?}",
                f.material.specular
            );
        };
        let ks: Vec<f32> = lobes.iter().map(|p| p.ks[0]).collect();
        let hot = ks.iter().filter(|&&k| k > 1.0).count();
        let (lo, hi) = ks
            .iter()
            .fold((f32::INFINITY, 0f32), |(a, b), &k| (a.min(k), b.max(k)));
        // the stored file gives the same material and VDIM
        let path = dir.join(format!("{model}.fbview"));
        let bytes = write_stream(model.name(), n, &f.stream, &f.packed, &f.reference);
        std::fs::write(&path, &bytes).unwrap();
        let stored = read_stream(&path).unwrap();
        assert_eq!(stored.material, f.material, "{model}");
        assert_eq!(stored.vdim, f.vdim, "{model}");
        let gm = renderer.upload_material(&f.material, &f.vdim).unwrap();
        for (k, light) in experiments::runner::gpu::LIGHTS.into_iter().enumerate() {
            let mut s = viewer_settings(256).unwrap();
            s.light = btf_gpu::Light::at(light.0, light.1);
            let gpu = renderer.render(&gmesh, &gm, &s).unwrap();
            let cpu = render_cpu(&mesh, &f.material, &f.vdim, &s).unwrap().image;
            let d = gpu.compare(&cpu).unwrap();
            println!(
                "{model} N={n} light{k}: k_s {lo:.3}..{hi:.3} ({hot} of {} texels > 1), GPU vs CPU ΔE76 mean {:.4} p99 {:.4} max {:.3}, {} px, coverage mismatch {}",
                ks.len(),
                d.mean,
                d.p99,
                d.max,
                d.compared,
                d.coverage_mismatch
            );
            if !(d.mean < 1.0 && d.p99 < 5.0 && d.coverage_mismatch < d.compared / 100) {
                let _ = gpu.save_png(&dir.join(format!("{model}-light{k}-actual.png")));
                let _ = cpu.save_png(&dir.join(format!("{model}-light{k}-expected.png")));
                failures.push(format!("{model} light{k}: {d:?}"));
            }
        }
    }
    assert!(failures.is_empty(), "GPU vs CPU: {failures:?}");
}

#[test]
fn a_damaged_stream_file_is_an_error_not_a_panic() {
    let dir = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("view_models");
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("garbage.fbview");
    for bytes in [
        &b""[..],
        b"FBVW",
        b"FBVW\x01\x00\x00\x00garbage!",
        b"not a stream at all",
    ] {
        std::fs::write(&path, bytes).unwrap();
        let e = read_stream(&path).unwrap_err();
        let line = experiments::one_line(&e);
        assert!(
            line.contains("garbage.fbview") && !line.contains('\n'),
            "{line}"
        );
    }
}
