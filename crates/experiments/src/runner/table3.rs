//! Report Table 3: the ABRDF images (views × lights) of two texels per model, BTF against
//! Flat-BTF, encoded as PNG (maximum compression) and JPEG (quality 100).
//!
//! - Texel 1 is the same meso-geometry point: the BTF texel (i₁, j₁) and the Flat-BTF texel
//!   its surface point maps to, `R(i₁, j₁)` (the VDIM of the normal view).
//! - Texel 2 is the same image texel: (i₂, j₂) in both the BTF and the Flat-BTF.
//!
//! Only what the table needs is computed: the BTF ABRDF of a texel takes one primary ray per
//! view and one shadow ray per (view, light); the Flat-BTF of a texel takes one visibility ray
//! per view (shadows come from the builder's per-light masks), and whole Flat-BTF views with
//! their push-pull filling are computed only for the views in which a chosen texel is undefined.
//!
//! ABRDF image layout: row = view (sampling order), column = light (sampling order); values
//! tone-mapped by clamping the linear reflectance factor to [0, 1] and sRGB-encoding to 8 bits.

use super::rows::{Row, Setting};
use super::schema::Plan;
use super::setup::setup;
use super::{Experiment, Job, JobContext};
use anyhow::{Context, Result};
use btf_core::Direction;
use btf_core::io::linear_to_srgb8;
use btf_meso::Rgb;
use btf_synth::Scene;
use btf_synth::flat_pipeline::FlatPipeline;
use btf_synth::vdim::VdimParams;
use glam::DVec3;
use image::ImageEncoder;
use image::codecs::png::{CompressionType, FilterType, PngEncoder};
use std::path::Path;

/// The Table 3 experiment.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Table3 {
    /// Texel 1, as a fraction of the image (x, y) in [0, 1) (default [0.3, 0.6]).
    pub texel1: [f64; 2],
    /// Texel 2, as a fraction of the image (x, y) in [0, 1) (default [0.7, 0.25]).
    pub texel2: [f64; 2],
}

/// One texel's ABRDF: `views * lights` values and, per view, whether the value is defined.
struct Abrdf {
    values: Vec<Rgb>,
    defined: Vec<bool>,
}

/// The ABRDF with its undefined views replaced, light by light, by the mean of the texel's
/// defined views (undefined values are "don't care": an encoder may choose values that compress
/// well, as the `abrdf-image` codec does). Unchanged when no view is defined.
fn view_filled(a: &Abrdf, lights: usize) -> Abrdf {
    let mut values = a.values.clone();
    let count = a.defined.iter().filter(|d| **d).count();
    if count > 0 && count < a.defined.len() {
        for l in 0..lights {
            let mut mean = [0.0f32; 3];
            for (v, _) in a.defined.iter().enumerate().filter(|(_, d)| **d) {
                for (m, x) in mean.iter_mut().zip(a.values[v * lights + l]) {
                    *m += x / count as f32;
                }
            }
            for (v, _) in a.defined.iter().enumerate().filter(|(_, d)| !**d) {
                values[v * lights + l] = mean;
            }
        }
    }
    Abrdf {
        values,
        defined: a.defined.clone(),
    }
}

/// The report's Table 3 (kilobytes): [png t1, png t2, jpeg t1, jpeg t2] as (fbtf, btf).
const REPORT: [(&str, [(f64, f64); 4]); 4] = [
    (
        "button",
        [(3.3, 3.4), (3.2, 5.2), (10.6, 12.6), (10.6, 14.1)],
    ),
    ("isba", [(2.1, 4.8), (2.5, 5.7), (5.3, 6.5), (7.9, 11.2)]),
    ("pulli", [(3.8, 5.6), (1.4, 5.8), (8.9, 12.9), (3.7, 12.8)]),
    ("sponge", [(3.5, 5.6), (1.1, 5.9), (9.2, 14.7), (3.4, 14.8)]),
];

fn texel_of(fraction: [f64; 2], n: usize) -> (usize, usize) {
    let f = |x: f64| ((x * n as f64).floor() as usize).min(n - 1);
    (f(fraction[0]), f(fraction[1]))
}

