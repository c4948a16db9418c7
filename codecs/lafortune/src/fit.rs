//! Fitting the model of [`crate::model`] to the samples of one texel: variable projection with
//! Levenberg–Marquardt on the lobe shapes, non-negative least squares for the amplitudes.
//!
//! # Method
//!
//! 1. **Scale.** The samples are divided by their largest magnitude `s` (stored per texel), so
//!    the fit sees values in [−1, 1] whatever the input range (1e-6..1e4 alike). `s = 0` (a black
//!    texel, or no sample) gives the zero model.
//! 2. **Shapes on luminance.** With the lobe shapes θ = (α_k, x_k) fixed the model is linear in
//!    the amplitudes, so the shapes are fitted by variable projection (Golub and Pereyra 1973) on
//!    the luminance `Y = 0.2126 R + 0.7152 G + 0.0722 B`: for each θ the amplitudes are the
//!    non-negative least-squares solution, and Levenberg–Marquardt minimizes the projected
//!    residual with Kaufman's (1975) Jacobian `−P⊥ (∂A/∂θ) ρ̂`. Every pass over the samples
//!    accumulates one Gram matrix of `[lz, lz·lobe_k, ∂(lz·lobe_k)/∂θ, Y]`, from which the
//!    amplitudes, the cost, `JᵀJ` and `Jᵀr` all follow, so one LM trial costs one pass.
//! 3. **Parameterization.** `(Cxy, Cz) = (cos α, sin α) / max(|cos α|, |sin α|)` (the model's
//!    normalization, any α is valid) and `n = 1 + (exponent_max − 1) · σ(x)` with σ the logistic
//!    function, so every exponent lies in [1, exponent_max] whatever LM does. The rescaling by
//!    `max(|cos α|, |sin α|)` only scales a column of the linear part, which the projection
//!    removes, so the projected cost is smooth in α.
//! 4. **Starts.** Lobes are added one at a time: the new lobe's start is the best of a 6 × 4 grid
//!    (α ∈ {45°, 90°, 120°, 135°, 150°, 170°}, n ∈ {3, 10, 40, 150} clipped to exponent_max),
//!    scored on a subsample of at most ~512 samples (every s-th) with the earlier lobes fixed,
//!    then all lobes so far are refined together by LM on that subsample; a last LM run refines
//!    every lobe on every sample (it starts close to the optimum, so it takes few iterations).
//! 5. **Colour.** With the final shapes, the RGB amplitudes of each channel are the
//!    non-negative least-squares solution (exact, by enumerating the ≤ 16 active sets).
//!
//! # Stability
//!
//! The linear solves carry a ridge of `1e-10 · Σ lz²` (a lobe that the samples barely see cannot
//! get a huge amplitude), amplitudes are capped at [`RHO_MAX`] (in units of the texel's largest
//! value), LM damping is Marquardt's `λ · diag(JᵀJ)` with a floor, and the shape parameters are
//! bounded by construction; a texel seen in one view only is fitted with what it has and stays
//! finite and in range.

use crate::model::{Lobe, PairGeometry, TexelModel};
use crate::params::MAX_LOBES;
use nalgebra::{SMatrix, SVector};

/// Largest amplitude (ρ_d or ρ_k) relative to the texel's largest sample value.
pub const RHO_MAX: f64 = 1000.0;

const MAXL: usize = MAX_LOBES + 1;
const MAXN: usize = 2 * MAX_LOBES;
const MAXC: usize = 1 + MAX_LOBES + 2 * MAX_LOBES + 1 + 3;
/// Subsample size the start grid is scored on.
const GRID_SAMPLES: usize = 512;
const GRID_ALPHA_DEG: [f64; 6] = [45.0, 90.0, 120.0, 135.0, 150.0, 170.0];
const GRID_N: [f64; 4] = [3.0, 10.0, 40.0, 150.0];
const LUMA: [f64; 3] = [0.2126, 0.7152, 0.0722];

