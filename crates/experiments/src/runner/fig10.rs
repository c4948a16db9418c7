//! Report Figure 10: the interpolation error of the indirection (§4.2).
//!
//! For every sampling of the plan (default `grid:8x32`, `grid:16x16`, `ubo81`) the VDIMs of
//! its views are computed (oversampled, `vdim_spp`²) and encoded as `R + d δ`
//! ([`VdimEncoding::encode`]). For every test view (a `grid:PxA@T` offset by half a step in
//! both angles, so no test view is a sampled one) the VDIM computed directly at that view is
//! compared with the one interpolated from each encoding ([`VdimEncoding::evaluate_view`]):
//! the error of a texel is `N · |VDIM_interpolated − VDIM_direct|` (texels), over the texels
//! whose direct ray hit. Per (sampling, test view): mean, max and variance; per (sampling,
//! test ring): the mean of the means and the max of the maxima over azimuths, plotted against
//! the polar angle.

use super::figures::{Series, line_plot};
use super::rows::{Row, Setting, markdown_header};
use super::schema::Plan;
use super::setup::prelude;
use super::{Experiment, Job, JobContext};
use anyhow::{Result, bail};
use btf_core::{Direction, RunningStats, Sampling};
use btf_synth::vdim::{VdimEncoding, VdimParams, VdimView, vdim_view};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::time::Instant;

/// The Figure 10 experiment.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Fig10 {
    /// Samples per axis of the VDIMs (default 2, quick 1).
    pub vdim_spp: usize,
    /// The view samplings whose VDIM interpolation is measured (default `grid:8x32`,
    /// `grid:16x16`, `ubo81`; quick `grid:3x8@80`, `grid:5x4@80`).
    pub samplings: Vec<Sampling>,
    /// The test views: a `grid:PxA@T` whose directions are offset by half a step in both
    /// angles from the grid's own (default `grid:24x48@80`, quick `grid:4x6@80`).
    pub test_views: Sampling,
}

/// Curve colours, in sampling order.
pub const COLORS: [([u8; 3], &str); 6] = [
    ([220, 40, 40], "red"),
    ([40, 90, 220], "blue"),
    ([30, 160, 60], "green"),
    ([230, 150, 20], "orange"),
    ([140, 60, 180], "purple"),
    ([0, 0, 0], "black"),
];

/// The test directions of an offset grid: θ_k = (k + ½) T / P, φ_a = (a + ½) 360° / A.
pub fn test_directions(s: &Sampling) -> Vec<Direction> {
    match s {
        Sampling::Grid {
            polar,
            azimuth,
            theta_max_deg,
        } => (0..*polar)
            .flat_map(|k| {
                (0..*azimuth).map(move |a| {
                    Direction::from_degrees(
                        (k as f64 + 0.5) * theta_max_deg / *polar as f64,
                        (a as f64 + 0.5) * 360.0 / *azimuth as f64,
                    )
                })
            })
            .collect(),
        other => other.directions(),
    }
}

/// Statistics of the indirection error in texels, `n · |a − b|`, over the texels where
/// `hit` is true.
pub fn indirection_error(a: &[[f64; 2]], b: &[[f64; 2]], hit: &[bool], n: usize) -> RunningStats {
    let mut s = RunningStats::new();
    for ((p, q), &h) in a.iter().zip(b).zip(hit) {
        if h {
            s.push(n as f64 * ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2)).sqrt());
        }
    }
    s
}

fn round2(x: f64) -> f64 {
    (x * 100.0).round() / 100.0
}