/// The BTF ABRDF at reference texel (i, j): one reference ray per view, exact shadow rays.
fn btf_abrdf(
    scene: &Scene,
    n: usize,
    (i, j): (usize, usize),
    views: &[Direction],
    lights: &[Direction],
) -> Abrdf {
    let (x, y) = ((i as f64 + 0.5) / n as f64, (j as f64 + 0.5) / n as f64);
    let lvec: Vec<DVec3> = lights
        .iter()
        .map(|l| DVec3::from_array(l.to_vec()))
        .collect();
    let mut values = Vec::with_capacity(views.len() * lights.len());
    for v in views {
        let vv = DVec3::from_array(v.to_vec());
        let point = scene
            .tracer()
            .reference_ray(x, y, v.to_vec())
            .map(|h| scene.surface(&h));
        for &l in &lvec {
            values.push(match &point {
                Some(p) if scene.faces(p, vv) => {
                    scene.direct(p, vv, l, scene.faces(p, l) && scene.sees(p, l))
                }
                _ => [0.0; 3],
            });
        }
    }
    Abrdf {
        values,
        defined: vec![true; views.len()],
    }
}

/// Tone-mapped 8-bit sRGB bytes of an ABRDF image.
fn to_srgb8(a: &Abrdf) -> Vec<u8> {
    a.values
        .iter()
        .flat_map(|p| p.map(linear_to_srgb8))
        .collect()
}

fn encode_png(pixels: &[u8], w: u32, h: u32) -> Result<Vec<u8>> {
    let mut out = Vec::new();
    PngEncoder::new_with_quality(&mut out, CompressionType::Best, FilterType::Adaptive)
        .write_image(pixels, w, h, image::ExtendedColorType::Rgb8)?;
    Ok(out)
}

/// JPEG at quality 100, 4:4:4, with optimized Huffman tables: the `abrdf-image` codec's
/// encoder (jpeg-encoder).
fn encode_jpeg(pixels: &[u8], w: u32, h: u32) -> Result<Vec<u8>> {
    use codec_abrdf_image::{Chroma, Huffman};
    Ok(codec_abrdf_image::encode_jpeg(
        pixels,
        w,
        h,
        100,
        Chroma::Full,
        Huffman::Optimized,
    )?)
}

/// The figure of one model (report Figures 13–14): BTF and Flat-BTF ABRDFs of both texels,
/// scaled up, undefined Flat-BTF views marked by a blue bar left of their row.
fn figure(path: &Path, images: &[(&Abrdf, bool)], views: usize, lights: usize) -> Result<()> {
    const SCALE: usize = 4;
    const BAR: usize = 6;
    const GAP: usize = 12;
    let (w, h) = (lights * SCALE, views * SCALE);
    let width = images.len() * (BAR + w + GAP);
    let mut canvas = vec![[255u8; 3]; width * h];
    for (k, (a, marked)) in images.iter().enumerate() {
        let x0 = k * (BAR + w + GAP);
        let px = to_srgb8(a);
        for y in 0..h {
            let v = y / SCALE;
            if *marked && !a.defined[v] {
                for x in x0..x0 + BAR - 1 {
                    canvas[y * width + x] = [30, 80, 255];
                }
            }
            for x in 0..w {
                let q = (v * lights + x / SCALE) * 3;
                canvas[y * width + x0 + BAR + x] = [px[q], px[q + 1], px[q + 2]];
            }
        }
    }
    btf_core::io::write_png_rgb8(path, width, h, &canvas)?;
    Ok(())
}

