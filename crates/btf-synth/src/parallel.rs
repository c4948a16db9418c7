//! Exact casting of PARALLEL rays (one direction `d`, e.g. one directional light or one
//! orthographic view) over the periodic tile.
//!
//! All rays of a direction are parallel, so each ray is identified by its foot: the point
//! `q = X_xy - (X_z / d_z) d_xy` where it crosses the plane z = 0. Projecting every triangle
//! along `d` onto that plane turns ray casting into 2D point location: a ray hits a triangle
//! iff its foot lies inside the projected triangle, at the height interpolated from the
//! triangle's vertices. The projected triangles are binned into a periodic 2D grid over the
//! unit square (a triangle whose projection straddles or exceeds the tile is entered once per
//! covered cell with the integer offset of its copy), so a query tests only the few triangles
//! of one cell. This is the same ray/triangle intersection as [`crate::trace`] (barycentric
//! test with a small slack, so shared edges are watertight), just with an acceleration
//! structure made for a bundle of parallel rays: no BVH traversal, no cell-by-cell DDA.
//!
//! Architecture invariant: a [`ParallelCaster`] answers exactly the queries of the periodic
//! tracer for its direction: [`ParallelCaster::first_hit`] = `PeriodicTracer::reference_ray`
//! and [`ParallelCaster::sees`] = `PeriodicTracer::sees` (same epsilon offset, own triangle
//! ignored in tile copy (0, 0)), up to floating-point ties on edges.

use glam::DVec3;
use rayon::prelude::*;

use crate::scene::SurfacePoint;
use crate::trace::{Hit, PeriodicTracer};

/// Barycentric slack of the 2D point-in-triangle test (watertight shared edges).
const SLACK: f64 = 1e-9;

/// Projected triangles with `|det|` below this are parallel to the rays and never hit.
const MIN_DET: f64 = 1e-16;

/// One triangle projected along the ray direction.
#[derive(Debug, Clone, Copy)]
struct ProjTri {
    /// Projected vertex 0.
    a: [f64; 2],
    /// Inverse edge matrix: `w1 = m0 rx + m1 ry`, `w2 = m2 rx + m3 ry`, `r = q - a`.
    m: [f64; 4],
    /// `z0`, `z1 - z0`, `z2 - z0`.
    z: [f64; 3],
}

impl ProjTri {
    /// Barycentrics (w1, w2) of the projected point `q` (unshifted frame) and whether it is inside.
    #[inline(always)]
    fn locate(&self, qx: f64, qy: f64) -> Option<(f64, f64)> {
        let rx = qx - self.a[0];
        let ry = qy - self.a[1];
        let w1 = self.m[0] * rx + self.m[1] * ry;
        let w2 = self.m[2] * rx + self.m[3] * ry;
        (w1 >= -SLACK && w2 >= -SLACK && w1 + w2 <= 1.0 + SLACK).then_some((w1, w2))
    }

    #[inline(always)]
    fn height(&self, w1: f64, w2: f64) -> f64 {
        self.z[0] + w1 * self.z[1] + w2 * self.z[2]
    }
}

/// One grid entry: a triangle, the integer offset that maps a query point in [0, 1)² onto
/// the (unshifted) projected triangle (`q_local = q + off`) and the triangle's largest vertex
/// height (rounded up). Entries of a cell are sorted by decreasing `zmax`, so a query stops
/// at the first entry that lies entirely below what it looks for.
#[derive(Debug, Clone, Copy)]
struct Entry {
    tri: u32,
    zmax: f32,
    off: [i32; 2],
}

/// Triangles per parallel task of [`ParallelCaster::new`].
const PAR_CHUNK: usize = 1024;

/// Most grid entries of one caster (the grid is coarsened for very grazing directions).
const MAX_ENTRIES: f64 = 16.0e6;

/// Most grid cells per unit (per axis) of one caster.
const MAX_GRID: f64 = 2048.0;

/// Target number of grid entries per triangle (memory vs candidates per query).
const ENTRIES_PER_TRIANGLE: f64 = 12.0;

