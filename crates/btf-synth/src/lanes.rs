//! The f32 structure-of-arrays form of a view's shading samples and the BRDF evaluated over
//! whole arrays ("lanes") of them, written as plain loops over slices that the compiler
//! vectorizes (no `unsafe`, no target-specific code).
//!
//! Architecture invariant: [`BrdfLanes`] evaluates the same formulas as
//! [`crate::brdf::Shader::value`] (same clamps: `n.l <= 1`, `r.v` in [0, 1], the Phong cutoff
//! [`crate::brdf::LOBE_CUTOFF`], lobes at most [`crate::brdf::MAX_LOBE`]) in f32, so the two
//! agree within f32 rounding (relative 1e-5, tested). Whole Phong exponents are evaluated by
//! repeated squaring as a fixed sequence of passes over the lanes (each pass one vector
//! loop); other exponents call `powf` per lane.
//!
//! Deliberate copy: the loops below restate btf-core's normalized Phong
//! ([`btf_core::brdf::phong`], the one home of the formula) inline, because a call per lane
//! would keep the compiler from vectorizing them. `lanes_equal_the_core_phong` (in this
//! module's tests) holds them to that function.

use btf_meso::Brdf;

use crate::brdf::{LOBE_CUTOFF, MAX_EXPONENT, MAX_LOBE};
use crate::direct::Sample;

/// The samples of one view as f32 arrays (same order as the samples).
#[derive(Debug, Default, Clone)]
pub(crate) struct Lanes {
    /// Positions.
    pub p: [Vec<f32>; 3],
    /// Shading normals (zero for an invisible sample).
    pub ns: [Vec<f32>; 3],
    /// Geometric normals (zero for an invisible sample).
    pub ng: [Vec<f32>; 3],
    /// `n_s . v`.
    pub nv: Vec<f32>,
    /// Albedo channels.
    pub albedo: [Vec<f32>; 3],
}