impl Experiment for Table3 {
    fn run(&self, plan: &Plan, job: &Job, cx: &JobContext<'_>) -> Result<Vec<Row>> {
        let (figures, bar) = (cx.figures, cx.bar);
        let mut rows = Vec::new();
        let s = setup(plan, &job.model, &mut rows)?;
        let n = plan.resolution;
        let views = plan.views.directions();
        let lights = plan.lights.directions();
        let clock = std::time::Instant::now();
        let vparams = VdimParams {
            resolution: n,
            samples_per_axis: 1,
        };
        let pipeline = FlatPipeline::new(&s.scene, &s.gi, &s.param.uv, &lights, vparams)?;
        // R = VDIM of the normal view: which surface point each reference texel shows.
        let r = pipeline.reference_indirection()?;
        let ref1 = texel_of(self.texel1, n);
        let ref2 = texel_of(self.texel2, n);
        let st = r.coords[ref1.1 * n + ref1.0];
        let m = s.gi.resolution;
        let wrap = |x: f64| ((x.rem_euclid(1.0) * m as f64).floor() as usize).min(m - 1);
        let flat1 = (wrap(st[0]), wrap(st[1]));
        let flat2 = texel_of(self.texel2, m);
        let btf = [
            btf_abrdf(&s.scene, n, ref1, &views, &lights),
            btf_abrdf(&s.scene, n, ref2, &views, &lights),
        ];
        let t_btf = clock.elapsed().as_secs_f64();

        let clock = std::time::Instant::now();
        bar.set_length(views.len() as u64);
        bar.set_message("Flat-BTF views");
        let builder = pipeline.builder();
        let mut fbtf: [Abrdf; 2] = std::array::from_fn(|_| Abrdf {
            values: Vec::new(),
            defined: Vec::new(),
        });
        let ks = [flat1.1 * m + flat1.0, flat2.1 * m + flat2.0];
        for v in &views {
            let texels = [builder.texel(*v, ks[0])?, builder.texel(*v, ks[1])?];
            // Push-pull needs the whole view: computed only where a chosen texel is undefined.
            let filled = if texels.iter().any(|(d, _)| !d) {
                Some(pipeline.flat_view(*v)?.1)
            } else {
                None
            };
            for ((a, &k), (d, values)) in fbtf.iter_mut().zip(&ks).zip(texels) {
                a.defined.push(d);
                match (&filled, d) {
                    (Some(f), false) => {
                        a.values.extend((0..lights.len()).map(|l| f[l * m * m + k]))
                    }
                    _ => a.values.extend(values),
                }
            }
            bar.inc(1);
        }
        let t_fbtf = clock.elapsed().as_secs_f64();

        let model = job.model.to_string();
        let (w, h) = (lights.len() as u32, views.len() as u32);
        let row = |representation: &str, codec: &str, setting: Setting, metric: &str, value| {
            Row::new(
                plan.kind(),
                &model,
                representation,
                codec,
                setting,
                metric,
                value,
            )
        };
        let viewfill = [
            view_filled(&fbtf[0], lights.len()),
            view_filled(&fbtf[1], lights.len()),
        ];
        for (k, texel) in [(1, [ref1, flat1]), (2, [ref2, flat2])] {
            for (representation, a, at) in [
                ("btf", &btf[k - 1], texel[0]),
                ("fbtf", &fbtf[k - 1], texel[1]),
                ("fbtf-viewfill", &viewfill[k - 1], texel[1]),
            ] {
                let px = to_srgb8(a);
                let png = encode_png(&px, w, h)?;
                let jpeg = encode_jpeg(&px, w, h)?;
                let base = format!("{model}_{representation}_texel{k}");
                std::fs::write(figures.join(format!("{base}.png")), &png)
                    .context("cannot write ABRDF image")?;
                std::fs::write(figures.join(format!("{base}.jpg")), &jpeg)
                    .context("cannot write ABRDF image")?;
                let setting = Setting::of("texel", k).with("col", at.0).with("row", at.1);
                rows.push(row(
                    representation,
                    "png",
                    setting.clone(),
                    "bytes",
                    png.len() as f64,
                ));
                rows.push(row(
                    representation,
                    "jpeg",
                    setting.clone(),
                    "bytes",
                    jpeg.len() as f64,
                ));
                if representation != "btf" {
                    let undefined = a.defined.iter().filter(|d| !**d).count();
                    rows.push(row(
                        representation,
                        "",
                        setting,
                        "undefined_views",
                        undefined as f64,
                    ));
                }
            }
        }
        rows.push(row(
            "btf",
            "",
            Setting::of("stage", "abrdf"),
            "seconds",
            t_btf,
        ));
        rows.push(row(
            "fbtf",
            "",
            Setting::of("stage", "abrdf"),
            "seconds",
            t_fbtf,
        ));
        figure(
            &figures.join(format!("{model}_abrdf.png")),
            &[
                (&btf[0], false),
                (&fbtf[0], true),
                (&btf[1], false),
                (&fbtf[1], true),
            ],
            views.len(),
            lights.len(),
        )?;
        Ok(rows)
    }

