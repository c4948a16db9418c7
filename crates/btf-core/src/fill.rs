//! Hole filling of images with undefined texels (report §3.3), pluggable through [`Filler`].
//!
//! [`PushPull`] is the filler of the report. [`fill_flat_btf`] fills every `(view, light)`
//! slice of a [`FlatBtf`] with its view's mask, in parallel over views.

use crate::tensor::{FlatBtf, Image, ImageMask, ShapeError, Storage};
use rayon::prelude::*;

/// Error of a [`Filler`].
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FillError {
    /// The mask is not the size of the image.
    #[error(
        "mask is {mask_width} × {mask_height} but the image is {width} × {height} (expected equal sizes)"
    )]
    SizeMismatch {
        /// Image width.
        width: usize,
        /// Image height.
        height: usize,
        /// Mask width.
        mask_width: usize,
        /// Mask height.
        mask_height: usize,
    },
    /// The image is inconsistent (its data does not match its size).
    #[error("invalid image: {0}")]
    Image(#[from] ShapeError),
    /// No texel is defined, so there is nothing to extrapolate from.
    #[error("cannot fill a {width} × {height} image with no defined texel (expected at least one)")]
    NoDefinedTexel {
        /// Image width.
        width: usize,
        /// Image height.
        height: usize,
    },
    /// A defined texel holds a non-finite value.
    #[error(
        "defined texel ({col}, {row}) holds the non-finite value {value:?} (expected finite values)"
    )]
    NonFinite {
        /// Column of the texel.
        col: usize,
        /// Row of the texel.
        row: usize,
        /// Its value.
        value: [f32; 3],
    },
    /// Filling one slice of a Flat-BTF failed.
    #[error("filling Flat-BTF slice (view {view}, light {light}): {source}")]
    Slice {
        /// View index.
        view: usize,
        /// Light index.
        light: usize,
        /// The error.
        source: Box<FillError>,
    },
}

/// A hole-filling algorithm: replaces the undefined texels of `img` (where `mask` is 0) by
/// finite values extrapolated from the defined ones. Defined texels are never changed.
pub trait Filler {
    /// Fills the undefined texels of `img` in place.
    fn fill(&self, img: &mut Image, mask: &ImageMask) -> Result<(), FillError>;

    /// Fills a `width × height` row-major slice in place (same contract as [`Filler::fill`]),
    /// without the caller building an [`Image`]. The provided version copies through an
    /// `Image`; [`PushPull`] works in place.
    fn fill_slice(
        &self,
        width: usize,
        height: usize,
        data: &mut [[f32; 3]],
        mask: &ImageMask,
    ) -> Result<(), FillError> {
        let mut img = Image::from_data(width, height, data.to_vec())?;
        self.fill(&mut img, mask)?;
        if img.data.len() == data.len() {
            data.copy_from_slice(&img.data);
        }
        Ok(())
    }
}

/// Push-pull hole filling (Gortler et al. 1996 style; report §3.3), exactly this variant:
///
/// - **Level 0** is the image: colour `c₀` and weight `w₀ = 1` where defined, `0` elsewhere.
/// - **Pull.** Level `k+1` has size `⌈W/2⌉ × ⌈H/2⌉`. Coarse texel `(X, Y)` covers the fine
///   texels `(2X + {0,1}, 2Y + {0,1})` that exist (at an odd right or bottom edge only one
///   column or row): its weight is the mean of their weights (the fraction defined) and its
///   colour the weight-averaged colour, `Σ wᵢcᵢ / Σ wᵢ` (undefined when `Σ wᵢ = 0`). Levels are
///   built down to 1 × 1, or until `levels` coarser levels exist when `levels = Some(n)`.
/// - **Push.** From the coarsest level to level 0, every texel of weight 0 gets the bilinear
///   interpolation of the (already complete) next coarser level, coarse texel `X` being centred
///   at fine coordinate `2X + 1`, i.e. fine texel `x` samples coarse coordinate `x/2 − 1/4`.
///   Neighbours outside the coarse level wrap around when `periodic` (the image is one period
///   of a periodic signal, as Flat-BTF parameter space is) and are clamped to the border
///   otherwise. Texels of weight > 0 keep their pulled colour.
/// - Texels still undefined at the coarsest level (only possible when `levels` stops the
///   pyramid before 1 × 1) get the mean of all defined texels.
///
/// Every filled value is a convex combination of defined values (it lies within their range);
/// defined texels are never changed. Cost: O(W·H) time and 4/3·W·H extra texels (one
/// per-thread pyramid buffer, reused across calls; no allocation per level).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PushPull {
    /// Wrap around the borders (periodic image) instead of clamping.
    pub periodic: bool,
    /// Maximum number of coarser levels (`None`: down to 1 × 1).
    pub levels: Option<usize>,
}