/// `floor` without a libm call (the baseline x86-64 target has no SSE4.1 `roundsd`).
#[inline(always)]
pub(crate) fn fast_floor(x: f64) -> f64 {
    let t = x as i64 as f64;
    if t > x { t - 1.0 } else { t }
}

/// Triangle `p` projected along `slope` (`q = X_xy - X_z slope`): the projected vertices,
/// the triangle of the 2D point location and `det`, or `None` when the projection is
/// degenerate (the triangle is parallel to the rays).
#[inline]
fn project(p: [DVec3; 3], slope: [f64; 2]) -> (ProjTri, [[f64; 2]; 3], Option<f64>) {
    let q = p.map(|v| [v.x - v.z * slope[0], v.y - v.z * slope[1]]);
    let e1 = [q[1][0] - q[0][0], q[1][1] - q[0][1]];
    let e2 = [q[2][0] - q[0][0], q[2][1] - q[0][1]];
    let det = e1[0] * e2[1] - e1[1] * e2[0];
    let valid = det.abs() > MIN_DET && det.is_finite();
    let inv = if valid { 1.0 / det } else { 0.0 };
    let tri = ProjTri {
        a: q[0],
        m: [e2[1] * inv, -e2[0] * inv, -e1[1] * inv, e1[0] * inv],
        z: [p[0].z, p[1].z - p[0].z, p[2].z - p[0].z],
    };
    (tri, q, valid.then_some(det))
}

/// Bounding boxes at least this many texels wide are clipped to the scanline span per row.
const SCANLINE_MIN_WIDTH: i64 = 8;

/// The x-range where the row `y` crosses the projected triangle `q` (with the slack), or
/// `None` when it does not.
fn scanline(q: &[[f64; 2]; 3], y: f64) -> Option<(f64, f64)> {
    let (mut xl, mut xr) = (f64::INFINITY, f64::NEG_INFINITY);
    for (p0, p1) in [(q[0], q[1]), (q[1], q[2]), (q[2], q[0])] {
        let (ylo, yhi) = (p0[1].min(p1[1]), p0[1].max(p1[1]));
        if y < ylo - SLACK || y > yhi + SLACK {
            continue;
        }
        let dy = p1[1] - p0[1];
        if dy.abs() > 1e-300 {
            let x = p0[0] + ((y - p0[1]) / dy).clamp(0.0, 1.0) * (p1[0] - p0[0]);
            xl = xl.min(x);
            xr = xr.max(x);
        } else {
            xl = xl.min(p0[0].min(p1[0]));
            xr = xr.max(p0[0].max(p1[0]));
        }
    }
    (xl <= xr).then_some((xl, xr))
}

