//! Height and normal maps: [`HeightMap`], [`NormalMap`], the photometric-stereo normals of
//! the top view and their Frankot–Chellappa integration.

use btf_core::{Direction, Rgb};
use btf_meso::Mesh;
use glam::DVec3;
use rayon::prelude::*;

use super::fft::{C64, fft2, signed_frequency};
use crate::error::{Result, SynthError, check_direction, check_param, check_positive};
use crate::parallel::ParallelCaster;
use crate::scene::Scene;
use crate::vdim::VdimParams;

/// Heights of a periodic height-field tile at the N × N texel centres
/// ((col + 0.5) / N, (row + 0.5) / N), row-major, in tile units.
#[derive(Debug, Clone, PartialEq)]
pub struct HeightMap {
    /// N.
    pub resolution: usize,
    /// N² heights, row-major (row from y, column from x).
    pub heights: Vec<f64>,
}

impl HeightMap {
    /// A height map; errors on a length other than N², N = 0 or a non-finite height.
    pub fn new(resolution: usize, heights: Vec<f64>) -> Result<Self> {
        if resolution == 0 {
            return Err(SynthError::Parameter {
                name: "height map resolution",
                value: "0".into(),
                expected: ">= 1",
            });
        }
        if heights.len() != resolution * resolution {
            return Err(SynthError::Length {
                what: "height map",
                found: heights.len(),
                expected: resolution * resolution,
            });
        }
        if let Some(h) = heights.iter().find(|h| !h.is_finite()) {
            return Err(SynthError::Parameter {
                name: "height",
                value: h.to_string(),
                expected: "finite numbers",
            });
        }
        Ok(Self {
            resolution,
            heights,
        })
    }

    /// The heights of a height-field tile at the texel centres: the first hit of a vertical
    /// ray (the top view's reference ray), so the highest surface over each centre.
    pub fn of_scene(scene: &Scene, resolution: usize) -> Result<Self> {
        VdimParams::new(resolution, 1).validate()?;
        let caster = ParallelCaster::new(scene.tracer(), DVec3::Z);
        let n = resolution;
        let heights = (0..n * n)
            .into_par_iter()
            .map(|k| {
                let x = ((k % n) as f64 + 0.5) / n as f64;
                let y = ((k / n) as f64 + 0.5) / n as f64;
                caster
                    .first_hit(scene.tracer(), x, y)
                    .map_or(0.0, |h| h.local_position[2])
            })
            .collect();
        Self::new(resolution, heights)
    }

    /// The lowest height.
    pub fn min(&self) -> f64 {
        self.heights.iter().copied().fold(f64::INFINITY, f64::min)
    }

    /// The highest height.
    pub fn max(&self) -> f64 {
        self.heights
            .iter()
            .copied()
            .fold(f64::NEG_INFINITY, f64::max)
    }

    /// The map with `c` added to every height.
    pub fn shifted(&self, c: f64) -> Self {
        Self {
            resolution: self.resolution,
            heights: self.heights.iter().map(|h| h + c).collect(),
        }
    }

    /// The height at (x, y) in tile units: periodic Catmull–Rom bicubic interpolation of the
    /// texel-centre samples.
    pub fn sample(&self, x: f64, y: f64) -> f64 {
        let n = self.resolution;
        let (u, v) = (x * n as f64 - 0.5, y * n as f64 - 0.5);
        let (u0, v0) = (u.floor(), v.floor());
        let (fu, fv) = (u - u0, v - v0);
        let w = |t: f64| {
            let (t2, t3) = (t * t, t * t * t);
            [
                0.5 * (-t3 + 2.0 * t2 - t),
                0.5 * (3.0 * t3 - 5.0 * t2 + 2.0),
                0.5 * (-3.0 * t3 + 4.0 * t2 + t),
                0.5 * (t3 - t2),
            ]
        };
        let (wu, wv) = (w(fu), w(fv));
        let wrap = |a: f64, d: i64| (a as i64 + d).rem_euclid(n as i64) as usize;
        let mut acc = 0.0;
        for (b, wb) in wv.iter().enumerate() {
            let row = wrap(v0, b as i64 - 1);
            for (a, wa) in wu.iter().enumerate() {
                acc += wa * wb * self.heights[row * n + wrap(u0, a as i64 - 1)];
            }
        }
        acc
    }

