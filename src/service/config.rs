//! Service configuration: `config/default.toml` (embedded), then an optional file, then
//! `GUSTLIMIT_<SECTION>__<KEY>` environment variables.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use figment::Figment;
use figment::providers::{Env, Format, Toml};
use serde::{Deserialize, Serialize};

use crate::api::Limits;
use crate::api::fleet::{Fleet, FleetError};
use crate::api::sites::{Sites, StateKey};

/// The default configuration file, embedded so the binary runs without it.
pub const DEFAULT_TOML: &str = include_str!("../../config/default.toml");

/// All settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Config {
    pub server: ServerConfig,
    pub solver: SolverConfig,
    pub cache: CacheConfig,
    pub limits: Limits,
    pub fleet: FleetConfig,
    pub sites: SitesConfig,
    pub store: StoreConfig,
    pub auth: AuthConfig,
    pub log: LogConfig,
    /// The vehicle classes, loaded from `fleet.dir` (or the embedded `config/vehicles/`).
    #[serde(skip)]
    pub vehicles: Arc<Fleet>,
    /// The sites, loaded from `sites.dir` (or the embedded `config/sites/`).
    #[serde(skip)]
    pub site_list: Arc<Sites>,
}

/// Where the sites come from, and the key of their live states.
#[derive(Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SitesConfig {
    /// A folder of `*.toml` site files; empty for the copy of `config/sites/` embedded in the
    /// binary.
    pub dir: String,
    /// The secret that authenticates the live state tokens (at least 32 bytes), shared by every
    /// replica; empty: a random key made at start-up, and then no other instance accepts this
    /// one's states. Best set from the environment (`GUSTLIMIT_SITES__STATE_KEY`).
    pub state_key: String,
    /// A file that keeps the state key across restarts, where `state_key` is empty: read at
    /// start-up, or made (a random key, readable by the service's user only) when it does not
    /// exist yet, so that a restart does not void every state. Empty: no file.
    #[serde(default)]
    pub state_key_file: String,
}

/// The system of record (`src/store`): each site's readings, postings in force and log.
#[derive(Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StoreConfig {
    /// A PostgreSQL database shared by replicas (`postgres://user@host:port/db`); it takes the
    /// place of `path` when set. Best from the environment (`GUSTLIMIT_STORE__POSTGRES_URL`):
    /// it may hold a password.
    #[serde(default)]
    pub postgres_url: String,
    /// The SQLite database file, its folder made if missing (relative paths from the working
    /// directory). Empty: this instance keeps no system of record, and its routes answer 503
    /// (replicas that cannot share one database must not each keep their own: each would see
    /// only the readings the balancer sent it).
    pub path: String,
    /// How late a reading may arrive, behind the latest kept, and still be put in its place (s),
    /// [0, 3600]; an older one is refused naming itself.
    pub late_window_s: f64,
}

/// Shows the SQLite path and whether a PostgreSQL URL is set, never the URL.
impl std::fmt::Debug for StoreConfig {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("StoreConfig")
            .field(
                "postgres_url",
                &if self.postgres_url.is_empty() {
                    "(none)"
                } else {
                    "(set)"
                },
            )
            .field("path", &self.path)
            .field("late_window_s", &self.late_window_s)
            .finish()
    }
}

/// Who may do what: API keys, each with a role.
#[derive(Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AuthConfig {
    /// The clients' keys (`gustlimit key` makes one). None: no client may post readings.
    #[serde(default)]
    pub keys: Vec<ApiKey>,
    /// Whether reading the postings in force, the log and the live stream needs a key.
    pub reads: ReadAccess,
}

/// One client's key, kept as its digest: the key itself is never configured, logged or stored.
#[derive(Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ApiKey {
    /// Who holds it (for the log), 1 to 64 characters.
    pub name: String,
    pub role: Role,
    /// The SHA-256 of the key, 64 hex digits. A key is at least 32 random characters, so a
    /// plain digest cannot be searched back to it.
    pub sha256: String,
}

/// What a key may do.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Role {
    /// Read the postings in force, the log and the live stream.
    Read,
    /// Post readings (and read).
    Ingest,
}