/// What a fit needs to know.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FitSettings {
    /// Number of lobes K (1..=3).
    pub lobes: usize,
    /// Most LM iterations per lobe stage.
    pub iterations: usize,
    /// Upper bound of the exponents (≥ 1).
    pub exponent_max: f64,
}

/// A fit in the scaled domain: `model` reproduces `samples / scale`.
#[derive(Debug, Clone, PartialEq)]
pub struct ScaledFit {
    /// The largest magnitude of the samples (0 for a black or empty texel).
    pub scale: f32,
    /// The model of the scaled samples (amplitudes in [0, RHO_MAX]).
    pub model: TexelModel,
}

impl ScaledFit {
    /// The model in the units of the samples (amplitudes multiplied by the scale).
    pub fn unscaled(&self) -> TexelModel {
        let s = self.scale;
        TexelModel {
            diffuse: self.model.diffuse.map(|x| x * s),
            lobes: self
                .model
                .lobes
                .iter()
                .map(|l| Lobe {
                    rho: l.rho.map(|x| x * s),
                    ..*l
                })
                .collect(),
        }
    }
}

#[derive(Debug, Clone, Copy)]
struct Point {
    a: f64,
    b: f64,
    lz: f64,
    y: f64,
    rgb: [f64; 3],
}

/// A lobe shape in fit coordinates.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Shape {
    alpha: f64,
    x: f64,
}

/// A lobe shape with the quantities one pass needs.
#[derive(Debug, Clone, Copy)]
struct ShapeTerms {
    cxy: f64,
    cz: f64,
    /// (−sin α, cos α) / m: derivative of (Cxy, Cz) with m held fixed.
    dcxy: f64,
    dcz: f64,
    n: f64,
    dndx: f64,
}

fn logistic(x: f64) -> f64 {
    1.0 / (1.0 + (-x).exp())
}

impl Shape {
    fn from_degrees(alpha_deg: f64, n: f64, nmax: f64) -> Shape {
        let x = if nmax > 1.0 {
            let u = ((n - 1.0) / (nmax - 1.0)).clamp(1e-6, 1.0 - 1e-6);
            (u / (1.0 - u)).ln()
        } else {
            0.0
        };
        Shape {
            alpha: alpha_deg.to_radians(),
            x,
        }
    }

    fn terms(&self, nmax: f64) -> ShapeTerms {
        let (s, c) = self.alpha.sin_cos();
        let m = c.abs().max(s.abs());
        let sig = logistic(self.x);
        ShapeTerms {
            cxy: c / m,
            cz: s / m,
            dcxy: -s / m,
            dcz: c / m,
            n: 1.0 + (nmax - 1.0) * sig,
            dndx: (nmax - 1.0) * sig * (1.0 - sig),
        }
    }
}

/// Column layout of one pass.
#[derive(Debug, Clone, Copy)]
struct Layout {
    k: usize,
    derivs: bool,
    rgb: bool,
}

impl Layout {
    fn lobe(&self, j: usize) -> usize {
        1 + j
    }
    fn dalpha(&self, j: usize) -> usize {
        1 + self.k + 2 * j
    }
    fn dx(&self, j: usize) -> usize {
        2 + self.k + 2 * j
    }
    fn y(&self) -> usize {
        1 + self.k + if self.derivs { 2 * self.k } else { 0 }
    }
    fn channel(&self, c: usize) -> usize {
        self.y() + 1 + c
    }
    fn cols(&self) -> usize {
        self.y() + 1 + if self.rgb { 3 } else { 0 }
    }
}

/// The Gram matrix of the pass's columns over the samples.
struct Gram {
    layout: Layout,
    g: [[f64; MAXC]; MAXC],
}

