//! Deterministic pseudo-random numbers and periodic value noise.
//!
//! Everything here is a pure function of its inputs and a seed, so a model built twice with the
//! same seed is bit-identical. Noise is periodic in x and y with an integer lattice period, so
//! the tile repeats seamlessly.

use btf_core::rng::mix64;
use btf_core::rng::{SplitMix64, unit_f64};

/// A small seeded generator (a [`SplitMix64`] stream).
#[derive(Debug, Clone)]
pub(crate) struct Rng(SplitMix64);

impl Rng {
    /// A generator for `seed`, decorrelated per `stream` (e.g. one stream per model).
    pub(crate) fn new(seed: u64, stream: u64) -> Self {
        Rng(SplitMix64::new(mix64(
            seed ^ mix64(stream.wrapping_add(0x5EED)),
        )))
    }

    /// A uniform number in [0, 1).
    pub(crate) fn unit(&mut self) -> f64 {
        self.0.uniform()
    }

    /// A uniform number in [a, b).
    pub(crate) fn range(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * self.unit()
    }

    /// A uniform number in [-1, 1).
    pub(crate) fn signed(&mut self) -> f64 {
        2.0 * self.unit() - 1.0
    }
}

/// Hash of three lattice coordinates and a seed, uniform in [0, 1).
pub(crate) fn hash_unit(a: i64, b: i64, c: i64, seed: u64) -> f64 {
    let mut h = mix64(seed ^ 0xA076_1D64_78BD_642F);
    h = mix64(h ^ (a as u64).wrapping_mul(0xE703_7ED1_A0B4_28DB));
    h = mix64(h ^ (b as u64).wrapping_mul(0x8EBC_6AF0_9C88_C6E3));
    h = mix64(h ^ (c as u64).wrapping_mul(0x5899_65CC_7537_4CC3));
    unit_f64(h)
}

/// Quintic fade `6t^5 - 15t^4 + 10t^3` (C2 at lattice points).
fn fade(t: f64) -> f64 {
    t * t * t * (t * (t * 6.0 - 15.0) + 10.0)
}

/// Value noise in [0, 1] at (x, y, z), periodic in x and y with period 1 when `cells` lattice
/// cells span the unit tile; z uses the same lattice spacing and is not periodic.
///
/// The corner values are [`hash_unit`] of the lattice points; the hash chain is shared
/// between the corners (one mix per distinct x, (x, y) and (x, y, z) prefix: 15 mixes
/// instead of 32), with bit-identical results.
// The loops run in hash-chain order (x, y, z) and fill `corner[z][y][x]`.
#[allow(clippy::needless_range_loop)]
pub(crate) fn value_noise3(p: [f64; 3], cells: u32, seed: u64) -> f64 {
    let n = cells.max(1) as i64;
    let s = [p[0] * n as f64, p[1] * n as f64, p[2] * n as f64];
    let i = s.map(|c| c.floor());
    let f = [fade(s[0] - i[0]), fade(s[1] - i[1]), fade(s[2] - i[2])];
    let (ix, iy, iz) = (i[0] as i64, i[1] as i64, i[2] as i64);
    let h0 = mix64(seed ^ 0xA076_1D64_78BD_642F);
    // corner[dz][dy][dx]
    let mut corner = [[[0.0f64; 2]; 2]; 2];
    for dx in 0..2 {
        let a = (ix + dx as i64).rem_euclid(n);
        let h1 = mix64(h0 ^ (a as u64).wrapping_mul(0xE703_7ED1_A0B4_28DB));
        for dy in 0..2 {
            let b = (iy + dy as i64).rem_euclid(n);
            let h2 = mix64(h1 ^ (b as u64).wrapping_mul(0x8EBC_6AF0_9C88_C6E3));
            for dz in 0..2 {
                let c = iz + dz as i64;
                corner[dz][dy][dx] =
                    unit_f64(mix64(h2 ^ (c as u64).wrapping_mul(0x5899_65CC_7537_4CC3)));
            }
        }
    }
    trilinear(f, |dx, dy, dz| corner[dz][dy][dx])
}

/// The lattice values of [`value_noise3`] for one `cells` and seed over a range of lattice
/// z (periodic in x and y, so `cells² × nz` values): noise at points inside the range reads
/// its 8 corners instead of hashing them (bit-identical), others fall back to hashing.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct NoiseTable {
    cells: u32,
    seed: u64,
    iz0: i64,
    nz: i64,
    values: Vec<f64>,
}

