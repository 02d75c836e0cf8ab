//! What a hostile stranger can make the service keep or repeat: metric label sets stay closed
//! whatever methods arrive, a client's request id is echoed only when short and of a safe
//! alphabet, and echoed values in errors are cut short.

use crate::common;

use axum::http::StatusCode;
use gustlimit::service::AppState;
use gustlimit::service::config::Config;
use serde_json::Value;

async fn send(
    state: &AppState,
    method: &str,
    uri: &str,
    headers: &[(&str, &str)],
    body: &str,
) -> (StatusCode, axum::http::HeaderMap, Vec<u8>) {
    let reply = common::router::send(state, method, uri, headers, body).await;
    (reply.status, reply.headers, reply.body)
}

/// A JSON POST.
async fn post_json(state: &AppState, uri: &str, body: &str) -> (StatusCode, axum::http::HeaderMap, Vec<u8>) {
    send(state, "POST", uri, &[("content-type", "application/json")], body).await
}

async fn metric_series(state: &AppState) -> Vec<String> {
    let (_, _, body) = send(state, "GET", "/metrics", &[], "").await;
    String::from_utf8(body)
        .unwrap()
        .lines()
        .filter(|l| l.starts_with("http_requests_total{"))
        // The series, without its count.
        .map(|l| l.rsplit_once(' ').unwrap().0.to_string())
        .collect()
}

