//! Value transforms a codec may fit in instead of linear RGB: the values are mapped before the
//! fit and mapped back after decoding, so the codec spends its error where CIELAB sees it.
//!
//! CIELAB lightness grows like Y^(1/3) (and linearly, with slope 903, below Y = 0.0089): a
//! linear-RGB error in a shadow costs many times the ΔE of the same error in a lit texel, yet
//! a least-squares fit in linear RGB weighs both alike. `sqrt` compresses the range part of the
//! way (its inverse, a square, is exact and cheap to decode); `cbrt` all the way to CIELAB's
//! exponent. Measured on the rd at 64² and at paper scale (BENCHMARKS.md, "Value transforms"):
//! both lower ΔE76 of the PCA codecs by up to 40 % at equal bytes; `sqrt` is the better of the
//! two for `pca-global`, and for `lpca` at paper scale (`cbrt` was up to 1.5 % better at 64²,
//! 2.7–3.1 % worse at 256² on Button).
//!
//! Invariants: `linear` is the identity (streams of codecs that default to it are unchanged);
//! `sqrt` and `cbrt` map every finite value to a finite one (negative values and NaN to 0), and
//! their inverses map every decoded value to a value ≥ 0 (the inverse of a negative value is
//! 0: a square would turn a small undershoot into a positive reflectance).

use crate::input::EncodeInput;
use btf_core::{Btf, Storage};
use half::f16;
use half::slice::HalfFloatSliceExt;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// The transform a codec fits in (a codec parameter, stored in its payload).
#[derive(Serialize, Deserialize, Clone, Copy, Debug, PartialEq, Eq, Default)]
#[serde(rename_all = "lowercase")]
pub enum Transform {
    /// The values as given (linear RGB reflectance factors).
    #[default]
    Linear,
    /// `sqrt(max(x, 0))` before the fit, `max(y, 0)²` after decoding.
    Sqrt,
    /// `cbrt(max(x, 0))` before the fit, `max(y, 0)³` after decoding: CIELAB's own exponent.
    Cbrt,
}

impl Transform {
    /// Every transform, in tag order.
    pub const ALL: [Transform; 3] = [Transform::Linear, Transform::Sqrt, Transform::Cbrt];

    /// Whether this is `linear` (for `#[serde(skip_serializing_if = "Transform::is_linear")]`:
    /// a codec's settings, and so the plan fingerprints of earlier runs, stay as they were).
    pub fn is_linear(&self) -> bool {
        *self == Transform::Linear
    }

    /// The byte a payload stores.
    pub fn tag(self) -> u8 {
        match self {
            Transform::Linear => 0,
            Transform::Sqrt => 1,
            Transform::Cbrt => 2,
        }
    }

    /// The transform of a stored byte (`None`: not a known tag).
    pub fn from_tag(tag: u8) -> Option<Self> {
        Self::ALL.into_iter().find(|t| t.tag() == tag)
    }

