//! `gustlimit`: the command line. It only parses arguments; the work is in the library.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use gustlimit::api::{ApiError, Limits};
use gustlimit::cli::{self, Operation};
use gustlimit::service::{self, config::Config};

/// Accident vehicle speeds of high-sided lorries in a sudden crosswind gust (Xu & Guo 2003).
#[derive(Parser)]
#[command(version, about)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand)]
enum Command {
    /// Runs the HTTP service (the default with no subcommand).
    Serve {
        /// A TOML file layered over the embedded defaults (environment variables override both).
        #[arg(long)]
        config: Option<PathBuf>,
    },
    /// One run: time histories and summary (JSON request from FILE or standard input).
    Simulate { file: Option<PathBuf> },
    /// The accident vehicle speed of one gust speed.
    AccidentSpeed { file: Option<PathBuf> },
    /// Accident speeds over gust speeds × road classes × suspension scales.
    Sweep { file: Option<PathBuf> },
    /// Prints the OpenAPI document (the one committed as openapi/openapi.json).
    Openapi,
    /// Asks a running service's /healthz (for container health checks; exit 0 when healthy).
    Healthcheck {
        /// The URL; by default the configured port on 127.0.0.1.
        #[arg(long)]
        url: Option<String>,
        /// The configuration whose port to ask (environment variables apply as for `serve`).
        #[arg(long)]
        config: Option<PathBuf>,
    },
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

fn serve(config: Option<PathBuf>) -> ExitCode {
    let config = match Config::load(config.as_deref()) {
        Ok(c) => c,
        Err(e) => {
            eprintln!("invalid configuration: {e}");
            return ExitCode::from(2);
        }
    };
    service::init_logging(&config);
    let runtime = match tokio::runtime::Builder::new_multi_thread().enable_all().build() {
        Ok(r) => r,
        Err(e) => {
            eprintln!("cannot start the runtime: {e}");
            return ExitCode::FAILURE;
        }
    };
    match runtime.block_on(service::serve(config)) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("service failed: {e}");
            ExitCode::FAILURE
        }
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let (op, file) = match cli.command.unwrap_or(Command::Serve { config: None }) {
        Command::Serve { config } => return serve(config),
        Command::Openapi => {
            println!("{}", service::openapi().to_pretty_json().unwrap_or_default());
            return ExitCode::SUCCESS;
        }
        Command::Healthcheck { url, config } => {
            let url = match url {
                Some(u) => u,
                None => match Config::load(config.as_deref()) {
                    Ok(c) => format!("http://127.0.0.1:{}/healthz", c.server.port),
                    Err(e) => {
                        eprintln!("invalid configuration: {e}");
                        return ExitCode::from(2);
                    }
                },
            };
            return if cli::healthcheck(&url) {
                ExitCode::SUCCESS
            } else {
                ExitCode::FAILURE
            };
        }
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
