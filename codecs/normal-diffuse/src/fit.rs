//! The per-texel fit: photometric-stereo initialization of the normal, then
//! Levenberg–Marquardt on the normal with ρ (and k_s) solved linearly, non-negative, at every
//! step (see the crate docs for the model).
//!
//! The samples of a texel are `(light, view, weight, RGB)`. Without specular the model does
//! not depend on the view, so the samples of one light are merged into their mean with weight
//! = the number of views that define the texel: the least-squares problem over every defined
//! `(v, l)` is the same, up to a constant, and 81 × smaller.

// Small dense linear algebra reads best with index loops.
#![allow(clippy::needless_range_loop)]

use glam::DVec3;

/// One observation of a texel: light index, view index, weight and RGB value.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// Light index.
    pub l: u16,
    /// View index (unused without specular).
    pub v: u16,
    /// Weight (number of merged observations).
    pub w: f32,
    /// RGB value.
    pub y: [f32; 3],
}

/// The directions of a fit as unit vectors, and every `l·v`.
#[derive(Debug, Clone)]
pub struct Geometry {
    /// Light vectors.
    pub lights: Vec<[f64; 3]>,
    /// View vectors.
    pub views: Vec<[f64; 3]>,
    /// `l·v`, indexed `v · lights + l`.
    pub lv: Vec<f64>,
}

impl Geometry {
    /// The geometry of the directions.
    pub fn new(views: &[btf_core::Direction], lights: &[btf_core::Direction]) -> Self {
        let lights: Vec<[f64; 3]> = lights.iter().map(|d| d.to_vec()).collect();
        let views: Vec<[f64; 3]> = views.iter().map(|d| d.to_vec()).collect();
        let lv = views
            .iter()
            .flat_map(|v| lights.iter().map(move |l| dot(*l, *v)))
            .collect();
        Geometry { lights, views, lv }
    }
}

/// What the fit does.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FitSettings {
    /// The Phong exponent when a specular lobe is fitted.
    pub exponent: Option<f64>,
    /// LM iterations (accepted or rejected steps).
    pub iterations: u32,
    /// Photometric-stereo threshold relative to the largest mean luminance.
    pub threshold: f64,
}

/// The fitted parameters of a texel.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TexelFit {
    /// Unit normal.
    pub normal: [f64; 3],
    /// Diffuse albedo ρ (≥ 0).
    pub albedo: [f64; 3],
    /// Grey specular factor k_s (≥ 0; 0 without specular).
    pub ks: f64,
}

impl TexelFit {
    /// n = +z, ρ = 0, k_s = 0: the fit of a black, shadowed or undefined texel.
    pub const BLACK: TexelFit = TexelFit {
        normal: [0.0, 0.0, 1.0],
        albedo: [0.0; 3],
        ks: 0.0,
    };
}

/// `x > 0`, false for NaN.
#[inline]
fn positive(x: f64) -> bool {
    x > 0.0
}

/// glam's dot product of two `[f64; 3]`.
#[inline]
fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    DVec3::from(a).dot(DVec3::from(b))
}

/// `a / |a|` (glam), `None` for lengths not finite or under 1e-300.
fn normalize(a: [f64; 3]) -> Option<[f64; 3]> {
    let a = DVec3::from(a);
    let r = a.length();
    (r.is_finite() && r > 1e-300).then(|| (a / r).to_array())
}

/// An orthonormal tangent basis of a unit vector (Duff et al. 2017).
fn basis(n: [f64; 3]) -> ([f64; 3], [f64; 3]) {
    let s = if n[2] >= 0.0 { 1.0 } else { -1.0 };
    let a = -1.0 / (s + n[2]);
    let b = n[0] * n[1] * a;
    (
        [1.0 + s * n[0] * n[0] * a, s * b, -s * n[0]],
        [b, s + n[1] * n[1] * a, -n[1]],
    )
}

