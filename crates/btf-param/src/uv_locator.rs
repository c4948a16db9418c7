//! Point location in parameter space: a uniform grid of triangle buckets over [0, 1]^2.

/// Barycentric tolerance: a point whose smallest barycentric coordinate is at least `-INSIDE_TOLERANCE`
/// counts as inside the triangle (so points on shared edges are never lost).
pub const INSIDE_TOLERANCE: f64 = 1e-9;

/// One triangle in parameter space with its precomputed inverse edge matrix.
#[derive(Debug, Clone, Copy)]
struct UvTriangle {
    id: u32,
    u0: [f64; 2],
    e1: [f64; 2],
    e2: [f64; 2],
    /// Inverse of [e1 e2] (row-major).
    inv: [f64; 4],
}

impl UvTriangle {
    fn bary(&self, p: [f64; 2]) -> [f64; 3] {
        let d = [p[0] - self.u0[0], p[1] - self.u0[1]];
        let l1 = self.inv[0] * d[0] + self.inv[1] * d[1];
        let l2 = self.inv[2] * d[0] + self.inv[3] * d[1];
        [1.0 - l1 - l2, l1, l2]
    }

    fn vertex(&self, k: usize) -> [f64; 2] {
        match k {
            0 => self.u0,
            1 => [self.u0[0] + self.e1[0], self.u0[1] + self.e1[1]],
            _ => [self.u0[0] + self.e2[0], self.u0[1] + self.e2[1]],
        }
    }

    /// Closest point of the triangle to `p`, with its distance.
    fn closest(&self, p: [f64; 2]) -> ([f64; 2], f64) {
        let b = self.bary(p);
        if b.iter().all(|&x| x >= 0.0) {
            return (p, 0.0);
        }
        let mut best = (self.u0, f64::INFINITY);
        for k in 0..3 {
            let a = self.vertex(k);
            let c = self.vertex((k + 1) % 3);
            let ab = [c[0] - a[0], c[1] - a[1]];
            let len2 = ab[0] * ab[0] + ab[1] * ab[1];
            let s = if len2 > 0.0 {
                (((p[0] - a[0]) * ab[0] + (p[1] - a[1]) * ab[1]) / len2).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let q = [a[0] + s * ab[0], a[1] + s * ab[1]];
            let d = ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2)).sqrt();
            if d < best.1 {
                best = (q, d);
            }
        }
        best
    }
}

/// Result of locating a point: triangle id, barycentric coordinates (of the point, or of the
/// closest point of the triangle for a fallback) and whether the point was inside.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Located {
    /// Triangle id (index into `mesh.triangles`).
    pub triangle: u32,
    /// Barycentric coordinates, summing to 1.
    pub bary: [f64; 3],
    /// True when the point lies inside the triangle (within [`INSIDE_TOLERANCE`]); false for
    /// the nearest-triangle fallback.
    pub inside: bool,
}

/// Uniform bucket grid over [0, 1]^2 for point location among the parameter-space triangles.
#[derive(Debug, Clone)]
pub struct UvLocator {
    g: usize,
    cell_start: Vec<usize>,
    cell_tris: Vec<u32>,
    tris: Vec<UvTriangle>,
}

impl UvLocator {
    /// Builds the locator over the triangles `tris` with per-vertex coordinates `uv`; triangles
    /// with zero or non-finite parameter-space area are left out. Indices must be in range.
    pub fn new(uv: &[[f64; 2]], tris: &[[u32; 3]]) -> Self {
        let mut kept: Vec<UvTriangle> = Vec::with_capacity(tris.len());
        for (id, t) in tris.iter().enumerate() {
            let u0 = uv[t[0] as usize];
            let u1 = uv[t[1] as usize];
            let u2 = uv[t[2] as usize];
            let e1 = [u1[0] - u0[0], u1[1] - u0[1]];
            let e2 = [u2[0] - u0[0], u2[1] - u0[1]];
            let det = e1[0] * e2[1] - e2[0] * e1[1];
            if det == 0.0 || !det.is_finite() {
                continue;
            }
            let inv = [e2[1] / det, -e2[0] / det, -e1[1] / det, e1[0] / det];
            if !inv.iter().all(|x| x.is_finite()) {
                continue;
            }
            kept.push(UvTriangle {
                id: id as u32,
                u0,
                e1,
                e2,
                inv,
            });
        }
        let g = ((kept.len() as f64 / 2.0).sqrt().round() as usize).clamp(1, 2048);
        let cell = |x: f64| ((x * g as f64).floor().max(0.0) as usize).min(g - 1);
        let ranges: Vec<[usize; 4]> = kept
            .iter()
            .map(|t| {
                let vs = [t.vertex(0), t.vertex(1), t.vertex(2)];
                let pad = INSIDE_TOLERANCE;
                let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
                for v in vs {
                    x0 = x0.min(v[0]);
                    x1 = x1.max(v[0]);
                    y0 = y0.min(v[1]);
                    y1 = y1.max(v[1]);
                }
                [
                    cell(x0 - pad),
                    cell(x1 + pad),
                    cell(y0 - pad),
                    cell(y1 + pad),
                ]
            })
            .collect();
        let mut counts = vec![0usize; g * g + 1];
        for r in &ranges {
            for cy in r[2]..=r[3] {
                for cx in r[0]..=r[1] {
                    counts[cy * g + cx + 1] += 1;
                }
            }
        }
        for i in 1..counts.len() {
            counts[i] += counts[i - 1];
        }
        let mut fill = counts.clone();
        let mut cell_tris = vec![0u32; counts[g * g]];
        for (k, r) in ranges.iter().enumerate() {
            for cy in r[2]..=r[3] {
                for cx in r[0]..=r[1] {
                    let c = cy * g + cx;
                    cell_tris[fill[c]] = k as u32;
                    fill[c] += 1;
                }
            }
        }
        UvLocator {
            g,
            cell_start: counts,
            cell_tris,
            tris: kept,
        }
    }

