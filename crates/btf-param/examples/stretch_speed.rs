//! Times the stretch-minimizing parameterization against mean value coordinates on the four
//! models and prints their distortion figures.
//!
//! `cargo run --release -p btf-param --example stretch_speed [RESOLUTION] [EXPONENT]
//! [ITERATIONS] [MIN_IMPROVEMENT]` (defaults: 224, i.e. 100 352 triangles, and
//! `StretchParams::default()`).

use std::time::Instant;

use btf_meso::models::{Model, ModelParams, build};
use btf_param::{StretchParams, distortion, mean_value, stretch_minimizing_report};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let resolution: usize = match args.next() {
        Some(a) => a.parse()?,
        None => 224,
    };
    let mut params = StretchParams::default();
    if let Some(a) = args.next() {
        params.exponent = a.parse()?;
    }
    if let Some(a) = args.next() {
        params.iterations = a.parse()?;
    }
    if let Some(a) = args.next() {
        params.min_improvement = a.parse()?;
    }
    for model in Model::ALL {
        let tile = build(model, &ModelParams::new(resolution, 1))?;
        let t0 = Instant::now();
        let mvc = mean_value(&tile.mesh)?;
        let t_mvc = t0.elapsed().as_secs_f64();
        let d_mvc = distortion(&tile.mesh, &mvc);
        let t0 = Instant::now();
        let r = stretch_minimizing_report(&tile.mesh, &params)?;
        let t_stretch = t0.elapsed().as_secs_f64();
        let d = distortion(&tile.mesh, &r.param);
        let history: Vec<String> = r.l2_history.iter().map(|l| format!("{l:.4}")).collect();
        println!(
            "{model} n={resolution} ({} triangles): mvc {t_mvc:.3} s, stretch {t_stretch:.3} s \
             ({} re-solves, best {}, stop: {})\n  L2 history {}\n  mvc:     {d_mvc}\n  stretch: {d}",
            tile.mesh.triangles.len(),
            r.iterations_used,
            r.best_iteration,
            r.stop,
            history.join(" "),
        );
    }
    Ok(())
}
