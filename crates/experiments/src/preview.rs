//! Pictures for people: a software z-buffer rendering of a tile with the iso-lines of its
//! parameterization drawn on the surface (like the report's Figure 3a).
//!
//! The camera is orthographic and looks at the tile along `-view`; the tile's bounding box is
//! fitted into the image. Shading is a simple headlight Lambert term so the relief reads well;
//! the s iso-lines are blue and the t iso-lines red (the report's colours).

use btf_core::Direction;
use glam::DVec3;

/// An sRGB 8-bit picture, row 0 at the top.
pub struct Picture {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// Pixels, row-major, row 0 first.
    pub pixels: Vec<[u8; 3]>,
}

/// What to render.
pub struct IsoLineView<'a> {
    /// Vertex positions.
    pub positions: &'a [[f64; 3]],
    /// Vertex normals.
    pub normals: &'a [[f64; 3]],
    /// Per-vertex (s, t).
    pub uv: &'a [[f64; 2]],
    /// Triangles.
    pub triangles: &'a [[u32; 3]],
    /// Number of iso-lines per unit of s and t.
    pub lines: f64,
}

/// Renders the surface seen from `view` (a direction towards the viewer) into a `size` × `size`
/// picture with the parameterization's iso-lines on it.
pub fn render_iso_lines(scene: &IsoLineView<'_>, view: Direction, size: usize) -> Picture {
    let w = DVec3::from(view.to_vec()).normalize_or_zero();
    // Camera basis: right = up_world × w, up = w × right.
    let up_world = if w.z.abs() > 0.999 {
        DVec3::Y
    } else {
        DVec3::Z
    };
    let right = up_world.cross(w).normalize_or_zero();
    let up = w.cross(right);
    let project = |p: [f64; 3]| {
        let p = DVec3::from(p);
        [p.dot(right), p.dot(up), p.dot(w)]
    };
    let projected: Vec<[f64; 3]> = scene.positions.iter().map(|&p| project(p)).collect();
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for p in &projected {
        for k in 0..2 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    let extent = (hi[0] - lo[0]).max(hi[1] - lo[1]).max(1e-12) * 1.04;
    let centre = [(lo[0] + hi[0]) / 2.0, (lo[1] + hi[1]) / 2.0];
    let scale = size as f64 / extent;
    let to_pixel = |p: [f64; 3]| {
        [
            (p[0] - centre[0]) * scale + size as f64 / 2.0,
            size as f64 / 2.0 - (p[1] - centre[1]) * scale,
            p[2],
        ]
    };
    let screen: Vec<[f64; 3]> = projected.iter().map(|&p| to_pixel(p)).collect();
    let background = [250u8, 250, 250];
    let mut depth = vec![f64::NEG_INFINITY; size * size];
    let mut pixels = vec![background; size * size];
    for tri in scene.triangles {
        let [a, b, c] = tri.map(|k| k as usize);
        let (pa, pb, pc) = (screen[a], screen[b], screen[c]);
        let area = (pb[0] - pa[0]) * (pc[1] - pa[1]) - (pb[1] - pa[1]) * (pc[0] - pa[0]);
        if area.abs() < 1e-12 {
            continue;
        }
        let x0 = pa[0].min(pb[0]).min(pc[0]).floor().max(0.0) as usize;
        let x1 = (pa[0].max(pb[0]).max(pc[0]).ceil() as usize).min(size.saturating_sub(1));
        let y0 = pa[1].min(pb[1]).min(pc[1]).floor().max(0.0) as usize;
        let y1 = (pa[1].max(pb[1]).max(pc[1]).ceil() as usize).min(size.saturating_sub(1));
        for y in y0..=y1 {
            for x in x0..=x1 {
                let (px, py) = (x as f64 + 0.5, y as f64 + 0.5);
                let l1 = ((pc[0] - pb[0]) * (py - pb[1]) - (pc[1] - pb[1]) * (px - pb[0])) / area;
                let l2 = ((pa[0] - pc[0]) * (py - pc[1]) - (pa[1] - pc[1]) * (px - pc[0])) / area;
                let l3 = 1.0 - l1 - l2;
                if l1 < -1e-9 || l2 < -1e-9 || l3 < -1e-9 {
                    continue;
                }
                let z = l1 * pa[2] + l2 * pb[2] + l3 * pc[2];
                let k = y * size + x;
                if z <= depth[k] {
                    continue;
                }
                depth[k] = z;
                let n = DVec3::from([0, 1, 2].map(|d| {
                    l1 * scene.normals[a][d] + l2 * scene.normals[b][d] + l3 * scene.normals[c][d]
                }))
                .normalize_or_zero();
                let uv =
                    [0, 1].map(|d| l1 * scene.uv[a][d] + l2 * scene.uv[b][d] + l3 * scene.uv[c][d]);
                pixels[k] = shade(n, w, uv, scene.lines);
            }
        }
    }
    Picture {
        width: size,
        height: size,
        pixels,
    }
}

fn shade(n: DVec3, w: DVec3, uv: [f64; 2], lines: f64) -> [u8; 3] {
    // Two-sided headlight shading: back faces (seen through undercuts) are drawn darker.
    let c = n.dot(w);
    let light = if c >= 0.0 {
        0.35 + 0.65 * c
    } else {
        0.25 + 0.25 * (-c)
    };
    let on_line = |x: f64| {
        let f = (x * lines).fract();
        f.min(1.0 - f) < 0.06
    };
    let base = if on_line(uv[0]) {
        [0.15, 0.3, 1.0]
    } else if on_line(uv[1]) {
        [1.0, 0.2, 0.15]
    } else {
        [0.92, 0.92, 0.88]
    };
    base.map(|b| (b * light * 255.0).round().clamp(0.0, 255.0) as u8)
}

/// Places pictures of equal height side by side.
pub fn side_by_side(pictures: &[Picture]) -> Picture {
    let height = pictures.iter().map(|p| p.height).max().unwrap_or(0);
    let width: usize = pictures.iter().map(|p| p.width).sum();
    let mut pixels = vec![[255u8; 3]; width * height];
    let mut x0 = 0;
    for p in pictures {
        for y in 0..p.height {
            for x in 0..p.width {
                pixels[y * width + x0 + x] = p.pixels[y * p.width + x];
            }
        }
        x0 += p.width;
    }
    Picture {
        width,
        height,
        pixels,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flat_square_seen_from_above_fills_the_frame_with_lines() {
        let positions = [
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [1.0, 1.0, 0.0],
            [0.0, 1.0, 0.0],
        ];
        let normals = [[0.0, 0.0, 1.0]; 4];
        let uv = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
        let triangles = [[0, 1, 2], [0, 2, 3]];
        let scene = IsoLineView {
            positions: &positions,
            normals: &normals,
            uv: &uv,
            triangles: &triangles,
            lines: 4.0,
        };
        let pic = render_iso_lines(&scene, Direction::from_degrees(0.0, 0.0), 100);
        let background = pic.pixels.iter().filter(|p| **p == [250, 250, 250]).count();
        // The square covers 1/1.04² of the frame: the margin is the only background.
        let covered = 1.0 - background as f64 / 10_000.0;
        assert!(
            (covered - 1.0 / 1.04f64.powi(2)).abs() < 0.03,
            "covered {covered}"
        );
        let blue = pic
            .pixels
            .iter()
            .filter(|p| p[2] > 200 && p[0] < 100)
            .count();
        let red = pic
            .pixels
            .iter()
            .filter(|p| p[0] > 200 && p[2] < 100)
            .count();
        assert!(blue > 500 && red > 400, "blue {blue} red {red}");
    }
}