fn accumulate(points: &[Point], shapes: &[Shape], nmax: f64, layout: Layout) -> Gram {
    let k = layout.k;
    let mut terms = [Shape { alpha: 0.0, x: 0.0 }.terms(nmax); MAX_LOBES];
    for (t, s) in terms.iter_mut().zip(shapes) {
        *t = s.terms(nmax);
    }
    let cols = layout.cols();
    let (iy, derivs) = (layout.y(), layout.derivs);
    let mut g = [[0.0f64; MAXC]; MAXC];
    for p in points {
        let mut col = [0.0f64; MAXC];
        col[0] = p.lz;
        for (j, t) in terms.iter().enumerate().take(k) {
            let base = t.cxy * p.a + t.cz * p.b;
            if base > 0.0 {
                let lnb = base.ln();
                let pv = (t.n * lnb).exp();
                col[layout.lobe(j)] = p.lz * pv;
                if derivs {
                    let dbase = t.dcxy * p.a + t.dcz * p.b;
                    col[layout.dalpha(j)] = p.lz * t.n * (pv / base) * dbase;
                    col[layout.dx(j)] = p.lz * pv * lnb * t.dndx;
                }
            }
        }
        col[iy] = p.y;
        if layout.rgb {
            for c in 0..3 {
                col[layout.channel(c)] = p.rgb[c];
            }
        }
        for i in 0..cols {
            let ci = col[i];
            if ci == 0.0 {
                continue;
            }
            for j in i..cols {
                g[i][j] += ci * col[j];
            }
        }
    }
    for i in 1..cols {
        let (upper, lower) = g.split_at_mut(i);
        for (j, row) in upper.iter().enumerate() {
            lower[0][j] = row[i];
        }
    }
    Gram { layout, g }
}

/// The non-negative least-squares amplitudes for right-hand side column `rhs`.
#[derive(Debug, Clone, Copy)]
struct Amplitudes {
    rho: [f64; MAXL],
    /// Bit i set: amplitude i is free (positive).
    free: u32,
    /// `‖y − Aρ‖² + μ‖ρ‖²`.
    cost: f64,
}

fn ridge(gram: &Gram) -> f64 {
    1e-10 * gram.g[0][0] + 1e-300
}

fn nnls(gram: &Gram, rhs: usize) -> Amplitudes {
    let l = gram.layout.k + 1;
    let g = &gram.g;
    let mu = ridge(gram);
    let yy = g[rhs][rhs];
    let mut best = Amplitudes {
        rho: [0.0; MAXL],
        free: 0,
        cost: yy,
    };
    for mask in 1u32..(1 << l) {
        let mut m = SMatrix::<f64, MAXL, MAXL>::identity();
        let mut b = SVector::<f64, MAXL>::zeros();
        for i in (0..l).filter(|i| mask >> i & 1 == 1) {
            for j in (0..l).filter(|j| mask >> j & 1 == 1) {
                m[(i, j)] = g[i][j] + if i == j { mu } else { 0.0 };
            }
            b[i] = g[i][rhs];
        }
        let Some(chol) = m.cholesky() else { continue };
        let x = chol.solve(&b);
        if (0..l).any(|i| {
            mask >> i & 1 == 1 && x[i].partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater)
        }) {
            continue;
        }
        let cost = yy - x.dot(&b);
        if cost < best.cost {
            let mut rho = [0.0; MAXL];
            for (i, r) in rho.iter_mut().enumerate().take(l) {
                *r = x[i];
            }
            best = Amplitudes {
                rho,
                free: mask,
                cost,
            };
        }
    }
    best
}