/// `x^p` for `x` in (0, 1]: repeated multiplication when `p` is a small whole number
/// (the common case, several times faster than `powf`).
#[inline]
fn pow(x: f64, p: f64) -> f64 {
    if p.fract() == 0.0 && p <= 1024.0 {
        x.powi(p as i32)
    } else {
        x.powf(p)
    }
}

/// Sums over the samples at one normal: enough for the linear solve of ρ and k_s, the cost
/// and the Gauss–Newton matrix of the joint problem.
#[derive(Debug, Default, Clone, Copy)]
struct Moments {
    aa: f64,
    ab: f64,
    bb: f64,
    ay: [f64; 3],
    by: [f64; 3],
    daa: [[f64; 2]; 2],
    dab: [[f64; 2]; 2],
    dbb: [[f64; 2]; 2],
    da_a: [f64; 2],
    da_b: [f64; 2],
    db_a: [f64; 2],
    db_b: [f64; 2],
    da_y: [[f64; 3]; 2],
    db_sy: [f64; 2],
}

/// The state at one normal: its tangent basis, moments, the linear solution and the cost.
#[derive(Debug, Clone, Copy)]
struct State {
    n: [f64; 3],
    t: [[f64; 3]; 2],
    m: Moments,
    rho: [f64; 3],
    k: f64,
    cost: f64,
}

/// With a = max(0, n·l) and B = c_e max(0, r·v)^e a, the moments of the samples at `n`.
fn moments(
    geo: &Geometry,
    samples: &[Sample],
    n: [f64; 3],
    t: [[f64; 3]; 2],
    e: Option<f64>,
) -> Moments {
    let mut m = Moments::default();
    for s in samples {
        let l = geo.lights[usize::from(s.l)];
        let a = dot(n, l);
        if l[2] <= 0.0 || a <= 0.0 {
            continue;
        }
        let w = f64::from(s.w);
        let y = s.y.map(f64::from);
        let da = [dot(t[0], l), dot(t[1], l)];
        let (mut b, mut db) = (0.0, [0.0; 2]);
        if let Some(e) = e {
            let v = geo.views[usize::from(s.v)];
            let nv = dot(n, v);
            let rv = 2.0 * a * nv - geo.lv[usize::from(s.v) * geo.lights.len() + usize::from(s.l)];
            if rv > 0.0 {
                let c = btf_core::brdf::phong_norm(e);
                let (rv, inside) = if rv >= 1.0 { (1.0, false) } else { (rv, true) };
                let pm = pow(rv, e - 1.0);
                let pe = pm * rv;
                b = c * pe * a;
                for i in 0..2 {
                    let drv = if inside {
                        2.0 * (da[i] * nv + a * dot(t[i], v))
                    } else {
                        0.0
                    };
                    db[i] = c * (e * pm * drv * a + pe * da[i]);
                }
            }
        }
        m.aa += w * a * a;
        add_times(&mut m.ay, w, a, y);
        add_outer(&mut m.daa, w, da, da);
        add_each(&mut m.da_a, w, da, a);
        for (row, dai) in m.da_y.iter_mut().zip(da) {
            add_times(row, w, dai, y);
        }
        if b == 0.0 && db == [0.0; 2] {
            continue;
        }
        let sy = y[0] + y[1] + y[2];
        m.ab += w * a * b;
        m.bb += w * b * b;
        add_times(&mut m.by, w, b, y);
        add_outer(&mut m.dab, w, da, db);
        add_outer(&mut m.dbb, w, db, db);
        add_each(&mut m.da_b, w, da, b);
        add_each(&mut m.db_a, w, db, a);
        add_each(&mut m.db_b, w, db, b);
        add_each(&mut m.db_sy, w, db, sy);
    }
    m
}

