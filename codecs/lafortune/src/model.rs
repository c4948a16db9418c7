//! The per-texel Lafortune model (Lafortune et al. 1997 lobes, as McAllister et al. 2002 fit them
//! per texel) as a reflectance factor (DESIGN §3), and its evaluation.
//!
//! `value_c(v, l) = l.z · (ρ_d,c + Σ_k ρ_k,c · max(0, Cxy_k (v.x l.x + v.y l.y) + Cz_k v.z l.z)^n_k)`
//!
//! Normalization (the lobe amplitude ρ_k and the length of C_k are redundant):
//! `max(|Cxy|, |Cz|) = 1`, so the lobe base never exceeds 1 for unit directions and ρ_k is the
//! lobe's peak value (Cxy = −1, Cz = 1 is the mirror lobe, whose base is 1 at every mirror pair).

use btf_core::Direction;

/// One lobe: RGB amplitude and shape (shared by the channels).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Lobe {
    /// RGB amplitude ρ_k (≥ 0).
    pub rho: [f32; 3],
    /// Coefficient of `v.x l.x + v.y l.y`, in [−1, 1].
    pub cxy: f32,
    /// Coefficient of `v.z l.z`, in [−1, 1].
    pub cz: f32,
    /// Exponent n_k, in [1, exponent_max].
    pub n: f32,
}

/// The model of one texel (or of one texel in one view): diffuse RGB plus lobes.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TexelModel {
    /// RGB diffuse factor ρ_d (≥ 0).
    pub diffuse: [f32; 3],
    /// The lobes (K of them; amplitude 0 for a lobe the data did not need).
    pub lobes: Vec<Lobe>,
}

/// The direction terms of one (view, light) pair that the model needs.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PairGeometry {
    /// `v.x l.x + v.y l.y`.
    pub a: f64,
    /// `v.z l.z`.
    pub b: f64,
    /// `l.z` (cosine of the light's polar angle).
    pub lz: f64,
}

impl PairGeometry {
    /// The terms of view `v` and light `l`.
    pub fn new(v: Direction, l: Direction) -> Self {
        let (v, l) = (v.to_vec(), l.to_vec());
        PairGeometry {
            a: v[0] * l[0] + v[1] * l[1],
            b: v[2] * l[2],
            lz: l[2],
        }
    }
}

/// `max(0, base)^n` with the base clamped to at most 1 (it is ≤ 1 for normalized lobes; the
/// clamp keeps rounded or damaged parameters finite).
pub fn lobe_value(cxy: f32, cz: f32, n: f32, a: f32, b: f32) -> f32 {
    let base = cxy * a + cz * b;
    if base > 0.0 {
        base.min(1.0).powf(n)
    } else {
        0.0
    }
}

impl TexelModel {
    /// All-zero parameters with `k` lobes (black; the neutral model of an undefined texel).
    pub fn zero(k: usize) -> Self {
        TexelModel {
            diffuse: [0.0; 3],
            lobes: vec![
                Lobe {
                    n: 1.0,
                    cxy: -1.0,
                    cz: 1.0,
                    ..Lobe::default()
                };
                k
            ],
        }
    }

    /// The RGB value for one (view, light) pair.
    pub fn evaluate(&self, g: &PairGeometry) -> [f32; 3] {
        if g.lz <= 0.0 {
            return [0.0; 3];
        }
        let (a, b, lz) = (g.a as f32, g.b as f32, g.lz as f32);
        let mut out = self.diffuse;
        for lobe in &self.lobes {
            let p = lobe_value(lobe.cxy, lobe.cz, lobe.n, a, b);
            for (o, r) in out.iter_mut().zip(lobe.rho) {
                *o += r * p;
            }
        }
        out.map(|x| x * lz)
    }
}
