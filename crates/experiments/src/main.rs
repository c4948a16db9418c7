//! The `experiments` binary: inspection tools and the experiment runner of flatbtf.
//!
//! Exit codes: 0 on success, 2 on any error (bad input, bad files, failed stages); the error is
//! printed on one line with the thing, the value and what was expected.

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
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Inspect(args) => inspect::run(&args),
        Command::Export(args) => export::run(&args),
        Command::Run(args) => runner::run(&args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(2)
        }
    }
}