/// `acc[c] += w · x · y[c]` (in that order of the products).
fn add_times(acc: &mut [f64; 3], w: f64, x: f64, y: [f64; 3]) {
    for (a, yc) in acc.iter_mut().zip(y) {
        *a += w * x * yc;
    }
}

/// `acc[i] += w · x[i] · y` (in that order of the products).
fn add_each(acc: &mut [f64; 2], w: f64, x: [f64; 2], y: f64) {
    for (a, xi) in acc.iter_mut().zip(x) {
        *a += w * xi * y;
    }
}

/// `acc[i][j] += w · x[i] · y[j]` (in that order of the products).
fn add_outer(acc: &mut [[f64; 2]; 2], w: f64, x: [f64; 2], y: [f64; 2]) {
    for (row, xi) in acc.iter_mut().zip(x) {
        for (a, yj) in row.iter_mut().zip(y) {
            *a += w * xi * yj;
        }
    }
}

/// Σ_c Σ_s w (ρ_c a + k B − y_c)² − Σ w y², from the moments.
fn objective(m: &Moments, rho: [f64; 3], k: f64) -> f64 {
    let mut f = 3.0 * k * k * m.bb;
    for c in 0..3 {
        f += rho[c] * rho[c] * m.aa + 2.0 * rho[c] * k * m.ab
            - 2.0 * rho[c] * m.ay[c]
            - 2.0 * k * m.by[c];
    }
    f
}

/// Largest grey specular factor k_s: 4 × the normalized Phong lobe's energy-conserving bound
/// of 1 (reflectance-factor units, white Lambertian = 1), so strong synthetic highlights (k_s
/// 2 in `tests/recovery.rs`) are still recovered. Unbounded, texels whose samples barely see
/// the lobe (grazing, mostly shadowed rims of Button and Isba) fitted k_s up to f16's 65504,
/// bright speckles in the GPU renderer.
pub const KS_MAX: f64 = 4.0;

/// The least-squares ρ ≥ 0 and k_s ∈ [0, [`KS_MAX`]] at fixed moments (exact: the cost is a
/// convex piecewise quadratic in k once ρ is eliminated; every stationary point of its pieces,
/// clamped to the box, and the box's ends are tried).
fn solve_linear(m: &Moments, specular: bool) -> ([f64; 3], f64) {
    if !positive(m.aa) {
        return ([0.0; 3], 0.0);
    }
    let rho_at = |k: f64| m.ay.map(|ay| ((ay - k * m.ab) / m.aa).max(0.0));
    if !specular || !positive(m.bb) {
        return (rho_at(0.0), 0.0);
    }
    let sby: f64 = m.by.iter().sum();
    let mut best = (rho_at(0.0), 0.0);
    let mut best_f = objective(m, best.0, 0.0);
    for set in 1u8..8 {
        let (mut cnt, mut say) = (0.0, 0.0);
        for c in 0..3 {
            if set & (1 << c) != 0 {
                cnt += 1.0;
                say += m.ay[c];
            }
        }
        let den = 3.0 * m.bb - cnt * m.ab * m.ab / m.aa;
        let num = sby - m.ab * say / m.aa;
        let k = if den > 0.0 { (num / den).max(0.0) } else { 0.0 };
        let cand = [k, (sby / (3.0 * m.bb)).max(0.0), KS_MAX].map(|k| k.min(KS_MAX));
        for k in cand {
            if !k.is_finite() {
                continue;
            }
            let rho = rho_at(k);
            let f = objective(m, rho, k);
            if f < best_f {
                best_f = f;
                best = (rho, k);
            }
        }
    }
    best
}

fn state(geo: &Geometry, samples: &[Sample], n: [f64; 3], s: &FitSettings) -> State {
    let (t0, t1) = basis(n);
    let t = [t0, t1];
    let m = moments(geo, samples, n, t, s.exponent);
    let (rho, k) = solve_linear(&m, s.exponent.is_some());
    State {
        n,
        t,
        m,
        rho,
        k,
        cost: objective(&m, rho, k),
    }
}