/// Whether the reads of the system of record need a key.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ReadAccess {
    /// Anyone may read.
    Open,
    /// A key of either role.
    Keyed,
}

/// Shows the keys' names and roles, never their digests.
impl std::fmt::Debug for AuthConfig {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let keys: Vec<(&str, Role)> = self.keys.iter().map(|k| (k.name.as_str(), k.role)).collect();
        f.debug_struct("AuthConfig")
            .field("keys", &keys)
            .field("reads", &self.reads)
            .finish()
    }
}

/// Shows whether a state key is set, never the key.
impl std::fmt::Debug for SitesConfig {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SitesConfig")
            .field("dir", &self.dir)
            .field("state_key", &if self.state_key.is_empty() { "(none)" } else { "(set)" })
            .field("state_key_file", &self.state_key_file)
            .finish()
    }
}

/// Where the vehicle classes come from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FleetConfig {
    /// A folder of `*.toml` vehicle class files; empty for the copy of `config/vehicles/`
    /// embedded in the binary.
    pub dir: String,
}

/// Listener, time limits and shutdown.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ServerConfig {
    pub bind: String,
    pub port: u16,
    pub request_timeout_s: f64,
    pub body_limit_bytes: usize,
    pub readiness_grace_s: f64,
    pub shutdown_drain_s: f64,
    /// Web origins whose pages may call the API from a browser (CORS); none by default.
    pub cors_allowed_origins: Vec<String>,
    /// Most client connections open at once (kept below the file-descriptor limit).
    pub max_connections: usize,
    /// Most connections open at once from one client address (an IPv6 client by its /64);
    /// 0: no bound of its own (behind a proxy that bounds its clients itself).
    pub max_connections_per_client: usize,
    /// From a connection being ready for a request until its head is in (s).
    pub header_read_timeout_s: f64,
    /// No byte in for this long, no request in flight, no answer waiting on the client: the
    /// connection closes (s).
    pub keep_alive_idle_s: f64,
    /// From the head until the whole body is in (s).
    pub body_read_timeout_s: f64,
    /// A write that waits this long with nothing of the answer read by the client closes the
    /// connection (s).
    pub write_timeout_s: f64,
    /// Most bytes of answers held for clients still reading them.
    pub max_answer_bytes_in_flight: u64,
    /// A client that keeps an answer waiting for `write_timeout_s` must take it at this rate
    /// on average from then on, or the connection closes (bytes/s; 0: no bound).
    pub min_send_rate_bytes_per_s: f64,
}

/// The solver pool ([`super::pool`]: a small lane and a large lane).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SolverConfig {
    /// Small solver runs at once; 0 means one per core.
    pub workers: usize,
    /// Small requests that may wait for a worker.
    pub queue_capacity: usize,
    /// Requests of at most this many worst-case steps take the small lane.
    pub small_request_steps: f64,
    /// Worst-case steps of large requests running at once; 0 means `limits.max_steps_per_request`.
    pub large_steps_in_flight: f64,
    /// Large requests that may wait.
    pub large_queue_capacity: usize,
    /// Most large requests running at once.
    pub large_workers: usize,
    /// Threads of one large request; 0 means one per core.
    pub threads_per_large_request: usize,
}

/// The result cache.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CacheConfig {
    /// Most answers held.
    pub max_entries: u64,
    /// Most bytes of answers (and keys) held.
    pub max_bytes: u64,
    pub ttl_s: f64,
}

/// Logging.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LogConfig {
    /// `text` or `json`.
    pub format: LogFormat,
    pub level: String,
}

/// How log lines are written.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum LogFormat {
    /// One human-readable line an event (coloured on a terminal only).
    Text,
    /// One JSON object a line, for a log collector.
    Json,
}

