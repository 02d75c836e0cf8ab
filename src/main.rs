//! `gustlimit`: the command line. It only parses arguments; the work is in the library.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use gustlimit::api::ApiError;
use gustlimit::api::fleet::Fleet;
use gustlimit::cli;
use gustlimit::service::{self, config::Config};

/// Accident vehicle speeds of high-sided lorries in a sudden crosswind gust (Xu & Guo 2003).
#[derive(Parser)]
#[command(version, about)]
struct Cli {
    /// A TOML file layered over the embedded defaults (environment variables override both);
    /// its limits and fleet apply to every subcommand.
    #[arg(long, global = true)]
    config: Option<PathBuf>,
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand)]
enum Command {
    /// Runs the HTTP service (the default with no subcommand).
    Serve,
    /// The operations, one subcommand each (from `api::operation`'s list).
    #[command(flatten)]
    Operation(cli::OperationArgs),
    /// Checks a folder of vehicle class files (as `fleet.dir` would load them) and lists them.
    CheckFleet { dir: PathBuf },
    /// Replays a wind record (CSV, or JSON `{"readings": [...]}`) for a site: every change of
    /// posting and the hours at each posting.
    Replay {
        /// The site's name (`GET /sites`).
        #[arg(long)]
        site: String,
        /// A folder of site files; the embedded `config/sites/` by default.
        #[arg(long)]
        sites: Option<PathBuf>,
        /// The record; standard input by default.
        file: Option<PathBuf>,
        /// A JSON file of the traffic (one entry per class, as a request's `traffic`): the
        /// answer then says what the site's postings and its published policy cost a year.
        #[arg(long)]
        traffic: Option<PathBuf>,
        /// json (default), svg (the gust trace and the postings) or csv (the changes).
        #[arg(long, value_enum, default_value_t)]
        format: cli::Format,
    },
    /// Audits a site's published wind policy: per band and class the model's verdict at the
    /// posted speed over every gust of the band and every wind direction.
    Audit {
        /// The site's name (`GET /sites`): one whose file states a `policy`.
        #[arg(long)]
        site: String,
        /// A folder of site files; the embedded `config/sites/` by default.
        #[arg(long)]
        sites: Option<PathBuf>,
        /// json (default), svg (the matrix of bands × classes) or csv (a row per cell).
        #[arg(long, value_enum, default_value_t)]
        format: cli::Format,
    },
    /// Computes every site's table, exposure and policy audit into the store (`store.path`, or
    /// `store.postgres_url`) ahead of a rollout: a replica of this build then loads them and is
    /// ready in seconds. What the store already holds is loaded, not computed again.
    Tables,
    /// Makes an API key for a client: prints the key (give it to the client, once) and the
    /// entry of `auth.keys` that holds only its SHA-256.
    Key {
        /// Who holds it (for the log).
        #[arg(long)]
        name: String,
        /// `ingest` (posts readings) or `read`.
        #[arg(long, value_enum)]
        role: KeyRole,
    },
    /// Prints the OpenAPI document (the one committed as openapi/openapi.json).
    Openapi,
    /// Asks a running service's /healthz (for container health checks; exit 0 when healthy).
    Healthcheck {
        /// The URL; by default the configured port on 127.0.0.1.
        #[arg(long)]
        url: Option<String>,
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

/// A key's role, as `gustlimit key --role` takes it.
#[derive(Clone, Copy, clap::ValueEnum)]
enum KeyRole {
    Ingest,
    Read,
}

/// `gustlimit key`: a new key on standard output's first line, its `auth.keys` entry after.
fn key(name: &str, role: KeyRole) -> ExitCode {
    let Ok(key) = service::auth::new_key() else {
        eprintln!("error: no randomness from the operating system");
        return ExitCode::FAILURE;
    };
    let role = match role {
        KeyRole::Ingest => "ingest",
        KeyRole::Read => "read",
    };
    let entry = format!(
        "{{ name = {}, role = \"{role}\", sha256 = \"{}\" }}",
        serde_json::to_string(name).unwrap_or_default(),
        service::auth::digest_hex(&key)
    );
    print_out(&format!(
        "{key}\n# auth.keys entry (the key itself is not kept):\n{entry}"
    ));
    ExitCode::SUCCESS
}

/// `gustlimit tables`: prepares every configured site in the store, one line per site (its name,
/// the kinds loaded, the kinds computed, the seconds); exit 2 without a store, 3 when a site's
/// computation fails or what it computed could not be kept.
fn tables(config: Option<&std::path::Path>) -> ExitCode {
    let config = match load(config) {
        Ok(c) => c,
        Err(code) => return code,
    };
    service::init_logging(&config);
    let store = match service::open_store_blocking(&config.store) {
        Ok(Some(s)) => s,
        Ok(None) => {
            eprintln!("no store: set store.path or store.postgres_url");
            return ExitCode::from(2);
        }
        Err(e) => {
            eprintln!("cannot open the store: {e}");
            return ExitCode::FAILURE;
        }
    };
    if gustlimit::api::sites::build_digest().is_none() {
        eprintln!("the executable cannot be read, so nothing it computes can be kept for it");
        return ExitCode::FAILURE;
    }
    let ctx = config.context();
    let mut failed = false;
    for site in config.site_list.iter() {
        let started = std::time::Instant::now();
        match site.prepare(&ctx, Some(store.as_ref())) {
            Ok(p) => {
                print_out(&format!(
                    "{}\tloaded {}\tcomputed {}\t{:.1} s",
                    site.file.name,
                    p.loaded,
                    p.computed,
                    started.elapsed().as_secs_f64()
                ));
                // Computed but not kept is what this command exists to prevent.
                if let Some(e) = p.not_kept {
                    eprintln!("{}: not kept in the store: {e}", site.file.name);
                    failed = true;
                }
            }
            Err(e) => {
                eprintln!("{}: {}", site.file.name, cli::error_json(&e));
                failed = true;
            }
        }
    }
    if failed { ExitCode::from(3) } else { ExitCode::SUCCESS }
}

/// Writes an answer ending in one line break (a CSV table already ends in its last record's;
/// another would be an empty record); a reader that closed the pipe (`| head`) ends the output
/// quietly rather than in a panic.
fn print_out(text: &str) {
    use std::io::Write;
    let end = if text.ends_with('\n') { "" } else { "\n" };
    let _ = write!(std::io::stdout().lock(), "{text}{end}");
}

fn load(config: Option<&std::path::Path>) -> Result<Config, ExitCode> {
    Config::load(config).map_err(|e| {
        eprintln!("invalid configuration: {e}");
        ExitCode::from(2)
    })
}

fn serve(config: Option<PathBuf>) -> ExitCode {
    let config = match load(config.as_deref()) {
        Ok(c) => c,
        Err(code) => return code,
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

/// The configuration's context and the site `name` (of the folder `dir`, or of the embedded
/// sites), or the exit code of why not (a message on standard error).
fn load_site(
    config: Option<&std::path::Path>,
    dir: Option<&std::path::Path>,
    name: &str,
) -> Result<(std::sync::Arc<gustlimit::api::sites::Site>, gustlimit::api::Context), ExitCode> {
    let ctx = load(config)?.context();
    let sites = match dir {
        Some(d) => gustlimit::api::sites::Sites::load_dir(d, &ctx, Default::default()),
        None => gustlimit::api::sites::Sites::embedded(&ctx),
    };
    let sites = sites.map_err(|e| {
        eprintln!("invalid site: {e}");
        ExitCode::from(2)
    })?;
    match sites.get(name) {
        Some(site) => Ok((site.clone(), ctx)),
        None => {
            eprintln!("no site `{name}`");
            Err(ExitCode::from(2))
        }
    }
}

/// `gustlimit replay`: reads the record (and the traffic, if given), loads the sites and prints
/// the replay's answer.
fn replay(
    config: Option<&std::path::Path>,
    name: &str,
    dir: Option<&std::path::Path>,
    (file, traffic): (Option<&std::path::Path>, Option<&std::path::Path>),
    format: cli::Format,
) -> ExitCode {
    let (site, ctx) = match load_site(config, dir, name) {
        Ok(s) => s,
        Err(code) => return code,
    };
    let body = match cli::read_input(file) {
        Ok(b) => b,
        Err(e) => {
            eprintln!("cannot read the record: {e}");
            return ExitCode::from(2);
        }
    };
    let traffic = match traffic.map(std::fs::read).transpose() {
        Ok(t) => t,
        Err(e) => {
            eprintln!("cannot read the traffic: {e}");
            return ExitCode::from(2);
        }
    };
    // The table first (the service computes it in the background at start-up).
    if let Err(e) = site.compute(&ctx) {
        return answered(Err(e));
    }
    answered(cli::replay(&site, &body, traffic.as_deref(), &ctx, format))
}

/// `gustlimit audit`: loads the sites, audits the site's policy and prints the answer.
fn audit(config: Option<&std::path::Path>, name: &str, dir: Option<&std::path::Path>, format: cli::Format) -> ExitCode {
    let (site, ctx) = match load_site(config, dir, name) {
        Ok(s) => s,
        Err(code) => return code,
    };
    if site.file.policy.is_none() {
        eprintln!("site `{name}` states no wind policy to audit");
        return ExitCode::from(2);
    }
    if let Err(e) = site.compute_audit(&ctx) {
        return answered(Err(e));
    }
    answered(cli::audit(&site, format))
}

/// Prints an answer, or its error as JSON on standard error with the exit status: 2, the
/// request is at fault; 3, the model could not answer it.
fn answered(answer: Result<String, ApiError>) -> ExitCode {
    match answer {
        Ok(text) => {
            print_out(&text);
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("{}", cli::error_json(&e));
            ExitCode::from(if matches!(e, ApiError::Model(_)) { 3 } else { 2 })
        }
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let config = cli.config;
    let op = match cli.command.unwrap_or(Command::Serve) {
        Command::Serve => return serve(config),
        Command::CheckFleet { dir } => {
            return match Fleet::load_dir(&dir) {
                Ok(fleet) => {
                    for c in fleet.classes() {
                        print_out(&format!("{}\t{}\t{}", c.name, c.description, c.source));
                    }
                    ExitCode::SUCCESS
                }
                Err(e) => {
                    eprintln!("invalid fleet: {e}");
                    ExitCode::from(2)
                }
            };
        }
        Command::Replay {
            site,
            sites,
            file,
            traffic,
            format,
        } => {
            let files = (file.as_deref(), traffic.as_deref());
            return replay(config.as_deref(), &site, sites.as_deref(), files, format);
        }
        Command::Audit { site, sites, format } => {
            return audit(config.as_deref(), &site, sites.as_deref(), format);
        }
        Command::Key { name, role } => return key(&name, role),
        Command::Tables => return tables(config.as_deref()),
        Command::Openapi => {
            print_out(&serde_json::to_string_pretty(&service::openapi()).unwrap_or_default());
            return ExitCode::SUCCESS;
        }
        Command::Healthcheck { url } => {
            let url = match url {
                Some(u) => u,
                None => match load(config.as_deref()) {
                    Ok(c) => format!("http://127.0.0.1:{}/healthz", c.server.port),
                    Err(code) => return code,
                },
            };
            return if cli::healthcheck(&url) {
                ExitCode::SUCCESS
            } else {
                ExitCode::FAILURE
            };
        }
        Command::Operation(op) => op,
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
    let body = match cli::read_input(op.file.as_deref()) {
        Ok(b) => b,
        Err(e) => {
            eprintln!("cannot read the request: {e}");
            return ExitCode::from(2);
        }
    };
    let ctx = match load(config.as_deref()) {
        Ok(c) => c.context(),
        Err(code) => return code,
    };
    answered(op.execute(&body, &ctx))
}
