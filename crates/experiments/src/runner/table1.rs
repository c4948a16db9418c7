//! Report Table 1: the CIELAB ΔE76 between the reference BTF and its reconstruction
//! Flat-BTF ∘ VDIM over every (view, light, texel), and report Figures 4, 6 and 9.
//!
//! Setup of the report's §4.1: the VDIMs are oversampled (`vdim_spp` × `vdim_spp` unwrapped
//! coordinates averaged per texel, default 2) and the push-pull filled Flat-BTF is looked up
//! with periodic bilinear filtering. Streamed view by view: reference view, Flat-BTF view,
//! fill, VDIM, reconstruction, ΔE statistics merged over views (never the 6D tensor).

use super::figures::{
    coords_image, delta_image, difference_image, linear_image, magnify, side_by_side, zoom_for,
};
use super::rows::{Row, Setting, markdown_header};
use super::schema::Plan;
use super::setup::{exact_reference, prelude};
use super::{Experiment, Job, JobContext};
use anyhow::Result;
use btf_core::{Direction, Sampling};
use btf_meso::Rgb;
use btf_synth::flat_pipeline::FlatPipeline;
use btf_synth::pipeline::{ViewError, compare_view, reconstruct};
use btf_synth::reference::reference_view;
use btf_synth::vdim::{VdimParams, VdimView};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::time::Instant;

/// The Table 1 experiment.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Table1 {
    /// Samples per axis of the VDIMs (S × S unwrapped coordinates averaged per texel; the
    /// report oversamples: default 2, quick 1).
    pub vdim_spp: usize,
    /// Least-squares steps fitting each Flat-BTF view to its reference view through the VDIM
    /// before the comparison (`flat_fit`, default 0: the point-shaded Flat-BTF of the
    /// report; [`btf_synth::reconstruct::fit_view`]). Not serialized when 0.
    #[serde(skip_serializing_if = "super::is_zero")]
    pub flat_fit: usize,
}

/// The report's Table 1: (model, average, max, variance) of ΔE.
const REPORT: [(&str, f64, f64, f64); 4] = [
    ("sponge", 10.23, 15.10, 0.63),
    ("button", 3.0, 8.17, 0.46),
    ("isba", 2.91, 9.56, 2.41),
    ("pulli", 5.46, 9.12, 0.30),
];

/// The (view, light) pair of Figures 4 and 9: the sampled directions nearest to these.
pub const FIGURE_VIEW_DEG: (f64, f64) = (45.0, 230.0);
/// The light of Figures 4 and 9 (nearest sampled light).
pub const FIGURE_LIGHT_DEG: (f64, f64) = (45.0, 90.0);
/// The views of Figure 6's displacement maps (nearest sampled views), as in the report.
pub const DELTA_VIEWS_DEG: [(f64, f64); 3] = [(45.0, 230.0), (75.0, 230.0), (75.0, 60.0)];

fn nearest(s: &Sampling, (t, p): (f64, f64)) -> usize {
    s.nearest(Direction::from_degrees(t, p))
}

fn degrees(d: Direction) -> String {
    let (t, p) = d.to_degrees();
    format!("theta={};phi={}", round2(t), round2(p))
}

fn round2(x: f64) -> f64 {
    (x * 100.0).round() / 100.0
}

/// What the figures need from the figure view.
struct FigureView {
    flat: Vec<Rgb>,
    mask: Vec<bool>,
    filled: Vec<Rgb>,
    vdim: VdimView,
    recon: Vec<Rgb>,
    reference: Vec<Rgb>,
}

impl Experiment for Table1 {
    fn run(&self, plan: &Plan, job: &Job, cx: &JobContext<'_>) -> Result<Vec<Row>> {
        let (figures, bar) = (cx.figures, cx.bar);
        let (mut rows, s, views, lights) = prelude(plan, &job.model)?;
        let (model, n, nl) = (job.model.to_string(), plan.resolution, lights.len());
        let rparams = exact_reference(plan);
        let vparams = VdimParams {
            resolution: n,
            samples_per_axis: self.vdim_spp,
        };
        let mut secs: BTreeMap<&str, f64> = BTreeMap::new();
        let mut timed = |name: &'static str, clock: Instant| {
            *secs.entry(name).or_default() += clock.elapsed().as_secs_f64();
        };

