//! `feel`: the FEEL simulator's command line.

use std::process::ExitCode;

fn main() -> ExitCode {
    eprintln!("feel: no command is available yet");
    ExitCode::from(2)
}
