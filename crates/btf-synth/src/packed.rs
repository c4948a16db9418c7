//! The packed VDIM texture of the report's Figure 7, for a `grid:PxA` view sampling, and a
//! CPU sampler that filters it bilinearly exactly as GPU hardware does.
//!
//! Layout: the texture is `W x H = N (A + 1) x N P` texels of `[d, δx, δy]`. Reference texel
//! (i, j) owns the block of columns `i (A + 1) .. (i + 1)(A + 1)` and rows `j P .. (j + 1) P`.
//! Inside a block, row p is the polar sample θ_p = p θmax / (P - 1) (row 0 = the pole, repeated
//! for every azimuth as the grid sampling does) and column a the azimuth φ_a = 2π a / A; column A
//! repeats column 0 so bilinear filtering wraps in azimuth.
//!
//! Texture coordinates (normalized, texel k centred at (k + 0.5) / W as on GPUs) for texture
//! position (s, t) in [0, 1)² and view (θ, φ):
//!
//! `u = (floor(s N) + α_u φ / 2π + β_u) / N`, `α_u = A / (A + 1)`, `β_u = 0.5 / (A + 1)`;
//! `v = (floor(t N) + α_v θ / θmax + β_v) / N`, `α_v = (P - 1) / P`, `β_v = 0.5 / P`,
//!
//! with θ clamped to [0, θmax] and φ taken in [0, 2π). The bilinear footprint then spans at most
//! from the first to the last texel centre of the block, so hardware filtering never blends two
//! texels' blocks. Decoding: `Δ = d · normalize(δ)` from the filtered texel (d linear, δ
//! normalized-linear, i.e. directional over the azimuth), added to the unfiltered reference
//! map R(i, j).

use btf_core::Direction;

use crate::error::{Result, SynthError};
use crate::vdim::VdimEncoding;

/// The packed VDIM texture.
#[derive(Debug, Clone, PartialEq)]
pub struct PackedVdim {
    /// N (reference texels per side).
    pub resolution: usize,
    /// P (polar rows, pole included).
    pub rows: usize,
    /// A (azimuths per row).
    pub azimuths: usize,
    /// θmax in radians.
    pub theta_max: f64,
    /// Texture width `N (A + 1)`.
    pub width: usize,
    /// Texture height `N P`.
    pub height: usize,
    /// Row-major texels `[d, δx, δy]`.
    pub texels: Vec<[f32; 3]>,
}

impl PackedVdim {
    /// Packs an encoding whose directions are a `grid:PxA@θmax` sampling in index order
    /// `p * A + a` (θ_p = p θmax / (P - 1), φ_a = 2π a / A).
    pub fn pack(
        enc: &VdimEncoding,
        rows: usize,
        azimuths: usize,
        theta_max_deg: f64,
    ) -> Result<Self> {
        if rows < 2 || azimuths < 1 || !(theta_max_deg > 0.0 && theta_max_deg < 90.0) {
            return Err(SynthError::Parameter {
                name: "packed grid",
                value: format!("{rows}x{azimuths}@{theta_max_deg}"),
                expected: "P >= 2, A >= 1, 0 < θmax < 90",
            });
        }
        if enc.directions.len() != rows * azimuths {
            return Err(SynthError::Length {
                what: "VDIM directions for the packed grid",
                found: enc.directions.len(),
                expected: rows * azimuths,
            });
        }
        let theta_max = theta_max_deg.to_radians();
        for p in 0..rows {
            for a in 0..azimuths {
                let d = enc.directions[p * azimuths + a];
                let th = p as f64 * theta_max / (rows - 1) as f64;
                let ph = std::f64::consts::TAU * a as f64 / azimuths as f64;
                let dphi = (d.phi - ph).rem_euclid(std::f64::consts::TAU);
                if (d.theta - th).abs() > 1e-9 || dphi.min(std::f64::consts::TAU - dphi) > 1e-9 {
                    return Err(SynthError::Parameter {
                        name: "packed grid direction",
                        value: format!(
                            "#{} = ({}, {}) deg",
                            p * azimuths + a,
                            d.theta.to_degrees(),
                            d.phi.to_degrees()
                        ),
                        expected: "the grid:PxA direction theta_p = p thetamax/(P-1), phi_a = 360 a/A",
                    });
                }
            }
        }
        let n = enc.resolution;
        let bw = azimuths + 1;
        let (width, height) = Self::size(n, rows, azimuths);
        let mut texels = vec![[0.0f32; 3]; width * height];
        let nn = n * n;
        for j in 0..n {
            for i in 0..n {
                let texel = j * n + i;
                for p in 0..rows {
                    for c in 0..bw {
                        let a = c % azimuths;
                        let k = (p * azimuths + a) * nn + texel;
                        let y = j * rows + p;
                        let x = i * bw + c;
                        texels[y * width + x] = [enc.distance[k], enc.delta[k][0], enc.delta[k][1]];
                    }
                }
            }
        }
        Ok(Self::new(n, rows, azimuths, theta_max, texels))
    }

