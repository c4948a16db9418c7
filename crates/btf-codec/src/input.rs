//! [`EncodeInput`]: what a codec is given to encode (a BTF, or a Flat-BTF with its mask, and the
//! directions of its views and lights).

use crate::error::{CodecError, Result};
use btf_core::{Btf, BtfShape, Direction, Mask, Storage};

/// The input of [`crate::Codec::encode`]. Architecture invariant (checked by [`EncodeInput::new`]
/// and [`EncodeInput::with_mask`]): `views.len() == shape.views`, `lights.len() ==
/// shape.lights`, the mask (if any) has the views, rows and columns of the values, and every
/// defined value is finite (undefined values are "don't care" and may hold anything finite).
#[derive(Debug, Clone, Copy)]
pub struct EncodeInput<'a> {
    /// The values: a BTF, or the values of a Flat-BTF (view-major, DESIGN §3).
    pub values: &'a Btf,
    /// Defined texels per view (a Flat-BTF's mask); `None`: every texel is defined.
    pub mask: Option<&'a Mask>,
    /// View direction of each view index.
    pub views: &'a [Direction],
    /// Light direction of each light index.
    pub lights: &'a [Direction],
    /// Seed of any randomized step (randomized SVD, k-means initialization).
    pub seed: u64,
}

impl<'a> EncodeInput<'a> {
    /// An input with every texel defined, checked.
    pub fn new(values: &'a Btf, views: &'a [Direction], lights: &'a [Direction]) -> Result<Self> {
        let input = EncodeInput {
            values,
            mask: None,
            views,
            lights,
            seed: 0,
        };
        input.validate()?;
        Ok(input)
    }

    /// The same input restricted to the defined texels of `mask`, checked.
    pub fn with_mask(self, mask: &'a Mask) -> Result<Self> {
        let input = EncodeInput {
            mask: Some(mask),
            ..self
        };
        input.validate()?;
        Ok(input)
    }

    /// The same input with another seed.
    pub fn with_seed(self, seed: u64) -> Self {
        EncodeInput { seed, ..self }
    }

    /// The shape of the values.
    pub fn shape(&self) -> BtfShape {
        self.values.shape()
    }

    /// Whether texel `(r, c)` of view `v` is defined.
    pub fn defined(&self, v: usize, r: usize, c: usize) -> bool {
        self.mask.is_none_or(|m| m.get(v, r, c))
    }

    /// Checks the invariants of the type.
    pub fn validate(&self) -> Result<()> {
        let s = self.shape();
        if self.views.len() != s.views {
            return Err(CodecError::Input {
                what: "view directions",
                found: self.views.len().to_string(),
                expected: format!("{} (the views of the values)", s.views),
            });
        }
        if self.lights.len() != s.lights {
            return Err(CodecError::Input {
                what: "light directions",
                found: self.lights.len().to_string(),
                expected: format!("{} (the lights of the values)", s.lights),
            });
        }
        for (what, dirs) in [
            ("view direction", self.views),
            ("light direction", self.lights),
        ] {
            if let Some((i, d)) = dirs
                .iter()
                .enumerate()
                .find(|(_, d)| !(d.theta.is_finite() && d.phi.is_finite()))
            {
                return Err(CodecError::Input {
                    what,
                    found: format!("#{i} = ({}, {}) rad", d.theta, d.phi),
                    expected: "finite angles".into(),
                });
            }
        }
        if let Some(m) = self.mask
            && (m.views(), m.rows(), m.cols()) != (s.views, s.rows, s.cols)
        {
            return Err(CodecError::Input {
                what: "mask shape (views × rows × cols)",
                found: format!("{} × {} × {}", m.views(), m.rows(), m.cols()),
                expected: format!("{} × {} × {}", s.views, s.rows, s.cols),
            });
        }
        let n = s.slice_texels();
        let per_view = 3 * s.lights * n;
        let bad = |x: f32| !x.is_finite();
        let check = |i: usize, x: f32| -> Result<()> {
            if bad(x) {
                let v = i / per_view;
                let texel = (i / 3) % n;
                if self.defined(v, texel / s.cols, texel % s.cols) {
                    return Err(CodecError::Input {
                        what: "defined value",
                        found: format!("{x} at value index {i}"),
                        expected: "a finite number".into(),
                    });
                }
            }
            Ok(())
        };
        // In parallel chunks; the error is the first bad value's, whatever the number of threads.
        // A chunk is first tested on its bits (exponent all ones: an OR-reduction that
        // vectorizes, no f16 conversion); only a chunk with a non-finite value is read as f32,
        // through its own buffer, to find which and whether it is defined.
        use rayon::prelude::*;
        const PART: usize = 1 << 16;
        let total = s.values();
        let all_finite = |start: usize, end: usize| match self.values.storage() {
            Storage::F32(x) => {
                x[start..end].iter().fold(0u32, |a, v| {
                    a | u32::from(v.to_bits() & 0x7f80_0000 == 0x7f80_0000)
                }) == 0
            }
            Storage::F16(x) => {
                x[start..end]
                    .iter()
                    .fold(0u16, |a, v| a | u16::from(v.to_bits() & 0x7c00 == 0x7c00))
                    == 0
            }
        };
        match (0..total.div_ceil(PART))
            .into_par_iter()
            .find_map_first(|c| {
                let start = c * PART;
                if all_finite(start, (start + PART).min(total)) {
                    return None;
                }
                let mut buf = vec![0.0f32; (total - start).min(PART)];
                self.values.read_f32(start, &mut buf);
                buf.iter()
                    .enumerate()
                    .find_map(|(k, &x)| check(start + k, x).err())
            }) {
            Some(e) => Err(e),
            None => Ok(()),
        }
    }

