//! The constant of integrated heights: [`OffsetMode`], [`estimate_offset`] from the oblique
//! views' parallax, and the refinement [`refine_with_parallax`].

use btf_core::{Direction, Rgb};
use rayon::prelude::*;

use super::fft::{C64, fft2, signed_frequency};
use super::maps::{HeightMap, NormalMap, gradient_spectrum};
use super::{TOP_VIEW_THETA, taps};
use crate::error::{
    Result, SynthError, check_direction, check_len, check_light_images, check_positive,
};

/// Parameters of [`estimate_offset`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OffsetParams {
    /// Largest offset searched, tile units (default 0.5).
    pub max_offset: f64,
    /// Whether the images wrap around (a periodic tile, default); else projections that
    /// leave the image are skipped.
    pub periodic: bool,
    /// How many of the lights (those nearest the zenith, fewest shadows) the comparison uses
    /// (default 1).
    pub lights: usize,
}

impl Default for OffsetParams {
    fn default() -> Self {
        Self {
            max_offset: 0.5,
            periodic: true,
            lights: 1,
        }
    }
}

/// How the constant of integrated heights is fixed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum OffsetMode {
    /// The lowest point on the reference plane z = 0.
    LowestOnBase,
    /// The lowest point at this height above z = 0.
    Lowest(f64),
    /// The lowest point at the height [`estimate_offset`] measures from the oblique views.
    FromParallax(OffsetParams),
}

impl Default for OffsetMode {
    fn default() -> Self {
        OffsetMode::FromParallax(OffsetParams::default())
    }
}

fn grey(values: &[Rgb]) -> Vec<f32> {
    values.iter().map(|v| (v[0] + v[1] + v[2]) / 3.0).collect()
}

/// What the top view's values are called in errors.
const TOP_VALUES: &str = "top view values (lights x N x N)";

/// An oblique view `d` with its values `vals` (checked: as many as the top view's): the
/// tangent of θ, the displacement `(v_x / v_z, v_y / v_z)` per unit height and the grey
/// values.
fn oblique_view(top: &[Rgb], d: Direction, vals: &[Rgb]) -> Result<(f64, [f64; 2], Vec<f32>)> {
    check_direction("view", d)?;
    check_len(
        "oblique view values (lights x N x N, as the top view)",
        vals.len(),
        top.len(),
    )?;
    let v = d.to_vec();
    Ok((d.theta.tan(), [v[0] / v[2], v[1] / v[2]], grey(vals)))
}

