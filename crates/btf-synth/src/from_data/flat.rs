//! The Flat-BTF from BTF data: [`FlatFromData`], and [`prepare_from_btf`], the whole
//! preconditioning as a [`Prepared`].

use std::time::Instant;

use btf_core::{Btf, BtfShape, Direction, FillError, Image, Mask, PushPull, Rgb};
use btf_param::{GeometryImage, ParamMethod};
use rayon::prelude::*;

use super::estimate::height_map_bytes;
#[cfg(doc)]
use super::estimate_heights;
use super::maps::HeightMap;
use super::{Taps, check_btf, taps, view_values};
use crate::error::{
    Result, SynthError, check_direction, check_len, check_light_images, check_param,
};
use crate::fill_view::PushPullPlan;
use crate::flat::{FlatBtfBuilder, FlatViewData};
use crate::flat_pipeline::{FlatDecoder, Prepared, SideInfo};
use crate::parallax::{self, DecodedTile, ParallaxMode, RebuildParams};
use crate::scene::Scene;
use crate::vdim::{VdimEncoding, VdimParams, VdimView, vdim_view};
use crate::vdim_store::{self, VdimStorage};

/// Builds Flat-BTF views of a tile (scene + geometry image at M) from BTF views.
#[derive(Debug)]
pub struct FlatFromData<'a> {
    builder: FlatBtfBuilder<'a>,
    positions: Vec<[f64; 3]>,
    m: usize,
}

impl<'a> FlatFromData<'a> {
    /// The texels' surface points of `gi` on `scene` (no lights: only visibility is traced).
    pub fn new(scene: &'a Scene, gi: &GeometryImage) -> Result<Self> {
        let builder = FlatBtfBuilder::new(scene, gi, &[])?;
        Ok(Self {
            builder,
            positions: gi.position.clone(),
            m: gi.resolution,
        })
    }

    /// M.
    pub fn resolution(&self) -> usize {
        self.m
    }

    /// The Flat-BTF of view `v` from `images` (`L · N · N` values of the BTF view under L
    /// lights): defined where the texel's point is visible from `v` (the tile's visibility)
    /// and, when not `periodic`, its bilinear lookup stays inside the image.
    pub fn view(
        &self,
        v: Direction,
        images: &[Rgb],
        n: usize,
        periodic: bool,
    ) -> Result<FlatViewData> {
        let visible = self.builder.visibility(v)?;
        self.view_with_mask(v, &visible, images, n, periodic)
    }

    /// Checks view `v`, its M × M visibility mask and the BTF's resolution N; returns M².
    fn check_view(&self, v: Direction, visible: &[bool], n: usize) -> Result<usize> {
        check_direction("view", v)?;
        VdimParams::new(n, 1).validate()?;
        let mm = self.m * self.m;
        check_len("visibility mask (M x M)", visible.len(), mm)?;
        Ok(mm)
    }

    /// The bilinear taps in the N × N BTF image of every texel of view `v`, `None` where
    /// undefined (hidden by `visible`, or outside the image when not `periodic`).
    fn lookups(
        &self,
        v: Direction,
        visible: &[bool],
        n: usize,
        periodic: bool,
    ) -> Result<Vec<Option<Taps>>> {
        let mm = self.check_view(v, visible, n)?;
        let d = v.to_vec();
        let (dx, dy) = (d[0] / d[2], d[1] / d[2]);
        Ok((0..mm)
            .into_par_iter()
            .map(|k| {
                if !visible[k] {
                    return None;
                }
                let p = self.positions[k];
                taps(n, p[0] - p[2] * dx, p[1] - p[2] * dy, periodic)
            })
            .collect())
    }

