//! Materials carried by a meso-geometry model: a spatially varying albedo and BRDF parameters.
//!
//! Evaluation of the BRDFs lives in `btf-synth`; this module only holds parameters.

pub use crate::models::isba::WoodAlbedo;
pub use crate::models::pulli::KnitAlbedo;
use crate::noise::fbm3;

/// Linear RGB triple (sRGB primaries, D65 white); defined in btf-core.
pub use btf_core::Rgb;

/// Spatially varying diffuse albedo, evaluated at a 3D point of the tile.
///
/// Every variant is periodic in x and y with period 1 and deterministic (a pure function of
/// the point and the stored parameters).
#[derive(Debug, Clone, PartialEq)]
pub enum Albedo {
    /// The same albedo everywhere.
    Constant(Rgb),
    /// A colour modulated by smooth 3D value noise (quasi-uniform materials).
    Noise(NoiseAlbedo),
    /// Wood of the Isba logs: per-log tint and grain (see [`WoodAlbedo`]).
    Wood(WoodAlbedo),
    /// Yarn of the Pulli knit: per-stitch colour (see [`KnitAlbedo`]).
    Knit(KnitAlbedo),
}

impl Albedo {
    /// The linear RGB albedo at a point `p` of the tile (periodic in x and y).
    pub fn at(&self, p: [f64; 3]) -> Rgb {
        match self {
            Albedo::Constant(c) => *c,
            Albedo::Noise(n) => n.at(p),
            Albedo::Wood(w) => w.at(p),
            Albedo::Knit(k) => k.at(p),
        }
    }
}

/// `base * (1 + amplitude * (2 noise(p) - 1))` with two octaves of value noise whose lattice
/// has `cells` cells per tile side.
#[derive(Debug, Clone, PartialEq)]
pub struct NoiseAlbedo {
    /// Mean colour (linear RGB).
    pub base: Rgb,
    /// Relative modulation amplitude (0.05 = +-5 %).
    pub amplitude: f32,
    /// Noise lattice cells per tile side.
    pub cells: u32,
    /// Noise seed.
    pub seed: u64,
}

impl NoiseAlbedo {
    /// The albedo at `p`.
    pub fn at(&self, p: [f64; 3]) -> Rgb {
        self.scaled(fbm3(p, self.cells, NOISE_OCTAVES, self.seed))
    }

    /// The albedo for the noise value `noise` in [0, 1].
    fn scaled(&self, noise: f64) -> Rgb {
        let f = 1.0 + self.amplitude * (2.0 * noise - 1.0) as f32;
        [self.base[0] * f, self.base[1] * f, self.base[2] * f]
    }
}

/// An [`Albedo`] prepared for many evaluations at points with z in a known range: the
/// lattice values of noise albedos are tabulated once ([`Albedo::Noise`]: two octaves of
/// value noise, otherwise 64 hashes per point), the other variants are evaluated as they
/// are. [`AlbedoSampler::at`] equals [`Albedo::at`] bit for bit, inside the range or not.
#[derive(Debug, Clone, PartialEq)]
pub struct AlbedoSampler {
    albedo: Albedo,
    noise: Option<Vec<crate::noise::NoiseTable>>,
}

/// Octaves of [`NoiseAlbedo`].
const NOISE_OCTAVES: u32 = 2;

impl AlbedoSampler {
    /// The sampler of `albedo` for points with `z` in `[zmin, zmax]`.
    pub fn new(albedo: &Albedo, zmin: f64, zmax: f64) -> Self {
        let noise = match albedo {
            Albedo::Noise(n) => {
                crate::noise::fbm3_tables(n.cells, NOISE_OCTAVES, n.seed, zmin, zmax)
            }
            _ => None,
        };
        Self {
            albedo: albedo.clone(),
            noise,
        }
    }

    /// [`Albedo::at`].
    pub fn at(&self, p: [f64; 3]) -> Rgb {
        match (&self.albedo, &self.noise) {
            (Albedo::Noise(n), Some(tables)) => n.scaled(crate::noise::fbm3_table(p, tables)),
            (a, _) => a.at(p),
        }
    }
}

/// One Lafortune lobe: `rho * (cxy (ux vx + uy vy) + cz uz vz)^n` in the local frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LafortuneLobe {
    /// Lobe colour (linear RGB).
    pub rho: Rgb,
    /// Coefficient of the tangential product (negative for a forward-scattering lobe).
    pub cxy: f32,
    /// Coefficient of the normal product.
    pub cz: f32,
    /// Exponent.
    pub n: f32,
}

/// The BRDF model of a material; its diffuse part is always `Albedo / pi`.
#[derive(Debug, Clone, PartialEq)]
pub enum Brdf {
    /// Lambertian: `f_r = albedo / pi`.
    Lambert,
    /// Normalized Phong: `f_r = albedo / pi + ks (n + 2) / (2 pi) max(0, r.v)^n`.
    Phong {
        /// Specular colour (linear RGB).
        ks: Rgb,
        /// Phong exponent.
        exponent: f32,
    },
    /// Diffuse plus Lafortune lobes.
    Lafortune {
        /// The lobes.
        lobes: Vec<LafortuneLobe>,
    },
}

/// A material: albedo field plus BRDF parameters.
#[derive(Debug, Clone, PartialEq)]
pub struct Material {
    /// The diffuse albedo field.
    pub albedo: Albedo,
    /// The BRDF.
    pub brdf: Brdf,
}