/// A block of [`Lanes`]: the same fields as slices of one range of samples.
#[derive(Debug, Clone, Copy)]
pub(crate) struct LanesRef<'a> {
    pub p: [&'a [f32]; 3],
    pub ns: [&'a [f32]; 3],
    pub ng: [&'a [f32]; 3],
    pub nv: &'a [f32],
    pub albedo: [&'a [f32]; 3],
}

impl Lanes {
    /// The lanes of `samples`, reusing this value's buffers.
    pub fn fill_from(&mut self, samples: &[Sample]) {
        let n = samples.len();
        let all = self
            .p
            .iter_mut()
            .chain(&mut self.ns)
            .chain(&mut self.ng)
            .chain(std::iter::once(&mut self.nv))
            .chain(&mut self.albedo);
        for v in all {
            v.clear();
            v.reserve(n);
        }
        for s in samples {
            for c in 0..3 {
                self.p[c].push(s.position[c] as f32);
                self.ns[c].push(s.ns[c] as f32);
                self.ng[c].push(s.ng[c] as f32);
                self.albedo[c].push(s.albedo[c]);
            }
            self.nv.push(s.nv as f32);
        }
    }

    /// The lanes of the samples `range`.
    pub fn slice<'a>(&'a self, range: std::ops::Range<usize>) -> LanesRef<'a> {
        let r = range;
        let three = |v: &'a [Vec<f32>; 3]| [&v[0][r.clone()], &v[1][r.clone()], &v[2][r.clone()]];
        LanesRef {
            p: three(&self.p),
            ns: three(&self.ns),
            ng: three(&self.ng),
            nv: &self.nv[r.clone()],
            albedo: three(&self.albedo),
        }
    }
}

/// A BRDF prepared for lane evaluation.
#[derive(Debug, Clone)]
pub(crate) enum BrdfLanes {
    /// `pi f_r = albedo`.
    Lambert,
    /// `pi f_r = albedo + ks (e + 2) / 2 max(0, r.v)^e` (lobe 0 for `r.v <= rv_min`).
    Phong {
        ks: [f32; 3],
        /// The exponent (clamped to [0, MAX_EXPONENT]).
        e: f32,
        /// `(e + 2) / 2`.
        norm: f32,
        /// Lobe taken as 0 at or below this `r.v` (under [`LOBE_CUTOFF`]).
        rv_min: f32,
        /// The exponent when it is a whole number in 1..=64, else 0 (`powf`).
        int_exp: u32,
    },
    /// `pi f_r = albedo + sum rho pi max(0, cxy (l.v - nv nl) + cz nv nl)^n`.
    Lafortune {
        /// `(rho, cxy, cz, n)` per lobe.
        lobes: Vec<([f32; 3], f32, f32, f32)>,
    },
}

/// A BRDF evaluated over lanes: `out[c][j] = vis[j] * pi f_r(albedo_j) * min(n.l, 1)` where
/// `n.l = nl[j] > 0`, else 0 ([`BrdfLanes::shade`] is the reference implementation).
pub(crate) trait LaneBrdf: Sync {
    /// See the trait.
    #[allow(clippy::too_many_arguments)]
    fn shade_lanes(
        &self,
        s: &LanesRef<'_>,
        nl: &[f32],
        lv: f32,
        vis: &[f32],
        scratch: &mut ShadeScratch,
        out: [&mut [f32]; 3],
    );
}

impl LaneBrdf for BrdfLanes {
    fn shade_lanes(
        &self,
        s: &LanesRef<'_>,
        nl: &[f32],
        lv: f32,
        vis: &[f32],
        scratch: &mut ShadeScratch,
        out: [&mut [f32]; 3],
    ) {
        self.shade(s, nl, lv, vis, scratch, out);
    }
}

/// The BRDFs with a single fused loop (one pass over the lanes per light).
#[derive(Debug, Clone, Copy)]
pub(crate) enum FusedBrdf {
    /// Lambert.
    Lambert,
    /// Phong with a whole exponent in 1..=64.
    Phong(PhongInt),
}

/// Lambert in one loop.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Lambert;

/// The cosine factor `vis * clamp(n.l, 0, 1)` as plain selects (vector min/max).
#[inline(always)]
fn cosine_weight(nl: f32, vis: f32) -> f32 {
    let c = if nl > 1.0 { 1.0 } else { nl };
    if c > 0.0 { c * vis } else { 0.0 }
}

impl LaneBrdf for Lambert {
    fn shade_lanes(
        &self,
        s: &LanesRef<'_>,
        nl: &[f32],
        _lv: f32,
        vis: &[f32],
        _scratch: &mut ShadeScratch,
        out: [&mut [f32]; 3],
    ) {
        let [o0, o1, o2] = out;
        let [a0, a1, a2] = s.albedo;
        lambert_loop(nl, vis, a0, a1, a2, o0, o1, o2);
    }
}

/// The Lambert loop. Every slice is its own argument, so the compiler knows they do not
/// alias (slices loaded from a struct or array carry no such guarantee, and the loop then
/// stays scalar).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn lambert_loop(
    nl: &[f32],
    vis: &[f32],
    a0: &[f32],
    a1: &[f32],
    a2: &[f32],
    o0: &mut [f32],
    o1: &mut [f32],
    o2: &mut [f32],
) {
    let n = nl
        .len()
        .min(vis.len())
        .min(o0.len())
        .min(o1.len())
        .min(o2.len());
    let n = n.min(a0.len()).min(a1.len()).min(a2.len());
    for j in 0..n {
        let w = cosine_weight(nl[j], vis[j]);
        o0[j] = a0[j] * w;
        o1[j] = a1[j] * w;
        o2[j] = a2[j] * w;
    }
}

/// Phong with a whole exponent `k` in 1..=64 in one loop: `r.v^k` by repeated squaring
/// unrolled to the `top` squarings `k` needs (so no power below the lobe cutoff is formed:
/// no denormals), the bits of `k` applied as selects.
#[derive(Debug, Clone, Copy)]
pub(crate) struct PhongInt {
    ks: [f32; 3],
    norm: f32,
    rv_min: f32,
    k: u32,
}

impl PhongInt {
    #[inline(always)]
    fn run<const TOP: u32>(
        &self,
        s: &LanesRef<'_>,
        nl: &[f32],
        lv: f32,
        vis: &[f32],
        out: [&mut [f32]; 3],
    ) {
        let [o0, o1, o2] = out;
        let [a0, a1, a2] = s.albedo;
        phong_loop::<TOP>(self, lv, nl, vis, s.nv, a0, a1, a2, o0, o1, o2);
    }
}

