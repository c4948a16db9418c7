//! Distortion of a parameterization: area stretch, conformal (angle) distortion, Sander's
//! geometric stretch, flips.
//!
//! With G >= g the singular values of the Jacobian of the map from (s, t) to 3D:
//! - angle distortion is G/g;
//! - area stretch is (A₃D/ΣA₃D)/(A₂D/ΣA₂D), its mean weighted by 3D area (so it is 1 only when
//!   area-uniform);
//! - Sander et al. (2001) L2 stretch is `sqrt((G² + g²) / 2)` per triangle and
//!   `sqrt(Σ A₃D L2² / Σ A₃D)` for the mesh, L∞ stretch is G; both are normalized by
//!   `sqrt(ΣA₂D / ΣA₃D)` (Sander's rescaling of the parameter domain to the surface area), so
//!   the mesh L2 is at least 1 and exactly 1 for an area-uniform isometry up to scale.
//!
//! Known risk (DESIGN §8), measured: mean value coordinates give tall features little
//! parameter area (Button's cap: stretch max 11, mean 3.9; up to 14 on Sponge, 22 on Pulli),
//! which is why the Flat-BTF resolution M may exceed N. The stretch-minimizing
//! parameterization ([`crate::stretch`]) lowers the L2 stretch from the mean value map
//! (Button at mesh resolution 96: L2 2.23 -> 1.23, area stretch max 10.7 -> 1.7).

use std::fmt;

use btf_meso::Mesh;
use glam::DVec3;

use crate::Parameterization;

/// A 2D triangle counts as degenerate when |signed area| is at most this fraction of the mean
/// |signed area| of the mesh's triangles.
pub const DEGENERATE_2D_RELATIVE: f64 = 1e-12;

/// Distortion of one triangle under a parameterization.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TriangleDistortion {
    /// 3D area.
    pub area_3d: f64,
    /// Signed 2D area in (s, t) (positive: orientation kept).
    pub area_2d: f64,
    /// `(A3d / sum A3d) / (A2d / sum A2d)`: above 1, the triangle got less parameter space than
    /// its share of the surface (undersampled by a Flat-BTF). Infinite for a flipped or
    /// degenerate triangle.
    pub area_stretch: f64,
    /// Conformal distortion `sigma1 / sigma2 >= 1` of the affine map from (s, t) to the 3D
    /// triangle (1 = angles kept). Infinite for a flipped or degenerate triangle.
    pub conformal: f64,
    /// Sander et al. (2001) L2 geometric stretch `sqrt((G^2 + g^2) / 2)` of the map from (s, t)
    /// to the 3D triangle (G >= g its singular values), normalized like the mesh figure: (s, t)
    /// lengths rescaled by `sqrt(sum A2d / sum A3d)`, so 1 for an isometry up to the global
    /// scale. Infinite for a flipped or degenerate triangle.
    pub l2_stretch: f64,
    /// Sander's L-infinity stretch G (the largest singular value), normalized the same way.
    /// Infinite for a flipped or degenerate triangle.
    pub linf_stretch: f64,
}

/// Summary of the distortion of a parameterization.
///
/// Stretch and conformal statistics are taken over the triangles that are neither flipped
/// nor degenerate in 2D; means are weighted by normalized 3D area.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DistortionReport {
    /// Number of triangles.
    pub triangles: usize,
    /// Smallest per-triangle area stretch.
    pub area_stretch_min: f64,
    /// Mean area stretch weighted by normalized 3D area, `sum a3 * (a3 / a2)` with normalized
    /// areas: 1 exactly when the map is area-uniform, above 1 otherwise (Cauchy-Schwarz).
    pub area_stretch_mean: f64,
    /// Largest per-triangle area stretch.
    pub area_stretch_max: f64,
    /// Mean conformal distortion `sigma1 / sigma2` of the Jacobian, 3D-area weighted.
    pub angle_distortion_mean: f64,
    /// Largest conformal distortion `sigma1 / sigma2`.
    pub angle_distortion_max: f64,
    /// Sander et al. (2001) L2 stretch of the mesh, `sqrt(sum A3d L2^2 / sum A3d)` with the
    /// normalized per-triangle [`TriangleDistortion::l2_stretch`]: at least 1, and 1 exactly
    /// for an area-uniform isometry up to the global scale (the figure stretch-minimizing
    /// parameterizations minimize).
    pub l2_stretch: f64,
    /// Largest normalized L-infinity stretch (largest singular value) over the triangles.
    pub linf_stretch_max: f64,
    /// Triangles with non-positive signed 2D area (this count includes exact zeros).
    pub flipped: usize,
    /// Triangles whose |signed 2D area| is at most [`DEGENERATE_2D_RELATIVE`] times the mean
    /// (these may also be counted in `flipped`).
    pub degenerate_2d: usize,
}