#[tokio::test]
async fn random_methods_add_no_metric_series() {
    let s = AppState::new(Config::default());
    send(&s, "PROBE0", "/healthz", &[], "").await;
    send(&s, "GET", "/healthz", &[], "").await;
    let before = metric_series(&s).await;
    for i in 1..=500 {
        let method = format!("PROBE{i}{}", "X".repeat(i % 40));
        send(&s, &method, "/healthz", &[], "").await;
        send(&s, &method, &format!("/no-such-route-{i}"), &[], "").await;
    }
    let after = metric_series(&s).await;
    // The 500 strangers' methods and routes landed in series that existed after the first.
    send(&s, "PROBE0", "/no-such-route-0", &[], "").await;
    let with_unmatched = metric_series(&s).await;
    assert!(after.len() <= with_unmatched.len());
    assert!(
        with_unmatched.len() <= before.len() + 2,
        "{before:?}\n{with_unmatched:?}"
    );
    assert!(after.iter().any(|l| l.contains(r#"method="other""#)), "{after:?}");
    assert!(!after.iter().any(|l| l.contains("PROBE")), "{after:?}");
    assert!(!after.iter().any(|l| l.contains("no-such-route")), "{after:?}");
}

#[tokio::test]
async fn a_long_or_unsafe_request_id_is_replaced_and_a_safe_one_echoed() {
    let s = AppState::new(Config::default());
    let echoed = |h: &axum::http::HeaderMap| h["x-request-id"].to_str().unwrap().to_string();
    let (_, h, _) = send(&s, "GET", "/healthz", &[("x-request-id", "dashboard-42.a_b")], "").await;
    assert_eq!(echoed(&h), "dashboard-42.a_b");
    let long = "a".repeat(100_000);
    let mut fresh = Vec::new();
    for bad in [long.as_str(), "a} status=500", "a\"b", &"x".repeat(65)] {
        let (status, h, _) = send(&s, "GET", "/healthz", &[("x-request-id", bad)], "").await;
        assert_eq!(status, StatusCode::OK);
        let id = echoed(&h);
        assert_ne!(id, bad);
        assert!(!fresh.contains(&id), "a fresh id is never given twice: {id}");
        fresh.push(id.clone());
        // A fresh UUID.
        assert_eq!(id.len(), 36, "{id}");
        assert!(id.chars().all(|c| c.is_ascii_hexdigit() || c == '-'), "{id}");
    }
    // 64 characters of the safe alphabet are kept.
    let max = "b".repeat(64);
    let (_, h, _) = send(&s, "GET", "/healthz", &[("x-request-id", max.as_str())], "").await;
    assert_eq!(echoed(&h), max);
}

#[tokio::test]
async fn an_echoed_value_in_an_error_is_cut_short() {
    let s = AppState::new(Config::default());
    let name = "p".repeat(200_000);
    let body = format!(r#"{{"gust_speed_ms": 20, "vehicle": {{"preset": "{name}"}}}}"#);
    let (status, _, reply) = send(
        &s,
        "POST",
        "/accident-speed",
        &[("content-type", "application/json")],
        &body,
    )
    .await;
    assert_eq!(status, StatusCode::UNPROCESSABLE_ENTITY);
    assert!(reply.len() < 2_000, "{} bytes of error", reply.len());
    let v: Value = serde_json::from_slice(&reply).unwrap();
    assert_eq!(v["field"], "vehicle.preset");
    assert!(v["detail"].as_str().unwrap().contains("ppp…"), "{v}");
}

#[tokio::test]
async fn a_class_name_a_spreadsheet_would_run_is_neutralised_in_csv() {
    let s = AppState::new(Config::default());
    let name = r#"=HYPERLINK(\"http://evil\",\"x\")"#;
    let body = format!(r#"{{"gust_speed": 20, "vehicle_classes": [{{"name": "{name}"}}]}}"#);
    let (status, _, csv) = send(
        &s,
        "POST",
        "/speed-limits?format=csv",
        &[("content-type", "application/json")],
        &body,
    )
    .await;
    assert_eq!(status, StatusCode::OK);
    let csv = String::from_utf8(csv).unwrap();
    let row = csv.lines().nth(1).unwrap();
    // The class cell is quoted (it holds commas and quotes) and starts with ', not =.
    assert!(row.contains(r#","'=HYPERLINK(""http://evil"",""x"")","#), "{row}");
    assert!(!row.contains(",=HYPERLINK") && !row.contains(",\"=HYPERLINK"), "{row}");
}

#[tokio::test]
async fn a_solver_post_that_is_not_declared_json_is_refused_with_415() {
    let s = AppState::new(Config::default());
    let body = r#"{"gust_speed_ms": 20}"#;
    for declared in [
        Some("text/plain"),
        Some("application/x-www-form-urlencoded"),
        Some("multipart/form-data; boundary=x"),
        None,
    ] {
        let headers: Vec<(&str, &str)> = declared.iter().map(|d| ("content-type", *d)).collect();
        let (status, h, reply) = send(&s, "POST", "/accident-speed", &headers, body).await;
        assert_eq!(status, StatusCode::UNSUPPORTED_MEDIA_TYPE, "{declared:?}");
        assert_eq!(h["content-type"], "application/problem+json");
        let v: Value = serde_json::from_slice(&reply).unwrap();
        assert_eq!(
            (v["field"].as_str(), v["allowed"].as_str()),
            (Some("content-type"), Some("application/json"))
        );
    }
    for declared in [
        "application/json",
        "application/json; charset=utf-8",
        "Application/JSON",
    ] {
        let (status, _, _) = send(&s, "POST", "/accident-speed", &[("content-type", declared)], body).await;
        assert_eq!(status, StatusCode::OK, "{declared}");
    }
    // Other methods and routes are not concerned.
    let (status, _, _) = send(&s, "GET", "/healthz", &[], "").await;
    assert_eq!(status, StatusCode::OK);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_cache_stays_under_its_byte_budget_however_large_the_answers() {
    // 40 distinct sweeps of about 8 kB each against a 50 kB budget (and 10,000 entries).
    let mut config = Config::default();
    config.cache.max_bytes = 50_000;
    let s = AppState::new(config);
    let mut answered = 0;
    for i in 0..40 {
        let gusts: Vec<String> = (0..20)
            .map(|k| format!("{}", 5.0 + k as f64 + i as f64 * 0.01))
            .collect();
        let body = format!(
            r#"{{"gust_speeds_ms": [{}], "suspension_scales": [1, 2]}}"#,
            gusts.join(",")
        );
        let (status, _, reply) = send(&s, "POST", "/sweep", &[("content-type", "application/json")], &body).await;
        assert_eq!(status, StatusCode::OK);
        answered += reply.len();
    }
    assert!(answered > 200_000, "the answers outweigh the budget: {answered} bytes");
    s.cache.sync().await;
    let (_, _, metrics) = send(&s, "GET", "/metrics", &[], "").await;
    let metrics = String::from_utf8(metrics).unwrap();
    let gauge = |name: &str| -> u64 {
        metrics
            .lines()
            .find_map(|l| l.strip_prefix(&format!("{name} ")))
            .unwrap()
            .parse()
            .unwrap()
    };
    assert!(gauge("gustlimit_cache_bytes") <= 50_000, "{metrics}");
    assert!(gauge("gustlimit_cache_entries") >= 1);
    assert!(gauge("gustlimit_cache_entries") < 40);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn a_request_waiting_on_its_twin_keeps_its_own_deadline() {
    use std::time::{Duration, Instant};
    // Every solver job takes 1.8 s (an injected delay); the time limit is 2 s. A starts, B (the
    // same request) waits on A's run, A's client leaves 1.5 s after B arrived, and B takes the run
    // over. B must answer at its own deadline, 2 s after it arrived (503), not 2 s after the
    // takeover (which would let the 1.8 s run finish and answer 200 at 3.3 s).
    let mut config = Config::default();
    config.server.request_timeout_s = 2.0;
    let s = AppState::new(config).with_fault_hook(|_| std::thread::sleep(Duration::from_millis(1800)));
    let body = r#"{"gust_speed_ms": 21.5}"#;
    let a = {
        let s = s.clone();
        tokio::spawn(async move { post_json(&s, "/accident-speed", body).await })
    };
    tokio::time::sleep(Duration::from_millis(200)).await;
    let b_started = Instant::now();
    let b = {
        let s = s.clone();
        tokio::spawn(async move { post_json(&s, "/accident-speed", body).await })
    };
    tokio::time::sleep(Duration::from_millis(1500)).await;
    a.abort();
    let (status, _, _) = b.await.unwrap();
    let took = b_started.elapsed();
    assert_eq!(status, StatusCode::SERVICE_UNAVAILABLE, "B answered after {took:?}");
    assert!(took < Duration::from_millis(3000), "B answered after {took:?}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn charts_are_drawn_in_the_bounded_pool() {
    use std::time::Duration;
    // One worker, no queue. A cached sweep; then a slow simulation (an injected delay) holds the
    // worker, and the sweep drawn as SVG meanwhile is refused (503) like any other pool job:
    // drawing does not escape the bound. Once the worker is free the chart is drawn.
    let mut config = Config::default();
    config.solver.workers = 1;
    config.solver.queue_capacity = 0;
    let s = AppState::new(config).with_fault_hook(|operation| {
        if operation == "simulate" {
            std::thread::sleep(Duration::from_millis(1500));
        }
    });
    let json = [("content-type", "application/json")];
    let sweep = r#"{"gust_speeds_ms": [15, 20]}"#;
    let (status, _, _) = send(&s, "POST", "/sweep", &json, sweep).await;
    assert_eq!(status, StatusCode::OK);
    let slow = {
        let s = s.clone();
        tokio::spawn(async move {
            send(
                &s,
                "POST",
                "/simulate",
                &[("content-type", "application/json")],
                r#"{"vehicle_speed_kmh": 60, "gust_speed_ms": 20}"#,
            )
            .await
        })
    };
    tokio::time::sleep(Duration::from_millis(300)).await;
    let (status, headers, _) = send(&s, "POST", "/sweep?format=svg", &json, sweep).await;
    assert_eq!(status, StatusCode::SERVICE_UNAVAILABLE);
    assert!(headers.contains_key("retry-after"));
    assert_eq!(slow.await.unwrap().0, StatusCode::OK);
    let (status, headers, _) = send(&s, "POST", "/sweep?format=svg", &json, sweep).await;
    assert_eq!(
        (status, headers["content-type"].to_str().unwrap()),
        (StatusCode::OK, "image/svg+xml")
    );
}

#[tokio::test]
async fn a_preflight_from_an_allowed_origin_succeeds_and_from_another_fails() {
    let preflight = |origin: &'static str| {
        [
            ("origin", origin),
            ("access-control-request-method", "POST"),
            ("access-control-request-headers", "content-type"),
        ]
    };
    // By default no page on another origin may call the API.
    let closed = AppState::new(Config::default());
    let (_, h, _) = send(
        &closed,
        "OPTIONS",
        "/speed-limits",
        &preflight("https://dashboard.example"),
        "",
    )
    .await;
    assert!(!h.contains_key("access-control-allow-origin"), "{h:?}");
    // A dashboard's origin on the allow list.
    let mut config = Config::default();
    config.server.cors_allowed_origins = vec!["https://dashboard.example".into()];
    let open = AppState::new(config);
    let (status, h, _) = send(
        &open,
        "OPTIONS",
        "/speed-limits",
        &preflight("https://dashboard.example"),
        "",
    )
    .await;
    assert!(status.is_success(), "{status}");
    assert_eq!(h["access-control-allow-origin"], "https://dashboard.example");
    assert!(h["access-control-allow-methods"].to_str().unwrap().contains("POST"));
    assert!(
        h["access-control-allow-headers"]
            .to_str()
            .unwrap()
            .contains("content-type")
    );
    let (_, h, _) = send(
        &open,
        "OPTIONS",
        "/speed-limits",
        &preflight("https://evil.example"),
        "",
    )
    .await;
    assert!(!h.contains_key("access-control-allow-origin"), "{h:?}");
    // The call itself: allowed, with the cache flag readable by the page.
    let (status, h, _) = send(
        &open,
        "POST",
        "/accident-speed",
        &[
            ("origin", "https://dashboard.example"),
            ("content-type", "application/json"),
        ],
        r#"{"gust_speed_ms": 20}"#,
    )
    .await;
    assert_eq!(status, StatusCode::OK);
    assert_eq!(h["access-control-allow-origin"], "https://dashboard.example");
    assert!(h["access-control-expose-headers"].to_str().unwrap().contains("x-cache"));
}

#[tokio::test]
async fn every_answer_says_nosniff_and_svg_answers_and_the_api_page_carry_a_policy() {
    let s = AppState::new(Config::default());
    let json = [("content-type", "application/json")];
    let sweep = r#"{"gust_speeds_ms": [20]}"#;
    for (method, uri, body) in [
        ("GET", "/healthz", ""),
        ("GET", "/no-such-route", ""),
        ("POST", "/sweep", sweep),
        ("POST", "/sweep?format=svg", sweep),
        ("GET", "/", ""),
        ("GET", "/docs/", ""),
    ] {
        let (_, h, _) = send(&s, method, uri, &json, body).await;
        assert_eq!(h["x-content-type-options"], "nosniff", "{uri}");
        let csp = h
            .get("content-security-policy")
            .map(|v| v.to_str().unwrap().to_string());
        match uri {
            "/sweep?format=svg" => assert_eq!(csp.as_deref(), Some("default-src 'none'; style-src 'unsafe-inline'")),
            "/docs/" | "/" => assert!(csp.is_some_and(|c| c.starts_with("default-src 'self'")), "{uri}"),
            _ => {}
        }
    }
    // An origin that is not one is refused at start-up.
    for bad in ["*", "https://dashboard.example/", "dashboard.example", "https://"] {
        let mut c = Config::default();
        c.server.cors_allowed_origins = vec![bad.into()];
        assert!(c.validate().is_err(), "{bad}");
    }
}

#[tokio::test]
async fn missing_or_repeated_keys_name_their_field() {
    let s = AppState::new(Config::default());
    let json = [("content-type", "application/json")];
    for (body, status, field) in [
        (
            r#"{"road": {"class": "good"}}"#,
            StatusCode::BAD_REQUEST,
            "gust_speed_ms",
        ),
        (
            r#"{"gust_speed_ms": 20, "gust_speed_ms": 21}"#,
            StatusCode::BAD_REQUEST,
            "gust_speed_ms",
        ),
        (
            r#"{"gust_speed_ms": 20, "road": {"seed": 1, "seed": 2}}"#,
            StatusCode::BAD_REQUEST,
            "road.seed",
        ),
    ] {
        let (got, _, reply) = send(&s, "POST", "/accident-speed", &json, body).await;
        let v: Value = serde_json::from_slice(&reply).unwrap();
        assert_eq!((got, v["field"].as_str()), (status, Some(field)), "{body}: {v}");
    }
}

#[tokio::test]
async fn every_solver_request_over_the_budget_is_refused_before_it_runs() {
    let mut config = Config::default();
    config.limits.max_steps_per_request = 5_000.0;
    config.limits.max_road_points_per_request = 100_000.0;
    let state = AppState::new(config);
    // Each request's worst case, counted by hand, is above 5,000 steps (or 100,000 road points);
    // the field named is the one that makes it large.
    let cases = [
        // One run of a 10 s window at 1 ms: 10,000 steps.
        (
            "/simulate",
            r#"{"vehicle_speed_kmh": 60, "gust_speed_ms": 20, "criteria": {"window_s": 10}, "solver": {"dt_s": 0.001}}"#,
            "solver.dt_s",
        ),
        // A climb over 10–150 km/h by 2.5 (57 speeds) of 100-step windows: 5,700 steps.
        (
            "/accident-speed",
            r#"{"gust_speed_ms": 20, "search": {"method": "climb"}}"#,
            "search.count",
        ),
        // 3 gusts × 3 scales × a bisection of 57 speeds (8 runs) of 100 steps: 7,200.
        (
            "/sweep",
            r#"{"gust_speeds_ms": [10, 20, 30], "suspension_scales": [1, 2, 3]}"#,
            "gust_speeds_ms",
        ),
        // 15 speeds × at least 27 gust evaluations × 100 steps.
        ("/characteristic-wind", r#"{}"#, "vehicle_speeds_kmh"),
        // 20 road seeds of 65,536 points each: 1.3 million points.
        (
            "/accident-probability",
            r#"{"gust_speed_ms": 20, "road": {"class": "good"}}"#,
            "seeds",
        ),
        (
            "/crossing-probability",
            r#"{"gust_speed_ms": 20, "road": {"class": "good"}}"#,
            "sampling.max_entries",
        ),
        // 9 bands × 2 directions × 57 speeds × 100 steps.
        (
            "/speed-limits",
            r#"{"gust_ladder": [10, 12.5, 15, 17.5, 20, 22.5, 25, 27.5, 30], "search": {"method": "climb"}}"#,
            "gust_ladder",
        ),
    ];
    for (path, body, field) in cases {
        let (status, _, bytes) = post_json(&state, path, body).await;
        let p: Value = serde_json::from_slice(&bytes).unwrap();
        assert_eq!(status, StatusCode::UNPROCESSABLE_ENTITY, "{path}: {p}");
        assert_eq!(p["type"], "urn:gustlimit:problem:over-budget", "{path}: {p}");
        assert_eq!(p["field"], field, "{path}: {p}");
        let allowed = p["allowed"].as_str().unwrap();
        assert!(
            allowed.contains("limits.max_steps_per_request") || allowed.contains("limits.max_road_points_per_request"),
            "{path}: {allowed}"
        );
    }
    // Nothing ran.
    let metrics = String::from_utf8(send(&state, "GET", "/metrics", &[], "").await.2).unwrap();
    assert!(!metrics.contains("gustlimit_solver_runs_total{"), "{metrics}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_sequential_sampler_is_admitted_and_held_to_the_budget_as_it_runs() {
    // docs/decision-support.md's crossing-probability example (5 speeds on the good road at 20 m/s) runs
    // about 1,100 windows and 17 roads' trajectories, some 600,000 steps; its worst case, every
    // speed to 2,000 entries, about 5 million.
    let body = r#"{"gust_speed_ms": 20, "road": {"class": "good"}, "speeds": {"min_speed_kmh": 50, "step_kmh": 5, "count": 5}}"#;
    let every_entry = body.replace(r#""speeds""#, r#""sampling": {"sequential": false}, "speeds""#);
    let with_budget = |steps: f64| {
        let mut config = Config::default();
        config.limits.max_steps_per_request = steps;
        AppState::new(config)
    };
    // Over the budget as it runs: stopped, with the budget's refusal.
    let state = with_budget(300_000.0);
    let (status, _, bytes) = post_json(&state, "/crossing-probability", body).await;
    let p: Value = serde_json::from_slice(&bytes).unwrap();
    assert_eq!(status, StatusCode::UNPROCESSABLE_ENTITY, "{p}");
    assert_eq!(p["type"], "urn:gustlimit:problem:over-budget", "{p}");
    assert_eq!(p["field"], "sampling.max_entries", "{p}");
    let detail = p["detail"].as_str().unwrap();
    assert!(detail.contains("was stopped after"), "{detail}");
    assert!(
        p["allowed"].as_str().unwrap().contains("limits.max_steps_per_request"),
        "{p}"
    );
    let metrics = String::from_utf8(send(&state, "GET", "/metrics", &[], "").await.2).unwrap();
    assert!(metrics.contains("gustlimit_solver_runs_total{"), "it ran: {metrics}");
    // The same sampling without the sequential stop is refused before it runs.
    let (status, _, bytes) = post_json(&state, "/crossing-probability", &every_entry).await;
    let p: Value = serde_json::from_slice(&bytes).unwrap();
    assert_eq!(status, StatusCode::UNPROCESSABLE_ENTITY, "{p}");
    assert!(p["detail"].as_str().unwrap().contains("needs up to"), "{p}");
    // Within the budget it answers, though its worst case is over it.
    let state = with_budget(2_000_000.0);
    let (status, _, bytes) = post_json(&state, "/crossing-probability", body).await;
    assert_eq!(status, StatusCode::OK, "{}", String::from_utf8_lossy(&bytes));
}
