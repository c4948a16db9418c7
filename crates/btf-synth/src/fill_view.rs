//! Push-pull filling of many images that share one mask (the light slices of a Flat-BTF
//! view), with btf-core's [`PushPull`] semantics exactly (same levels, same weights, same f32
//! operations in the same order).
//!
//! The weights of the push-pull pyramid depend only on the mask, so a [`PushPullPlan`]
//! computes them once: per coarse texel the list of its children of weight > 0 and their
//! weights (the pull), per level the texels of weight 0 with their four coarse neighbours and
//! bilinear fractions (the push). Filling one slice then costs only the colour arithmetic.
//!
//! Architecture invariant: a slice filled with a plan equals the same slice filled with
//! `btf_core::PushPull::fill_slice` (tested on random masks); children of weight 0 are
//! skipped, which adds `0 · 0` fewer times and changes no sum.

use btf_core::fill::push_axis;
use btf_core::{FillError, PushPull, Rgb, ShapeError};
use rayon::prelude::*;

/// One coarse level of the pyramid (levels 1, 2, ... of [`PushPull`]).
#[derive(Debug, Clone)]
struct Level {
    width: usize,
    height: usize,
    /// Offset of the level in the per-slice colour buffer.
    offset: usize,
    /// Pull: children of coarse texel `c` are `child[start[c]..start[c + 1]]`.
    start: Vec<u32>,
    /// Pull: (index in the finer level, weight) of each child of weight > 0.
    child: Vec<(u32, f32)>,
    /// Pull: the sum of the children's weights (0: the texel is a hole of this level).
    sum: Vec<f32>,
}

/// One push step into a texel of weight 0.
#[derive(Debug, Clone, Copy)]
struct PushTexel {
    /// Index in the finer level.
    fine: u32,
    /// Neighbours `(x0, y0), (x1, y0), (x0, y1), (x1, y1)` in the coarser level.
    coarse: [u32; 4],
    tx: f32,
    ty: f32,
}

/// The push-pull weights of one mask, for filling any number of images with that mask.
#[derive(Debug, Clone)]
pub struct PushPullPlan {
    width: usize,
    height: usize,
    defined_count: usize,
    defined: Vec<bool>,
    levels: Vec<Level>,
    /// Push into level k (0 = the image) from level k + 1, for k = 0..levels.len().
    push: Vec<Vec<PushTexel>>,
    /// Whether the coarsest level keeps texels of weight 0 (filled with the mean of the
    /// defined texels, only possible when `PushPull::levels` stops the pyramid early).
    mean_fallback: bool,
    /// Colour texels of all coarse levels together.
    buffer_len: usize,
}

