//! Parallax side information and the Flat-BTF from BTF data alone (no meso-geometry given).
//!
//! A measured BTF comes without its meso-geometry; for a height-field sample this module
//! recovers it from the data and builds the Flat-BTF + VDIM preconditioning from it:
//!
//! 1. [`photometric_normals`]: per texel of the top view (θ = 0), a Lambertian
//!    photometric-stereo fit of `ρ n` over all lights (least squares on the grey value, the
//!    mean of R, G, B). Shadowed samples are dropped: first every sample below
//!    [`PhotometricParams::shadow_threshold`] (0.1) times the texel's brightest sample, then,
//!    re-fitting up to [`PhotometricParams::iterations`] times, every sample below
//!    [`PhotometricParams::shadow_ratio`] (0.8) times the fit's prediction or predicted in
//!    attached shadow (`n·l <= 0`). Without interreflections a cast shadow only ever darkens
//!    a sample, so the kept samples are the upper envelope of the data.
//! 2. [`integrate_normals`]: Frankot–Chellappa on the periodic tile, the least-squares
//!    height field of the gradients `(−n_x/n_z, −n_y/n_z)` (slopes clamped to
//!    [`PhotometricParams::max_slope`]) in the Fourier basis, spectral derivatives `i 2π k`
//!    with the Nyquist row and column dropped; a small complex FFT (radix 2, Bluestein for
//!    other sizes) does the transforms. Heights are in tile units (x, y ∈ [0, 1)), so the
//!    scale is known; the constant is not.
//! 3. The constant ([`OffsetMode`]): geometric side information (the `height-map` mode) puts
//!    the surface at its absolute height above the reference plane z = 0 (its stream codes
//!    `z ∈ [0, z_max]`, z = 0 exact) and a view at θ sees a point of height h displaced by
//!    `h tan θ` towards the viewer, so the constant is a VDIM error of `c tan θ · N` texels.
//!    The default, [`OffsetMode::FromParallax`], measures it from the oblique views
//!    ([`estimate_offset`]): the lowest estimated point at `c ≥ 0` above z = 0, `c` the value
//!    whose projection of the top view's surface points into every oblique view best matches
//!    (mean absolute grey difference; a Lambertian point looks the same from every view).
//!    [`OffsetMode::LowestOnBase`] (c = 0, lowest point on z = 0) and [`OffsetMode::Lowest`]
//!    (a given height) need no oblique view.
//!    Optionally ([`EstimateParams::refine`], [`refine_with_parallax`]) the heights are then
//!    pulled towards the oblique views' parallax below a crossover frequency (per-texel
//!    Gauss–Newton steps of the same match, fused with the normals in one Fourier solve):
//!    the shading normals of a tile need not integrate to its geometry.
//! 4. [`height_map_side`]: the grid height-field tile of the heights
//!    ([`HeightMap::to_mesh`]) coded as `height-map` side information, whose decoder
//!    ([`crate::flat_pipeline::FlatDecoder::open`]) rebuilds the tile, its parameterization,
//!    VDIMs and masks exactly as for a synthetic tile, so its VDIM error against exact maps
//!    is [`crate::parallax::vdim_error`].
//! 5. [`FlatFromData`]: the Flat-BTF of a tile from a BTF: a Flat-BTF texel's surface point
//!    `P` (of the tile's geometry image) is looked up in the BTF view at its projection
//!    `P_xy − P_z v_xy / v_z` along the view onto z = 0 (the inverse of the VDIM lookup),
//!    bilinearly, periodic across the image border; undefined where the point is hidden from
//!    the view (the tile's visibility mask) and, for a measured crop (`periodic = false`),
//!    where a bilinear tap would leave the image.
//! 6. [`prepare_from_btf`]: all of it as a [`Prepared`], the type an experiment takes.
//!
//! 7. [`vdim_error_in_own_parameterization`]: a VDIM is relative to a parameterization, and
//!    the estimated tile has its own (its mean value parameterization), so its maps differ
//!    from the exact VDIM of the true tile even where every height is right. The error that
//!    matters to the Flat-BTF built from the data is the lookup error: the true geometry filed
//!    under the estimated tile's parameterization ([`true_vdim_in`]: each ray's hit on the true
//!    height field, read through the estimated tile's top-view map at the hit's (x, y)).
//!
//! Measured (`examples/vdim_from_btf.rs`, N = 256, ubo81 lights and views, models at mesh
//! resolution 96): the photometric normals match the tiles' shading normals within 0.4°
//! (Pulli) and 0.1° (Sponge) on average, but those interpolated vertex normals do not
//! integrate to the tiles' geometry: Frankot–Chellappa of the exact shading normals is off by
//! the same RMS 0.0039 (Pulli) and 0.0030 (Sponge) tile units as the estimate. Mean VDIM
//! error in texels of N (Pulli / Sponge), grid tile of 256² cells (the default), against the
//! true geometry in the decoder's own parameterization: estimated heights 1.57 / 1.08, after
//! [`refine_with_parallax`] 0.60 / 0.57 (the goal, mean <= 1 texel), the tiles' true
//! heights through the same route 0.28 / 0.28 (p99 17.0 / 16.0 and 7.6 / 7.5: the
//! discontinuities at occlusions). Against the exact VDIMs of the true tiles (their MVC), which
//! also count the difference of the two parameterizations: 3.7 / 2.7, refined 2.6 / 2.0, true
//! heights 0.91 / 0.88, the estimate with its lowest point on z = 0 9.1 / 24.3.
//!
//! Architecture invariant: the Flat-BTF and mask of [`prepare_from_btf`] are built on the
//! tile the decoder rebuilds from the side information, with the decoder's own masks, so
//! encoder and decoder agree bit for bit (as in [`crate::flat_pipeline::prepare`]).

