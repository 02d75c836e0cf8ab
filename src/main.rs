//! `gustlimit`: the command line. It only parses arguments; the work is in the library.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use gustlimit::api::{ApiError, Limits};
use gustlimit::cli::{self, Operation};

/// Accident vehicle speeds of high-sided lorries in a sudden crosswind gust (Xu & Guo 2003).
#[derive(Parser)]
#[command(version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// One run: time histories and summary (JSON request from FILE or standard input).
    Simulate { file: Option<PathBuf> },
    /// The accident vehicle speed of one gust speed.
    AccidentSpeed { file: Option<PathBuf> },
    /// Accident speeds over gust speeds × road classes × suspension scales.
    Sweep { file: Option<PathBuf> },
    /// Regenerates docs/reproduction.md and its figures (the paper's Tables 2, 3 and Figs. 5–8).
    Reproduce {
        /// Output folder.
        #[arg(long, default_value = "docs")]
        out: PathBuf,
        /// Road seeds per roughness cell of Table 2.
        #[arg(long, default_value_t = 20)]
        seeds: u64,
    },
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let (op, file) = match cli.command {
        Command::Simulate { file } => (Operation::Simulate, file),
        Command::AccidentSpeed { file } => (Operation::AccidentSpeed, file),
        Command::Sweep { file } => (Operation::Sweep, file),
        Command::Reproduce { out, seeds } => {
            return match gustlimit::reproduce::write(&out, seeds) {
                Ok(path) => {
                    eprintln!("wrote {}", path.display());
                    ExitCode::SUCCESS
                }
                Err(e) => {
                    eprintln!("reproduce failed: {e}");
                    ExitCode::FAILURE
                }
            };
        }
    };
    let body = match cli::read_input(file.as_deref()) {
        Ok(b) => b,
        Err(e) => {
            eprintln!("cannot read the request: {e}");
            return ExitCode::from(2);
        }
    };
    match cli::execute(op, &body, &Limits::default()) {
        Ok(json) => {
            println!("{json}");
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("{}", cli::error_json(&e));
            // 2: the request is at fault; 3: the model could not answer it.
            ExitCode::from(if matches!(e, ApiError::Model(_)) { 3 } else { 2 })
        }
    }
}
