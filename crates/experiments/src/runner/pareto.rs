//! The speed/accuracy trade of an `rd` run on one plot per model (issue: codecs, item 4): every
//! codec point as (bytes, mean ΔE76), its marker's area growing with encode + decode seconds,
//! the Pareto front (no other point both smaller and more accurate) joined by a black line;
//! and the front as a Markdown table with the compression ratio and the times.

use super::figures::{Canvas, Frame, bytes_axes};
use super::rows::Row;
use anyhow::Result;
use std::collections::BTreeMap;
use std::path::Path;

/// One codec point of an rd run.
#[derive(Debug, Clone, PartialEq)]
pub struct Point {
    /// Model.
    pub model: String,
    /// Codec name.
    pub codec: String,
    /// Input (`btf` or `fbtf-vdim`).
    pub input: String,
    /// The codec's setting.
    pub setting: String,
    /// Stream bytes (with the side information for Flat-BTF input).
    pub bytes: f64,
    /// Mean ΔE76.
    pub de_mean: f64,
    /// Encode seconds.
    pub encode_s: f64,
    /// Decode seconds, all views (re-fill and reconstruction through the VDIM included).
    pub decode_s: f64,
}

/// The codec points of `rows` (those with bytes and ΔE; missing times are 0), in row order.
pub fn points(rows: &[Row]) -> Vec<Point> {
    let mut by: BTreeMap<(String, String, String, String), [f64; 4]> = BTreeMap::new();
    for r in rows
        .iter()
        .filter(|r| !r.codec.is_empty() && r.codec != "none")
    {
        let key = (
            r.model.clone(),
            r.codec.clone(),
            r.representation.clone(),
            r.setting.to_string(),
        );
        let e = by.entry(key).or_insert([f64::NAN, f64::NAN, 0.0, 0.0]);
        match r.metric.as_str() {
            "bytes" => e[0] = r.value,
            "de_mean" => e[1] = r.value,
            "encode_seconds" => e[2] = r.value,
            "decode_seconds" => e[3] = r.value,
            _ => {}
        }
    }
    by.into_iter()
        .filter(|(_, v)| v[0].is_finite() && v[1].is_finite())
        .map(|((model, codec, input, setting), v)| Point {
            model,
            codec,
            input,
            setting,
            bytes: v[0],
            de_mean: v[1],
            encode_s: v[2],
            decode_s: v[3],
        })
        .collect()
}

/// Indices of the Pareto front of `pts` (none both no larger and no less accurate, and better
/// in one), sorted by bytes.
pub fn front(pts: &[&Point]) -> Vec<usize> {
    let dominated = |i: usize| {
        pts.iter().any(|q| {
            let p = pts[i];
            q.bytes <= p.bytes
                && q.de_mean <= p.de_mean
                && (q.bytes < p.bytes || q.de_mean < p.de_mean)
        })
    };
    let mut f: Vec<usize> = (0..pts.len()).filter(|&i| !dominated(i)).collect();
    f.sort_by(|&a, &b| pts[a].bytes.total_cmp(&pts[b].bytes));
    f
}

/// Marker radius in pixels of a point that took `seconds` (encode + decode): 3 px at ≤ 0.1 s,
/// growing with log10 to 15 px at 1000 s.
fn radius(seconds: f64) -> f64 {
    3.0 + 3.0 * (seconds.max(0.1).log10() + 1.0).clamp(0.0, 4.0)
}

/// Writes the plot of one model's points to `path`; `colors` gives each codec's colour.
pub fn plot(path: &Path, pts: &[&Point], colors: &dyn Fn(&str) -> [u8; 3]) -> Result<()> {
    let frame = Frame {
        width: 900,
        height: 480,
        left: 84.0,
        right: 250.0,
        top: 20.0,
        bottom: 56.0,
    };
    let mut c = Canvas::new(frame.width, frame.height, [255; 3]);
    if pts.is_empty() {
        return c.save(path);
    }
    let xy: Vec<(f64, f64)> = pts.iter().map(|p| (p.bytes, p.de_mean)).collect();
    let axes = bytes_axes(&mut c, frame, &xy);
    let (px, py) = (|b: f64| axes.x(b), |y: f64| axes.y(y));
    let (grey, black) = ([220; 3], [0; 3]);
    // Largest markers first, so small (fast) points stay visible on top.
    let mut order: Vec<&&Point> = pts.iter().collect();
    order.sort_by(|a, b| (b.encode_s + b.decode_s).total_cmp(&(a.encode_s + a.decode_s)));
    for p in order {
        let (x, y) = (px(p.bytes), py(p.de_mean));
        let r = radius(p.encode_s + p.decode_s);
        let col = colors(&p.codec);
        ring(&mut c, (x, y), r, col, p.input == "fbtf-vdim");
    }
    let f = front(pts);
    for w in f.windows(2) {
        let (a, b) = (pts[w[0]], pts[w[1]]);
        c.line(
            (px(a.bytes), py(a.de_mean)),
            (px(b.bytes), py(b.de_mean)),
            black,
            1,
        );
    }
    // Legend: codecs, inputs, marker sizes.
    let lx = frame.width as i64 - frame.right as i64 + 16;
    let mut ly = frame.top as i64;
    let mut codecs: Vec<&str> = pts.iter().map(|p| p.codec.as_str()).collect();
    codecs.sort_unstable();
    codecs.dedup();
    for name in codecs {
        ring(
            &mut c,
            (lx as f64 + 6.0, ly as f64 + 5.0),
            5.0,
            colors(name),
            true,
        );
        c.text(lx + 20, ly, name, 2, black);
        ly += 18;
    }
    ly += 6;
    ring(&mut c, (lx as f64 + 6.0, ly as f64 + 5.0), 5.0, black, true);
    c.text(lx + 20, ly, "Flat-BTF + VDIM", 2, black);
    ly += 18;
    ring(
        &mut c,
        (lx as f64 + 6.0, ly as f64 + 5.0),
        5.0,
        black,
        false,
    );
    c.text(lx + 20, ly, "BTF", 2, black);
    ly += 18;
    c.line(
        (lx as f64, ly as f64 + 5.0),
        (lx as f64 + 14.0, ly as f64 + 5.0),
        black,
        1,
    );
    c.text(lx + 20, ly, "Pareto front", 2, black);
    ly += 26;
    c.text(lx, ly, "encode + decode:", 2, black);
    for s in [1.0, 10.0, 100.0] {
        ly += 30;
        ring(
            &mut c,
            (lx as f64 + 12.0, ly as f64 + 5.0),
            radius(s),
            grey,
            true,
        );
        c.text(lx + 34, ly, &format!("{s} s"), 2, black);
    }
    c.save(path)
}

