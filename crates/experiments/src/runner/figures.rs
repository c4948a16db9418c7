//! Small picture helpers shared by the report figures: an 8-bit RGB canvas, image panels of
//! linear values, parameter coordinates, displacements and log-scale scalar maps, panels side
//! by side, and a line plot with tick labels and axis titles, all text in the embedded
//! TrueType font (DejaVu Sans through plotters' ab_glyph rasterizer).
//!
//! Every image is written row 0 first (DESIGN §3), sRGB-encoded 8-bit.

use anyhow::Result;
use btf_core::io::{linear_to_srgb8, write_png_rgb8};
use btf_meso::Rgb;
use std::path::Path;

/// The blue that marks undefined (hole) texels, as in report Figure 4.
pub const HOLE_BLUE: [u8; 3] = [30, 80, 255];

/// An 8-bit RGB picture, row-major, row 0 first.
#[derive(Debug, Clone, PartialEq)]
pub struct Canvas {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// `width * height` pixels.
    pub pixels: Vec<[u8; 3]>,
}

impl Canvas {
    /// A canvas filled with `background`.
    pub fn new(width: usize, height: usize, background: [u8; 3]) -> Self {
        Self {
            width,
            height,
            pixels: vec![background; width * height],
        }
    }

    /// Sets a pixel; outside the canvas does nothing.
    pub fn set(&mut self, x: i64, y: i64, c: [u8; 3]) {
        if x >= 0 && y >= 0 && (x as usize) < self.width && (y as usize) < self.height {
            self.pixels[y as usize * self.width + x as usize] = c;
        }
    }

    /// Copies `other` with its top-left corner at (x0, y0).
    pub fn blit(&mut self, x0: usize, y0: usize, other: &Canvas) {
        for y in 0..other.height {
            for x in 0..other.width {
                self.set(
                    (x0 + x) as i64,
                    (y0 + y) as i64,
                    other.pixels[y * other.width + x],
                );
            }
        }
    }

    /// A line from (x0, y0) to (x1, y1), `thick` pixels wide.
    pub fn line(&mut self, (x0, y0): (f64, f64), (x1, y1): (f64, f64), c: [u8; 3], thick: i64) {
        let steps = ((x1 - x0).abs().max((y1 - y0).abs()).ceil() as usize).max(1);
        for k in 0..=steps {
            let w = k as f64 / steps as f64;
            let (x, y) = (x0 + (x1 - x0) * w, y0 + (y1 - y0) * w);
            for dy in 0..thick {
                for dx in 0..thick {
                    self.set(
                        x.round() as i64 + dx - thick / 2,
                        y.round() as i64 + dy - thick / 2,
                        c,
                    );
                }
            }
        }
    }

    /// A filled square of side `2 r + 1` centred on (x, y).
    pub fn dot(&mut self, (x, y): (f64, f64), r: i64, c: [u8; 3]) {
        for dy in -r..=r {
            for dx in -r..=r {
                self.set(x.round() as i64 + dx, y.round() as i64 + dy, c);
            }
        }
    }

    /// Draws `text` in the embedded TrueType font (DejaVu Sans, anti-aliased), capitals
    /// `5 · scale` pixels high, the top-left of the capitals at (x, y).
    pub fn text(&mut self, x: i64, y: i64, text: &str, scale: i64, c: [u8; 3]) {
        self.text_with(x, y, text, scale, c, false);
    }

    /// [`Canvas::text`] turned a quarter left (reading upwards, for a y-axis title): the
    /// text's top-left corner at (x, y + width) before the turn, so it spans x .. x + 7·scale
    /// and y .. y + [`Canvas::text_width`].
    pub fn text_up(&mut self, x: i64, y: i64, text: &str, scale: i64, c: [u8; 3]) {
        self.text_with(x, y, text, scale, c, true);
    }

