//! Small synthetic BTFs generated in code, for codec tests and the conformance kit.
//!
//! Every fixture is deterministic for its arguments. Directions come from [`directions`]:
//! polar angles spread over 0°..75°, azimuths by the golden angle.

use crate::codec::Codec;
use crate::input::EncodeInput;
use crate::metrics::{ErrorStats, compare};
use btf_core::rng::SplitMix64;
use btf_core::{Btf, BtfShape, Direction, Mask};

/// `n` directions: θ_i = 75° · i / max(n − 1, 1), φ_i = 137.5° · i.
pub fn directions(n: usize) -> Vec<Direction> {
    (0..n)
        .map(|i| {
            let th = 75.0 * i as f64 / (n.max(2) - 1) as f64;
            Direction::from_degrees(th, (137.507_764 * i as f64) % 360.0)
        })
        .collect()
}

/// A fixture: values with the directions they were made for and an optional mask.
#[derive(Debug, Clone)]
pub struct Fixture {
    /// What the fixture is (for messages).
    pub name: &'static str,
    /// The values.
    pub values: Btf,
    /// View directions.
    pub views: Vec<Direction>,
    /// Light directions.
    pub lights: Vec<Direction>,
    /// Defined texels (`None`: all).
    pub mask: Option<Mask>,
}

impl Fixture {
    /// The fixture as codec input, its mask included.
    pub fn input(&self) -> crate::Result<EncodeInput<'_>> {
        let input = EncodeInput::new(&self.values, &self.views, &self.lights)?;
        match &self.mask {
            Some(m) => input.with_mask(m),
            None => Ok(input),
        }
    }

    /// Adds Gaussian noise of standard deviation `sigma` to every value (SplitMix64 `seed`,
    /// values in the DESIGN §3 order, channels in order): a full-rank fixture with the
    /// decaying spectrum of the original.
    pub fn add_noise(&mut self, sigma: f32, seed: u64) {
        let s = self.values.shape();
        let mut rng = SplitMix64::new(seed);
        for v in 0..s.views {
            for l in 0..s.lights {
                for r in 0..s.rows {
                    for c in 0..s.cols {
                        let x = self.values.get(v, l, r, c);
                        let y = x.map(|x| x + sigma * rng.normal() as f32);
                        self.values.set(v, l, r, c, y);
                    }
                }
            }
        }
    }

    /// Encodes the fixture with `codec`, decodes the stream and returns the error over the
    /// defined values.
    pub fn error_of<C: Codec>(&self, codec: &C) -> crate::Result<ErrorStats> {
        let decoded = C::decode(&codec.encode(&self.input()?)?)?;
        Ok(compare(&self.values, &decoded, self.mask.as_ref()))
    }

    /// Marks texel (row, col) of view v undefined wherever `undefined(v, row, col)` (on top of
    /// the mask there is; none: all defined) and sets its values under every light to
    /// `garbage`, which a codec must treat as "don't care".
    pub fn mask_out(&mut self, undefined: impl Fn(usize, usize, usize) -> bool, garbage: f32) {
        let shape = self.values.shape();
        let mask = self
            .mask
            .get_or_insert_with(|| Mask::for_shape(&shape, true).expect("fixture mask"));
        for v in 0..shape.views {
            for r in 0..shape.rows {
                for c in 0..shape.cols {
                    if undefined(v, r, c) {
                        mask.set(v, r, c, false);
                        for l in 0..shape.lights {
                            self.values.set(v, l, r, c, [garbage; 3]);
                        }
                    }
                }
            }
        }
    }

    fn from_fn(
        name: &'static str,
        shape: BtfShape,
        f: impl Fn(usize, usize, usize, usize, Direction, Direction) -> [f32; 3],
    ) -> Fixture {
        let views = directions(shape.views);
        let lights = directions(shape.lights);
        let mut values = Btf::zeros_f32(shape).expect("fixture shape");
        for (v, &dv) in views.iter().enumerate() {
            for (l, &dl) in lights.iter().enumerate() {
                for r in 0..shape.rows {
                    for c in 0..shape.cols {
                        values.set(v, l, r, c, f(v, l, r, c, dv, dl));
                    }
                }
            }
        }
        Fixture {
            name,
            values,
            views,
            lights,
            mask: None,
        }
    }
}

/// Albedo of texel (r, c): a smooth colourful pattern in (0.1, 0.9).
pub fn albedo(r: usize, c: usize) -> [f32; 3] {
    let (x, y) = (c as f32 * 0.7, r as f32 * 0.9);
    [
        0.5 + 0.4 * (x.sin() * y.cos()),
        0.5 + 0.4 * ((x + y) * 0.5).cos(),
        0.5 + 0.4 * (x * 0.3 - y * 0.8).sin(),
    ]
}

/// A smooth, plausible BTF: albedo × cosine falloff of light and view, plus a soft highlight.
pub fn smooth(shape: BtfShape) -> Fixture {
    Fixture::from_fn("smooth", shape, |_, _, r, c, v, l| {
        let a = albedo(r, c);
        let (cl, cv) = (l.theta.cos() as f32, v.theta.cos() as f32);
        let h = ((v.dot(l) as f32 + 1.0) * 0.5).powi(8) * 0.3;
        a.map(|a| a * (0.15 + 0.85 * cl) * (0.8 + 0.2 * cv) + h)
    })
}

