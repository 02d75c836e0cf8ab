//! The system of record (`POST /sites/{name}/readings`, `GET …/postings`, `…/changes`,
//! `…/events`) against a real SQLite database in a temporary folder.
//!
//! The postings and the log are checked against the rule itself: a plain fold of
//! `model::operating::advance` over the same readings sorted by time, one call, no store, no
//! window. Whatever order, split and retries the readings arrive in, the store must give that
//! fold's postings and changes.

use crate::common;

use std::path::PathBuf;
use std::sync::{Arc, OnceLock};

use common::router::{Reply, send};
use gustlimit::api::Context;
use gustlimit::api::sites::{Keeping, Prepared, ReadingBlock, ReadingsRequest, Site, Sites, ingest, postings_in_force};
use gustlimit::model::advisory::Posting;
use gustlimit::model::operating::{ChangeRule, Reading, State, Window, advance, deck_angle_deg};
use gustlimit::service::AppState;
use gustlimit::service::config::{ApiKey, Config, ReadAccess, Role};
use gustlimit::store::postgres::PostgresStore;
use gustlimit::store::sqlite::SqliteStore;
use gustlimit::store::{Computed, ComputedKind, Store};
use proptest::prelude::*;

/// The example bridge with a count trigger (3 exceedances in 10 minutes) and a relax rule (no
/// gust above 15 m/s for 15 minutes): every part of the rule of time can fire.
const TRIGGERED_BRIDGE: &str = r#"
name = "triggered-bridge"
description = "The example bridge under a count trigger and a relax rule"
deck_bearing_deg = 60.0
road_class = "none"
gust_ladder_ms = [10.0, 15.0, 20.0, 25.0, 30.0]
mean_to_gust_factor = 1.5
direction_sector_deg = 30.0
[margin]
speed_margin_kmh = 5.0
[signage]
step = 10.0
unit = "km/h"
max = 80.0
[hysteresis]
hold_s = 1200.0
margin_ms = 2.0
stale_after_s = 900.0
[hysteresis.tighten]
count = 3
window_s = 600.0
[hysteresis.relax]
below_ms = 15.0
hold_s = 900.0
[[vehicle_classes]]
name = "lorry"
preset = "xu-guo-truck"
[[vehicle_classes]]
name = "lorry, soft suspension"
preset = "xu-guo-truck"
suspension_scale = 0.5
"#;

/// The step rule's bridge: the example's hysteresis (tighten at once, relax a step after 20
/// minutes clear by 2 m/s).
fn stepped_bridge() -> String {
    TRIGGERED_BRIDGE
        .replace("triggered-bridge", "stepped-bridge")
        .replace("[hysteresis.tighten]\ncount = 3\nwindow_s = 600.0\n", "")
        .replace("[hysteresis.relax]\nbelow_ms = 15.0\nhold_s = 900.0\n", "")
}

/// The triggered bridge with a published policy: a table, an exposure and an audit to keep.
fn policied_bridge() -> String {
    TRIGGERED_BRIDGE.replace("triggered-bridge", "policied-bridge")
        + r#"
[policy]
name = "a test policy"
source = "this test"
gust_unit = "m/s"
speed_unit = "km/h"
sign_step = 10.0
normal_limit = 100.0

[[policy.bands]]
up_to = 15.0
postings = ["open", "open"]

[[policy.bands]]
up_to = 25.0
postings = [40.0, 40.0]
"#
}

/// A configuration with the two bridges, their tables computed once per test binary.
fn config() -> &'static Config {
    static CONFIG: OnceLock<Config> = OnceLock::new();
    CONFIG.get_or_init(|| {
        let mut c = Config::default();
        let files = [
            ("triggered.toml".to_string(), TRIGGERED_BRIDGE.to_string()),
            ("stepped.toml".to_string(), stepped_bridge()),
        ];
        c.site_list = Arc::new(Sites::from_files(files, &c.context()).expect("the test sites load"));
        c.site_list.compute_all(&c.context()).expect("the tables compute");
        c
    })
}

fn site(name: &str) -> Arc<Site> {
    config().site_list.get(name).expect("a test site").clone()
}

fn ctx() -> Context {
    config().context()
}

/// A fresh database file in its own temporary folder (removed when the guard drops).
struct TempDb(PathBuf);

