//! flatbtf's experiment runner and inspection tools, as a library with a thin binary.
//!
//! `experiments run FILE.toml` validates an experiment file into a [`runner::schema::Plan`]
//! (one typed configuration per experiment kind), runs its jobs with resume, and writes tidy
//! CSV, Markdown and figures. A program of your own can run the same command line with
//! codecs from crates outside this workspace:
//!
//! ```no_run
//! fn main() -> std::process::ExitCode {
//!     let mut registry = experiments::codecs::registry(); // the workspace's codecs
//!     // registry.register::<my_codec::MyCodec>();        // and yours
//!     experiments::main_with(registry)
//! }
//! ```
//!
//! or call [`runner::run_file`] directly and get the rows back.
//!
//! Exit codes of [`main_with`]: 0 on success, 2 on any error (bad input, bad files, failed
//! stages); the error is printed on one line with the thing, the value and what was expected.

pub mod codecs;
mod convert;
mod density;
mod export;
mod inspect;
mod preview;
pub mod runner;
mod staging;
mod tile;
#[cfg(feature = "gpu")]
pub mod view;

use btf_codec::Registry;
use clap::{Parser, Subcommand};
use std::ffi::OsString;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "experiments",
    version,
    about = "flatbtf: Flat-BTF + VDIM compression research tools"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Builds a model (or reads an OBJ tile), parameterizes it and writes pictures of it.
    Inspect(inspect::InspectArgs),
    /// Writes the reference, Flat-BTF, mask, VDIM and reconstruction of one (view, light) pair.
    Export(export::ExportArgs),
    /// Converts a model (built-in, mesh:PATH) or a measured BTF to a UBO2014 .btf (DFMF, FMF)
    /// or a UTIA EXR folder.
    Convert(convert::ConvertArgs),
    /// Runs an experiment file (a bare name is looked up in experiments/).
    Run(runner::RunArgs),
    /// Rewrites the Markdown report and the figures of a finished run from its CSV (no recomputation).
    Report(runner::ReportArgs),
    /// Prints the jobs of an experiment file as JSON lines (id, model, codec, setting, cost).
    Plan(runner::PlanArgs),
    /// Writes the outputs of a sharded run once every shard is done (`run --shard I/N`).
    Merge(runner::MergeArgs),
    /// Lists the done, running and pending jobs of a (sharded) run's job store.
    Status(runner::StatusArgs),
    /// Opens the interactive viewer of the GPU decoder on a model (fitted) or a stored fit.
    #[cfg(feature = "gpu")]
    View(view::ViewArgs),
    /// Fits a model as the viewer does and stores it for `view --stream FILE`.
    #[cfg(feature = "gpu")]
    Fit(view::FitArgs),
}

/// The `experiments` command line with the codecs of `registry`, reading the process's
/// arguments; returns the exit code (0, or 2 after printing the error on one line).
pub fn main_with(registry: Registry) -> ExitCode {
    main_with_args(std::env::args_os(), registry)
}

/// [`main_with`] with explicit arguments (the first one is the program name).
pub fn main_with_args(args: impl IntoIterator<Item = OsString>, registry: Registry) -> ExitCode {
    let cli = match Cli::try_parse_from(args) {
        Ok(cli) => cli,
        Err(e) => {
            // --help and --version print and succeed; a bad command line exits 2 like clap.
            let _ = e.print();
            return if e.use_stderr() {
                ExitCode::from(2)
            } else {
                ExitCode::SUCCESS
            };
        }
    };
    let result = match cli.command {
        Command::Inspect(args) => inspect::run(&args),
        Command::Export(args) => export::run(&args),
        Command::Convert(args) => convert::run(&args),
        Command::Run(args) => runner::run(&args, &registry),
        Command::Report(args) => runner::report(&args, &registry),
        Command::Plan(args) => runner::plan(&args, &registry),
        Command::Merge(args) => runner::merge(&args, &registry),
        Command::Status(args) => runner::status(&args, &registry),
        #[cfg(feature = "gpu")]
        Command::View(args) => view::run_view(&args),
        #[cfg(feature = "gpu")]
        Command::Fit(args) => view::run_fit(&args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {}", one_line(&e));
            ExitCode::from(2)
        }
    }
}

/// Checks a command-line value: `invalid --FLAG VALUE (expected LO..=HI)` outside `range`.
pub fn check_flag(
    flag: &str,
    value: usize,
    range: std::ops::RangeInclusive<usize>,
) -> anyhow::Result<()> {
    if range.contains(&value) {
        return Ok(());
    }
    anyhow::bail!(
        "invalid --{flag} {value} (expected {}..={})",
        range.start(),
        range.end()
    )
}

/// The error and its causes on one line, leaving out a cause whose text the line already
/// holds (library errors often print their source in their own message).
pub fn one_line(e: &anyhow::Error) -> String {
    let mut line = String::new();
    for cause in e.chain() {
        let text = cause.to_string();
        if line.contains(&text) {
            continue;
        }
        if !line.is_empty() {
            line.push_str(": ");
        }
        line.push_str(&text);
    }
    line.replace('\n', " ")
}

#[cfg(test)]
mod tests {
    use super::one_line;
    use anyhow::Context;

    #[test]
    fn causes_already_in_the_message_are_not_repeated() {
        let io = std::io::Error::new(std::io::ErrorKind::NotFound, "no such file");
        let e = Err::<(), _>(anyhow::Error::new(io))
            .context("x.obj: no such file")
            .unwrap_err();
        assert_eq!(one_line(&e), "x.obj: no such file");
        let e = Err::<(), _>(anyhow::anyhow!("disk full"))
            .context("cannot write y.png")
            .unwrap_err();
        assert_eq!(one_line(&e), "cannot write y.png: disk full");
    }
}
