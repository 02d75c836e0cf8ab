//! The system of record (issue 37), measured with criterion:
//!
//! (s) readings ingested into SQLite (a file in a temporary folder, WAL, every batch synced):
//!     a batch of 1 reading and a batch of 100, each new, a minute apart, with the rule folded
//!     and the log written, as `POST /sites/{name}/readings` does after its key check;
//! (t) the same into PostgreSQL, when `GUSTLIMIT_BENCH_POSTGRES_URL` names a database (the
//!     script that ran it says which server);
//! (u) a reading to its Server-Sent Event: a batch through the router (`oneshot`, the router
//!     built once) to the event read from an open `GET /sites/{name}/events` stream of the
//!     same service; and, apart, to the POST's answer, which splits the time in two.
//!
//! The site is the example bridge with a hold of 0 and a stale limit of a minute, readings two
//! minutes apart alternating a calm and a stormy gust: every reading is a strict start that
//! settles at once, so each one changes each class's posting and writes its log rows.

use std::hint::black_box;
use std::sync::Arc;
use std::time::{Duration, Instant};

use criterion::{Criterion, criterion_group, criterion_main};
use gustlimit::api::sites::{Keeping, ReadingBlock, ReadingsRequest, Site, Sites, ingest};
use gustlimit::model::operating::Window;
use gustlimit::store::Store;

/// The example bridge, its rule made to change on every reading (module docs).
fn site() -> (Arc<Site>, gustlimit::api::Context) {
    let text = include_str!("../config/sites/example-bridge.toml")
        .replace("hold_s = 1200.0", "hold_s = 0.0")
        .replace("stale_after_s = 900.0", "stale_after_s = 60.0");
    let ctx = gustlimit::service::config::Config::default().context();
    let sites = Sites::from_files([("bench.toml".to_string(), text)], &ctx).unwrap();
    sites.compute_all(&ctx).unwrap();
    (sites.iter().next().unwrap().clone(), ctx)
}

/// `n` readings from reading number `from` on, two minutes apart, calm and storm in turn.
fn readings(from: u64, n: u64) -> ReadingsRequest {
    ReadingsRequest {
        readings: (from..from + n)
            .map(|i| ReadingBlock {
                time: jiff::Timestamp::from_second(1_796_083_200 + 120 * i as i64)
                    .unwrap()
                    .to_string(),
                gust_ms: Some(if i % 2 == 0 { 8.0 } else { 27.0 }),
                mean_ms: None,
                direction_from_deg: 330.0,
            })
            .collect(),
    }
}

fn ingest_into(c: &mut Criterion, name: &str, store: &dyn Store, (site, ctx): &(Arc<Site>, gustlimit::api::Context)) {
    let mut next = 0u64;
    for n in [1u64, 100] {
        c.bench_function(&format!("{name}: a batch of {n}"), |b| {
            b.iter(|| {
                let keeping = Keeping {
                    store,
                    window: Window {
                        late_s: 300.0,
                        max_open: 10_000,
                    },
                    now_s: 4e9,
                };
                let request = readings(next, n);
                next += n;
                black_box(ingest(site, keeping, &request, ctx).unwrap())
            })
        });
    }
}

fn bench(c: &mut Criterion) {
    let site = site();
    let dir = std::env::temp_dir().join(format!("gustlimit-bench-{}", std::process::id()));
    let sqlite = gustlimit::store::sqlite::SqliteStore::open(&dir.join("store.sqlite3")).unwrap();
    ingest_into(c, "(s) ingest into SQLite", &sqlite, &site);
    if let Ok(url) = std::env::var("GUSTLIMIT_BENCH_POSTGRES_URL") {
        let pg = gustlimit::store::postgres::PostgresStore::connect(&url).unwrap();
        ingest_into(c, "(t) ingest into PostgreSQL", &pg, &site);
    }
    reading_to_event(c, &site);
    let _ = std::fs::remove_dir_all(&dir);
}