impl TempDb {
    fn new(tag: &str) -> Self {
        static N: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
        let n = N.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
        let dir = std::env::temp_dir().join(format!("gustlimit-sor-{}-{tag}-{n}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        TempDb(dir)
    }

    fn path(&self) -> PathBuf {
        self.0.join("store.sqlite3")
    }

    fn open(&self) -> SqliteStore {
        SqliteStore::open(&self.path()).expect("the store opens")
    }
}

impl Drop for TempDb {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// 2026-12-01T00:00:00Z.
const T0_S: i64 = 1_796_083_200;

fn rfc3339(time_s: i64) -> String {
    jiff::Timestamp::from_second(time_s).unwrap().to_string()
}

/// A reading as a logger sends it.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Sent {
    time_s: i64,
    gust_ms: f64,
    from_deg: f64,
}

impl Sent {
    fn block(&self) -> ReadingBlock {
        ReadingBlock {
            time: rfc3339(self.time_s),
            gust_ms: Some(self.gust_ms),
            mean_ms: None,
            direction_from_deg: self.from_deg,
        }
    }

    /// The rule's reading, reduced here from the deck's bearing.
    fn reading(&self, site: &Site) -> Reading {
        Reading {
            time_s: self.time_s as f64,
            gust_ms: self.gust_ms,
            deck_angle_deg: deck_angle_deg(self.from_deg, site.file.deck_bearing_deg),
        }
    }
}

/// `n` readings `step_s` apart from [`T0_S`], the `i`-th with gust `gust(i)`, from 150°.
fn series(n: i64, step_s: i64, gust: impl Fn(i64) -> f64) -> Vec<Sent> {
    (0..n)
        .map(|i| Sent {
            time_s: T0_S + step_s * i,
            gust_ms: gust(i),
            from_deg: 150.0,
        })
        .collect()
}

fn batch(readings: &[Sent]) -> ReadingsRequest {
    ReadingsRequest {
        readings: readings.iter().map(Sent::block).collect(),
    }
}

fn keeping(store: &dyn Store, late_s: f64, now_s: f64) -> Keeping<'_> {
    Keeping {
        store,
        window: Window {
            late_s,
            max_open: 10_000,
        },
        now_s,
    }
}

/// A change as both sides write it: class, reading time, from, to, rule.
type Seen = (usize, i64, Posting, Posting, ChangeRule);

/// The rule's own answer: one fold of the readings sorted by time.
fn folded(site: &Site, readings: &[Sent]) -> (Vec<Posting>, Vec<Seen>) {
    let mut sorted = readings.to_vec();
    sorted.sort_by_key(|r| r.time_s);
    sorted.dedup_by_key(|r| r.time_s);
    let rs: Vec<Reading> = sorted.iter().map(|r| r.reading(site)).collect();
    let table = site.table().unwrap();
    let a = advance(&table, &site.file.hysteresis, &State::default(), &rs).unwrap();
    let changes = a
        .changes
        .iter()
        .map(|c| (c.class, sorted[c.reading].time_s, c.from, c.to, c.rule))
        .collect();
    (a.in_force, changes)
}

/// The store's answer: the postings in force and the standing changes, by reading time then
/// class.
fn kept(site: &Site, store: &dyn Store, now_s: f64) -> (Vec<Posting>, Vec<Seen>) {
    let in_force = postings_in_force(site, keeping(store, 0.0, now_s)).unwrap();
    let rows = store.changes(&site.file.name, f64::NEG_INFINITY, 1_000_000).unwrap();
    let changes = rows
        .iter()
        .map(|r| match &r.entry {
            gustlimit::store::Entry::Change(c) => (c.class, c.reading.reading.time_s as i64, c.from, c.to, c.rule),
            other => panic!("a retraction among the standing changes: {other:?}"),
        })
        .collect();
    (in_force.postings.iter().map(|p| p.posting).collect(), changes)
}

/// Readings of a gusty day: gaps of 30 s to 20 minutes (some longer than the 15-minute stale
/// limit), gusts 4 to 34 m/s, any direction.
fn readings() -> impl Strategy<Value = Vec<Sent>> {
    prop::collection::vec(
        (prop_oneof![30i64..=300, 300i64..=1200], 4.0f64..34.0, 0.0f64..360.0),
        10..40,
    )
    .prop_map(|steps| {
        let mut t = T0_S;
        steps
            .into_iter()
            .map(|(gap, gust, from)| {
                t += gap;
                Sent {
                    time_s: t,
                    gust_ms: (gust * 4.0).round() / 4.0,
                    from_deg: from.round(),
                }
            })
            .collect()
    })
}

/// How the readings arrive: each with a delay under `late_s` (so in an order no further from
/// time order than the window allows), in batches of 1 to 4, each batch to one of two writers,
/// some batches sent again later (a retry after a lost answer).
#[derive(Debug, Clone)]
struct Arrivals {
    delays_s: Vec<f64>,
    batch_sizes: Vec<usize>,
    writers: Vec<bool>,
    retries: Vec<Option<usize>>,
}

fn arrivals() -> impl Strategy<Value = Arrivals> {
    (
        prop::collection::vec(0.0f64..1.0, 40),
        prop::collection::vec(1usize..=4, 40),
        prop::collection::vec(any::<bool>(), 80),
        prop::collection::vec(prop::option::weighted(0.2, 0usize..6), 80),
    )
        .prop_map(|(delays_s, batch_sizes, writers, retries)| Arrivals {
            delays_s,
            batch_sizes,
            writers,
            retries,
        })
}

/// The batches in the order they reach the service, and which writer each goes to.
fn deliveries(readings: &[Sent], how: &Arrivals, late_s: f64) -> Vec<(bool, Vec<Sent>)> {
    let mut order: Vec<(f64, Sent)> = readings
        .iter()
        .enumerate()
        .map(|(i, r)| (r.time_s as f64 + how.delays_s[i] * late_s * 0.99, *r))
        .collect();
    order.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut batches: Vec<Vec<Sent>> = Vec::new();
    let mut rest: &[(f64, Sent)] = &order;
    let mut i = 0;
    while !rest.is_empty() {
        let n = how.batch_sizes[i % how.batch_sizes.len()].min(rest.len());
        // A batch's readings go in any order: newest first.
        batches.push(rest[..n].iter().rev().map(|(_, r)| *r).collect());
        rest = &rest[n..];
        i += 1;
    }
    let mut sent = Vec::new();
    for (k, b) in batches.iter().enumerate() {
        sent.push((how.writers[k % how.writers.len()], b.clone()));
        if let Some(back) = how.retries[k % how.retries.len()] {
            let again = &batches[k.saturating_sub(back)];
            sent.push((!how.writers[k % how.writers.len()], again.clone()));
        }
    }
    sent
}

/// The readings delivered `how` to two writers `a` and `b` sharing one database: the postings
/// and the standing changes each reads back are the rule's over the readings in time order, and
/// every reading was kept once.
fn two_writers_give_the_rule_in_time_order(
    (a, b): (&dyn Store, &dyn Store),
    site: &Site,
    readings: &[Sent],
    (how, late_s): (&Arrivals, f64),
) -> Result<(), TestCaseError> {
    let now_s = (readings.last().unwrap().time_s + 60) as f64;
    let mut taken = 0;
    for (to_a, batch_readings) in deliveries(readings, how, late_s) {
        let store = if to_a { a } else { b };
        let (answer, _) = ingest(site, keeping(store, late_s, now_s), &batch(&batch_readings), &ctx()).unwrap();
        prop_assert!(answer.refused.is_empty(), "{:?}", answer.refused);
        taken += answer.taken;
    }
    prop_assert_eq!(taken, readings.len(), "each reading kept once");
    let expected = folded(site, readings);
    prop_assert_eq!(kept(site, a, now_s), expected.clone());
    prop_assert_eq!(kept(site, b, now_s), expected);
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, .. ProptestConfig::default() })]

    /// Two writers (two connections to one SQLite file, as two processes on one host) taking the
    /// same readings in batches, out of time order within the window, with retries.
    #[test]
    fn any_interleaving_of_two_writers_gives_the_rule_in_time_order(
        readings in readings(),
        how in arrivals(),
        triggered in any::<bool>(),
        late_s in prop_oneof![Just(600.0), Just(1e9)],
    ) {
        let site = site(if triggered { "triggered-bridge" } else { "stepped-bridge" });
        let db = TempDb::new("interleave");
        let (a, b) = (db.open(), db.open());
        two_writers_give_the_rule_in_time_order((&a, &b), &site, &readings, (&how, late_s))?;
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 12, .. ProptestConfig::default() })]

    /// The same, two replicas sharing one PostgreSQL database (tests/store/postgres.sh).
    #[test]
    #[ignore = "needs PostgreSQL: tests/store/postgres.sh starts one and runs it"]
    fn postgres_any_interleaving_of_two_replicas_gives_the_rule_in_time_order(
        readings in readings(),
        how in arrivals(),
        triggered in any::<bool>(),
        late_s in prop_oneof![Just(600.0), Just(1e9)],
    ) {
        let site = site(if triggered { "triggered-bridge" } else { "stepped-bridge" });
        let url = postgres_schema("interleave");
        let (a, b) = (PostgresStore::connect(&url).unwrap(), PostgresStore::connect(&url).unwrap());
        two_writers_give_the_rule_in_time_order((&a, &b), &site, &readings, (&how, late_s))?;
    }
}

