//! Stretch-minimizing parameterization (Yoshizawa, Belyaev and Seidel 2004).
//!
//! "A fast and simple stretch-minimizing mesh parameterization" (SMI 2004) lowers the L2
//! geometric stretch of Sander et al. (2001) (see [`crate::distortion`]) by reweighting a
//! convex-combination map. Start from the mean value solution ([`crate::mean_value`]) with its
//! weights w_ij; at each iteration compute the stretch of every vertex of the current map,
//! `sigma(v)^2 = sum_{T ∋ v} A3d(T) L2(T)^2 / sum_{T ∋ v} A3d(T)`, divide every weight by the
//! stretch of the neighbour it points to, `w_ij <- w_ij / sigma(v_j)^eta`, and re-solve the
//! same sparse system with the same boundary. A vertex whose neighbourhood is stretched (too
//! little parameter area for its 3D area) then attracts its neighbours less, and its
//! neighbourhood grows in (s, t).
//!
//! Properties kept from the mean value map:
//! - The boundary is exactly [`crate::boundary_uv`]'s (only interior vertices move), so the
//!   crate's seam invariant holds bit for bit.
//! - The weights stay positive and the boundary convex, so every iterate is one-to-one
//!   (Tutte/Floater); each iterate is still checked for flipped and degenerate triangles with
//!   [`crate::distortion`]'s rules, and only a clean one is accepted.
//! - The result is the accepted iterate of lowest L2 stretch (the mean value map itself when
//!   none is lower). The iteration stops when L2 stops decreasing (the paper notes that it
//!   diverges after a while), decreases by less than [`StretchParams::min_improvement`], or
//!   after [`StretchParams::iterations`] re-solves.
//! - Deterministic: sequential sums in a fixed order, sequential sparse LU. The sparsity
//!   pattern and symbolic LU are computed once; an iteration refactorizes numerically.
//!
//! | parameter | default | range | meaning |
//! | --- | --- | --- | --- |
//! | `iterations` | 10 | 0..=1000 | most re-solves after the mean value map (0: the mean value map) |
//! | `exponent` | 0.5 | 0.0..=4.0 | Yoshizawa's eta in `w_ij / sigma(v_j)^eta` (larger: fewer, coarser steps) |
//! | `min_improvement` | 1e-3 | 0.0..1.0 | stop once an iteration lowers L2 by less than this fraction |

use std::fmt;
use std::str::FromStr;

use btf_meso::Mesh;

use crate::ParamError;
use crate::distortion::{DistortionReport, TriangleDistortion, summarize, triangle_distortion};
use crate::mvc::{InteriorSolver, InteriorSystem, Parameterization, weight_contributions};

/// Parameters of [`stretch_minimizing`] (see the module table).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StretchParams {
    /// Most reweighting iterations (re-solves) after the mean value map; 0 returns it.
    pub iterations: usize,
    /// Yoshizawa's exponent eta of the update `w_ij <- w_ij / sigma(v_j)^eta`.
    pub exponent: f64,
    /// Stop once an iteration lowers the L2 stretch by less than this fraction.
    pub min_improvement: f64,
}

impl Default for StretchParams {
    fn default() -> Self {
        StretchParams {
            iterations: 10,
            exponent: 0.5,
            min_improvement: 1e-3,
        }
    }
}

impl StretchParams {
    /// Largest accepted `iterations`.
    pub const MAX_ITERATIONS: usize = 1000;
    /// Largest accepted `exponent`.
    pub const MAX_EXPONENT: f64 = 4.0;

    /// Checks every parameter against its range (see the module table).
    pub fn validate(&self) -> Result<(), ParamError> {
        if self.iterations > Self::MAX_ITERATIONS {
            return Err(ParamError::InvalidStretchParam {
                name: "iterations",
                value: self.iterations as f64,
                expected: "0..=1000",
            });
        }
        if !(0.0..=Self::MAX_EXPONENT).contains(&self.exponent) {
            return Err(ParamError::InvalidStretchParam {
                name: "exponent",
                value: self.exponent,
                expected: "0.0..=4.0",
            });
        }
        if !(0.0..1.0).contains(&self.min_improvement) {
            return Err(ParamError::InvalidStretchParam {
                name: "min_improvement",
                value: self.min_improvement,
                expected: "0.0..1.0",
            });
        }
        Ok(())
    }
}