impl PushPull {
    /// Push-pull that wraps around the borders when `periodic`, with at most `levels` coarser
    /// levels (`None`: down to 1 × 1).
    pub const fn new(periodic: bool, levels: Option<usize>) -> Self {
        PushPull { periodic, levels }
    }
}

impl Default for PushPull {
    /// Periodic (Flat-BTF parameter space is periodic), full pyramid.
    fn default() -> Self {
        PushPull {
            periodic: true,
            levels: None,
        }
    }
}

/// A texel of the pyramid: colour (not premultiplied) and weight.
type Texel = [f32; 4];

thread_local! {
    /// Per-thread pyramid buffer of [`PushPull`], reused across calls (one allocation per
    /// thread, grown to the largest image seen).
    static PYRAMID: std::cell::RefCell<Vec<Texel>> = const { std::cell::RefCell::new(Vec::new()) };
}

/// Pulls the `fw × fh` level `fine` into the `⌈fw/2⌉ × ⌈fh/2⌉` level `coarse`. Weight-0 texels
/// hold colour 0, so they are summed without a branch (adding `0 · 0` changes no sum).
fn pull(fine: &[Texel], fw: usize, fh: usize, coarse: &mut [Texel]) {
    let (w, h) = (fw.div_ceil(2), fh.div_ceil(2));
    for y in 0..h {
        let r0 = &fine[2 * y * fw..(2 * y + 1) * fw];
        let r1 = (2 * y + 1 < fh).then(|| &fine[(2 * y + 1) * fw..(2 * y + 2) * fw]);
        let out = &mut coarse[y * w..(y + 1) * w];
        for (x, o) in out.iter_mut().enumerate() {
            let x1 = (2 * x + 1 < fw).then_some(2 * x + 1);
            let mut sw = 0.0f32;
            let mut sc = [0.0f32; 3];
            let mut count = 0u32;
            let mut add = |t: &Texel| {
                count += 1;
                sw += t[3];
                for k in 0..3 {
                    sc[k] += t[3] * t[k];
                }
            };
            add(&r0[2 * x]);
            if let Some(x1) = x1 {
                add(&r0[x1]);
            }
            if let Some(r1) = r1 {
                add(&r1[2 * x]);
                if let Some(x1) = x1 {
                    add(&r1[x1]);
                }
            }
            *o = if sw > 0.0 {
                [sc[0] / sw, sc[1] / sw, sc[2] / sw, sw / count as f32]
            } else {
                [0.0, 0.0, 0.0, sw / count as f32]
            };
        }
    }
}

/// The push step's bilinear taps on one axis: the neighbour pair and weight of fine texel `x`
/// on an axis of `n` coarse texels. Fine `x` samples coarse coordinate `x/2 − 1/4`, i.e.
/// `(x/2 − 1, 0.75)` for even and `((x−1)/2, 0.25)` for odd `x` (exactly what `floor` gives);
/// the neighbours wrap (`periodic`) or clamp. Shared by [`PushPull`] and btf-synth's per-view
/// push-pull plan, so both push with the same arithmetic.
#[inline(always)]
pub fn push_axis(x: usize, n: usize, periodic: bool) -> (usize, usize, f32) {
    let (i0, t) = if x.is_multiple_of(2) {
        (x as isize / 2 - 1, 0.75)
    } else {
        (x as isize / 2, 0.25)
    };
    // i ∈ [-1, n]: wrap or clamp with compares (no integer division).
    let n = n as isize;
    let map = |i: isize| -> usize {
        if periodic {
            (if i < 0 {
                i + n
            } else if i >= n {
                i - n
            } else {
                i
            }) as usize
        } else {
            i.clamp(0, n - 1) as usize
        }
    };
    (map(i0), map(i0 + 1), t)
}