/// A schema of its own in the test database of `GUSTLIMIT_TEST_POSTGRES_URL`, as a URL whose
/// connections use it.
fn postgres_schema(tag: &str) -> String {
    static N: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let url = std::env::var("GUSTLIMIT_TEST_POSTGRES_URL")
        .expect("GUSTLIMIT_TEST_POSTGRES_URL: tests/store/postgres.sh starts a database and sets it");
    let n = N.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
    let schema = format!("t_{tag}_{}_{n}", std::process::id());
    let mut client = postgres::Client::connect(&url, postgres::NoTls).expect("the test database answers");
    client.batch_execute(&format!("CREATE SCHEMA {schema}")).unwrap();
    format!("{url}?options=-csearch_path%3D{schema}")
}

#[test]
#[ignore = "needs PostgreSQL: tests/store/postgres.sh starts one and runs it"]
fn postgres_a_retry_adds_nothing_a_reconnected_store_gives_the_same_postings_and_a_dropped_write_leaves_nothing() {
    let site = site("stepped-bridge");
    let url = postgres_schema("retry");
    let readings = series(40, 120, |i| if (20..24).contains(&i) { 31.0 } else { 12.0 });
    let now_s = (T0_S + 120 * 40) as f64;
    let before = {
        let store = PostgresStore::connect(&url).unwrap();
        for chunk in readings.chunks(7) {
            ingest(&site, keeping(&store, 300.0, now_s), &batch(chunk), &ctx()).unwrap();
        }
        let (again, rows) = ingest(&site, keeping(&store, 300.0, now_s), &batch(&readings), &ctx()).unwrap();
        assert_eq!((again.taken, again.duplicates, rows.len()), (0, readings.len(), 0));
        // A write dropped before its commit (an error, a panic, a kill) leaves nothing.
        let mut w = store.writer(&site.file.name).unwrap();
        let late = Sent {
            time_s: T0_S + 120 * 40,
            gust_ms: 33.0,
            from_deg: 150.0,
        };
        w.insert_reading(&gustlimit::store::StoredReading {
            reading: late.reading(&site),
            time: rfc3339(late.time_s),
            direction_from_deg: 150.0,
        })
        .unwrap();
        drop(w);
        kept(&site, &store, now_s)
    };
    let store = PostgresStore::connect(&url).unwrap();
    assert_eq!(kept(&site, &store, now_s), before);
    assert_eq!(before, folded(&site, &readings));
}

#[test]
#[ignore = "needs PostgreSQL: tests/store/postgres.sh starts one and runs it"]
fn postgres_a_table_kept_by_one_replica_is_loaded_by_another() {
    let url = postgres_schema("computed");
    let computed = site("stepped-bridge");
    // Two replicas keeping the same results: the second changes nothing.
    computed.keep_stored(&PostgresStore::connect(&url).unwrap()).unwrap();
    computed.keep_stored(&PostgresStore::connect(&url).unwrap()).unwrap();
    let fresh = Sites::from_files([("stepped.toml".to_string(), stepped_bridge())], &ctx()).unwrap();
    let fresh = fresh.get("stepped-bridge").unwrap();
    assert_eq!(fresh.load_stored(&PostgresStore::connect(&url).unwrap()).unwrap(), 2);
    assert!(fresh.not_ready().is_none());
    assert_eq!(*fresh.table().unwrap(), *computed.table().unwrap());
    assert_eq!(*fresh.exposure().unwrap(), *computed.exposure().unwrap());
}

#[test]
fn a_retry_adds_nothing_and_a_reopened_store_gives_the_same_postings() {
    let site = site("stepped-bridge");
    let db = TempDb::new("retry");
    // Calm (settled after the strict start's 20 minutes), a storm, calm again.
    let readings = series(40, 120, |i| if (20..24).contains(&i) { 31.0 } else { 12.0 });
    let now_s = (T0_S + 120 * 40) as f64;
    let before = {
        let store = db.open();
        for chunk in readings.chunks(7) {
            ingest(&site, keeping(&store, 300.0, now_s), &batch(chunk), &ctx()).unwrap();
        }
        let (again, rows) = ingest(&site, keeping(&store, 300.0, now_s), &batch(&readings), &ctx()).unwrap();
        assert_eq!((again.taken, again.duplicates, rows.len()), (0, readings.len(), 0));
        kept(&site, &store, now_s)
    };
    // A restart: the same file, a new process's connections.
    let store = db.open();
    assert_eq!(kept(&site, &store, now_s), before);
    assert_eq!(before, folded(&site, &readings));
    // The storm closed the bridge, and the log says so by its rule.
    assert!(
        before
            .1
            .iter()
            .any(|c| c.3.limit.is_none() && c.4 == ChangeRule::Tightened),
        "{:?}",
        before.1
    );
}

#[test]
fn a_reading_behind_the_window_or_ahead_of_the_clock_refuses_itself_and_the_rest_is_taken() {
    let site = site("stepped-bridge");
    let db = TempDb::new("window");
    let store = db.open();
    let now_s = (T0_S + 10_000) as f64;
    let at = |t: i64, g: f64| Sent {
        time_s: T0_S + t,
        gust_ms: g,
        from_deg: 150.0,
    };
    ingest(
        &site,
        keeping(&store, 300.0, now_s),
        &batch(&[at(0, 12.0), at(5000, 12.0)]),
        &ctx(),
    )
    .unwrap();
    // 4,000 s behind the latest, with a 300 s window: the rule has moved past it. 2 hours
    // ahead of the clock: refused. 4,900 s: in the window, taken.
    let late = [at(1000, 33.0), at(10_000 + 7200, 12.0), at(4900, 12.0)];
    let (answer, _) = ingest(&site, keeping(&store, 300.0, now_s), &batch(&late), &ctx()).unwrap();
    assert_eq!(answer.taken, 1);
    let fields: Vec<&str> = answer.refused.iter().map(|r| r.field.as_str()).collect();
    assert_eq!(fields, ["readings[0].time", "readings[1].time"], "{:?}", answer.refused);
    assert!(
        answer.refused[0].message.contains("late_window_s"),
        "{}",
        answer.refused[0].message
    );
    assert!(
        answer.refused[1].message.contains("ahead"),
        "{}",
        answer.refused[1].message
    );
    // The same time with other values is refused naming the one kept.
    let (clash, _) = ingest(&site, keeping(&store, 300.0, now_s), &batch(&[at(5000, 20.0)]), &ctx()).unwrap();
    assert_eq!(clash.refused[0].field, "readings[0]");
    assert!(
        clash.refused[0].message.contains("other values"),
        "{}",
        clash.refused[0].message
    );
}