impl PushPullPlan {
    /// The plan of `filler` for `width × height` images with the row-major mask `defined`.
    /// Errors: `defined` of the wrong length, a zero dimension, or no defined texel.
    pub fn new(
        filler: &PushPull,
        width: usize,
        height: usize,
        defined: &[bool],
    ) -> Result<Self, FillError> {
        if width == 0 || height == 0 {
            return Err(FillError::Image(ShapeError::InvalidDims {
                what: "push-pull plan",
                dims: format!("{width} × {height}"),
            }));
        }
        if defined.len() != width * height {
            return Err(FillError::Image(ShapeError::Length {
                what: "push-pull mask",
                found: defined.len(),
                expected: width * height,
            }));
        }
        let defined_count = defined.iter().filter(|d| **d).count();
        if defined_count == 0 {
            return Err(FillError::NoDefinedTexel { width, height });
        }
        let mut plan = Self {
            width,
            height,
            defined_count,
            defined: defined.to_vec(),
            levels: Vec::new(),
            push: Vec::new(),
            mean_fallback: false,
            buffer_len: 0,
        };
        if defined_count == width * height {
            return Ok(plan);
        }
        // Pull: the weights of every level, and per coarse texel its children of weight > 0.
        let mut fine_w: Vec<f32> = defined.iter().map(|&d| f32::from(u8::from(d))).collect();
        let (mut fw, mut fh) = (width, height);
        let mut offset = 0;
        let mut weights = vec![fine_w.clone()];
        loop {
            if (fw == 1 && fh == 1) || filler.levels.is_some_and(|l| plan.levels.len() + 1 > l) {
                break;
            }
            let (w, h) = (fw.div_ceil(2), fh.div_ceil(2));
            let mut start = Vec::with_capacity(w * h + 1);
            let mut child = Vec::new();
            let mut sum = Vec::with_capacity(w * h);
            let mut coarse_w = Vec::with_capacity(w * h);
            for y in 0..h {
                for x in 0..w {
                    start.push(child.len() as u32);
                    let mut sw = 0.0f32;
                    let mut count = 0u32;
                    for (dy, dx) in [(0, 0), (0, 1), (1, 0), (1, 1)] {
                        let (cx, cy) = (2 * x + dx, 2 * y + dy);
                        if cx >= fw || cy >= fh {
                            continue;
                        }
                        let i = cy * fw + cx;
                        count += 1;
                        sw += fine_w[i];
                        if fine_w[i] > 0.0 {
                            child.push((i as u32, fine_w[i]));
                        }
                    }
                    sum.push(sw);
                    coarse_w.push(sw / count as f32);
                }
            }
            start.push(child.len() as u32);
            plan.levels.push(Level {
                width: w,
                height: h,
                offset,
                start,
                child,
                sum,
            });
            offset += w * h;
            weights.push(coarse_w.clone());
            fine_w = coarse_w;
            (fw, fh) = (w, h);
        }
        plan.buffer_len = offset;
        plan.mean_fallback = fine_w.iter().any(|w| *w <= 0.0);
        // Push: the holes of every level below the coarsest, with their coarse neighbours.
        for k in 0..plan.levels.len() {
            let (fw, _) = if k == 0 {
                (width, height)
            } else {
                (plan.levels[k - 1].width, plan.levels[k - 1].height)
            };
            let c = &plan.levels[k];
            let mut list = Vec::new();
            for (i, w) in weights[k].iter().enumerate() {
                if *w > 0.0 {
                    continue;
                }
                let (x, y) = (i % fw, i / fw);
                let (x0, x1, tx) = push_axis(x, c.width, filler.periodic);
                let (y0, y1, ty) = push_axis(y, c.height, filler.periodic);
                let at = |cx: usize, cy: usize| (cy * c.width + cx) as u32;
                list.push(PushTexel {
                    fine: i as u32,
                    coarse: [at(x0, y0), at(x1, y0), at(x0, y1), at(x1, y1)],
                    tx,
                    ty,
                });
            }
            plan.push.push(list);
        }
        Ok(plan)
    }

    /// Image width.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Image height.
    pub fn height(&self) -> usize {
        self.height
    }

