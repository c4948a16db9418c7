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
use btf_param::{GeometryImage, ParamMethod};

use crate::error::{Result, SynthError, check_len, check_light_images};
use crate::fill_view::PushPullPlan;
use crate::flat::{FlatBtfBuilder, FlatViewData};
use crate::parallax::{self, ParallaxMode};
use crate::reconstruct::{FitProblem, fit_view, reconstruct_view, reconstruct_view_into};
use crate::scene::Scene;
use crate::shading::GeometricTerm;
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

/// What the decoder reads besides the codec stream: the parallax side information of one of
/// the [`ParallaxMode`]s (never `auto`, which only chooses).
#[derive(Debug, Clone, PartialEq)]
pub enum SideInfo {
    /// Nothing stored: VDIM = texel centres, every Flat-BTF texel defined. The decoder knows
    /// the number of views and M from the codec stream's shape, N from the experiment.
    Identity {
        /// Number of views.
        views: usize,
        /// N.
        resolution: usize,
        /// M.
        flat_resolution: usize,
    },
    /// `height-map` or `mesh`: a geometry stream of [`parallax::encode_geometry`].
    Geometry {
        /// `HeightMap` or `Mesh`.
        mode: ParallaxMode,
        /// The stream.
        bytes: Vec<u8>,
    },
    /// The stored VDIM (`vdim_store::store`) and the stored Flat-BTF mask
    /// (`vdim_store::store_mask`, one view per experiment view).
    Sampled {
        /// The stored VDIM: of every experiment view, or of another sampling (`at`).
        vdim: Vec<u8>,
        /// The stored mask.
        mask: Vec<u8>,
        /// When the VDIM is stored at another sampling than the experiment's views: the views
        /// to interpolate it at (R + d·δ, report §3.4). The BTF's own view list, not side
        /// information: not counted in `bytes`.
        at: Option<Vec<Direction>>,
    },
}

impl SideInfo {
    /// Every byte the decoder reads besides the codec stream.
    pub fn bytes(&self) -> usize {
        match self {
            SideInfo::Identity { .. } => 0,
            SideInfo::Geometry { bytes, .. } => bytes.len(),
            SideInfo::Sampled { vdim, mask, .. } => vdim.len() + mask.len(),
        }
    }

    /// The mode.
    pub fn mode(&self) -> ParallaxMode {
        match self {
            SideInfo::Identity { .. } => ParallaxMode::Identity,
            SideInfo::Geometry { mode, .. } => *mode,
            SideInfo::Sampled { .. } => ParallaxMode::Sampled,
        }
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

    /// Fits the filled view `filled` of `flat` to the BTF view `reference` through the VDIM
    /// `vdim` ([`fit_view`] with this pipeline's push-pull re-fill of `flat`'s mask).
    pub fn fit(
        &self,
        flat: &FlatViewData,
        filled: &mut [Rgb],
        vdim: &[[f64; 2]],
        reference: &[Rgb],
        iterations: usize,
    ) -> Result<[f64; 2]> {
        let m = self.flat_resolution();
        let problem = FitProblem {
            defined: &flat.mask,
            m,
            vdim,
            n: self.resolution(),
        };
        fit_view(filled, problem, reference, iterations, |x| {
            fill(&self.filler, m, &flat.mask, x, None).map(|_| ())
        })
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
        let side = sampled_side(&self.reference_indirection()?, &maps, &mask, storage)?;
        Ok(Encoded { fbtf, mask, side })
    }
}

/// The `sampled` side information of exact VDIMs `maps` (with R) and `mask`.
fn sampled_side(
    r: &VdimView,
    maps: &[VdimView],
    mask: &Mask,
    storage: VdimStorage,
) -> Result<SideInfo> {
    let encoding = VdimEncoding::encode(r, maps)?;
    Ok(SideInfo::Sampled {
        vdim: vdim_store::store(&encoding, storage)?,
        mask: vdim_store::store_mask(mask),
        at: None,
    })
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
    /// With `flat_shading = "geometric"`: the term decoded views are multiplied by.
    shading: Option<GeometricTerm>,
}

impl FlatDecoder {
    /// Opens the side information: reads the stored VDIM and mask back (so reconstruction
    /// sees the quantized maps), or rebuilds them from the stored geometry, or takes the
    /// identity. Errors: a corrupt stream, or a mask and a VDIM that disagree on the views.
    pub fn open(side: &SideInfo) -> Result<Self> {
        match side {
            SideInfo::Identity {
                views,
                resolution: n,
                flat_resolution: m,
            } => {
                let centre = |i: usize| (i as f64 + 0.5) / *n as f64;
                let coords: Vec<[f64; 2]> =
                    (0..n * n).map(|k| [centre(k % n), centre(k / n)]).collect();
                Ok(Self::from_parts(
                    *n,
                    *m,
                    vec![coords; *views],
                    vec![vec![true; m * m]; *views],
                ))
            }
            SideInfo::Geometry { bytes, .. } => {
                let (tile, params) = parallax::decode_tile(bytes)?;
                let (maps, masks) = tile.maps(&params.views, params.vdim)?;
                Ok(Self::from_parts(
                    params.vdim.resolution,
                    params.flat_resolution,
                    maps.into_iter().map(|v| v.coords).collect(),
                    masks,
                ))
            }
            SideInfo::Sampled { vdim, mask, at } => {
                let encoding = vdim_store::load(vdim)?;
                let mask = vdim_store::load_mask(mask)?;
                if let Some(views) = at {
                    check_len("stored mask views", mask.views(), views.len())?;
                    let coords = views.iter().map(|&d| encoding.evaluate_view(d)).collect();
                    let defined = (0..views.len()).map(|v| mask.view_bools(v)).collect();
                    return Ok(Self::from_parts(
                        encoding.resolution,
                        mask.rows(),
                        coords,
                        defined,
                    ));
                }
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
                let defined = (0..views).map(|v| mask.view_bools(v)).collect();
                Ok(Self::from_parts(n, mask.rows(), coords, defined))
            }
        }
    }