impl Experiment for Fig10 {
    fn run(&self, plan: &Plan, job: &Job, cx: &JobContext<'_>) -> Result<Vec<Row>> {
        let (figures, bar) = (cx.figures, cx.bar);
        let (mut rows, s, _, _) = prelude(plan, &job.model)?;
        let (model, n) = (job.model.to_string(), plan.resolution);
        let params = VdimParams {
            resolution: n,
            samples_per_axis: self.vdim_spp,
        };
        let tests = test_directions(&self.test_views);
        let sampled: usize = self.samplings.iter().map(Sampling::len).sum();
        bar.set_length((sampled + tests.len() + 1) as u64);
        bar.set_message("sampled VDIMs");
        let row = |rep: &str, setting: Setting, metric: &str, value: f64| {
            Row::new(plan.kind(), &model, rep, "", setting, metric, value)
        };

        let r = vdim_view(
            &s.scene,
            &s.param.uv,
            Direction::from_degrees(0.0, 0.0),
            &params,
        )?;
        bar.inc(1);
        let mut encodings = Vec::new();
        for sampling in &self.samplings {
            let clock = Instant::now();
            let mut maps: Vec<VdimView> = Vec::with_capacity(sampling.len());
            for d in sampling.directions() {
                maps.push(vdim_view(&s.scene, &s.param.uv, d, &params)?);
                bar.inc(1);
            }
            let enc = VdimEncoding::encode(&r, &maps)?;
            drop(maps);
            rows.push(row(
                "vdim",
                Setting::of("sampling", sampling).with("stage", "encode"),
                "seconds",
                clock.elapsed().as_secs_f64(),
            ));
            encodings.push((sampling.to_string(), enc));
        }

        bar.set_message("test views");
        let (mut t_direct, mut t_interp) = (0.0, 0.0);
        // (sampling index, theta key) -> (theta, sum of means, count, max of maxima)
        let mut rings: BTreeMap<(usize, i64), (f64, f64, usize, f64)> = BTreeMap::new();
        for &d in &tests {
            let clock = Instant::now();
            let direct = vdim_view(&s.scene, &s.param.uv, d, &params)?;
            t_direct += clock.elapsed().as_secs_f64();
            let (theta, phi) = d.to_degrees();
            for (si, (name, enc)) in encodings.iter().enumerate() {
                let clock = Instant::now();
                let interp = enc.evaluate_view(d);
                let e = indirection_error(&interp, &direct.coords, &direct.hit, n);
                t_interp += clock.elapsed().as_secs_f64();
                let setting = Setting::of("sampling", name)
                    .with("theta", round2(theta))
                    .with("phi", round2(phi));
                let (mean, max) = if e.is_empty() {
                    (0.0, 0.0)
                } else {
                    (e.mean(), e.max())
                };
                rows.push(row("vdim", setting.clone(), "indirection_err_mean", mean));
                rows.push(row("vdim", setting.clone(), "indirection_err_max", max));
                rows.push(row("vdim", setting, "indirection_err_var", e.variance()));
                let key = (si, (theta * 100.0).round() as i64);
                let ring = rings.entry(key).or_insert((theta, 0.0, 0, 0.0));
                ring.1 += mean;
                ring.2 += 1;
                ring.3 = ring.3.max(max);
            }
            bar.inc(1);
        }
        if encodings.is_empty() {
            bail!("no sampling to measure (expected at least one in 'samplings')");
        }
        for (&(si, _), &(theta, sum, count, max)) in &rings {
            let setting = Setting::of("sampling", &encodings[si].0).with("theta", round2(theta));
            rows.push(row(
                "vdim",
                setting.clone(),
                "ring_err_mean",
                sum / count as f64,
            ));
            rows.push(row("vdim", setting, "ring_err_max", max));
        }
        rows.push(row(
            "vdim",
            Setting::of("stage", "direct"),
            "seconds",
            t_direct,
        ));
        rows.push(row(
            "vdim",
            Setting::of("stage", "interpolate"),
            "seconds",
            t_interp,
        ));

        // The plots: ring mean (and ring max) against θ, one curve per sampling.
        for (metric, suffix) in [(2usize, ""), (3, "_max")] {
            let series: Vec<Series> = encodings
                .iter()
                .enumerate()
                .map(|(si, _)| Series {
                    color: COLORS[si % COLORS.len()].0,
                    points: rings
                        .iter()
                        .filter(|(k, _)| k.0 == si)
                        .map(|(_, v)| (v.0, if metric == 2 { v.1 / v.2 as f64 } else { v.3 }))
                        .collect(),
                })
                .collect();
            let y_title = if metric == 2 {
                "mean VDIM error (texels)"
            } else {
                "largest VDIM error (texels)"
            };
            let titles = ("view polar angle θ (degrees)", y_title);
            let (canvas, ymax) = line_plot(&series, (0.0, 90.0), 10.0, titles);
            canvas.save(&figures.join(format!("{model}{suffix}.png")))?;
            rows.push(row(
                "",
                Setting::of("figure", format!("{model}{suffix}")),
                "plot_ymax",
                ymax,
            ));
        }
        Ok(rows)
    }