/// (u): the service with a key, its store in its own file, an events stream open.
fn reading_to_event(c: &mut Criterion, (site, _): &(Arc<Site>, gustlimit::api::Context)) {
    use axum::body::Body;
    use http_body_util::BodyExt;
    use tower::ServiceExt;
    let runtime = tokio::runtime::Runtime::new().unwrap();
    let dir = std::env::temp_dir().join(format!("gustlimit-bench-sse-{}", std::process::id()));
    let key = "bench-key-0123456789abcdef0123456789abcdef";
    let mut config = gustlimit::service::config::Config::default();
    config.site_list =
        Arc::new(Sites::from_files([("bench.toml".to_string(), toml_of(site))], &config.context()).unwrap());
    config.site_list.compute_all(&config.context()).unwrap();
    config.auth.keys = vec![gustlimit::service::config::ApiKey {
        name: "bench".into(),
        role: gustlimit::service::config::Role::Ingest,
        sha256: gustlimit::service::auth::digest_hex(key),
    }];
    let store = gustlimit::store::sqlite::SqliteStore::open(&dir.join("store.sqlite3")).unwrap();
    let state = gustlimit::service::AppState::new(config).with_store(Arc::new(store));
    let name = site.file.name.clone();
    let mut events = runtime.block_on(async {
        let request = axum::http::Request::get(format!("/sites/{name}/events"))
            .body(Body::empty())
            .unwrap();
        gustlimit::service::app(state.clone())
            .oneshot(request)
            .await
            .unwrap()
            .into_body()
    });
    // The router is built once, as the service builds it (building it costs milliseconds: the
    // OpenAPI document's routes are assembled), and cloned per request as axum serves it.
    let app = gustlimit::service::app(state.clone());
    let mut next = 0u64;
    for until in [Until::Answer, Until::Event] {
        c.bench_function(until.name(), |b| {
            b.iter_custom(|iters| {
                runtime.block_on(async {
                    let mut total = Duration::ZERO;
                    for _ in 0..iters {
                        let body = serde_json::to_string(&readings(next, 1)).unwrap();
                        next += 1;
                        let request = axum::http::Request::post(format!("/sites/{name}/readings"))
                            .header("content-type", "application/json")
                            .header("authorization", format!("Bearer {key}"))
                            .body(Body::from(body))
                            .unwrap();
                        let started = Instant::now();
                        let answer = app.clone().oneshot(request).await.unwrap();
                        assert_eq!(answer.status(), 200);
                        let answered = started.elapsed();
                        // The first frame holding a change event (a comment is a heartbeat).
                        loop {
                            let frame = events.frame().await.unwrap().unwrap();
                            if frame
                                .data_ref()
                                .is_some_and(|d| d.windows(13).any(|w| w == b"event: change"))
                            {
                                break;
                            }
                        }
                        total += match until {
                            Until::Answer => answered,
                            Until::Event => started.elapsed(),
                        };
                        // The other classes' events of the same reading.
                        drain(&mut events).await;
                    }
                    total
                })
            })
        });
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// Where (u)'s clock stops.
#[derive(Clone, Copy)]
enum Until {
    /// The POST's answer (its status and headers: the batch is committed).
    Answer,
    /// The first `change` event read from the stream.
    Event,
}

impl Until {
    fn name(self) -> &'static str {
        match self {
            Until::Answer => "(u) a reading posted, until its answer",
            Until::Event => "(u) a reading posted, until its Server-Sent Event",
        }
    }
}

/// Reads the frames already sent (within a few milliseconds).
async fn drain(events: &mut axum::body::Body) {
    use http_body_util::BodyExt;
    while let Ok(Some(Ok(_))) = tokio::time::timeout(Duration::from_millis(5), events.frame()).await {}
}

/// The site file of `site` as TOML.
fn toml_of(site: &Site) -> String {
    include_str!("../config/sites/example-bridge.toml")
        .replace("hold_s = 1200.0", "hold_s = 0.0")
        .replace("stale_after_s = 900.0", "stale_after_s = 60.0")
        .replace("name = \"example-bridge\"", &format!("name = \"{}\"", site.file.name))
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20).measurement_time(Duration::from_secs(5));
    targets = bench
}
criterion_main!(benches);