impl fmt::Display for DistortionReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} triangles: area stretch min {:.4} / mean {:.4} / max {:.4} \
             (normalized 3D area over normalized 2D area, 3D-area weighted mean); \
             conformal distortion sigma1/sigma2 mean {:.4} / max {:.4}; \
             Sander stretch L2 {:.4} / Linf max {:.4} (normalized: 1 = isometry up to scale); \
             {} flipped, {} degenerate in parameter space",
            self.triangles,
            self.area_stretch_min,
            self.area_stretch_mean,
            self.area_stretch_max,
            self.angle_distortion_mean,
            self.angle_distortion_max,
            self.l2_stretch,
            self.linf_stretch_max,
            self.flipped,
            self.degenerate_2d
        )
    }
}

/// `(p1 − p0) × (p2 − p0)`: twice the area times the unit normal of triangle (p0, p1, p2).
pub(crate) fn triangle_cross(p0: [f64; 3], p1: [f64; 3], p2: [f64; 3]) -> DVec3 {
    let p0 = DVec3::from(p0);
    (DVec3::from(p1) - p0).cross(DVec3::from(p2) - p0)
}

fn area_3d(p0: [f64; 3], p1: [f64; 3], p2: [f64; 3]) -> f64 {
    0.5 * triangle_cross(p0, p1, p2).length()
}

/// Signed area of a 2D triangle (positive when counter-clockwise).
pub fn signed_area_2d(u0: [f64; 2], u1: [f64; 2], u2: [f64; 2]) -> f64 {
    0.5 * ((u1[0] - u0[0]) * (u2[1] - u0[1]) - (u1[1] - u0[1]) * (u2[0] - u0[0]))
}

/// The conformal and anti-conformal magnitudes (P, Q) of the Jacobian of the affine map taking
/// the 2D triangle u onto the 3D triangle p, i.e. of the map from (s, t) to 3D: its singular
/// values are sigma1 = (P + Q) / 2 and sigma2 = |P - Q| / 2, computed without cancellation.
/// `None` when either triangle is degenerate.
fn jacobian_parts(p: [[f64; 3]; 3], u: [[f64; 2]; 3]) -> Option<(f64, f64)> {
    let e1 = [p[1][0] - p[0][0], p[1][1] - p[0][1], p[1][2] - p[0][2]];
    let e2 = [p[2][0] - p[0][0], p[2][1] - p[0][1], p[2][2] - p[0][2]];
    let l1 = (e1[0] * e1[0] + e1[1] * e1[1] + e1[2] * e1[2]).sqrt();
    if l1 <= 0.0 {
        return None;
    }
    // Local orthonormal frame of the 3D triangle: x along e1, y in the plane.
    let q2x = (e1[0] * e2[0] + e1[1] * e2[1] + e1[2] * e2[2]) / l1;
    let e2sq = e2[0] * e2[0] + e2[1] * e2[1] + e2[2] * e2[2];
    let q2y = (e2sq - q2x * q2x).max(0.0).sqrt();
    // U columns: u1 - u0, u2 - u0.
    let (a, b) = (u[1][0] - u[0][0], u[2][0] - u[0][0]);
    let (c, d) = (u[1][1] - u[0][1], u[2][1] - u[0][1]);
    let det_u = a * d - b * c;
    if det_u == 0.0 || q2y <= 0.0 {
        return None;
    }
    // U^-1 = [d -b; -c a] / det_u ; J = Q U^-1 with Q = [l1 q2x; 0 q2y].
    let (i00, i01, i10, i11) = (d / det_u, -b / det_u, -c / det_u, a / det_u);
    let j00 = l1 * i00 + q2x * i10;
    let j01 = l1 * i01 + q2x * i11;
    let j10 = q2y * i10;
    let j11 = q2y * i11;
    // With P = |conformal part| and Q = |anti-conformal part|, sigma1 = (P + Q) / 2 and
    // sigma2 = |P - Q| / 2.
    let pp = ((j00 + j11).powi(2) + (j10 - j01).powi(2)).sqrt();
    let qq = ((j00 - j11).powi(2) + (j01 + j10).powi(2)).sqrt();
    Some((pp, qq))
}

/// Conformal distortion sigma1 / sigma2 from the Jacobian parts of [`jacobian_parts`];
/// infinite when degenerate.
fn conformal_from_parts(parts: Option<(f64, f64)>) -> f64 {
    let Some((pp, qq)) = parts else {
        return f64::INFINITY;
    };
    let s2 = (pp - qq).abs();
    if s2 <= 0.0 {
        return f64::INFINITY;
    }
    ((pp + qq) / s2).max(1.0)
}

/// Raw (unnormalized) Sander et al. (2001) stretches `(L2, Linf)` of the map from (s, t) to
/// 3D: `L2 = sqrt((sigma1^2 + sigma2^2) / 2) = sqrt(P^2 + Q^2) / 2` and `Linf = sigma1`;
/// infinite when degenerate.
fn sander_from_parts(parts: Option<(f64, f64)>) -> (f64, f64) {
    match parts {
        Some((pp, qq)) => (0.5 * pp.hypot(qq), 0.5 * (pp + qq)),
        None => (f64::INFINITY, f64::INFINITY),
    }
}