    /// The values of view `v` as f32 (`lights · rows · cols · 3`), undefined texels replaced by
    /// `undefined` (e.g. 0, or anything a codec wants them to be).
    pub fn view_f32(&self, v: usize, undefined: Option<f32>) -> Vec<f32> {
        let s = self.shape();
        let n = s.slice_texels();
        let mut out = self.values.view_f32(v).into_owned();
        if let (Some(m), Some(u)) = (self.mask, undefined) {
            for t in 0..n {
                if !m.get(v, t / s.cols, t % s.cols) {
                    for l in 0..s.lights {
                        out[3 * (l * n + t)..3 * (l * n + t) + 3].fill(u);
                    }
                }
            }
        }
        // Non-finite values can only sit at undefined texels (validated); never pass them on.
        for x in &mut out {
            if !x.is_finite() {
                *x = 0.0;
            }
        }
        out
    }

    /// The ABRDF of texel `(r, c)`: `views · lights · 3` values in (view, light, RGB) order, and
    /// its per-view definedness.
    pub fn abrdf(&self, r: usize, c: usize) -> (Vec<f32>, Vec<bool>) {
        let s = self.shape();
        let mut out = Vec::with_capacity(3 * s.views * s.lights);
        let mut defined = Vec::with_capacity(s.views);
        for v in 0..s.views {
            defined.push(self.defined(v, r, c));
            for l in 0..s.lights {
                let x = self.values.get(v, l, r, c);
                out.extend(x.map(|x| if x.is_finite() { x } else { 0.0 }));
            }
        }
        (out, defined)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fixtures::directions;

    /// 3 views × 2 lights × 120 × 120 texels (259 200 values: 4 parts of validate's 65 536).
    fn tensor() -> Btf {
        let mut b = Btf::zeros_f32(BtfShape::new(3, 2, 120, 120).expect("shape")).expect("btf");
        b.set(0, 0, 0, 0, [0.5, 0.25, 1.0]);
        b
    }

    fn check(b: &Btf, mask: Option<&Mask>) -> Result<()> {
        let (views, lights) = (directions(3), directions(2));
        EncodeInput {
            values: b,
            mask,
            views: &views,
            lights: &lights,
            seed: 0,
        }
        .validate()
    }

    #[test]
    fn non_finite_defined_values_are_found_in_f32_and_f16() {
        for (v, l, r, c, bad) in [
            (2, 1, 119, 117, f32::NAN),
            (1, 0, 60, 7, f32::INFINITY),
            (0, 1, 3, 4, f32::NEG_INFINITY),
        ] {
            let mut b = tensor();
            b.set(v, l, r, c, [0.0, bad, 0.0]);
            // A second bad value later in the tensor: the error names the first.
            b.set(2, 1, 119, 118, [f32::NAN; 3]);
            let index = 3 * b.shape().index(v, l, r, c) + 1;
            for t in [b.clone(), b.to_f16()] {
                let e = check(&t, None).expect_err("non-finite value accepted");
                let msg = e.to_string();
                assert!(msg.contains(&format!("at value index {index}")), "{msg}");
            }
            // Undefined there: accepted (unless the second bad value is defined).
            let mut m = Mask::new(3, 120, 120, true).expect("mask");
            m.set(v, r, c, false);
            m.set(2, 119, 118, false);
            for t in [b.clone(), b.to_f16()] {
                let r = check(&t, Some(&m));
                assert!(r.is_ok(), "{r:?}");
            }
        }
        assert!(check(&tensor(), None).is_ok());
        assert!(check(&tensor().to_f16(), None).is_ok());
    }
}