    fn text_with(&mut self, x: i64, y: i64, text: &str, scale: i64, c: [u8; 3], up: bool) {
        let Some(font) = font(scale) else { return };
        let width = Canvas::text_width(text, scale);
        let mut blend = |px: i64, py: i64, a: f32| {
            if px < 0 || py < 0 || px as usize >= self.width || py as usize >= self.height {
                return;
            }
            let p = &mut self.pixels[py as usize * self.width + px as usize];
            let a = a.clamp(0.0, 1.0);
            for k in 0..3 {
                p[k] = (f32::from(p[k]) * (1.0 - a) + f32::from(c[k]) * a).round() as u8;
            }
        };
        // plotters puts the baseline at the origin's y + size / 2 = y + 4·scale; the capitals'
        // bottom belongs at 5·scale, so the origin is (0, scale).
        let _ = font.draw(text, (0, scale as i32), |gx, gy, a| {
            let (gx, gy) = (i64::from(gx), i64::from(gy));
            if up {
                blend(x + gy, y + width - gx, a);
            } else {
                blend(x + gx, y + gy, a);
            }
            Ok::<(), ()>(())
        });
    }

    /// Width in pixels of `text` drawn at `scale`.
    pub fn text_width(text: &str, scale: i64) -> i64 {
        font(scale)
            .and_then(|f| f.box_size(text).ok())
            .map_or(0, |(w, _)| i64::from(w))
    }

    /// Writes the canvas as an 8-bit RGB PNG.
    pub fn save(&self, path: &Path) -> Result<()> {
        write_png_rgb8(path, self.width, self.height, &self.pixels)?;
        Ok(())
    }
}

/// The family name the embedded font is registered under.
const FONT_FAMILY: &str = "flatbtf-dejavu-sans";

/// DejaVu Sans (Bitstream Vera licence, assets/DejaVuSans-LICENSE.txt), embedded so every
/// figure looks the same on every machine.
static FONT_BYTES: &[u8] = include_bytes!("../../assets/DejaVuSans.ttf");

/// The embedded font at the pixel size whose capitals are `5 · scale` high; None only if the
/// embedded file were unreadable (a test checks it is not).
fn font(scale: i64) -> Option<plotters::style::FontDesc<'static>> {
    use plotters::style::{FontDesc, FontFamily, FontStyle, register_font};
    static REGISTERED: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    let ok = *REGISTERED
        .get_or_init(|| register_font(FONT_FAMILY, FontStyle::Normal, FONT_BYTES).is_ok());
    // DejaVu's capitals are 0.63 of ab_glyph's pixel scale (ascent + descent): 8 · scale.
    ok.then(|| {
        FontDesc::new(
            FontFamily::Name(FONT_FAMILY),
            8.0 * scale as f64,
            FontStyle::Normal,
        )
    })
}

/// Panels side by side with `gap` white pixels between them (tops aligned).
pub fn side_by_side(panels: &[Canvas], gap: usize) -> Canvas {
    let width =
        panels.iter().map(|p| p.width).sum::<usize>() + gap * panels.len().saturating_sub(1);
    let height = panels.iter().map(|p| p.height).max().unwrap_or(0);
    let mut out = Canvas::new(width, height, [255; 3]);
    let mut x = 0;
    for p in panels {
        out.blit(x, 0, p);
        x += p.width + gap;
    }
    out
}

/// Magnifies a canvas `k` times (nearest neighbour), so small quick-scale images stay visible.
pub fn magnify(c: &Canvas, k: usize) -> Canvas {
    let k = k.max(1);
    let mut out = Canvas::new(c.width * k, c.height * k, [0; 3]);
    for y in 0..out.height {
        for x in 0..out.width {
            out.pixels[y * out.width + x] = c.pixels[(y / k) * c.width + x / k];
        }
    }
    out
}

/// A magnification that brings an `n`-pixel image to at least 256 pixels.
pub fn zoom_for(n: usize) -> usize {
    256usize.div_ceil(n.max(1)).max(1)
}