    /// Fills the holes of one `width × height` image in place, as
    /// `PushPull::fill_slice` does with this plan's mask; `scratch` is a reusable colour
    /// buffer. On error (wrong length, a non-finite defined value) `data` is unchanged.
    pub fn fill_slice(&self, data: &mut [Rgb], scratch: &mut Vec<Rgb>) -> Result<(), FillError> {
        let n = self.width * self.height;
        if data.len() != n {
            return Err(FillError::Image(ShapeError::Length {
                what: "image data",
                found: data.len(),
                expected: n,
            }));
        }
        if self.levels.is_empty() {
            self.check_finite(data)?;
            // No coarser level (`levels = Some(0)`): the holes get the mean.
            if self.mean_fallback {
                let mean = self.mean(data);
                for (t, d) in data.iter_mut().zip(&self.defined) {
                    if !*d {
                        *t = mean;
                    }
                }
            }
            return Ok(());
        }
        scratch.resize(self.buffer_len, [0.0; 3]);
        let buf = &mut scratch[..self.buffer_len];
        // Pull.
        for (k, level) in self.levels.iter().enumerate() {
            let (fine, coarse): (&[Rgb], &mut [Rgb]) = if k == 0 {
                (&*data, &mut buf[..level.width * level.height])
            } else {
                let prev = &self.levels[k - 1];
                let (a, b) = buf.split_at_mut(level.offset);
                (
                    &a[prev.offset..prev.offset + prev.width * prev.height],
                    &mut b[..level.width * level.height],
                )
            };
            for (c, out) in coarse.iter_mut().enumerate() {
                let sw = level.sum[c];
                if sw > 0.0 {
                    let mut sc = [0.0f32; 3];
                    let r = level.start[c] as usize..level.start[c + 1] as usize;
                    for &(i, w) in &level.child[r] {
                        let t = &fine[i as usize];
                        for j in 0..3 {
                            sc[j] += w * t[j];
                        }
                    }
                    *out = [sc[0] / sw, sc[1] / sw, sc[2] / sw];
                } else {
                    *out = [0.0; 3];
                }
            }
        }
        // A non-finite defined value makes its ancestors non-finite up to the coarsest level
        // (weights > 0), so only a non-finite coarsest level needs the full check.
        let top = &self.levels[self.levels.len() - 1];
        if buf[top.offset..top.offset + top.width * top.height]
            .iter()
            .any(|t| !t.iter().all(|v| v.is_finite()))
        {
            self.check_finite(data)?;
        }
        // Coarsest level: remaining holes get the mean of the defined texels.
        if self.mean_fallback {
            let mean = self.mean(data);
            let top = &self.levels[self.levels.len() - 1];
            for (c, t) in buf[top.offset..top.offset + top.width * top.height]
                .iter_mut()
                .enumerate()
            {
                if top.sum[c] <= 0.0 {
                    *t = mean;
                }
            }
        }
        // Push, coarse to fine; level 0 is the image itself.
        for k in (0..self.levels.len()).rev() {
            let c = &self.levels[k];
            let (lower, upper) = buf.split_at_mut(c.offset);
            let coarse = &upper[..c.width * c.height];
            let fine: &mut [Rgb] = if k == 0 {
                &mut *data
            } else {
                let f = &self.levels[k - 1];
                &mut lower[f.offset..f.offset + f.width * f.height]
            };
            for p in &self.push[k] {
                let [c00, c10, c01, c11] = p.coarse.map(|i| coarse[i as usize]);
                let t = &mut fine[p.fine as usize];
                for j in 0..3 {
                    let top = c00[j] + (c10[j] - c00[j]) * p.tx;
                    let bottom = c01[j] + (c11[j] - c01[j]) * p.tx;
                    t[j] = top + (bottom - top) * p.ty;
                }
            }
        }
        Ok(())
    }

    /// The error of btf-core's check for the first non-finite defined value of `data`.
    fn check_finite(&self, data: &[Rgb]) -> Result<(), FillError> {
        match (0..data.len()).find(|&i| self.defined[i] && !data[i].iter().all(|v| v.is_finite())) {
            Some(i) => Err(FillError::NonFinite {
                col: i % self.width,
                row: i / self.width,
                value: data[i],
            }),
            None => Ok(()),
        }
    }

    /// The mean of the defined texels of `data` (f64 sum in index order, as btf-core).
    fn mean(&self, data: &[Rgb]) -> Rgb {
        let mut mean = [0.0f64; 3];
        for (t, d) in data.iter().zip(&self.defined) {
            if *d {
                for j in 0..3 {
                    mean[j] += f64::from(t[j]);
                }
            }
        }
        mean.map(|m| (m / self.defined_count as f64) as f32)
    }

    /// Fills every `width × height` image of `data` (consecutive slices) in parallel; a
    /// slice that fails (a non-finite defined value) is left unchanged and the first such
    /// error is returned after all others are filled.
    pub fn fill_slices(&self, data: &mut [Rgb]) -> Result<(), FillError> {
        let n = self.width * self.height;
        if !data.len().is_multiple_of(n) {
            return Err(FillError::Image(ShapeError::Length {
                what: "image slices",
                found: data.len(),
                expected: data.len().div_ceil(n) * n,
            }));
        }
        let errors: Vec<FillError> = data
            .par_chunks_mut(n)
            .map_init(Vec::new, |scratch, slice| {
                self.fill_slice(slice, scratch).err()
            })
            .flatten()
            .collect();
        errors.into_iter().next().map_or(Ok(()), Err)
    }
}
