//! The true VDIM of a height-field tile in another tile's parameterization
//! ([`true_vdim_in`]), the reference the VDIM built from estimated heights is measured against.
//!
//! A VDIM is relative to a parameterization: `VDIM_v(i, j)` is the (s, t) of the surface point
//! the ray of BTF texel (i, j) sees in view v. Heights estimated from a BTF give a tile of
//! their own, with its own mean value parameterization, so its VDIM differs from the exact
//! VDIM of the true tile (its parameterization) even where every height is right: the two
//! parameterizations file the same surface point under different (s, t). What the Flat-BTF
//! built from the data needs is that each of its texels is looked up where *its* surface point
//! appears, so the reference is the true tile's geometry filed under the estimated tile's
//! parameterization: for a height field both tiles hold one point over each (x, y), the
//! same surface point, and the top view (θ = 0) of the estimated tile is the map from (x, y)
//! to its (s, t).
//!
//! [`true_vdim_in`] therefore casts each BTF texel's ray into the true tile, takes the hit's
//! unwrapped (x, y) and reads the estimated tile's top-view VDIM there (bilinear over the
//! N × N texel centres, periodic with the tile copy's offset added). In the top view it equals
//! the estimated tile's own map; for a tile rebuilt from the true heights it is that tile's
//! VDIM up to the grid tile's resampling of the mesh.

use btf_core::Direction;
use glam::DVec3;

use crate::error::{Result, SynthError, check_direction};
use crate::flat_pipeline::FlatDecoder;
use crate::parallel::ParallelCaster;
use crate::scene::Scene;
use crate::vdim::{VdimParams, VdimView, cast_view};

/// The unwrapped (s, t) of the top-view map `top` at unwrapped tile position (x, y): bilinear
/// over the texel centres `((i + ½) / N, (j + ½) / N)`; a tap in tile copy (ox, oy) reads texel
/// (i mod N, j mod N) plus (ox, oy). `top` holds N × N coordinates, N ≥ 1 (checked by the callers).
pub(crate) fn top_map_at(top: &VdimView, x: f64, y: f64) -> [f64; 2] {
    let n = top.resolution;
    let ni = n as i64;
    let (u, v) = (x * n as f64 - 0.5, y * n as f64 - 0.5);
    let (u0, v0) = (u.floor(), v.floor());
    let (fu, fv) = (u - u0, v - v0);
    let (i0, j0) = (u0 as i64, v0 as i64);
    let mut out = [0.0; 2];
    for (di, dj, w) in [
        (0, 0, (1.0 - fu) * (1.0 - fv)),
        (1, 0, fu * (1.0 - fv)),
        (0, 1, (1.0 - fu) * fv),
        (1, 1, fu * fv),
    ] {
        let (i, j) = (i0 + di, j0 + dj);
        let c = top.coords[(j.rem_euclid(ni) * ni + i.rem_euclid(ni)) as usize];
        let cell = [i.div_euclid(ni) as f64, j.div_euclid(ni) as f64];
        out[0] += w * (c[0] + cell[0]);
        out[1] += w * (c[1] + cell[1]);
    }
    out
}

/// The VDIMs of the height-field tile `truth` over `views`, each hit filed under the (s, t)
/// that `top` (the top-view VDIM of another tile, N × N) gives its (x, y); subsamples as
/// [`crate::vdim::vdim_view`] (averaged over the rays that hit; a texel none hit keeps its centre
/// and `hit = false`).
pub fn true_vdim_in(
    truth: &Scene,
    top: &VdimView,
    views: &[Direction],
    params: &VdimParams,
) -> Result<Vec<VdimView>> {
    params.validate()?;
    let n = params.resolution;
    if top.resolution != n || top.coords.len() != n * n {
        return Err(SynthError::Length {
            what: "top-view VDIM texels",
            found: top.coords.len(),
            expected: n * n,
        });
    }
    if top.direction.theta >= super::TOP_VIEW_THETA {
        return Err(SynthError::Parameter {
            name: "top",
            value: format!("a view at theta = {} rad", top.direction.theta),
            expected: "the top view (theta = 0), the map from (x, y) to (s, t)",
        });
    }
    views
        .iter()
        .map(|&view| {
            check_direction("view", view)?;
            let caster = ParallelCaster::new(truth.tracer(), DVec3::from_array(view.to_vec()));
            Ok(cast_view(&caster, view, params, |tri, bary, cell| {
                let p = truth.tracer().point_on(tri, bary);
                top_map_at(top, p[0] + f64::from(cell[0]), p[1] + f64::from(cell[1]))
            }))
        })
        .collect()
}

/// The VDIM error (mean, p99 in texels of N, as [`crate::parallax::vdim_error`]) of
/// `decoder`'s maps over `views` (the views it was opened for, in its order, one of them the
/// top view) against the height-field tile `truth` filed under the decoder's own
/// parameterization ([`true_vdim_in`] with the decoder's top-view map).
pub fn vdim_error_in_own_parameterization(
    truth: &Scene,
    decoder: &FlatDecoder,
    views: &[Direction],
    params: &VdimParams,
) -> Result<(f64, f64)> {
    if decoder.views() != views.len() {
        return Err(SynthError::Length {
            what: "views of the decoder",
            found: decoder.views(),
            expected: views.len(),
        });
    }
    let top = views
        .iter()
        .position(|v| v.theta < super::TOP_VIEW_THETA)
        .ok_or(SynthError::Parameter {
            name: "views",
            value: "no theta = 0 view".into(),
            expected: "a top view (theta = 0), the map from (x, y) to (s, t)",
        })?;
    let n = params.resolution;
    let top_map = VdimView {
        direction: views[top],
        resolution: decoder.resolution(),
        coords: decoder.coords(top).to_vec(),
        hit: vec![true; decoder.coords(top).len()],
    };
    if top_map.resolution != n {
        return Err(SynthError::Length {
            what: "decoder VDIM resolution",
            found: top_map.resolution,
            expected: n,
        });
    }
    let own = true_vdim_in(truth, &top_map, views, params)?;
    let rebuilt: Vec<&[[f64; 2]]> = (0..views.len()).map(|v| decoder.coords(v)).collect();
    Ok(crate::parallax::vdim_error(&own, &rebuilt))
}
