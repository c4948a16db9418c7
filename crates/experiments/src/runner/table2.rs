//! Report Table 2 (view coherency, §4.3) and Figure 11 (per-texel variance maps).
//!
//! For view k and texel t, `L_k(t)` is the vector of the CIELAB values of t under every light
//! (`lights × 3` numbers). The coherency variance of a texel is the population variance over
//! views of that vector, averaged over its `3 · lights` components:
//!
//! ```text
//! var(t) = 1 / (3 M) · Σ_{m, c} [ 1/K_t Σ_k L_k(t)[m, c]² − (1/K_t Σ_k L_k(t)[m, c])² ]
//!        = 1 / (3 M K_t) · Σ_k ‖L_k(t) − L̄(t)‖²
//! ```
//!
//! with M lights and K_t the views counted for t. Representations: `btf` (reference texel
//! (i, j), all views), `fbtf-filled` (Flat-BTF texel (s, t), push-pull filled, all views) and
//! `fbtf-visible` (Flat-BTF texel, only the views where it is defined; texels defined in fewer
//! than 2 views are skipped and counted). Metrics: the mean and the maximum over texels.
//!
//! Streaming: per texel running sums of `L` (`lights × 3` f64) and of `‖L‖²` over views.

use super::figures::{colorbar, log_map, magnify, side_by_side, zoom_for};
use super::rows::{Row, Setting};
use super::schema::Plan;
use super::setup::{exact_reference, prelude};
use super::{Experiment, Job, JobContext};
use anyhow::Result;
use btf_core::rgb_to_lab;
use btf_synth::flat_pipeline::FlatPipeline;
use btf_synth::reference::reference_view;
use btf_synth::vdim::VdimParams;
use rayon::prelude::*;
use std::fmt::Write as _;
use std::time::Instant;

/// The Table 2 experiment.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Table2;

/// The report's Table 2: model, then (average, maximal) variance of btf, filled, visible.
const REPORT: [(&str, [(f64, f64); 3]); 4] = [
    ("sponge", [(39.82, 41.57), (18.95, 30.32), (5.19, 24.8)]),
    ("button", [(35.38, 41.93), (16.87, 32.92), (7.14, 18.89)]),
    ("isba", [(14.29, 33.14), (8.75, 29.65), (5.12, 9.96)]),
    ("pulli", [(23.20, 26.85), (7.83, 19.46), (1.38, 10.01)]),
];

/// The representations, in table order.
pub const REPRESENTATIONS: [&str; 3] = ["btf", "fbtf-filled", "fbtf-visible"];

/// Per-texel running sums of the lighting vectors `L_k(t)` over views.
#[derive(Debug, Clone)]
pub struct Coherency {
    lights: usize,
    /// `texels × lights × 3`: Σ_k L_k(t).
    sum: Vec<f64>,
    /// `texels`: Σ_k ‖L_k(t)‖².
    sq: Vec<f64>,
    /// `texels`: K_t, the views counted.
    count: Vec<u32>,
}

impl Coherency {
    /// Empty sums for `texels` texels and `lights` lights.
    pub fn new(texels: usize, lights: usize) -> Self {
        Self {
            lights,
            sum: vec![0.0; texels * lights * 3],
            sq: vec![0.0; texels],
            count: vec![0; texels],
        }
    }

    /// Adds one view: `lab(light, texel)` is the CIELAB value of a texel under a light;
    /// texels with `defined` false (when given) are left out of this view. Parallel over texels.
    pub fn add<F>(&mut self, defined: Option<&[bool]>, lab: F)
    where
        F: Fn(usize, usize) -> [f64; 3] + Sync,
    {
        let nl = self.lights;
        self.sum
            .par_chunks_mut(nl * 3)
            .zip(self.sq.par_iter_mut())
            .zip(self.count.par_iter_mut())
            .enumerate()
            .for_each(|(t, ((sum, sq), count))| {
                if defined.is_some_and(|d| !d[t]) {
                    return;
                }
                let mut s2 = 0.0;
                for l in 0..nl {
                    let v = lab(l, t);
                    for c in 0..3 {
                        sum[l * 3 + c] += v[c];
                        s2 += v[c] * v[c];
                    }
                }
                *sq += s2;
                *count += 1;
            });
    }

    /// The variance of every texel (module formula); `None` where fewer than 2 views counted.
    pub fn variances(&self) -> Vec<Option<f64>> {
        let nl = self.lights;
        self.sum
            .par_chunks(nl * 3)
            .zip(self.sq.par_iter())
            .zip(self.count.par_iter())
            .map(|((sum, &sq), &k)| {
                if k < 2 {
                    return None;
                }
                let k = f64::from(k);
                let mean2: f64 = sum.iter().map(|s| (s / k) * (s / k)).sum();
                Some(((sq / k - mean2) / (3 * nl) as f64).max(0.0))
            })
            .collect()
    }
}

