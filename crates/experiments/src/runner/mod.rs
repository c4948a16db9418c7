//! `experiments run FILE.toml`: a validated plan, jobs that can resume, tidy CSV, Markdown and
//! figures (DESIGN §6).
//!
//! Architecture invariant: the whole plan is validated before any work starts; a bad file
//! leaves no output behind. Outputs are written atomically, and the CSV depends only on the
//! plan (and its seed), never on whether the run was resumed.

pub mod fig10;
mod figures;
pub mod gpu;
pub mod jobs;
pub mod model_spec;
mod pareto;
pub mod rd;
mod rd_inputs;
pub mod rows;
pub mod schema;
mod setup;
pub mod shard;
pub mod slice_metrics;
mod sweep;
pub mod table1;
pub mod table2;
pub mod table3;

use anyhow::{Context, Result};
use btf_codec::Registry;
use indicatif::{ProgressBar, ProgressStyle};
use jobs::{JobStore, StoreMode};
use rows::{Row, Setting, markdown_table, to_csv, write_atomic};
use schema::{Plan, Scale};
use shard::Shard;
use std::path::{Path, PathBuf};
use std::time::Instant;

pub use sweep::{MergeArgs, PlanArgs, StatusArgs, merge, plan, status};

/// Arguments of `experiments run`.
#[derive(clap::Args)]
pub struct RunArgs {
    /// The experiment file, e.g. `table3.toml` (a bare name is looked up in experiments/).
    file: PathBuf,
    /// Output folder.
    #[arg(long, default_value = "results")]
    out: PathBuf,
    /// Skip the jobs an interrupted run of the same plan already finished.
    #[arg(long)]
    resume: bool,
    /// `paper` (the file's values) or `quick` (its `[quick]` overrides; small, for tests).
    #[arg(long, value_enum, default_value = "paper")]
    scale: Scale,
    /// Run only shard I of N (0-based) into OUT's job store, which shards share and never
    /// clear; `experiments merge` then writes the outputs.
    #[arg(long, value_name = "I/N")]
    shard: Option<Shard>,
    /// Worker threads (default: one per core).
    #[arg(long, value_name = "N")]
    threads: Option<usize>,
}

/// How a run is carried out (what `experiments run` takes besides the file).
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// Output folder: `OUT/NAME.csv`, `OUT/NAME.md`, figures in `OUT/NAME/`.
    pub out: PathBuf,
    /// Skip the jobs an interrupted run of the same plan already finished.
    pub resume: bool,
    /// The scale of the plan.
    pub scale: Scale,
    /// Print the Markdown report and the written paths on stdout when done.
    pub print_report: bool,
    /// Run only this shard's jobs into the shared job store (no outputs; see `merge`).
    pub shard: Option<Shard>,
}

impl RunOptions {
    /// Paper scale into `out`, no resume, report printed.
    pub fn new(out: impl Into<PathBuf>) -> Self {
        Self {
            out: out.into(),
            resume: false,
            scale: Scale::Paper,
            print_report: true,
            shard: None,
        }
    }
}

/// One unit of work: a model of an experiment, or one codec point of a model (`rd`). Its rows
/// are saved when it finishes.
pub struct Job {
    /// Unique id within the plan, e.g. `table3/button` or `rd/button/pca-global/k=8/btf`.
    pub id: String,
    /// The model it computes.
    pub model: model_spec::ModelSpec,
    /// Estimated cost from the plan alone (arbitrary units, about texel-values times work per
    /// value), for balancing shards and for the ETA.
    pub cost: f64,
    /// The codec point of the job, if it is one (`rd`): indices into the experiment's codec
    /// list and that codec's sweep, and the representation.
    pub point: Option<JobPoint>,
}

/// A codec point of a job (see [`Job::point`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct JobPoint {
    /// Index into the experiment's codecs.
    pub codec: usize,
    /// Index into that codec's settings.
    pub setting: usize,
    /// The input.
    pub representation: schema::Representation,
}

