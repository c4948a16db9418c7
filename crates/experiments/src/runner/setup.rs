//! The per-model setup every experiment shares: tile, parameterization, geometry images, scene.

use super::rows::{Row, Setting};
use super::schema::Plan;
use anyhow::{Context, Result};
use btf_meso::models::{MesoTile, Model, ModelParams, build};
use btf_param::GeometryImage;
use btf_param::Parameterization;
use btf_param::geometry_image::geometry_image;
use btf_param::mvc::mean_value;
use btf_synth::Scene;
use std::time::Instant;

/// Supersampling of the geometry images (S x S samples per Flat-BTF texel).
pub const GI_SUPERSAMPLE: usize = 2;

/// A model ready for synthesis.
pub struct ModelSetup {
    /// The tile.
    #[allow(dead_code)] // kept for experiments that report the tile's own facts
    pub tile: MesoTile,
    /// Its mean value parameterization.
    pub param: Parameterization,
    /// Geometry images at the plan's Flat-BTF resolution.
    pub gi: GeometryImage,
    /// The ray-tracing scene.
    pub scene: Scene,
}

/// Builds the setup of `model` and appends the time of each stage to `rows`.
pub fn setup(plan: &Plan, model: Model, rows: &mut Vec<Row>) -> Result<ModelSetup> {
    let mut stage = |name: &str, clock: Instant| {
        rows.push(Row {
            table: plan.kind().to_string(),
            model: model.to_string(),
            representation: String::new(),
            codec: String::new(),
            setting: Setting::of("stage", name),
            metric: "seconds".into(),
            value: clock.elapsed().as_secs_f64(),
        });
    };
    let clock = Instant::now();
    let tile = build(
        model,
        &ModelParams {
            resolution: plan.mesh_resolution,
            seed: plan.seed,
        },
    )?;
    stage("mesh", clock);
    let clock = Instant::now();
    let param = mean_value(&tile.mesh).with_context(|| format!("cannot parameterize {model}"))?;
    stage("parameterize", clock);
    let clock = Instant::now();
    let gi = geometry_image(
        &tile.mesh,
        &param,
        &tile.material.albedo,
        plan.flat_resolution,
        GI_SUPERSAMPLE,
    )?;
    stage("geometry_image", clock);
    let clock = Instant::now();
    let scene = Scene::new(&tile.mesh, tile.material.clone())?;
    stage("bvh", clock);
    Ok(ModelSetup {
        tile,
        param,
        gi,
        scene,
    })
}