use btf_core::{Btf, Direction, Rgb};

use crate::error::{Result, SynthError, check_direction};
#[cfg(doc)]
use crate::flat_pipeline::Prepared;

mod estimate;
mod fft;
mod flat;
mod lookup;
mod maps;
mod offset;

pub use estimate::{EstimateParams, HeightEstimate, estimate_heights, height_map_side};
pub use flat::{FlatFromData, FromBtfParams, prepare_from_btf};
#[cfg(test)]
pub(crate) use lookup::top_map_at;
pub use lookup::{true_vdim_in, vdim_error_in_own_parameterization};
pub use maps::{HeightMap, NormalMap, PhotometricParams, integrate_normals, photometric_normals};
pub use offset::{OffsetMode, OffsetParams, RefineParams, estimate_offset, refine_with_parallax};

/// A view counts as the top view when its θ is below this (radians).
pub const TOP_VIEW_THETA: f64 = 1e-6;

/// The 4 bilinear taps (index, weight) of a lookup in an N × N image.
type Taps = [(usize, f64); 4];

/// The 4 bilinear taps (index, weight) of tile position (x, y) in an N × N image.
fn taps(n: usize, x: f64, y: f64, periodic: bool) -> Option<Taps> {
    let (u, v) = (x * n as f64 - 0.5, y * n as f64 - 0.5);
    if !(u.is_finite() && v.is_finite()) {
        return None;
    }
    let (u0, v0) = (u.floor(), v.floor());
    let (fu, fv) = (u - u0, v - v0);
    let (i0, j0) = (u0 as i64, v0 as i64);
    let ni = n as i64;
    let (i1, j1) = (i0 + 1, j0 + 1);
    let idx = |i: i64, j: i64| -> Option<usize> {
        if periodic {
            Some((j.rem_euclid(ni) * ni + i.rem_euclid(ni)) as usize)
        } else if (0..ni).contains(&i) && (0..ni).contains(&j) {
            Some((j * ni + i) as usize)
        } else {
            None
        }
    };
    // A tap of (nearly) no weight may leave the image: texel centres looked up at texel
    // centres, up to rounding, stay inside.
    let tap = |i: i64, j: i64, w: f64| -> Option<(usize, f64)> {
        if w < 1e-9 {
            Some((idx(i, j).unwrap_or(0), 0.0))
        } else {
            idx(i, j).map(|k| (k, w))
        }
    };
    Some([
        tap(i0, j0, (1.0 - fu) * (1.0 - fv))?,
        tap(i1, j0, fu * (1.0 - fv))?,
        tap(i0, j1, (1.0 - fu) * fv)?,
        tap(i1, j1, fu * fv)?,
    ])
}

/// Checks a square BTF of `views × lights` and finds its top view.
fn check_btf(btf: &Btf, views: &[Direction], lights: &[Direction]) -> Result<(usize, usize)> {
    let shape = btf.shape();
    if shape.views != views.len() {
        return Err(SynthError::Length {
            what: "view directions (BTF views)",
            found: views.len(),
            expected: shape.views,
        });
    }
    if shape.lights != lights.len() {
        return Err(SynthError::Length {
            what: "light directions (BTF lights)",
            found: lights.len(),
            expected: shape.lights,
        });
    }
    if shape.rows != shape.cols {
        return Err(SynthError::Length {
            what: "BTF rows (a square N x N BTF)",
            found: shape.rows,
            expected: shape.cols,
        });
    }
    for &v in views {
        check_direction("view", v)?;
    }
    let top = views
        .iter()
        .position(|v| v.theta < TOP_VIEW_THETA)
        .ok_or(SynthError::Parameter {
            name: "views",
            value: "no theta = 0 view".into(),
            expected: "a top view (theta = 0), which photometric stereo reads",
        })?;
    Ok((top, shape.rows))
}

/// The `lights · N · N` values of view `v` of `btf` under the lights `which`.
fn view_values(btf: &Btf, v: usize, which: &[usize]) -> Vec<Rgb> {
    let mut out = Vec::with_capacity(which.len() * btf.shape().slice_texels());
    for &l in which {
        let s = btf.slice_values_f32(v, l);
        out.extend(s.chunks_exact(3).map(|c| [c[0], c[1], c[2]]));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn from_data_taps_wrap_when_periodic_and_refuse_the_border_otherwise() {
        // Centre of texel (0, 0): one tap of weight 1.
        let t = taps(4, 0.125, 0.125, false).unwrap();
        assert_eq!(t[0], (0, 1.0));
        // Left of the first centre: wraps to column 3 when periodic, refused otherwise.
        let t = taps(4, 0.0, 0.125, true).unwrap();
        assert_eq!((t[0].0, t[1].0), (3, 0));
        assert!((t[0].1 - 0.5).abs() < 1e-12);
        assert!(taps(4, 0.0, 0.125, false).is_none());
        assert!(taps(4, f64::NAN, 0.1, true).is_none());
    }
}