/// The height field of the first surface met along `-dir` (unit, z > 0) at the centres of an
/// `m x m` grid of feet over the unit square (row-major, `-inf` where the line misses), i.e.
/// [`ParallelCaster::first_hit`]`(x, y).z` at `x = (a + 0.5) / m`, `y = (b + 0.5) / m`,
/// computed by RASTERIZING the projected triangles (keeping the highest) instead of one query
/// per texel: O(triangles + covered texels), no caster needed (the shadow maps use this).
pub fn project_heights(tracer: &PeriodicTracer, dir: DVec3, m: usize) -> Vec<f32> {
    let dir = dir.normalize();
    let dz = dir.z.max(1e-9);
    let slope = [dir.x / dz, dir.y / dz];
    let m = m.max(1);
    let mut out = vec![f32::NEG_INFINITY; m * m];
    let (positions, triangles) = tracer.mesh_data();
    let mf = m as f64;
    let mi = m as i64;
    let inv = 1.0 / mf;
    for t in triangles {
        let p = t.map(|i| positions[i as usize]);
        let (tri, q, det) = project(p, slope);
        if det.is_none() {
            continue;
        }
        let lo = [0, 1].map(|c| q[0][c].min(q[1][c]).min(q[2][c]) - SLACK);
        let hi = [0, 1].map(|c| q[0][c].max(q[1][c]).max(q[2][c]) + SLACK);
        let a0 = (lo[0] * mf - 0.5).ceil() as i64;
        let a1 = (hi[0] * mf - 0.5).floor() as i64;
        let b0 = (lo[1] * mf - 0.5).ceil() as i64;
        let b1 = (hi[1] * mf - 0.5).floor() as i64;
        for b in b0..=b1 {
            let y = (b as f64 + 0.5) / mf;
            let row = b.rem_euclid(mi) as usize * m;
            // Narrow boxes test every texel of the row (the exact test decides); wide ones
            // first clip the row to the triangle's scanline span.
            let (a_lo, a_hi) = if a1 - a0 < SCANLINE_MIN_WIDTH {
                (a0, a1)
            } else {
                match scanline(&q, y) {
                    // Generous margin for the barycentric slack and rounding (half a texel).
                    Some((xl, xr)) => (
                        a0.max(((xl - 0.5 / mf) * mf - 0.5).ceil() as i64),
                        a1.min(((xr + 0.5 / mf) * mf - 0.5).floor() as i64),
                    ),
                    None => continue,
                }
            };
            if a_lo > a_hi {
                continue;
            }
            // The row's texels a_lo..=a_hi as contiguous runs of wrapped columns.
            let mut a = a_lo;
            while a <= a_hi {
                let col = a.rem_euclid(mi) as usize;
                let len = ((a_hi - a + 1) as usize).min(m - col);
                raster_run(&tri, a, y, inv, &mut out[row + col..row + col + len]);
                a += len as i64;
            }
        }
    }
    out
}

/// Keeps in `cells[k]` the highest of its height and the triangle's height at foot
/// `((a + k + 0.5) inv, y)` where the foot lies inside (the exact test of
/// [`ProjTri::locate`]): a branch-free loop.
#[inline]
fn raster_run(tri: &ProjTri, a: i64, y: f64, inv: f64, cells: &mut [f32]) {
    let ry = y - tri.a[1];
    let (m0, m1, m2, m3) = (tri.m[0], tri.m[1], tri.m[2], tri.m[3]);
    let (wy1, wy2) = (m1 * ry, m3 * ry);
    for (k, cell) in cells.iter_mut().enumerate() {
        let x = ((a + k as i64) as f64 + 0.5) * inv;
        let rx = x - tri.a[0];
        // The operations of `locate` and `height`, in the same order.
        let w1 = m0 * rx + wy1;
        let w2 = m2 * rx + wy2;
        let inside = (w1 >= -SLACK) & (w2 >= -SLACK) & (w1 + w2 <= 1.0 + SLACK);
        let z = tri.height(w1, w2) as f32;
        *cell = if inside & (z > *cell) { z } else { *cell };
    }
}

/// Exact ray caster for all rays of one direction over the periodic tile.
#[derive(Debug, Clone)]
pub struct ParallelCaster {
    dir: DVec3,
    /// x_y slope of the projection: `q = X_xy - X_z * slope`.
    slope: [f64; 2],
    grid: usize,
    starts: Vec<u32>,
    entries: Vec<Entry>,
    tris: Vec<ProjTri>,
    eps: f64,
}

