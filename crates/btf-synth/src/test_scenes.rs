//! Test fixtures built in code: a flat plane, a raised box (plateau) with uv = (x, y), a thin
//! plate above a plane, and a small UV-space rasterizer producing geometry images.

use crate::Scene;
use btf_meso::{Albedo, Brdf, Material, Mesh};
use btf_param::GeometryImage;

/// Appends a quad (counter-clockwise from outside) with its own four vertices, flat normal
/// `n` and uv = (x, y) of each vertex.
fn quad(m: &mut Mesh, uv: &mut Vec<[f64; 2]>, p: [[f64; 3]; 4], n: [f64; 3]) {
    let base = m.positions.len() as u32;
    for q in p {
        m.positions.push(q);
        m.normals.push(n);
        uv.push([q[0], q[1]]);
    }
    m.triangles.push([base, base + 1, base + 2]);
    m.triangles.push([base, base + 2, base + 3]);
}

/// Horizontal quad [x0, x1] x [y0, y1] at height z, facing `up` (true: +z).
#[allow(clippy::too_many_arguments)]
fn hquad(
    m: &mut Mesh,
    uv: &mut Vec<[f64; 2]>,
    x0: f64,
    x1: f64,
    y0: f64,
    y1: f64,
    z: f64,
    up: bool,
) {
    if up {
        quad(
            m,
            uv,
            [[x0, y0, z], [x1, y0, z], [x1, y1, z], [x0, y1, z]],
            [0.0, 0.0, 1.0],
        );
    } else {
        quad(
            m,
            uv,
            [[x0, y0, z], [x0, y1, z], [x1, y1, z], [x1, y0, z]],
            [0.0, 0.0, -1.0],
        );
    }
}

/// A flat plane at z = `z`, split into k x k quads; uv = (x, y).
pub fn plane(k: usize, z: f64) -> (Mesh, Vec<[f64; 2]>) {
    let mut m = Mesh::default();
    let mut uv = Vec::new();
    for j in 0..k {
        for i in 0..k {
            let (x0, x1) = (i as f64 / k as f64, (i + 1) as f64 / k as f64);
            let (y0, y1) = (j as f64 / k as f64, (j + 1) as f64 / k as f64);
            hquad(&mut m, &mut uv, x0, x1, y0, y1, z, true);
        }
    }
    (m, uv)
}

/// Box footprint of the plateau.
pub const BOX_LO: f64 = 0.25;
/// Box footprint of the plateau.
pub const BOX_HI: f64 = 0.75;

/// A raised box [0.25, 0.75]² of height h on the plane z = 0. uv = (x, y) at every vertex,
/// so the walls have no parameter area and VDIM = global xy of the first hit.
pub fn plateau(h: f64) -> (Mesh, Vec<[f64; 2]>) {
    let mut m = Mesh::default();
    let mut uv = Vec::new();
    let cuts = [0.0, BOX_LO, BOX_HI, 1.0];
    for j in 0..3 {
        for i in 0..3 {
            let z = if i == 1 && j == 1 { h } else { 0.0 };
            hquad(
                &mut m,
                &mut uv,
                cuts[i],
                cuts[i + 1],
                cuts[j],
                cuts[j + 1],
                z,
                true,
            );
        }
    }
    let (a, b) = (BOX_LO, BOX_HI);
    // Walls, counter-clockwise seen from outside.
    quad(
        &mut m,
        &mut uv,
        [[a, a, 0.0], [b, a, 0.0], [b, a, h], [a, a, h]],
        [0.0, -1.0, 0.0],
    );
    quad(
        &mut m,
        &mut uv,
        [[b, a, 0.0], [b, b, 0.0], [b, b, h], [b, a, h]],
        [1.0, 0.0, 0.0],
    );
    quad(
        &mut m,
        &mut uv,
        [[b, b, 0.0], [a, b, 0.0], [a, b, h], [b, b, h]],
        [0.0, 1.0, 0.0],
    );
    quad(
        &mut m,
        &mut uv,
        [[a, b, 0.0], [a, a, 0.0], [a, a, h], [a, b, h]],
        [-1.0, 0.0, 0.0],
    );
    (m, uv)
}

