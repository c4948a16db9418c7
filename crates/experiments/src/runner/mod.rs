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
pub mod rd;
pub mod rows;
pub mod schema;
mod setup;
pub mod table1;
pub mod table2;
pub mod table3;

use anyhow::{Context, Result};
use btf_codec::Registry;
use indicatif::{ProgressBar, ProgressStyle};
use jobs::JobStore;
use rows::{Row, Setting, markdown_table, to_csv, write_atomic};
use schema::{Plan, Scale};
use std::path::{Path, PathBuf};
use std::time::Instant;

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
}

impl RunOptions {
    /// Paper scale into `out`, no resume, report printed.
    pub fn new(out: impl Into<PathBuf>) -> Self {
        Self {
            out: out.into(),
            resume: false,
            scale: Scale::Paper,
            print_report: true,
        }
    }
}

/// One unit of work: a model of an experiment. Its rows are saved when it finishes.
pub struct Job {
    /// Unique id within the plan, e.g. `table3/button`.
    pub id: String,
    /// The model it computes.
    pub model: model_spec::ModelSpec,
}

/// What a running job may use besides its plan.
pub struct JobContext<'a> {
    /// The figure folder of the run (`OUT/NAME/`).
    pub figures: &'a Path,
    /// Progress of the job.
    pub bar: &'a ProgressBar,
    /// The codecs `[[codecs]]` entries name.
    pub registry: &'a Registry,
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
    };
    run_file(&args.file, &options, registry).map(|_| ())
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

/// Runs a validated plan (see [`run_file`]).
pub fn run_plan(plan: &Plan, options: &RunOptions, registry: &Registry) -> Result<Vec<Row>> {
    let exp = plan.experiment.experiment();
    let jobs = exp.jobs(plan);
    let (store, resumed) = JobStore::open(
        &options.out,
        &plan.name,
        &plan.fingerprint(),
        &plan.canonical(),
        options.resume,
    )?;
    let figures = options.out.join(&plan.name);
    std::fs::create_dir_all(&figures)
        .with_context(|| format!("cannot create {}", figures.display()))?;
    eprintln!(
        "{}: {} job(s), {} x {} texels, {} views x {} lights{}",
        plan.file.display(),
        jobs.len(),
        plan.resolution,
        plan.resolution,
        plan.views.len(),
        plan.lights.len(),
        if resumed { " (resuming)" } else { "" }
    );
    let mut all = Vec::new();
    for job in &jobs {
        if let Some(rows) = store.finished(&job.id)? {
            eprintln!("  {} already finished, skipped", job.id);
            all.extend(rows);
            continue;
        }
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
        };
        let mut rows = exp
            .run(plan, job, &cx)
            .with_context(|| format!("job {} failed", job.id))?;
        bar.finish_and_clear();
        rows.push(Row {
            table: plan.kind().to_string(),
            model: job.model.to_string(),
            representation: String::new(),
            codec: String::new(),
            setting: Setting::of("stage", "job"),
            metric: "seconds".into(),
            value: clock.elapsed().as_secs_f64(),
        });
        store.save(&job.id, &rows)?;
        eprintln!(
            "  {} done in {:.1} s",
            job.id,
            clock.elapsed().as_secs_f64()
        );
        job_delay();
        all.extend(rows);
    }
    exp.figures(plan, &all, &figures)?;
    let csv_path = options.out.join(format!("{}.csv", plan.name));
    write_atomic(&csv_path, to_csv(&all)?.as_bytes())?;
    let md = exp.report(plan, &all);
    let md_path = options.out.join(format!("{}.md", plan.name));
    write_atomic(&md_path, md.as_bytes())?;
    store.close()?;
    if options.print_report {
        println!("{md}");
        println!("wrote {} and {}", csv_path.display(), md_path.display());
    }
    Ok(all)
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
    };
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../experiments")
        .join(file);
    run_file(&path, &options, &crate::codecs::registry()).expect("quick run");
    let stem = file.trim_end_matches(".toml");
    let text = std::fs::read_to_string(out.join(format!("{stem}.csv"))).expect("csv");
    (out, rows::from_csv(&text).expect("rows"))
}
