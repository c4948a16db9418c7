//! The per-model setup every experiment shares: tile, parameterization, geometry images, scene.

use super::model_spec::ModelSpec;
use super::rows::{Row, Setting};
use super::schema::Parameterization;
use super::schema::Plan;
use anyhow::{Context, Result};
use btf_core::Direction;
use btf_meso::models::{MesoTile, ModelParams};
use btf_param::GeometryImage;
use btf_param::Parameterization as Uv;
use btf_param::geometry_image::geometry_image;
use btf_synth::Scene;
use btf_synth::reference::{ReferenceParams, Visibility};
use std::time::Instant;

/// Supersampling of the geometry images (S x S samples per Flat-BTF texel).
pub const GI_SUPERSAMPLE: usize = 2;

/// A model ready for synthesis.
pub struct ModelSetup {
    /// The tile.
    #[allow(dead_code)] // kept for experiments that report the tile's own facts
    pub tile: MesoTile,
    /// Its parameterization (the plan's `parameterization`).
    pub param: Uv,
    /// Geometry images at the plan's Flat-BTF resolution.
    pub gi: GeometryImage,
    /// The ray-tracing scene.
    pub scene: Scene,
}

/// Builds the setup of `model` and appends the time of each stage to `rows`.
pub fn setup(plan: &Plan, model: &ModelSpec, rows: &mut Vec<Row>) -> Result<ModelSetup> {
    let model_name = model.to_string();
    let mut stage = |name: &str, clock: Instant| {
        let setting = Setting::of("stage", name);
        let secs = clock.elapsed().as_secs_f64();
        rows.push(Row::new(
            plan.kind(),
            &model_name,
            "",
            "",
            setting,
            "seconds",
            secs,
        ));
    };
    let clock = Instant::now();
    let tile = model.tile(&ModelParams::new(plan.mesh_resolution, plan.seed))?;
    stage("mesh", clock);
    let clock = Instant::now();
    let param = parameterize(plan.parameterization, &tile.mesh).with_context(|| {
        format!(
            "cannot parameterize {model} ({})",
            plan.parameterization.name()
        )
    })?;
    stage("parameterize", clock);
    let clock = Instant::now();
    let (albedo, m) = (&tile.material.albedo, plan.flat_resolution);
    let gi = geometry_image(&tile.mesh, &param, albedo, m, GI_SUPERSAMPLE)?;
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

/// The (s, t) of `mesh` by `how`; `file` checks the tile's own coordinates: inside the unit
/// square and no triangle flipped.
pub fn parameterize(how: Parameterization, mesh: &btf_meso::Mesh) -> Result<Uv> {
    let Some(method) = how.method() else {
        let param = Uv::from_mesh_uvs(mesh).context("the tile has no texture coordinates (vt)")?;
        if let Some((v, uv)) = param
            .uv
            .iter()
            .enumerate()
            .find(|(_, p)| !p.iter().all(|c| (0.0..=1.0).contains(c)))
        {
            anyhow::bail!("vertex {v} has (s, t) = {uv:?}, expected both in [0, 1]");
        }
        let report = btf_param::distortion(mesh, &param);
        if report.flipped > 0 {
            anyhow::bail!(
                "{} of its {} triangles are flipped or degenerate in (s, t) (expected none)",
                report.flipped,
                report.triangles
            );
        }
        return Ok(param);
    };
    Ok(method.parameterize(mesh)?)
}

/// The setup's stage rows, the setup, and the plan's view and light directions.
pub type Prelude = (Vec<Row>, ModelSetup, Vec<Direction>, Vec<Direction>);

/// What every per-model experiment starts from: the [`setup`] of `model` with its stage rows
/// (to which the experiment appends its own), and the plan's view and light directions.
pub fn prelude(plan: &Plan, model: &ModelSpec) -> Result<Prelude> {
    let mut rows = Vec::new();
    let s = setup(plan, model, &mut rows)?;
    Ok((rows, s, plan.views.directions(), plan.lights.directions()))
}

/// The plan's reference BTF parameters with exact visibility (the tables' ground truth).
pub fn exact_reference(plan: &Plan) -> ReferenceParams {
    ReferenceParams {
        resolution: plan.resolution,
        samples_per_axis: plan.spp,
        visibility: Visibility::Exact,
    }
}