/// The Phong loop (slices as separate arguments, as in [`lambert_loop`]).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn phong_loop<const TOP: u32>(
    ph: &PhongInt,
    lv: f32,
    nl: &[f32],
    vis: &[f32],
    nv: &[f32],
    a0: &[f32],
    a1: &[f32],
    a2: &[f32],
    o0: &mut [f32],
    o1: &mut [f32],
    o2: &mut [f32],
) {
    let n = nl
        .len()
        .min(vis.len())
        .min(o0.len())
        .min(o1.len())
        .min(o2.len());
    let n = n.min(a0.len()).min(a1.len()).min(a2.len()).min(nv.len());
    let (k, norm, rv_min, ks) = (ph.k, ph.norm, ph.rv_min, ph.ks);
    // The bits of k as per-squaring factors of the lanes' selects.
    let bits: [bool; 7] = std::array::from_fn(|i| (k >> i) & 1 == 1);
    let max = MAX_LOBE as f32;
    for j in 0..n {
        let x = nl[j];
        let w = cosine_weight(x, vis[j]);
        let t = 2.0 * x * nv[j] - lv;
        let t = if t > 1.0 { 1.0 } else { t };
        let rv = if t > rv_min { t } else { 0.0 };
        let mut b = rv;
        let mut p = if bits[0] { b } else { 1.0 };
        for bit in &bits[1..=TOP as usize] {
            b *= b;
            p *= if *bit { b } else { 1.0 };
        }
        let lobe = norm * p;
        let lobe = if lobe > max { max } else { lobe };
        o0[j] = (a0[j] + ks[0] * lobe) * w;
        o1[j] = (a1[j] + ks[1] * lobe) * w;
        o2[j] = (a2[j] + ks[2] * lobe) * w;
    }
}

impl LaneBrdf for PhongInt {
    fn shade_lanes(
        &self,
        s: &LanesRef<'_>,
        nl: &[f32],
        lv: f32,
        vis: &[f32],
        _scratch: &mut ShadeScratch,
        out: [&mut [f32]; 3],
    ) {
        match 31 - self.k.max(1).leading_zeros() {
            0 => self.run::<0>(s, nl, lv, vis, out),
            1 => self.run::<1>(s, nl, lv, vis, out),
            2 => self.run::<2>(s, nl, lv, vis, out),
            3 => self.run::<3>(s, nl, lv, vis, out),
            4 => self.run::<4>(s, nl, lv, vis, out),
            5 => self.run::<5>(s, nl, lv, vis, out),
            _ => self.run::<6>(s, nl, lv, vis, out),
        }
    }
}

/// Per-task scratch of [`BrdfLanes::shade`].
#[derive(Debug, Default)]
pub(crate) struct ShadeScratch {
    a: Vec<f32>,
    b: Vec<f32>,
    c: Vec<f32>,
}

impl BrdfLanes {
    /// The single-loop form of this BRDF, if it has one.
    pub fn fused(&self) -> Option<FusedBrdf> {
        match *self {
            Self::Lambert => Some(FusedBrdf::Lambert),
            Self::Phong {
                ks,
                norm,
                rv_min,
                int_exp,
                ..
            } if (1..=64).contains(&int_exp) => Some(FusedBrdf::Phong(PhongInt {
                ks,
                norm,
                rv_min,
                k: int_exp,
            })),
            _ => None,
        }
    }

    /// Prepares `brdf` (the parameters are those of [`crate::brdf::Shader::new`]).
    pub fn new(brdf: &Brdf) -> Self {
        match brdf {
            Brdf::Lambert => Self::Lambert,
            Brdf::Phong { ks, exponent } => {
                let e = f64::from(exponent.clamp(0.0, MAX_EXPONENT));
                let rv_min = if e > 0.0 {
                    (LOBE_CUTOFF / ((e + 2.0) * 0.5)).powf(1.0 / e)
                } else {
                    0.0
                };
                let int_exp = if e.fract() == 0.0 && (1.0..=64.0).contains(&e) {
                    e as u32
                } else {
                    0
                };
                Self::Phong {
                    ks: *ks,
                    e: e as f32,
                    norm: ((e + 2.0) * 0.5) as f32,
                    rv_min: rv_min as f32,
                    int_exp,
                }
            }
            Brdf::Lafortune { lobes } => Self::Lafortune {
                lobes: lobes
                    .iter()
                    .map(|l| (l.rho, l.cxy, l.cz, l.n.clamp(0.0, MAX_EXPONENT)))
                    .collect(),
            },
        }
    }