    /// [`FlatFromData::view`] with the visibility mask given (e.g. a decoder's).
    pub fn view_with_mask(
        &self,
        v: Direction,
        visible: &[bool],
        images: &[Rgb],
        n: usize,
        periodic: bool,
    ) -> Result<FlatViewData> {
        let mm = self.check_view(v, visible, n)?;
        let nn = n * n;
        let nl = check_light_images("BTF view values (lights x N x N)", images, nn)?;
        let lookups = self.lookups(v, visible, n, periodic)?;
        let mut values = vec![[0.0f32; 3]; nl * mm];
        values.par_chunks_mut(mm).enumerate().for_each(|(l, out)| {
            let img = &images[l * nn..(l + 1) * nn];
            for (o, t) in out.iter_mut().zip(&lookups) {
                if let Some(t) = t {
                    let mut acc = [0.0f64; 3];
                    for &(i, w) in t {
                        for c in 0..3 {
                            acc[c] += w * f64::from(img[i][c]);
                        }
                    }
                    *o = acc.map(|a| a as f32);
                }
            }
        });
        Ok(FlatViewData {
            direction: v,
            values,
            mask: lookups.iter().map(Option::is_some).collect(),
        })
    }
}

/// Parameters of [`prepare_from_btf`].
#[derive(Debug, Clone, PartialEq)]
pub struct FromBtfParams {
    /// M, the Flat-BTF resolution (default 0: N).
    pub flat_resolution: usize,
    /// Cells per side of the grid tile built from the heights (default 0: N).
    pub mesh_cells: usize,
    /// VDIM subsamples per texel axis (default 1).
    pub vdim_samples: usize,
    /// Whether the BTF images are periodic (a synthetic or tileable sample, default true);
    /// `false` for a measured crop: Flat-BTF texels whose lookup leaves the image are masked
    /// too, and the side information is the `sampled` VDIM with that mask (the `height-map`
    /// stream's decoder knows no image border).
    pub periodic: bool,
    /// The parameterization of the tile built from the heights (default MVC).
    pub parameterization: ParamMethod,
    /// Precision of the `sampled` VDIM (`periodic = false`).
    pub storage: VdimStorage,
}

impl Default for FromBtfParams {
    fn default() -> Self {
        Self {
            flat_resolution: 0,
            mesh_cells: 0,
            vdim_samples: 1,
            periodic: true,
            parameterization: ParamMethod::Mvc,
            storage: VdimStorage::default(),
        }
    }
}