/// Pushes the complete `cw × ch` level `coarse` into the weight-0 texels of `fine`.
fn push(coarse: &[Texel], cw: usize, ch: usize, fine: &mut [Texel], fw: usize, periodic: bool) {
    for (y, row) in fine.chunks_exact_mut(fw).enumerate() {
        if row.iter().all(|t| t[3] > 0.0) {
            continue;
        }
        let (y0, y1, ty) = push_axis(y, ch, periodic);
        let (c0, c1) = (
            &coarse[y0 * cw..(y0 + 1) * cw],
            &coarse[y1 * cw..(y1 + 1) * cw],
        );
        for (x, t) in row.iter_mut().enumerate() {
            if t[3] > 0.0 {
                continue;
            }
            let (x0, x1, tx) = push_axis(x, cw, periodic);
            let (c00, c10, c01, c11) = (c0[x0], c0[x1], c1[x0], c1[x1]);
            for k in 0..3 {
                let top = c00[k] + (c10[k] - c00[k]) * tx;
                let bottom = c01[k] + (c11[k] - c01[k]) * tx;
                t[k] = top + (bottom - top) * ty;
            }
        }
    }
}

/// Checks sizes, finiteness and that something is defined; returns the number defined.
fn check(
    width: usize,
    height: usize,
    data: &[[f32; 3]],
    mask: &ImageMask,
) -> Result<usize, FillError> {
    Image {
        width,
        height,
        data: Vec::new(),
    }
    .validate()
    .or_else(|e| match e {
        ShapeError::Length { .. } => Ok(()),
        e => Err(e),
    })?;
    if data.len() != width * height {
        return Err(FillError::Image(ShapeError::Length {
            what: "image data",
            found: data.len(),
            expected: width * height,
        }));
    }
    if mask.width() != width || mask.height() != height {
        return Err(FillError::SizeMismatch {
            width,
            height,
            mask_width: mask.width(),
            mask_height: mask.height(),
        });
    }
    let defined = mask.count_defined();
    if defined == 0 {
        return Err(FillError::NoDefinedTexel { width, height });
    }
    let bits = mask.bits();
    for (i, p) in data.iter().enumerate() {
        if bits[i / 64] >> (i % 64) & 1 == 1 && !p.iter().all(|v| v.is_finite()) {
            return Err(FillError::NonFinite {
                col: i % width,
                row: i / width,
                value: *p,
            });
        }
    }
    Ok(defined)
}

impl Filler for PushPull {
    fn fill(&self, img: &mut Image, mask: &ImageMask) -> Result<(), FillError> {
        let (w, h) = (img.width, img.height);
        self.fill_slice(w, h, &mut img.data, mask)
    }