/// An N × N image of linear RGB values (clamped to [0, 1], sRGB-encoded); where `defined` is
/// given and false, the pixel is [`HOLE_BLUE`].
pub fn linear_image(values: &[Rgb], n: usize, defined: Option<&[bool]>) -> Canvas {
    let mut c = Canvas::new(n, n, [0; 3]);
    for (k, p) in values.iter().take(n * n).enumerate() {
        c.pixels[k] = if defined.is_some_and(|d| !d[k]) {
            HOLE_BLUE
        } else {
            p.map(linear_to_srgb8)
        };
    }
    c
}

/// Parameter coordinates as colour: red = frac(s), green = frac(t) (report Figure 6's
/// reference indirection); texels with `hit` false are black.
pub fn coords_image(coords: &[[f64; 2]], hit: &[bool], n: usize) -> Canvas {
    let mut c = Canvas::new(n, n, [0; 3]);
    for (k, (p, out)) in coords.iter().zip(c.pixels.iter_mut()).enumerate() {
        if hit.get(k).copied().unwrap_or(true) {
            let f = |x: f64| (x.rem_euclid(1.0) * 255.0).round() as u8;
            *out = [f(p[0]), f(p[1]), 0];
        }
    }
    c
}

/// Displacements Δ = (Δs, Δt) as colour: red = ½ + Δs / (2 `scale`), green = ½ + Δt /
/// (2 `scale`), blue = ½ (grey = no displacement); `scale` is the |Δ| that saturates.
pub fn delta_image(delta: &[[f64; 2]], n: usize, scale: f64) -> Canvas {
    let mut c = Canvas::new(n, n, [0; 3]);
    let scale = if scale > 0.0 { scale } else { 1.0 };
    for (k, d) in delta.iter().take(n * n).enumerate() {
        let f = |x: f64| ((0.5 + 0.5 * x / scale).clamp(0.0, 1.0) * 255.0).round() as u8;
        c.pixels[k] = [f(d[0]), f(d[1]), 128];
    }
    c
}

/// Absolute RGB difference |a − b| magnified `gain` times, sRGB-encoded.
pub fn difference_image(a: &[Rgb], b: &[Rgb], n: usize, gain: f32) -> Canvas {
    let diff: Vec<Rgb> = a
        .iter()
        .zip(b)
        .take(n * n)
        .map(|(x, y)| std::array::from_fn(|c| (x[c] - y[c]).abs() * gain))
        .collect();
    linear_image(&diff, n, None)
}

/// A colour map from dark blue through green to yellow for t in [0, 1].
pub fn colormap(t: f64) -> [u8; 3] {
    const STOPS: [[f64; 3]; 5] = [
        [0.05, 0.03, 0.35],
        [0.15, 0.35, 0.65],
        [0.15, 0.65, 0.55],
        [0.55, 0.85, 0.25],
        [0.99, 0.91, 0.15],
    ];
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let x = t * (STOPS.len() - 1) as f64;
    let i = (x.floor() as usize).min(STOPS.len() - 2);
    let w = x - i as f64;
    std::array::from_fn(|c| ((STOPS[i][c] * (1.0 - w) + STOPS[i + 1][c] * w) * 255.0).round() as u8)
}

/// A scalar map on a log10 scale from `lo` to `hi` (both > 0) with [`colormap`]; texels with
/// `valid` false are magenta.
pub fn log_map(values: &[f64], valid: &[bool], n: usize, lo: f64, hi: f64) -> Canvas {
    let mut c = Canvas::new(n, n, [0; 3]);
    let (a, b) = (lo.max(1e-12).log10(), hi.max(lo * 10.0).log10());
    for (k, (v, out)) in values.iter().zip(c.pixels.iter_mut()).enumerate() {
        *out = if valid.get(k).copied().unwrap_or(true) {
            colormap((v.max(1e-12).log10() - a) / (b - a))
        } else {
            [255, 0, 255]
        };
    }
    c
}

