//! The normal + diffuse Flat-BTF material (inputs of the decoder) and small procedural fixtures.

use crate::error::{GpuError, Result, param};

/// Normalized Phong lobe parameters (see [`crate::shading::shade`] for the formula).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Phong {
    /// Specular albedo per channel (linear RGB).
    pub ks: [f32; 3],
    /// Phong exponent e (0..=10000).
    pub exponent: f32,
}

/// The specular part of a [`FlatMaterial`].
///
/// Decision: the GPU always reads the lobe from a specular texture (`Rgba16Float`, k_s in
/// rgb, exponent in a; binding 6 of `shaders/flat_btf.wgsl`), bilinear and periodic like the
/// other maps: M × M texels for [`Specular::PerTexel`], one texel for [`Specular::Uniform`].
/// The CPU reference samples the same f16-rounded texels.
#[derive(Debug, Clone, PartialEq, Default)]
pub enum Specular {
    /// Lambertian only.
    #[default]
    None,
    /// One normalized Phong lobe over the whole tile.
    Uniform(Phong),
    /// One lobe per Flat-BTF texel (M × M, row-major like the other maps): what the
    /// `normal-diffuse` codec stores (per-texel grey k_s, one exponent per stream).
    PerTexel(Vec<Phong>),
}

impl Specular {
    /// Whether there is a lobe at all.
    pub fn is_some(&self) -> bool {
        !matches!(self, Specular::None)
    }

    /// The specular texture: its side (1 or M) and its texels `[ks_r, ks_g, ks_b, e]`.
    pub fn texels(&self, m: usize) -> (usize, Vec<[f32; 4]>) {
        let t = |p: &Phong| [p.ks[0], p.ks[1], p.ks[2], p.exponent];
        match self {
            Specular::None => (1, vec![[0.0; 4]]),
            Specular::Uniform(p) => (1, vec![t(p)]),
            Specular::PerTexel(v) => (m, v.iter().map(t).collect()),
        }
    }
}

/// A Flat-BTF compressed to a normal map and a diffuse albedo map in parameter space
/// (M × M texels, row-major, row 0 at t ≈ 0, periodic in s and t), with an optional
/// specular lobe (uniform or per texel).
#[derive(Debug, Clone, PartialEq)]
pub struct FlatMaterial {
    /// M, texels per side.
    pub resolution: usize,
    /// Unit normals in the tile frame (x along s, y along t, z up), one per texel.
    pub normals: Vec<[f32; 3]>,
    /// Diffuse albedo (linear RGB) per texel.
    pub diffuse: Vec<[f32; 3]>,
    /// The specular lobe: none, uniform over the tile, or one per texel.
    pub specular: Specular,
}

impl FlatMaterial {
    /// Checks sizes, finiteness and ranges.
    pub fn validate(&self) -> Result<()> {
        let m = self.resolution;
        if !(1..=8192).contains(&m) {
            return Err(param("material resolution", m, "1..=8192"));
        }
        for (what, data) in [("normals", &self.normals), ("diffuse", &self.diffuse)] {
            if data.len() != m * m {
                return Err(GpuError::Length {
                    what,
                    found: data.len(),
                    expected: m * m,
                });
            }
            if let Some((index, v)) = data
                .iter()
                .enumerate()
                .find(|(_, v)| v.iter().any(|c| !c.is_finite()))
            {
                return Err(GpuError::NonFinite {
                    what,
                    index,
                    value: format!("{v:?}"),
                });
            }
        }
        let lobes: &[Phong] = match &self.specular {
            Specular::None => &[],
            Specular::Uniform(p) => std::slice::from_ref(p),
            Specular::PerTexel(v) => {
                if v.len() != m * m {
                    return Err(GpuError::Length {
                        what: "specular",
                        found: v.len(),
                        expected: m * m,
                    });
                }
                v
            }
        };
        if let Some((index, p)) = lobes.iter().enumerate().find(|(_, p)| {
            p.ks.iter().any(|c| !c.is_finite() || *c < 0.0)
                || !(0.0..=10000.0).contains(&p.exponent)
        }) {
            return Err(param(
                "phong lobe",
                format!("texel {index}: ks {:?}, exponent {}", p.ks, p.exponent),
                "ks finite >= 0 and exponent in 0..=10000",
            ));
        }
        Ok(())
    }

    /// A procedural fixture: normals of the height field `z = a sin(2π k s) sin(2π k t)`
    /// (unit normals of its gradient) and a `checks × checks` checkerboard of the two albedos.
    pub fn bumpy_checker(
        resolution: usize,
        amplitude: f32,
        bumps: usize,
        checks: usize,
        albedo: [[f32; 3]; 2],
    ) -> Self {
        let m = resolution.max(1);
        let mut normals = Vec::with_capacity(m * m);
        let mut diffuse = Vec::with_capacity(m * m);
        let k = std::f32::consts::TAU * bumps as f32;
        for j in 0..m {
            for i in 0..m {
                let s = (i as f32 + 0.5) / m as f32;
                let t = (j as f32 + 0.5) / m as f32;
                let dzds = amplitude * k * (k * s).cos() * (k * t).sin();
                let dzdt = amplitude * k * (k * s).sin() * (k * t).cos();
                let len = (dzds * dzds + dzdt * dzdt + 1.0).sqrt();
                normals.push([-dzds / len, -dzdt / len, 1.0 / len]);
                let c = ((s * checks as f32) as usize + (t * checks as f32) as usize) % 2;
                diffuse.push(albedo[c]);
            }
        }
        Self {
            resolution: m,
            normals,
            diffuse,
            specular: Specular::None,
        }
    }
}