/// Why [`stretch_minimizing_report`] stopped iterating.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StretchStop {
    /// The mesh has no interior vertex, `iterations` is 0, or the mean value map itself has a
    /// flipped or degenerate triangle: nothing to iterate.
    NotIterated,
    /// An iteration did not lower the L2 stretch (the reweighting started to diverge).
    Increased,
    /// An iteration lowered the L2 stretch by less than `min_improvement`.
    Converged,
    /// An iterate had a flipped or degenerate triangle (rounding at extreme weights).
    Flipped,
    /// The sparse solve of an iterate failed or gave a non-finite coordinate.
    SolveFailed,
    /// `iterations` re-solves were done.
    MaxIterations,
}

impl fmt::Display for StretchStop {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            StretchStop::NotIterated => "not iterated",
            StretchStop::Increased => "L2 stretch stopped decreasing",
            StretchStop::Converged => "converged",
            StretchStop::Flipped => "an iterate had a flipped or degenerate triangle",
            StretchStop::SolveFailed => "an iterate's sparse solve failed",
            StretchStop::MaxIterations => "iteration limit reached",
        })
    }
}

/// The outcome of [`stretch_minimizing_report`].
#[derive(Debug, Clone, PartialEq)]
pub struct StretchResult {
    /// The parameterization of lowest L2 stretch among the accepted iterates.
    pub param: Parameterization,
    /// Its distortion report.
    pub report: DistortionReport,
    /// Normalized L2 stretch of every accepted iterate: entry 0 is the mean value map, entry k
    /// the k-th re-solve (an iterate rejected for flips or a failed solve is not listed).
    pub l2_history: Vec<f64>,
    /// Index into `l2_history` of the returned iterate (0: the mean value map).
    pub best_iteration: usize,
    /// Number of re-solves done (including a rejected last one).
    pub iterations_used: usize,
    /// Why the iteration stopped.
    pub stop: StretchStop,
}

/// Stretch-minimizing parameterization of a tile onto the unit square (Yoshizawa, Belyaev and
/// Seidel 2004, from the mean value map): see the module documentation.
///
/// Errors: those of [`crate::mean_value`] and [`StretchParams::validate`].
pub fn stretch_minimizing(
    mesh: &Mesh,
    params: &StretchParams,
) -> Result<Parameterization, ParamError> {
    stretch_minimizing_report(mesh, params).map(|r| r.param)
}

/// [`stretch_minimizing`] with the L2 history of the iterations and the stop reason.
pub fn stretch_minimizing_report(
    mesh: &Mesh,
    params: &StretchParams,
) -> Result<StretchResult, ParamError> {
    params.validate()?;
    let system = InteriorSystem::new(mesh)?;
    if system.interior.is_empty() {
        let param = Parameterization {
            uv: system.uv_fixed,
        };
        let report = summarize(&triangle_distortion(mesh, &param));
        return Ok(StretchResult {
            param,
            report,
            l2_history: vec![report.l2_stretch],
            best_iteration: 0,
            iterations_used: 0,
            stop: StretchStop::NotIterated,
        });
    }
    let mut weights = weight_contributions(mesh)?;
    let mut solver = InteriorSolver::new(&system, &weights)?;
    // The mean value map, bit-identical to `mean_value`.
    let mvc = solver.solve(&system, &weights)?;
    let mut per = triangle_distortion(mesh, &mvc);
    let mvc_report = summarize(&per);
    let mut best = (mvc, mvc_report, 0usize);
    let mut l2_history = vec![mvc_report.l2_stretch];
    if params.iterations == 0 || !acceptable(&mvc_report) {
        return Ok(finish(best, l2_history, 0, StretchStop::NotIterated));
    }
    let mut sigma = vec![0.0f64; mesh.positions.len()];
    let mut area = vec![0.0f64; mesh.positions.len()];
    let mut stop = StretchStop::MaxIterations;
    let mut used = 0;
    for _ in 0..params.iterations {
        vertex_stretch_powers(mesh, &per, params.exponent, &mut sigma, &mut area);
        for w in &mut weights {
            w.2 /= sigma[w.1 as usize];
        }
        used += 1;
        let Ok(next) = solver.solve(&system, &weights) else {
            stop = StretchStop::SolveFailed;
            break;
        };
        per = triangle_distortion(mesh, &next);
        let report = summarize(&per);
        if !acceptable(&report) {
            stop = StretchStop::Flipped;
            break;
        }
        let l2 = report.l2_stretch;
        l2_history.push(l2);
        let best_l2 = best.1.l2_stretch;
        if l2 >= best_l2 {
            stop = StretchStop::Increased;
            break;
        }
        best = (next, report, l2_history.len() - 1);
        if (best_l2 - l2) < params.min_improvement * best_l2 {
            stop = StretchStop::Converged;
            break;
        }
    }
    Ok(finish(best, l2_history, used, stop))
}