/// The Gauss–Newton matrix JᵀJ and gradient Jᵀr of the joint problem in
/// (δ₁, δ₂, ρ_r, ρ_g, ρ_b[, k]) at `st`, δ the normal's offset along its tangent basis.
fn normal_equations(st: &State, dim: usize) -> ([[f64; 6]; 6], [f64; 6]) {
    let m = &st.m;
    let (rho, k) = (st.rho, st.k);
    let p: f64 = rho.iter().map(|r| r * r).sum();
    let q: f64 = rho.iter().sum();
    let mut h = [[0.0; 6]; 6];
    let mut g = [0.0; 6];
    for i in 0..2 {
        for j in 0..2 {
            h[i][j] =
                p * m.daa[i][j] + k * q * (m.dab[i][j] + m.dab[j][i]) + 3.0 * k * k * m.dbb[i][j];
        }
        for c in 0..3 {
            h[i][2 + c] = rho[c] * m.da_a[i] + k * m.db_a[i];
            h[2 + c][i] = h[i][2 + c];
        }
        let rho_day: f64 = (0..3).map(|c| rho[c] * m.da_y[i][c]).sum();
        g[i] = p * m.da_a[i] + k * q * m.da_b[i] - rho_day
            + k * q * m.db_a[i]
            + 3.0 * k * k * m.db_b[i]
            - k * m.db_sy[i];
        if dim == 6 {
            h[i][5] = q * m.da_b[i] + 3.0 * k * m.db_b[i];
            h[5][i] = h[i][5];
        }
    }
    for c in 0..3 {
        h[2 + c][2 + c] = m.aa;
        g[2 + c] = rho[c] * m.aa + k * m.ab - m.ay[c];
        if dim == 6 {
            h[2 + c][5] = m.ab;
            h[5][2 + c] = m.ab;
        }
    }
    if dim == 6 {
        h[5][5] = 3.0 * m.bb;
        g[5] = q * m.ab + 3.0 * k * m.bb - m.by.iter().sum::<f64>();
    }
    (h, g)
}

/// Solves `a x = b` (first `dim` rows) by Gaussian elimination with partial pivoting;
/// `None` when singular.
fn solve(mut a: [[f64; 6]; 6], mut b: [f64; 6], dim: usize) -> Option<[f64; 6]> {
    let scale = (0..dim).map(|i| a[i][i].abs()).fold(0.0, f64::max);
    if !(positive(scale) && scale.is_finite()) {
        return None;
    }
    for col in 0..dim {
        let piv = (col..dim).max_by(|&x, &y| a[x][col].abs().total_cmp(&a[y][col].abs()))?;
        if !positive(a[piv][col].abs() - 1e-14 * scale) {
            return None;
        }
        a.swap(col, piv);
        b.swap(col, piv);
        for row in col + 1..dim {
            let f = a[row][col] / a[col][col];
            for k in col..dim {
                a[row][k] -= f * a[col][k];
            }
            b[row] -= f * b[col];
        }
    }
    let mut x = [0.0; 6];
    for row in (0..dim).rev() {
        let mut s = b[row];
        for k in row + 1..dim {
            s -= a[row][k] * x[k];
        }
        x[row] = s / a[row][row];
    }
    x.iter().all(|v| v.is_finite()).then_some(x)
}