    fn from_parts(n: usize, m: usize, coords: Vec<Vec<[f64; 2]>>, defined: Vec<Vec<bool>>) -> Self {
        Self {
            n,
            m,
            coords,
            defined,
            filler: PushPull::default(),
            shading: None,
        }
    }

    /// The geometric term decoded views are multiplied by ([`FlatDecoder::finish`]), if the
    /// codec was given the normalized Flat-BTF.
    pub fn shading(&self) -> Option<&GeometricTerm> {
        self.shading.as_ref()
    }

    /// Makes [`FlatDecoder::finish`] multiply decoded views by `term`. Errors: a term of
    /// another M.
    pub fn set_shading(&mut self, term: GeometricTerm) -> Result<()> {
        check_len("geometric term resolution", term.resolution(), self.m)?;
        self.shading = Some(term);
        Ok(())
    }

    /// A codec's decoded view `v` made the Flat-BTF the VDIM reads: multiplied by the
    /// geometric term where defined (with `flat_shading = "geometric"`), then re-filled
    /// ([`FlatDecoder::refill`]).
    pub fn finish(&self, v: usize, values: &mut [Rgb]) -> Result<()> {
        self.check_view(v, values)?;
        if let Some(term) = &self.shading {
            term.shade_view(values, &self.defined[v])?;
        }
        self.refill(v, values)
    }

