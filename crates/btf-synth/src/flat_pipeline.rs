//! The Flat-BTF + VDIM preconditioning as one type with an encode side and a decode side.
//!
//! Encode side ([`FlatPipeline`]): per view, the Flat-BTF with its undefined-texel mask, the
//! push-pull filled Flat-BTF a codec is given, and the view's VDIM; over all views,
//! [`FlatPipeline::encode`] also writes the parallax side information the decoder reads
//! besides the codec stream ([`SideInfo`]: today the sampled VDIM of `vdim_store` and the
//! 1-bit mask).
//!
//! Decode side ([`FlatDecoder`]): opened from the side information only; per view it re-fills
//! the holes of a decoded Flat-BTF view from the stored mask (masked values are "don't care"
//! for codecs, so whatever a decoder put there is replaced by push-pull, as at encode time)
//! and reconstructs the BTF view through the stored VDIM.
//!
//! Every failure is an error: a mask or VDIM that does not match, a non-finite decoded value
//! the filler cannot use. The one state that is not an error is a view with no defined
//! texel (nothing is visible from it): its values are left as decoded, and
//! [`FlatDecoder::undefined_views`] says which views those are.

use btf_core::{Btf, BtfShape, Direction, FillError, Image, Mask, PushPull, Rgb};
use btf_param::GeometryImage;

use crate::error::{Result, SynthError};
use crate::fill_view::PushPullPlan;
use crate::flat::{FlatBtfBuilder, FlatViewData};
use crate::reconstruct::reconstruct_view;
use crate::scene::Scene;
use crate::vdim::{VdimEncoding, VdimParams, VdimView, vdim_view};
use crate::vdim_store::{self, VdimStorage};

/// One view of the encode side.
#[derive(Debug, Clone, PartialEq)]
pub struct EncodedView {
    /// The Flat-BTF of the view with its mask (`values` 0 outside the mask).
    pub flat: FlatViewData,
    /// `lights · M · M` values: the Flat-BTF with its holes filled by push-pull.
    pub filled: Vec<Rgb>,
    /// The view's VDIM at the pipeline's BTF resolution.
    pub vdim: VdimView,
}

/// What the decoder reads besides the codec stream, as stored bytes.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SideInfo {
    /// The stored VDIM of every view (`vdim_store::store`).
    pub vdim: Vec<u8>,
    /// The stored Flat-BTF mask (`vdim_store::store_mask`).
    pub mask: Vec<u8>,
}

impl SideInfo {
    /// Every byte the decoder reads besides the codec stream.
    pub fn bytes(&self) -> usize {
        self.vdim.len() + self.mask.len()
    }
}

/// The encode side over all views: what a codec is given, and the side information.
#[derive(Debug, Clone)]
pub struct Encoded {
    /// The filled Flat-BTF (f16), views × lights × M × M.
    pub fbtf: Btf,
    /// Its undefined-texel mask (defined = visible from the view).
    pub mask: Mask,
    /// The stored parallax side information and mask.
    pub side: SideInfo,
}

/// The encode side of the Flat-BTF + VDIM preconditioning of one tile.
#[derive(Debug)]
pub struct FlatPipeline<'a> {
    scene: &'a Scene,
    uv: &'a [[f64; 2]],
    builder: FlatBtfBuilder<'a>,
    lights: Vec<Direction>,
    vdim: VdimParams,
    filler: PushPull,
}

impl<'a> FlatPipeline<'a> {
    /// The pipeline of `scene` on its geometry image `gi` (whose resolution is the Flat-BTF's
    /// M), with `uv` the (s, t) of every mesh vertex, under `lights`; VDIMs are computed with
    /// `vdim` (N and the subsamples per texel).
    pub fn new(
        scene: &'a Scene,
        gi: &GeometryImage,
        uv: &'a [[f64; 2]],
        lights: &[Direction],
        vdim: VdimParams,
    ) -> Result<Self> {
        Ok(Self {
            scene,
            uv,
            builder: FlatBtfBuilder::new(scene, gi, lights)?,
            lights: lights.to_vec(),
            vdim,
            filler: PushPull::default(),
        })
    }

    /// M, the Flat-BTF resolution.
    pub fn flat_resolution(&self) -> usize {
        self.builder.resolution()
    }

    /// N, the BTF resolution of the VDIMs.
    pub fn resolution(&self) -> usize {
        self.vdim.resolution
    }