/// Why a configuration was refused, naming the key (or the file) at fault.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// `--config FILE` names no file.
    #[error("configuration file {} does not exist", .0.display())]
    MissingFile(std::path::PathBuf),
    /// A value does not parse, or a key is unknown (figment's message names it).
    #[error(transparent)]
    Parse(#[from] Box<figment::Error>),
    /// A value parses but is out of what makes sense.
    #[error("{key} = {value}: {allowed}")]
    Invalid {
        key: &'static str,
        value: String,
        allowed: &'static str,
    },
    /// A fleet file (`fleet.dir`) is refused.
    #[error("fleet: {0}")]
    Fleet(#[from] FleetError),
    /// A site file (`sites.dir`) is refused.
    #[error("sites: {0}")]
    Sites(#[from] crate::api::sites::SiteError),
    /// `sites.state_key` is too short.
    #[error(transparent)]
    StateKey(#[from] crate::api::sites::ShortKey),
    /// `sites.state_key_file` could not be read or made.
    #[error("sites.state_key_file {path}: {message}")]
    StateKeyFile { path: PathBuf, message: String },
}

fn invalid(key: &'static str, value: impl std::fmt::Display, allowed: &'static str) -> ConfigError {
    ConfigError::Invalid {
        key,
        value: value.to_string(),
        allowed,
    }
}

/// The state key kept in `path`: its text (trimmed) if the file exists, else a new random key
/// written there first (64 hex digits; created, never overwritten, readable by its owner only).
pub fn state_key_from_file(path: &Path) -> Result<StateKey, ConfigError> {
    let failed = |e: std::io::Error| ConfigError::StateKeyFile {
        path: path.to_path_buf(),
        message: e.to_string(),
    };
    if !path.exists() {
        let mut bytes = [0u8; 32];
        getrandom::fill(&mut bytes).map_err(|e| failed(std::io::Error::other(e.to_string())))?;
        let hex: String = bytes.iter().map(|b| format!("{b:02x}")).collect();
        let mut options = std::fs::OpenOptions::new();
        options.write(true).create_new(true);
        #[cfg(unix)]
        std::os::unix::fs::OpenOptionsExt::mode(&mut options, 0o600);
        match options.open(path) {
            Ok(mut f) => std::io::Write::write_all(&mut f, format!("{hex}\n").as_bytes()).map_err(failed)?,
            // Another instance made it first: read that one.
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {}
            Err(e) => return Err(failed(e)),
        }
    }
    let text = std::fs::read_to_string(path).map_err(failed)?;
    Ok(StateKey::from_secret(text.trim())?)
}

impl Default for Config {
    fn default() -> Self {
        Self::from_figment(Figment::from(Toml::string(DEFAULT_TOML)))
            .expect("the embedded default configuration is valid")
    }
}

impl Config {
    /// What the operations need of the configuration: its limits and its fleet.
    pub fn context(&self) -> crate::api::Context {
        crate::api::Context {
            limits: self.limits,
            fleet: self.vehicles.clone(),
        }
    }

    /// Defaults, then `file` if given, then the environment.
    pub fn load(file: Option<&Path>) -> Result<Self, ConfigError> {
        let mut figment = Figment::from(Toml::string(DEFAULT_TOML));
        if let Some(path) = file {
            if !path.exists() {
                return Err(ConfigError::MissingFile(path.to_path_buf()));
            }
            figment = figment.merge(Toml::file(path));
        }
        Self::from_figment(figment.merge(Env::prefixed("GUSTLIMIT_").split("__")))
    }

    fn from_figment(figment: Figment) -> Result<Self, ConfigError> {
        let mut config: Config = figment.extract().map_err(Box::new)?;
        config.validate()?;
        if !config.fleet.dir.is_empty() {
            let fleet = Fleet::load_dir(Path::new(&config.fleet.dir))?;
            config.vehicles = Arc::new(fleet);
        }
        let ctx = config.context();
        let key = match (config.sites.state_key.as_str(), config.sites.state_key_file.as_str()) {
            ("", "") => StateKey::default(),
            ("", file) => state_key_from_file(Path::new(file))?,
            (secret, _) => StateKey::from_secret(secret)?,
        };
        let sites = if config.sites.dir.is_empty() {
            Sites::embedded_keyed(&ctx, key)
        } else {
            Sites::load_dir(Path::new(&config.sites.dir), &ctx, key)
        };
        config.site_list = Arc::new(sites?);
        Ok(config)
    }

    /// Checks values that parse but make no sense.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let s = &self.server;
        // Times and step counts, each finite and not negative; a timeout of 0 would refuse
        // every request (`true`: must be above 0).
        for (name, v, above_zero) in [
            ("server.request_timeout_s", s.request_timeout_s, true),
            ("server.readiness_grace_s", s.readiness_grace_s, false),
            ("server.shutdown_drain_s", s.shutdown_drain_s, false),
            ("server.header_read_timeout_s", s.header_read_timeout_s, true),
            ("server.keep_alive_idle_s", s.keep_alive_idle_s, true),
            ("server.body_read_timeout_s", s.body_read_timeout_s, true),
            ("server.write_timeout_s", s.write_timeout_s, true),
            ("server.min_send_rate_bytes_per_s", s.min_send_rate_bytes_per_s, false),
            ("cache.ttl_s", self.cache.ttl_s, false),
            ("solver.small_request_steps", self.solver.small_request_steps, false),
            ("solver.large_steps_in_flight", self.solver.large_steps_in_flight, false),
            ("limits.max_reading_ahead_s", self.limits.max_reading_ahead_s, false),
            ("limits.max_state_age_s", self.limits.max_state_age_s, false),
        ] {
            let (ok, allowed) = if above_zero {
                (v > 0.0, "a finite number above 0")
            } else {
                (v >= 0.0, "a finite number, 0 or more")
            };
            if !(v.is_finite() && ok) {
                return Err(invalid(name, v, allowed));
            }
        }
        if s.max_connections == 0 {
            return Err(invalid("server.max_connections", s.max_connections, "above 0"));
        }
        if s.max_answer_bytes_in_flight < 1024 {
            return Err(invalid(
                "server.max_answer_bytes_in_flight",
                s.max_answer_bytes_in_flight,
                "at least 1024",
            ));
        }
        if s.body_limit_bytes < 64 {
            return Err(invalid("server.body_limit_bytes", s.body_limit_bytes, "at least 64"));
        }
        for origin in &s.cors_allowed_origins {
            let scheme_ok = origin.starts_with("https://") || origin.starts_with("http://");
            let bare = !origin.ends_with('/')
                && origin
                    .split("://")
                    .nth(1)
                    .is_some_and(|h| !h.is_empty() && !h.contains('/'));
            if !(scheme_ok && bare && axum::http::HeaderValue::from_str(origin).is_ok()) {
                return Err(invalid(
                    "server.cors_allowed_origins",
                    format!("{origin:?}"),
                    "origins: scheme://host[:port], no path, no wildcard",
                ));
            }
        }
        let late = self.store.late_window_s;
        if !(late.is_finite() && (0.0..=3600.0).contains(&late)) {
            return Err(invalid("store.late_window_s", late, "0 to 3600"));
        }
        for (i, k) in self.auth.keys.iter().enumerate() {
            if k.name.is_empty() || k.name.chars().count() > 64 {
                return Err(invalid("auth.keys.name", format!("{:?}", k.name), "1 to 64 characters"));
            }
            if k.sha256.len() != 64 || !k.sha256.bytes().all(|b| b.is_ascii_hexdigit()) {
                return Err(invalid(
                    "auth.keys.sha256",
                    format!("key {i} ({})", k.name),
                    "64 hex digits: the SHA-256 of the key (`gustlimit key` prints it)",
                ));
            }
        }
        if self.cache.max_entries == 0 {
            return Err(invalid("cache.max_entries", 0, "above 0"));
        }
        if self.cache.max_bytes == 0 {
            return Err(invalid("cache.max_bytes", 0, "above 0"));
        }
        Ok(())
    }

    /// Solver workers in force (the configured count, or one per core).
    pub fn workers(&self) -> usize {
        match self.solver.workers {
            0 => cores(),
            n => n,
        }
    }

    /// The connection limits in force.
    pub fn connection_limits(&self) -> super::connections::ConnectionLimits {
        let s = &self.server;
        super::connections::ConnectionLimits {
            max_connections: s.max_connections,
            max_connections_per_client: s.max_connections_per_client,
            header_read_timeout: std::time::Duration::from_secs_f64(s.header_read_timeout_s),
            keep_alive_idle: std::time::Duration::from_secs_f64(s.keep_alive_idle_s),
            write_timeout: std::time::Duration::from_secs_f64(s.write_timeout_s),
            min_send_rate_bytes_per_s: s.min_send_rate_bytes_per_s,
        }
    }

    /// The solver pool's sizes in force.
    pub fn pool_settings(&self) -> super::pool::PoolSettings {
        let s = &self.solver;
        super::pool::PoolSettings {
            small_workers: self.workers(),
            small_queue: s.queue_capacity,
            small_request_steps: s.small_request_steps,
            large_steps_in_flight: if s.large_steps_in_flight > 0.0 {
                s.large_steps_in_flight
            } else {
                self.limits.max_steps_per_request
            },
            large_queue: s.large_queue_capacity,
            large_workers: s.large_workers,
            threads_per_large_job: match s.threads_per_large_request {
                0 => cores(),
                n => n,
            },
        }
    }
}

fn cores() -> usize {
    std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_embedded_defaults_parse_and_match_the_api_limits() {
        let c = Config::default();
        assert_eq!(c.server.port, 8080);
        assert_eq!(c.limits, Limits::default());
        assert!(c.workers() >= 1);
    }

    #[test]
    fn a_timeout_must_be_above_zero_and_a_grace_may_be_zero() {
        let refused = |edit: fn(&mut Config)| {
            let mut c = Config::default();
            edit(&mut c);
            c.validate().err().map(|e| e.to_string())
        };
        let e = refused(|c| c.server.write_timeout_s = 0.0).expect("a zero write timeout is refused");
        assert!(e.contains("server.write_timeout_s") && e.contains("above 0"), "{e}");
        let e = refused(|c| c.server.keep_alive_idle_s = f64::NAN).expect("NaN is refused");
        assert!(e.contains("server.keep_alive_idle_s"), "{e}");
        let e = refused(|c| c.server.readiness_grace_s = -1.0).expect("a negative grace is refused");
        assert!(e.contains("server.readiness_grace_s") && e.contains("0 or more"), "{e}");
        assert_eq!(refused(|c| c.server.readiness_grace_s = 0.0), None);
        assert_eq!(refused(|c| c.cache.ttl_s = 0.0), None);
    }

    #[test]
    #[allow(clippy::result_large_err)] // figment's Jail closure returns its own error type
    fn a_file_and_the_environment_override_the_defaults() {
        let dir = std::env::temp_dir().join(format!("gustlimit-config-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let file = dir.join("c.toml");
        std::fs::write(&file, "[server]\nport = 9100\n[cache]\nmax_entries = 7\n").unwrap();
        figment::Jail::expect_with(|jail| {
            jail.set_env("GUSTLIMIT_CACHE__MAX_ENTRIES", "9");
            let c = Config::load(Some(&file)).unwrap();
            assert_eq!(c.server.port, 9100);
            assert_eq!(c.cache.max_entries, 9);
            assert_eq!(c.server.bind, "0.0.0.0");
            Ok(())
        });
        figment::Jail::expect_with(|jail| {
            jail.set_env("GUSTLIMIT_LOG__FORMAT", "xml");
            // The key is named (as the environment spells it) and the allowed values.
            let e = Config::load(None).unwrap_err().to_string().to_lowercase();
            assert!(
                e.contains("log.format") && e.contains("text") && e.contains("json"),
                "{e}"
            );
            jail.set_env("GUSTLIMIT_LOG__FORMAT", "json");
            jail.set_env("GUSTLIMIT_SERVER__COLOUR", "red");
            assert!(Config::load(None).is_err(), "unknown keys are refused");
            Ok(())
        });
        figment::Jail::expect_with(|jail| {
            jail.set_env("GUSTLIMIT_FLEET__DIR", "no/such/folder");
            assert!(Config::load(None).unwrap_err().to_string().contains("no/such/folder"));
            // The jail runs in a folder of its own: the shipped fleet by its full path.
            jail.set_env(
                "GUSTLIMIT_FLEET__DIR",
                concat!(env!("CARGO_MANIFEST_DIR"), "/config/vehicles"),
            );
            assert_eq!(Config::load(None).unwrap().vehicles.names(), vec!["xu-guo-truck"]);
            Ok(())
        });
    }
}