/// Photometric stereo on the per-light luminance (the mean over the views, or with `lowest`
/// the lowest over the views, which leaves out most of a specular highlight): least squares
/// `b·l ≈ Y` over the lights with `l.z > 0` and `Y > threshold · max Y`, `n = b / |b|`;
/// `None` when it is degenerate (fewer than three independent lights, or `b = 0`).
fn photometric_stereo(
    geo: &Geometry,
    samples: &[Sample],
    threshold: f64,
    lowest: bool,
) -> Option<[f64; 3]> {
    let nl = geo.lights.len();
    let mut w = vec![0.0f64; nl];
    let mut sy = vec![0.0f64; nl];
    let mut low = vec![f64::INFINITY; nl];
    for s in samples {
        let i = usize::from(s.l);
        let y = s.y.iter().map(|&x| f64::from(x)).sum::<f64>();
        w[i] += f64::from(s.w);
        sy[i] += f64::from(s.w) * y;
        low[i] = low[i].min(y);
    }
    let mean = |i: usize| match (w[i] > 0.0, lowest) {
        (false, _) => 0.0,
        (true, false) => sy[i] / w[i],
        (true, true) => low[i],
    };
    let max = (0..nl)
        .filter(|&i| geo.lights[i][2] > 0.0)
        .map(mean)
        .fold(0.0, f64::max);
    if !(positive(max) && max.is_finite()) {
        return None;
    }
    let mut a = [[0.0f64; 3]; 3];
    let mut r = [0.0f64; 3];
    for i in 0..nl {
        let l = geo.lights[i];
        let y = mean(i);
        if l[2] <= 0.0 || w[i] <= 0.0 || y <= threshold * max {
            continue;
        }
        for p in 0..3 {
            for q in 0..3 {
                a[p][q] += w[i] * l[p] * l[q];
            }
            r[p] += w[i] * y * l[p];
        }
    }
    let det = a[0][0] * (a[1][1] * a[2][2] - a[1][2] * a[2][1])
        - a[0][1] * (a[1][0] * a[2][2] - a[1][2] * a[2][0])
        + a[0][2] * (a[1][0] * a[2][1] - a[1][1] * a[2][0]);
    let tr = (a[0][0] + a[1][1] + a[2][2]) / 3.0;
    if !positive(det - 1e-9 * tr * tr * tr) {
        return None;
    }
    let col = |j: usize| {
        let mut m = a;
        for p in 0..3 {
            m[p][j] = r[p];
        }
        m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
            - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
    };
    normalize([col(0) / det, col(1) / det, col(2) / det])
}

/// Fits one texel (see the module docs). Never returns a non-finite value: degenerate texels
/// get [`TexelFit::BLACK`]'s normal (+z) and the linear ρ, k_s of that normal.
pub fn fit_texel(geo: &Geometry, samples: &[Sample], s: &FitSettings) -> TexelFit {
    let any_positive = samples
        .iter()
        .any(|x| x.w > 0.0 && x.y.iter().any(|&y| y > 0.0));
    if !any_positive {
        return TexelFit::BLACK;
    }
    let syy: f64 = samples
        .iter()
        .map(|x| {
            f64::from(x.w)
                * x.y
                    .iter()
                    .map(|&y| f64::from(y) * f64::from(y))
                    .sum::<f64>()
        })
        .sum();
    let n0 = photometric_stereo(geo, samples, s.threshold, s.exponent.is_some())
        .unwrap_or([0.0, 0.0, 1.0]);
    let mut st = state(geo, samples, n0, s);
    let dim = if s.exponent.is_some() { 6 } else { 5 };
    let mut lambda = 1e-3;
    for _ in 0..s.iterations {
        let (mut h, g) = normal_equations(&st, dim);
        let dmax = (0..dim).map(|i| h[i][i]).fold(0.0, f64::max);
        for i in 0..dim {
            h[i][i] += lambda * (h[i][i] + 1e-9 * dmax);
        }
        let Some(x) = solve(h, g.map(|v| -v), dim) else {
            lambda *= 5.0;
            if lambda > 1e10 {
                break;
            }
            continue;
        };
        let (mut d0, mut d1) = (x[0], x[1]);
        let step = (d0 * d0 + d1 * d1).sqrt();
        if step > 0.5 {
            d0 *= 0.5 / step;
            d1 *= 0.5 / step;
        }
        let Some(n) = normalize([0, 1, 2].map(|c| st.n[c] + d0 * st.t[0][c] + d1 * st.t[1][c]))
        else {
            break;
        };
        let next = state(geo, samples, n, s);
        if next.cost < st.cost {
            // Converged: a tiny step, or a relative decrease of the residual below 1e-9.
            let done = step < 1e-10 || st.cost - next.cost <= 1e-9 * (syy + next.cost).max(0.0);
            st = next;
            lambda = (lambda / 3.0).max(1e-12);
            if done {
                break;
            }
        } else {
            lambda *= 5.0;
            if lambda > 1e10 {
                break;
            }
        }
    }
    let fit = TexelFit {
        normal: st.n,
        albedo: st.rho,
        ks: st.k,
    };
    let finite = fit
        .normal
        .iter()
        .chain(&fit.albedo)
        .chain([&fit.ks])
        .all(|x| x.is_finite());
    if finite { fit } else { TexelFit::BLACK }
}