    fn fill_slice(
        &self,
        width: usize,
        height: usize,
        data: &mut [[f32; 3]],
        mask: &ImageMask,
    ) -> Result<(), FillError> {
        let defined = check(width, height, data, mask)?;
        let n = width * height;
        if defined == n {
            return Ok(());
        }
        // Level sizes and offsets in one buffer.
        let mut dims = vec![(width, height, 0usize)];
        let mut total = n;
        loop {
            let (lw, lh, _) = dims[dims.len() - 1];
            if (lw == 1 && lh == 1) || self.levels.is_some_and(|l| dims.len() > l) {
                break;
            }
            let (cw, ch) = (lw.div_ceil(2), lh.div_ceil(2));
            dims.push((cw, ch, total));
            total += cw * ch;
        }
        PYRAMID.with(|cell| {
            let mut buf = cell.borrow_mut();
            if buf.len() < total {
                buf.resize(total, [0.0; 4]);
            }
            let buf = &mut buf[..total];
            let bits = mask.bits();
            for (i, (t, c)) in buf[..n].iter_mut().zip(data.iter()).enumerate() {
                *t = if bits[i / 64] >> (i % 64) & 1 == 1 {
                    [c[0], c[1], c[2], 1.0]
                } else {
                    [0.0; 4]
                };
            }
            for k in 1..dims.len() {
                let (fw, fh, fo) = dims[k - 1];
                let (_, _, co) = dims[k];
                let (fine, coarse) = buf.split_at_mut(co);
                pull(&fine[fo..fo + fw * fh], fw, fh, coarse);
            }
            // Coarsest level: remaining holes get the mean of the defined texels.
            let (tw, th, to) = dims[dims.len() - 1];
            if buf[to..to + tw * th].iter().any(|t| t[3] <= 0.0) {
                let mut mean = [0.0f64; 3];
                for t in &buf[..n] {
                    if t[3] > 0.0 {
                        for k in 0..3 {
                            mean[k] += f64::from(t[k]);
                        }
                    }
                }
                let mean = mean.map(|m| (m / defined as f64) as f32);
                for t in &mut buf[to..to + tw * th] {
                    if t[3] <= 0.0 {
                        t[..3].copy_from_slice(&mean);
                    }
                }
            }
            for k in (0..dims.len() - 1).rev() {
                let (fw, fh, fo) = dims[k];
                let (cw, ch, co) = dims[k + 1];
                let (fine, coarse) = buf.split_at_mut(co);
                push(
                    &coarse[..cw * ch],
                    cw,
                    ch,
                    &mut fine[fo..fo + fw * fh],
                    fw,
                    self.periodic,
                );
            }
            for (i, (c, t)) in data.iter_mut().zip(&buf[..n]).enumerate() {
                if bits[i / 64] >> (i % 64) & 1 == 0 {
                    *c = [t[0], t[1], t[2]];
                }
            }
        });
        Ok(())
    }
}

/// A scalar of a BTF storage, converted through f32.
trait Scalar: Copy + Send {
    fn to_f32(self) -> f32;
    fn from_f32(x: f32) -> Self;
}

impl Scalar for f32 {
    fn to_f32(self) -> f32 {
        self
    }
    fn from_f32(x: f32) -> Self {
        x
    }
}

impl Scalar for half::f16 {
    fn to_f32(self) -> f32 {
        half::f16::to_f32(self)
    }
    fn from_f32(x: f32) -> Self {
        half::f16::from_f32(x)
    }
}

/// Fills the `lights` slices of one view (`chunk` holds them in order).
fn fill_view<T: Scalar>(
    view: usize,
    chunk: &mut [T],
    mask: &ImageMask,
    filler: &(dyn Filler + Sync),
) -> Result<(), FillError> {
    let (cols, rows) = (mask.width(), mask.height());
    if mask.count_defined() == rows * cols {
        return Ok(());
    }
    for (light, slice) in chunk.chunks_exact_mut(3 * rows * cols).enumerate() {
        let data = slice
            .chunks_exact(3)
            .map(|p| [p[0].to_f32(), p[1].to_f32(), p[2].to_f32()])
            .collect();
        let mut img = Image {
            width: cols,
            height: rows,
            data,
        };
        filler.fill(&mut img, mask).map_err(|e| FillError::Slice {
            view,
            light,
            source: Box::new(e),
        })?;
        for (dst, src) in slice.chunks_exact_mut(3).zip(&img.data) {
            for k in 0..3 {
                dst[k] = T::from_f32(src[k]);
            }
        }
    }
    Ok(())
}