/// The LM system `(JᵀJ, Jᵀr)` (Kaufman's Jacobian) at the pass's shapes; `None` when the
/// gradient vanishes.
fn normal_equations(
    gram: &Gram,
    amp: &Amplitudes,
) -> Option<(SMatrix<f64, MAXN, MAXN>, SVector<f64, MAXN>)> {
    let lay = gram.layout;
    let (k, g) = (lay.k, &gram.g);
    let l = k + 1;
    let np = 2 * k;
    let col = |p: usize| {
        if p.is_multiple_of(2) {
            lay.dalpha(p / 2)
        } else {
            lay.dx(p / 2)
        }
    };
    let scale = |p: usize| amp.rho[1 + p / 2];
    let mu = ridge(gram);
    let mut mfree = SMatrix::<f64, MAXL, MAXL>::identity();
    let mut aw = SMatrix::<f64, MAXL, MAXN>::zeros();
    for a in (0..l).filter(|a| amp.free >> a & 1 == 1) {
        for b in (0..l).filter(|b| amp.free >> b & 1 == 1) {
            mfree[(a, b)] = g[a][b] + if a == b { mu } else { 0.0 };
        }
        for p in 0..np {
            aw[(a, p)] = scale(p) * g[a][col(p)];
        }
    }
    let z = mfree.cholesky()?.solve(&aw);
    let mut h = SMatrix::<f64, MAXN, MAXN>::zeros();
    let mut grad = SVector::<f64, MAXN>::zeros();
    for p in 0..np {
        for q in 0..np {
            h[(p, q)] = scale(p) * scale(q) * g[col(p)][col(q)];
        }
        let fitted: f64 = (0..l).map(|a| g[col(p)][a] * amp.rho[a]).sum();
        grad[p] = scale(p) * (g[col(p)][lay.y()] - fitted);
    }
    h -= aw.transpose() * z;
    let gmax = grad.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    if gmax.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) || !gmax.is_finite() {
        return None;
    }
    Some((h, grad))
}

/// Levenberg–Marquardt on the shapes of `shapes` (all refined together).
fn refine(points: &[Point], shapes: &mut [Shape], settings: &FitSettings) {
    let nmax = settings.exponent_max;
    let layout = Layout {
        k: shapes.len(),
        derivs: true,
        rgb: false,
    };
    let np = 2 * shapes.len();
    let mut gram = accumulate(points, shapes, nmax, layout);
    let yy = gram.g[layout.y()][layout.y()];
    let mut amp = nnls(&gram, layout.y());
    let mut lambda = 1e-3;
    for _ in 0..settings.iterations {
        if amp.cost <= 1e-15 * yy {
            break;
        }
        let Some((h, grad)) = normal_equations(&gram, &amp) else {
            break;
        };
        let dmax = (0..np).fold(0.0f64, |m, p| m.max(h[(p, p)]));
        let floor = 1e-9 * dmax + 1e-300;
        let mut m = h;
        for p in 0..np {
            m[(p, p)] += lambda * (h[(p, p)].max(floor));
        }
        for p in np..MAXN {
            m[(p, p)] = 1.0;
        }
        let step = m.cholesky().map(|c| c.solve(&grad));
        let mut accepted = false;
        if let Some(step) = step.filter(|s| s.iter().all(|x| x.is_finite())) {
            let mut trial = shapes.to_vec();
            for (j, s) in trial.iter_mut().enumerate() {
                s.alpha += step[2 * j];
                s.x = (s.x + step[2 * j + 1]).clamp(-40.0, 40.0);
            }
            let tgram = accumulate(points, &trial, nmax, layout);
            let tamp = nnls(&tgram, layout.y());
            if tamp.cost < amp.cost {
                let gain = amp.cost - tamp.cost;
                shapes.copy_from_slice(&trial);
                let converged = gain <= 1e-6 * amp.cost;
                gram = tgram;
                amp = tamp;
                lambda = (lambda / 3.0).max(1e-12);
                accepted = true;
                if converged {
                    break;
                }
            }
        }
        if !accepted {
            lambda *= 4.0;
            if lambda > 1e12 {
                break;
            }
        }
    }
}

fn wrap_angle(a: f64) -> f64 {
    let t = std::f64::consts::TAU;
    let w = a - t * (a / t).round();
    if w.is_finite() { w } else { 0.0 }
}