    /// The mask of view `v` (true = defined), row-major M × M.
    pub fn defined(&self, v: usize) -> &[bool] {
        &self.defined[v]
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

    /// The error of the VDIMs of the first `views` views against `exact`
    /// ([`parallax::vdim_error`]).
    pub(crate) fn vdim_error(&self, exact: &[VdimView], views: usize) -> (f64, f64) {
        let rebuilt: Vec<&[[f64; 2]]> = (0..views).map(|v| self.coords(v)).collect();
        parallax::vdim_error(exact, &rebuilt)
    }

    /// Checks the encoder's mask of view `v` against this decoder's, bit for bit.
    pub(crate) fn check_mask(&self, v: usize, encoder: &[bool]) -> Result<()> {
        if encoder == self.defined(v) {
            return Ok(());
        }
        Err(SynthError::Corrupt {
            what: "decoder mask",
            found: format!("a mask of view {v} unlike the encoder's"),
            expected: "the encoder's mask, bit for bit".into(),
        })
    }

    fn check_view(&self, v: usize, values: &[Rgb]) -> Result<()> {
        if v >= self.views() {
            return Err(SynthError::Length {
                what: "view index (views of the side information)",
                found: v,
                expected: self.views(),
            });
        }
        check_light_images("decoded Flat-BTF view", values, self.m * self.m)?;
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
        // All lights at once: the lookups' taps are computed once per view, lights in parallel.
        reconstruct_view(values, self.m, &self.coords[v], self.n)
    }

    /// [`FlatDecoder::reconstruct`] into `out` (`lights · N · N` values), allocating nothing.
    pub fn reconstruct_into(&self, v: usize, values: &[Rgb], out: &mut [Rgb]) -> Result<()> {
        self.check_view(v, values)?;
        reconstruct_view_into(values, self.m, &self.coords[v], self.n, out)
    }

    /// Fits the re-filled Flat-BTF view `values` (`lights · M · M`) to the BTF view
    /// `reference` (`lights · N · N`) through this decoder: [`fit_view`] with the decoder's
    /// mask, VDIM and re-fill, so the fitted values are what the decoder reconstructs best.
    /// Returns the weighted residual RMS before the first step and after the last.
    ///
    /// Errors: a view index or value count unlike the side information's, a reference of
    /// another light count.
    pub fn fit_view(
        &self,
        v: usize,
        values: &mut [Rgb],
        reference: &[Rgb],
        iterations: usize,
    ) -> Result<[f64; 2]> {
        self.check_view(v, values)?;
        let problem = FitProblem {
            defined: &self.defined[v],
            m: self.m,
            vdim: &self.coords[v],
            n: self.n,
        };
        fit_view(values, problem, reference, iterations, |x| {
            self.refill(v, x)
        })
    }

    /// [`FlatDecoder::finish`] then [`FlatDecoder::reconstruct`].
    pub fn decode_view(&self, v: usize, values: &mut [Rgb]) -> Result<Vec<Rgb>> {
        self.finish(v, values)?;
        self.reconstruct(v, values)
    }
}

/// A tile as an experiment built it: what the encode side of every parallax mode starts from.
#[derive(Debug, Clone, Copy)]
pub struct TileInput<'a> {
    /// The tile mesh.
    pub mesh: &'a btf_meso::Mesh,
    /// Its material (the decoded tile of a geometric mode is shaded with it too).
    pub material: &'a btf_meso::Material,
    /// Its scene.
    pub scene: &'a Scene,
    /// Its geometry image at M.
    pub gi: &'a GeometryImage,
    /// (s, t) of every vertex.
    pub uv: &'a [[f64; 2]],
}

/// How the parallax side information is chosen and stored.
#[derive(Debug, Clone, PartialEq)]
pub struct ParallaxConfig {
    /// The mode (`auto` chooses).
    pub mode: ParallaxMode,
    /// Precision of the `sampled` VDIM.
    pub storage: VdimStorage,
    /// `auto`: largest mean VDIM error in texels of N (default 0.1).
    pub tolerance_mean: f64,
    /// `auto`: largest 99th-percentile VDIM error in texels of N (default 1).
    pub tolerance_p99: f64,
    /// `identity` applies only where at least this fraction of Flat-BTF texels is defined in
    /// every view (default 0.999).
    pub identity_defined: f64,
    /// `sampled`: store the VDIM at these directions (any sampling; the decoder interpolates
    /// it at the experiment's views) instead of at the experiment's views (default `None`).
    pub sampled_views: Option<Vec<Direction>>,
    /// How the tile's (s, t) were made (default mean value coordinates): a geometric mode's
    /// decoder re-runs this method on the decoded tile. `None`: the tile's own (s, t) from its
    /// file, which no geometry stream carries, so the geometric modes do not apply.
    pub parameterization: Option<ParamMethod>,
}

impl Default for ParallaxConfig {
    fn default() -> Self {
        Self {
            mode: ParallaxMode::Auto,
            storage: VdimStorage::default(),
            tolerance_mean: 0.1,
            tolerance_p99: 1.0,
            identity_defined: 0.999,
            sampled_views: None,
            parameterization: Some(ParamMethod::Mvc),
        }
    }
}

/// The encode side of a tile with its parallax side information chosen, and the decoder a
/// reader of that side information gets.
#[derive(Debug)]
pub struct Prepared {
    /// The filled Flat-BTF (f16) a codec is given, and the mask it is given with it (the
    /// decoder's: all defined for `identity`).
    pub fbtf: Btf,
    /// See `fbtf`.
    pub mask: Mask,
    /// The side information (never `auto`).
    pub side: SideInfo,
    /// The decode side, opened from `side` alone.
    pub decoder: FlatDecoder,
    /// VDIM error of the decoder's maps against the exact VDIMs of the tile, in texels of N:
    /// (mean, p99).
    pub vdim_error: (f64, f64),
    /// Seconds [`FlatDecoder::open`] took on `side`.
    pub side_decode_seconds: f64,
    /// Why modes were skipped or fell back (empty when the first choice was taken).
    pub notes: Vec<String>,
}

impl Prepared {
    /// `flat_shading = "geometric"`: computes the geometric term from the side information as
    /// the decoder does ([`GeometricTerm::of_side`]), replaces the defined values of every
    /// Flat-BTF view by their reflectance and re-fills the holes from it, and makes the decoder
    /// multiply by the term. Call it after any fit of the Flat-BTF. Returns the seconds the
    /// term took (decode-side work, like [`Prepared::side_decode_seconds`]).
    ///
    /// Errors: `sampled` side information, a Flat-BTF of other lights, a second call.
    pub fn normalize_shading(&mut self, lights: &[Direction]) -> Result<f64> {
        if self.decoder.shading.is_some() {
            return Err(SynthError::Parameter {
                name: "flat_shading",
                value: "geometric".into(),
                expected: "one normalization of a Flat-BTF (it is normalized already)",
            });
        }
        let shape = self.fbtf.shape();
        check_len(
            "Flat-BTF lights (geometric term)",
            shape.lights,
            lights.len(),
        )?;
        let clock = std::time::Instant::now();
        let term = GeometricTerm::of_side(&self.side, lights)?;
        let seconds = clock.elapsed().as_secs_f64();
        let m = shape.rows;
        for v in 0..shape.views {
            let defined = self.decoder.defined(v).to_vec();
            let mut values: Vec<Rgb> = self.fbtf.view_f32(v).as_chunks::<3>().0.to_vec();
            term.normalize_view(&mut values, &defined)?;
            fill(&self.decoder.filler, m, &defined, &mut values, Some(v))?;
            for l in 0..shape.lights {
                let slice = values[l * m * m..(l + 1) * m * m].to_vec();
                self.fbtf.set_slice(v, l, &Image::from_data(m, m, slice)?)?;
            }
        }
        self.decoder.set_shading(term)?;
        Ok(seconds)
    }
}

/// Chooses the parallax side information of `tile` for `views` (see [`ParallaxMode`]):
/// `auto` takes the cheapest mode in bytes whose decoder VDIM meets the tolerance against the
/// exact VDIMs; an explicit geometric mode that does not apply (not a grid tile, not a height
/// field, a quantization that would flip a triangle) falls back to `sampled`, said in
/// `notes`; an explicit `identity` on a tile where it does not hold is an error. Then builds
/// the encode side from the tile the decoder will see (the decoded tile for geometric modes).
pub fn prepare(
    tile: TileInput<'_>,
    views: &[Direction],
    lights: &[Direction],
    vdim: VdimParams,
    config: &ParallaxConfig,
) -> Result<Prepared> {
    // The original tile without lights: its exact VDIMs and masks (no shadow masks needed).
    let original = FlatPipeline::new(tile.scene, tile.gi, tile.uv, &[], vdim)?;
    let m = original.flat_resolution();
    let exact: Vec<VdimView> = views
        .iter()
        .map(|&v| original.vdim_view(v))
        .collect::<Result<_>>()?;
    let masks: Vec<Vec<bool>> = views
        .iter()
        .map(|&v| original.builder.visibility(v))
        .collect::<Result<_>>()?;
    let mut notes = Vec::new();
    let rebuild = config
        .parameterization
        .map(|parameterization| parallax::RebuildParams {
            views: views.to_vec(),
            vdim,
            flat_resolution: m,
            parameterization,
        });
    let sampled = || -> Result<SideInfo> {
        let mut mask = Mask::new(views.len(), m, m, false)?;
        for (v, d) in masks.iter().enumerate() {
            mask.set_view_bools(v, d)?;
        }
        let r = original.reference_indirection()?;
        let Some(dirs) = &config.sampled_views else {
            return sampled_side(&r, &exact, &mask, config.storage);
        };
        let maps: Vec<VdimView> = dirs
            .iter()
            .map(|&d| original.vdim_view(d))
            .collect::<Result<_>>()?;
        Ok(match sampled_side(&r, &maps, &mask, config.storage)? {
            SideInfo::Sampled { vdim, mask, .. } => SideInfo::Sampled {
                vdim,
                mask,
                at: Some(views.to_vec()),
            },
            other => other,
        })
    };
    let identity_holds = masks.iter().all(|d| {
        d.iter().filter(|&&x| x).count() as f64 >= config.identity_defined * d.len() as f64
    });
    let identity = SideInfo::Identity {
        views: views.len(),
        resolution: vdim.resolution,
        flat_resolution: m,
    };
    let geometry = |mode: ParallaxMode| match &rebuild {
        None => Err(
            "the tile's own (s, t) (parameterization \"file\") are in no geometry stream".into(),
        ),
        Some(rebuild) => parallax::encode_geometry(tile.mesh, mode, rebuild)
            .map(|bytes| SideInfo::Geometry { mode, bytes }),
    };
    // Candidates in the order they are tried.
    let mut candidates: Vec<SideInfo> = Vec::new();
    match config.mode {
        ParallaxMode::Auto => {
            if identity_holds {
                candidates.push(identity);
            } else {
                notes.push("identity: Flat-BTF texels undefined in some view".into());
            }
            for mode in [ParallaxMode::HeightMap, ParallaxMode::Mesh] {
                match geometry(mode) {
                    Ok(side) => candidates.push(side),
                    Err(why) => notes.push(format!("{mode}: {why}")),
                }
            }
            candidates.push(sampled()?);
            candidates.sort_by_key(SideInfo::bytes);
        }
        ParallaxMode::Identity if !identity_holds => {
            return Err(SynthError::Parameter {
                name: "parallax",
                value: "identity".into(),
                expected: "a flat tile, its Flat-BTF defined for >= 99.9 % of texels in every view (else use auto)",
            });
        }
        ParallaxMode::Identity => candidates.push(identity),
        ParallaxMode::HeightMap | ParallaxMode::Mesh => match geometry(config.mode) {
            Ok(side) => candidates.push(side),
            Err(why) => {
                notes.push(format!("{}: {why}; fell back to sampled", config.mode));
                candidates.push(sampled()?);
            }
        },
        ParallaxMode::Sampled => candidates.push(sampled()?),
    }
    let last = candidates.len() - 1;
    for (k, side) in candidates.into_iter().enumerate() {
        let clock = std::time::Instant::now();
        let decoder = FlatDecoder::open(&side)?;
        let side_decode_seconds = clock.elapsed().as_secs_f64();
        let vdim_error = decoder.vdim_error(&exact, views.len());
        let meets = vdim_error.0 <= config.tolerance_mean && vdim_error.1 <= config.tolerance_p99;
        if config.mode == ParallaxMode::Auto && !meets && k < last {
            notes.push(format!(
                "{}: VDIM error mean {:.3}, p99 {:.3} texels (tolerance {}, {})",
                side.mode(),
                vdim_error.0,
                vdim_error.1,
                config.tolerance_mean,
                config.tolerance_p99
            ));
            continue;
        }
        // The encode side sees the tile the decoder sees.
        let (fbtf, mut mask) = match &side {
            SideInfo::Geometry { bytes, .. } => {
                let (mesh, params) = parallax::decode_geometry(bytes)?;
                let decoded = parallax::DecodedTile::new(
                    &mesh,
                    m,
                    Some(tile.material),
                    params.parameterization,
                )?;
                FlatPipeline::new(&decoded.scene, &decoded.gi, &decoded.uv, lights, vdim)?
                    .encode_flat(views, |_, _, _| Ok(()))?
            }
            _ => FlatPipeline::new(tile.scene, tile.gi, tile.uv, lights, vdim)?
                .encode_flat(views, |_, _, _| Ok(()))?,
        };
        for v in 0..views.len() {
            if side.mode() == ParallaxMode::Identity {
                mask.set_view_bools(v, decoder.defined(v))?;
            } else {
                decoder.check_mask(v, &mask.view_bools(v))?;
            }
        }
        return Ok(Prepared {
            fbtf,
            mask,
            side,
            decoder,
            vdim_error,
            side_decode_seconds,
            notes,
        });
    }
    unreachable!("the last candidate is always taken")
}
