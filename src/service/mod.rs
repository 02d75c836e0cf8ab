//! The HTTP service: a thin shell over [`crate::api`] (axum on tokio).
//!
//! [`router::app`] builds the router from an [`AppState`]; tests drive it with `oneshot`.
//! [`serve`] binds the listener, logs, and shuts down gracefully on SIGTERM or Ctrl-C:
//! `/readyz` turns 503 first, then the listener closes and in-flight requests drain.

pub mod answers;
pub mod auth;
pub mod cache;
pub mod config;
pub mod connections;
pub mod error;
pub mod format;
pub mod handlers;
pub mod metrics;
pub mod pool;
pub mod router;
pub mod stamp;
pub mod ui;

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use config::Config;

use self::cache::ResultCache;
use self::metrics::{Metrics, PoolGauges};
use self::pool::SolverPool;

pub use router::{app, openapi, openapi_for};

/// A function every solver job calls before it runs, given the operation's name: a way for
/// tests to inject faults (a panic) inside a job. Never set by the service itself.
#[derive(Clone, Default)]
pub struct FaultHook(Option<Arc<dyn Fn(&'static str) + Send + Sync>>);

impl FaultHook {
    /// Calls the hook, if any.
    pub fn fire(&self, operation: &'static str) {
        if let Some(f) = &self.0 {
            f(operation);
        }
    }
}

impl std::fmt::Debug for FaultHook {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(if self.0.is_some() {
            "FaultHook(set)"
        } else {
            "FaultHook(none)"
        })
    }
}

/// What every handler shares: one allocation behind an [`Arc`], so that handing it to a
/// handler (axum clones the state for every request) is one reference count, not one per
/// field.
#[derive(Debug, Clone)]
pub struct AppState(Arc<Shared>);

/// The shared state itself ([`AppState`] dereferences to it).
#[derive(Debug)]
pub struct Shared {
    pub config: Arc<Config>,
    /// What validation needs: the limits and the fleet of the configuration.
    pub ctx: Arc<crate::api::Context>,
    /// The sites (`GET /sites`), their tables computed in the background when the service
    /// starts ([`spawn_site_tables`]).
    pub sites: Arc<crate::api::sites::Sites>,
    pub pool: Arc<SolverPool>,
    pub cache: ResultCache,
    pub metrics: Arc<Metrics>,
    /// Bytes of answers held for clients still reading them.
    pub answers: Arc<answers::AnswerBudget>,
    /// Fault injection for tests.
    pub fault: FaultHook,
    /// The system of record, once opened ([`serve_with`] opens `store.path`; a test attaches
    /// its own with [`AppState::with_store`]). Without one its routes answer 503.
    pub store: Option<Arc<dyn crate::store::Store>>,
    /// Every log row this instance writes, as it is written: the live streams follow it.
    pub log_rows: tokio::sync::broadcast::Sender<Arc<crate::store::LogRow>>,
    ready: AtomicBool,
}

/// How many log rows a live stream may fall behind before it reads the rest from the store.
pub const LOG_ROWS_IN_FLIGHT: usize = 1024;

impl std::ops::Deref for AppState {
    type Target = Shared;

    fn deref(&self) -> &Shared {
        &self.0
    }
}

impl AppState {
    /// Fresh state for a configuration.
    pub fn new(config: Config) -> Self {
        let pool = SolverPool::with_settings(config.pool_settings());
        let cache = ResultCache::new(
            config.cache.max_entries,
            config.cache.max_bytes,
            Duration::from_secs_f64(config.cache.ttl_s),
        );
        let answers = Arc::new(answers::AnswerBudget::new(config.server.max_answer_bytes_in_flight));
        Self(Arc::new(Shared {
            ctx: Arc::new(config.context()),
            sites: config.site_list.clone(),
            config: Arc::new(config),
            pool: Arc::new(pool),
            cache,
            metrics: Arc::new(Metrics::default()),
            answers,
            fault: FaultHook::default(),
            store: None,
            log_rows: tokio::sync::broadcast::channel(LOG_ROWS_IN_FLIGHT).0,
            ready: AtomicBool::new(true),
        }))
    }

    /// The same state with a fault hook (tests only).
    ///
    /// # Panics
    /// When the state has already been shared (cloned).
    pub fn with_fault_hook(mut self, hook: impl Fn(&'static str) + Send + Sync + 'static) -> Self {
        Arc::get_mut(&mut self.0)
            .expect("a fault hook is set before the state is shared")
            .fault = FaultHook(Some(Arc::new(hook)));
        self
    }

    /// The same state with a system of record.
    ///
    /// # Panics
    /// When the state has already been shared (cloned).
    pub fn with_store(mut self, store: Arc<dyn crate::store::Store>) -> Self {
        Arc::get_mut(&mut self.0)
            .expect("a store is attached before the state is shared")
            .store = Some(store);
        self
    }

    /// Whether `/readyz` answers 200.
    pub fn is_ready(&self) -> bool {
        self.ready.load(Ordering::SeqCst)
    }

    /// Marks the service as draining: `/readyz` answers 503 from now on.
    pub fn begin_shutdown(&self) {
        self.ready.store(false, Ordering::SeqCst);
    }

    /// The pool and cache gauges for `/metrics`.
    pub fn gauges(&self) -> PoolGauges {
        PoolGauges {
            workers: self.pool.workers(),
            running: self.pool.running(),
            queue_depth: self.pool.queue_depth(),
            cache_entries: self.cache.entries(),
            cache_bytes: self.cache.weight(),
            answer_bytes_in_flight: self.answers.held_bytes(),
        }
    }
}

/// Sets up logging: text or JSON, the configured filter unless `RUST_LOG` is set. Text logs
/// carry ANSI colours only when standard output is a terminal, so a log file or a container's
/// log collector gets plain text.
pub fn init_logging(config: &Config) {
    use std::io::IsTerminal;
    use tracing_subscriber::EnvFilter;
    let filter = EnvFilter::try_from_default_env().unwrap_or_else(|_| EnvFilter::new(&config.log.level));
    let builder = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_ansi(std::io::stdout().is_terminal());
    let _ = match config.log.format {
        config::LogFormat::Json => builder.json().try_init(),
        config::LogFormat::Text => builder.try_init(),
    };
}

/// Resolves on SIGTERM or Ctrl-C.
pub async fn shutdown_signal() {
    let ctrl_c = async {
        let _ = tokio::signal::ctrl_c().await;
    };
    #[cfg(unix)]
    let term = async {
        match tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()) {
            Ok(mut s) => {
                s.recv().await;
            }
            Err(_) => std::future::pending::<()>().await,
        }
    };
    #[cfg(not(unix))]
    let term = std::future::pending::<()>();
    tokio::select! {
        _ = ctrl_c => {},
        _ = term => {},
    }
}

/// Loads what the store keeps of every site's table, exposure and audit (so that a warm store
/// is ready at once), then computes the rest on a thread of its own, with a rayon pool of its
/// own at [`pool::LARGE_NICE`] (`threads` threads): off the request lanes, so a table takes no
/// worker and no permit of the solver pool, and the scheduler favours requests over it. What is
/// computed is kept in the store for the next start and the other replicas
/// ([`crate::api::sites::Site::compute_and_keep`]). Each site is logged when ready (or why not); [`crate::api::sites::Sites::cancel_all`] stops the work
/// within 64 steps of each run.
pub fn spawn_site_tables(
    sites: Arc<crate::api::sites::Sites>,
    ctx: Arc<crate::api::Context>,
    store: Option<Arc<dyn crate::store::Store>>,
    threads: usize,
) -> std::thread::JoinHandle<()> {
    if let Some(store) = &store {
        load_site_tables(&sites, store.as_ref());
    }
    std::thread::Builder::new()
        .name("site-tables".into())
        .spawn(move || {
            pool::set_thread_nice(pool::LARGE_NICE);
            let workers = match rayon::ThreadPoolBuilder::new()
                .num_threads(threads.max(1))
                .thread_name(|i| format!("site-tables-{i}"))
                .start_handler(|_| pool::set_thread_nice(pool::LARGE_NICE))
                .build()
            {
                Ok(p) => p,
                Err(e) => {
                    tracing::error!("no thread pool for the site tables: {e}");
                    return;
                }
            };
            for site in sites.iter() {
                let started = std::time::Instant::now();
                match workers.install(|| site.compute_and_keep(&ctx, store.as_deref())) {
                    Ok(prepared) => {
                        if let Some(e) = &prepared.not_kept {
                            tracing::warn!(site = %site.file.name, "computed, but not kept in the store: {e}");
                        }
                        tracing::info!(
                            site = %site.file.name,
                            computed = prepared.computed,
                            seconds = started.elapsed().as_secs_f64(),
                            "site's table, exposure and policy audit ready"
                        )
                    }
                    Err(e) if is_cancelled(&e) => {
                        tracing::info!(site = %site.file.name, "site's table, exposure or audit cancelled (shutting down)")
                    }
                    Err(e) => tracing::error!(site = %site.file.name, "site's table, exposure or audit not computed: {e}"),
                }
            }
        })
        .expect("the operating system starts a thread")
}

/// Loads what `store` keeps of every site (logged per site); a store that fails leaves the
/// sites to compute.
fn load_site_tables(sites: &crate::api::sites::Sites, store: &dyn crate::store::Store) {
    if crate::api::sites::build_digest().is_none() {
        tracing::warn!("the executable cannot be read: site tables are computed, not loaded from the store");
    }
    for site in sites.iter() {
        match site.load_stored(store) {
            Ok(0) => {}
            Ok(n) => {
                tracing::info!(site = %site.file.name, kinds = n, "site's table, exposure or audit loaded from the store")
            }
            Err(e) => tracing::warn!(site = %site.file.name, "the store's tables could not be read: {e}"),
        }
    }
}

/// Whether a site's computation stopped because the service is shutting down.
fn is_cancelled(e: &crate::api::ApiError) -> bool {
    matches!(e, crate::api::ApiError::Model(crate::model::ModelError::Cancelled))
}

/// Serves until `shutdown` resolves, then drains: `/readyz` turns
/// 503 first, for `readiness_grace_s`; then the listener closes and in-flight requests have
/// `shutdown_drain_s` to finish).
pub async fn serve_with<S>(config: Config, listener: tokio::net::TcpListener, shutdown: S) -> std::io::Result<()>
where
    S: std::future::Future<Output = ()> + Send + 'static,
{
    let state = match open_store(&config.store).await? {
        Some(store) => AppState::new(config).with_store(store),
        None => AppState::new(config),
    };
    let sites = &state.config.sites;
    if sites.state_key.is_empty() && sites.state_key_file.is_empty() && state.sites.iter().next().is_some() {
        tracing::warn!(
            "sites.state_key is not set: a random key was made, so live states issued here are refused by every other instance and after a restart (set GUSTLIMIT_SITES__STATE_KEY, the same on every replica, or sites.state_key_file)"
        );
    }
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    // Loading reads the database, which may block (PostgreSQL): off the async workers.
    let (sites, ctx, store) = (state.sites.clone(), state.ctx.clone(), state.store.clone());
    let _tables = tokio::task::spawn_blocking(move || spawn_site_tables(sites, ctx, store, threads))
        .await
        .map_err(|e| std::io::Error::other(e.to_string()))?;
    let grace = Duration::from_secs_f64(state.config.server.readiness_grace_s);
    let drain = Duration::from_secs_f64(state.config.server.shutdown_drain_s);
    let draining = Arc::new(tokio::sync::Notify::new());
    let signal_state = state.clone();
    let signal_draining = draining.clone();
    let stop = async move {
        shutdown.await;
        tracing::info!("shutdown requested: readiness off");
        signal_state.begin_shutdown();
        signal_state.sites.cancel_all();
        tokio::time::sleep(grace).await;
        tracing::info!("closing the listener and draining in-flight requests");
        signal_draining.notify_one();
    };
    let limits = state.config.connection_limits();
    let metrics = state.metrics.clone();
    let server = connections::serve(listener, app(state), limits, metrics, stop);
    tokio::select! {
        result = server => {
            tracing::info!("drained; exiting");
            result
        }
        _ = async { draining.notified().await; tokio::time::sleep(drain).await } => {
            tracing::warn!(drain_s = drain.as_secs_f64(), "drain limit reached; exiting with requests in flight");
            Ok(())
        }
    }
}

/// The system of record of `store`, opened off the async workers ([`open_store_blocking`]).
async fn open_store(store: &config::StoreConfig) -> std::io::Result<Option<Arc<dyn crate::store::Store>>> {
    let store = store.clone();
    tokio::task::spawn_blocking(move || open_store_blocking(&store))
        .await
        .map_err(|e| std::io::Error::other(e.to_string()))?
}

/// The system of record of `store`: PostgreSQL where `postgres_url` is set, else the SQLite
/// file at `path`, else none (logged). It blocks (the PostgreSQL client does).
pub fn open_store_blocking(store: &config::StoreConfig) -> std::io::Result<Option<Arc<dyn crate::store::Store>>> {
    let (url, path) = (&store.postgres_url, &store.path);
    if !url.is_empty() {
        let s = crate::store::postgres::PostgresStore::connect(url)
            .map_err(|e| std::io::Error::other(format!("store.postgres_url: {e}")))?;
        tracing::info!("system of record open in PostgreSQL");
        return Ok(Some(Arc::new(s)));
    }
    if path.is_empty() {
        tracing::warn!(
            "store.path is empty: no system of record; /sites/{{name}}/readings, postings (GET), changes and events answer 503"
        );
        return Ok(None);
    }
    let s = crate::store::sqlite::SqliteStore::open(std::path::Path::new(path))
        .map_err(|e| std::io::Error::other(format!("store.path {path}: {e}")))?;
    tracing::info!(path = %path, "system of record open in SQLite");
    Ok(Some(Arc::new(s)))
}

/// Binds the configured address and serves until SIGTERM or Ctrl-C.
pub async fn serve(config: Config) -> std::io::Result<()> {
    // Sweeps and rough-road searches fan out on rayon's pool; its threads run at the solver
    // priority too. (Only the first call sets the global pool; a second is harmless.)
    let _ = rayon::ThreadPoolBuilder::new()
        .start_handler(|_| pool::lower_thread_priority())
        .build_global();
    let addr = format!("{}:{}", config.server.bind, config.server.port);
    let listener = tokio::net::TcpListener::bind(&addr).await?;
    tracing::info!(address = %listener.local_addr()?, workers = config.workers(), "gustlimit listening");
    serve_with(config, listener, shutdown_signal()).await
}
