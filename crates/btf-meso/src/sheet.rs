//! Periodic parametric sheets and their grid triangulation.
//!
//! A model is a map P(u, v) from the unit square to the tile with P's boundary on the tile
//! box sides, extended periodically: P(u + 1, v) = P(u, v) + (1, 0, 0), likewise in v. The
//! mesh samples P on an (n + 1) x (n + 1) grid with two counter-clockwise triangles per cell;
//! the last row and column are exact translated copies of the first ones, so opposite tile
//! sides match bit for bit. Shading normals are the unit normal of P (P_u x P_v by central
//! differences), the exact surface normal at each vertex, except where the grid does not
//! resolve P (a crease, or a feature smaller than a cell): where the exact normal is more than
//! [`MAX_NORMAL_DEVIATION_DEG`] degrees from the periodic area-weighted normal of the
//! triangles around the vertex, the area-weighted normal is used, so shading normals always
//! agree with the triangle orientation.

use crate::mesh::Mesh;
use crate::vec3::{add, cross, dot, normalize, sub};

/// Largest accepted angle between a vertex's exact normal and its area-weighted normal.
pub(crate) const MAX_NORMAL_DEVIATION_DEG: f64 = 60.0;

/// A parametric tile surface.
pub(crate) trait Sheet {
    /// The point for (u, v) in [0, 1)^2.
    fn point(&self, u: f64, v: f64) -> [f64; 3];

    /// The point for any (u, v), by periodic extension.
    fn periodic_point(&self, u: f64, v: f64) -> [f64; 3] {
        let (iu, iv) = (u.floor(), v.floor());
        let p = self.point(u - iu, v - iv);
        [p[0] + iu, p[1] + iv, p[2]]
    }

    /// The unit normal at (u, v) (direction of P_u x P_v).
    fn normal(&self, u: f64, v: f64) -> [f64; 3] {
        for h in [1e-6, 1e-4, 1e-2] {
            let du = sub(self.periodic_point(u + h, v), self.periodic_point(u - h, v));
            let dv = sub(self.periodic_point(u, v + h), self.periodic_point(u, v - h));
            if let Some(n) = normalize(cross(du, dv)) {
                return n;
            }
        }
        [0.0, 0.0, 1.0]
    }
}

/// Triangulates `sheet` on an (n + 1) x (n + 1) grid (vertex (i, j) has index j (n + 1) + i).
pub(crate) fn grid_mesh(sheet: &impl Sheet, n: usize) -> Mesh {
    let m = n + 1;
    let mut points = Vec::with_capacity(n * n);
    let mut exact = Vec::with_capacity(n * n);
    for j in 0..n {
        for i in 0..n {
            let (u, v) = (i as f64 / n as f64, j as f64 / n as f64);
            points.push(sheet.point(u, v));
            exact.push(sheet.normal(u, v));
        }
    }
    let Mesh {
        positions,
        mut normals,
        triangles,
        ..
    } = crate::grid::periodic_grid(n, &points, &exact);
    // Area-weighted normals on the periodic grid: seam copies share one accumulator.
    let canonical = |v: u32| -> usize {
        let (i, j) = (v as usize % m, v as usize / m);
        (j % n) * m + i % n
    };
    let mut area = vec![[0.0; 3]; m * m];
    for t in &triangles {
        let [a, b, c] = t.map(|v| positions[v as usize]);
        let w = cross(sub(b, a), sub(c, a));
        for &v in t {
            let k = canonical(v);
            area[k] = add(area[k], w);
        }
    }
    let min_cos = MAX_NORMAL_DEVIATION_DEG.to_radians().cos();
    for (v, normal) in normals.iter_mut().enumerate() {
        if let Some(g) = normalize(area[canonical(v as u32)])
            && dot(*normal, g) < min_cos
        {
            *normal = g;
        }
    }
    Mesh {
        positions,
        normals,
        uvs: None,
        triangles,
    }
}
