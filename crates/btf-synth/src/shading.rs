//! Geometric shading normalization of a Flat-BTF (`flat_shading = "geometric"`).
//!
//! A Flat-BTF texel is one surface point, and a decoder of a geometric parallax mode
//! (`height-map`, `mesh`) holds the geometry that point lies on. From it alone the decoder can
//! compute the *geometric term* of every texel and light,
//! `G(x, l) = max(0, n_s(x)·l) · lit(x, l)` (the cosine of the shading normal and the hard
//! shadow of the tile, exactly as the Flat-BTF's shading computes them), so the codec need not
//! carry it. The encoder divides it out and gives the codec the *reflectance*
//! `R(x, v, l) = F(x, v, l) / G(x, l)`; the decoder multiplies it back. For a Lambertian
//! material R is the albedo, constant over views and lights, so the high-rank part of the
//! Flat-BTF (hard shadows, the cosine falloff of every facet) costs no bytes; for Phong it is
//! π f_r, the BRDF itself.
//!
//! Where `G < G_MIN` (grazing light, shadow) the quotient carries no information and, for a
//! fitted Flat-BTF, may be an outlier: R is then the texel's least-squares reflectance over the
//! view's lights, `Σ_l F G / Σ_l G²` (for a Lambertian the albedo again), and the decoded value
//! is `G · R` as everywhere. Texels not visible from the view are not touched (the caller fills
//! them, before the codec and after it, as without shading).
//!
//! Invariants: [`GeometricTerm::shade_view`] after [`GeometricTerm::normalize_view`] gives back
//! every defined value with `G ≥ G_MIN` to within f32 rounding; the term a decoder computes
//! from the side information ([`GeometricTerm::of_side`]) is bit-identical to the encoder's
//! (same code on the same decoded tile); an unshaded texel (no surface point) has G = 0.

use btf_core::{Direction, Rgb};
use rayon::prelude::*;

use crate::error::{Result, SynthError};
use crate::flat::FlatBtfBuilder;
use crate::flat_pipeline::SideInfo;
use crate::parallax;

/// Below this geometric term a texel's reflectance is its least-squares value over the view's
/// lights instead of the quotient `F / G` (cosine of about 88.9°).
pub const G_MIN: f32 = 0.02;

/// The Flat-BTF's shading mode in experiment files (`flat_shading`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum FlatShading {
    /// The Flat-BTF as shaded (default).
    #[default]
    None,
    /// The codec is given `F / G` ([`GeometricTerm`]); the decoder multiplies by G.
    Geometric,
}

impl std::str::FromStr for FlatShading {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        [FlatShading::None, FlatShading::Geometric]
            .into_iter()
            .find(|m| m.name() == s)
            .ok_or_else(|| {
                format!("unknown Flat-BTF shading {s:?} (expected \"none\" or \"geometric\")")
            })
    }
}

impl FlatShading {
    /// The name in experiment files.
    pub fn name(self) -> &'static str {
        match self {
            FlatShading::None => "none",
            FlatShading::Geometric => "geometric",
        }
    }

    /// Whether this is `none` (for `skip_serializing_if`: plans without it keep their
    /// fingerprints).
    pub fn is_none(&self) -> bool {
        *self == FlatShading::None
    }
}

/// `G(x, l)` of every light and Flat-BTF texel: light-major, then row, then column.
#[derive(Debug, Clone, PartialEq)]
pub struct GeometricTerm {
    m: usize,
    lights: usize,
    g: Vec<f32>,
}

impl GeometricTerm {
    /// The term of the texel points and shadow masks of `builder` (its geometry image and
    /// lights).
    pub fn from_builder(builder: &FlatBtfBuilder<'_>) -> Self {
        let m = builder.resolution();
        let (points, lit, lights) = builder.shading_parts();
        let g = lights
            .par_iter()
            .zip(lit.par_iter())
            .flat_map_iter(|(&l, lit)| {
                points.iter().zip(lit).map(move |(p, &lit)| match p {
                    Some(p) if lit => cosine(p.shading_normal.dot(l)),
                    _ => 0.0,
                })
            })
            .collect();
        Self {
            m,
            lights: lights.len(),
            g,
        }
    }

    /// The term of a flat tile (`identity` parallax: normal +z, nothing shadowed).
    pub fn flat(lights: &[Direction], m: usize) -> Self {
        let g = lights
            .iter()
            .flat_map(|l| std::iter::repeat_n(cosine(l.to_vec()[2]), m * m))
            .collect();
        Self {
            m,
            lights: lights.len(),
            g,
        }
    }