/// What a running job may use besides its plan.
pub struct JobContext<'a> {
    /// The figure folder of the run (`OUT/NAME/`).
    pub figures: &'a Path,
    /// Progress of the job.
    pub bar: &'a ProgressBar,
    /// The codecs `[[codecs]]` entries name.
    pub registry: &'a Registry,
    /// Where a job may cache its model's inputs for the other jobs of the same model
    /// (`OUT/.NAME.jobs/inputs/`, removed once all of that model's jobs are finished).
    pub inputs: &'a Path,
}

/// What an experiment kind provides. Each kind's validated configuration
/// ([`schema::ExperimentConfig`]) implements it.
pub trait Experiment {
    /// The jobs of a plan, in output order: one per model unless an experiment says otherwise.
    fn jobs(&self, plan: &Plan) -> Vec<Job> {
        plan.models
            .iter()
            .map(|m| Job {
                id: format!("{}/{m}", plan.name),
                model: m.clone(),
                cost: base_cost(plan),
                point: None,
            })
            .collect()
    }
    /// Runs one job.
    fn run(&self, plan: &Plan, job: &Job, cx: &JobContext<'_>) -> Result<Vec<Row>>;
    /// Figures drawn from all the rows of a run (after every job; also by `experiments report`).
    fn figures(&self, _plan: &Plan, _rows: &[Row], _dir: &Path) -> Result<()> {
        Ok(())
    }
    /// The Markdown report of the finished rows.
    fn report(&self, plan: &Plan, rows: &[Row]) -> String {
        format!("# {}\n\n{}", plan.name, markdown_table(rows))
    }
}

/// Test aid: `EXPERIMENTS_JOB_DELAY_MS` pauses after each saved job, so that a test can
/// interrupt a run between jobs deterministically.
fn job_delay() {
    if let Some(ms) = std::env::var("EXPERIMENTS_JOB_DELAY_MS")
        .ok()
        .and_then(|v| v.parse().ok())
    {
        std::thread::sleep(std::time::Duration::from_millis(ms));
    }
}

/// Runs `experiments run` with the codecs of `registry`.
pub fn run(args: &RunArgs, registry: &Registry) -> Result<()> {
    let options = RunOptions {
        out: args.out.clone(),
        resume: args.resume,
        scale: args.scale,
        print_report: true,
        shard: args.shard,
    };
    if let Some(n) = args.threads {
        if n == 0 {
            anyhow::bail!("--threads 0: expected at least 1 worker thread");
        }
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build_global()
            .with_context(|| format!("--threads {n}: cannot start the worker threads"))?;
    }
    run_file(&args.file, &options, registry).map(|_| ())
}

/// `#[serde(skip_serializing_if = "is_zero")]` for a knob whose default 0 is left out of a
/// plan's canonical text, so that plans written before the knob keep their fingerprints.
pub(crate) fn is_zero(x: &usize) -> bool {
    *x == 0
}

/// The default cost estimate of a per-model job: the reference's texel-values times its
/// samples per texel.
pub fn base_cost(plan: &Plan) -> f64 {
    let values = plan.views.len() * plan.lights.len() * plan.resolution * plan.resolution * 3;
    values as f64 * (plan.spp * plan.spp) as f64
}

/// Validates the experiment file, runs every job that is not finished yet, writes
/// `OUT/NAME.csv`, `OUT/NAME.md` and the figures, and returns the plan and all its rows.
pub fn run_file(
    file: &Path,
    options: &RunOptions,
    registry: &Registry,
) -> Result<(Plan, Vec<Row>)> {
    let plan = schema::load(file, options.scale, registry)?;
    let rows = run_plan(&plan, options, registry)?;
    Ok((plan, rows))
}

/// Runs a validated plan (see [`run_file`]). With a shard in `options`, runs only that
/// shard's jobs into the shared job store and returns their rows, writing no outputs.
pub fn run_plan(plan: &Plan, options: &RunOptions, registry: &Registry) -> Result<Vec<Row>> {
    let exp = plan.experiment.experiment();
    let jobs = exp.jobs(plan);
    let mode = match (options.shard, options.resume) {
        (Some(_), _) => StoreMode::Shared,
        (None, true) => StoreMode::Resume,
        (None, false) => StoreMode::Fresh,
    };
    let (store, resumed) = JobStore::open(
        &options.out,
        &plan.name,
        &plan.fingerprint(),
        &plan.canonical(),
        mode,
    )?;
    let mine: Vec<&Job> = match options.shard {
        None => jobs.iter().collect(),
        Some(sh) => {
            let of = shard::assign_jobs(&jobs, sh.count);
            jobs.iter()
                .zip(of)
                .filter(|&(_, s)| s == sh.index)
                .map(|(j, _)| j)
                .collect()
        }
    };
    let figures = options.out.join(&plan.name);
    std::fs::create_dir_all(&figures)
        .with_context(|| format!("cannot create {}", figures.display()))?;
    let shard_text = options
        .shard
        .map(|s| format!(" (shard {s}: {} of them)", mine.len()))
        .unwrap_or_default();
    eprintln!(
        "{}: {} job(s){shard_text}, {} x {} texels, {} views x {} lights{}",
        plan.file.display(),
        jobs.len(),
        plan.resolution,
        plan.resolution,
        plan.views.len(),
        plan.lights.len(),
        match (options.shard, resumed) {
            (Some(_), _) => " (shared job store)",
            (None, true) => " (resuming)",
            (None, false) => "",
        }
    );
    let inputs = store.inputs_dir();
    let run_clock = Instant::now();
    let total_cost: f64 = mine.iter().map(|j| j.cost).sum();
    let (mut left_cost, mut computed_cost) = (total_cost, 0.0f64);
    let mut all = Vec::new();
    for (i, job) in mine.iter().enumerate() {
        let count = format!("[{}/{}]", i + 1, mine.len());
        if let Some(rows) = store.finished(&job.id)? {
            eprintln!("  {count} {} already finished, skipped", job.id);
            left_cost -= job.cost;
            all.extend(rows);
            continue;
        }
        store.start(&job.id)?;
        let bar = ProgressBar::new(0).with_style(
            ProgressStyle::with_template("  {prefix:<16} [{bar:30}] {pos}/{len} {msg} ETA {eta}")
                .map_err(|e| anyhow::anyhow!("{e}"))?
                .progress_chars("=> "),
        );
        bar.set_prefix(job.id.clone());
        let clock = Instant::now();
        let cx = JobContext {
            figures: &figures,
            bar: &bar,
            registry,
            inputs: &inputs,
        };
        let mut rows = exp
            .run(plan, job, &cx)
            .with_context(|| format!("job {} failed", job.id))?;
        bar.finish_and_clear();
        // A point job's time is told apart by its id (a model's jobs share the model column).
        let mut setting = Setting::of("stage", "job");
        if job.point.is_some() {
            setting = setting.with("job", &job.id);
        }
        rows.push(Row {
            table: plan.kind().to_string(),
            model: job.model.to_string(),
            representation: String::new(),
            codec: String::new(),
            setting,
            metric: "seconds".into(),
            value: clock.elapsed().as_secs_f64(),
        });
        store.save(&job.id, &rows)?;
        sweep::drop_finished_inputs(&store, &jobs, &job.model)?;
        left_cost -= job.cost;
        computed_cost += job.cost;
        let eta = if left_cost > 0.0 && computed_cost > 0.0 {
            let secs = run_clock.elapsed().as_secs_f64() / computed_cost * left_cost;
            format!(", ETA {}", sweep::duration_text(secs))
        } else {
            String::new()
        };
        eprintln!(
            "  {count} {} done in {:.1} s{eta}",
            job.id,
            clock.elapsed().as_secs_f64()
        );
        job_delay();
        all.extend(rows);
    }
    if let Some(sh) = options.shard {
        eprintln!(
            "shard {sh} finished its {} job(s) in {}; once every shard has, `experiments merge {} \
             --out {}` writes {}.csv",
            mine.len(),
            options.out.join(format!(".{}.jobs", plan.name)).display(),
            plan.file.display(),
            options.out.display(),
            plan.name
        );
        return Ok(all);
    }
    write_outputs(plan, &all, options)?;
    store.close()?;
    Ok(all)
}

/// Writes `OUT/NAME.csv`, `OUT/NAME.md` and the figures of all the rows of a run.
fn write_outputs(plan: &Plan, all: &[Row], options: &RunOptions) -> Result<()> {
    let exp = plan.experiment.experiment();
    let figures = options.out.join(&plan.name);
    std::fs::create_dir_all(&figures)
        .with_context(|| format!("cannot create {}", figures.display()))?;
    exp.figures(plan, all, &figures)?;
    let csv_path = options.out.join(format!("{}.csv", plan.name));
    write_atomic(&csv_path, to_csv(all)?.as_bytes())?;
    let md = exp.report(plan, all);
    let md_path = options.out.join(format!("{}.md", plan.name));
    write_atomic(&md_path, md.as_bytes())?;
    if options.print_report {
        println!("{md}");
        println!("wrote {} and {}", csv_path.display(), md_path.display());
    }
    Ok(())
}

/// Arguments of `experiments report`.
#[derive(clap::Args)]
pub struct ReportArgs {
    /// The experiment file of the run.
    file: PathBuf,
    /// The folder the run wrote to.
    #[arg(long, default_value = "results")]
    out: PathBuf,
    /// The scale the run used.
    #[arg(long, value_enum, default_value = "paper")]
    scale: Scale,
}

/// Runs `experiments report`: reads `OUT/NAME.csv`, redraws the figures, rewrites `OUT/NAME.md`.
pub fn report(args: &ReportArgs, registry: &Registry) -> Result<()> {
    let plan = schema::load(&args.file, args.scale, registry)?;
    let exp = plan.experiment.experiment();
    let csv_path = args.out.join(format!("{}.csv", plan.name));
    let text = std::fs::read_to_string(&csv_path).with_context(|| {
        format!(
            "cannot read {} (expected the CSV of a finished run)",
            csv_path.display()
        )
    })?;
    let rows =
        rows::from_csv(&text).with_context(|| format!("cannot parse {}", csv_path.display()))?;
    let figures = args.out.join(&plan.name);
    std::fs::create_dir_all(&figures)
        .with_context(|| format!("cannot create {}", figures.display()))?;
    exp.figures(&plan, &rows, &figures)?;
    let md = exp.report(&plan, &rows);
    let md_path = args.out.join(format!("{}.md", plan.name));
    write_atomic(&md_path, md.as_bytes())?;
    println!(
        "wrote {} and the figures in {}",
        md_path.display(),
        figures.display()
    );
    Ok(())
}

/// Test aid: runs the experiment `text` (named `name`) at paper scale, that is its own values,
/// into a fresh temporary folder and returns the folder and its rows.
#[cfg(test)]
pub(crate) fn run_text(name: &str, text: &str) -> (PathBuf, Vec<Row>) {
    let out = std::env::temp_dir().join(format!("flatbtf-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let registry = crate::codecs::registry();
    let plan = schema::parse(
        text,
        &out.join(format!("{name}.toml")),
        Scale::Paper,
        &registry,
    )
    .expect("plan");
    let options = RunOptions {
        print_report: false,
        ..RunOptions::new(&out)
    };
    let rows = run_plan(&plan, &options, &registry).expect("run");
    (out, rows)
}

/// Test aid: runs an experiment file of `experiments/` at quick scale into a fresh temporary
/// folder and returns the folder and its rows.
#[cfg(test)]
pub(crate) fn run_quick(file: &str) -> (PathBuf, Vec<Row>) {
    let out = std::env::temp_dir().join(format!(
        "flatbtf-{}-{}",
        file.replace('.', "_"),
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&out);
    let options = RunOptions {
        out: out.clone(),
        resume: false,
        scale: Scale::Quick,
        print_report: false,
        shard: None,
    };
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../experiments")
        .join(file);
    run_file(&path, &options, &crate::codecs::registry()).expect("quick run");
    let stem = file.trim_end_matches(".toml");
    let text = std::fs::read_to_string(out.join(format!("{stem}.csv"))).expect("csv");
    (out, rows::from_csv(&text).expect("rows"))
}