/// Fills every `(view, light)` slice of `flat.values` with `filler` and the view's mask, in
/// parallel over views. Views whose mask is all defined are left untouched. f16 storage is
/// filled in f32 and rounded back. On error, the first failing slice (in an unspecified view
/// order) is reported and the values are partly filled.
pub fn fill_flat_btf(flat: &mut FlatBtf, filler: &(dyn Filler + Sync)) -> Result<(), FillError> {
    let shape = flat.values.shape();
    let view_values = 3 * shape.rows * shape.cols * shape.lights;
    let masks: Vec<ImageMask> = (0..shape.views).map(|v| flat.mask.view_mask(v)).collect();
    match flat.values.storage_mut() {
        Storage::F32(d) => d
            .par_chunks_mut(view_values)
            .enumerate()
            .try_for_each(|(v, chunk)| fill_view(v, chunk, &masks[v], filler)),
        Storage::F16(d) => d
            .par_chunks_mut(view_values)
            .enumerate()
            .try_for_each(|(v, chunk)| fill_view(v, chunk, &masks[v], filler)),
    }
}

#[cfg(test)]
mod tests {
    /// The previous (allocation per level) push-pull, kept as the oracle of the in-place one.
    mod oracle {
        use super::super::*;
        /// One pyramid level: colours and weights, row-major.
        struct Level {
            w: usize,
            h: usize,
            color: Vec<[f32; 3]>,
            weight: Vec<f32>,
        }

        fn pull(fine: &Level) -> Level {
            let (w, h) = (fine.w.div_ceil(2), fine.h.div_ceil(2));
            let mut color = vec![[0.0f32; 3]; w * h];
            let mut weight = vec![0.0f32; w * h];
            for y in 0..h {
                for x in 0..w {
                    let mut sw = 0.0f32;
                    let mut sc = [0.0f32; 3];
                    let mut count = 0u32;
                    for fy in (2 * y)..(2 * y + 2).min(fine.h) {
                        for fx in (2 * x)..(2 * x + 2).min(fine.w) {
                            let i = fy * fine.w + fx;
                            let wi = fine.weight[i];
                            count += 1;
                            if wi > 0.0 {
                                sw += wi;
                                for (acc, c) in sc.iter_mut().zip(fine.color[i]) {
                                    *acc += wi * c;
                                }
                            }
                        }
                    }
                    let j = y * w + x;
                    weight[j] = sw / count as f32;
                    if sw > 0.0 {
                        color[j] = sc.map(|v| v / sw);
                    }
                }
            }
            Level {
                w,
                h,
                color,
                weight,
            }
        }

        /// Neighbour pair and weight of coarse coordinate `u` on an axis of `n` texels.
        fn axis(u: f32, n: usize, periodic: bool) -> (usize, usize, f32) {
            let f = u.floor();
            let t = u - f;
            let i0 = f as isize;
            let i1 = i0 + 1;
            let map = |i: isize| -> usize {
                if periodic {
                    i.rem_euclid(n as isize) as usize
                } else {
                    i.clamp(0, n as isize - 1) as usize
                }
            };
            (map(i0), map(i1), t)
        }

        fn push(coarse: &Level, fine: &mut Level, periodic: bool) {
            for y in 0..fine.h {
                let (y0, y1, ty) = axis(y as f32 * 0.5 - 0.25, coarse.h, periodic);
                for x in 0..fine.w {
                    let i = y * fine.w + x;
                    if fine.weight[i] > 0.0 {
                        continue;
                    }
                    let (x0, x1, tx) = axis(x as f32 * 0.5 - 0.25, coarse.w, periodic);
                    let c = |xx: usize, yy: usize| coarse.color[yy * coarse.w + xx];
                    let (c00, c10, c01, c11) = (c(x0, y0), c(x1, y0), c(x0, y1), c(x1, y1));
                    let mut out = [0.0f32; 3];
                    for k in 0..3 {
                        let top = c00[k] + (c10[k] - c00[k]) * tx;
                        let bottom = c01[k] + (c11[k] - c01[k]) * tx;
                        out[k] = top + (bottom - top) * ty;
                    }
                    fine.color[i] = out;
                }
            }
        }