#[test]
fn when_readings_stop_the_posting_holds_and_the_site_says_it_is_stale() {
    let site = site("stepped-bridge");
    let db = TempDb::new("stale");
    let store = db.open();
    // A storm: a strict start, then 25 minutes of 33 m/s (above the ladder): closed, settled.
    let storm = series(26, 60, |_| 33.0);
    let last_s = (T0_S + 60 * 25) as f64;
    ingest(&site, keeping(&store, 300.0, last_s), &batch(&storm), &ctx()).unwrap();
    for hours in [0.0, 1.0, 24.0] {
        let now_s = last_s + hours * 3600.0;
        let p = postings_in_force(&site, keeping(&store, 300.0, now_s)).unwrap();
        assert!(
            p.postings
                .iter()
                .all(|c| c.posting.limit.is_none()
                    && c.posting.status == gustlimit::model::advisory::LimitStatus::Closed),
            "{p:?}"
        );
        assert_eq!(
            p.stale,
            now_s - last_s > site.file.hysteresis.stale_after_s,
            "{hours} h"
        );
    }
}

#[test]
fn a_new_table_starts_the_rule_strict() {
    // The same readings kept under a table of another identity (another site file or build):
    // the postings are read as the new rule starts, closed.
    let site = site("stepped-bridge");
    let db = TempDb::new("table");
    let store = db.open();
    let calm = series(40, 60, |_| 5.0);
    let now_s = (T0_S + 60 * 40) as f64;
    ingest(&site, keeping(&store, 300.0, now_s), &batch(&calm), &ctx()).unwrap();
    let open = postings_in_force(&site, keeping(&store, 300.0, now_s)).unwrap();
    assert!(
        open.postings
            .iter()
            .all(|c| c.posting.limit.is_some() || c.posting.status != gustlimit::model::advisory::LimitStatus::Closed),
        "{open:?}"
    );
    {
        let mut w = store.writer(&site.file.name).unwrap();
        let mut record = w.record().unwrap().unwrap();
        record.table_id = "another-table".into();
        w.set_record(&record).unwrap();
        w.commit().unwrap();
    }
    let strict = postings_in_force(&site, keeping(&store, 300.0, now_s)).unwrap();
    assert!(strict.settling);
    assert!(
        strict
            .postings
            .iter()
            .all(|c| c.posting.status == gustlimit::model::advisory::LimitStatus::Closed),
        "{strict:?}"
    );
}

#[test]
fn a_write_dropped_before_its_commit_leaves_nothing() {
    let site = site("stepped-bridge");
    let db = TempDb::new("rollback");
    let store = db.open();
    {
        let mut w = store.writer(&site.file.name).unwrap();
        w.insert_reading(&gustlimit::store::StoredReading {
            reading: Sent {
                time_s: T0_S,
                gust_ms: 33.0,
                from_deg: 150.0,
            }
            .reading(&site),
            time: rfc3339(T0_S),
            direction_from_deg: 150.0,
        })
        .unwrap();
        // Dropped: an error, a panic or a kill before the commit.
    }
    let reopened = db.open();
    let mut w = reopened.writer(&site.file.name).unwrap();
    assert_eq!(w.readings_after(None).unwrap(), []);
    assert_eq!(w.record().unwrap(), None);
}

// The routes.

/// A key of each role: (the key a client sends, its `auth.keys` entry).
fn keys() -> [(String, ApiKey); 2] {
    let entry = |name: &str, role: Role, key: &str| ApiKey {
        name: name.into(),
        role,
        sha256: gustlimit::service::auth::digest_hex(key),
    };
    let ingest_key = "k".repeat(40) + "ingest";
    let read_key = "k".repeat(40) + "read";
    [
        (ingest_key.clone(), entry("logger-1", Role::Ingest, &ingest_key)),
        (read_key.clone(), entry("dashboard", Role::Read, &read_key)),
    ]
}

fn service(db: &TempDb, reads: ReadAccess) -> AppState {
    let mut c = config().clone();
    c.auth.keys = keys().into_iter().map(|(_, k)| k).collect();
    c.auth.reads = reads;
    AppState::new(c).with_store(Arc::new(db.open()))
}

fn now_rfc3339(offset_s: i64) -> String {
    let now = jiff::Timestamp::now().as_second();
    rfc3339(now + offset_s)
}

async fn post_readings(state: &AppState, key: Option<&str>, body: &str) -> Reply {
    let bearer = key.map(|k| format!("Bearer {k}"));
    let mut headers = vec![("content-type", "application/json")];
    if let Some(b) = &bearer {
        headers.push(("authorization", b.as_str()));
    }
    send(state, "POST", "/sites/stepped-bridge/readings", &headers, body).await
}

#[tokio::test]
async fn ingest_needs_a_key_of_its_role_and_says_which_as_problem_json() {
    let db = TempDb::new("keys");
    let state = service(&db, ReadAccess::Open);
    let [(ingest_key, _), (read_key, _)] = keys();
    let body = format!(
        r#"{{"readings":[{{"time":"{}","gust_ms":12,"direction_from_deg":150}}]}}"#,
        now_rfc3339(-10)
    );
    for (key, status, kind) in [
        (None, 401, "unauthorized"),
        (Some("not-a-key-of-this-service-at-all-00000000"), 401, "unauthorized"),
        (Some(read_key.as_str()), 403, "forbidden"),
    ] {
        let r = post_readings(&state, key, &body).await;
        assert_eq!(r.status.as_u16(), status, "{}", r.text());
        assert_eq!(r.content_type(), "application/problem+json");
        assert_eq!(r.json()["type"], format!("urn:gustlimit:problem:{kind}"));
        assert_eq!(r.json()["field"], "authorization");
        if status == 401 {
            assert_eq!(r.header("www-authenticate"), Some("Bearer realm=\"gustlimit\""));
        }
    }
    let basic = send(
        &state,
        "POST",
        "/sites/stepped-bridge/readings",
        &[
            ("content-type", "application/json"),
            ("authorization", "Basic dXNlcjpwYXNz"),
        ],
        &body,
    )
    .await;
    assert_eq!(basic.status.as_u16(), 401);
    let ok = post_readings(&state, Some(&ingest_key), &body).await;
    assert_eq!(ok.status.as_u16(), 200, "{}", ok.text());
    assert_eq!(ok.json()["taken"], 1);
    // Nothing was kept of the refused calls: the one taken reading is the only one.
    let again = post_readings(&state, Some(&ingest_key), &body).await;
    assert_eq!(
        (again.json()["taken"].clone(), again.json()["duplicates"].clone()),
        (0.into(), 1.into())
    );
}

