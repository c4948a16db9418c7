//! The sweep commands around sharded runs: `experiments plan` (the jobs as JSON lines),
//! `experiments merge` (the outputs from the shards' job store) and `experiments status`
//! (done, running, stale and pending jobs of a store).

use super::jobs::{JobState, JobStore, file_stem};
use super::rows::Row;
use super::schema::{self, Plan, Scale};
use super::{Job, RunOptions, shard, write_outputs};
use anyhow::{Context, Result, bail};
use btf_codec::Registry;
use std::io::Write as _;
use std::path::{Path, PathBuf};

/// Arguments of `experiments plan`.
#[derive(clap::Args)]
pub struct PlanArgs {
    /// The experiment file.
    file: PathBuf,
    /// The scale of the plan.
    #[arg(long, value_enum, default_value = "paper")]
    scale: Scale,
    /// Also print the shard of each job when split into this many shards.
    #[arg(long, value_name = "N")]
    shards: Option<usize>,
}

/// Arguments of `experiments merge` and `experiments status`.
#[derive(clap::Args)]
pub struct MergeArgs {
    /// The experiment file the shards ran.
    file: PathBuf,
    /// The folder the shards wrote to.
    #[arg(long, default_value = "results")]
    out: PathBuf,
    /// The scale the shards ran at.
    #[arg(long, value_enum, default_value = "paper")]
    scale: Scale,
}

/// Arguments of `experiments status`.
pub type StatusArgs = MergeArgs;

/// One line of `experiments plan`.
#[derive(serde::Serialize)]
struct PlanLine<'a> {
    id: &'a str,
    model: String,
    codec: &'a str,
    representation: &'a str,
    setting: String,
    cost: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    shard: Option<usize>,
}

/// Runs `experiments plan`: one JSON object per job, in plan order.
pub fn plan(args: &PlanArgs, registry: &Registry) -> Result<()> {
    let plan = schema::load(&args.file, args.scale, registry)?;
    if args.shards == Some(0) {
        bail!("--shards 0: expected at least 1 shard");
    }
    let jobs = plan.experiment.experiment().jobs(&plan);
    let shards = args.shards.map(|n| shard::assign_jobs(&jobs, n));
    let mut out = std::io::stdout().lock();
    for (i, job) in jobs.iter().enumerate() {
        let (codec, representation, setting) = describe(&plan, job);
        let line = PlanLine {
            id: &job.id,
            model: job.model.to_string(),
            codec,
            representation,
            setting,
            cost: job.cost,
            shard: shards.as_ref().map(|s| s[i]),
        };
        match writeln!(out, "{}", serde_json::to_string(&line)?) {
            // A reader that stops early (`plan FILE | head`) ends the listing, not an error.
            Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => return Ok(()),
            r => r.context("writing the plan to standard output")?,
        }
    }
    Ok(())
}

/// The codec name, representation and the setting as given in the file of a job (empty for
/// per-model jobs).
fn describe<'a>(plan: &'a Plan, job: &Job) -> (&'a str, &'static str, String) {
    let (Some(p), Some(codecs)) = (job.point, plan.experiment.codecs()) else {
        return ("", "", String::new());
    };
    let spec = &codecs[p.codec];
    let setting = super::rows::Setting::of_params(&spec.settings[p.setting]).to_string();
    (&spec.name, p.representation.name(), setting)
}

/// Runs `experiments merge`: checks that the store under `--out` holds every job of the plan,
/// then writes `NAME.csv`, `NAME.md` and the figures as an unsharded run would. Nothing is
/// written when a job is missing or the store is another plan's.
pub fn merge(args: &MergeArgs, registry: &Registry) -> Result<()> {
    let plan = schema::load(&args.file, args.scale, registry)?;
    let (store, rows) = merge_plan(&plan, &args.out)?;
    let options = RunOptions {
        out: args.out.clone(),
        resume: false,
        scale: args.scale,
        print_report: true,
        shard: None,
    };
    write_outputs(&plan, &rows, &options)?;
    let _ = std::fs::remove_dir_all(store.inputs_dir());
    Ok(())
}