    /// The lights.
    pub fn lights(&self) -> &[Direction] {
        &self.lights
    }

    /// The Flat-BTF builder (for callers that need single texels, e.g. Table 3).
    pub fn builder(&self) -> &FlatBtfBuilder<'a> {
        &self.builder
    }

    /// The VDIM of view `v` alone.
    pub fn vdim_view(&self, v: Direction) -> Result<VdimView> {
        vdim_view(self.scene, self.uv, v, &self.vdim)
    }

    /// The reference indirection R: the VDIM of the normal view.
    pub fn reference_indirection(&self) -> Result<VdimView> {
        self.vdim_view(Direction::from_degrees(0.0, 0.0))
    }

    /// The Flat-BTF view `v` with its mask, filled by push-pull (a view with no defined texel
    /// stays 0).
    pub fn flat_view(&self, v: Direction) -> Result<(FlatViewData, Vec<Rgb>)> {
        let flat = self.builder.view(v)?;
        let filled = self.fill(&flat)?;
        Ok((flat, filled))
    }

    /// The values of a Flat-BTF view with its holes filled by push-pull from its mask (one
    /// weight pyramid for all lights).
    pub fn fill(&self, flat: &FlatViewData) -> Result<Vec<Rgb>> {
        let mut filled = flat.values.clone();
        fill(
            &self.filler,
            self.flat_resolution(),
            &flat.mask,
            &mut filled,
            None,
        )?;
        Ok(filled)
    }

    /// The encode side of view `v`.
    pub fn view(&self, v: Direction) -> Result<EncodedView> {
        let (flat, filled) = self.flat_view(v)?;
        Ok(EncodedView {
            flat,
            filled,
            vdim: self.vdim_view(v)?,
        })
    }

    /// The filled Flat-BTF (f16) of all `views` and its mask, without VDIMs (for consumers
    /// that index the Flat-BTF by other views, like the GPU's packed VDIM). `each(view
    /// index, Flat-BTF view, filled values)` sees every view as it is computed.
    pub fn encode_flat(
        &self,
        views: &[Direction],
        mut each: impl FnMut(usize, &FlatViewData, &[Rgb]) -> Result<()>,
    ) -> Result<(Btf, Mask)> {
        let m = self.flat_resolution();
        let nl = self.lights.len();
        let mut fbtf = Btf::zeros_f16(BtfShape::new(views.len(), nl, m, m)?)?;
        let mut mask = Mask::new(views.len(), m, m, false)?;
        for (vi, &v) in views.iter().enumerate() {
            let (flat, filled) = self.flat_view(v)?;
            for l in 0..nl {
                let slice = filled[l * m * m..(l + 1) * m * m].to_vec();
                fbtf.set_slice(vi, l, &Image::from_data(m, m, slice)?)?;
            }
            mask.set_view_bools(vi, &flat.mask)?;
            each(vi, &flat, &filled)?;
        }
        Ok((fbtf, mask))
    }

    /// The encode side of all `views`: the filled Flat-BTF (f16) and its mask, and the VDIMs
    /// stored with `storage` beside the stored mask. `each(view index)` is called after each
    /// view (for progress, or for the caller's own per-view work).
    pub fn encode(
        &self,
        views: &[Direction],
        storage: VdimStorage,
        mut each: impl FnMut(usize) -> Result<()>,
    ) -> Result<Encoded> {
        let mut maps = Vec::with_capacity(views.len());
        let (fbtf, mask) = self.encode_flat(views, |vi, _, _| {
            maps.push(self.vdim_view(views[vi])?);
            each(vi)
        })?;
        let encoding = VdimEncoding::encode(&self.reference_indirection()?, &maps)?;
        let side = SideInfo {
            vdim: vdim_store::store(&encoding, storage)?,
            mask: vdim_store::store_mask(&mask),
        };
        Ok(Encoded { fbtf, mask, side })
    }
}

/// Fills the holes of every `m × m` light image of `values` by push-pull from `defined`.
/// A view with no defined texel is left as it is (returns `false`); a filler failure is an
/// error naming the view.
fn fill(
    filler: &PushPull,
    m: usize,
    defined: &[bool],
    values: &mut [Rgb],
    view: Option<usize>,
) -> Result<bool> {
    match PushPullPlan::new(filler, m, m, defined) {
        Ok(plan) => plan.fill_slices(values).map(|()| true),
        Err(FillError::NoDefinedTexel { .. }) => Ok(false),
        Err(e) => Err(e),
    }
    .map_err(|source| SynthError::Fill {
        view: view.unwrap_or(0),
        source,
    })
}