#[tokio::test]
async fn reads_are_open_or_keyed_as_configured() {
    let db = TempDb::new("reads");
    let [(_, _), (read_key, _)] = keys();
    let bearer = format!("Bearer {read_key}");
    for path in ["/sites/stepped-bridge/postings", "/sites/stepped-bridge/changes"] {
        let open = send(&service(&db, ReadAccess::Open), "GET", path, &[], "").await;
        assert_eq!(open.status.as_u16(), 200, "{path}: {}", open.text());
        let keyed = service(&db, ReadAccess::Keyed);
        assert_eq!(send(&keyed, "GET", path, &[], "").await.status.as_u16(), 401, "{path}");
        let with_key = send(&keyed, "GET", path, &[("authorization", &bearer)], "").await;
        assert_eq!(with_key.status.as_u16(), 200, "{path}: {}", with_key.text());
    }
    // A site that has taken no reading is closed, and stale.
    let p = send(
        &service(&db, ReadAccess::Open),
        "GET",
        "/sites/stepped-bridge/postings",
        &[],
        "",
    )
    .await
    .json();
    assert_eq!(p["stale"], true);
    assert!(
        p["postings"]
            .as_array()
            .unwrap()
            .iter()
            .all(|c| c["posting"]["status"] == "closed"),
        "{p}"
    );
}

