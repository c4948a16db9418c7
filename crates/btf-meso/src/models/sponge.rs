//! The Sponge model: a porous height field, a top surface riddled with random pits.
//!
//! 280 pits with periodic (wrapped) centres, radii r = 0.015 + 0.05 U^2 (U uniform in
//! [0, 1)) and depths r (1.0 .. 1.6) capped at 0.1, each with a flat bottom and smooth walls,
//! d (1 - smoothstep(0.3, 1, dist / r)); they cover about two thirds of the tile and
//! overlap. The surface is z = 0.15 - (deepest pit at the point) + 0.015 of periodic
//! roughness (8-cell value noise, 3 octaves), so it stays in about [0.04, 0.16] (H about
//! 0.16).

use super::{ModelParams, STREAM_SPONGE, noise_material};
use crate::material::{Brdf, Material};
use crate::noise::{Rng, fbm3};
use crate::sheet::Sheet;

/// One pit of the sponge.
#[derive(Debug, Clone, PartialEq)]
pub struct Pit {
    /// Centre (x, y) in [0, 1)^2.
    pub center: [f64; 2],
    /// Radius.
    pub radius: f64,
    /// Depth below the top surface.
    pub depth: f64,
}

/// The sponge's pits and surface levels.
#[derive(Debug, Clone, PartialEq)]
pub struct SpongePattern {
    /// The pits.
    pub pits: Vec<Pit>,
    /// Height of the top surface.
    pub top: f64,
    /// Amplitude of the roughness noise.
    pub roughness: f64,
    /// Noise seed.
    pub seed: u64,
    /// Pits overlapping each cell of a `GRID` x `GRID` grid (periodic).
    cells: Vec<Vec<u32>>,
}

/// Side of the pit look-up grid (cell size 0.1 >= the largest radius).
const GRID: usize = 10;

fn smoothstep(a: f64, b: f64, x: f64) -> f64 {
    let t = ((x - a) / (b - a)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

impl SpongePattern {
    /// The Sponge model's pattern for a seed.
    pub fn new(seed: u64) -> Self {
        let mut rng = Rng::new(seed, STREAM_SPONGE);
        let pits: Vec<Pit> = (0..280)
            .map(|_| {
                let center = [rng.unit(), rng.unit()];
                let u = rng.unit();
                let radius = 0.015 + 0.05 * u * u;
                let depth = (radius * rng.range(1.0, 1.6)).min(0.1);
                Pit {
                    center,
                    radius,
                    depth,
                }
            })
            .collect();
        let mut cells = vec![Vec::new(); GRID * GRID];
        let g = GRID as f64;
        let wrap = |c: i64| c.rem_euclid(GRID as i64) as usize;
        for (k, pit) in pits.iter().enumerate() {
            let lo = pit.center.map(|c| ((c - pit.radius) * g).floor() as i64);
            let hi = pit.center.map(|c| ((c + pit.radius) * g).floor() as i64);
            for cy in lo[1]..=hi[1] {
                for cx in lo[0]..=hi[0] {
                    let c = wrap(cy) * GRID + wrap(cx);
                    if !cells[c].contains(&(k as u32)) {
                        cells[c].push(k as u32);
                    }
                }
            }
        }
        SpongePattern {
            pits,
            top: 0.15,
            roughness: 0.015,
            seed,
            cells,
        }
    }

    /// Surface height at (x, y); periodic with period 1.
    pub fn height(&self, x: f64, y: f64) -> f64 {
        let mut dig: f64 = 0.0;
        let g = GRID as f64;
        let wrap = |c: f64| ((c * g).floor() as i64).rem_euclid(GRID as i64) as usize;
        let cell = wrap(y) * GRID + wrap(x);
        for &k in &self.cells[cell] {
            let pit = &self.pits[k as usize];
            let dx = (x - pit.center[0]) - (x - pit.center[0]).round();
            let dy = (y - pit.center[1]) - (y - pit.center[1]).round();
            let q = (dx * dx + dy * dy).sqrt() / pit.radius;
            if q < 1.0 {
                dig = dig.max(pit.depth * (1.0 - smoothstep(0.3, 1.0, q)));
            }
        }
        self.top - dig + self.roughness * (fbm3([x, y, 0.0], 8, 3, self.seed) - 0.5)
    }
}

/// The Sponge height field.
pub(crate) struct SpongeSheet {
    pub(crate) pattern: SpongePattern,
}

impl Sheet for SpongeSheet {
    fn point(&self, u: f64, v: f64) -> [f64; 3] {
        [u, v, self.pattern.height(u, v)]
    }
}

/// Quasi-uniform yellow diffuse foam (5 % albedo noise).
pub(crate) fn material(params: &ModelParams) -> Material {
    let seed = params.seed ^ STREAM_SPONGE;
    noise_material([0.80, 0.66, 0.30], 0.05, 12, seed, Brdf::Lambert)
}