/// A plane at z = 0 and a closed thin plate [0.25, 0.75]² x [z, z + thickness] above it.
pub fn thin_plate(z: f64, thickness: f64) -> Mesh {
    let (mut m, mut uv) = plane(2, 0.0);
    let (a, b) = (BOX_LO, BOX_HI);
    let top = z + thickness;
    hquad(&mut m, &mut uv, a, b, a, b, top, true);
    hquad(&mut m, &mut uv, a, b, a, b, z, false);
    quad(
        &mut m,
        &mut uv,
        [[a, a, z], [b, a, z], [b, a, top], [a, a, top]],
        [0.0, -1.0, 0.0],
    );
    quad(
        &mut m,
        &mut uv,
        [[b, a, z], [b, b, z], [b, b, top], [b, a, top]],
        [1.0, 0.0, 0.0],
    );
    quad(
        &mut m,
        &mut uv,
        [[b, b, z], [a, b, z], [a, b, top], [b, b, top]],
        [0.0, 1.0, 0.0],
    );
    quad(
        &mut m,
        &mut uv,
        [[a, b, z], [a, a, z], [a, a, top], [a, b, top]],
        [-1.0, 0.0, 0.0],
    );
    m
}

/// [`plateau`]`(h)` with its [`Scene`] of a grey Lambertian of albedo `a`.
pub fn lambert_plateau(h: f64, a: f32) -> (Mesh, Vec<[f64; 2]>, Scene) {
    let (mesh, uv) = plateau(h);
    let scene = Scene::new(&mesh, lambert([a; 3])).unwrap();
    (mesh, uv, scene)
}

/// A constant-albedo Lambertian material.
pub fn lambert(albedo: [f32; 3]) -> Material {
    Material {
        albedo: Albedo::Constant(albedo),
        brdf: Brdf::Lambert,
    }
}

/// Rasterizes the mesh in uv space into an M x M geometry image (texel centres), skipping
/// triangles of zero parameter area. Uncovered texels get triangle u32::MAX.
pub fn geometry_image(mesh: &Mesh, uv: &[[f64; 2]], albedo: [f32; 3], m: usize) -> GeometryImage {
    let mut gi = GeometryImage {
        resolution: m,
        position: vec![[0.0; 3]; m * m],
        normal: vec![[0.0, 0.0, 1.0]; m * m],
        albedo: vec![albedo; m * m],
        triangle: vec![u32::MAX; m * m],
        bary: vec![[1.0, 0.0, 0.0]; m * m],
        supersample: 1,
        coverage: 1.0,
    };
    for (ti, t) in mesh.triangles.iter().enumerate() {
        let [a, b, c] = t.map(|v| uv[v as usize]);
        let area = (b[0] - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (b[1] - a[1]);
        if area.abs() < 1e-14 {
            continue;
        }
        for k in 0..m * m {
            let s = ((k % m) as f64 + 0.5) / m as f64;
            let tt = ((k / m) as f64 + 0.5) / m as f64;
            let w1 = ((s - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (tt - a[1])) / area;
            let w2 = ((b[0] - a[0]) * (tt - a[1]) - (s - a[0]) * (b[1] - a[1])) / area;
            let w0 = 1.0 - w1 - w2;
            if w0 >= -1e-12 && w1 >= -1e-12 && w2 >= -1e-12 && gi.triangle[k] == u32::MAX {
                let [pa, pb, pc] = t.map(|v| mesh.positions[v as usize]);
                let [na, nb, nc] = t.map(|v| mesh.normals[v as usize]);
                gi.position[k] = [0, 1, 2].map(|i| w0 * pa[i] + w1 * pb[i] + w2 * pc[i]);
                gi.normal[k] = [0, 1, 2].map(|i| w0 * na[i] + w1 * nb[i] + w2 * nc[i]);
                gi.triangle[k] = ti as u32;
                gi.bary[k] = [w0, w1, w2];
            }
        }
    }
    gi
}

/// The reference BTF of `scene` (`n` × `n`, one sample per texel) with exact shadows and with
/// a shadow map of `map` × `map` texels.
pub fn exact_and_shadow_mapped(
    scene: &Scene,
    views: &[btf_core::Direction],
    lights: &[btf_core::Direction],
    n: usize,
    map: usize,
) -> (Vec<btf_core::Rgb>, Vec<btf_core::Rgb>) {
    use crate::reference::{ReferenceParams, Visibility, reference_btf_all};
    let exact = ReferenceParams {
        resolution: n,
        samples_per_axis: 1,
        visibility: Visibility::Exact,
    };
    let fast = ReferenceParams {
        visibility: Visibility::ShadowMap { resolution: map },
        ..exact
    };
    (
        reference_btf_all(scene, views, lights, &exact).unwrap(),
        reference_btf_all(scene, views, lights, &fast).unwrap(),
    )
}