    /// The name in parameter files.
    pub fn name(self) -> &'static str {
        match self {
            Transform::Linear => "linear",
            Transform::Sqrt => "sqrt",
            Transform::Cbrt => "cbrt",
        }
    }

    /// The forward map of one value.
    #[inline]
    pub fn forward(self, x: f32) -> f32 {
        match self {
            Transform::Linear => x,
            // `max` maps NaN to 0.
            Transform::Sqrt => x.max(0.0).sqrt(),
            Transform::Cbrt => x.max(0.0).cbrt(),
        }
    }

    /// The inverse map of one decoded value.
    #[inline]
    pub fn inverse(self, y: f32) -> f32 {
        match self {
            Transform::Linear => y,
            Transform::Sqrt => {
                let t = y.max(0.0);
                t * t
            }
            Transform::Cbrt => {
                let t = y.max(0.0);
                t * t * t
            }
        }
    }

    /// Maps decoded values back in place (nothing for `linear`); parallel over long slices.
    pub fn inverse_in_place(self, values: &mut [f32]) {
        if self == Transform::Linear {
            return;
        }
        values
            .par_chunks_mut(1 << 15)
            .for_each(|c| c.iter_mut().for_each(|y| *y = self.inverse(*y)));
    }

    /// Runs `fit` on `input` with its values transformed (`input` itself for `linear`): the one
    /// place a codec's encode applies its transform. The transformed copy lives for the call.
    pub fn fit_on<R>(self, input: &EncodeInput<'_>, fit: impl FnOnce(&EncodeInput<'_>) -> R) -> R {
        match self.apply(input.values) {
            Some(values) => fit(&EncodeInput {
                values: &values,
                ..*input
            }),
            None => fit(input),
        }
    }

    /// The transformed copy of `values` in the same storage (f16 stays f16), or `None` for
    /// `linear` (use the values as they are). Costs one copy of the values.
    pub fn apply(self, values: &Btf) -> Option<Btf> {
        if self == Transform::Linear {
            return None;
        }
        const PART: usize = 1 << 14;
        let storage = match values.storage() {
            Storage::F32(x) => Storage::F32(x.par_iter().map(|&v| self.forward(v)).collect()),
            Storage::F16(x) => {
                let mut out = vec![f16::ZERO; x.len()];
                out.par_chunks_mut(PART)
                    .zip(x.par_chunks(PART))
                    .for_each(|(o, s)| {
                        let mut buf = [0.0f32; PART];
                        let buf = &mut buf[..s.len()];
                        s.convert_to_f32_slice(buf);
                        buf.iter_mut().for_each(|v| *v = self.forward(*v));
                        o.convert_from_f32_slice(buf);
                    });
                Storage::F16(out)
            }
        };
        // Same shape, same length: cannot fail.
        Some(Btf::from_storage(values.shape(), storage).expect("same shape as the input"))
    }
}

impl std::fmt::Display for Transform {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use btf_core::BtfShape;

    #[test]
    fn tags_round_trip_and_unknown_tags_are_rejected() {
        for t in Transform::ALL {
            assert_eq!(Transform::from_tag(t.tag()), Some(t));
        }
        assert_eq!(Transform::from_tag(3), None);
        assert_eq!(Transform::from_tag(255), None);
    }

    #[test]
    fn sqrt_inverts_exactly_on_squares_and_clamps_what_is_not_a_reflectance() {
        for t in [Transform::Sqrt, Transform::Cbrt] {
            for x in [0.0f32, 0.25, 1.0, 4.0, 1e-6, 1e4] {
                let y = t.forward(x);
                assert!((t.inverse(y) - x).abs() <= 1e-6 * x.max(1.0), "{t} {x}");
            }
            assert_eq!(t.forward(-1.0), 0.0);
            assert_eq!(t.inverse(-0.5), 0.0);
        }
        assert_eq!(Transform::Cbrt.inverse(2.0), 8.0);
        let t = Transform::Sqrt;
        assert_eq!(t.forward(-1.0), 0.0);
        assert_eq!(t.forward(f32::NAN), 0.0);
        assert_eq!(t.inverse(-0.5), 0.0);
        assert_eq!(t.inverse(3.0), 9.0);
        assert_eq!(Transform::Linear.inverse(-0.5), -0.5);
        let mut v = vec![-1.0f32, 0.5, 2.0];
        t.inverse_in_place(&mut v);
        assert_eq!(v, [0.0, 0.25, 4.0]);
    }

    #[test]
    fn apply_keeps_storage_and_shape_and_maps_every_value() {
        let shape = BtfShape::new(2, 3, 5, 7).unwrap();
        let values: Vec<f32> = (0..shape.values()).map(|i| (i % 17) as f32 * 0.3).collect();
        let b = Btf::from_f32(shape, values.clone()).unwrap();
        assert!(Transform::Linear.apply(&b).is_none());
        for input in [b.clone(), b.to_f16()] {
            let out = Transform::Sqrt.apply(&input).unwrap();
            assert_eq!(out.shape(), shape);
            assert_eq!(
                std::mem::discriminant(out.storage()),
                std::mem::discriminant(input.storage())
            );
            let tol = if matches!(input.storage(), Storage::F16(_)) {
                2e-3
            } else {
                1e-6
            };
            for (i, &x) in values.iter().enumerate() {
                let y = out.value_f32(i);
                assert!((y - x.sqrt()).abs() <= tol * x.sqrt().max(1.0), "{i}: {y}");
            }
        }
    }
}