/// A horizontal colour bar for [`log_map`] (`width` × `height`).
pub fn colorbar(width: usize, height: usize) -> Canvas {
    let mut c = Canvas::new(width, height, [0; 3]);
    for x in 0..width {
        let col = colormap(x as f64 / (width.max(2) - 1) as f64);
        for y in 0..height {
            c.pixels[y * width + x] = col;
        }
    }
    c
}

/// One curve of a [`line_plot`].
pub struct Series {
    /// Line colour.
    pub color: [u8; 3],
    /// Points (x, y) in data units, in drawing order.
    pub points: Vec<(f64, f64)>,
}

/// A "nice" axis maximum ≥ `v` (1, 2 or 5 times a power of ten) and its tick step.
pub fn nice_max(v: f64) -> (f64, f64) {
    let v = if v.is_finite() && v > 0.0 { v } else { 1.0 };
    let p = 10f64.powf(v.log10().floor());
    for m in [1.0, 2.0, 5.0, 10.0] {
        if m * p >= v {
            let step = if m == 1.0 || m == 10.0 {
                m * p / 5.0
            } else {
                m * p / 4.0
            };
            return (m * p, step);
        }
    }
    (10.0 * p, 2.0 * p)
}

/// Formats a tick label with at most 2 decimals and no trailing zeros.
pub fn tick_label(v: f64) -> String {
    let s = format!("{v:.2}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s.is_empty() || s == "-0" {
        "0".into()
    } else {
        s.to_string()
    }
}

/// A line plot (white background, black axes, grey grid, numeric tick labels): x from
/// `x_range.0` to `x_range.1` with ticks every `x_step`, y from 0 to a nice maximum above the
/// largest value, the axis titles (with units) below and left. Returns the canvas and the y
/// maximum used.
pub fn line_plot(
    series: &[Series],
    x_range: (f64, f64),
    x_step: f64,
    (x_title, y_title): (&str, &str),
) -> (Canvas, f64) {
    const W: usize = 640;
    const H: usize = 400;
    const LEFT: f64 = 84.0;
    const RIGHT: f64 = 20.0;
    const TOP: f64 = 20.0;
    const BOTTOM: f64 = 56.0;
    let mut c = Canvas::new(W, H, [255; 3]);
    let ymax_data = series
        .iter()
        .flat_map(|s| s.points.iter().map(|p| p.1))
        .filter(|v| v.is_finite())
        .fold(0.0f64, f64::max);
    let (ymax, ystep) = nice_max(ymax_data);
    let (x0, x1) = x_range;
    let px = |x: f64| LEFT + (x - x0) / (x1 - x0) * (W as f64 - LEFT - RIGHT);
    let py = |y: f64| H as f64 - BOTTOM - y / ymax * (H as f64 - TOP - BOTTOM);
    let grey = [220; 3];
    let black = [0; 3];
    let mut y = 0.0;
    while y <= ymax * (1.0 + 1e-9) {
        c.line((px(x0), py(y)), (px(x1), py(y)), grey, 1);
        let label = tick_label(y);
        let tw = Canvas::text_width(&label, 2);
        c.text(LEFT as i64 - 8 - tw, py(y) as i64 - 5, &label, 2, black);
        y += ystep;
    }
    let mut x = x0;
    while x <= x1 + 1e-9 {
        c.line((px(x), py(0.0)), (px(x), py(ymax)), grey, 1);
        let label = tick_label(x);
        let tw = Canvas::text_width(&label, 2);
        c.text(
            px(x) as i64 - tw / 2,
            H as i64 - BOTTOM as i64 + 8,
            &label,
            2,
            black,
        );
        x += x_step;
    }
    c.line((px(x0), py(0.0)), (px(x1), py(0.0)), black, 2);
    c.line((px(x0), py(0.0)), (px(x0), py(ymax)), black, 2);
    axis_titles(
        &mut c,
        (px(x0), px(x1)),
        (py(ymax), py(0.0)),
        x_title,
        y_title,
    );
    for s in series {
        let pts: Vec<(f64, f64)> = s
            .points
            .iter()
            .filter(|p| p.0.is_finite() && p.1.is_finite())
            .map(|&(x, y)| (px(x), py(y.min(ymax))))
            .collect();
        for w in pts.windows(2) {
            c.line(w[0], w[1], s.color, 2);
        }
        for &p in &pts {
            c.dot(p, 3, s.color);
        }
    }
    (c, ymax)
}

