//! How densely a Flat-BTF samples what the reference sees: Flat-BTF texels per reference
//! texel, read off a view's VDIM.
//!
//! A reference texel of view v covers the base-plane square of side 1/N; its VDIM image in the
//! parameter domain is, to first order, the parallelogram spanned by the VDIM's differences to
//! the neighbouring texels, `Δx` and `Δy` (unwrapped (s, t)). That parallelogram holds
//! `q = M² |Δx × Δy|` texels of an M × M Flat-BTF. Where `q < 1` the reference has more samples
//! of that piece of surface than the Flat-BTF has texels, and no choice of Flat-BTF values or
//! lookup filter gives the reference's detail back; `q` grows as M², so the distribution of q
//! at one M gives the share of undersampled reference texels at any M.
//!
//! Decisions:
//! - A difference is taken to the neighbour on the side where the VDIM is continuous: of the
//!   forward and backward differences along an axis (both ends hit), the shorter. An occlusion
//!   edge jumps in (s, t) on one side only, so this reads the local map on both sides of it.
//!   A texel with no hit neighbour along an axis, or no hit itself, has no q.
//! - The reference grid is periodic: the neighbour across the tile's edge is the texel on the
//!   other side, in the next tile copy, whose unwrapped (s, t) is shifted by one period.

use crate::error::{Result, check_param};
use crate::vdim::VdimView;
use rayon::prelude::*;

/// `q` of every texel of `view` (row-major, `N · N`) for an M × M Flat-BTF: Flat-BTF texels
/// in the parameter-space footprint of the reference texel; `None` where the VDIM gives no
/// local map (see the module docs).
///
/// Errors: `m` outside 1..=65536, or a view whose `coords` or `hit` is not `N · N` long.
pub fn texels_per_sample(view: &VdimView, m: usize) -> Result<Vec<Option<f32>>> {
    check_param(
        (1..=65536).contains(&m),
        "Flat-BTF resolution",
        m,
        "1..=65536",
    )?;
    let n = view.resolution;
    crate::error::check_len("VDIM coordinates", view.coords.len(), n * n)?;
    crate::error::check_len("VDIM hits", view.hit.len(), n * n)?;
    let scale = (m * m) as f64;
    Ok((0..n * n)
        .into_par_iter()
        .map(|k| {
            if !view.hit[k] {
                return None;
            }
            let (c, r) = (k % n, k / n);
            let dx = step(view, k, [c, r], 0)?;
            let dy = step(view, k, [c, r], 1)?;
            Some((scale * (dx[0] * dy[1] - dx[1] * dy[0]).abs()) as f32)
        })
        .collect())
}

/// The shorter of the forward and backward unwrapped differences of texel `k` (at `at`)
/// along `axis`, over neighbours that hit.
fn step(view: &VdimView, k: usize, at: [usize; 2], axis: usize) -> Option<[f64; 2]> {
    let n = view.resolution;
    let here = view.coords[k];
    let neighbour = |forward: bool| -> Option<[f64; 2]> {
        let mut cell = at;
        let mut shift = 0.0;
        if forward {
            cell[axis] += 1;
            if cell[axis] == n {
                cell[axis] = 0;
                shift = 1.0;
            }
        } else if cell[axis] == 0 {
            cell[axis] = n - 1;
            shift = -1.0;
        } else {
            cell[axis] -= 1;
        }
        let j = cell[1] * n + cell[0];
        if !view.hit[j] {
            return None;
        }
        let mut p = view.coords[j];
        p[axis] += shift;
        let d = [p[0] - here[0], p[1] - here[1]];
        Some(if forward { d } else { [-d[0], -d[1]] })
    };
    let norm = |d: &[f64; 2]| d[0] * d[0] + d[1] * d[1];
    match (neighbour(true), neighbour(false)) {
        (Some(f), Some(b)) => Some(if norm(&b) < norm(&f) { b } else { f }),
        (f, b) => f.or(b),
    }
}

/// The distribution of `q` over a set of reference texels (one view, a ring of views, all of
/// them), at the Flat-BTF resolution M it was measured at.
#[derive(Debug, Clone, PartialEq)]
pub struct TexelDensity {
    /// M of the measured values.
    pub m: usize,
    /// The defined values, ascending.
    sorted: Vec<f32>,
}

impl TexelDensity {
    /// The distribution of the defined values of `q` (measured at resolution `m`).
    pub fn new(m: usize, q: impl IntoIterator<Item = Option<f32>>) -> Self {
        let mut sorted: Vec<f32> = q.into_iter().flatten().collect();
        sorted.par_sort_unstable_by(f32::total_cmp);
        TexelDensity { m, sorted }
    }