impl ParallelCaster {
    /// Builds the caster for unit direction `dir` (z > 0, pointing away from the surface).
    pub fn new(tracer: &PeriodicTracer, dir: DVec3) -> Self {
        let dir = dir.normalize();
        let dz = dir.z.max(1e-9);
        let slope = [dir.x / dz, dir.y / dz];
        let (positions, triangles) = tracer.mesh_data();
        let ntri = triangles.len();
        let mut tris = Vec::with_capacity(ntri);
        // (triangle, lo, hi, zmax) of each valid projection.
        let mut boxes: Vec<(u32, [f64; 2], [f64; 2], f32)> = Vec::with_capacity(ntri);
        let mut projected: Vec<([[f64; 2]; 3], f64)> = Vec::with_capacity(ntri);
        for (ti, t) in triangles.iter().enumerate() {
            let p = t.map(|i| positions[i as usize]);
            let (tri, q, det) = project(p, slope);
            tris.push(tri);
            let Some(det) = det else {
                continue;
            };
            let lo = [0, 1].map(|c| q[0][c].min(q[1][c]).min(q[2][c]) - SLACK);
            let hi = [0, 1].map(|c| q[0][c].max(q[1][c]).max(q[2][c]) + SLACK);
            let zmax = p[0].z.max(p[1].z).max(p[2].z);
            // Round up so the f32 bound never cuts a triangle off.
            let z32 = zmax as f32;
            let z32 = if f64::from(z32) < zmax {
                z32.next_up()
            } else {
                z32
            };
            boxes.push((ti as u32, lo, hi, z32));
            projected.push((q, det));
        }
        // Grid: the finest whose bins hold about ENTRIES_PER_TRIANGLE entries per triangle,
        // so memory stays O(triangles). The bounding boxes' cell count at g cells per unit is
        // Σ (w g + 1)(h g + 1) = A g² + B g + n (w, h: a box's sides), so g is the positive
        // root of A g² + B g + n = target, clamped to [1, 2048].
        // Chunked sums in a fixed order (deterministic, whatever rayon's scheduling).
        let parts: Vec<(f64, f64)> = boxes
            .par_chunks(PAR_CHUNK)
            .map(|c| {
                c.iter().fold((0.0, 0.0), |(a, b), (_, lo, hi, _)| {
                    let (w, h) = (hi[0] - lo[0], hi[1] - lo[1]);
                    (a + w * h, b + w + h)
                })
            })
            .collect();
        let (a, b) = parts
            .iter()
            .fold((0.0, 0.0), |(a, b), p| (a + p.0, b + p.1));
        let target = (ENTRIES_PER_TRIANGLE * boxes.len() as f64).min(MAX_ENTRIES);
        let c = boxes.len() as f64 - target;
        let g = if a > 0.0 {
            (-b + (b * b - 4.0 * a * c).max(0.0).sqrt()) / (2.0 * a)
        } else if b > 0.0 {
            -c / b
        } else {
            // No box has a side: every grid gives one entry a box.
            1.0
        };
        let g = if g.is_finite() {
            g.clamp(1.0, MAX_GRID)
        } else {
            1.0
        };
        let grid = g as usize;
        let g = grid as f64;
        let gi = grid as i64;
        // (cell, entry) of every cell a projected triangle overlaps (exact separating-axis
        // test of the triangle against the cell square, so thin slanted triangles do not
        // fill their whole bounding box).
        // Binned in parallel over chunks of triangles, concatenated in triangle order.
        let bin = |boxes: &[(u32, [f64; 2], [f64; 2], f32)], projected: &[([[f64; 2]; 3], f64)]| {
            let mut binned: Vec<(u32, Entry)> = Vec::with_capacity(boxes.len() * 16);
            let mut cols: Vec<[f64; 3]> = Vec::new();
            for (&(ti, lo, hi, zmax), &(q, det)) in boxes.iter().zip(projected) {
                let base = lo.map(|c| c.floor() as i64);
                let cx = [
                    ((lo[0] - base[0] as f64) * g).floor() as i64,
                    ((hi[0] - base[0] as f64) * g).floor() as i64,
                ];
                let cy = [
                    ((lo[1] - base[1] as f64) * g).floor() as i64,
                    ((hi[1] - base[1] as f64) * g).floor() as i64,
                ];
                let sign = det.signum();
                let tol = -2.0 * SLACK * det.abs();
                // Edge functions in the shifted frame: sign * e_k(p) >= 0 inside, with
                // e_k(p) = ex (py - ay) - ey (px - ax). A cell is separated when some edge
                // function is below `tol` at all four corners; its largest corner value is at
                // the corner that maximizes each term (rounded operations are monotone, so
                // it is the largest computed value too), a row term minus a column term.
                let v = q.map(|p| [p[0] - base[0] as f64, p[1] - base[1] as f64]);
                let edges = [(v[0], v[1]), (v[1], v[2]), (v[2], v[0])];
                let terms: [(f64, f64, bool, bool, [f64; 2]); 3] = edges.map(|(a, b)| {
                    let (ex, ey) = (b[0] - a[0], b[1] - a[1]);
                    // The row of the cell's top (bottom) edge maximizes sign·ex·(py − ay)
                    // when sign·ex > 0 (< 0); the left (right) column maximizes −sign·ey·px
                    // when sign·ey > 0 (< 0).
                    (ex, ey, sign * ex > 0.0, sign * ey > 0.0, a)
                });
                // The column terms of every column of the box, once per triangle.
                cols.clear();
                cols.extend((cx[0]..=cx[1]).map(|x| {
                    let (x0, x1) = (x as f64 / g, (x + 1) as f64 / g);
                    terms.map(|(_, ey, _, left, a)| ey * (if left { x0 } else { x1 } - a[0]))
                }));
                for y in cy[0]..=cy[1] {
                    let (y0, y1) = (y as f64 / g, (y + 1) as f64 / g);
                    let rows =
                        terms.map(|(ex, _, top, _, a)| ex * (if top { y1 } else { y0 } - a[1]));
                    for (x, col) in (cx[0]..=cx[1]).zip(&cols) {
                        let separated = (0..3).any(|k| sign * (rows[k] - col[k]) < tol);
                        if separated {
                            continue;
                        }
                        let cell = (y % gi * gi + x % gi) as u32;
                        binned.push((
                            cell,
                            Entry {
                                tri: ti,
                                zmax,
                                off: [(x / gi + base[0]) as i32, (y / gi + base[1]) as i32],
                            },
                        ));
                    }
                }
            }
            binned
        };
        let binned: Vec<(u32, Entry)> = boxes
            .par_chunks(PAR_CHUNK)
            .zip(projected.par_chunks(PAR_CHUNK))
            .map(|(b, p)| bin(b, p))
            .collect::<Vec<_>>()
            .concat();
        let mut starts = vec![0u32; grid * grid + 1];
        for (c, _) in &binned {
            starts[*c as usize + 1] += 1;
        }
        for k in 0..grid * grid {
            starts[k + 1] += starts[k];
        }
        let mut fill = starts.clone();
        let mut entries = vec![
            Entry {
                tri: 0,
                zmax: 0.0,
                off: [0, 0]
            };
            binned.len()
        ];
        for (c, e) in binned {
            entries[fill[c as usize] as usize] = e;
            fill[c as usize] += 1;
        }
        // Each cell by decreasing zmax, the cells in parallel (disjoint slices).
        let mut cells: Vec<&mut [Entry]> = Vec::with_capacity(grid * grid);
        let mut rest: &mut [Entry] = &mut entries;
        for k in 0..grid * grid {
            let (cell, tail) = rest.split_at_mut((starts[k + 1] - starts[k]) as usize);
            cells.push(cell);
            rest = tail;
        }
        cells
            .par_iter_mut()
            .with_min_len(256)
            .for_each(|c| c.sort_unstable_by(|a, b| b.zmax.total_cmp(&a.zmax)));
        Self {
            dir,
            slope,
            grid,
            starts,
            entries,
            tris,
            eps: tracer.epsilon(),
        }
    }

