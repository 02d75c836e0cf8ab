//! The site routes through the router: what a control room's client sees, and every refusal
//! with its status, problem type and field.

use crate::common;

use common::router::{Reply, post_json, send};
use gustlimit::service::AppState;
use gustlimit::service::config::Config;
use serde_json::{Value, json};

const POSTINGS: &str = "/sites/example-bridge/postings";
const REPLAY: &str = "/sites/example-bridge/replay";

fn state() -> AppState {
    common::router::ready_state()
}

fn problem(reply: &Reply, status: u16, kind: &str, field: &str) {
    assert_eq!(reply.status.as_u16(), status, "{}", reply.text());
    let p = reply.json();
    assert_eq!(p["type"], format!("urn:gustlimit:problem:{kind}"), "{p}");
    assert_eq!(p["field"], field, "{p}");
}

fn reading(time: &str, gust: f64) -> Value {
    json!({"time": time, "gust_ms": gust, "direction_from_deg": 330})
}

/// The state a calm feed from `direction_from_deg` reaches by 10:00 on 2026-01-10: a reading of
/// 0 m/s a minute from 09:39, long enough (the site's 20-minute hold) for a new state, which
/// starts at the strictest posting, to settle.
async fn calm_state(s: &AppState, direction_from_deg: f64) -> String {
    let readings: Vec<Value> = (39..=60)
        .map(|m| {
            let time = if m == 60 {
                "2026-01-10T10:00:00Z".to_string()
            } else {
                format!("2026-01-10T09:{m:02}:00Z")
            };
            json!({"time": time, "gust_ms": 0.0, "direction_from_deg": direction_from_deg})
        })
        .collect();
    let reply = post_json(s, POSTINGS, &json!({"readings": readings}).to_string()).await;
    assert!(reply.status.is_success(), "{}", reply.text());
    assert_eq!(reply.json()["settling"], false, "{}", reply.text());
    reply.json()["state"].as_str().unwrap().to_string()
}

#[tokio::test]
async fn sites_are_listed_with_the_example_marked() {
    let reply = send(&state(), "GET", "/sites", &[], "").await;
    assert!(reply.status.is_success());
    let sites = reply.json()["sites"].as_array().unwrap().clone();
    let names: Vec<&str> = sites.iter().map(|s| s["site"]["name"].as_str().unwrap()).collect();
    assert_eq!(
        names,
        [
            "example-bridge",
            "incheon-bridge",
            "queensferry-crossing",
            "severn-bridge"
        ]
    );
    assert_eq!(sites[0]["site"]["example"], true);
    // The two published rules are real bridges' policies, not examples, and are audited.
    for s in &sites[1..] {
        assert_eq!(s["site"]["example"], false);
        assert!(!s["site"]["policy"]["source"].as_str().unwrap().is_empty());
        assert_eq!(s["audit_status"], "ready");
    }
    assert!(sites[0]["site"].get("policy").is_none());
}

#[tokio::test]
async fn a_policy_s_audit_answers_json_svg_and_csv_and_a_site_without_one_is_a_404() {
    let s = state();
    let route = "/sites/queensferry-crossing/audit";
    let json = send(&s, "GET", route, &[], "").await;
    assert!(json.status.is_success(), "{}", json.text());
    let a = json.json();
    let cells = a["cells"].as_array().unwrap();
    // 2 bands × 2 classes, each with a verdict; the counts add up.
    assert_eq!(cells.len(), 4);
    let counted: u64 = ["unsafe_cells", "safe_cells", "stricter_cells"]
        .iter()
        .map(|k| a[k].as_u64().unwrap())
        .sum();
    assert_eq!(counted, 4);
    let svg = send(&s, "GET", &format!("{route}?format=svg"), &[], "").await;
    assert_eq!(svg.content_type(), "image/svg+xml");
    let text = svg.text();
    assert!(
        text.starts_with("<svg") && text.contains("queensferry-crossing"),
        "{text:.200}"
    );
    // One coloured cell per band and class, and the legend's three.
    assert_eq!(text.matches("<rect x=").count(), 4 + 3);
    let csv = send(&s, "GET", &format!("{route}?format=csv"), &[], "").await;
    let lines: Vec<String> = csv.text().lines().map(String::from).collect();
    assert_eq!(lines.len(), 1 + 4);
    assert!(
        lines[0].starts_with("reading_above_mph,reading_up_to_mph,"),
        "{}",
        lines[0]
    );
    let none = send(&s, "GET", "/sites/example-bridge/audit", &[], "").await;
    problem(&none, 404, "no-such-policy", "name");
    assert_eq!(
        none.json()["allowed"],
        "incheon-bridge, queensferry-crossing, severn-bridge"
    );
    let unknown = send(&s, "GET", "/sites/nowhere/audit", &[], "").await;
    problem(&unknown, 404, "no-such-site", "name");
}