    fn report(&self, plan: &Plan, rows: &[Row]) -> String {
        let mut out = format!(
            "# Table 3: ABRDF image sizes ({} views × {} lights, {}×{} texels)\n\n\
             Bytes of the ABRDF images (rows = views, columns = lights, 8-bit sRGB) of texel 1 (same \
             meso-geometry point) and texel 2 (same image texel), Flat-BTF < BTF where the \
             representation helps. PNG at maximum compression, JPEG at quality 100 (jpeg-encoder, 4:4:4, optimized Huffman tables). Report values \
             (kB, fbtf < btf) beside ours.\n\n\
             `fbtf` holds the push-pull filled values at the views where the Flat-BTF texel is \
             undefined (what the Flat-BTF stores); `fbtf-viewfill` replaces them, light by light, by \
             the mean of the texel's defined views (undefined values are \"don't care\", so an encoder may \
             choose values that compress well, as the `abrdf-image` codec does).\n\n\
             | model | codec | texel | fbtf bytes | fbtf-viewfill bytes | btf bytes | fbtf/btf | viewfill/btf | report fbtf < btf (kB) |\n\
             | --- | --- | --- | ---: | ---: | ---: | ---: | ---: | --- |\n",
            plan.views.len(),
            plan.lights.len(),
            plan.resolution,
            plan.resolution
        );
        let get = |model: &str, rep: &str, codec: &str, texel: usize| {
            rows.iter()
                .find(|r| {
                    r.model == model
                        && r.representation == rep
                        && r.codec == codec
                        && r.metric == "bytes"
                        && r.setting.get("texel") == Some(texel.to_string().as_str())
                })
                .map(|r| r.value)
        };
        for m in &plan.models {
            let model = m.to_string();
            for (ci, codec) in ["png", "jpeg"].iter().enumerate() {
                for texel in [1, 2] {
                    let (Some(f), Some(vf), Some(b)) = (
                        get(&model, "fbtf", codec, texel),
                        get(&model, "fbtf-viewfill", codec, texel),
                        get(&model, "btf", codec, texel),
                    ) else {
                        continue;
                    };
                    let report = REPORT
                        .iter()
                        .find(|(name, _)| *name == model)
                        .map(|(_, v)| v[ci * 2 + texel - 1])
                        .map(|(rf, rb)| format!("{rf} < {rb}"))
                        .unwrap_or_default();
                    out.push_str(&format!(
                        "| {model} | {codec} | {texel} | {f} | {vf} | {b} | {:.2} | {:.2} | {report} |\n",
                        f / b,
                        vf / b
                    ));
                }
            }
        }
        out.push_str("\nFigures: `table3/MODEL_abrdf.png` shows, left to right, BTF texel 1, Flat-BTF texel 1, \
                      BTF texel 2, Flat-BTF texel 2; a blue bar marks the views in which the Flat-BTF texel is \
                      undefined (filled by push-pull). The encoded images themselves are beside it.\n");
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn view_fill_keeps_defined_views_and_puts_their_mean_elsewhere() {
        // 3 views × 2 lights; view 1 undefined.
        let a = Abrdf {
            values: vec![
                [1.0, 2.0, 3.0],
                [0.5, 0.5, 0.5],
                [9.0, 9.0, 9.0],
                [7.0, 7.0, 7.0],
                [3.0, 4.0, 5.0],
                [0.25, 0.75, 0.5],
            ],
            defined: vec![true, false, true],
        };
        let f = view_filled(&a, 2);
        assert_eq!(f.values[0], a.values[0]);
        assert_eq!(f.values[5], a.values[5]);
        assert_eq!(f.values[2], [2.0, 3.0, 4.0]);
        assert_eq!(f.values[3], [0.375, 0.625, 0.5]);
        let none = Abrdf {
            values: a.values.clone(),
            defined: vec![false; 3],
        };
        assert_eq!(view_filled(&none, 2).values, a.values);
    }
}
