//! The `experiments` binary: inspection tools and the experiment runner of flatbtf.
//!
//! Exit codes: 0 on success, 2 on any error (bad input, bad files, failed stages); the error is
//! printed on one line with the thing, the value and what was expected.

mod inspect;
mod preview;
mod staging;

use clap::{Parser, Subcommand};
use std::path::PathBuf;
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
    /// Runs an experiment file (a bare name is looked up in experiments/).
    Run {
        /// The experiment file, e.g. `table3.toml`.
        file: PathBuf,
        /// Output folder.
        #[arg(long, default_value = "results")]
        out: PathBuf,
    },
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Inspect(args) => inspect::run(&args),
        Command::Run { file, out } => inspect::run_foundation(&file, &out),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(2)
        }
    }
}