/// Where a plot's area sits on its canvas: the canvas size and the margins around the area.
#[derive(Debug, Clone, Copy)]
pub struct Frame {
    /// Canvas width in pixels.
    pub width: usize,
    /// Canvas height in pixels.
    pub height: usize,
    /// Margins in pixels.
    pub left: f64,
    /// Right margin (legend room).
    pub right: f64,
    /// Top margin.
    pub top: f64,
    /// Bottom margin.
    pub bottom: f64,
}

/// The mapping of a (stream bytes, mean ΔE) plot: log10 bytes over whole decades, ΔE from 0 to
/// a nice maximum.
#[derive(Debug, Clone, Copy)]
pub struct BytesAxes {
    frame: Frame,
    lo: f64,
    hi: f64,
    /// The top of the ΔE axis.
    pub ymax: f64,
}

impl BytesAxes {
    /// Pixel x of `bytes`.
    pub fn x(&self, bytes: f64) -> f64 {
        let f = &self.frame;
        f.left
            + (bytes.log10() - self.lo) / (self.hi - self.lo) * (f.width as f64 - f.left - f.right)
    }

    /// Pixel y of ΔE `y` (clamped to the axis).
    pub fn y(&self, y: f64) -> f64 {
        let f = &self.frame;
        f.height as f64
            - f.bottom
            - y.min(self.ymax) / self.ymax * (f.height as f64 - f.top - f.bottom)
    }
}

/// Draws the grid, tick labels (decades `1eN`, ΔE steps), axes and titles of a (bytes, mean
/// ΔE76) plot over `points` (bytes, ΔE; not empty) and returns its mapping.
pub fn bytes_axes(c: &mut Canvas, frame: Frame, points: &[(f64, f64)]) -> BytesAxes {
    let lo = points
        .iter()
        .map(|p| p.0)
        .fold(f64::INFINITY, f64::min)
        .log10()
        .floor();
    let hi = points
        .iter()
        .map(|p| p.0)
        .fold(0.0, f64::max)
        .log10()
        .ceil()
        .max(lo + 1.0);
    let (ymax, ystep) = nice_max(points.iter().map(|p| p.1).fold(0.0, f64::max));
    let a = BytesAxes {
        frame,
        lo,
        hi,
        ymax,
    };
    let (grey, black) = ([220; 3], [0; 3]);
    let (left, right) = (frame.left, frame.width as f64 - frame.right);
    let mut y = 0.0;
    while y <= ymax * (1.0 + 1e-9) {
        c.line((left, a.y(y)), (right, a.y(y)), grey, 1);
        let label = tick_label(y);
        let w = Canvas::text_width(&label, 2);
        c.text(left as i64 - 8 - w, a.y(y) as i64 - 5, &label, 2, black);
        y += ystep;
    }
    for e in lo as i64..=hi as i64 {
        let x = a.x(10f64.powi(e as i32));
        c.line((x, a.y(0.0)), (x, a.y(ymax)), grey, 1);
        let label = format!("1e{e}");
        let w = Canvas::text_width(&label, 2);
        let below = (frame.height as f64 - frame.bottom) as i64 + 8;
        c.text(x as i64 - w / 2, below, &label, 2, black);
    }
    c.line((left, a.y(0.0)), (right, a.y(0.0)), black, 2);
    c.line((left, a.y(0.0)), (left, a.y(ymax)), black, 2);
    axis_titles(
        c,
        (left, right),
        (a.y(ymax), a.y(0.0)),
        "stream size (bytes, log scale)",
        "mean ΔE76 (CIELAB)",
    );
    a
}

