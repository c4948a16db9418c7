//! Heights from a BTF ([`estimate_heights`]) and their `height-map` side information
//! ([`height_map_side`]).

use std::time::Instant;

use btf_core::{Btf, Direction, Rgb};

use super::maps::{
    HeightMap, NormalMap, PhotometricParams, integrate_normals, photometric_normals,
};
use super::offset::{OffsetMode, RefineParams, estimate_offset, refine_with_parallax};
use super::{TOP_VIEW_THETA, check_btf, view_values};
use crate::error::{Result, SynthError};
#[cfg(doc)]
use crate::flat_pipeline::FlatDecoder;
use crate::flat_pipeline::SideInfo;
use crate::parallax::{self, ParallaxMode, RebuildParams};

/// Parameters of [`estimate_heights`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct EstimateParams {
    /// The photometric-stereo fit and integration.
    pub photometric: PhotometricParams,
    /// How the constant is fixed (default: measured from parallax).
    pub offset: OffsetMode,
    /// Whether to refine the heights with the oblique views ([`refine_with_parallax`],
    /// after the offset, with the offset's lights; default `None`: photometric stereo only).
    pub refine: Option<RefineParams>,
}

/// Heights estimated from a BTF.
#[derive(Debug, Clone, PartialEq)]
pub struct HeightEstimate {
    /// The top view's photometric normals.
    pub normals: NormalMap,
    /// The absolute heights (lowest point at `offset`).
    pub heights: HeightMap,
    /// The height of the lowest point above z = 0.
    pub offset: f64,
    /// Seconds of the normal fit, the integration, the offset and the refinement.
    pub seconds: [f64; 4],
}

/// Heights of a height-field sample from its BTF alone: [`photometric_normals`] of the top
/// view (θ = 0) under every light, [`integrate_normals`], then the constant by
/// `params.offset` (from parallax: the other views under the lights nearest the zenith),
/// then, with `params.refine`, [`refine_with_parallax`] with the same views and lights.
/// Errors: shapes that do not match the directions, a non-square BTF, no top view, fewer
/// than 3 lights (or in one plane), non-finite values, no oblique view for `FromParallax`.
pub fn estimate_heights(
    btf: &Btf,
    views: &[Direction],
    lights: &[Direction],
    params: &EstimateParams,
) -> Result<HeightEstimate> {
    let (top, n) = check_btf(btf, views, lights)?;
    let all: Vec<usize> = (0..lights.len()).collect();
    let clock = Instant::now();
    let top_values = view_values(btf, top, &all);
    let normals = photometric_normals(&top_values, n, lights, &params.photometric)?;
    let t_normals = clock.elapsed().as_secs_f64();
    let clock = Instant::now();
    let relative = integrate_normals(&normals, params.photometric.max_slope)?;
    let t_integrate = clock.elapsed().as_secs_f64();
    let clock = Instant::now();
    // The top view and the oblique views under the lights nearest the zenith.
    let parallax = |count: usize| {
        let mut order = all.clone();
        order.sort_by(|&a, &b| lights[a].theta.total_cmp(&lights[b].theta));
        order.truncate(count.clamp(1, lights.len()));
        let top_l = view_values(btf, top, &order);
        let others: Vec<(Direction, Vec<Rgb>)> = (0..views.len())
            .filter(|&v| views[v].theta >= TOP_VIEW_THETA)
            .map(|v| (views[v], view_values(btf, v, &order)))
            .collect();
        (top_l, others)
    };
    let offset = match params.offset {
        OffsetMode::LowestOnBase => 0.0,
        OffsetMode::Lowest(c) if c >= 0.0 && c.is_finite() => c,
        OffsetMode::Lowest(c) => {
            return Err(SynthError::Parameter {
                name: "lowest height",
                value: c.to_string(),
                expected: "a finite number >= 0",
            });
        }
        OffsetMode::FromParallax(op) => {
            let (top_l, others) = parallax(op.lights);
            let refs: Vec<(Direction, &[Rgb])> =
                others.iter().map(|(d, x)| (*d, x.as_slice())).collect();
            estimate_offset(&relative, &top_l, &refs, &op)?
        }
    };
    let t_offset = clock.elapsed().as_secs_f64();
    let clock = Instant::now();
    let mut heights = relative.shifted(offset);
    if let Some(rp) = params.refine {
        let count = match params.offset {
            OffsetMode::FromParallax(op) => op.lights,
            _ => 1,
        };
        let (top_l, others) = parallax(count);
        let refs: Vec<(Direction, &[Rgb])> =
            others.iter().map(|(d, x)| (*d, x.as_slice())).collect();
        heights = refine_with_parallax(
            &heights,
            &normals,
            &top_l,
            &refs,
            &rp,
            params.photometric.max_slope,
        )?;
    }
    let t_refine = clock.elapsed().as_secs_f64();
    Ok(HeightEstimate {
        heights,
        normals,
        offset,
        seconds: [t_normals, t_integrate, t_offset, t_refine],
    })
}

// ---------------------------------------------------------------------------------------
// Side information

/// The `height-map` side information of the grid tile of `heights` with `cells` × `cells`
/// cells ([`HeightMap::to_mesh`]), for the decoder to rebuild with `params`. Its decoder is
/// [`FlatDecoder::open`]. Errors when the heights make no valid tile or the mode refuses
/// them (a quantization that flips a triangle).
pub fn height_map_side(
    heights: &HeightMap,
    cells: usize,
    params: &RebuildParams,
) -> Result<SideInfo> {
    Ok(SideInfo::Geometry {
        mode: ParallaxMode::HeightMap,
        bytes: height_map_bytes(heights, cells, params)?,
    })
}

pub(super) fn height_map_bytes(
    heights: &HeightMap,
    cells: usize,
    params: &RebuildParams,
) -> Result<Vec<u8>> {
    let mesh = heights.to_mesh(cells)?;
    parallax::encode_geometry(&mesh, ParallaxMode::HeightMap, params).map_err(|why| {
        SynthError::Parameter {
            name: "height map",
            value: why,
            expected: "heights the height-map mode can code",
        }
    })
}