    fn report(&self, plan: &Plan, rows: &[Row]) -> String {
        let names: Vec<String> = self.samplings.iter().map(|s| s.to_string()).collect();
        let mut out = format!(
            "# Figure 10: interpolation error of the indirection\n\n\
             VDIMs ({}×{} texels, {}×{} rays averaged per texel) of the samplings {} are encoded \
             as R + d·δ and interpolated (linear in θ, directional over φ, report §4.2) at the \
             test views `{}` offset by half a step in θ and φ (θ_k = (k + ½)·θmax/P, φ_a = \
             (a + ½)·360°/A). Error of a texel: N·|VDIM_interpolated − VDIM_direct| in texels, \
             over the texels whose direct ray hit. Per test view the CSV holds mean, max and \
             variance (`indirection_err_*`); below, per polar angle θ, the mean over azimuths \
             of the per-view mean error, and (after /) the largest error of the ring. Views \
             beyond a sampling's last ring (ubo81: 75°) are clamped to that ring.\n\n",
            plan.resolution,
            plan.resolution,
            self.vdim_spp,
            self.vdim_spp,
            names
                .iter()
                .map(|n| format!("`{n}`"))
                .collect::<Vec<_>>()
                .join(", "),
            self.test_views
        );
        for m in &plan.models {
            let model = m.to_string();
            let _ = write!(out, "## {model}\n\n");
            let columns = names.iter().map(|n| format!("{n} mean / max"));
            markdown_header(&mut out, "| θ (°) |", "| ---: |", columns);
            let mut thetas: Vec<String> = Vec::new();
            for r in rows {
                if r.model == model
                    && r.metric == "ring_err_mean"
                    && let Some(t) = r.setting.get("theta")
                    && !thetas.iter().any(|x| x == t)
                {
                    thetas.push(t.to_string());
                }
            }
            let get = |metric: &str, sampling: &str, theta: &str| {
                rows.iter()
                    .find(|r| {
                        r.model == model
                            && r.metric == metric
                            && r.setting == Setting::of("sampling", sampling).with("theta", theta)
                    })
                    .map(|r| r.value)
            };
            for t in &thetas {
                let _ = write!(out, "| {t} |");
                for n in &names {
                    match (get("ring_err_mean", n, t), get("ring_err_max", n, t)) {
                        (Some(a), Some(b)) => {
                            let _ = write!(out, " {a:.3} / {b:.2} |");
                        }
                        _ => out.push_str(" |"),
                    }
                }
                out.push('\n');
            }
            out.push_str("| all |");
            for n in &names {
                let means: Vec<f64> = rows
                    .iter()
                    .filter(|r| {
                        r.model == model
                            && r.metric == "indirection_err_mean"
                            && r.setting.has("sampling", n)
                    })
                    .map(|r| r.value)
                    .collect();
                let mean = means.iter().sum::<f64>() / means.len().max(1) as f64;
                let _ = write!(out, " {mean:.3} |");
            }
            out.push_str("\n\n");
            let ymax = |fig: &str| {
                rows.iter()
                    .find(|r| r.model == model && r.setting == Setting::of("figure", fig))
                    .map(|r| r.value)
                    .unwrap_or(0.0)
            };
            let _ = writeln!(
                out,
                "Plots: `{name}/{model}.png` (mean error, y axis 0 to {} texels) and \
                 `{name}/{model}_max.png` (ring maximum, 0 to {} texels); x axis θ from 0° to 90°, \
                 ticks every 10°.\n",
                ymax(&model),
                ymax(&format!("{model}_max")),
                name = plan.name,
            );
        }
        out.push_str("Curve colours: ");
        let legend: Vec<String> = names
            .iter()
            .enumerate()
            .map(|(i, n)| format!("{} = `{n}`", COLORS[i % COLORS.len()].1))
            .collect();
        out.push_str(&legend.join(", "));
        out.push_str(".\n");
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn identical_maps_have_zero_error_and_a_shift_is_measured_in_texels() {
        let a = vec![[0.25, 0.5], [0.75, 0.125], [0.1, 0.9]];
        let e = indirection_error(&a, &a, &[true; 3], 64);
        assert_eq!(
            (e.count(), e.mean(), e.max(), e.variance()),
            (3, 0.0, 0.0, 0.0)
        );
        // Shift texel 0 by (3, 4) / 64: 5 texels; texel 2 is a miss and left out.
        let mut b = a.clone();
        b[0] = [0.25 + 3.0 / 64.0, 0.5 + 4.0 / 64.0];
        b[2] = [0.0, 0.0];
        let e = indirection_error(&b, &a, &[true, true, false], 64);
        assert_eq!(e.count(), 2);
        assert!((e.max() - 5.0).abs() < 1e-12 && (e.mean() - 2.5).abs() < 1e-12);
        assert!((e.variance() - 6.25).abs() < 1e-9);
    }

    #[test]
    fn test_views_are_offset_from_the_grid() {
        let g: Sampling = "grid:4x6@80".parse().unwrap();
        let d = test_directions(&g);
        assert_eq!(d.len(), 24);
        let (t, p) = d[0].to_degrees();
        assert!((t - 10.0).abs() < 1e-9 && (p - 30.0).abs() < 1e-9);
        let (t, _) = d[23].to_degrees();
        assert!((t - 70.0).abs() < 1e-9);
    }

    #[test]
    fn quick_run_error_grows_towards_grazing_views() {
        let (out, rows) = super::super::run_quick("fig10.toml");
        for model in ["sponge", "button", "isba", "pulli"] {
            for sampling in ["grid:4x8", "grid:6x6", "ubo81"] {
                let ring: Vec<f64> = rows
                    .iter()
                    .filter(|r| {
                        r.model == model
                            && r.metric == "ring_err_mean"
                            && r.setting
                                .get("sampling")
                                .is_some_and(|s| s.starts_with(sampling))
                    })
                    .map(|r| r.value)
                    .collect();
                // 6 test rings (grid:6x8@80), the last (73.3°) worse than the first (6.7°).
                assert_eq!(ring.len(), 6, "{model} {sampling}");
                assert!(ring.iter().all(|e| e.is_finite() && *e >= 0.0));
                assert!(ring[5] > ring[0], "{model} {sampling}: {ring:?}");
            }
            assert!(out.join("fig10").join(format!("{model}.png")).exists());
        }
        let _ = std::fs::remove_dir_all(out);
    }
}