/// Mean and maximum of the defined variances and the number of skipped texels.
pub fn summarize(vars: &[Option<f64>]) -> (f64, f64, usize) {
    let (mut sum, mut max, mut n) = (0.0, 0.0f64, 0usize);
    for v in vars.iter().flatten() {
        sum += v;
        max = max.max(*v);
        n += 1;
    }
    let mean = if n > 0 { sum / n as f64 } else { 0.0 };
    (mean, max, vars.len() - n)
}

impl Experiment for Table2 {
    fn run(&self, plan: &Plan, job: &Job, cx: &JobContext<'_>) -> Result<Vec<Row>> {
        let (figures, bar) = (cx.figures, cx.bar);
        let (mut rows, s, views, lights) = prelude(plan, &job.model)?;
        let (model, n, nl) = (job.model.to_string(), plan.resolution, lights.len());
        let mut stage: Vec<(&str, &str, f64)> = Vec::new();
        bar.set_length(2 * views.len() as u64);

        // The reference BTF, view by view.
        bar.set_message("BTF views");
        let rparams = exact_reference(plan);
        let (mut t_ref, mut t_acc) = (0.0, 0.0);
        let mut btf = Coherency::new(n * n, nl);
        for &v in &views {
            let clock = Instant::now();
            let data = reference_view(&s.scene, v, &lights, &rparams)?;
            t_ref += clock.elapsed().as_secs_f64();
            let clock = Instant::now();
            let nn = n * n;
            btf.add(None, |l, t| rgb_to_lab(data.values[l * nn + t]));
            t_acc += clock.elapsed().as_secs_f64();
            bar.inc(1);
        }
        stage.push(("btf", "reference", t_ref));
        stage.push(("btf", "coherency", t_acc));
        let btf_var = btf.variances();
        drop(btf);

        // The Flat-BTF, view by view: filled (all views) and visible only.
        bar.set_message("Flat-BTF views");
        let clock = Instant::now();
        let vparams = VdimParams {
            resolution: plan.resolution,
            samples_per_axis: 1,
        };
        let pipeline = FlatPipeline::new(&s.scene, &s.gi, &s.param.uv, &lights, vparams)?;
        stage.push(("fbtf", "flat_setup", clock.elapsed().as_secs_f64()));
        let m = pipeline.flat_resolution();
        let mm = m * m;
        let mut filled_acc = Coherency::new(mm, nl);
        let mut visible_acc = Coherency::new(mm, nl);
        let (mut t_flat, mut t_fill, mut t_acc) = (0.0, 0.0, 0.0);
        for &v in &views {
            let clock = Instant::now();
            let data = pipeline.builder().view(v)?;
            t_flat += clock.elapsed().as_secs_f64();
            let clock = Instant::now();
            let filled = pipeline.fill(&data)?;
            t_fill += clock.elapsed().as_secs_f64();
            let clock = Instant::now();
            // Lab once per value; push-pull never changes defined texels, so the visible
            // representation reads the same Lab values where the mask is set.
            let lab: Vec<[f64; 3]> = filled.par_iter().map(|p| rgb_to_lab(*p)).collect();
            filled_acc.add(None, |l, t| lab[l * mm + t]);
            visible_acc.add(Some(&data.mask), |l, t| {
                let k = l * mm + t;
                if data.values[k] == filled[k] {
                    lab[k]
                } else {
                    rgb_to_lab(data.values[k])
                }
            });
            t_acc += clock.elapsed().as_secs_f64();
            bar.inc(1);
        }
        stage.push(("fbtf", "flat", t_flat));
        stage.push(("fbtf", "fill", t_fill));
        stage.push(("fbtf", "coherency", t_acc));
        let filled_var = filled_acc.variances();
        drop(filled_acc);
        let visible_var = visible_acc.variances();
        drop(visible_acc);

        let row = |representation: &str, setting: Setting, metric: &str, value: f64| {
            Row::new(
                plan.kind(),
                &model,
                representation,
                "",
                setting,
                metric,
                value,
            )
        };
        let mut hi = 0.0f64;
        for (rep, vars) in REPRESENTATIONS
            .iter()
            .zip([&btf_var, &filled_var, &visible_var])
        {
            let (mean, max, skipped) = summarize(vars);
            hi = hi.max(max);
            rows.push(row(rep, Setting::new(), "var_mean", mean));
            rows.push(row(rep, Setting::new(), "var_max", max));
            rows.push(row(
                rep,
                Setting::new(),
                "texels",
                (vars.len() - skipped) as f64,
            ));
            if *rep == "fbtf-visible" {
                rows.push(row(rep, Setting::new(), "skipped_texels", skipped as f64));
            }
        }
        for (rep, name, secs) in stage {
            rows.push(row(rep, Setting::of("stage", name), "seconds", secs));
        }

        // Figure 11: log10 variance maps on one common scale, skipped texels magenta.
        let clock = Instant::now();
        let hi = if hi > 0.0 { hi } else { 1.0 };
        let lo = hi * 1e-4;
        let zoom = zoom_for(n.max(m));
        let panel = |vars: &[Option<f64>], size: usize| {
            let v: Vec<f64> = vars.iter().map(|x| x.unwrap_or(0.0)).collect();
            let ok: Vec<bool> = vars.iter().map(Option::is_some).collect();
            magnify(&log_map(&v, &ok, size, lo, hi), zoom)
        };
        let maps = side_by_side(
            &[
                panel(&btf_var, n),
                panel(&filled_var, m),
                panel(&visible_var, m),
            ],
            8,
        );
        let bar_img = colorbar(maps.width, 16);
        let mut fig = super::figures::Canvas::new(maps.width, maps.height + 24, [255; 3]);
        fig.blit(0, 0, &maps);
        fig.blit(0, maps.height + 8, &bar_img);
        fig.save(&figures.join(format!("{model}_fig11.png")))?;
        rows.push(row(
            "",
            Setting::of("stage", "figures"),
            "seconds",
            clock.elapsed().as_secs_f64(),
        ));
        rows.push(row("", Setting::of("figure", "11"), "log_lo", lo));
        rows.push(row("", Setting::of("figure", "11"), "log_hi", hi));
        Ok(rows)
    }