/// A circle of radius `r`: filled (Flat-BTF input) or an outline (BTF input).
fn ring(c: &mut Canvas, (x, y): (f64, f64), r: f64, col: [u8; 3], filled: bool) {
    let ri = r.ceil() as i64;
    for dy in -ri..=ri {
        for dx in -ri..=ri {
            let d = ((dx * dx + dy * dy) as f64).sqrt();
            if d <= r && (filled || d >= r - 1.5) {
                c.set(x.round() as i64 + dx, y.round() as i64 + dy, col);
            }
        }
    }
}

/// The Pareto fronts as Markdown, one table per model: `raw_bytes` is the model's raw 8-bit
/// size (views · lights · N² · 3) for the ratio, `views` the decoded views (time per view).
pub fn markdown(all: &[Point], raw_bytes: f64, views: usize) -> String {
    let mut out = String::from(
        "\n## Pareto fronts (bytes against mean ΔE76)\n\nThe points no other point beats in \
         both size and error; ratio against raw 8-bit RGB; decode per view = decode seconds / \
         views (re-fill and reconstruction through the VDIM included for Flat-BTF input). \
         Figures: `pareto/MODEL.png` (marker area ~ encode + decode seconds).\n",
    );
    let mut models: Vec<&str> = all.iter().map(|p| p.model.as_str()).collect();
    models.dedup();
    for m in models {
        let pts: Vec<&Point> = all.iter().filter(|p| p.model == m).collect();
        out.push_str(&format!(
            "\n### {m}\n\n| codec | input | setting | bytes | ratio | ΔE mean | encode s | decode s / view |\n\
             | --- | --- | --- | ---: | ---: | ---: | ---: | ---: |\n"
        ));
        for i in front(&pts) {
            let p = pts[i];
            out.push_str(&format!(
                "| {} | {} | {} | {:.0} | 1:{:.0} | {:.2} | {:.1} | {:.3} |\n",
                p.codec,
                p.input,
                p.setting,
                p.bytes,
                raw_bytes / p.bytes,
                p.de_mean,
                p.encode_s,
                p.decode_s / views.max(1) as f64
            ));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p(bytes: f64, de: f64) -> Point {
        Point {
            model: "m".into(),
            codec: "c".into(),
            input: "btf".into(),
            setting: String::new(),
            bytes,
            de_mean: de,
            encode_s: 1.0,
            decode_s: 1.0,
        }
    }

    #[test]
    fn the_front_keeps_exactly_the_undominated_points() {
        let all = [
            p(10.0, 5.0),
            p(20.0, 3.0),
            p(20.0, 4.0),
            p(40.0, 3.0),
            p(5.0, 9.0),
        ];
        let refs: Vec<&Point> = all.iter().collect();
        // (20, 4) is beaten by (20, 3); (40, 3) by (20, 3); the rest trade size for error.
        assert_eq!(front(&refs), vec![4, 0, 1]);
        let md = markdown(&all, 1000.0, 10);
        assert!(
            md.contains("| c | btf |  | 20 | 1:50 | 3.00 | 1.0 | 0.100 |"),
            "{md}"
        );
        assert_eq!(md.matches("\n| c |").count(), 3);
    }

    #[test]
    fn markers_grow_with_time() {
        assert_eq!(radius(0.01), 3.0);
        assert!(radius(1.0) < radius(10.0) && radius(10.0) < radius(1000.0));
        assert_eq!(radius(1e6), 15.0);
    }
}