#[cfg(test)]
mod tests {
    use super::*;
    use btf_core::{Direction, Sampling};

    fn samples_of(
        geo: &Geometry,
        n: [f64; 3],
        rho: [f64; 3],
        lobe: Option<(f64, f64)>,
    ) -> Vec<Sample> {
        let mut out = Vec::new();
        for (vi, &v) in geo.views.iter().enumerate() {
            for (li, &l) in geo.lights.iter().enumerate() {
                let (ks, e) = lobe.unwrap_or((0.0, 1.0));
                let y = btf_core::brdf::phong(rho, [ks; 3], e, dot(n, l), dot(n, v), dot(l, v));
                out.push(Sample {
                    l: li as u16,
                    v: vi as u16,
                    w: 1.0,
                    y: y.map(|x| x as f32),
                });
            }
        }
        out
    }

    fn angle(a: [f64; 3], b: [f64; 3]) -> f64 {
        dot(a, b).clamp(-1.0, 1.0).acos().to_degrees()
    }

    #[test]
    fn linear_solve_is_exact_and_non_negative() {
        let geo = Geometry::new(&Sampling::Ubo81.directions(), &Sampling::Ubo81.directions());
        let n = normalize([0.2, -0.1, 1.0]).unwrap();
        let samples = samples_of(&geo, n, [0.5, 0.25, 0.0], Some((0.2, 20.0)));
        let (t0, t1) = basis(n);
        let m = moments(&geo, &samples, n, [t0, t1], Some(20.0));
        let (rho, k) = solve_linear(&m, true);
        assert!((rho[0] - 0.5).abs() < 1e-6 && (rho[1] - 0.25).abs() < 1e-6 && rho[2] < 1e-6);
        assert!((k - 0.2).abs() < 1e-6, "k = {k}");
        // A negative-only channel is clamped to 0.
        let neg: Vec<Sample> = samples
            .iter()
            .map(|s| Sample {
                y: [s.y[0], s.y[1], -s.y[0]],
                ..*s
            })
            .collect();
        let m = moments(&geo, &neg, n, [t0, t1], Some(20.0));
        let (rho, k) = solve_linear(&m, true);
        assert_eq!(rho[2], 0.0);
        assert!(k >= 0.0);
    }

