//! Materials carried by a meso-geometry model: a spatially varying albedo and BRDF parameters.
//!
//! Evaluation of the BRDFs lives in `btf-synth`; this module only holds parameters.

/// Linear RGB triple (sRGB primaries, D65 white).
pub type Rgb = [f32; 3];

/// Spatially varying diffuse albedo, evaluated at a 3D point of the tile.
#[derive(Debug, Clone, PartialEq)]
pub enum Albedo {
    /// The same albedo everywhere.
    Constant(Rgb),
}

impl Albedo {
    /// The linear RGB albedo at a point `p` of the tile (periodic in x and y).
    pub fn at(&self, _p: [f64; 3]) -> Rgb {
        match self {
            Albedo::Constant(c) => *c,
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