    /// The grid height-field tile of these heights with `cells` × `cells` cells
    /// (`btf_meso::grid` layout, vertex (i, j) at (i / cells, j / cells), the layout the
    /// `height-map` mode codes): z by [`HeightMap::sample`], clamped at 0 (the reference
    /// plane; bicubic overshoot below the lowest sample), normals by periodic central
    /// differences of the vertex heights (what the `height-map` stream predicts, so they
    /// cost almost no side bytes). Errors when the grid is no valid tile.
    pub fn to_mesh(&self, cells: usize) -> Result<Mesh> {
        if !(1..=4096).contains(&cells) {
            return Err(SynthError::Parameter {
                name: "mesh cells",
                value: cells.to_string(),
                expected: "1..=4096",
            });
        }
        let n = cells;
        let z: Vec<f64> = (0..n * n)
            .into_par_iter()
            .map(|k| {
                self.sample((k % n) as f64 / n as f64, (k / n) as f64 / n as f64)
                    .max(0.0)
            })
            .collect();
        let h = |i: usize, j: usize| z[(j % n) * n + i % n];
        let mut positions = Vec::with_capacity(n * n);
        let mut normals = Vec::with_capacity(n * n);
        for k in 0..n * n {
            let (i, j) = (k % n, k / n);
            positions.push([i as f64 / n as f64, j as f64 / n as f64, z[k]]);
            let dx = (h(i + 1, j) - h(i + n - 1, j)) * n as f64 / 2.0;
            let dy = (h(i, j + 1) - h(i, j + n - 1)) * n as f64 / 2.0;
            let l = (dx * dx + dy * dy + 1.0).sqrt();
            normals.push([-dx / l, -dy / l, 1.0 / l]);
        }
        let mesh = btf_meso::grid::periodic_grid(n, &positions, &normals);
        btf_meso::validate::validate(&mesh).map_err(|e| SynthError::Parameter {
            name: "height map",
            value: e.to_string(),
            expected: "heights whose grid tile is a valid tile",
        })?;
        Ok(mesh)
    }

    /// Root mean square of `self − other − (mean difference)` (the error of a height map
    /// defined up to a constant) and the mean difference itself. Errors on other sizes.
    pub fn rms_difference(&self, other: &HeightMap) -> Result<(f64, f64)> {
        if other.resolution != self.resolution {
            return Err(SynthError::Length {
                what: "height map resolution",
                found: other.resolution,
                expected: self.resolution,
            });
        }
        let d: Vec<f64> = self
            .heights
            .iter()
            .zip(&other.heights)
            .map(|(a, b)| a - b)
            .collect();
        let mean = d.iter().sum::<f64>() / d.len() as f64;
        let rms = (d.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / d.len() as f64).sqrt();
        Ok((rms, mean))
    }
}

/// Per-texel normals of the top view (texel centres, row-major).
#[derive(Debug, Clone, PartialEq)]
pub struct NormalMap {
    /// N.
    pub resolution: usize,
    /// Unit normals, `n_z > 0`.
    pub normals: Vec<[f64; 3]>,
    /// Grey albedo `|ρ n|` of the fit (0 where no fit was possible).
    pub albedo: Vec<f64>,
    /// Lights the final fit used per texel (0: no fit, the normal is +z).
    pub used_lights: Vec<u32>,
}

/// Parameters of the photometric-stereo fit and the integration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PhotometricParams {
    /// Samples below this fraction of the texel's brightest sample are shadowed (default 0.1).
    pub shadow_threshold: f64,
    /// After a fit, samples below this fraction of the fit's prediction are shadowed
    /// (default 0.8).
    pub shadow_ratio: f64,
    /// Re-fits after the first one (default 3).
    pub iterations: usize,
    /// Largest slope |∇h| given to the integration (default 8, about 83°).
    pub max_slope: f64,
}

impl Default for PhotometricParams {
    fn default() -> Self {
        Self {
            shadow_threshold: 0.1,
            shadow_ratio: 0.8,
            iterations: 3,
            max_slope: 8.0,
        }
    }
}