    /// Merges another distribution measured at the same M (sorts the union: to gather many,
    /// collect their values and call [`TexelDensity::new`] once).
    ///
    /// Errors: a distribution measured at another M.
    pub fn merge(&mut self, other: &TexelDensity) -> Result<()> {
        check_param(
            other.m == self.m,
            "Flat-BTF resolution of merged densities",
            other.m,
            "the same M",
        )?;
        self.sorted.extend_from_slice(&other.sorted);
        self.sorted.par_sort_unstable_by(f32::total_cmp);
        Ok(())
    }

    /// Number of reference texels with a value.
    pub fn len(&self) -> usize {
        self.sorted.len()
    }

    /// Whether no reference texel has a value.
    pub fn is_empty(&self) -> bool {
        self.sorted.is_empty()
    }

    /// The share of reference texels with fewer than one Flat-BTF texel each at resolution
    /// `at` (q scales as `(at / m)²`); NaN if empty.
    pub fn share_undersampled(&self, at: usize) -> f64 {
        if self.sorted.is_empty() {
            return f64::NAN;
        }
        let limit = (self.m as f64 / at as f64).powi(2);
        let below = self.sorted.partition_point(|&q| f64::from(q) < limit);
        below as f64 / self.sorted.len() as f64
    }

    /// The `p` quantile of q at M (nearest rank, `p` in [0, 1]); NaN if empty.
    pub fn quantile(&self, p: f64) -> f64 {
        if self.sorted.is_empty() {
            return f64::NAN;
        }
        let last = self.sorted.len() - 1;
        let i = (p.clamp(0.0, 1.0) * last as f64).round() as usize;
        f64::from(self.sorted[i])
    }