    #[test]
    fn gradient_matches_finite_differences() {
        let geo = Geometry::new(&Sampling::Ubo81.directions(), &Sampling::Ubo81.directions());
        let truth = normalize([0.3, 0.2, 1.0]).unwrap();
        let samples = samples_of(&geo, truth, [0.6, 0.4, 0.3], Some((0.3, 10.0)));
        let set = FitSettings {
            exponent: Some(10.0),
            iterations: 0,
            threshold: 0.02,
        };
        let n = normalize([0.25, 0.1, 1.0]).unwrap();
        let st = state(&geo, &samples, n, &set);
        let (_, g) = normal_equations(&st, 6);
        // Cost at fixed ρ, k as a function of δ: its gradient is 2 g (cost = Σ r²).
        let cost_at = |d: [f64; 2]| {
            let n2 =
                normalize([0, 1, 2].map(|c| n[c] + d[0] * st.t[0][c] + d[1] * st.t[1][c])).unwrap();
            let (t0, t1) = basis(n2);
            objective(
                &moments(&geo, &samples, n2, [t0, t1], Some(10.0)),
                st.rho,
                st.k,
            )
        };
        for i in 0..2 {
            let h = 1e-6;
            let mut dp = [0.0; 2];
            dp[i] = h;
            let mut dm = [0.0; 2];
            dm[i] = -h;
            let fd = (cost_at(dp) - cost_at(dm)) / (2.0 * h);
            assert!(
                (fd - 2.0 * g[i]).abs() < 1e-4 * fd.abs().max(1.0),
                "δ{i}: fd {fd} vs {}",
                2.0 * g[i]
            );
        }
    }

    #[test]
    fn specular_factor_stays_within_energy_conservation() {
        // Data made with k_s = 5 (beyond the bound): the fit stops at KS_MAX, and
        // below the bound it is still exact (k_s = 0.2 in `linear_solve_is_exact…`).
        let geo = Geometry::new(&Sampling::Ubo81.directions(), &Sampling::Ubo81.directions());
        let n = normalize([0.1, 0.3, 1.0]).unwrap();
        let samples = samples_of(&geo, n, [0.3, 0.2, 0.1], Some((5.0, 20.0)));
        let (t0, t1) = basis(n);
        let m = moments(&geo, &samples, n, [t0, t1], Some(20.0));
        let (rho, k) = solve_linear(&m, true);
        assert_eq!(k, KS_MAX);
        assert!(rho.iter().all(|&r| r >= 0.0 && r.is_finite()));
        // Unbounded, the same data fit k = 5: the bound is what changed it.
        let set = FitSettings {
            exponent: Some(20.0),
            iterations: 10,
            threshold: 0.02,
        };
        let fit = fit_texel(&geo, &samples, &set);
        assert!((0.0..=KS_MAX).contains(&fit.ks), "k_s = {}", fit.ks);
    }

    #[test]
    fn recovers_a_tilted_normal_with_specular() {
        let geo = Geometry::new(&Sampling::Ubo81.directions(), &Sampling::Ubo81.directions());
        let truth = Direction::from_degrees(45.0, 200.0).to_vec();
        let samples = samples_of(&geo, truth, [0.3, 0.5, 0.7], Some((0.25, 20.0)));
        let fit = fit_texel(
            &geo,
            &samples,
            &FitSettings {
                exponent: Some(20.0),
                iterations: 10,
                threshold: 0.02,
            },
        );
        assert!(angle(fit.normal, truth) < 1e-4, "{:?}", fit);
        assert!((fit.ks - 0.25).abs() < 1e-6, "{:?}", fit);
    }

    #[test]
    fn degenerate_texels_are_finite() {
        let geo = Geometry::new(
            &[Direction::from_degrees(0.0, 0.0)],
            &Sampling::Ubo81.directions(),
        );
        let set = FitSettings {
            exponent: Some(20.0),
            iterations: 10,
            threshold: 0.02,
        };
        assert_eq!(fit_texel(&geo, &[], &set), TexelFit::BLACK);
        let black = samples_of(&geo, [0.0, 0.0, 1.0], [0.0; 3], None);
        assert_eq!(fit_texel(&geo, &black, &set), TexelFit::BLACK);
        // One lit light only: photometric stereo is degenerate, the normal stays +z.
        let one = [Sample {
            l: 3,
            v: 0,
            w: 1.0,
            y: [0.5; 3],
        }];
        let fit = fit_texel(&geo, &one, &set);
        assert!(fit.normal.iter().chain(&fit.albedo).all(|x| x.is_finite()));
    }
}