#[tokio::test]
async fn the_log_answers_json_and_csv_and_bounds_its_size() {
    let db = TempDb::new("log");
    let state = service(&db, ReadAccess::Open);
    let [(ingest_key, _), _] = keys();
    // A storm, then calm for 50 minutes: closed at once, lifted step by step.
    let readings: Vec<String> = (0..60)
        .map(|i| {
            let gust = if i < 5 { 33.0 } else { 5.0 };
            format!(
                r#"{{"time":"{}","gust_ms":{gust},"direction_from_deg":150}}"#,
                now_rfc3339(-60 * (60 - i))
            )
        })
        .collect();
    let body = format!(r#"{{"readings":[{}]}}"#, readings.join(","));
    let r = post_readings(&state, Some(&ingest_key), &body).await;
    assert_eq!(r.status.as_u16(), 200, "{}", r.text());
    let changes = send(&state, "GET", "/sites/stepped-bridge/changes", &[], "")
        .await
        .json();
    let listed = changes["changes"].as_array().unwrap();
    assert!(!listed.is_empty(), "{changes}");
    let ids: Vec<i64> = r.json()["logged"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["id"].as_i64().unwrap())
        .collect();
    let listed_ids: Vec<i64> = listed.iter().map(|c| c["id"].as_i64().unwrap()).collect();
    let mut sorted = listed_ids.clone();
    sorted.sort();
    assert_eq!(sorted, ids, "every change logged by the batch is in the log");
    for c in listed {
        assert!(
            c["rule"].is_string() && c["table_id"].is_string() && c["time"].is_string(),
            "{c}"
        );
    }
    let csv = send(&state, "GET", "/sites/stepped-bridge/changes?format=csv", &[], "").await;
    assert!(csv.content_type().starts_with("text/csv"), "{}", csv.content_type());
    let text = csv.text();
    assert_eq!(text.lines().count(), listed.len() + 1, "{text}");
    assert!(text.starts_with("id,class,time,time_s,from_kmh,to_kmh,rule,"), "{text}");
    let one = send(&state, "GET", "/sites/stepped-bridge/changes?limit=1", &[], "")
        .await
        .json();
    assert_eq!(
        (one["changes"].as_array().unwrap().len(), one["truncated"].clone()),
        (1, true.into())
    );
    for bad in ["limit=0", "limit=10001", "since=yesterday"] {
        let r = send(&state, "GET", &format!("/sites/stepped-bridge/changes?{bad}"), &[], "").await;
        assert!(r.status.is_client_error(), "{bad}: {}", r.status);
        assert_eq!(r.content_type(), "application/problem+json", "{bad}");
    }
}

// The live stream.

/// The frames of an event stream until `want` events have come (within 20 s), as (id, name,
/// data) in order.
async fn events_of(body: &mut axum::body::Body, want: usize) -> Vec<(i64, String, serde_json::Value)> {
    use http_body_util::BodyExt;
    let mut text = String::new();
    let mut got = Vec::new();
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(20);
    while got.len() < want {
        let left = deadline.saturating_duration_since(std::time::Instant::now());
        let frame = tokio::time::timeout(left, body.frame())
            .await
            .unwrap_or_else(|_| panic!("{} of {want} events within 20 s: {text}", got.len()))
            .expect("the stream goes on")
            .unwrap();
        let Some(data) = frame.data_ref() else { continue };
        text.push_str(std::str::from_utf8(data).unwrap());
        // Events end with a blank line.
        while let Some(end) = text.find("\n\n") {
            let event: String = text.drain(..end + 2).collect();
            let field = |name: &str| {
                event
                    .lines()
                    .find_map(|l| l.strip_prefix(&format!("{name}:")))
                    .map(|v| v.trim().to_string())
            };
            if let (Some(id), Some(name), Some(data)) = (field("id"), field("event"), field("data")) {
                got.push((id.parse().unwrap(), name, serde_json::from_str(&data).unwrap()));
            }
        }
    }
    got
}

async fn open_events(state: &AppState, query: &str, last_event_id: Option<i64>) -> axum::body::Body {
    use tower::ServiceExt;
    let mut request = axum::http::Request::get(format!("/sites/stepped-bridge/events{query}"));
    if let Some(id) = last_event_id {
        request = request.header("last-event-id", id.to_string());
    }
    let response = gustlimit::service::app(state.clone())
        .oneshot(request.body(axum::body::Body::empty()).unwrap())
        .await
        .unwrap();
    assert_eq!(response.status(), 200);
    assert_eq!(response.headers()["content-type"], "text/event-stream");
    // Passed through a buffering proxy (nginx) as each event comes.
    assert_eq!(response.headers()["x-accel-buffering"], "no");
    response.into_body()
}

/// Readings that change the postings: a calm half hour (a strict start that settles), a storm,
/// calm again; `offset_s` before now.
fn storm_body(offset_s: i64) -> String {
    let readings: Vec<String> = (0..40)
        .map(|i| {
            let gust = if (25..30).contains(&i) { 33.0 } else { 8.0 };
            format!(
                r#"{{"time":"{}","gust_ms":{gust},"direction_from_deg":150}}"#,
                now_rfc3339(-offset_s + 60 * i)
            )
        })
        .collect();
    format!(r#"{{"readings":[{}]}}"#, readings.join(","))
}

#[tokio::test]
async fn the_live_stream_sends_each_log_row_and_a_resumed_one_misses_none() {
    let db = TempDb::new("events");
    let state = service(&db, ReadAccess::Open);
    let [(ingest_key, _), _] = keys();
    // A stream from now on, open before the readings.
    let mut live = open_events(&state, "", None).await;
    let r = post_readings(&state, Some(&ingest_key), &storm_body(3 * 3600)).await;
    assert_eq!(r.status.as_u16(), 200, "{}", r.text());
    let logged: Vec<i64> = r.json()["logged"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["id"].as_i64().unwrap())
        .collect();
    assert!(logged.len() >= 4, "{}", r.text());
    let sent = events_of(&mut live, logged.len()).await;
    assert_eq!(
        sent.iter().map(|e| e.0).collect::<Vec<_>>(),
        logged,
        "every row, in the order written"
    );
    assert!(
        sent.iter()
            .all(|(_, name, data)| name == "change" && data["kind"] == "change")
    );
    // A client that saw the first row reconnects with Last-Event-ID: the rest, none missed.
    let mut resumed = open_events(&state, "", Some(logged[0])).await;
    let rest = events_of(&mut resumed, logged.len() - 1).await;
    assert_eq!(rest.iter().map(|e| e.0).collect::<Vec<_>>(), logged[1..]);
    // ?after=0 replays the whole log; a row written after the replay follows it.
    let mut replay = open_events(&state, "?after=0", None).await;
    let all = events_of(&mut replay, logged.len()).await;
    assert_eq!(all.iter().map(|e| e.0).collect::<Vec<_>>(), logged);
    let more = post_readings(&state, Some(&ingest_key), &storm_body(3600)).await;
    let next: Vec<i64> = more.json()["logged"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["id"].as_i64().unwrap())
        .collect();
    assert!(!next.is_empty(), "{}", more.text());
    let after = events_of(&mut replay, next.len()).await;
    assert_eq!(after.iter().map(|e| e.0).collect::<Vec<_>>(), next);
    // A bad Last-Event-ID is a 400 naming it.
    let bad = send(
        &state,
        "GET",
        "/sites/stepped-bridge/events",
        &[("last-event-id", "yesterday")],
        "",
    )
    .await;
    assert_eq!(bad.status.as_u16(), 400);
    assert_eq!(bad.json()["field"], "last-event-id");
    // So is a bad `after`, or a negative one, rather than a stream from now on.
    for (query, field) in [("?after=abc", "after"), ("?after=-1", "after"), ("?after=1.5", "after")] {
        let bad = send(&state, "GET", &format!("/sites/stepped-bridge/events{query}"), &[], "").await;
        assert_eq!(bad.status.as_u16(), 400, "{query}");
        assert_eq!(bad.json()["field"], field, "{query}: {}", bad.text());
        assert!(
            bad.json()["allowed"].as_str().unwrap().contains("0 or more"),
            "{}",
            bad.text()
        );
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_live_stream_outlives_the_idle_timeout_of_a_real_connection() {
    // Through the service's own connection handling: a stream sends nothing between events,
    // and the idle timer (here 1 s) must not close it.
    use tokio::io::{AsyncReadExt, AsyncWriteExt};
    let db = TempDb::new("idle");
    let mut c = config().clone();
    c.auth.keys = keys().into_iter().map(|(_, k)| k).collect();
    c.server.keep_alive_idle_s = 1.0;
    c.server.readiness_grace_s = 0.0;
    c.store.path = db.path().to_string_lossy().into_owned();
    let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
    let addr = listener.local_addr().unwrap();
    let (stop, stopped) = tokio::sync::oneshot::channel::<()>();
    tokio::spawn(gustlimit::service::serve_with(c, listener, async move {
        let _ = stopped.await;
    }));
    let mut stream = tokio::net::TcpStream::connect(addr).await.unwrap();
    stream
        .write_all(b"GET /sites/stepped-bridge/events HTTP/1.1\r\nHost: t\r\n\r\n")
        .await
        .unwrap();
    let mut head = vec![0u8; 4096];
    let n = stream.read(&mut head).await.unwrap();
    assert!(
        String::from_utf8_lossy(&head[..n]).starts_with("HTTP/1.1 200"),
        "{}",
        String::from_utf8_lossy(&head[..n])
    );
    tokio::time::sleep(std::time::Duration::from_secs(3)).await;
    // Three idle timeouts later, a reading posted on another connection reaches the stream.
    let [(ingest_key, _), _] = keys();
    let body = storm_body(3 * 3600);
    let mut post = tokio::net::TcpStream::connect(addr).await.unwrap();
    post.write_all(
        format!(
            "POST /sites/stepped-bridge/readings HTTP/1.1\r\nHost: t\r\nauthorization: Bearer {ingest_key}\r\ncontent-type: application/json\r\ncontent-length: {}\r\nconnection: close\r\n\r\n{body}",
            body.len()
        )
        .as_bytes(),
    )
    .await
    .unwrap();
    let mut answer = String::new();
    post.read_to_string(&mut answer).await.unwrap();
    assert!(answer.starts_with("HTTP/1.1 200"), "{answer}");
    let mut got = String::new();
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(20);
    while !got.contains("event: change") {
        let left = deadline.saturating_duration_since(std::time::Instant::now());
        let n = tokio::time::timeout(left, stream.read(&mut head))
            .await
            .expect("an event within 20 s")
            .unwrap();
        assert!(n > 0, "the stream was closed: {got}");
        got.push_str(&String::from_utf8_lossy(&head[..n]));
    }
    let _ = stop.send(());
}

// Tables computed once.

#[test]
fn a_site_s_table_exposure_and_audit_are_kept_and_a_restart_loads_them_instead_of_computing() {
    let db = TempDb::new("computed");
    let ctx = ctx();
    let files = |text: String| [("policied.toml".to_string(), text)];
    let first = Sites::from_files(files(policied_bridge()), &ctx).unwrap();
    let first = first.get("policied-bridge").unwrap();
    let prepared = first.prepare(&ctx, Some(&db.open())).unwrap();
    assert_eq!(
        prepared,
        Prepared {
            loaded: 0,
            computed: 3,
            not_kept: None
        }
    );
    // A restart, or another replica: new sites from the same file, on the same database. They
    // are ready from the store alone, and what they load is what was computed, to the bit.
    let second = Sites::from_files(files(policied_bridge()), &ctx).unwrap();
    let second = second.get("policied-bridge").unwrap();
    assert!(second.not_ready().is_some());
    assert_eq!(second.load_stored(&db.open()).unwrap(), 3);
    assert!(second.not_ready().is_none(), "ready without computing");
    assert_eq!(*second.table().unwrap(), *first.table().unwrap());
    assert_eq!(*second.exposure().unwrap(), *first.exposure().unwrap());
    assert_eq!(*second.audit().unwrap().unwrap(), *first.audit().unwrap().unwrap());
    assert_eq!(
        second.prepare(&ctx, Some(&db.open())).unwrap(),
        Prepared {
            loaded: 0,
            computed: 0,
            not_kept: None
        }
    );
    // A file changed in anything the table depends on (here a margin) loads nothing of it.
    let changed = policied_bridge().replace("speed_margin_kmh = 5.0", "speed_margin_kmh = 10.0");
    let changed = Sites::from_files(files(changed), &ctx).unwrap();
    let changed = changed.get("policied-bridge").unwrap();
    assert_ne!(changed.stored_identity(), first.stored_identity());
    assert_eq!(changed.load_stored(&db.open()).unwrap(), 0);
    assert!(changed.table().is_err());
}

#[test]
fn a_kept_value_that_is_not_the_site_s_is_computed_instead_and_the_first_kept_stays() {
    let db = TempDb::new("foreign");
    let store = db.open();
    let ctx = ctx();
    let computed = site("stepped-bridge");
    let identity = computed.stored_identity().expect("the test binary can be read");
    let table = serde_json::to_value(&*computed.table().unwrap()).unwrap();
    // A table with a class too few, and text that is no table, under the site's identity.
    let mut short = table.clone();
    short["classes"].as_array_mut().unwrap().pop();
    for (kind, value) in [
        (ComputedKind::Table, short.to_string()),
        (ComputedKind::Exposure, "{}".to_string()),
    ] {
        store
            .keep_computed(&Computed {
                identity: identity.clone(),
                kind,
                site: "stepped-bridge".into(),
                value,
                recorded_s: 0.0,
            })
            .unwrap();
    }
    let fresh = Sites::from_files([("stepped.toml".to_string(), stepped_bridge())], &ctx).unwrap();
    let fresh = fresh.get("stepped-bridge").unwrap();
    assert_eq!(fresh.load_stored(&store).unwrap(), 0);
    assert!(fresh.table().is_err() && fresh.exposure().is_err());
    // The first value kept under an identity stays: the whole table kept after it is not.
    store
        .keep_computed(&Computed {
            identity: identity.clone(),
            kind: ComputedKind::Table,
            site: "stepped-bridge".into(),
            value: table.to_string(),
            recorded_s: 1.0,
        })
        .unwrap();
    assert_eq!(
        store.computed(&identity, ComputedKind::Table).unwrap(),
        Some(short.to_string())
    );
    // What an older build kept goes once a newer one keeps, 30 days on; a recent one stays (a
    // rollback finds it).
    let now_s = 1_800_000_000.0;
    let day_s = 86_400.0;
    for (old, recorded_s) in [
        ("build-of-last-year", now_s - 365.0 * day_s),
        ("build-of-yesterday", now_s - day_s),
    ] {
        store
            .keep_computed(&Computed {
                identity: old.into(),
                kind: ComputedKind::Table,
                site: "stepped-bridge".into(),
                value: table.to_string(),
                recorded_s,
            })
            .unwrap();
    }
    store
        .keep_computed(&Computed {
            identity: "build-of-today".into(),
            kind: ComputedKind::Table,
            site: "stepped-bridge".into(),
            value: table.to_string(),
            recorded_s: now_s,
        })
        .unwrap();
    let kept = |identity: &str| store.computed(identity, ComputedKind::Table).unwrap().is_some();
    assert!(!kept("build-of-last-year") && kept("build-of-yesterday") && kept("build-of-today"));
}

#[tokio::test]
async fn a_warm_store_makes_a_new_replica_ready_at_once_and_a_cold_one_computes() {
    let fresh_state = |db: &TempDb| {
        let mut c = config().clone();
        let files = [
            ("triggered.toml".to_string(), TRIGGERED_BRIDGE.to_string()),
            ("stepped.toml".to_string(), stepped_bridge()),
        ];
        c.site_list = Arc::new(Sites::from_files(files, &c.context()).unwrap());
        AppState::new(c).with_store(Arc::new(db.open()))
    };
    let warm = TempDb::new("warm");
    for site in config().site_list.iter() {
        site.keep_stored(&warm.open()).unwrap();
    }
    for (db, want) in [(&warm, 200), (&TempDb::new("cold"), 503)] {
        let state = fresh_state(db);
        let tables =
            gustlimit::service::spawn_site_tables(state.sites.clone(), state.ctx.clone(), state.store.clone(), 1);
        let ready = send(&state, "GET", "/readyz", &[], "").await;
        assert_eq!(ready.status.as_u16(), want, "{}", ready.text());
        if want == 503 {
            assert_eq!(ready.json()["type"], "urn:gustlimit:problem:table-not-ready");
        }
        state.sites.cancel_all();
        tables.join().unwrap();
    }
}

// The service as a process.

/// The release binary serving `sites_dir`'s sites with `db`'s store and the keys of [`keys`],
/// its log to `log`, once `/readyz` answers.
fn spawn_service(port: u16, sites_dir: &std::path::Path, db: &TempDb, log: &std::path::Path) -> std::process::Child {
    let keys: Vec<String> = keys()
        .iter()
        .map(|(_, k)| {
            let role = if k.role == Role::Ingest { "ingest" } else { "read" };
            format!(r#"{{name="{}",role="{role}",sha256="{}"}}"#, k.name, k.sha256)
        })
        .collect();
    let child = std::process::Command::new(env!("CARGO_BIN_EXE_gustlimit"))
        .arg("serve")
        .env("GUSTLIMIT_SERVER__BIND", "127.0.0.1")
        .env("GUSTLIMIT_SERVER__PORT", port.to_string())
        .env("GUSTLIMIT_SITES__DIR", sites_dir)
        .env("GUSTLIMIT_STORE__PATH", db.path())
        .env("GUSTLIMIT_AUTH__KEYS", format!("[{}]", keys.join(",")))
        .env("GUSTLIMIT_LOG__LEVEL", "debug")
        .env_remove("RUST_LOG")
        .stdout(std::fs::File::create(log).unwrap())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let started = std::time::Instant::now();
    while http(port, "GET", "/readyz", "", None).map(|(s, _)| s) != Some(200) {
        assert!(
            started.elapsed() < std::time::Duration::from_secs(120),
            "the service was not ready"
        );
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    child
}

/// One HTTP/1.1 exchange on a new connection: the status and the body, or none when the
/// connection failed.
fn http(port: u16, method: &str, path: &str, body: &str, key: Option<&str>) -> Option<(u16, String)> {
    use std::io::{Read, Write};
    let mut s = std::net::TcpStream::connect(("127.0.0.1", port)).ok()?;
    s.set_read_timeout(Some(std::time::Duration::from_secs(30))).ok()?;
    let auth = key
        .map(|k| format!("authorization: Bearer {k}\r\n"))
        .unwrap_or_default();
    write!(
        s,
        "{method} {path} HTTP/1.1\r\nHost: t\r\n{auth}content-type: application/json\r\ncontent-length: {}\r\nconnection: close\r\n\r\n{body}",
        body.len()
    )
    .ok()?;
    let mut text = String::new();
    s.read_to_string(&mut text).ok()?;
    let status = text.get(9..12)?.parse().ok()?;
    let body = text
        .split_once("\r\n\r\n")
        .map(|(_, b)| b.to_string())
        .unwrap_or_default();
    Some((status, body))
}

fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

#[test]
fn a_service_killed_mid_batch_loses_and_doubles_nothing_and_no_key_reaches_its_log() {
    let db = TempDb::new("kill");
    let sites = db.0.join("sites");
    std::fs::create_dir_all(&sites).unwrap();
    std::fs::write(sites.join("stepped.toml"), stepped_bridge()).unwrap();
    let port = free_port();
    let log = db.0.join("service.log");
    let [(ingest_key, ingest), (read_key, read)] = keys();
    let mut child = spawn_service(port, &sites, &db, &log);
    // Its table and exposure, computed at this first start, are in the store once it says so
    // (twice: after the table, after the exposure).
    let started = std::time::Instant::now();
    while std::fs::read_to_string(&log)
        .unwrap()
        .matches("kept in the store")
        .count()
        < 2
    {
        assert!(
            started.elapsed() < std::time::Duration::from_secs(60),
            "the table was not kept"
        );
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    // Batches of 50 readings a minute apart, ending an hour ago, posted one after another
    // from another thread; the service is killed (SIGKILL) while they arrive.
    const MAX_BATCHES: i64 = 2000;
    let base = jiff::Timestamp::now().as_second() - 3600 - 60 * 50 * MAX_BATCHES;
    let body_of = move |k: i64| {
        let readings: Vec<String> = (0..50)
            .map(|i| {
                let n = k * 50 + i;
                let gust = if n % 97 < 10 { 31.0 } else { 9.0 };
                format!(
                    r#"{{"time":"{}","gust_ms":{gust},"direction_from_deg":150}}"#,
                    rfc3339(base + 60 * n)
                )
            })
            .collect();
        format!(r#"{{"readings":[{}]}}"#, readings.join(","))
    };
    let poster = {
        let key = ingest_key.clone();
        std::thread::spawn(move || {
            let mut answered = 0;
            for k in 0..MAX_BATCHES {
                match http(port, "POST", "/sites/stepped-bridge/readings", &body_of(k), Some(&key)) {
                    Some((200, _)) => answered += 1,
                    _ => break,
                }
            }
            answered
        })
    };
    std::thread::sleep(std::time::Duration::from_millis(300));
    child.kill().unwrap();
    child.wait().unwrap();
    let answered = poster.join().unwrap();
    assert!(
        (1..MAX_BATCHES).contains(&answered),
        "the kill came mid-stream: {answered} answered"
    );
    // Restarted on the same file: every answered batch is kept whole, and at most the one in
    // flight besides (kept whole or not at all, never in part).
    let mut child = spawn_service(port, &sites, &db, &log);
    let store = db.open();
    let kept_count = {
        let mut w = store.writer("stepped-bridge").unwrap();
        let n = w.readings_after(None).unwrap().len();
        drop(w);
        n
    };
    let kept_batches = kept_count as i64 / 50;
    assert!(
        kept_count % 50 == 0 && (answered..=answered + 1).contains(&kept_batches),
        "{kept_count} kept, {answered} batches answered"
    );
    // Every batch again and the one in flight, as a client retrying after the crash: nothing
    // doubles, the rest is taken.
    for k in 0..=answered {
        let (status, body) = http(
            port,
            "POST",
            "/sites/stepped-bridge/readings",
            &body_of(k),
            Some(&ingest_key),
        )
        .unwrap();
        assert_eq!(status, 200, "{body}");
    }
    let site = site("stepped-bridge");
    let all: Vec<Sent> = (0..(answered + 1) * 50)
        .map(|n| Sent {
            time_s: base + 60 * n,
            gust_ms: if n % 97 < 10 { 31.0 } else { 9.0 },
            from_deg: 150.0,
        })
        .collect();
    let now_s = jiff::Timestamp::now().as_second() as f64;
    assert_eq!(
        kept(&site, &store, now_s),
        folded(&site, &all),
        "the postings and the log of every reading once"
    );
    // The refusals of a wrong and a read-only key, then the log: names, never keys or digests.
    assert_eq!(
        http(
            port,
            "POST",
            "/sites/stepped-bridge/readings",
            &body_of(0),
            Some("a-wrong-key-of-forty-characters-0000000")
        )
        .unwrap()
        .0,
        401
    );
    assert_eq!(
        http(
            port,
            "POST",
            "/sites/stepped-bridge/readings",
            &body_of(0),
            Some(&read_key)
        )
        .unwrap()
        .0,
        403
    );
    child.kill().unwrap();
    child.wait().unwrap();
    let text = std::fs::read_to_string(&log).unwrap();
    assert!(
        text.contains("readings in") && text.contains(&ingest.name),
        "the log names the key: {}",
        &text[..text.len().min(2000)]
    );
    for secret in [&ingest_key, &read_key, &ingest.sha256, &read.sha256] {
        assert!(!text.contains(secret.as_str()), "a key or its digest reached the log");
    }
    // The restart loaded the table the first start computed, and computed nothing.
    assert!(
        text.contains("loaded from the store") && !text.contains("kept in the store"),
        "{text}"
    );
}