        let clock = Instant::now();
        let pipeline = FlatPipeline::new(&s.scene, &s.gi, &s.param.uv, &lights, vparams)?;
        timed("flat_setup", clock);
        let m = pipeline.flat_resolution();
        let clock = Instant::now();
        let r = pipeline.reference_indirection()?;
        timed("vdim", clock);

        let fig_view = nearest(&plan.views, FIGURE_VIEW_DEG);
        let fig_light = nearest(&plan.lights, FIGURE_LIGHT_DEG);
        let delta_views: Vec<usize> = DELTA_VIEWS_DEG
            .iter()
            .map(|&d| nearest(&plan.views, d))
            .collect();
        let mut fig: Option<FigureView> = None;
        let mut deltas: Vec<(usize, Vec<[f64; 2]>)> = Vec::new();

        let mut total = ViewError::empty();
        let mut per_ring: BTreeMap<i64, (f64, ViewError)> = BTreeMap::new();
        bar.set_length(views.len() as u64);
        bar.set_message("views");
        for (vi, &v) in views.iter().enumerate() {
            let clock = Instant::now();
            let reference = reference_view(&s.scene, v, &lights, &rparams)?;
            timed("reference", clock);
            let clock = Instant::now();
            let data = pipeline.builder().view(v)?;
            timed("flat", clock);
            let clock = Instant::now();
            let mut filled = pipeline.fill(&data)?;
            timed("fill", clock);
            let clock = Instant::now();
            let vdim = pipeline.vdim_view(v)?;
            timed("vdim", clock);
            if self.flat_fit > 0 {
                let clock = Instant::now();
                pipeline.fit(
                    &data,
                    &mut filled,
                    &vdim.coords,
                    &reference.values,
                    self.flat_fit,
                )?;
                timed("flat_fit", clock);
            }
            let clock = Instant::now();
            let recon = reconstruct(&filled, m, &vdim, n, nl)?;
            timed("reconstruct", clock);
            let clock = Instant::now();
            let err = compare_view(&reference.values, &recon)?;
            timed("compare", clock);
            total.merge(&err);
            let ring_key = (v.theta.to_degrees() * 100.0).round() as i64;
            per_ring
                .entry(ring_key)
                .or_insert((v.theta.to_degrees(), ViewError::empty()))
                .1
                .merge(&err);
            if delta_views.contains(&vi) && !deltas.iter().any(|d| d.0 == vi) {
                let d = vdim
                    .coords
                    .iter()
                    .zip(&r.coords)
                    .map(|(a, b)| [a[0] - b[0], a[1] - b[1]])
                    .collect();
                deltas.push((vi, d));
            }
            if vi == fig_view {
                let img =
                    |x: &[Rgb], size: usize| x[fig_light * size..(fig_light + 1) * size].to_vec();
                fig = Some(FigureView {
                    flat: img(&data.values, m * m),
                    mask: data.mask.clone(),
                    filled: img(&filled, m * m),
                    vdim,
                    recon: img(&recon, n * n),
                    reference: img(&reference.values, n * n),
                });
            }
            bar.inc(1);
        }

        let row = |setting: Setting, metric: &str, value: f64| {
            Row::new(plan.kind(), &model, "fbtf-vdim", "", setting, metric, value)
        };
        let mut setting = Setting::of("vdim_spp", self.vdim_spp)
            .with("flat_resolution", m)
            .with("filter", "bilinear");
        if self.flat_fit > 0 {
            setting = setting.with("flat_fit", self.flat_fit);
        }
        rows.push(row(setting.clone(), "de_mean", total.de_mean));
        rows.push(row(setting.clone(), "de_max", total.de_max));
        rows.push(row(setting.clone(), "de_var", total.de_var));
        rows.push(row(setting, "values", total.count as f64));
        for (theta, e) in per_ring.values() {
            let st = Setting::of("vdim_spp", self.vdim_spp)
                .with("flat_resolution", m)
                .with("theta", round2(*theta));
            rows.push(row(st.clone(), "de_mean", e.de_mean));
            rows.push(row(st, "de_max", e.de_max));
        }
        for (name, value) in &secs {
            rows.push(row(Setting::of("stage", name), "seconds", *value));
        }