    /// `out[c][j] = vis[j] * pi f_r(albedo_j) * min(n.l, 1)` where `n.l > 0`, else 0, for
    /// the lanes `s` under a light with `n.l = nl[j]` and `l.v = lv`. `vis[j]` is 1 (lit) or
    /// 0 (shadowed); entries with `nl[j] <= 0` give 0 whatever `vis[j]` holds.
    #[allow(clippy::too_many_arguments)]
    pub fn shade(
        &self,
        s: &LanesRef<'_>,
        nl: &[f32],
        lv: f32,
        vis: &[f32],
        scratch: &mut ShadeScratch,
        out: [&mut [f32]; 3],
    ) {
        let n = nl.len();
        // w = vis * clamp(n.l, 0, 1): the cosine factor, 0 where unlit or facing away.
        scratch.a.resize(n, 0.0);
        let w = &mut scratch.a;
        for ((w, &x), &v) in w.iter_mut().zip(nl).zip(vis) {
            // Plain selects, not f32::min/clamp, so the loop vectorizes.
            let c = if x > 1.0 { 1.0 } else { x };
            *w = if c > 0.0 { c * v } else { 0.0 };
        }
        let [o0, o1, o2] = out;
        match self {
            Self::Lambert => {
                for (c, o) in [o0, o1, o2].into_iter().enumerate() {
                    for ((o, &a), &w) in o.iter_mut().zip(s.albedo[c]).zip(w.iter()) {
                        *o = a * w;
                    }
                }
            }
            Self::Phong {
                ks,
                e,
                norm,
                rv_min,
                int_exp,
            } => {
                // rv = r.v clamped, 0 under the cutoff (so no denormals in the powers).
                scratch.b.resize(n, 0.0);
                let rv = &mut scratch.b;
                for ((r, &x), &v) in rv.iter_mut().zip(nl).zip(s.nv) {
                    let t = 2.0 * x * v - lv;
                    let t = if t > 1.0 { 1.0 } else { t };
                    *r = if t > *rv_min { t } else { 0.0 };
                }
                scratch.c.resize(n, 0.0);
                let lobe = &mut scratch.c;
                if *int_exp > 0 {
                    pow_int_lanes(rv, *int_exp, lobe);
                } else {
                    for (p, &r) in lobe.iter_mut().zip(rv.iter()) {
                        *p = if r > 0.0 { r.powf(*e) } else { 0.0 };
                    }
                }
                let max = MAX_LOBE as f32;
                for p in lobe.iter_mut() {
                    let q = *norm * *p;
                    *p = if q > max { max } else { q };
                }
                for (c, o) in [o0, o1, o2].into_iter().enumerate() {
                    let k = ks[c];
                    for (((o, &a), &p), &w) in
                        o.iter_mut().zip(s.albedo[c]).zip(lobe.iter()).zip(w.iter())
                    {
                        *o = (a + k * p) * w;
                    }
                }
            }
            Self::Lafortune { lobes } => {
                let mut out = [o0, o1, o2];
                for (c, o) in out.iter_mut().enumerate() {
                    o.copy_from_slice(s.albedo[c]);
                }
                scratch.b.resize(n, 0.0);
                let term = &mut scratch.b;
                let max = MAX_LOBE as f32;
                for &(rho, cxy, cz, e) in lobes {
                    for ((t, &x), &v) in term.iter_mut().zip(nl).zip(s.nv) {
                        let normal = v * x;
                        let base = cxy * (lv - normal) + cz * normal;
                        *t = if base > 0.0 {
                            (std::f32::consts::PI * base.powf(e)).min(max)
                        } else {
                            0.0
                        };
                    }
                    for (c, o) in out.iter_mut().enumerate() {
                        for (o, &t) in o.iter_mut().zip(term.iter()) {
                            *o += rho[c] * t;
                        }
                    }
                }
                for o in out {
                    for (o, &w) in o.iter_mut().zip(w.iter()) {
                        *o *= w;
                    }
                }
            }
        }
    }
}