    /// The ray direction.
    pub fn direction(&self) -> DVec3 {
        self.dir
    }

    /// Number of grid entries (triangle copies binned), a measure of the memory and work.
    pub fn entry_count(&self) -> usize {
        self.entries.len()
    }

    /// The height field of the first surface met along `-dir` at the centres of an `m x m`
    /// grid of feet over the unit square: [`project_heights`] of this caster's direction.
    pub fn heights(&self, tracer: &PeriodicTracer, m: usize) -> Vec<f32> {
        project_heights(tracer, self.dir, m)
    }

    /// Wraps a foot point into [0, 1)²: (wrapped point, floor offset, cell entries).
    #[inline(always)]
    fn cell(&self, x: f64, y: f64) -> ([f64; 2], [i64; 2], &[Entry]) {
        let fx = fast_floor(x);
        let fy = fast_floor(y);
        let (qx, qy) = (x - fx, y - fy);
        let g = self.grid;
        let cx = ((qx * g as f64) as usize).min(g - 1);
        let cy = ((qy * g as f64) as usize).min(g - 1);
        let c = cy * g + cx;
        let r = self.starts[c] as usize..self.starts[c + 1] as usize;
        ([qx, qy], [fx as i64, fy as i64], &self.entries[r])
    }

    /// The reference ray of DESIGN §3 for this (view) direction: the line through (x, y, 0)
    /// along `-dir`, first hit coming from the viewer's side (the highest covering surface).
    /// Same result as [`PeriodicTracer::reference_ray`] with `view = dir`.
    pub fn first_hit(&self, tracer: &PeriodicTracer, x: f64, y: f64) -> Option<Hit> {
        let (tri, bary, cell) = self.first_hit_at(x, y)?;
        let local_position = tracer.point_on(tri, bary);
        Some(Hit {
            t: -local_position[2] / self.dir.z,
            triangle: tri,
            bary,
            cell,
            local_position,
        })
    }

