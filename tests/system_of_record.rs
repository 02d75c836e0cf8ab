//! The system of record (`POST /sites/{name}/readings`, `GET …/postings`, `…/changes`,
//! `…/events`) against a real SQLite database in a temporary folder.
//!
//! The postings and the log are checked against the rule itself: a plain fold of
//! `model::operating::advance` over the same readings sorted by time, one call, no store, no
//! window. Whatever order, split and retries the readings arrive in, the store must give that
//! fold's postings and changes.

mod common;

use std::path::PathBuf;
use std::sync::{Arc, OnceLock};

use common::router::{Reply, send};
use gustlimit::api::Context;
use gustlimit::api::sites::{Keeping, ReadingBlock, ReadingsRequest, Site, Sites, ingest, postings_in_force};
use gustlimit::model::advisory::Posting;
use gustlimit::model::operating::{ChangeRule, Reading, State, Window, advance, deck_angle_deg};
use gustlimit::service::AppState;
use gustlimit::service::config::{ApiKey, Config, ReadAccess, Role};
use gustlimit::store::Store;
use gustlimit::store::sqlite::SqliteStore;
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

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, .. ProptestConfig::default() })]

    /// Two writers (two connections to one database, as two replicas) taking the same readings
    /// in batches, out of time order within the window, with retries: the postings and the
    /// standing changes are the rule's over the readings in time order, and every reading is
    /// kept once.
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
        let now_s = (readings.last().unwrap().time_s + 60) as f64;
        let mut taken = 0;
        for (to_a, batch_readings) in deliveries(&readings, &how, late_s) {
            let store: &dyn Store = if to_a { &a } else { &b };
            let (answer, _) = ingest(&site, keeping(store, late_s, now_s), &batch(&batch_readings), &ctx()).unwrap();
            prop_assert!(answer.refused.is_empty(), "{:?}", answer.refused);
            taken += answer.taken;
        }
        prop_assert_eq!(taken, readings.len(), "each reading kept once");
        let expected = folded(&site, &readings);
        prop_assert_eq!(kept(&site, &a, now_s), expected.clone());
        prop_assert_eq!(kept(&site, &b, now_s), expected);
    }
}

#[test]
fn a_retry_adds_nothing_and_a_reopened_store_gives_the_same_postings() {
    let site = site("stepped-bridge");
    let db = TempDb::new("retry");
    // Calm (settled after the strict start's 20 minutes), a storm, calm again.
    let readings: Vec<Sent> = (0..40)
        .map(|i| Sent {
            time_s: T0_S + 120 * i,
            gust_ms: if (20..24).contains(&i) { 31.0 } else { 12.0 },
            from_deg: 150.0,
        })
        .collect();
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
    let storm: Vec<Sent> = (0..26)
        .map(|i| Sent {
            time_s: T0_S + 60 * i,
            gust_ms: 33.0,
            from_deg: 150.0,
        })
        .collect();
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
    let calm: Vec<Sent> = (0..40)
        .map(|i| Sent {
            time_s: T0_S + 60 * i,
            gust_ms: 5.0,
            from_deg: 150.0,
        })
        .collect();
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