fn finish(
    best: (Parameterization, DistortionReport, usize),
    l2_history: Vec<f64>,
    iterations_used: usize,
    stop: StretchStop,
) -> StretchResult {
    StretchResult {
        param: best.0,
        report: best.1,
        l2_history,
        best_iteration: best.2,
        iterations_used,
        stop,
    }
}

/// An iterate is accepted when no triangle is flipped or degenerate and its L2 is finite.
fn acceptable(report: &DistortionReport) -> bool {
    report.flipped == 0 && report.degenerate_2d == 0 && report.l2_stretch.is_finite()
}

/// `sigma(v)^eta` per vertex, with `sigma(v)^2 = sum A3d L2^2 / sum A3d` over the triangles
/// around v (normalized per-triangle L2; the global scale cancels in the row-normalized
/// system). A vertex of zero surrounding area gets 1.
fn vertex_stretch_powers(
    mesh: &Mesh,
    per: &[TriangleDistortion],
    exponent: f64,
    sigma: &mut [f64],
    area: &mut [f64],
) {
    sigma.iter_mut().for_each(|s| *s = 0.0);
    area.iter_mut().for_each(|a| *a = 0.0);
    for (t, d) in mesh.triangles.iter().zip(per) {
        let e = d.area_3d * d.l2_stretch * d.l2_stretch;
        for &v in t {
            sigma[v as usize] += e;
            area[v as usize] += d.area_3d;
        }
    }
    for (s, &a) in sigma.iter_mut().zip(area.iter()) {
        *s = if a > 0.0 && *s > 0.0 {
            // (s / a)^(eta / 2) = sigma^eta
            (*s / a).powf(0.5 * exponent)
        } else {
            1.0
        };
    }
}

/// Which parameterization a tile gets: the `parameterization = "mvc" | "stretch"` choice.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum ParamMethod {
    /// Mean value coordinates (Floater 2003): [`crate::mean_value`] (the default).
    #[default]
    Mvc,
    /// Stretch-minimizing from the mean value map: [`stretch_minimizing`].
    Stretch(StretchParams),
}

impl ParamMethod {
    /// The accepted names, in order.
    pub const NAMES: [&'static str; 2] = ["mvc", "stretch"];

    /// The method's name (`mvc` or `stretch`).
    pub fn name(&self) -> &'static str {
        match self {
            ParamMethod::Mvc => "mvc",
            ParamMethod::Stretch(_) => "stretch",
        }
    }

    /// Parameterizes `mesh` with this method.
    pub fn parameterize(&self, mesh: &Mesh) -> Result<Parameterization, ParamError> {
        match self {
            ParamMethod::Mvc => crate::mean_value(mesh),
            ParamMethod::Stretch(params) => stretch_minimizing(mesh, params),
        }
    }
}

impl fmt::Display for ParamMethod {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for ParamMethod {
    type Err = ParamError;

    /// `mvc` or `stretch` (with [`StretchParams::default`]).
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "mvc" => Ok(ParamMethod::Mvc),
            "stretch" => Ok(ParamMethod::Stretch(StretchParams::default())),
            _ => Err(ParamError::UnknownMethod {
                name: s.to_string(),
            }),
        }
    }
}