/// The Flat-BTF + VDIM preconditioning of a BTF (`views × lights × N × N`) of a height-field
/// sample whose heights are `heights` (e.g. [`estimate_heights`]; absolute, z = 0 the
/// reference plane): the grid tile of the heights, its side information (`height-map`, or
/// `sampled` for a non-periodic crop) and decoder, and the filled Flat-BTF (f16) with its
/// mask from the BTF data ([`FlatFromData`]) on the tile the decoder rebuilds.
///
/// `vdim_error` is measured against `exact` (the exact VDIMs of the views, when known: a
/// synthetic sample) and is `(NaN, NaN)` otherwise (said in `notes`).
pub fn prepare_from_btf(
    btf: &Btf,
    views: &[Direction],
    lights: &[Direction],
    heights: &HeightMap,
    params: &FromBtfParams,
    exact: Option<&[VdimView]>,
) -> Result<Prepared> {
    let (_, n) = check_btf(btf, views, lights)?;
    let m = if params.flat_resolution == 0 {
        n
    } else {
        params.flat_resolution
    };
    let cells = if params.mesh_cells == 0 {
        n
    } else {
        params.mesh_cells
    };
    let vdim = VdimParams::new(n, params.vdim_samples);
    vdim.validate()?;
    check_param(
        (1..=8192).contains(&m),
        "Flat-BTF resolution",
        m,
        "1..=8192",
    )?;
    if let Some(e) = exact {
        check_len("exact VDIMs", e.len(), views.len())?;
        if let Some(bad) = e
            .iter()
            .find(|x| x.resolution != n || x.coords.len() != n * n)
        {
            return Err(SynthError::Length {
                what: "exact VDIM resolution",
                found: bad.resolution,
                expected: n,
            });
        }
    }
    let rebuild = RebuildParams {
        views: views.to_vec(),
        vdim,
        flat_resolution: m,
        parameterization: params.parameterization,
    };
    let all: Vec<usize> = (0..lights.len()).collect();
    let mut notes = Vec::new();
    // The side information, its decoder, and the tile the decoder rebuilds.
    let (side, decoder, side_decode_seconds, tile) = if params.periodic {
        let bytes = height_map_bytes(heights, cells, &rebuild)?;
        let (mesh, _) = parallax::decode_geometry(&bytes)?;
        let side = SideInfo::Geometry {
            mode: ParallaxMode::HeightMap,
            bytes,
        };
        let clock = Instant::now();
        let decoder = FlatDecoder::open(&side)?;
        let seconds = clock.elapsed().as_secs_f64();
        let tile = DecodedTile::new(&mesh, m, None, params.parameterization)?;
        (side, decoder, seconds, tile)
    } else {
        let mesh = heights.to_mesh(cells)?;
        let tile = DecodedTile::new(&mesh, m, None, params.parameterization)?;
        let (maps, visible) = tile.maps(views, vdim)?;
        let data = FlatFromData::new(&tile.scene, &tile.gi)?;
        let mut mask = Mask::new(views.len(), m, m, false)?;
        for (vi, &v) in views.iter().enumerate() {
            let defined: Vec<bool> = data
                .lookups(v, &visible[vi], n, false)?
                .iter()
                .map(Option::is_some)
                .collect();
            mask.set_view_bools(vi, &defined)?;
        }
        let r = vdim_view(
            &tile.scene,
            &tile.uv,
            Direction::from_degrees(0.0, 0.0),
            &vdim,
        )?;
        let encoding = VdimEncoding::encode(&r, &maps)?;
        let side = SideInfo::Sampled {
            vdim: vdim_store::store(&encoding, params.storage)?,
            mask: vdim_store::store_mask(&mask),
            at: None,
        };
        let clock = Instant::now();
        let decoder = FlatDecoder::open(&side)?;
        (side, decoder, clock.elapsed().as_secs_f64(), tile)
    };
    // The Flat-BTF, one view at a time, on the decoder's tile and masks.
    let data = FlatFromData::new(&tile.scene, &tile.gi)?;
    let mut fbtf = Btf::zeros_f16(BtfShape::new(views.len(), lights.len(), m, m)?)?;
    let mut mask = Mask::new(views.len(), m, m, false)?;
    let filler = PushPull::default();
    for (vi, &v) in views.iter().enumerate() {
        let images = view_values(btf, vi, &all);
        let mut flat = data.view_with_mask(v, decoder.defined(vi), &images, n, params.periodic)?;
        drop(images);
        decoder.check_mask(vi, &flat.mask)?;
        match PushPullPlan::new(&filler, m, m, &flat.mask) {
            Ok(plan) => plan.fill_slices(&mut flat.values),
            Err(FillError::NoDefinedTexel { .. }) => Ok(()),
            Err(e) => Err(e),
        }
        .map_err(|source| SynthError::Fill { view: vi, source })?;
        for l in 0..lights.len() {
            let slice = flat.values[l * m * m..(l + 1) * m * m].to_vec();
            fbtf.set_slice(vi, l, &Image::from_data(m, m, slice)?)?;
        }
        mask.set_view_bools(vi, &flat.mask)?;
    }
    let vdim_error = match exact {
        Some(e) => decoder.vdim_error(e, views.len()),
        None => {
            notes.push("vdim_error: no exact VDIM given (NaN)".into());
            (f64::NAN, f64::NAN)
        }
    };
    Ok(Prepared {
        fbtf,
        mask,
        side,
        decoder,
        vdim_error,
        side_decode_seconds,
        notes,
    })
}