/// Largest table of [`NoiseTable::new`] (values; 32 MiB of f64).
const MAX_TABLE: i64 = 1 << 22;

impl NoiseTable {
    /// The table for points with `z` in `[zmin, zmax]`, or `None` when it would hold more
    /// than [`MAX_TABLE`] values (or the range is not finite).
    pub(crate) fn new(cells: u32, seed: u64, zmin: f64, zmax: f64) -> Option<Self> {
        let n = cells.max(1) as i64;
        if !(zmin.is_finite() && zmax.is_finite() && zmin <= zmax) {
            return None;
        }
        let iz0 = (zmin * n as f64).floor() as i64;
        let iz1 = (zmax * n as f64).floor() as i64 + 1;
        let nz = iz1 - iz0 + 1;
        if nz.saturating_mul(n * n) > MAX_TABLE {
            return None;
        }
        let mut values = Vec::with_capacity((nz * n * n) as usize);
        for iz in iz0..=iz1 {
            for iy in 0..n {
                for ix in 0..n {
                    values.push(hash_unit(ix, iy, iz, seed));
                }
            }
        }
        Some(Self {
            cells,
            seed,
            iz0,
            nz,
            values,
        })
    }

    /// [`value_noise3`]`(p, cells, seed)`.
    pub(crate) fn value(&self, p: [f64; 3]) -> f64 {
        let n = self.cells.max(1) as i64;
        let s = [p[0] * n as f64, p[1] * n as f64, p[2] * n as f64];
        let i = s.map(|c| c.floor());
        let (ix, iy, iz) = (i[0] as i64, i[1] as i64, i[2] as i64);
        let kz = iz - self.iz0;
        if !(0..self.nz - 1).contains(&kz) {
            return value_noise3(p, self.cells, self.seed);
        }
        let f = [fade(s[0] - i[0]), fade(s[1] - i[1]), fade(s[2] - i[2])];
        let x = [ix.rem_euclid(n), (ix + 1).rem_euclid(n)];
        let y = [iy.rem_euclid(n), (iy + 1).rem_euclid(n)];
        trilinear(f, |dx, dy, dz| {
            self.values[(((kz + dz as i64) * n + y[dy]) * n + x[dx]) as usize]
        })
    }
}

/// The octave tables of [`fbm3`]`(p, cells, octaves, seed)` over a z range (`None` where a
/// table would be too large).
pub(crate) fn fbm3_tables(
    cells: u32,
    octaves: u32,
    seed: u64,
    zmin: f64,
    zmax: f64,
) -> Option<Vec<NoiseTable>> {
    let mut c = cells.max(1);
    let mut out = Vec::new();
    for o in 0..octaves.max(1) {
        out.push(NoiseTable::new(
            c,
            seed.wrapping_add(o as u64 * 0x9E37),
            zmin,
            zmax,
        )?);
        c = c.saturating_mul(2);
    }
    Some(out)
}

/// [`fbm3`] from its octave tables ([`fbm3_tables`]): bit-identical.
pub(crate) fn fbm3_table(p: [f64; 3], tables: &[NoiseTable]) -> f64 {
    let (mut sum, mut amp, mut norm) = (0.0, 1.0, 0.0);
    for t in tables {
        sum += amp * t.value(p);
        norm += amp;
        amp *= 0.5;
    }
    sum / norm
}

/// The original per-corner evaluation of [`value_noise3`] (the test oracle).
#[cfg(test)]
fn value_noise3_per_corner(p: [f64; 3], cells: u32, seed: u64) -> f64 {
    let n = cells.max(1) as i64;
    let s = [p[0] * n as f64, p[1] * n as f64, p[2] * n as f64];
    let i = s.map(|c| c.floor());
    let f = [fade(s[0] - i[0]), fade(s[1] - i[1]), fade(s[2] - i[2])];
    let (ix, iy, iz) = (i[0] as i64, i[1] as i64, i[2] as i64);
    trilinear(f, |dx, dy, dz| {
        let d = |k: usize| k as i64;
        hash_unit(
            (ix + d(dx)).rem_euclid(n),
            (iy + d(dy)).rem_euclid(n),
            iz + d(dz),
            seed,
        )
    })
}