    /// The Flat-BTF resolution at which a share `share` (in (0, 1]) of the reference texels
    /// gets at least one texel each: `M / sqrt(quantile(1 − share))`; infinite where that
    /// quantile is 0, NaN if empty.
    pub fn resolution_for(&self, share: f64) -> f64 {
        self.m as f64 / self.quantile(1.0 - share).sqrt()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vdim::VdimParams;
    use btf_core::Direction;

    /// A view whose VDIM is the affine map `c + A (x, y)` of the texel centres (x, y).
    fn affine_view(n: usize, a: [[f64; 2]; 2], c: [f64; 2]) -> VdimView {
        let coords = (0..n * n)
            .map(|k| {
                let x = ((k % n) as f64 + 0.5) / n as f64;
                let y = ((k / n) as f64 + 0.5) / n as f64;
                [
                    c[0] + a[0][0] * x + a[0][1] * y,
                    c[1] + a[1][0] * x + a[1][1] * y,
                ]
            })
            .collect();
        VdimView {
            direction: Direction::from_degrees(0.0, 0.0),
            resolution: n,
            coords,
            hit: vec![true; n * n],
        }
    }

    #[test]
    fn an_identity_map_gives_m_squared_over_n_squared_texels_everywhere() {
        let n = 16;
        let view = affine_view(n, [[1.0, 0.0], [0.0, 1.0]], [0.0, 0.0]);
        for (m, expected) in [(16, 1.0), (32, 4.0), (8, 0.25)] {
            let q = texels_per_sample(&view, m).unwrap();
            assert_eq!(q.len(), n * n);
            for v in &q {
                assert!((v.unwrap() - expected).abs() < 1e-5, "{v:?} at M = {m}");
            }
        }
    }

    #[test]
    fn a_sheared_squeezed_map_gives_its_determinant_and_a_jump_does_not_leak() {
        // det A = 0.5 · 0.8 = 0.4, so q = 0.4 M² / N² at every texel (the seam included: the
        // neighbour across the tile edge is shifted by a period; this map is not periodic, so
        // the seam texels read their inner neighbour).
        let n = 32;
        let a = [[0.5, 0.3], [0.0, 0.8]];
        let mut view = affine_view(n, a, [0.1, 0.2]);
        // An occlusion edge: columns 16.. jump by 0.37 in s.
        for k in 0..n * n {
            if k % n >= 16 {
                view.coords[k][0] += 0.37;
            }
        }
        let q = texels_per_sample(&view, n).unwrap();
        for (k, v) in q.iter().enumerate() {
            assert!((v.unwrap() - 0.4).abs() < 1e-5, "texel {k}: {v:?}");
        }
        let d = TexelDensity::new(n, q);
        assert_eq!(d.share_undersampled(n), 1.0);
        // At 2N each texel gets 1.6 texels, so none is undersampled.
        assert_eq!(d.share_undersampled(2 * n), 0.0);
        // One texel each needs M = N / sqrt(0.4).
        let need = d.resolution_for(0.9);
        assert!((need - n as f64 / 0.4f64.sqrt()).abs() < 1e-3, "{need}");
    }

    #[test]
    fn the_seam_neighbour_is_read_in_the_next_tile_copy() {
        // Unwrapped coordinates (x + 0.6, y): the hits of the right part lie in tile copy
        // (1, 0). Column 6 misses, so column 7's only x neighbour is column 0 across the
        // tile's edge, whose s is one period on: 1/N away, one texel at M = N.
        let n = 8;
        let mut view = affine_view(n, [[1.0, 0.0], [0.0, 1.0]], [0.6, 0.0]);
        for r in 0..n {
            view.hit[r * n + 6] = false;
        }
        let q = texels_per_sample(&view, n).unwrap();
        for r in 0..n {
            assert!(
                (q[r * n + 7].unwrap() - 1.0).abs() < 1e-5,
                "{:?}",
                q[r * n + 7]
            );
            // Column 0 reads column 1 or column 7 of the copy before, both 1/N away.
            assert!((q[r * n].unwrap() - 1.0).abs() < 1e-5);
        }
    }

    #[test]
    fn texels_without_a_hit_or_hit_neighbours_have_no_value() {
        let n = 8;
        let mut view = affine_view(n, [[1.0, 0.0], [0.0, 1.0]], [0.0, 0.0]);
        // Texel (3, 3) misses; texel (5, 2) has neither x neighbour.
        view.hit[3 * n + 3] = false;
        view.hit[2 * n + 4] = false;
        view.hit[2 * n + 6] = false;
        let q = texels_per_sample(&view, n).unwrap();
        assert_eq!(q[3 * n + 3], None);
        assert_eq!(q[2 * n + 5], None);
        // Its neighbours read the other side.
        assert!((q[3 * n + 2].unwrap() - 1.0).abs() < 1e-5);
        let d = TexelDensity::new(n, q);
        assert_eq!(d.len(), n * n - 4);
        let mut twice = d.clone();
        twice.merge(&d).unwrap();
        assert_eq!(twice.len(), 2 * d.len());
        assert_eq!(twice.quantile(0.5), d.quantile(0.5));
        assert_eq!(twice.share_undersampled(n), d.share_undersampled(n));
        assert!(texels_per_sample(&view, 0).is_err());
        let mut other = TexelDensity::new(2 * n, []);
        assert!(other.merge(&d).is_err());
        assert!(other.is_empty() && other.quantile(0.5).is_nan());
    }

    #[test]
    fn a_traced_plane_has_m_squared_over_n_squared_across_tile_copies() {
        // The plane z = 0.3 seen at θ = 60°: every hit is displaced by 0.3 tan 60° ≈ 0.52,
        // so part of the view lands in the next tile copy; q = (M / N)² everywhere.
        let (mesh, uv) = crate::test_scenes::plane(4, 0.3);
        let scene = crate::Scene::new(&mesh, crate::test_scenes::lambert([0.5; 3])).unwrap();
        let n = 32;
        let dir = Direction::from_degrees(60.0, 30.0);
        let view = crate::vdim::vdim_view(&scene, &uv, dir, &VdimParams::new(n, 1)).unwrap();
        let q = texels_per_sample(&view, 2 * n).unwrap();
        for v in &q {
            assert!((v.unwrap() - 4.0).abs() < 1e-3, "{v:?}");
        }
    }

    #[test]
    fn a_plateau_whose_walls_have_no_parameter_area_is_undersampled_on_its_walls() {
        // uv = (x, y): the walls of the box [0.25, 0.75]² × [0, 0.2] have no texels. Seen at
        // θ = 60° from +x, the wall facing +x covers 0.5 · 0.2 · tan 60° ≈ 0.173 of the base
        // plane, and nothing hides it; every other visible texel has q = (M / N)² = 1.
        let (mesh, uv) = crate::test_scenes::plateau(0.2);
        let scene = crate::Scene::new(&mesh, crate::test_scenes::lambert([0.5; 3])).unwrap();
        let n = 128;
        let dir = Direction::from_degrees(60.0, 0.0);
        let view = crate::vdim::vdim_view(&scene, &uv, dir, &VdimParams::new(n, 1)).unwrap();
        let d = TexelDensity::new(n, texels_per_sample(&view, n).unwrap());
        let wall = 0.5 * 0.2 * 60f64.to_radians().tan();
        let undersampled = d.share_undersampled(n);
        assert!(
            (undersampled - wall).abs() < 0.02,
            "{undersampled} against {wall}"
        );
        // At 4N the flat parts have 16 texels each; the walls still none.
        assert!((d.share_undersampled(4 * n) - undersampled).abs() < 0.02);
        assert!((d.quantile(0.5) - 1.0).abs() < 1e-3);
    }
}