/// The store under `out` and the rows of every job of `plan` from it, in plan order; an error
/// naming the missing jobs when some are not finished.
pub fn merge_plan(plan: &Plan, out: &Path) -> Result<(JobStore, Vec<Row>)> {
    let store = JobStore::existing(out, &plan.name, &plan.fingerprint())?;
    let jobs = plan.experiment.experiment().jobs(plan);
    let missing: Vec<&str> = jobs
        .iter()
        .filter(|j| store.state(&j.id) != JobState::Done)
        .map(|j| j.id.as_str())
        .collect();
    if !missing.is_empty() {
        let shown = missing
            .iter()
            .take(8)
            .copied()
            .collect::<Vec<_>>()
            .join(", ");
        let more = if missing.len() > 8 { ", …" } else { "" };
        bail!(
            "{} of the {} jobs of {} are not in {} yet: {shown}{more} (run the shards that hold \
             them; `experiments status` lists them)",
            missing.len(),
            jobs.len(),
            plan.file.display(),
            out.display()
        );
    }
    let mut rows = Vec::new();
    for job in &jobs {
        rows.extend(
            store
                .finished(&job.id)?
                .with_context(|| format!("job {} vanished from {}", job.id, out.display()))?,
        );
    }
    Ok((store, rows))
}

/// Runs `experiments status`: counts and lists the jobs of the store under `--out`.
pub fn status(args: &StatusArgs, registry: &Registry) -> Result<()> {
    let plan = schema::load(&args.file, args.scale, registry)?;
    let store = JobStore::existing(&args.out, &plan.name, &plan.fingerprint())?;
    let jobs = plan.experiment.experiment().jobs(&plan);
    let (mut done, mut running, mut stale, mut pending) = (0, 0, 0, 0);
    let mut lines = Vec::new();
    for job in &jobs {
        match store.state(&job.id) {
            JobState::Done => {
                done += 1;
                lines.push(format!("done     {}", job.id));
            }
            JobState::Stale(who) => {
                stale += 1;
                lines.push(format!(
                    "stale    {} ({who}: that process is gone; the job's shard, run again, redoes it)",
                    job.id
                ));
            }
            JobState::Running(who) => {
                running += 1;
                lines.push(format!("running  {} ({who})", job.id));
            }
            JobState::Pending => {
                pending += 1;
                lines.push(format!("pending  {}", job.id));
            }
        }
    }
    let stale_text = if stale > 0 {
        format!(", {stale} stale")
    } else {
        String::new()
    };
    println!(
        "{}: {} job(s): {done} done, {running} running, {pending} pending{stale_text}",
        plan.file.display(),
        jobs.len()
    );
    for line in lines {
        println!("{line}");
    }
    Ok(())
}

/// Removes the cached inputs of `model` once every job of that model is finished in `store`
/// (what keeps the cache's disk use to the models in flight).
pub fn drop_finished_inputs(
    store: &JobStore,
    jobs: &[Job],
    model: &super::model_spec::ModelSpec,
) -> Result<()> {
    let all_done = jobs
        .iter()
        .filter(|j| &j.model == model)
        .all(|j| store.state(&j.id) == JobState::Done);
    if all_done {
        let dir = store.inputs_dir();
        let prefix = format!("{}.", file_stem(&model.to_string()));
        if let Ok(entries) = std::fs::read_dir(&dir) {
            for e in entries.flatten() {
                if e.file_name().to_string_lossy().starts_with(&prefix) {
                    let _ = std::fs::remove_file(e.path());
                }
            }
        }
    }
    Ok(())
}

/// `12 s`, `4 min`, `2.5 h`.
pub fn duration_text(secs: f64) -> String {
    if secs < 90.0 {
        format!("{secs:.0} s")
    } else if secs < 5400.0 {
        format!("{:.0} min", secs / 60.0)
    } else {
        format!("{:.1} h", secs / 3600.0)
    }
}