/// The x title centred under the plot area `x` (left, right) and the y title reading upwards,
/// centred beside the area `y` (top, bottom), both at scale 2 in black.
pub fn axis_titles(c: &mut Canvas, x: (f64, f64), y: (f64, f64), x_title: &str, y_title: &str) {
    let w = Canvas::text_width(x_title, 2);
    c.text(
        ((x.0 + x.1) / 2.0) as i64 - w / 2,
        y.1 as i64 + 30,
        x_title,
        2,
        [0; 3],
    );
    let h = Canvas::text_width(y_title, 2);
    c.text_up(
        x.0 as i64 - 78,
        ((y.0 + y.1) / 2.0) as i64 - h / 2,
        y_title,
        2,
        [0; 3],
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_embedded_font_draws_mixed_case_text_across_and_upwards() {
        let (w_cap, w_small) = (Canvas::text_width("ABC", 2), Canvas::text_width("abc", 2));
        // DejaVu Sans at capitals 10 px: "ABC" about 31 px wide, lower case narrower.
        assert!((24..=40).contains(&w_cap), "width of ABC: {w_cap}");
        assert!(w_small > 0 && w_small < w_cap, "abc {w_small}, ABC {w_cap}");
        let ink = |c: &Canvas| -> Vec<(usize, usize)> {
            (0..c.pixels.len())
                .filter(|&i| c.pixels[i][0] < 128)
                .map(|i| (i % c.width, i / c.width))
                .collect()
        };
        let mut c = Canvas::new(80, 80, [255; 3]);
        c.text(10, 20, "ΔE76 x", 2, [0; 3]);
        let across = ink(&c);
        let (ys, xs): (Vec<usize>, Vec<usize>) = across.iter().map(|&(x, y)| (y, x)).unzip();
        // Capitals from y = 20 to 30 (descender-free text), starting at x ≈ 10.
        assert!(*ys.iter().min().unwrap() >= 19 && *ys.iter().max().unwrap() <= 31);
        assert!((9..=12).contains(xs.iter().min().unwrap()));
        let mut c = Canvas::new(80, 80, [255; 3]);
        c.text_up(10, 5, "ΔE76 x", 2, [0; 3]);
        let up = ink(&c);
        let span = |v: Vec<usize>| v.iter().max().unwrap() - v.iter().min().unwrap();
        // Turned: the long side is vertical now.
        assert!(
            span(up.iter().map(|p| p.1).collect()) > 2 * span(up.iter().map(|p| p.0).collect())
        );
        assert_eq!(across.len(), up.len());
    }

    #[test]
    fn nice_axis_and_labels() {
        assert_eq!(nice_max(3.2), (5.0, 1.25));
        assert_eq!(nice_max(0.7), (1.0, 0.2));
        assert_eq!(nice_max(10.0), (10.0, 2.0));
        assert_eq!(tick_label(1.25), "1.25");
        assert_eq!(tick_label(40.0), "40");
        assert_eq!(tick_label(0.0), "0");
    }

    #[test]
    fn panels_and_holes() {
        let img = linear_image(&[[1.0; 3], [0.0; 3]], 1, Some(&[false]));
        assert_eq!(img.pixels, vec![HOLE_BLUE]);
        let row = side_by_side(&[img.clone(), img], 2);
        assert_eq!((row.width, row.height), (4, 1));
        assert_eq!(row.pixels[1], [255; 3]);
        let (plot, ymax) = line_plot(
            &[Series {
                color: [255, 0, 0],
                points: vec![(0.0, 1.0), (80.0, 3.0)],
            }],
            (0.0, 90.0),
            10.0,
            ("view θ (degrees)", "error (texels)"),
        );
        assert_eq!(ymax, 5.0);
        assert!(plot.pixels.contains(&[255, 0, 0]));
    }
}