    /// Number of triangles with a usable (non-degenerate) parameter-space area.
    pub fn valid_triangles(&self) -> usize {
        self.tris.len()
    }

    fn cell_of(&self, x: f64) -> usize {
        if !x.is_finite() {
            return 0;
        }
        ((x * self.g as f64).floor().max(0.0) as usize).min(self.g - 1)
    }

    fn cell(&self, cx: usize, cy: usize) -> &[u32] {
        let c = cy * self.g + cx;
        &self.cell_tris[self.cell_start[c]..self.cell_start[c + 1]]
    }

    /// The triangle containing `p` (largest smallest-barycentric among those within the
    /// tolerance, ties to the lowest triangle id), or else the nearest triangle in parameter
    /// space with the barycentrics of its closest point. `None` only when no triangle is valid.
    pub fn locate(&self, p: [f64; 2]) -> Option<Located> {
        if self.tris.is_empty() {
            return None;
        }
        let (cx, cy) = (self.cell_of(p[0]), self.cell_of(p[1]));
        let mut best: Option<(f64, u32, [f64; 3])> = None;
        for &k in self.cell(cx, cy) {
            let t = &self.tris[k as usize];
            let b = t.bary(p);
            let m = b[0].min(b[1]).min(b[2]);
            if m >= -INSIDE_TOLERANCE {
                let better = match best {
                    None => true,
                    Some((bm, bid, _)) => m > bm || (m == bm && t.id < bid),
                };
                if better {
                    best = Some((m, t.id, b));
                }
            }
        }
        if let Some((_, id, bary)) = best {
            return Some(Located {
                triangle: id,
                bary,
                inside: true,
            });
        }
        Some(self.nearest(p, cx, cy))
    }

    /// Nearest triangle by ring search over the cells around (cx, cy).
    fn nearest(&self, p: [f64; 2], cx: usize, cy: usize) -> Located {
        let h = 1.0 / self.g as f64;
        let mut best: (f64, u32, [f64; 2], usize) = (f64::INFINITY, u32::MAX, p, 0);
        let g = self.g as isize;
        for r in 0..=g {
            let (x0, x1) = (cx as isize - r, cx as isize + r);
            let (y0, y1) = (cy as isize - r, cy as isize + r);
            for y in y0..=y1 {
                for x in x0..=x1 {
                    let on_ring = x == x0 || x == x1 || y == y0 || y == y1;
                    if !on_ring || x < 0 || y < 0 || x >= g || y >= g {
                        continue;
                    }
                    for &k in self.cell(x as usize, y as usize) {
                        let t = &self.tris[k as usize];
                        let (q, d) = t.closest(p);
                        if d < best.0 || (d == best.0 && t.id < best.1) {
                            best = (d, t.id, q, k as usize);
                        }
                    }
                }
            }
            if best.0.is_finite() && best.0 <= r as f64 * h {
                break;
            }
        }
        if !best.0.is_finite() {
            // Unreachable with a non-empty grid, but stay total: brute force.
            for (k, t) in self.tris.iter().enumerate() {
                let (q, d) = t.closest(p);
                if d < best.0 {
                    best = (d, t.id, q, k);
                }
            }
        }
        let t = &self.tris[best.3];
        let mut b = t.bary(best.2);
        for x in &mut b {
            *x = x.max(0.0);
        }
        let s = b[0] + b[1] + b[2];
        if s > 0.0 {
            for x in &mut b {
                *x /= s;
            }
        } else {
            b = [1.0, 0.0, 0.0];
        }
        Located {
            triangle: best.1,
            bary: b,
            inside: false,
        }
    }
}
