//! `feel`: the FEEL simulator's command line. Thin: parsing, terminal output, exit codes;
//! the work is done in feel-sim.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};

/// FEEL simulator: energy-aware indoor-vehicle localization (IMU + UWB + radar, EKF, ASA).
#[derive(Parser, Debug)]
#[command(name = "feel", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Validate a world or scenario file and print what it holds.
    Check {
        /// A world (`worlds/*.ron`) or scenario (`scenarios/*.ron`) file.
        file: PathBuf,
    },
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(err) => {
            let _ = err.print();
            return if err.use_stderr() {
                ExitCode::from(2)
            } else {
                ExitCode::SUCCESS
            };
        }
    };
    match cli.command {
        Some(Command::Check { file }) => not_yet("check", &file),
        None => not_yet("run", &PathBuf::from("scenarios/e1-straight-high.ron")),
    }
}

/// A command whose implementation has not landed: say so, never pretend success.
fn not_yet(command: &str, file: &std::path::Path) -> ExitCode {
    eprintln!(
        "feel {command} {}: not available yet in this build",
        file.display()
    );
    ExitCode::from(2)
}