/// Per-triangle distortion of a parameterization (same order as `mesh.triangles`).
///
/// `param.uv` must hold one entry per vertex (checked by [`crate::geometry_image()`]; here a
/// missing vertex reads as (0, 0)).
pub fn triangle_distortion(mesh: &Mesh, param: &Parameterization) -> Vec<TriangleDistortion> {
    let uv = |v: u32| param.uv.get(v as usize).copied().unwrap_or([0.0, 0.0]);
    let pos = |v: u32| mesh.positions.get(v as usize).copied().unwrap_or([0.0; 3]);
    // (A3, signed A2, conformal, raw L2, raw Linf)
    let raw: Vec<(f64, f64, f64, f64, f64)> = mesh
        .triangles
        .iter()
        .map(|t| {
            let p = [pos(t[0]), pos(t[1]), pos(t[2])];
            let u = [uv(t[0]), uv(t[1]), uv(t[2])];
            let a2 = signed_area_2d(u[0], u[1], u[2]);
            let (conf, l2, linf) = if a2 > 0.0 {
                let parts = jacobian_parts(p, u);
                let (l2, linf) = sander_from_parts(parts);
                (conformal_from_parts(parts), l2, linf)
            } else {
                (f64::INFINITY, f64::INFINITY, f64::INFINITY)
            };
            (area_3d(p[0], p[1], p[2]), a2, conf, l2, linf)
        })
        .collect();
    let sum3: f64 = raw.iter().map(|r| r.0).sum();
    let sum2: f64 = raw.iter().map(|r| r.1).sum();
    // Sander's normalization: lengths in (s, t) rescaled so that the 2D area equals the 3D area.
    let scale = if sum2 > 0.0 && sum3 > 0.0 {
        (sum2 / sum3).sqrt()
    } else {
        f64::INFINITY
    };
    raw.into_iter()
        .map(|(a3, a2, conformal, l2, linf)| {
            let area_stretch = if a2 > 0.0 && sum2 > 0.0 && sum3 > 0.0 {
                (a3 / sum3) / (a2 / sum2)
            } else {
                f64::INFINITY
            };
            TriangleDistortion {
                area_3d: a3,
                area_2d: a2,
                area_stretch,
                conformal,
                l2_stretch: l2 * scale,
                linf_stretch: linf * scale,
            }
        })
        .collect()
}

/// Summary of the distortion of a parameterization (see [`DistortionReport`]).
pub fn distortion(mesh: &Mesh, param: &Parameterization) -> DistortionReport {
    summarize(&triangle_distortion(mesh, param))
}

/// [`DistortionReport`] of per-triangle figures from [`triangle_distortion`].
pub(crate) fn summarize(per: &[TriangleDistortion]) -> DistortionReport {
    let mean_abs2 = if per.is_empty() {
        0.0
    } else {
        per.iter().map(|d| d.area_2d.abs()).sum::<f64>() / per.len() as f64
    };
    let tol = DEGENERATE_2D_RELATIVE * mean_abs2;
    let mut report = DistortionReport {
        triangles: per.len(),
        area_stretch_min: f64::INFINITY,
        area_stretch_mean: 0.0,
        area_stretch_max: 0.0,
        angle_distortion_mean: 0.0,
        angle_distortion_max: 0.0,
        l2_stretch: 0.0,
        linf_stretch_max: 0.0,
        flipped: 0,
        degenerate_2d: 0,
    };
    let mut weight = 0.0;
    let (mut l2_sum, mut l2_weight) = (0.0, 0.0);
    for d in per {
        let degenerate = d.area_2d.abs() <= tol;
        if d.area_2d <= 0.0 {
            report.flipped += 1;
        }
        if degenerate {
            report.degenerate_2d += 1;
        }
        if degenerate || d.area_2d <= 0.0 || !d.area_stretch.is_finite() {
            continue;
        }
        report.area_stretch_min = report.area_stretch_min.min(d.area_stretch);
        report.area_stretch_max = report.area_stretch_max.max(d.area_stretch);
        report.area_stretch_mean += d.area_3d * d.area_stretch;
        if d.conformal.is_finite() {
            report.angle_distortion_mean += d.area_3d * d.conformal;
            report.angle_distortion_max = report.angle_distortion_max.max(d.conformal);
        }
        if d.l2_stretch.is_finite() {
            l2_sum += d.area_3d * d.l2_stretch * d.l2_stretch;
            l2_weight += d.area_3d;
        }
        if d.linf_stretch.is_finite() {
            report.linf_stretch_max = report.linf_stretch_max.max(d.linf_stretch);
        }
        weight += d.area_3d;
    }
    report.l2_stretch = if l2_weight > 0.0 {
        (l2_sum / l2_weight).sqrt()
    } else {
        f64::NAN
    };
    if weight > 0.0 {
        report.area_stretch_mean /= weight;
        report.angle_distortion_mean /= weight;
    } else {
        report.area_stretch_min = f64::NAN;
        report.area_stretch_mean = f64::NAN;
        report.area_stretch_max = f64::NAN;
        report.angle_distortion_mean = f64::NAN;
        report.angle_distortion_max = f64::NAN;
        report.linf_stretch_max = f64::NAN;
    }
    report
}