/// Measures the height `c >= 0` of the lowest point of `relative` (heights defined up to a
/// constant, texel centres of the top view) above z = 0 from oblique views.
///
/// `top` holds `L · N · N` values of the top view and each of `views` the `L · N · N` values
/// of an oblique view (θ > 0) under the same L lights. For a candidate c the top view's
/// surface point of texel p, at height `h(p) + c − min h`, is projected along each view onto
/// z = 0 and looked up (bilinear, grey); the loss is the mean absolute difference to the top
/// view's value at p (a Lambertian point looks the same from every view; hidden points add a
/// roughly constant loss). The search: the views of the smallest θ (up to 30°) on a grid of
/// half a texel of their largest displacement over [0, max_offset], then every view on a
/// quarter-texel grid around the best, then a parabola through the best three.
pub fn estimate_offset(
    relative: &HeightMap,
    top: &[Rgb],
    views: &[(Direction, &[Rgb])],
    params: &OffsetParams,
) -> Result<f64> {
    let n = relative.resolution;
    let nn = n * n;
    let nl = check_light_images(TOP_VALUES, top, nn)?;
    check_positive("max offset", params.max_offset)?;
    let oblique: Vec<(f64, [f64; 2], Vec<f32>)> = views
        .iter()
        .filter(|(d, _)| d.theta >= TOP_VIEW_THETA)
        .map(|&(d, vals)| oblique_view(top, d, vals))
        .collect::<Result<_>>()?;
    if oblique.is_empty() {
        return Err(SynthError::Parameter {
            name: "views",
            value: "no oblique view".into(),
            expected: "at least one view with theta > 0 (the offset is measured from parallax)",
        });
    }
    let top_grey = grey(top);
    let lo = relative.min();
    let base: Vec<f64> = relative.heights.iter().map(|h| h - lo).collect();
    let loss = |c: f64, set: &[usize], stride: usize| -> f64 {
        let (sum, count) = set
            .par_iter()
            .map(|&vi| {
                let (_, d, img) = &oblique[vi];
                let mut s = 0.0f64;
                let mut cnt = 0usize;
                for r in (0..n).step_by(stride) {
                    for col in (0..n).step_by(stride) {
                        let k = r * n + col;
                        let h = base[k] + c;
                        let x = (col as f64 + 0.5) / n as f64 - h * d[0];
                        let y = (r as f64 + 0.5) / n as f64 - h * d[1];
                        let Some(t) = taps(n, x, y, params.periodic) else {
                            continue;
                        };
                        for l in 0..nl {
                            let o = l * nn;
                            let val: f64 = t.iter().map(|&(i, w)| w * f64::from(img[o + i])).sum();
                            s += (val - f64::from(top_grey[o + k])).abs();
                            cnt += 1;
                        }
                    }
                }
                (s, cnt)
            })
            .reduce(|| (0.0, 0), |a, b| (a.0 + b.0, a.1 + b.1));
        if count == 0 {
            f64::INFINITY
        } else {
            sum / count as f64
        }
    };
    let min_tan = oblique.iter().map(|o| o.0).fold(f64::INFINITY, f64::min);
    let limit = min_tan.max(30f64.to_radians().tan()) * (1.0 + 1e-9);
    let coarse: Vec<usize> = (0..oblique.len())
        .filter(|&i| oblique[i].0 <= limit)
        .collect();
    let all: Vec<usize> = (0..oblique.len()).collect();
    let max_tan = |set: &[usize]| set.iter().map(|&i| oblique[i].0).fold(0.0, f64::max);
    // Stage 1: coarse views, half-texel steps, every second texel.
    let step1 = 0.5 / (max_tan(&coarse) * n as f64);
    let count1 = ((params.max_offset / step1).ceil() as usize).clamp(1, 100_000);
    let stride = if n >= 64 { 2 } else { 1 };
    let best1 = (0..=count1)
        .map(|i| (i as f64 * step1).min(params.max_offset))
        .map(|c| (c, loss(c, &coarse, stride)))
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map_or(0.0, |b| b.0);
    // Stage 2: every view, quarter-texel steps around the best.
    let step2 = 0.25 / (max_tan(&all) * n as f64);
    let (lo2, hi2) = (
        (best1 - 2.0 * step1).max(0.0),
        (best1 + 2.0 * step1).min(params.max_offset),
    );
    let count2 = (((hi2 - lo2) / step2).ceil() as usize).clamp(1, 100_000);
    let grid: Vec<(f64, f64)> = (0..=count2)
        .map(|i| (lo2 + i as f64 * step2).min(hi2))
        .map(|c| (c, loss(c, &all, 1)))
        .collect();
    let Some((k, &(c, f))) = grid
        .iter()
        .enumerate()
        .min_by(|a, b| a.1.1.total_cmp(&b.1.1))
    else {
        return Ok(best1);
    };
    if k == 0 || k + 1 == grid.len() {
        return Ok(c);
    }
    let (fa, fb) = (grid[k - 1].1, grid[k + 1].1);
    let denom = fa - 2.0 * f + fb;
    let shift = if denom > 0.0 {
        (0.5 * (fa - fb) / denom).clamp(-0.5, 0.5)
    } else {
        0.0
    };
    Ok((c + shift * step2).clamp(0.0, params.max_offset))
}

/// Parameters of [`refine_with_parallax`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RefineParams {
    /// Crossover frequency, cycles per tile: below it the heights follow the views' parallax,
    /// above it the normals (default 64; at most N / 4, half the Nyquist frequency).
    pub crossover: f64,
    /// Gauss–Newton steps per stage (default 4); the stages add views up to θ = 30°, 45°,
    /// then all.
    pub iterations: usize,
    /// Residuals above this multiple of the median absolute residual are occluded samples
    /// and left out (default 2.5).
    pub outlier: f64,
    /// Whether the images wrap around (default true).
    pub periodic: bool,
}

impl Default for RefineParams {
    fn default() -> Self {
        Self {
            crossover: 64.0,
            iterations: 4,
            outlier: 2.5,
            periodic: true,
        }
    }
}

