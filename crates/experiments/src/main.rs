//! The `experiments` binary: inspection tools and the experiment runner of flatbtf.
//!
//! Exit codes: 0 on success, 2 on any error (bad input, bad files, failed stages); the error is
//! printed on one line with the thing, the value and what was expected.

mod codecs;
mod export;
mod inspect;
mod preview;
mod runner;
mod staging;
mod tile;

use clap::{Parser, Subcommand};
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
    /// Runs an experiment file (a bare name is looked up in experiments/).
    Run(runner::RunArgs),
    /// Rewrites the Markdown report and the figures of a finished run from its CSV (no recomputation).
    Report(runner::ReportArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Inspect(args) => inspect::run(&args),
        Command::Export(args) => export::run(&args),
        Command::Run(args) => runner::run(&args),
        Command::Report(args) => runner::report(&args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {}", one_line(&e));
            ExitCode::from(2)
        }
    }
}

/// The error and its causes on one line, leaving out a cause whose text the line already
/// holds (library errors often print their source in their own message).
fn one_line(e: &anyhow::Error) -> String {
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