    /// The term the decoder computes from the side information alone, at the side
    /// information's M: the decoded tile's geometry image and shadows for a geometric mode
    /// ([`parallax::decode_tile`]), the flat term for `identity`. Errors: `sampled` side
    /// information (it holds no geometry), a corrupt geometry stream.
    pub fn of_side(side: &SideInfo, lights: &[Direction]) -> Result<Self> {
        match side {
            SideInfo::Identity {
                flat_resolution, ..
            } => Ok(Self::flat(lights, *flat_resolution)),
            SideInfo::Geometry { bytes, .. } => {
                let (tile, _) = parallax::decode_tile(bytes)?;
                Ok(Self::from_builder(&FlatBtfBuilder::new(
                    &tile.scene,
                    &tile.gi,
                    lights,
                )?))
            }
            SideInfo::Sampled { .. } => Err(SynthError::Parameter {
                name: "flat_shading",
                value: "geometric".into(),
                expected: "a parallax mode with geometry (height-map, mesh or identity): sampled side information holds none",
            }),
        }
    }

    /// M.
    pub fn resolution(&self) -> usize {
        self.m
    }

    /// Number of lights.
    pub fn lights(&self) -> usize {
        self.lights
    }

    /// `G` of light `l`, texel `k` (`row · M + column`).
    pub fn value(&self, l: usize, k: usize) -> f32 {
        self.g[l * self.m * self.m + k]
    }

    fn check(&self, values: &[Rgb], defined: &[bool]) -> Result<()> {
        let mm = self.m * self.m;
        crate::error::check_len(
            "shaded Flat-BTF view values",
            values.len(),
            self.lights * mm,
        )?;
        crate::error::check_len("shaded Flat-BTF view mask", defined.len(), mm)
    }

    /// Replaces the defined values of one Flat-BTF view (`lights · M · M`, light-major) by
    /// their reflectance `F / G` (the least-squares reflectance of the texel where `G < G_MIN`).
    /// Values of undefined texels are left as they are.
    pub fn normalize_view(&self, values: &mut [Rgb], defined: &[bool]) -> Result<()> {
        self.check(values, defined)?;
        let mm = self.m * self.m;
        // Per texel: Σ F G and Σ G² over the lights, for the fallback.
        let fallback: Vec<Rgb> = (0..mm)
            .into_par_iter()
            .map(|k| {
                let (mut fg, mut gg) = ([0.0f64; 3], 0.0f64);
                for l in 0..self.lights {
                    let g = f64::from(self.g[l * mm + k]);
                    gg += g * g;
                    for (c, s) in fg.iter_mut().enumerate() {
                        *s += f64::from(values[l * mm + k][c]) * g;
                    }
                }
                if gg > 0.0 {
                    fg.map(|s| (s / gg) as f32)
                } else {
                    [0.0; 3]
                }
            })
            .collect();
        values
            .par_chunks_mut(mm)
            .zip(self.g.par_chunks(mm))
            .for_each(|(image, g)| {
                for (k, value) in image.iter_mut().enumerate() {
                    if !defined[k] {
                        continue;
                    }
                    *value = if g[k] >= G_MIN {
                        value.map(|x| x / g[k])
                    } else {
                        fallback[k]
                    };
                }
            });
        Ok(())
    }

    /// Multiplies the defined values of one decoded view (`lights · M · M`) by G: the inverse
    /// of [`GeometricTerm::normalize_view`]. Values of undefined texels are left as they are.
    pub fn shade_view(&self, values: &mut [Rgb], defined: &[bool]) -> Result<()> {
        self.check(values, defined)?;
        let mm = self.m * self.m;
        values
            .par_chunks_mut(mm)
            .zip(self.g.par_chunks(mm))
            .for_each(|(image, g)| {
                for ((value, &g), &d) in image.iter_mut().zip(g).zip(defined) {
                    if d {
                        *value = value.map(|x| x * g);
                    }
                }
            });
        Ok(())
    }
}

/// The cosine weight of the Flat-BTF's Lambert kernel (f32, clamped to [0, 1]).
fn cosine(nl: f64) -> f32 {
    let c = (nl as f32).min(1.0);
    if c > 0.0 { c } else { 0.0 }
}