/// Refines absolute `heights` with the oblique views' parallax: per texel a Gauss–Newton
/// step of the match between the top view (`top`, `L · N · N`) and every view of `views`
/// (`L · N · N` each, same lights) at the texel's projection (robust: large residuals, hidden
/// points, are left out), then the height field closest to those per-texel heights below
/// `crossover` and to the normals' gradients above it (one Fourier-domain least-squares
/// solve: `H = (conj(D) G + α S) / (|D|² + α)`, `α = (2π crossover)²`). Heights stay
/// `>= 0`. Measured on Pulli and Sponge at N = 256 (`examples/vdim_from_btf.rs`): RMS height
/// error 0.0039 → 0.0021 and 0.0030 → 0.0016 tile units (crossover 64; 32 gave 0.0025 and
/// 0.0018).
pub fn refine_with_parallax(
    heights: &HeightMap,
    normals: &NormalMap,
    top: &[Rgb],
    views: &[(Direction, &[Rgb])],
    params: &RefineParams,
    max_slope: f64,
) -> Result<HeightMap> {
    let n = heights.resolution;
    let nn = n * n;
    if normals.resolution != n || normals.normals.len() != nn {
        return Err(SynthError::Length {
            what: "normal map resolution",
            found: normals.resolution,
            expected: n,
        });
    }
    let nl = check_light_images(TOP_VALUES, top, nn)?;
    check_positive("crossover", params.crossover)?;
    let mut oblique: Vec<(f64, [f64; 2], Vec<f32>)> = Vec::new();
    for &(d, vals) in views {
        if d.theta < TOP_VIEW_THETA {
            continue;
        }
        oblique.push(oblique_view(top, d, vals)?);
    }
    let top_grey = grey(top);
    // The normals' gradient spectrum, once.
    let (gp, gq) = gradient_spectrum(normals, max_slope);
    let freq = |k: usize| signed_frequency(k, n);
    let two_pi = 2.0 * std::f64::consts::PI;
    let alpha = (two_pi * params.crossover.min(n as f64 / 4.0)).powi(2);
    let mut h = heights.heights.clone();
    let nf = n as f64;
    for limit_deg in [30.0f64, 45.0, 90.0] {
        let limit = limit_deg.to_radians().tan() * (1.0 + 1e-9);
        let active: Vec<usize> = (0..oblique.len())
            .filter(|&i| limit_deg >= 90.0 || oblique[i].0 <= limit)
            .collect();
        if active.is_empty() {
            continue;
        }
        let max_tan = active.iter().map(|&i| oblique[i].0).fold(0.0, f64::max);
        let max_step = 0.5 / (max_tan * nf);
        for _ in 0..params.iterations {
            // Residuals and Jacobians of every (texel, view, light).
            let per_texel: Vec<Vec<(f64, f64)>> = (0..nn)
                .into_par_iter()
                .map(|k| {
                    let (col, row) = (k % n, k / n);
                    let mut out = Vec::with_capacity(active.len() * nl);
                    for &vi in &active {
                        let (_, d, img) = &oblique[vi];
                        let x = (col as f64 + 0.5) / nf - h[k] * d[0];
                        let y = (row as f64 + 0.5) / nf - h[k] * d[1];
                        let (u, v) = (x * nf - 0.5, y * nf - 0.5);
                        let (u0, v0) = (u.floor(), v.floor());
                        let (fu, fv) = (u - u0, v - v0);
                        let (i0, j0) = (u0 as i64, v0 as i64);
                        let ni = n as i64;
                        if !params.periodic && (i0 < 0 || j0 < 0 || i0 + 1 >= ni || j0 + 1 >= ni) {
                            continue;
                        }
                        let at =
                            |i: i64, j: i64| (j.rem_euclid(ni) * ni + i.rem_euclid(ni)) as usize;
                        let (a00, a10, a01, a11) = (
                            at(i0, j0),
                            at(i0 + 1, j0),
                            at(i0, j0 + 1),
                            at(i0 + 1, j0 + 1),
                        );
                        for l in 0..nl {
                            let o = l * nn;
                            let g = |i: usize| f64::from(img[o + i]);
                            let val = g(a00) * (1.0 - fu) * (1.0 - fv)
                                + g(a10) * fu * (1.0 - fv)
                                + g(a01) * (1.0 - fu) * fv
                                + g(a11) * fu * fv;
                            let du = (g(a10) - g(a00)) * (1.0 - fv) + (g(a11) - g(a01)) * fv;
                            let dv = (g(a01) - g(a00)) * (1.0 - fu) + (g(a11) - g(a10)) * fu;
                            let jac = -(du * d[0] + dv * d[1]) * nf;
                            out.push((val - f64::from(top_grey[o + k]), jac));
                        }
                    }
                    out
                })
                .collect();
            let mut abs: Vec<f64> = per_texel.iter().flatten().map(|r| r.0.abs()).collect();
            if abs.is_empty() {
                break;
            }
            let mid = abs.len() / 2;
            let (_, median, _) = abs.select_nth_unstable_by(mid, f64::total_cmp);
            let tau = (params.outlier * *median).max(1e-12);
            // Per-texel Gauss–Newton heights.
            let target: Vec<f64> = per_texel
                .par_iter()
                .zip(h.par_iter())
                .map(|(rs, &hk)| {
                    let (mut a, mut b) = (0.0, 0.0);
                    for &(r, j) in rs {
                        if r.abs() <= tau {
                            a += j * j;
                            b += j * r;
                        }
                    }
                    if a > 0.0 {
                        hk - (b / a).clamp(-max_step, max_step)
                    } else {
                        hk
                    }
                })
                .collect();
            // Fuse with the normals.
            let mut s: Vec<C64> = target.iter().map(|&t| C64::new(t, 0.0)).collect();
            fft2(&mut s, n, false);
            for r in 0..n {
                let wy = two_pi * freq(r);
                for c in 0..n {
                    let wx = two_pi * freq(c);
                    let k = r * n + c;
                    let (pk, qk, sk) = (gp[k], gq[k], s[k]);
                    // conj(i w) = −i w: (−i wx P − i wy Q + α S) / (wx² + wy² + α)
                    let d = wx * wx + wy * wy + alpha;
                    s[k] = C64::new(
                        (wx * pk.im + wy * qk.im + alpha * sk.re) / d,
                        (-(wx * pk.re + wy * qk.re) + alpha * sk.im) / d,
                    );
                }
            }
            fft2(&mut s, n, true);
            h = s.iter().map(|v| v.re.max(0.0)).collect();
        }
    }
    HeightMap::new(n, h)
}