/// Trilinear interpolation at the (faded) fractions `f` of the cell corner values
/// `v(dx, dy, dz)`, each offset 0 or 1: x first, then y, then z.
#[inline]
fn trilinear(f: [f64; 3], v: impl Fn(usize, usize, usize) -> f64) -> f64 {
    let lerp = |a: f64, b: f64, t: f64| a + (b - a) * t;
    let x00 = lerp(v(0, 0, 0), v(1, 0, 0), f[0]);
    let x10 = lerp(v(0, 1, 0), v(1, 1, 0), f[0]);
    let x01 = lerp(v(0, 0, 1), v(1, 0, 1), f[0]);
    let x11 = lerp(v(0, 1, 1), v(1, 1, 1), f[0]);
    lerp(lerp(x00, x10, f[1]), lerp(x01, x11, f[1]), f[2])
}

/// Fractal sum of `octaves` value-noise octaves (doubling frequency, halving amplitude),
/// normalized to [0, 1]; periodic like [`value_noise3`].
pub(crate) fn fbm3(p: [f64; 3], cells: u32, octaves: u32, seed: u64) -> f64 {
    let (mut sum, mut amp, mut norm) = (0.0, 1.0, 0.0);
    let mut c = cells.max(1);
    for o in 0..octaves.max(1) {
        sum += amp * value_noise3(p, c, seed.wrapping_add(o as u64 * 0x9E37));
        norm += amp;
        amp *= 0.5;
        c = c.saturating_mul(2);
    }
    sum / norm
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rng_is_deterministic_and_in_range() {
        let mut a = Rng::new(7, 1);
        let mut b = Rng::new(7, 1);
        let mut c = Rng::new(8, 1);
        let va: Vec<f64> = (0..100).map(|_| a.unit()).collect();
        let vb: Vec<f64> = (0..100).map(|_| b.unit()).collect();
        let vc: Vec<f64> = (0..100).map(|_| c.unit()).collect();
        assert_eq!(va, vb);
        assert_ne!(va, vc);
        assert!(va.iter().all(|&x| (0.0..1.0).contains(&x)));
        let mean = va.iter().sum::<f64>() / 100.0;
        assert!((mean - 0.5).abs() < 0.1, "mean {mean}");
    }

    #[test]
    fn shared_hash_chain_is_bit_identical_to_per_corner_hashing() {
        let mut r = Rng::new(3, 9);
        for k in 0..5000 {
            let p = [r.range(-2.0, 3.0), r.range(-2.0, 3.0), r.range(-1.0, 1.0)];
            let cells = 1 + (k % 37) as u32;
            let seed = k as u64 * 0x9E37;
            assert_eq!(
                value_noise3(p, cells, seed).to_bits(),
                value_noise3_per_corner(p, cells, seed).to_bits(),
                "p {p:?} cells {cells}"
            );
        }
    }

    #[test]
    fn noise_tables_are_bit_identical_inside_and_outside_their_range() {
        let mut r = Rng::new(4, 2);
        for (cells, octaves) in [(1, 1), (16, 2), (7, 3)] {
            let tables = fbm3_tables(cells, octaves, 99, -0.1, 0.35).unwrap();
            for _ in 0..4000 {
                // z beyond the range too (hashing fallback).
                let p = [r.range(-1.5, 2.5), r.range(-1.5, 2.5), r.range(-0.4, 0.7)];
                assert_eq!(
                    fbm3_table(p, &tables).to_bits(),
                    fbm3(p, cells, octaves, 99).to_bits(),
                    "p {p:?} cells {cells}"
                );
            }
        }
        assert!(NoiseTable::new(4096, 1, 0.0, 1.0).is_none());
        assert!(NoiseTable::new(4, 1, 0.0, f64::NAN).is_none());
    }

    #[test]
    fn noise_is_periodic_in_x_and_y() {
        for k in 0..20 {
            let p = [0.037 * k as f64, 0.71 - 0.029 * k as f64, 0.05];
            let a = fbm3(p, 5, 3, 11);
            let b = fbm3([p[0] + 1.0, p[1] - 2.0, p[2]], 5, 3, 11);
            assert!((a - b).abs() < 1e-12, "{a} vs {b}");
            assert!((0.0..=1.0).contains(&a));
        }
    }
}