    /// [`ParallelCaster::first_hit`]'s triangle, barycentrics and tile copy alone (no hit
    /// point): what a VDIM files a hit under.
    pub(crate) fn first_hit_at(&self, x: f64, y: f64) -> Option<(u32, [f64; 3], [i32; 2])> {
        let (q, base, entries) = self.cell(x, y);
        let mut best: Option<(f64, u32, f64, f64, [i32; 2])> = None;
        for e in entries {
            if best.is_some_and(|b| f64::from(e.zmax) < b.0) {
                break;
            }
            let t = &self.tris[e.tri as usize];
            let (lx, ly) = (q[0] + f64::from(e.off[0]), q[1] + f64::from(e.off[1]));
            if let Some((w1, w2)) = t.locate(lx, ly) {
                let z = t.height(w1, w2);
                if best.is_none_or(|b| z > b.0) {
                    best = Some((z, e.tri, w1, w2, e.off));
                }
            }
        }
        let (_, tri, w1, w2, off) = best?;
        let u = w1.clamp(0.0, 1.0);
        let v = w2.clamp(0.0, 1.0 - u);
        Some((
            tri,
            [1.0 - u - v, u, v],
            [
                (base[0] - i64::from(off[0])) as i32,
                (base[1] - i64::from(off[1])) as i32,
            ],
        ))
    }

    /// Whether a surface point (of tile copy (0, 0)) sees this direction: the geometric normal
    /// must face it and the ray from the point offset by the tracer epsilon along the
    /// geometric normal, ignoring its own triangle, must hit nothing. Same result as
    /// [`PeriodicTracer::sees`] (the shading normal is the caller's business).
    #[inline]
    pub fn sees(&self, p: &SurfacePoint) -> bool {
        self.sees_at(p.position, p.geometric_normal, p.triangle)
    }

    /// [`ParallelCaster::sees`] from the point's position, geometric normal and triangle.
    #[inline]
    pub fn sees_at(&self, position: DVec3, geometric_normal: DVec3, triangle: u32) -> bool {
        if geometric_normal.dot(self.dir) <= 0.0 {
            return false;
        }
        let o = position + geometric_normal * self.eps;
        !self.blocked(o, triangle)
    }

    /// Whether the ray `o + t dir`, `t > 0`, hits a triangle (other than `ignore` in copy (0, 0)).
    #[inline]
    pub fn blocked(&self, o: DVec3, ignore: u32) -> bool {
        let fx = o.x - o.z * self.slope[0];
        let fy = o.y - o.z * self.slope[1];
        let (q, base, entries) = self.cell(fx, fy);
        for e in entries {
            if f64::from(e.zmax) <= o.z {
                break;
            }
            if e.tri == ignore && i64::from(e.off[0]) == base[0] && i64::from(e.off[1]) == base[1] {
                continue;
            }
            let t = &self.tris[e.tri as usize];
            let (lx, ly) = (q[0] + f64::from(e.off[0]), q[1] + f64::from(e.off[1]));
            if let Some((w1, w2)) = t.locate(lx, ly)
                && t.height(w1, w2) > o.z
            {
                return true;
            }
        }
        false
    }
}