    fn report(&self, plan: &Plan, rows: &[Row]) -> String {
        let get = |model: &str, rep: &str, metric: &str| {
            rows.iter()
                .find(|r| r.model == model && r.representation == rep && r.metric == metric)
                .map(|r| r.value)
        };
        let mut out = format!(
            "# Table 2: view coherency of the BTF and the Flat-BTF\n\n\
             {} views ({}) × {} lights ({}), {}×{} texels. For view k and texel t, L_k(t) holds \
             the CIELAB (L*, a*, b*) values of t under every light (3 · lights numbers; BTF at \
             reference texel (i, j), Flat-BTF at parameter texel (s, t)). The variance of a \
             texel is the population variance over views of that vector, averaged over its \
             components:\n\n\
             `var(t) = 1/(3·lights·K_t) · Σ_k ‖L_k(t) − L̄(t)‖²`, with L̄(t) the mean over the \
             K_t views counted (all views for `btf` and `fbtf-filled`; for `fbtf-visible` only the \
             views in which the texel is defined, texels defined in fewer than 2 views skipped).\n\n\
             Mean and maximum of var(t) over texels; report values (Table 2) in parentheses. The \
             issue's goal: fbtf-filled mean ≤ ½ of btf, fbtf-visible mean ≤ ⅓ of btf.\n\n\
             | model | representation | mean variance (report) | max variance (report) | mean / btf | goal |\n\
             | --- | --- | ---: | ---: | ---: | --- |\n",
            plan.views.len(),
            plan.views,
            plan.lights.len(),
            plan.lights,
            plan.resolution,
            plan.resolution
        );
        for m in &plan.models {
            let model = m.to_string();
            let rep = REPORT.iter().find(|r| r.0 == model).map(|r| r.1);
            let base = get(&model, "btf", "var_mean");
            for (k, r) in REPRESENTATIONS.iter().enumerate() {
                let (Some(mean), Some(max)) =
                    (get(&model, r, "var_mean"), get(&model, r, "var_max"))
                else {
                    continue;
                };
                let ratio = base.filter(|b| *b > 0.0).map(|b| mean / b);
                let goal = match (k, ratio) {
                    (1, Some(x)) => {
                        if x <= 0.5 {
                            "≤ ½: met"
                        } else {
                            "≤ ½: missed"
                        }
                    }
                    (2, Some(x)) => {
                        if x <= 1.0 / 3.0 {
                            "≤ ⅓: met"
                        } else {
                            "≤ ⅓: missed"
                        }
                    }
                    _ => "",
                };
                let _ = writeln!(
                    out,
                    "| {model} | {r} | {mean:.2}{} | {max:.2}{} | {} | {goal} |",
                    rep.map(|x| format!(" ({})", x[k].0)).unwrap_or_default(),
                    rep.map(|x| format!(" ({})", x[k].1)).unwrap_or_default(),
                    ratio.map(|x| format!("{x:.3}")).unwrap_or_default(),
                );
            }
        }
        out.push_str("\nSkipped texels of `fbtf-visible` (defined in fewer than 2 views):");
        for m in &plan.models {
            let model = m.to_string();
            if let Some(v) = get(&model, "fbtf-visible", "skipped_texels") {
                let _ = write!(out, " {model} {v},");
            }
        }
        out.pop();
        let _ = write!(
            out,
            ".\n\nFigures: `{}/MODEL_fig11.png` (report Fig. 11): log10 of var(t) for btf (image \
             texels), fbtf-filled and fbtf-visible (parameter texels), left to right, on one \
             scale from `log_lo` to `log_hi` (CSV, `figure=11`: 10⁻⁴ of the largest variance to \
             the largest) shown by the colour bar below (dark blue = low, yellow = high); \
             skipped texels are magenta.\n",
            plan.name
        );
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn variance_matches_closed_form() {
        // 2 texels, 1 light, 3 views. Texel 0: L = (a, 0, 0) for a = 0, 3, 6: the mean over
        // views is 3, Σ‖L − L̄‖² = 9 + 0 + 9 = 18, var = 18 / (3 · 1 · 3) = 2.
        // Texel 1: constant vector (5, 1, 2): var = 0.
        let mut c = Coherency::new(2, 1);
        for a in [0.0, 3.0, 6.0] {
            c.add(None, |_, t| {
                if t == 0 {
                    [a, 0.0, 0.0]
                } else {
                    [5.0, 1.0, 2.0]
                }
            });
        }
        let v = c.variances();
        assert!((v[0].unwrap() - 2.0).abs() < 1e-12, "{v:?}");
        assert!(v[1].unwrap().abs() < 1e-12, "{v:?}");
        assert_eq!(summarize(&v), (1.0, 2.0, 0));
    }

    #[test]
    fn masked_views_are_left_out_and_single_views_skipped() {
        // 2 lights; texel 0 defined in views 0 and 2 only, texel 1 in view 1 only.
        let masks = [[true, false], [false, true], [true, false]];
        let mut c = Coherency::new(2, 2);
        for (k, mask) in masks.iter().enumerate() {
            // Light l of view k: (10 k + l, 2 l, 0); an undefined value would be -1000.
            c.add(Some(mask), |l, t| {
                if mask[t] {
                    [10.0 * k as f64 + l as f64, 2.0 * l as f64, 0.0]
                } else {
                    [-1000.0; 3]
                }
            });
        }
        let v = c.variances();
        // Texel 0: views 0 and 2: first components differ by 20 for both lights (var 100
        // each), others constant: var = (100 + 100) / (3 · 2) = 33.33.
        assert!((v[0].unwrap() - 200.0 / 6.0).abs() < 1e-9, "{v:?}");
        assert_eq!(v[1], None);
        let (mean, max, skipped) = summarize(&v);
        assert!((mean - 200.0 / 6.0).abs() < 1e-9 && (max - mean).abs() < 1e-12);
        assert_eq!(skipped, 1);
    }

    #[test]
    fn quick_run_lambertian_flat_btf_is_view_independent_where_defined() {
        // Pulli is Lambertian: a defined Flat-BTF value does not depend on the view, so the
        // visible-only variance is 0 (up to rounding), while the BTF's is not.
        let (out, rows) = super::super::run_quick("table2.toml");
        let get = |model: &str, rep: &str, metric: &str| {
            rows.iter()
                .find(|r| r.model == model && r.representation == rep && r.metric == metric)
                .map(|r| r.value)
                .unwrap()
        };
        for model in ["sponge", "button", "isba", "pulli"] {
            for rep in REPRESENTATIONS {
                let (mean, max) = (get(model, rep, "var_mean"), get(model, rep, "var_max"));
                assert!(
                    mean >= 0.0 && mean <= max + 1e-12,
                    "{model} {rep}: {mean} {max}"
                );
            }
            // Report Table 2's point: the Flat-BTF is more coherent across views than the
            // BTF (measured: filled 26-573 against BTF 125-587), and its visible-only
            // variance is 0 on the Lambertian models (Sponge, Isba, Pulli), not on Button's
            // Phong (measured 371).
            let (btf, filled, visible) = (
                get(model, "btf", "var_mean"),
                get(model, "fbtf-filled", "var_mean"),
                get(model, "fbtf-visible", "var_mean"),
            );
            assert!(
                btf > 50.0 && filled < btf && visible <= filled,
                "{model}: {btf} {filled} {visible}"
            );
            let lambertian = model != "button";
            assert_eq!(
                get(model, "fbtf-visible", "var_max") < 1e-6,
                lambertian,
                "{model}: {visible}"
            );
            if model != "button" {
                assert!(filled < 0.5 * btf, "{model}: {filled} vs {btf}");
            }
            assert!(
                out.join("table2")
                    .join(format!("{model}_fig11.png"))
                    .exists()
            );
        }
        let _ = std::fs::remove_dir_all(out);
    }
}
