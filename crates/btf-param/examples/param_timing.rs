//! Times the parameterization and the geometry images of the four models.
//!
//! `cargo run --release -p btf-param --example param_timing [RESOLUTION] [GI_RESOLUTION]`
//! (defaults: the finest shipped resolution and 256).

use std::time::Instant;

use btf_meso::models::{Model, ModelParams, SHIPPED_RESOLUTIONS, build};
use btf_param::{distortion, geometry_image, mean_value};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let resolution: usize = match args.next() {
        Some(a) => a.parse()?,
        None => SHIPPED_RESOLUTIONS[SHIPPED_RESOLUTIONS.len() - 1],
    };
    let gi_res: usize = match args.next() {
        Some(a) => a.parse()?,
        None => 256,
    };
    for model in Model::ALL {
        let tile = build(model, &ModelParams::new(resolution, 1))?;
        let t0 = Instant::now();
        let lp = btf_param::boundary_loop(&tile.mesh)?;
        let t_loop = t0.elapsed().as_secs_f64();
        let t0 = Instant::now();
        let w = btf_param::mvc::weight_contributions(&tile.mesh)?;
        let t_w = t0.elapsed().as_secs_f64();
        println!(
            "  boundary loop ({} vertices) {t_loop:.4} s, weights ({}) {t_w:.4} s",
            lp.len(),
            w.len()
        );
        let t0 = Instant::now();
        let param = mean_value(&tile.mesh)?;
        let t_mvc = t0.elapsed().as_secs_f64();
        let d = distortion(&tile.mesh, &param);
        let mut gi_times = Vec::new();
        for ss in [1, 2, 4] {
            let t = Instant::now();
            let gi = geometry_image(&tile.mesh, &param, &tile.material.albedo, gi_res, ss)?;
            gi_times.push(format!(
                "ss{ss} {:.3} s (coverage {})",
                t.elapsed().as_secs_f64(),
                gi.coverage
            ));
        }
        let t = Instant::now();
        let flat = btf_meso::Albedo::Constant([0.5; 3]);
        geometry_image(&tile.mesh, &param, &flat, gi_res, 4)?;
        gi_times.push(format!(
            "ss4 constant albedo {:.3} s",
            t.elapsed().as_secs_f64()
        ));
        println!(
            "{model} n={resolution} {} triangles: mean_value {t_mvc:.3} s; geometry image {gi_res}^2: {}\n  {d}",
            tile.mesh.triangles.len(),
            gi_times.join(", ")
        );
    }
    Ok(())
}