/// The decode side: re-fills decoded Flat-BTF views from the stored mask and reconstructs
/// BTF views through the stored VDIM. Holds the VDIM's (s, t) per reference texel of every
/// view and the mask, nothing of the Flat-BTF itself.
#[derive(Debug, Clone)]
pub struct FlatDecoder {
    n: usize,
    m: usize,
    coords: Vec<Vec<[f64; 2]>>,
    defined: Vec<Vec<bool>>,
    filler: PushPull,
}

impl FlatDecoder {
    /// Opens the side information: reads the stored VDIM and mask back (so reconstruction
    /// sees the quantized maps). Errors: a corrupt stream, or a mask and a VDIM that disagree
    /// on the number of views.
    pub fn open(side: &SideInfo) -> Result<Self> {
        let encoding = vdim_store::load(&side.vdim)?;
        let mask = vdim_store::load_mask(&side.mask)?;
        let views = encoding.directions.len();
        if mask.views() != views {
            return Err(SynthError::Length {
                what: "stored mask views",
                found: mask.views(),
                expected: views,
            });
        }
        let n = encoding.resolution;
        let coords = (0..views)
            .map(|v| (0..n * n).map(|t| encoding.sample(v, t)).collect())
            .collect();
        let m = mask.rows();
        let defined = (0..views).map(|v| mask.view_bools(v)).collect();
        Ok(Self {
            n,
            m,
            coords,
            defined,
            filler: PushPull::default(),
        })
    }

    /// Number of views.
    pub fn views(&self) -> usize {
        self.coords.len()
    }

    /// N, the BTF resolution.
    pub fn resolution(&self) -> usize {
        self.n
    }

    /// M, the Flat-BTF resolution.
    pub fn flat_resolution(&self) -> usize {
        self.m
    }

    /// The views in which no Flat-BTF texel is defined (their values stay as decoded).
    pub fn undefined_views(&self) -> Vec<usize> {
        (0..self.views())
            .filter(|&v| !self.defined[v].iter().any(|&d| d))
            .collect()
    }

    /// The VDIM of view `v`: unwrapped (s, t) per reference texel, row-major.
    pub fn coords(&self, v: usize) -> &[[f64; 2]] {
        &self.coords[v]
    }

    fn check_view(&self, v: usize, values: &[Rgb]) -> Result<()> {
        if v >= self.views() {
            return Err(SynthError::Length {
                what: "view index (views of the side information)",
                found: v,
                expected: self.views(),
            });
        }
        let mm = self.m * self.m;
        if values.is_empty() || !values.len().is_multiple_of(mm) {
            return Err(SynthError::Length {
                what: "decoded Flat-BTF view",
                found: values.len(),
                expected: mm * values.len().div_ceil(mm).max(1),
            });
        }
        Ok(())
    }

    /// Replaces the masked-out values of the decoded view `v` (`lights · M · M` values) by
    /// push-pull from its defined ones, as at encode time.
    pub fn refill(&self, v: usize, values: &mut [Rgb]) -> Result<()> {
        self.check_view(v, values)?;
        fill(&self.filler, self.m, &self.defined[v], values, Some(v)).map(|_| ())
    }

    /// The BTF view `v` (`lights · N · N` values) reconstructed from the re-filled Flat-BTF
    /// view `values` through the VDIM (periodic bilinear lookups).
    pub fn reconstruct(&self, v: usize, values: &[Rgb]) -> Result<Vec<Rgb>> {
        self.check_view(v, values)?;
        let mm = self.m * self.m;
        let mut out = Vec::with_capacity(values.len() / mm * self.n * self.n);
        for slice in values.chunks_exact(mm) {
            out.extend(reconstruct_view(slice, self.m, &self.coords[v], self.n)?);
        }
        Ok(out)
    }

    /// [`FlatDecoder::refill`] then [`FlatDecoder::reconstruct`].
    pub fn decode_view(&self, v: usize, values: &mut [Rgb]) -> Result<Vec<Rgb>> {
        self.refill(v, values)?;
        self.reconstruct(v, values)
    }
}
