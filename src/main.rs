//! The `rbcflow` command line.

mod cli;
mod pipeline_cli;

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    let args = cli::Cli::parse();
    match cli::run(args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) if e.is::<pipeline_cli::ChecksFailed>() => {
            eprintln!("{e}");
            ExitCode::from(1)
        }
        Err(e) => {
            eprintln!("error: {e}");
            // Stopped by a signal after writing the checkpoints: 128 + the signal, as a
            // shell reports it (130 for SIGINT, 143 for SIGTERM).
            match rbcflow::interrupt::requested() {
                Some(s) => ExitCode::from((128 + s) as u8),
                None => ExitCode::from(2),
            }
        }
    }
}