#[tokio::test]
async fn an_unknown_site_is_a_404_naming_the_sites() {
    let reply = post_json(&state(), "/sites/nowhere/postings", r#"{"readings": []}"#).await;
    problem(&reply, 404, "no-such-site", "name");
    assert_eq!(
        reply.json()["allowed"],
        "example-bridge, incheon-bridge, queensferry-crossing, severn-bridge"
    );
}

#[tokio::test]
async fn live_calls_pass_the_state_along_and_conflicts_are_409() {
    let s = state();
    let calm = calm_state(&s, 330.0).await;
    assert!(calm.starts_with("v3."));
    let first = post_json(
        &s,
        POSTINGS,
        &json!({"state": calm, "readings": [reading("2026-01-10T10:01:00Z", 18.0)]}).to_string(),
    )
    .await;
    assert!(first.status.is_success(), "{}", first.text());
    assert_eq!(first.json()["changes"].as_array().unwrap().len(), 3, "{}", first.text());
    let token = first.json()["state"].as_str().unwrap().to_string();
    // The next call with the state: a clear reading five minutes later holds (the hold is 20 min).
    let next = post_json(
        &s,
        POSTINGS,
        &json!({"state": token, "readings": [reading("2026-01-10T10:06:00Z", 3.0)]}).to_string(),
    )
    .await;
    assert!(next.status.is_success());
    assert_eq!(next.json()["postings"], first.json()["postings"]);
    assert_eq!(next.json()["changes"], json!([]));
    // A reading older than the state's last.
    let old = post_json(
        &s,
        POSTINGS,
        &json!({"state": token, "readings": [reading("2026-01-10T09:59:00Z", 3.0)]}).to_string(),
    )
    .await;
    problem(&old, 409, "state-conflict", "readings[0].time");
    // A state this service did not issue (tests/site_state_tokens.rs alters genuine ones), or
    // of the previous versions: not taken, with one message, and the call starts strict.
    let tag = "00".repeat(32);
    let mut messages = std::collections::BTreeSet::new();
    for forged in [
        "v3.7b7d",
        "v3.",
        &format!("v3.7b7d.{tag}"),
        &format!("v3..{tag}"),
        "v2.7b7d",
        "v1.7b7d",
    ] {
        let reply = post_json(
            &s,
            POSTINGS,
            &json!({"state": forged, "readings": [reading("2026-01-10T10:01:00Z", 3.0)]}).to_string(),
        )
        .await;
        assert!(reply.status.is_success(), "{forged}: {}", reply.text());
        let answer = reply.json();
        assert_eq!(answer["settling"], true);
        for p in answer["postings"].as_array().unwrap() {
            assert_eq!(p["posting"]["status"], "closed", "{forged}: {answer}");
        }
        messages.insert(answer["state_refused"].as_str().unwrap().to_string());
    }
    assert_eq!(messages.len(), 1, "{messages:?}");
    // Longer than any token the service issues: refused as the schema says.
    let long = "v3.".to_string() + &"0".repeat(40_000);
    let reply = post_json(&s, POSTINGS, &json!({"state": long, "readings": []}).to_string()).await;
    problem(&reply, 422, "invalid-field", "state");
}

#[tokio::test]
async fn bad_readings_are_refused_naming_the_field() {
    let s = state();
    for (body, field) in [
        (
            json!({"readings": [{"time": "2025-02-29T00:00:00Z", "gust_ms": 5, "direction_from_deg": 0}]}),
            "readings[0].time",
        ),
        (
            json!({"readings": [{"time": "yesterday", "gust_ms": 5, "direction_from_deg": 0}]}),
            "readings[0].time",
        ),
        (
            json!({"readings": [{"time": "2026-01-01T00:00:00Z", "gust_ms": 101, "direction_from_deg": 0}]}),
            "readings[0].gust_ms",
        ),
        (
            json!({"readings": [{"time": "2026-01-01T00:00:00Z", "mean_ms": 5, "direction_from_deg": 361}]}),
            "readings[0].direction_from_deg",
        ),
        (
            json!({"readings": [{"time": "2026-01-01T00:00:00Z", "gust_ms": 5, "mean_ms": 5, "direction_from_deg": 0}]}),
            "readings[0].gust_ms",
        ),
    ] {
        let reply = post_json(&s, POSTINGS, &body.to_string()).await;
        problem(&reply, 422, "invalid-field", field);
    }
    // Not JSON's media type.
    let reply = send(&s, "POST", POSTINGS, &[("content-type", "text/csv")], "time,gust_ms\n").await;
    assert_eq!(reply.status.as_u16(), 415);
}

#[tokio::test]
async fn the_readings_of_a_request_are_bounded_by_the_configured_limit() {
    let mut config = Config::default();
    config.limits.max_readings_per_request = 3;
    let s = AppState::new(config);
    let readings: Vec<Value> = (0..4)
        .map(|i| reading(&format!("2026-01-10T10:0{i}:00Z"), 5.0))
        .collect();
    let reply = post_json(&s, POSTINGS, &json!({"readings": readings}).to_string()).await;
    problem(&reply, 422, "invalid-field", "readings");
    assert!(
        reply.json()["allowed"]
            .as_str()
            .unwrap()
            .contains("limits.max_readings_per_request")
    );
    let csv: String = std::iter::once("time,gust_ms,direction_from_deg\n".to_string())
        .chain((0..4).map(|i| format!("2026-01-10T10:0{i}:00Z,5,330\n")))
        .collect();
    let reply = send(&s, "POST", REPLAY, &[("content-type", "text/csv")], &csv).await;
    problem(&reply, 422, "invalid-field", "csv");
    assert!(
        reply.json()["allowed"]
            .as_str()
            .unwrap()
            .contains("limits.max_readings_per_request")
    );
}

#[tokio::test]
async fn a_replay_answers_json_svg_and_csv() {
    let s = state();
    // A record starts strict: five calm readings 5 minutes apart settle it after 20 minutes.
    let csv = "time,gust_ms,direction_from_deg\n2026-01-10T09:40:00Z,5,330\n2026-01-10T09:45:00Z,5,330\n2026-01-10T09:50:00Z,5,330\n2026-01-10T09:55:00Z,5,330\n2026-01-10T10:00:00Z,5,330\n2026-01-10T10:05:00Z,18,330\n2026-01-10T10:10:00Z,27,330\n";
    let headers = [("content-type", "text/csv")];
    let json_reply = send(&s, "POST", REPLAY, &headers, csv).await;
    assert!(json_reply.status.is_success(), "{}", json_reply.text());
    let answer = json_reply.json();
    assert_eq!(answer["readings"], 7);
    let changes = answer["changes"].as_array().unwrap();
    // Three classes settle at 10:00, tighten at 10:05 and again at 10:10 (27 m/s is the 30 m/s
    // band).
    assert_eq!(changes.len(), 9, "{answer}");
    for (i, time) in ["10:00", "10:05", "10:10"].iter().enumerate() {
        for c in &changes[3 * i..3 * i + 3] {
            assert_eq!(c["time"], format!("2026-01-10T{time}:00Z"));
        }
    }
    let svg = send(&s, "POST", &format!("{REPLAY}?format=svg"), &headers, csv).await;
    assert!(svg.content_type().starts_with("image/svg+xml"));
    assert!(svg.text().contains("<svg"));
    let table = send(&s, "POST", &format!("{REPLAY}?format=csv"), &headers, csv).await;
    assert!(table.content_type().starts_with("text/csv"));
    let lines: Vec<String> = table.text().lines().map(String::from).collect();
    assert_eq!(lines[0], "class,time,time_s,from_kmh,to_kmh,gust_ms,direction_from_deg");
    assert_eq!(lines.len(), 1 + changes.len());
    // The same record as JSON readings gives the same answer.
    let readings: Vec<Value> = csv
        .lines()
        .skip(1)
        .map(|l| {
            let c: Vec<&str> = l.split(',').collect();
            json!({"time": c[0], "gust_ms": c[1].parse::<f64>().unwrap(), "direction_from_deg": 330})
        })
        .collect();
    let as_json = post_json(&s, REPLAY, &json!({"readings": readings}).to_string()).await;
    assert_eq!(as_json.json(), answer);
}

#[tokio::test]
async fn a_weibull_climate_gives_the_hours_its_distribution_puts_in_each_band() {
    // One sector straight across the deck (from 330°; the deck bears 60°), k = 2, c = 8 m/s:
    // the lorry is closed from the first band the table closes it in straight across (the last
    // sector) upward, 8,760 × exp(−(a/(G c))²) hours with `a` that band's bottom gust and G = 1.5;
    // and every hour is somewhere.
    let table = state().sites.get("example-bridge").unwrap().table().unwrap();
    let across = table.classes[0].last().unwrap();
    let first_closed = across
        .iter()
        .position(|p| p.status == gustlimit::model::advisory::LimitStatus::Closed)
        .unwrap_or(across.len());
    let a = if first_closed == 0 {
        0.0
    } else {
        table.band_tops_ms[first_closed - 1]
    };
    let body = json!({"sectors": [{"direction_from_deg": 330, "share": 1, "weibull_k": 2, "weibull_c_ms": 8}]});
    let reply = post_json(&state(), "/sites/example-bridge/climate", &body.to_string()).await;
    assert!(reply.status.is_success(), "{}", reply.text());
    let answer = reply.json();
    assert_eq!(answer["hysteresis_applied"], false);
    let hours = answer["hours"].as_array().unwrap();
    let lorry: Vec<&Value> = hours.iter().filter(|h| h["class"] == "lorry").collect();
    let total: f64 = lorry.iter().map(|h| h["hours_per_year"].as_f64().unwrap()).sum();
    assert!((total - 8760.0).abs() < 1e-6, "{total}");
    let closed = lorry.iter().find(|h| h["posting"]["status"] == "closed").unwrap()["hours_per_year"]
        .as_f64()
        .unwrap();
    let expected = 8760.0 * (-(a / 1.5 / 8.0f64).powi(2)).exp();
    assert!(
        (closed - expected).abs() < 1e-9 * expected.max(1.0),
        "{closed} vs {expected}"
    );
    // Shares are weights: two equal halves of the same sector give the same hours.
    let halves = json!({"sectors": [
        {"direction_from_deg": 330, "share": 0.3, "weibull_k": 2, "weibull_c_ms": 8},
        {"direction_from_deg": 150, "share": 0.3, "weibull_k": 2, "weibull_c_ms": 8}
    ]});
    let reply = post_json(&state(), "/sites/example-bridge/climate", &halves.to_string()).await;
    let closed_halves = reply.json()["hours"]
        .as_array()
        .unwrap()
        .iter()
        .find(|h| h["class"] == "lorry" && h["posting"]["status"] == "closed")
        .unwrap()["hours_per_year"]
        .as_f64()
        .unwrap();
    assert!((closed_halves - expected).abs() < 1e-9 * expected.max(1.0));
    // A shape out of its range is refused naming it.
    let bad = json!({"sectors": [{"direction_from_deg": 330, "share": 1, "weibull_k": 0.1, "weibull_c_ms": 8}]});
    let reply = post_json(&state(), "/sites/example-bridge/climate", &bad.to_string()).await;
    problem(&reply, 422, "invalid-field", "sectors[0].weibull_k");
}

/// The `http_requests_total` series of a service, without their counts.
async fn request_series(s: &AppState) -> Vec<String> {
    send(s, "GET", "/metrics", &[], "")
        .await
        .text()
        .lines()
        .filter(|l| l.starts_with("http_requests_total{"))
        .map(|l| l.rsplit_once(' ').unwrap().0.to_string())
        .collect()
}

#[tokio::test]
async fn random_site_names_add_no_metric_series() {
    let s = state();
    let first = post_json(&s, "/sites/stranger-0/postings", r#"{"readings": []}"#).await;
    assert_eq!(first.status.as_u16(), 404);
    let before = request_series(&s).await;
    for i in 1..=300 {
        post_json(&s, &format!("/sites/stranger-{i}/postings"), r#"{"readings": []}"#).await;
        post_json(&s, &format!("/sites/stranger-{i}/replay"), r#"{"readings": []}"#).await;
    }
    let after = request_series(&s).await;
    // Two series are new: the replay route's 404 and the first scrape of /metrics itself (a
    // request is counted once answered); the 600 names add none.
    assert_eq!(after.len(), before.len() + 2, "{before:?}\n{after:?}");
    assert!(after.iter().any(|l| l.contains("/sites/{name}/replay")), "{after:?}");
    assert!(after.iter().any(|l| l.contains("/metrics")), "{after:?}");
    assert!(!after.iter().any(|l| l.contains("stranger")), "{after:?}");
    assert!(after.iter().any(|l| l.contains("/sites/{name}/postings")), "{after:?}");
}

#[tokio::test]
async fn a_feed_gone_quiet_says_stale_and_holds() {
    let s = state();
    let first = post_json(
        &s,
        POSTINGS,
        &json!({"readings": [reading("2026-01-10T10:00:00Z", 27.0)]}).to_string(),
    )
    .await;
    let token = first.json()["state"].as_str().unwrap().to_string();
    let call = |as_of: &str| json!({"state": token, "readings": [], "as_of": as_of}).to_string();
    // 10 minutes without a reading: within the 15-minute stale time.
    let fresh = post_json(&s, POSTINGS, &call("2026-01-10T10:10:00Z")).await;
    assert_eq!(fresh.json()["stale"], false);
    // 20 minutes: stale, and the posting in force is held.
    let quiet = post_json(&s, POSTINGS, &call("2026-01-10T10:20:00Z")).await;
    assert_eq!(quiet.json()["stale"], true);
    assert_eq!(quiet.json()["postings"], first.json()["postings"]);
    // A call time before the last reading conflicts with the state.
    let before = post_json(&s, POSTINGS, &call("2026-01-10T09:00:00Z")).await;
    problem(&before, 409, "state-conflict", "as_of");
}

#[tokio::test]
async fn a_time_with_a_multi_byte_character_is_refused_naming_it_not_a_panic() {
    let s = state();
    let bad = "2026-12-15T16:40:00é1:00";
    let live = post_json(&s, POSTINGS, &json!({"readings": [reading(bad, 10.0)]}).to_string()).await;
    problem(&live, 422, "invalid-field", "readings[0].time");
    let as_of = post_json(&s, POSTINGS, &json!({"readings": [], "as_of": bad}).to_string()).await;
    problem(&as_of, 422, "invalid-field", "as_of");
    let json_replay = post_json(&s, REPLAY, &json!({"readings": [reading(bad, 10.0)]}).to_string()).await;
    problem(&json_replay, 422, "invalid-field", "readings[0].time");
    let csv = format!("time,gust_ms,direction_from_deg\n{bad},10,330\n");
    let csv_replay = send(&s, "POST", REPLAY, &[("content-type", "text/csv")], &csv).await;
    assert_eq!(csv_replay.status.as_u16(), 422, "{}", csv_replay.text());
    let metrics = s.metrics.render(s.gauges());
    assert!(
        metrics.contains("gustlimit_solver_panics_total 0"),
        "no solver panic counted"
    );
}

#[tokio::test]
async fn a_live_reading_dated_far_ahead_is_refused_and_later_real_ones_still_taken() {
    let s = state();
    let far = post_json(
        &s,
        POSTINGS,
        &json!({"readings": [reading("9999-12-31T23:59:59Z", 10.0)]}).to_string(),
    )
    .await;
    // Left out and named, not a refusal of the call: one bad reading refuses only itself.
    assert!(far.status.is_success(), "{}", far.text());
    let refused = &far.json()["refused"][0];
    assert_eq!(refused["field"], "readings[0].time");
    let message = refused["message"].as_str().unwrap();
    assert!(message.contains("limits.max_reading_ahead_s"), "{message}");
    // The number is short: 2.5e11 s, not 12 digits.
    assert!(message.contains("e11 s ahead"), "{message}");
    let as_of = post_json(
        &s,
        POSTINGS,
        &json!({"readings": [], "as_of": "9999-01-01T00:00:00Z"}).to_string(),
    )
    .await;
    problem(&as_of, 422, "time-ahead", "as_of");
    // A real reading of now is taken, and a replay of a record dated next year is not refused.
    let now = time::OffsetDateTime::now_utc()
        .format(&time::format_description::well_known::Rfc3339)
        .unwrap();
    let live = post_json(&s, POSTINGS, &json!({"readings": [reading(&now, 10.0)]}).to_string()).await;
    assert!(live.status.is_success(), "{}", live.text());
    let planned = post_json(
        &s,
        REPLAY,
        &json!({"readings": [reading("2031-01-10T10:00:00Z", 18.0)]}).to_string(),
    )
    .await;
    assert!(planned.status.is_success(), "{}", planned.text());
}

#[tokio::test]
async fn a_site_route_before_its_table_is_computed_answers_503_with_retry_after() {
    // A fresh configuration: nothing has computed its table.
    let s = AppState::new(Config::default());
    let reply = post_json(
        &s,
        POSTINGS,
        &json!({"readings": [reading("2026-01-10T10:00:00Z", 18.0)]}).to_string(),
    )
    .await;
    assert_eq!(reply.status.as_u16(), 503, "{}", reply.text());
    assert_eq!(reply.json()["type"], "urn:gustlimit:problem:table-not-ready");
    assert!(reply.header("retry-after").is_some());
    let listed = send(&s, "GET", "/sites", &[], "").await.json();
    assert_eq!(listed["sites"][0]["table_ready"], false);
    assert_eq!(listed["sites"][0]["table_status"], "computing");
    let ready = send(&s, "GET", "/readyz", &[], "").await;
    assert_eq!(ready.status.as_u16(), 503);
    // No solver work was done for the call.
    assert!(!s.sites.get("example-bridge").unwrap().is_warm());
    // A policy's audit before it is computed: the same 503, naming the audit.
    let audit = send(&s, "GET", "/sites/incheon-bridge/audit", &[], "").await;
    assert_eq!(audit.status.as_u16(), 503, "{}", audit.text());
    assert!(audit.header("retry-after").is_some());
    assert!(audit.json()["detail"].as_str().unwrap().contains("policy audit"));
    // Every table computed, the exposures and audits not yet: still not ready, naming the
    // first site's exposure; then the exposures, naming a policy's audit; then ready.
    for site in s.sites.iter() {
        site.compute(&s.ctx).unwrap();
    }
    let waiting = |detail: &'static str| {
        let s = &s;
        async move {
            let ready = send(s, "GET", "/readyz", &[], "").await;
            assert_eq!(ready.status.as_u16(), 503);
            let text = ready.json()["detail"].as_str().unwrap().to_string();
            assert!(text.contains(detail), "{text}");
        }
    };
    waiting("exposure").await;
    for site in s.sites.iter() {
        site.compute_exposure(&s.ctx).unwrap();
    }
    waiting("policy audit").await;
    for site in s.sites.iter() {
        site.compute_audit(&s.ctx).unwrap();
    }
    assert_eq!(send(&s, "GET", "/readyz", &[], "").await.status.as_u16(), 200);
}

#[tokio::test]
async fn a_site_s_table_is_what_a_live_call_posts_in_each_cell_after_a_calm_feed() {
    let s = state();
    let table = send(&s, "GET", "/sites/example-bridge/table", &[], "").await;
    assert!(table.status.is_success(), "{}", table.text());
    let t = table.json();
    let tops: Vec<f64> = t["band_tops_ms"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    let sectors = t["sectors_deg"].as_array().unwrap();
    assert_eq!(sectors.len(), 3);
    // A reading in the middle of each band and sector, after a calm feed from its direction,
    // posts the cell: the deck bears 60°, so a wind from `60° + 180° + angle` meets it at
    // `angle`.
    for (si, sector) in sectors.iter().enumerate() {
        let angle = (sector[0].as_f64().unwrap() + sector[1].as_f64().unwrap()) / 2.0;
        let direction = (60.0 + 180.0 + angle) % 360.0;
        let calm = calm_state(&s, direction).await;
        for (b, top) in tops.iter().enumerate() {
            let gust = (top + if b == 0 { 0.0 } else { tops[b - 1] }) / 2.0;
            let body = json!({"state": calm, "readings": [{"time": "2026-01-10T10:01:00Z", "gust_ms": gust,
                "direction_from_deg": direction}]});
            let live = post_json(&s, POSTINGS, &body.to_string()).await.json();
            for (c, class) in t["classes"].as_array().unwrap().iter().enumerate() {
                assert_eq!(
                    live["postings"][c]["posting"], class["postings"][si][b],
                    "{} in sector {si}, band {b}",
                    class["class"]
                );
            }
        }
    }
    let unknown = send(&s, "GET", "/sites/nowhere/table", &[], "").await;
    problem(&unknown, 404, "no-such-site", "name");
}

#[tokio::test]
async fn the_table_answers_json_only_and_climate_sectors_must_cut_the_circle() {
    let s = state();
    for format in ["svg", "csv"] {
        let reply = send(
            &s,
            "GET",
            &format!("/sites/example-bridge/table?format={format}"),
            &[],
            "",
        )
        .await;
        assert_eq!(reply.status.as_u16(), 406, "{format}: {}", reply.text());
    }
    // 36 sectors all from 0°: not a partition of the circle.
    let sector = json!({"direction_from_deg": 0, "share": 1, "weibull_k": 2, "weibull_c_ms": 8});
    let body = json!({"sectors": vec![sector; 36]});
    let reply = post_json(&s, "/sites/example-bridge/climate", &body.to_string()).await;
    problem(&reply, 422, "invalid-field", "sectors[1].direction_from_deg");
    // Four at 90° apart, in any order, are.
    let sectors: Vec<Value> = [270, 0, 180, 90]
        .iter()
        .map(|d| json!({"direction_from_deg": d, "share": 1, "weibull_k": 2, "weibull_c_ms": 8}))
        .collect();
    let reply = post_json(
        &s,
        "/sites/example-bridge/climate",
        &json!({"sectors": sectors}).to_string(),
    )
    .await;
    assert!(reply.status.is_success(), "{}", reply.text());
}

#[tokio::test]
async fn a_body_over_the_limit_is_a_413_naming_the_limit_before_its_readings_are_counted() {
    // 100,000 readings (the readings limit itself) are some 7 MB of JSON: the body limit
    // (256 KiB by default) answers first, and says which key bounds it.
    let s = state();
    let one = reading("2026-01-10T10:00:00Z", 5.0).to_string();
    let body = format!(r#"{{"readings": [{}]}}"#, vec![one.as_str(); 100_000].join(","));
    let reply = post_json(&s, POSTINGS, &body).await;
    problem(&reply, 413, "payload-too-large", "body");
    let allowed = reply.json()["allowed"].as_str().unwrap().to_string();
    assert!(allowed.contains("server.body_limit_bytes"), "{allowed}");
}

#[tokio::test]
async fn a_csv_record_s_errors_name_its_line_and_a_huge_number_is_written_short() {
    let s = state();
    let headers = [("content-type", "text/csv")];
    // A blank line before the bad row: the line is the file's, not the row's count.
    let csv = "time,gust_ms,direction_from_deg\n2026-01-10T10:00:00Z,5,330\n\n2026-01-10T25:00:00Z,5,330\n";
    let reply = send(&s, "POST", REPLAY, &headers, csv).await;
    problem(&reply, 422, "invalid-field", "csv line 4: time");
    let csv = "time,gust_ms,direction_from_deg\n2026-01-10T10:00:00Z,1e308,330\n";
    let reply = send(&s, "POST", REPLAY, &headers, csv).await;
    problem(&reply, 422, "invalid-field", "csv line 2: gust_ms");
    let detail = reply.json()["detail"].as_str().unwrap().to_string();
    assert!(detail.ends_with("1e308 is out of range"), "{detail}");
}