impl PhotometricParams {
    /// Checks the ranges.
    pub fn validate(&self) -> Result<()> {
        check_param(
            (0.0..1.0).contains(&self.shadow_threshold),
            "shadow threshold",
            self.shadow_threshold,
            "0 <= threshold < 1",
        )?;
        check_param(
            (0.0..=1.0).contains(&self.shadow_ratio),
            "shadow ratio",
            self.shadow_ratio,
            "0 <= ratio <= 1",
        )?;
        check_param(
            self.iterations <= 100,
            "photometric iterations",
            self.iterations,
            "0..=100",
        )?;
        check_positive("max slope", self.max_slope)
    }
}

fn check_lights(lights: &[Direction]) -> Result<Vec<[f64; 3]>> {
    if lights.len() < 3 {
        return Err(SynthError::Parameter {
            name: "light count",
            value: lights.len().to_string(),
            expected: ">= 3 lights, not all in one plane (photometric stereo)",
        });
    }
    for &l in lights {
        check_direction("light", l)?;
    }
    let ls: Vec<[f64; 3]> = lights.iter().map(|l| l.to_vec()).collect();
    let all: Vec<usize> = (0..ls.len()).collect();
    if solve_normal_equations(&ls, &all, &vec![1.0; ls.len()]).is_none() {
        return Err(SynthError::Parameter {
            name: "lights",
            value: format!("{} lights in one plane", lights.len()),
            expected: ">= 3 lights, not all in one plane (photometric stereo)",
        });
    }
    Ok(ls)
}

/// The least-squares `b` of `g_k ≈ b · l_k` over `used`; `None` when (nearly) singular.
fn solve_normal_equations(ls: &[[f64; 3]], used: &[usize], g: &[f64]) -> Option<[f64; 3]> {
    let mut a = [[0.0f64; 3]; 3];
    let mut r = [0.0f64; 3];
    for &k in used {
        let l = ls[k];
        for i in 0..3 {
            r[i] += g[k] * l[i];
            for j in 0..3 {
                a[i][j] += l[i] * l[j];
            }
        }
    }
    let det = a[0][0] * (a[1][1] * a[2][2] - a[1][2] * a[2][1])
        - a[0][1] * (a[1][0] * a[2][2] - a[1][2] * a[2][0])
        + a[0][2] * (a[1][0] * a[2][1] - a[1][1] * a[2][0]);
    let trace = a[0][0] + a[1][1] + a[2][2];
    if det.is_nan() || det.abs() <= 1e-9 * trace.powi(3).max(1e-300) {
        return None;
    }
    let mut b = [0.0; 3];
    for c in 0..3 {
        let mut m = a;
        for i in 0..3 {
            m[i][c] = r[i];
        }
        b[c] = (m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
            - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]))
            / det;
    }
    Some(b)
}

/// Photometric-stereo normals of the top view: `top` holds `lights · N · N` values
/// (light-major, then row, then column) of the view θ = 0 under `lights`. See the module
/// documentation for the shadow handling. Errors: fewer than 3 lights or lights in one plane,
/// a wrong length, a non-finite value, parameters out of range.
pub fn photometric_normals(
    top: &[Rgb],
    resolution: usize,
    lights: &[Direction],
    params: &PhotometricParams,
) -> Result<NormalMap> {
    params.validate()?;
    VdimParams::new(resolution, 1).validate()?;
    let ls = check_lights(lights)?;
    let (n, nl) = (resolution, lights.len());
    let nn = n * n;
    if top.len() != nl * nn {
        return Err(SynthError::Length {
            what: "top view values (lights x N x N)",
            found: top.len(),
            expected: nl * nn,
        });
    }
    if let Some(v) = top.iter().find(|v| v.iter().any(|c| !c.is_finite())) {
        return Err(SynthError::Parameter {
            name: "BTF value",
            value: format!("{v:?}"),
            expected: "finite values",
        });
    }
    let fits: Vec<([f64; 3], f64, u32)> = (0..nn)
        .into_par_iter()
        .map(|k| {
            let g: Vec<f64> = (0..nl)
                .map(|l| {
                    let v = top[l * nn + k];
                    (f64::from(v[0]) + f64::from(v[1]) + f64::from(v[2])) / 3.0
                })
                .collect();
            fit_texel(&ls, &g, params)
        })
        .collect();
    Ok(NormalMap {
        resolution,
        normals: fits.iter().map(|f| f.0).collect(),
        albedo: fits.iter().map(|f| f.1).collect(),
        used_lights: fits.iter().map(|f| f.2).collect(),
    })
}