/// `out[j] = x[j]^k` (k >= 1) by repeated squaring, one vector loop per step of the
/// (lane-independent) squaring sequence of `k`.
fn pow_int_lanes(x: &mut [f32], mut k: u32, out: &mut [f32]) {
    out.fill(1.0);
    loop {
        if k & 1 == 1 {
            for (o, &b) in out.iter_mut().zip(x.iter()) {
                *o *= b;
            }
        }
        k >>= 1;
        if k == 0 {
            return;
        }
        for b in x.iter_mut() {
            *b *= *b;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Lanes of samples with the given n·v and albedo (everything else `Sample::NONE`).
    fn lanes_of(nv: &[f64], albedo: &[[f32; 3]]) -> Lanes {
        let samples: Vec<Sample> = nv
            .iter()
            .zip(albedo)
            .map(|(&nv, &albedo)| Sample {
                nv,
                albedo,
                ..Sample::NONE
            })
            .collect();
        let mut lanes = Lanes::default();
        lanes.fill_from(&samples);
        lanes
    }
    use crate::brdf::Shader;
    use btf_meso::LafortuneLobe;

    /// The lanes agree with the f64 shader within f32 rounding on random dot products.
    #[test]
    fn lanes_equal_the_f64_shader() {
        let brdfs = [
            Brdf::Lambert,
            Brdf::Phong {
                ks: [0.25, 0.5, 0.125],
                exponent: 40.0,
            },
            Brdf::Phong {
                ks: [0.3; 3],
                exponent: 12.5,
            },
            Brdf::Phong {
                ks: [0.3; 3],
                exponent: 0.0,
            },
            Brdf::Lafortune {
                lobes: vec![
                    LafortuneLobe {
                        rho: [0.2, 0.3, 0.4],
                        cxy: -0.9,
                        cz: 0.8,
                        n: 20.0,
                    },
                    LafortuneLobe {
                        rho: [0.1; 3],
                        cxy: 0.5,
                        cz: 0.5,
                        n: 3.5,
                    },
                ],
            },
        ];
        let mut seed = 7u64;
        let mut rnd = move || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        let n = 4000;
        let nl: Vec<f64> = (0..n).map(|_| 1.2 * rnd() - 0.1).collect();
        let nv: Vec<f64> = (0..n).map(|_| rnd()).collect();
        let albedo: Vec<[f32; 3]> = (0..n)
            .map(|_| [rnd() as f32, rnd() as f32, rnd() as f32])
            .collect();
        let vis: Vec<f32> = (0..n).map(|j| if j % 7 == 3 { 0.0 } else { 1.0 }).collect();
        let lanes = lanes_of(&nv, &albedo);
        let s = lanes.slice(0..n);
        let nl32: Vec<f32> = nl.iter().map(|&x| x as f32).collect();
        let mut compared = 0;
        let mut fused_checked = 0;
        for brdf in &brdfs {
            let f = BrdfLanes::new(brdf);
            let shader = Shader::new(brdf);
            for lv in [-0.3, 0.2, 0.9] {
                let mut out = [vec![0.0; n], vec![0.0; n], vec![0.0; n]];
                let [a, b, c] = &mut out;
                let mut scratch = ShadeScratch::default();
                f.shade(&s, &nl32, lv as f32, &vis, &mut scratch, [a, b, c]);
                // The fused single-loop form gives the same values as the passes.
                if let Some(fused) = f.fused() {
                    let mut one = [vec![0.0; n], vec![0.0; n], vec![0.0; n]];
                    let [x, y, z] = &mut one;
                    match fused {
                        FusedBrdf::Lambert => {
                            Lambert.shade_lanes(&s, &nl32, lv as f32, &vis, &mut scratch, [x, y, z])
                        }
                        FusedBrdf::Phong(p) => {
                            p.shade_lanes(&s, &nl32, lv as f32, &vis, &mut scratch, [x, y, z])
                        }
                    }
                    for ch in 0..3 {
                        for j in 0..n {
                            let (u, w) = (one[ch][j], out[ch][j]);
                            assert!((u - w).abs() <= 1e-6 * w.abs().max(1e-3), "{u} vs {w}");
                        }
                    }
                    fused_checked += 1;
                }
                for j in 0..n {
                    let want = shader.value(albedo[j], f64::from(nl32[j]), nv[j], lv);
                    for ch in 0..3 {
                        let want = want[ch] * vis[j];
                        let got = out[ch][j];
                        assert!(got.is_finite());
                        let tol = 2e-5 * want.abs().max(1e-3);
                        assert!(
                            (got - want).abs() <= tol,
                            "{brdf:?} lv {lv} j {j}: {got} vs {want}"
                        );
                        compared += usize::from(want > 0.0);
                    }
                }
            }
        }
        assert!(compared > 20_000, "{compared}");
        // Lambert and Phong 40 (whole exponent) have a fused form; 12.5 and 0 do not.
        assert_eq!(fused_checked, 6);
    }

    /// The lanes' inline copy of normalized Phong (fused and pass forms) equals btf-core's one
    /// function within f32 rounding plus the lobe cutoff.
    #[test]
    fn lanes_equal_the_core_phong() {
        let mut rng = btf_core::rng::SplitMix64::new(3);
        let n = 3000;
        let nl: Vec<f32> = (0..n).map(|_| rng.range(-0.1, 1.05) as f32).collect();
        let nv: Vec<f64> = (0..n).map(|_| rng.uniform()).collect();
        let albedo: Vec<[f32; 3]> = (0..n)
            .map(|_| [0.0; 3].map(|_: f32| rng.uniform() as f32))
            .collect();
        let lanes = lanes_of(&nv, &albedo);
        let s = lanes.slice(0..n);
        let vis = vec![1.0f32; n];
        let mut checked = 0;
        for (ks, e) in [
            ([0.0f32; 3], 1.0f32),
            ([0.25, 0.5, 0.125], 40.0),
            ([0.3; 3], 12.5),
        ] {
            let brdf = Brdf::Phong { ks, exponent: e };
            let passes = BrdfLanes::new(&brdf);
            for lv in [-0.3f32, 0.2, 0.9] {
                let mut forms = vec![[vec![0.0; n], vec![0.0; n], vec![0.0; n]]];
                let mut scratch = ShadeScratch::default();
                let [a, b, c] = &mut forms[0];
                passes.shade(&s, &nl, lv, &vis, &mut scratch, [a, b, c]);
                if let Some(FusedBrdf::Phong(p)) = passes.fused() {
                    forms.push([vec![0.0; n], vec![0.0; n], vec![0.0; n]]);
                    let [a, b, c] = &mut forms[1];
                    p.shade_lanes(&s, &nl, lv, &vis, &mut scratch, [a, b, c]);
                }
                for out in &forms {
                    for j in 0..n {
                        let want = btf_core::brdf::phong(
                            albedo[j].map(f64::from),
                            ks.map(f64::from),
                            f64::from(e),
                            f64::from(nl[j]),
                            f64::from(nv[j] as f32),
                            f64::from(lv),
                        );
                        for ch in 0..3 {
                            let (got, want) = (f64::from(out[ch][j]), want[ch]);
                            let tol = 2e-5 * want.abs().max(1e-3) + LOBE_CUTOFF;
                            assert!(
                                (got - want).abs() <= tol,
                                "{ks:?} {e} {lv} {j}: {got} vs {want}"
                            );
                        }
                    }
                    checked += 1;
                }
            }
        }
        // Passes for all three, the fused loop for the whole exponents 1 and 40.
        assert_eq!(checked, 9 + 6);
    }

    #[test]
    fn integer_powers_by_squaring_match_powi() {
        for k in 1..=64u32 {
            let mut x: Vec<f32> = (0..17).map(|j| 0.5 + j as f32 / 34.0).collect();
            let want: Vec<f32> = x.iter().map(|b| b.powi(k as i32)).collect();
            let mut out = vec![0.0; x.len()];
            pow_int_lanes(&mut x, k, &mut out);
            for (g, w) in out.iter().zip(&want) {
                assert!((g - w).abs() <= 1e-5 * w, "k {k}: {g} vs {w}");
            }
        }
    }
}