        let clock = Instant::now();
        let zoom = zoom_for(n);
        if let Some(f) = &fig {
            let z = |c| magnify(&c, zoom);
            // Figure 4: the Flat-BTF slice with its holes in blue, then filled by push-pull.
            side_by_side(
                &[
                    z(linear_image(&f.flat, m, Some(&f.mask))),
                    z(linear_image(&f.filled, m, None)),
                ],
                8,
            )
            .save(&figures.join(format!("{model}_fig4.png")))?;
            // Figure 9: Flat-BTF, VDIM, reconstruction, reference, |difference| x 4.
            side_by_side(
                &[
                    z(linear_image(&f.filled, m, None)),
                    z(coords_image(&f.vdim.coords, &f.vdim.hit, n)),
                    z(linear_image(&f.recon, n, None)),
                    z(linear_image(&f.reference, n, None)),
                    z(difference_image(&f.recon, &f.reference, n, 4.0)),
                ],
                8,
            )
            .save(&figures.join(format!("{model}_fig9.png")))?;
        }
        // Figure 6: R as (frac s, frac t) colours, then the displacements Δ of three views.
        deltas.sort_by_key(|d| delta_views.iter().position(|&x| x == d.0));
        let scale = deltas
            .iter()
            .flat_map(|d| d.1.iter().map(|v| v[0].abs().max(v[1].abs())))
            .fold(0.0f64, f64::max);
        let mut panels = vec![magnify(&coords_image(&r.coords, &r.hit, n), zoom)];
        panels.extend(
            deltas
                .iter()
                .map(|d| magnify(&delta_image(&d.1, n, scale), zoom)),
        );
        side_by_side(&panels, 8).save(&figures.join(format!("{model}_fig6.png")))?;
        rows.push(row(
            Setting::of("stage", "figures"),
            "seconds",
            clock.elapsed().as_secs_f64(),
        ));
        rows.push(Row {
            representation: String::new(),
            ..row(Setting::of("figure", "6"), "delta_scale", scale)
        });
        Ok(rows)
    }

    fn report(&self, plan: &Plan, rows: &[Row]) -> String {
        let get = |model: &str, metric: &str| {
            rows.iter()
                .find(|r| {
                    r.model == model && r.metric == metric && r.setting.get("filter").is_some()
                })
                .map(|r| r.value)
        };
        let views = plan.views.directions();
        let lights = plan.lights.directions();
        let fv = views[nearest(&plan.views, FIGURE_VIEW_DEG)];
        let fl = lights[nearest(&plan.lights, FIGURE_LIGHT_DEG)];
        let mut out = format!(
            "# Table 1: reconstruction error of Flat-BTF ∘ VDIM\n\n\
             CIELAB ΔE76 between the reference BTF and the BTF reconstructed from the push-pull \
             filled Flat-BTF and the VDIMs, over every (view, light, texel): {} views ({}) × {} \
             lights ({}) × {}×{} texels, reference {}×{} sample(s) per texel with exact shadow \
             rays, VDIM oversampled {}×{} per texel, periodic bilinear lookup of the Flat-BTF \
             (report §4.1){}. Report values in parentheses.\n\n\
             | model | ΔE mean (report) | ΔE max (report) | ΔE variance (report) | seconds |\n\
             | --- | ---: | ---: | ---: | ---: |\n",
            views.len(),
            plan.views,
            lights.len(),
            plan.lights,
            plan.resolution,
            plan.resolution,
            plan.spp,
            plan.spp,
            self.vdim_spp,
            self.vdim_spp,
            if self.flat_fit > 0 {
                format!(
                    "; each Flat-BTF view fitted to its reference view through the VDIM by {} \
                     least-squares steps (`flat_fit`)",
                    self.flat_fit
                )
            } else {
                String::new()
            }
        );
        for m in &plan.models {
            let model = m.to_string();
            let rep = REPORT.iter().find(|r| r.0 == model);
            let cell = |v: Option<f64>, r: Option<f64>| {
                format!(
                    "{}{}",
                    v.map(|x| format!("{x:.2}")).unwrap_or_default(),
                    r.map(|x| format!(" ({x})")).unwrap_or_default()
                )
            };
            let secs = rows
                .iter()
                .find(|r| r.model == model && r.setting.has("stage", "job"))
                .map(|r| format!("{:.1}", r.value))
                .unwrap_or_default();
            let _ = writeln!(
                out,
                "| {model} | {} | {} | {} | {secs} |",
                cell(get(&model, "de_mean"), rep.map(|r| r.1)),
                cell(get(&model, "de_max"), rep.map(|r| r.2)),
                cell(get(&model, "de_var"), rep.map(|r| r.3)),
            );
        }
        out.push_str("\nMean ΔE per view ring (polar angle θ of the view):\n\n");
        let mut thetas: Vec<String> = Vec::new();
        for r in rows {
            if r.metric == "de_mean"
                && let Some(t) = r.setting.get("theta")
                && !thetas.iter().any(|x| x == t)
            {
                thetas.push(t.to_string());
            }
        }
        let columns = thetas.iter().map(|t| format!("θ={t}°"));
        markdown_header(&mut out, "| model |", "| --- |", columns);
        for m in &plan.models {
            let model = m.to_string();
            let _ = write!(out, "| {model} |");
            for t in &thetas {
                let v = rows.iter().find(|r| {
                    r.model == model
                        && r.metric == "de_mean"
                        && r.setting.get("theta") == Some(t.as_str())
                });
                let _ = write!(
                    out,
                    " {} |",
                    v.map(|r| format!("{:.2}", r.value)).unwrap_or_default()
                );
            }
            out.push('\n');
        }
        let _ = write!(
            out,
            "\nSeconds per stage (summed over views) are in the CSV (`stage=reference`, `flat`, \
             `fill`, `vdim`, `reconstruct`, `compare`).\n\n\
             Figures under `{name}/` for view ({}) and light ({}) (the sampled directions \
             nearest to θ, φ = {:?} and {:?}):\n\n\
             - `MODEL_fig4.png` (report Fig. 4): the Flat-BTF slice with its undefined texels in \
             blue, then filled by push-pull.\n\
             - `MODEL_fig6.png` (report Fig. 6): the reference indirection R = VDIM of the normal \
             view as colour (red = frac s, green = frac t, black = no hit), then the displacement \
             Δ_v = VDIM_v − R for the views nearest to {:?} (red = ½ + Δs/2D, green = ½ + Δt/2D, \
             grey = 0; D, the largest |Δ| component of the three, is the CSV's `delta_scale`).\n\
             - `MODEL_fig9.png` (report Fig. 9): filled Flat-BTF, VDIM (as in Fig. 6), \
             reconstructed BTF slice, reference BTF slice, |difference| × 4.\n",
            degrees(fv).replace(';', ", "),
            degrees(fl).replace(';', ", "),
            FIGURE_VIEW_DEG,
            FIGURE_LIGHT_DEG,
            DELTA_VIEWS_DEG,
            name = plan.name,
        );
        out
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn quick_run_measures_every_model_and_writes_the_figures() {
        let (out, rows) = super::super::run_quick("table1.toml");
        for model in ["sponge", "button", "isba", "pulli"] {
            let get = |metric: &str| {
                rows.iter()
                    .find(|r| {
                        r.model == model && r.metric == metric && r.setting.get("filter").is_some()
                    })
                    .map(|r| r.value)
                    .unwrap()
            };
            let (mean, max, var) = (get("de_mean"), get("de_max"), get("de_var"));
            // Magnitudes at 32 x 32 texels, M = N (measured 6.0-11.0 mean, 73-178 max): the
            // resampling of the Flat-BTF costs a few ΔE; a broken VDIM or reconstruction puts
            // the mean far above 20 (a black reconstruction: about 50).
            assert!(
                (1.0..20.0).contains(&mean) && mean < max && max < 250.0 && var > 1.0,
                "{model}: {mean} {max} {var}"
            );
            assert_eq!(get("values"), (18 * 18 * 32 * 32) as f64);
            for fig in ["fig4", "fig6", "fig9"] {
                let p = out.join("table1").join(format!("{model}_{fig}.png"));
                assert!(p.exists(), "{}", p.display());
            }
        }
        let _ = std::fs::remove_dir_all(out);
    }

    #[test]
    fn error_grows_towards_grazing_views_and_falls_with_flat_resolution() {
        // The report's §4.2 risk: the indirection's error grows towards grazing views; and
        // DESIGN §8: a finer Flat-BTF (M = 2N) lowers the resampling error.
        let text = |m: usize| {
            format!(
                "experiment = 'table1'\nmodels = ['sponge', 'pulli']\nresolution = 64\n\
                 flat_resolution = {m}\nmesh_resolution = 32\nviews = 'grid:4x6@75'\n\
                 lights = 'grid:3x6@60'\nvdim_spp = 1\n"
            )
        };
        let (out_fine, fine) = super::super::run_text("t1_fine", &text(128));
        let (out_coarse, coarse) = super::super::run_text("t1_coarse", &text(64));
        let get = |rows: &[super::Row], model: &str, theta: Option<&str>| {
            rows.iter()
                .find(|r| {
                    r.model == model
                        && r.metric == "de_mean"
                        && match theta {
                            Some(t) => r.setting.get("theta") == Some(t),
                            None => r.setting.get("filter").is_some(),
                        }
                })
                .map(|r| r.value)
                .unwrap()
        };
        for model in ["sponge", "pulli"] {
            // Measured at M = 128: sponge 2.15 / 3.82 / 5.91, pulli 3.02 / 4.35 / 8.99 at
            // θ = 25 / 50 / 75 (the single nadir view, 3.1 and 4.8, is left out: it aliases).
            let ring = |t: &str| get(&fine, model, Some(t));
            assert!(
                ring("25") < ring("50") && 1.5 * ring("25") < ring("75"),
                "{model}: {} {} {}",
                ring("25"),
                ring("50"),
                ring("75")
            );
            let (m2n, mn) = (get(&fine, model, None), get(&coarse, model, None));
            assert!(m2n < 0.9 * mn, "{model}: M = 2N {m2n} vs M = N {mn}");
        }
        let _ = std::fs::remove_dir_all(out_fine);
        let _ = std::fs::remove_dir_all(out_coarse);
    }

    #[test]
    fn fitting_the_flat_btf_lowers_the_reconstruction_error() {
        // flat_fit: the Flat-BTF fitted to each reference view through the VDIM; the same
        // plan without it is the point-shaded Flat-BTF.
        let text = |fit: usize| {
            format!(
                "experiment = 'table1'\nmodels = ['pulli']\nresolution = 32\n\
                 flat_resolution = 32\nmesh_resolution = 24\nviews = 'grid:3x6@60'\n\
                 lights = 'grid:2x4@45'\nvdim_spp = 1\nflat_fit = {fit}\n"
            )
        };
        let (out0, shaded) = super::super::run_text("t1_fit0", &text(0));
        let (out8, fitted) = super::super::run_text("t1_fit8", &text(8));
        let get = |rows: &[super::Row]| {
            rows.iter()
                .find(|r| r.metric == "de_mean" && r.setting.get("filter").is_some())
                .map(|r| (r.value, r.setting.get("flat_fit").map(str::to_owned)))
                .unwrap()
        };
        let ((a, fa), (b, fb)) = (get(&shaded), get(&fitted));
        assert_eq!((fa, fb.as_deref()), (None, Some("8")));
        assert!(b < 0.8 * a, "ΔE mean fitted {b} against shaded {a}");
        let _ = std::fs::remove_dir_all(out0);
        let _ = std::fs::remove_dir_all(out8);
    }
}