fn fit_texel(ls: &[[f64; 3]], g: &[f64], params: &PhotometricParams) -> ([f64; 3], f64, u32) {
    const FLAT: ([f64; 3], f64, u32) = ([0.0, 0.0, 1.0], 0.0, 0);
    let gmax = g.iter().copied().fold(0.0f64, f64::max);
    if gmax <= 0.0 {
        return FLAT;
    }
    let floor = params.shadow_threshold * gmax;
    let mut used: Vec<usize> = (0..g.len()).filter(|&k| g[k] > floor).collect();
    let Some(mut b) = solve_normal_equations(ls, &used, g) else {
        return FLAT;
    };
    for _ in 0..params.iterations {
        let next: Vec<usize> = (0..g.len())
            .filter(|&k| {
                let p = b[0] * ls[k][0] + b[1] * ls[k][1] + b[2] * ls[k][2];
                p > 0.0 && g[k] > floor && g[k] >= params.shadow_ratio * p
            })
            .collect();
        if next == used {
            break;
        }
        match solve_normal_equations(ls, &next, g) {
            Some(nb) => {
                b = nb;
                used = next;
            }
            None => break,
        }
    }
    let len = (b[0] * b[0] + b[1] * b[1] + b[2] * b[2]).sqrt();
    if len.is_nan() || len <= 0.0 || b[2] <= 0.0 {
        return FLAT;
    }
    ([b[0] / len, b[1] / len, b[2] / len], len, used.len() as u32)
}

/// The 2D spectra of the normals' gradient `(−n_x/n_z, −n_y/n_z)` (slopes clamped to
/// `max_slope`, non-finite ones 0), x then y.
pub(super) fn gradient_spectrum(normals: &NormalMap, max_slope: f64) -> (Vec<C64>, Vec<C64>) {
    let n = normals.resolution;
    let mut p = vec![C64::default(); n * n];
    let mut q = vec![C64::default(); n * n];
    for (k, nv) in normals.normals.iter().enumerate() {
        let z = nv[2].max(1e-9);
        let (mut gx, mut gy) = (-nv[0] / z, -nv[1] / z);
        let s = (gx * gx + gy * gy).sqrt();
        if !s.is_finite() {
            (gx, gy) = (0.0, 0.0);
        } else if s > max_slope {
            (gx, gy) = (gx * max_slope / s, gy * max_slope / s);
        }
        p[k] = C64::new(gx, 0.0);
        q[k] = C64::new(gy, 0.0);
    }
    fft2(&mut p, n, false);
    fft2(&mut q, n, false);
    (p, q)
}

/// Frankot–Chellappa: the periodic height field (texel centres, tile units) whose gradient
/// best fits (least squares) the normals' `(−n_x/n_z, −n_y/n_z)`, slopes clamped to
/// `max_slope`; the constant puts the lowest height at 0.
pub fn integrate_normals(normals: &NormalMap, max_slope: f64) -> Result<HeightMap> {
    let n = normals.resolution;
    if normals.normals.len() != n * n || n == 0 {
        return Err(SynthError::Length {
            what: "normal map",
            found: normals.normals.len(),
            expected: n * n,
        });
    }
    check_positive("max slope", max_slope)?;
    let (p, q) = gradient_spectrum(normals, max_slope);
    let freq = |k: usize| signed_frequency(k, n);
    let two_pi = 2.0 * std::f64::consts::PI;
    let mut h = vec![C64::default(); n * n];
    for r in 0..n {
        let wy = two_pi * freq(r);
        for c in 0..n {
            let wx = two_pi * freq(c);
            let d = wx * wx + wy * wy;
            if d == 0.0 {
                continue;
            }
            let (pk, qk) = (p[r * n + c], q[r * n + c]);
            // (−i wx P − i wy Q) / d
            h[r * n + c] = C64::new(
                (wx * pk.im + wy * qk.im) / d,
                -(wx * pk.re + wy * qk.re) / d,
            );
        }
    }
    fft2(&mut h, n, true);
    let heights: Vec<f64> = h.iter().map(|v| v.re).collect();
    let lo = heights.iter().copied().fold(f64::INFINITY, f64::min);
    HeightMap::new(n, heights.iter().map(|x| x - lo).collect())
}