/// Fits the model to samples `(geometry[i], rgb[i])`; returns it in the scaled domain.
/// Samples whose light is below the horizon (`lz ≤ 0`) carry no information and are skipped.
/// Non-finite samples are treated as 0.
pub fn fit_scaled(
    geometry: &[PairGeometry],
    rgb: &[[f32; 3]],
    settings: &FitSettings,
) -> ScaledFit {
    let k = settings.lobes.clamp(1, MAX_LOBES);
    let nmax = settings
        .exponent_max
        .clamp(1.0, crate::params::EXPONENT_LIMIT);
    let settings = FitSettings {
        lobes: k,
        exponent_max: nmax,
        ..*settings
    };
    let clean = |x: f32| if x.is_finite() { f64::from(x) } else { 0.0 };
    let scale = rgb
        .iter()
        .zip(geometry)
        .filter(|(_, g)| g.lz > 0.0)
        .flat_map(|(c, _)| c.iter().map(|&x| clean(x).abs()))
        .fold(0.0f64, f64::max);
    let scale32 = scale as f32;
    if !scale32.is_finite() || scale32 < f32::MIN_POSITIVE {
        return ScaledFit {
            scale: 0.0,
            model: TexelModel::zero(k),
        };
    }
    let inv = 1.0 / f64::from(scale32);
    let points: Vec<Point> = geometry
        .iter()
        .zip(rgb)
        .filter(|(g, _)| g.lz > 0.0)
        .map(|(g, c)| {
            let rgb = c.map(|x| clean(x) * inv);
            Point {
                a: g.a,
                b: g.b,
                lz: g.lz,
                y: LUMA[0] * rgb[0] + LUMA[1] * rgb[1] + LUMA[2] * rgb[2],
                rgb,
            }
        })
        .collect();

    // Shapes on luminance, lobe by lobe, on a subsample; then all lobes on every sample.
    let stride = points.len().div_ceil(GRID_SAMPLES).max(1);
    let subset: Vec<Point> = points.iter().step_by(stride).copied().collect();
    let mut shapes: Vec<Shape> = Vec::with_capacity(k);
    for j in 0..k {
        let layout = Layout {
            k: j + 1,
            derivs: false,
            rgb: false,
        };
        let mut best: Option<(f64, Shape)> = None;
        for &a in &GRID_ALPHA_DEG {
            for &n in &GRID_N {
                let cand = Shape::from_degrees(a, n.min(nmax), nmax);
                shapes.push(cand);
                let gram = accumulate(&subset, &shapes, nmax, layout);
                let cost = nnls(&gram, layout.y()).cost;
                shapes.pop();
                if best.is_none_or(|(c, _)| cost < c) {
                    best = Some((cost, cand));
                }
            }
        }
        shapes.push(best.map_or(Shape::from_degrees(135.0, 10.0, nmax), |b| b.1));
        refine(&subset, &mut shapes, &settings);
    }
    if stride > 1 {
        refine(&points, &mut shapes, &settings);
    }

    // RGB amplitudes with the final shapes.
    let layout = Layout {
        k,
        derivs: false,
        rgb: true,
    };
    let gram = accumulate(&points, &shapes, nmax, layout);
    let amps: Vec<Amplitudes> = (0..3).map(|c| nnls(&gram, layout.channel(c))).collect();
    let rho = |i: usize, c: usize| amps[c].rho[i].clamp(0.0, RHO_MAX) as f32;
    let lobes = shapes
        .iter()
        .enumerate()
        .map(|(j, s)| {
            let t = Shape {
                alpha: wrap_angle(s.alpha),
                x: s.x,
            }
            .terms(nmax);
            Lobe {
                rho: [rho(1 + j, 0), rho(1 + j, 1), rho(1 + j, 2)],
                cxy: (t.cxy as f32).clamp(-1.0, 1.0),
                cz: (t.cz as f32).clamp(-1.0, 1.0),
                n: (t.n as f32).clamp(1.0, nmax as f32),
            }
        })
        .collect();
    ScaledFit {
        scale: scale32,
        model: TexelModel {
            diffuse: [rho(0, 0), rho(0, 1), rho(0, 2)],
            lobes,
        },
    }
}

/// Fits the model to samples and returns it in the units of the samples.
pub fn fit_texel(
    geometry: &[PairGeometry],
    rgb: &[[f32; 3]],
    settings: &FitSettings,
) -> TexelModel {
    fit_scaled(geometry, rgb, settings).unscaled()
}