        pub(super) fn fill(pp: &PushPull, img: &mut Image, mask: &ImageMask) {
            let defined = mask.count_defined();
            let n = img.width * img.height;
            if defined == n {
                return;
            }
            let weight: Vec<f32> = (0..n)
                .map(|i| if mask.get_index(i) { 1.0 } else { 0.0 })
                .collect();
            let color: Vec<[f32; 3]> = img
                .data
                .iter()
                .zip(&weight)
                .map(|(c, &w)| if w > 0.0 { *c } else { [0.0; 3] })
                .collect();
            let mut pyramid = vec![Level {
                w: img.width,
                h: img.height,
                color,
                weight,
            }];
            loop {
                let last = &pyramid[pyramid.len() - 1];
                if (last.w == 1 && last.h == 1) || pp.levels.is_some_and(|l| pyramid.len() > l) {
                    break;
                }
                let next = pull(last);
                pyramid.push(next);
            }
            // coarsest level: remaining holes get the mean of the defined texels
            let coarsest = pyramid.len() - 1;
            if pyramid[coarsest].weight.iter().any(|&w| w <= 0.0) {
                let mut mean = [0.0f64; 3];
                for (p, &w) in pyramid[0].color.iter().zip(&pyramid[0].weight) {
                    if w > 0.0 {
                        for k in 0..3 {
                            mean[k] += f64::from(p[k]);
                        }
                    }
                }
                let mean = mean.map(|m| (m / defined as f64) as f32);
                let top = &mut pyramid[coarsest];
                for (c, w) in top.color.iter_mut().zip(&top.weight) {
                    if *w <= 0.0 {
                        *c = mean;
                    }
                }
            }
            for k in (0..coarsest).rev() {
                let (fine, coarse) = pyramid.split_at_mut(k + 1);
                push(&coarse[0], &mut fine[k], pp.periodic);
            }
            for (i, p) in img.data.iter_mut().enumerate() {
                if !mask.get_index(i) {
                    *p = pyramid[0].color[i];
                }
            }
        }
    }

    #[test]
    fn in_place_push_pull_is_bit_identical_to_the_oracle() {
        for (k, (w, h, p)) in [(64, 64, 0.5), (37, 23, 0.1), (5, 1, 0.4), (256, 8, 0.02)]
            .into_iter()
            .enumerate()
        {
            for pp in [
                PushPull::default(),
                PushPull::new(false, None),
                PushPull::new(true, Some(2)),
            ] {
                let (img, mask) = random_case(w, h, p, 11 + k as u64);
                if mask.count_defined() == 0 {
                    continue;
                }
                let mut a = img.clone();
                let mut b = img.clone();
                pp.fill(&mut a, &mask).unwrap();
                oracle::fill(&pp, &mut b, &mask);
                let same = a.data.iter().zip(&b.data).all(|(x, y)| {
                    x.iter()
                        .zip(y)
                        .all(|(u, v)| u.to_bits() == v.to_bits() || (u == v))
                });
                assert!(same, "{w}x{h} p {p} {pp:?}");
            }
        }
    }

    use super::*;
    use crate::tensor::{Btf, BtfShape, Mask};