/// A BTF whose ABRDF matrix (texels × views·lights·3) is `mean + U W` with `k` factors: exactly
/// rank k after removing the mean, globally and per view.
pub fn rank_k(shape: BtfShape, k: usize, seed: u64) -> Fixture {
    let mut rng = SplitMix64::new(seed);
    let n = shape.slice_texels();
    let cols = shape.views * shape.lights * 3;
    let u: Vec<f64> = (0..n * k).map(|_| rng.normal()).collect();
    let w: Vec<f64> = (0..k * cols).map(|_| rng.normal() * 0.1).collect();
    let mean: Vec<f64> = (0..cols).map(|_| 0.5 + 0.3 * rng.uniform()).collect();
    Fixture::from_fn("rank-k", shape, |v, l, r, c, _, _| {
        let t = r * shape.cols + c;
        let mut out = [0.0f32; 3];
        for (ch, o) in out.iter_mut().enumerate() {
            let j = (v * shape.lights + l) * 3 + ch;
            let mut x = mean[j];
            for q in 0..k {
                x += u[t * k + q] * w[q * cols + j];
            }
            *o = x as f32;
        }
        out
    })
}

/// The squares of a rank-k fixture whose values all lie in [1, 3]: rank k (plus the mean) after
/// a `sqrt` [transform](crate::transform::Transform), full rank before it.
pub fn squared_rank_k(shape: BtfShape, k: usize, seed: u64) -> Fixture {
    let mut rng = SplitMix64::new(seed);
    let n = shape.slice_texels();
    let cols = shape.views * shape.lights * 3;
    // |Σ u w| ≤ k · 1 · (0.9 / k) < 1 around a mean of 2: every root in (1, 3).
    let u: Vec<f64> = (0..n * k).map(|_| 2.0 * rng.uniform() - 1.0).collect();
    let w: Vec<f64> = (0..k * cols)
        .map(|_| (2.0 * rng.uniform() - 1.0) * 0.9 / k as f64)
        .collect();
    Fixture::from_fn("squared rank-k", shape, |v, l, r, c, _, _| {
        let t = r * shape.cols + c;
        let mut out = [0.0f32; 3];
        for (ch, o) in out.iter_mut().enumerate() {
            let j = (v * shape.lights + l) * 3 + ch;
            let mut x = 2.0;
            for q in 0..k {
                x += u[t * k + q] * w[q * cols + j];
            }
            *o = (x * x) as f32;
        }
        out
    })
}

/// Every value 0.
pub fn black(shape: BtfShape) -> Fixture {
    Fixture::from_fn("all-black", shape, |_, _, _, _, _, _| [0.0; 3])
}

/// Every value `x`.
pub fn constant(shape: BtfShape, x: f32) -> Fixture {
    Fixture::from_fn("constant", shape, move |_, _, _, _, _, _| [x; 3])
}

/// [`smooth`] with a Flat-BTF-like mask: texel (0, 0) defined in view 1 only (view 0 when there
/// is one view), a diagonal band undefined in every view but the first, and the undefined values
/// set to `garbage` (finite: "don't care").
pub fn one_view_texel(shape: BtfShape, garbage: f32) -> Fixture {
    let mut f = smooth(shape);
    let only = 1.min(shape.views - 1);
    f.mask_out(
        |v, r, c| match (r, c) {
            (0, 0) => v != only,
            _ => v > 0 && c == (r + v) % shape.cols,
        },
        garbage,
    );
    f.name = "one-view texel";
    f
}

/// [`smooth`] of 2 views × 3 lights × 4 × 5 with one value of magnitude 1e30 (view 1, light 2,
/// texel (3, 4)): its square overflows f32, so f32 products of the input (a Gram, a
/// covariance) are not finite.
pub fn f32_overflow() -> Fixture {
    let mut f = smooth(BtfShape::new(2, 3, 4, 5).expect("fixture shape"));
    f.values.set(1, 2, 3, 4, [1e30, -1e30, 1e30]);
    f.name = "f32 overflow";
    f
}

/// [`smooth`] scaled per texel by 10^e with e uniform in −6..4: values from about 1e-7 to 1e4.
pub fn extreme_range(shape: BtfShape, seed: u64) -> Fixture {
    let mut rng = SplitMix64::new(seed);
    let scale: Vec<f32> = (0..shape.slice_texels())
        .map(|_| 10f64.powf(-6.0 + 10.0 * rng.uniform()) as f32)
        .collect();
    let mut f = smooth(shape);
    for v in 0..shape.views {
        for l in 0..shape.lights {
            for r in 0..shape.rows {
                for c in 0..shape.cols {
                    let s = scale[r * shape.cols + c];
                    let x = f.values.get(v, l, r, c);
                    f.values.set(v, l, r, c, x.map(|x| x * s));
                }
            }
        }
    }
    f.name = "values 1e-6..1e4";
    f
}
