//! Test meshes built in code: grid tiles over a parametric surface.
#![allow(dead_code)]

use btf_meso::Mesh;

/// A small deterministic xorshift generator.
pub struct Rng(pub u64);

impl Rng {
    /// Uniform in [0, 1).
    pub fn next_f64(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// Vertex id of grid point (i, j) of an n x n cell grid.
pub fn vid(n: usize, i: usize, j: usize) -> u32 {
    (j * (n + 1) + i) as u32
}

/// A grid tile of n x n cells over the parametric surface `surf(a, b)`, with grid coordinates
/// `coord(i, j) -> (a, b)` (so callers can jitter) and per-quad diagonal choice `diag(i, j)`
/// (true: split along (i,j)-(i+1,j+1)). Triangles are counter-clockwise in (a, b). Normals are
/// area-weighted vertex normals.
pub fn grid_tile(
    n: usize,
    coord: impl Fn(usize, usize) -> (f64, f64),
    surf: impl Fn(f64, f64) -> [f64; 3],
    diag: impl Fn(usize, usize) -> bool,
) -> Mesh {
    let mut positions = Vec::with_capacity((n + 1) * (n + 1));
    for j in 0..=n {
        for i in 0..=n {
            let (a, b) = coord(i, j);
            positions.push(surf(a, b));
        }
    }
    let mut triangles = Vec::with_capacity(2 * n * n);
    for j in 0..n {
        for i in 0..n {
            let (v00, v10, v11, v01) = (
                vid(n, i, j),
                vid(n, i + 1, j),
                vid(n, i + 1, j + 1),
                vid(n, i, j + 1),
            );
            if diag(i, j) {
                triangles.push([v00, v10, v11]);
                triangles.push([v00, v11, v01]);
            } else {
                triangles.push([v00, v10, v01]);
                triangles.push([v10, v11, v01]);
            }
        }
    }
    let normals = vertex_normals(&positions, &triangles);
    Mesh {
        positions,
        normals,
        uvs: None,
        triangles,
    }
}

/// Area-weighted vertex normals.
pub fn vertex_normals(positions: &[[f64; 3]], triangles: &[[u32; 3]]) -> Vec<[f64; 3]> {
    let mut nrm = vec![[0.0f64; 3]; positions.len()];
    for t in triangles {
        let p = [
            positions[t[0] as usize],
            positions[t[1] as usize],
            positions[t[2] as usize],
        ];
        let e1 = [p[1][0] - p[0][0], p[1][1] - p[0][1], p[1][2] - p[0][2]];
        let e2 = [p[2][0] - p[0][0], p[2][1] - p[0][1], p[2][2] - p[0][2]];
        let c = [
            e1[1] * e2[2] - e1[2] * e2[1],
            e1[2] * e2[0] - e1[0] * e2[2],
            e1[0] * e2[1] - e1[1] * e2[0],
        ];
        for &v in t {
            for k in 0..3 {
                nrm[v as usize][k] += c[k];
            }
        }
    }
    for n in &mut nrm {
        let l = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
        if l > 0.0 {
            for c in n.iter_mut() {
                *c /= l;
            }
        } else {
            *n = [0.0, 0.0, 1.0];
        }
    }
    nrm
}

/// Regular grid coordinates (i / n, j / n).
pub fn regular(n: usize) -> impl Fn(usize, usize) -> (f64, f64) {
    move |i, j| (i as f64 / n as f64, j as f64 / n as f64)
}

/// Flat tile z = 0, x = a, y = b.
pub fn flat(a: f64, b: f64) -> [f64; 3] {
    [a, b, 0.0]
}

/// Jittered grid coordinates: interior points moved by up to `amount` cells in each axis,
/// side points moved along their side only (the same on opposite sides), corners fixed.
/// Deterministic for `seed`.
pub fn jittered(n: usize, amount: f64, seed: u64) -> impl Fn(usize, usize) -> (f64, f64) {
    let mut rng = Rng(seed);
    let h = 1.0 / n as f64;
    let mut table = vec![(0.0, 0.0); (n + 1) * (n + 1)];
    // Offsets along the sides, shared by opposite sides.
    let side_x: Vec<f64> = (0..=n)
        .map(|_| (rng.next_f64() - 0.5) * 2.0 * amount * h)
        .collect();
    let side_y: Vec<f64> = (0..=n)
        .map(|_| (rng.next_f64() - 0.5) * 2.0 * amount * h)
        .collect();
    for j in 0..=n {
        for i in 0..=n {
            let mut a = i as f64 * h;
            let mut b = j as f64 * h;
            let bi = i == 0 || i == n;
            let bj = j == 0 || j == n;
            if bi && bj {
            } else if bi {
                b += side_y[j];
            } else if bj {
                a += side_x[i];
            } else {
                a += (rng.next_f64() - 0.5) * 2.0 * amount * h;
                b += (rng.next_f64() - 0.5) * 2.0 * amount * h;
            }
            table[j * (n + 1) + i] = (a, b);
        }
    }
    move |i, j| table[j * (n + 1) + i]
}

/// Random diagonal choice per quad, deterministic for `seed`.
pub fn random_diagonals(n: usize, seed: u64) -> impl Fn(usize, usize) -> bool {
    let mut rng = Rng(seed);
    let table: Vec<bool> = (0..n * n).map(|_| rng.next_f64() < 0.5).collect();
    move |i, j| table[j * n + i]
}

/// A tent ridge along x: z = h(x) * max(0, 1 - |y - 0.5| / w), with h(0) = h(1) = h0 so the
/// x = 0 and x = 1 sides are identical. Kinks sit on grid rows when w * n and 0.5 * n are integers.
pub fn ridge(h0: f64, w: f64) -> impl Fn(f64, f64) -> [f64; 3] {
    move |a, b| {
        let s = (std::f64::consts::PI * a).sin();
        let h = h0 * (1.0 + 0.5 * s * s);
        [a, b, h * (1.0 - (b - 0.5).abs() / w).max(0.0)]
    }
}

/// A fold (overhang) along x: x = a + A(b) sin(2 pi a) with A > 1/(2 pi), so x goes backwards
/// near a = 0.5: not a height field. Opposite sides match (a = 0 and 1 give x = 0 and 1,
/// b = 0 and 1 give the same curve).
pub fn fold(a: f64, b: f64) -> [f64; 3] {
    use std::f64::consts::PI;
    let amp = 0.22 + 0.04 * (2.0 * PI * b).sin();
    let x = a + amp * (2.0 * PI * a).sin();
    let z = 0.25 * (PI * a).sin().powi(2) + 0.05 * (2.0 * PI * b).sin() * (PI * a).sin();
    [x, b, z]
}

/// Signed area of triangle t projected on the xy plane.
pub fn projected_area(mesh: &Mesh, t: [u32; 3]) -> f64 {
    let p = |k: usize| mesh.positions[t[k] as usize];
    0.5 * ((p(1)[0] - p(0)[0]) * (p(2)[1] - p(0)[1]) - (p(1)[1] - p(0)[1]) * (p(2)[0] - p(0)[0]))
}