    fn rng(seed: u64) -> impl FnMut() -> f32 {
        let mut s = seed;
        move || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (s >> 40) as f32 / (1u64 << 24) as f32
        }
    }

    fn random_case(w: usize, h: usize, p_defined: f32, seed: u64) -> (Image, ImageMask) {
        let mut r = rng(seed);
        let data = (0..w * h)
            .map(|_| [r(), r() * 2.0 - 1.0, r() * 10.0])
            .collect();
        let bools: Vec<bool> = (0..w * h).map(|_| r() < p_defined).collect();
        (
            Image::from_data(w, h, data).unwrap(),
            ImageMask::from_bools(w, h, &bools).unwrap(),
        )
    }

    #[test]
    fn all_defined_is_unchanged() {
        let (img, _) = random_case(13, 7, 1.0, 1);
        let mask = ImageMask::new(13, 7, true).unwrap();
        let mut out = img.clone();
        PushPull::default().fill(&mut out, &mask).unwrap();
        assert_eq!(out, img);
    }

    #[test]
    fn defined_texels_never_change_and_fill_is_convex() {
        for (w, h, seed) in [(16, 16, 2), (13, 7, 3), (1, 9, 4), (33, 2, 5), (64, 48, 6)] {
            for periodic in [true, false] {
                for levels in [None, Some(2)] {
                    let (img, mask) = random_case(w, h, 0.3, seed);
                    let mut out = img.clone();
                    PushPull { periodic, levels }.fill(&mut out, &mask).unwrap();
                    let mut lo = [f32::INFINITY; 3];
                    let mut hi = [f32::NEG_INFINITY; 3];
                    for i in 0..w * h {
                        if mask.get_index(i) {
                            assert_eq!(out.data[i], img.data[i]);
                            for k in 0..3 {
                                lo[k] = lo[k].min(img.data[i][k]);
                                hi[k] = hi[k].max(img.data[i][k]);
                            }
                        }
                    }
                    for p in &out.data {
                        for k in 0..3 {
                            assert!(
                                p[k].is_finite() && p[k] >= lo[k] - 1e-5 && p[k] <= hi[k] + 1e-5,
                                "{w}x{h}: {p:?}"
                            );
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn constant_image_with_holes_gets_the_constant() {
        let (_, mask) = random_case(37, 21, 0.2, 8);
        let c = [0.25f32, 0.5, 3.0];
        for periodic in [true, false] {
            let mut img = Image::filled(37, 21, c).unwrap();
            for (i, p) in img.data.iter_mut().enumerate() {
                if !mask.get_index(i) {
                    *p = [-100.0; 3]; // garbage in holes must not leak
                }
            }
            PushPull {
                periodic,
                levels: None,
            }
            .fill(&mut img, &mask)
            .unwrap();
            for p in &img.data {
                for k in 0..3 {
                    assert!((p[k] - c[k]).abs() <= 1e-6, "{p:?}");
                }
            }
        }
    }

    #[test]
    fn single_defined_texel_spreads_everywhere() {
        for (w, h) in [(16, 16), (10, 7), (5, 1)] {
            let mut mask = ImageMask::new(w, h, false).unwrap();
            mask.set(h / 2, w / 3, true);
            let mut img = Image::new(w, h).unwrap();
            img.set(h / 2, w / 3, [0.7, 0.1, 2.5]);
            PushPull::new(false, None).fill(&mut img, &mask).unwrap();
            for p in &img.data {
                assert!(
                    (p[0] - 0.7).abs() <= 1e-6
                        && (p[1] - 0.1).abs() <= 1e-6
                        && (p[2] - 2.5).abs() <= 1e-6
                );
            }
            // a limited pyramid falls back to the mean of the defined texels
            let mut img2 = Image::new(w, h).unwrap();
            img2.set(h / 2, w / 3, [0.7, 0.1, 2.5]);
            PushPull::new(true, Some(1)).fill(&mut img2, &mask).unwrap();
            assert!(img2.data.iter().all(|p| (p[2] - 2.5).abs() <= 1e-6));
        }
    }

    #[test]
    fn errors() {
        let mut img = Image::new(4, 4).unwrap();
        let none = ImageMask::new(4, 4, false).unwrap();
        let e = PushPull::default().fill(&mut img, &none).unwrap_err();
        assert_eq!(
            e,
            FillError::NoDefinedTexel {
                width: 4,
                height: 4
            }
        );
        let e = PushPull::default()
            .fill(&mut img, &ImageMask::new(4, 3, true).unwrap())
            .unwrap_err();
        assert!(matches!(e, FillError::SizeMismatch { mask_height: 3, .. }));
        img.set(2, 1, [f32::NAN, 0.0, 0.0]);
        let e = PushPull::default()
            .fill(&mut img, &ImageMask::new(4, 4, true).unwrap())
            .unwrap_err();
        assert!(
            matches!(e, FillError::NonFinite { col: 1, row: 2, .. }),
            "{e}"
        );
        let mut bad = Image {
            width: 4,
            height: 4,
            data: vec![[0.0; 3]; 3],
        };
        assert!(matches!(
            PushPull::default().fill(&mut bad, &none),
            Err(FillError::Image(_))
        ));
    }

    #[test]
    fn periodic_fills_border_from_the_opposite_border() {
        // 16 × 4: column 15 defined = 1, column 8 defined = 0, the rest undefined.
        let (w, h) = (16, 4);
        let mut mask = ImageMask::new(w, h, false).unwrap();
        let mut img = Image::new(w, h).unwrap();
        for row in 0..h {
            mask.set(row, 15, true);
            img.set(row, 15, [1.0; 3]);
            mask.set(row, 8, true);
            img.set(row, 8, [0.0; 3]);
        }
        let mut periodic = img.clone();
        PushPull::new(true, None)
            .fill(&mut periodic, &mask)
            .unwrap();
        let mut clamped = img.clone();
        PushPull::new(false, None)
            .fill(&mut clamped, &mask)
            .unwrap();
        let row: Vec<f32> = (0..w).map(|c| periodic.get(1, c)[0]).collect();
        let crow: Vec<f32> = (0..w).map(|c| clamped.get(1, c)[0]).collect();
        // column 0 is 1 texel from column 15 (value 1) across the border and 8 from column 8
        // (value 0): periodic filling leans to 1 and decreases away from the border; clamped
        // filling sees no source on its left and stays at the coarse mean (≤ 1/2).
        assert!(row[0] > 0.6, "periodic value at the left border {row:?}");
        assert!(
            row[0] > row[1] && row[1] > row[2],
            "periodic not decreasing from the border {row:?}"
        );
        assert!(
            crow[0] <= 0.5 + 1e-6,
            "clamped value at the left border {crow:?}"
        );
        assert!(row[0] > crow[0] + 0.2);
        // away from the border both modes agree on the right half
        assert!((row[12] - crow[12]).abs() < 0.1);
        // rows are identical (the image is constant along y)
        for c in 0..w {
            assert_eq!(periodic.get(0, c), periodic.get(3, c));
        }
    }

    #[test]
    fn flat_btf_fill_all_slices() {
        let shape = BtfShape::new(2, 3, 8, 8).unwrap();
        let mut mask = Mask::for_shape(&shape, true).unwrap();
        for r in 2..5 {
            for c in 1..6 {
                mask.set(0, r, c, false);
            }
        }
        for precision in [false, true] {
            let mut values = Btf::zeros_f32(shape).unwrap();
            for l in 0..3 {
                let img = Image::filled(8, 8, [l as f32 + 1.0, 0.5, 0.25]).unwrap();
                values.set_slice(0, l, &img).unwrap();
                values.set_slice(1, l, &img).unwrap();
                for r in 2..5 {
                    for c in 1..6 {
                        values.set(0, l, r, c, [-9.0; 3]);
                    }
                }
            }
            if precision {
                values = values.to_f16();
            }
            let mut flat = FlatBtf::new(values, mask.clone()).unwrap();
            fill_flat_btf(&mut flat, &PushPull::default()).unwrap();
            for l in 0..3 {
                let s = flat.values.slice(0, l).unwrap();
                assert!(
                    s.data
                        .iter()
                        .all(|p| (p[0] - (l as f32 + 1.0)).abs() < 1e-3),
                    "light {l}"
                );
            }
        }
        let mut none = FlatBtf::new(
            Btf::zeros_f32(shape).unwrap(),
            Mask::for_shape(&shape, false).unwrap(),
        )
        .unwrap();
        let e = fill_flat_btf(&mut none, &PushPull::default()).unwrap_err();
        assert!(matches!(
            e,
            FillError::Slice {
                view: 0,
                light: 0,
                ..
            } | FillError::Slice {
                view: 1,
                light: 0,
                ..
            }
        ));
    }
}