    /// The texture size `(N (A + 1), N P)` of N reference texels per side, P rows and A
    /// azimuths: per reference texel a block of P rows and A + 1 columns (the first azimuth
    /// repeated at the end).
    pub const fn size(resolution: usize, rows: usize, azimuths: usize) -> (usize, usize) {
        (resolution * (azimuths + 1), resolution * rows)
    }

    /// The packed texture of `texels` (row-major, [`PackedVdim::size`] of them) with θmax in
    /// radians.
    pub fn new(
        resolution: usize,
        rows: usize,
        azimuths: usize,
        theta_max: f64,
        texels: Vec<[f32; 3]>,
    ) -> Self {
        let (width, height) = Self::size(resolution, rows, azimuths);
        debug_assert_eq!(texels.len(), width * height);
        PackedVdim {
            resolution,
            rows,
            azimuths,
            theta_max,
            width,
            height,
            texels,
        }
    }

    /// (α_u, β_u, α_v, β_v) in block units (see the module docs).
    pub fn alpha_beta(&self) -> [f64; 4] {
        let a = self.azimuths as f64;
        let p = self.rows as f64;
        [a / (a + 1.0), 0.5 / (a + 1.0), (p - 1.0) / p, 0.5 / p]
    }

    /// Normalized texture coordinates (u, v) of texture position (s, t) and view `dir`.
    pub fn texture_coords(&self, s: f64, t: f64, dir: Direction) -> [f64; 2] {
        let n = self.resolution as f64;
        let [au, bu, av, bv] = self.alpha_beta();
        let fphi = dir.phi.rem_euclid(std::f64::consts::TAU) / std::f64::consts::TAU;
        let fphi = if fphi >= 1.0 { 0.0 } else { fphi };
        let fth = (dir.theta / self.theta_max).clamp(0.0, 1.0);
        let bi = (s.rem_euclid(1.0) * n).floor().min(n - 1.0);
        let bj = (t.rem_euclid(1.0) * n).floor().min(n - 1.0);
        [(bi + au * fphi + bu) / n, (bj + av * fth + bv) / n]
    }

    /// The four texels and weights hardware bilinear filtering reads at (u, v)
    /// (clamp-to-edge addressing), as `((x, y), weight)`.
    pub fn footprint(&self, u: f64, v: f64) -> [((usize, usize), f32); 4] {
        let x = (u as f32) * self.width as f32 - 0.5;
        let y = (v as f32) * self.height as f32 - 0.5;
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = (x - x0, y - y0);
        let cx = |k: f32| (k.max(0.0) as usize).min(self.width - 1);
        let cy = |k: f32| (k.max(0.0) as usize).min(self.height - 1);
        [
            ((cx(x0), cy(y0)), (1.0 - fx) * (1.0 - fy)),
            ((cx(x0 + 1.0), cy(y0)), fx * (1.0 - fy)),
            ((cx(x0), cy(y0 + 1.0)), (1.0 - fx) * fy),
            ((cx(x0 + 1.0), cy(y0 + 1.0)), fx * fy),
        ]
    }

    /// Bilinear sample at normalized (u, v), in f32 as a GPU would filter.
    pub fn sample_bilinear(&self, u: f64, v: f64) -> [f32; 3] {
        let mut out = [0.0f32; 3];
        for ((x, y), w) in self.footprint(u, v) {
            if w == 0.0 {
                continue;
            }
            let t = self.texels[y * self.width + x];
            for c in 0..3 {
                out[c] += w * t[c];
            }
        }
        out
    }

    /// The displacement Δ decoded from the packed texture at texture position (s, t) and view
    /// `dir`: `d · normalize(δ)` (δ falls back to `v̄` if the filtered δ vanishes).
    pub fn displacement(&self, s: f64, t: f64, dir: Direction) -> [f64; 2] {
        let [u, v] = self.texture_coords(s, t, dir);
        let [d, dx, dy] = self.sample_bilinear(u, v).map(f64::from);
        let len = (dx * dx + dy * dy).sqrt();
        if len < 1e-12 {
            return [d * dir.phi.cos(), d * dir.phi.sin()];
        }
        [d * dx / len, d * dy / len]
    }
}
