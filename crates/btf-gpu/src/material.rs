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

/// A Flat-BTF compressed to a normal map and a diffuse albedo map in parameter space
/// (M × M texels, row-major, row 0 at t ≈ 0, periodic in s and t).
#[derive(Debug, Clone, PartialEq)]
pub struct FlatMaterial {
    /// M, texels per side.
    pub resolution: usize,
    /// Unit normals in the tile frame (x along s, y along t, z up), one per texel.
    pub normals: Vec<[f32; 3]>,
    /// Diffuse albedo (linear RGB) per texel.
    pub diffuse: Vec<[f32; 3]>,
    /// Optional normalized Phong specular lobe, uniform over the tile.
    pub specular: Option<Phong>,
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
        if let Some(p) = self.specular
            && (p.ks.iter().any(|c| !c.is_finite() || *c < 0.0)
                || !(0.0..=10000.0).contains(&p.exponent))
        {
            return Err(param(
                "phong lobe",
                format!("ks {:?}, exponent {}", p.ks, p.exponent),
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
            specular: None,
        }
    }
}
