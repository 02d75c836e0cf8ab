//! The service through its router (`tower::ServiceExt::oneshot`): every endpoint, validation
//! errors, the cache, overload and time limits.

use std::time::Duration;

use axum::http::StatusCode;
use gustlimit::service::AppState;
use gustlimit::service::config::Config;

use crate::common;

use common::router::send_json as send;

fn state() -> AppState {
    AppState::new(Config::default())
}

fn state_with(edit: impl FnOnce(&mut Config)) -> AppState {
    let mut c = Config::default();
    edit(&mut c);
    AppState::new(c)
}

#[tokio::test]
async fn health_and_readiness() {
    let s = state();
    let r = send(&s, "GET", "/healthz", "").await;
    assert_eq!((r.status, r.json()["status"].as_str()), (StatusCode::OK, Some("ok")));
    // Not ready until the sites' tables are computed (the service does it at start-up).
    let r = send(&s, "GET", "/readyz", "").await;
    assert_eq!(r.status, StatusCode::SERVICE_UNAVAILABLE);
    assert_eq!(r.json()["type"], "urn:gustlimit:problem:table-not-ready");
    s.sites.compute_all(&s.ctx).unwrap();
    assert_eq!(send(&s, "GET", "/readyz", "").await.status, StatusCode::OK);
    s.begin_shutdown();
    let r = send(&s, "GET", "/readyz", "").await;
    assert_eq!(r.status, StatusCode::SERVICE_UNAVAILABLE);
    assert_eq!(r.content_type(), "application/problem+json");
    assert_eq!(
        send(&s, "GET", "/healthz", "").await.status,
        StatusCode::OK,
        "alive while draining"
    );
}

#[tokio::test]
async fn vehicles_lists_the_papers_truck_with_units_and_ranges() {
    let r = send(&state(), "GET", "/vehicles", "").await;
    assert_eq!(r.status, StatusCode::OK);
    let v = r.json();
    let truck = &v["presets"][0];
    assert_eq!(truck["name"], "xu-guo-truck");
    let mass = truck["parameters"]
        .as_array()
        .unwrap()
        .iter()
        .find(|p| p["name"] == "body_mass_kg")
        .unwrap();
    assert_eq!(
        (mass["value"].as_f64(), mass["unit"].as_str()),
        (Some(4480.0), Some("kg"))
    );
    assert!(truck["source"].as_str().unwrap().contains("Wind and Structures"));
}

#[tokio::test]
async fn accident_speed_is_computed_once_then_served_from_the_cache() {
    let s = state();
    let body = r#"{"gust_speed_ms": 20, "vehicle": {"suspension_scale": 100}}"#;
    let first = send(&s, "POST", "/accident-speed", body).await;
    assert_eq!(first.status, StatusCode::OK);
    assert_eq!(first.headers["x-cache"], "miss");
    let v = first.json();
    assert_eq!(
        (v["accident_speed_kmh"].as_f64(), v["accident_type"].as_str()),
        (Some(97.5), Some("sideslip"))
    );
    assert_eq!(v["cached"], false);
    // Same inputs, other field order and a spelled-out default: a hit.
    let second = send(
        &s,
        "POST",
        "/accident-speed",
        r#"{"vehicle": {"suspension_scale": 100.0}, "road": {"class": "none"}, "gust_speed_ms": 20}"#,
    )
    .await;
    assert_eq!(second.headers["x-cache"], "hit");
    assert_eq!(second.json()["cached"], true);
    assert_eq!(second.json()["accident_speed_kmh"], v["accident_speed_kmh"]);
    // Another seed on a rough road is another answer.
    let rough = send(
        &s,
        "POST",
        "/accident-speed",
        r#"{"gust_speed_ms": 20, "road": {"class": "good", "seed": 2}}"#,
    )
    .await;
    assert_eq!(rough.headers["x-cache"], "miss");
    assert_eq!(rough.json()["search"]["method_used"], "climb");
    let metrics = String::from_utf8(send(&s, "GET", "/metrics", "").await.body).unwrap();
    assert!(
        metrics.contains("gustlimit_cache_hits_total{operation=\"accident_speed\"} 1"),
        "{metrics}"
    );
    assert!(metrics.contains("gustlimit_cache_misses_total{operation=\"accident_speed\"} 2"));
    assert!(metrics.contains("gustlimit_solver_runs_total{operation=\"accident_speed\"} 2"));
    assert!(metrics.contains("http_requests_total{route=\"/accident-speed\",method=\"POST\",status=\"200\"} 3"));
}

#[tokio::test]
async fn concurrent_identical_sweeps_run_the_solver_once() {
    let s = state();
    let body = r#"{"gust_speeds_ms": [10, 15, 20, 25], "suspension_scales": [100, 10, 2, 1, 0.5]}"#;
    let replies = futures_all((0..6).map(|_| {
        let s = s.clone();
        tokio::spawn(async move { send(&s, "POST", "/sweep", body).await })
    }))
    .await;
    for r in &replies {
        assert_eq!(r.status, StatusCode::OK);
        assert_eq!(r.json()["rows"].as_array().unwrap().len(), 20);
    }
    assert_eq!(replies.iter().filter(|r| r.headers["x-cache"] == "miss").count(), 1);
    let metrics = String::from_utf8(send(&s, "GET", "/metrics", "").await.body).unwrap();
    assert!(
        metrics.contains("gustlimit_solver_runs_total{operation=\"sweep\"} 1"),
        "{metrics}"
    );
}

async fn futures_all<T: Send + 'static>(handles: impl Iterator<Item = tokio::task::JoinHandle<T>>) -> Vec<T> {
    let handles: Vec<_> = handles.collect();
    let mut out = Vec::new();
    for h in handles {
        out.push(h.await.unwrap());
    }
    out
}

#[tokio::test]
async fn simulate_returns_histories_and_is_not_cached() {
    let s = state();
    let r = send(
        &s,
        "POST",
        "/simulate",
        r#"{"vehicle_speed_kmh": 40, "gust_speed_ms": 20, "output": {"decimation": 20}}"#,
    )
    .await;
    assert_eq!(r.status, StatusCode::OK);
    assert!(r.headers.get("x-cache").is_none());
    let v = r.json();
    assert_eq!(v["time_s"].as_array().unwrap().len(), 6);
    let min2 = v["summary"]["min_contact_force_kn"][1].as_f64().unwrap();
    assert!((min2 - 5.927).abs() < 0.01 * 5.927, "{min2}");
    assert_eq!(v["series"]["fv2_kn"].as_array().unwrap().len(), 6);
}

#[tokio::test]
async fn bad_requests_are_problem_json_naming_the_field() {
    let s = state_with(|c| c.server.body_limit_bytes = 4096);
    let big = format!(r#"{{"gust_speeds_ms": [{}]}}"#, vec!["10"; 3000].join(","));
    let cases: Vec<(&str, &str, String, StatusCode, Option<&str>)> = vec![
        (
            "POST",
            "/accident-speed",
            r#"{"gust_speed_ms": 20, "wind": 3}"#.into(),
            StatusCode::BAD_REQUEST,
            Some("wind"),
        ),
        (
            "POST",
            "/accident-speed",
            r#"{"gust_speed_ms": "Infinity"}"#.into(),
            StatusCode::BAD_REQUEST,
            Some("gust_speed_ms"),
        ),
        (
            "POST",
            "/accident-speed",
            "{".into(),
            StatusCode::BAD_REQUEST,
            Some("body"),
        ),
        (
            "POST",
            "/accident-speed",
            r#"{"gust_speed_ms": -5}"#.into(),
            StatusCode::UNPROCESSABLE_ENTITY,
            Some("gust_speed_ms"),
        ),
        (
            "POST",
            "/accident-speed",
            r#"{"gust_speed_ms": 20, "solver": {"theta": 1.0}}"#.into(),
            StatusCode::UNPROCESSABLE_ENTITY,
            Some("solver.theta"),
        ),
        (
            "POST",
            "/simulate",
            r#"{"vehicle_speed_kmh": 0, "gust_speed_ms": 20}"#.into(),
            StatusCode::UNPROCESSABLE_ENTITY,
            Some("vehicle_speed_kmh"),
        ),
        (
            "POST",
            "/simulate",
            r#"{"gust_speed_ms": 20}"#.into(),
            StatusCode::BAD_REQUEST,
            None,
        ),
        (
            "POST",
            "/sweep",
            r#"{"gust_speeds_ms": []}"#.into(),
            StatusCode::UNPROCESSABLE_ENTITY,
            Some("gust_speeds_ms"),
        ),
        (
            "POST",
            "/sweep",
            r#"{"gust_speeds_ms": [20], "road_classes": ["moon"]}"#.into(),
            StatusCode::BAD_REQUEST,
            Some("road_classes[0]"),
        ),
        ("POST", "/sweep", big, StatusCode::PAYLOAD_TOO_LARGE, Some("body")),
        ("GET", "/nowhere", String::new(), StatusCode::NOT_FOUND, None),
        (
            "GET",
            "/accident-speed",
            String::new(),
            StatusCode::METHOD_NOT_ALLOWED,
            None,
        ),
    ];
    for (method, uri, body, status, field) in cases {
        let r = send(&s, method, uri, &body).await;
        let shown = &body[..body.len().min(60)];
        assert_eq!(
            r.status,
            status,
            "{method} {uri} {shown}: {}",
            String::from_utf8_lossy(&r.body)
        );
        assert_eq!(r.content_type(), "application/problem+json", "{method} {uri} {shown}");
        let p = r.json();
        assert_eq!(p["status"].as_u64(), Some(status.as_u16() as u64));
        assert!(p["type"].as_str().unwrap().starts_with("urn:gustlimit:problem:"));
        if let Some(f) = field {
            assert_eq!(p["field"].as_str(), Some(f), "{method} {uri} {shown}");
        }
    }
    // The allowed range is named.
    let r = send(&s, "POST", "/accident-speed", r#"{"gust_speed_ms": 81}"#).await;
    assert_eq!(r.json()["allowed"], "[0, 80] m/s");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_full_queue_answers_503_at_once_with_retry_after() {
    let s = state_with(|c| {
        c.solver.workers = 1;
        c.solver.queue_capacity = 0;
    });
    // Occupy the only worker.
    let (tx, rx) = std::sync::mpsc::channel::<()>();
    let pool = s.pool.clone();
    let busy = tokio::spawn(async move { pool.run(0.0, Duration::from_secs(30), move |_| rx.recv().ok()).await });
    while s.pool.running() == 0 {
        tokio::task::yield_now().await;
    }
    let started = std::time::Instant::now();
    let r = send(&s, "POST", "/accident-speed", r#"{"gust_speed_ms": 21}"#).await;
    assert!(started.elapsed() < Duration::from_millis(200), "refused at once");
    assert_eq!(r.status, StatusCode::SERVICE_UNAVAILABLE);
    assert_eq!(r.headers["retry-after"], "1");
    assert_eq!(r.json()["type"], "urn:gustlimit:problem:overloaded");
    assert_eq!(
        send(&s, "GET", "/healthz", "").await.status,
        StatusCode::OK,
        "health answers while every worker is busy"
    );
    tx.send(()).unwrap();
    busy.await.unwrap().unwrap();
    // Recovered, and the refusal was not cached.
    let r = send(&s, "POST", "/accident-speed", r#"{"gust_speed_ms": 21}"#).await;
    assert_eq!(
        (r.status, &r.headers["x-cache"]),
        (StatusCode::OK, &"miss".parse().unwrap())
    );
    let metrics = String::from_utf8(send(&s, "GET", "/metrics", "").await.body).unwrap();
    assert!(metrics.contains("gustlimit_solver_rejected_total 1"));
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_request_past_its_time_limit_is_cancelled_and_frees_its_worker() {
    let s = state_with(|c| {
        c.solver.workers = 1;
        c.server.request_timeout_s = 0.2;
    });
    // A climb from 0.5 km/h in steps of 0.5 km/h on a rough road with a fine time step: many
    // seconds of work.
    let heavy = r#"{"gust_speed_ms": 5, "road": {"class": "very_good"}, "solver": {"dt_s": 0.0005},
        "search": {"min_speed_kmh": 3, "step_kmh": 0.5, "method": "climb"}}"#;
    let started = std::time::Instant::now();
    let r = send(&s, "POST", "/accident-speed", heavy).await;
    assert_eq!(
        r.status,
        StatusCode::SERVICE_UNAVAILABLE,
        "{}",
        String::from_utf8_lossy(&r.body)
    );
    assert_eq!(r.json()["type"], "urn:gustlimit:problem:timed-out");
    assert!(started.elapsed() < Duration::from_secs(2));
    // The cancelled run lets go of the worker within a few steps.
    let deadline = std::time::Instant::now() + Duration::from_secs(2);
    while s.pool.running() > 0 {
        assert!(std::time::Instant::now() < deadline, "the worker was not freed");
        tokio::time::sleep(Duration::from_millis(5)).await;
    }
    assert_eq!(
        send(&s, "POST", "/accident-speed", r#"{"gust_speed_ms": 20}"#)
            .await
            .status,
        StatusCode::OK
    );
}

#[tokio::test]
async fn the_api_page_and_document_are_served() {
    let s = state();
    let r = send(&s, "GET", "/openapi.json", "").await;
    assert_eq!(r.status, StatusCode::OK);
    let doc = r.json();
    for path in [
        "/accident-speed",
        "/simulate",
        "/sweep",
        "/vehicles",
        "/healthz",
        "/readyz",
        "/metrics",
    ] {
        assert!(doc["paths"].get(path).is_some(), "{path} is documented");
    }
    assert!(doc["info"]["description"].as_str().unwrap().contains("Xu and W.H. Guo"));
    let page = send(&s, "GET", "/docs/", "").await;
    assert_eq!(page.status, StatusCode::OK);
    let html = String::from_utf8_lossy(&page.body);
    assert!(html.contains("swagger"), "an interactive page");
    assert!(
        !html.contains("https://"),
        "no request leaves the service: the page loads nothing from a CDN"
    );
}

#[tokio::test]
async fn the_decision_endpoints_answer_and_cache() {
    let s = state();
    let table = r#"{"gust_ladder": [10, 20, 30], "vehicle_classes": [{"name": "No. 1", "suspension_scale": 100}, {"name": "No. 4"}]}"#;
    let first = send(&s, "POST", "/speed-limits", table).await;
    assert_eq!(first.status, StatusCode::OK, "{}", String::from_utf8_lossy(&first.body));
    let v = first.json();
    assert_eq!(v["cached"], false);
    assert_eq!(v["table"].as_array().unwrap().len(), 3);
    assert_eq!(v["table"][0]["limits"][1]["class"], "No. 4");
    // Up to 10 m/s the lorry (held to 90 km/h by its limiter) is safe at its top speed.
    assert_eq!(v["table"][0]["limits"][1]["status"], "open");
    assert_eq!(v["table"][0]["limits"][1]["top_speed_kmh"], 90.0);
    // At 30 m/s it slides aside at 20 km/h: 10 km/h.
    assert_eq!(v["table"][2]["limits"][1]["status"], "restricted");
    assert_eq!(v["table"][2]["limits"][1]["limit"], 10.0);
    let again = send(&s, "POST", "/speed-limits", table).await;
    assert_eq!(again.headers["x-cache"], "hit");
    assert_eq!(again.json()["table"], v["table"]);

    let mc = send(
        &s,
        "POST",
        "/accident-probability",
        r#"{"gust_speed_ms": 20, "seeds": 3, "road": {"class": "good"}}"#,
    )
    .await;
    assert_eq!(mc.status, StatusCode::OK);
    assert_eq!(mc.json()["accident_speeds"].as_array().unwrap().len(), 3);
    let curve = send(&s, "POST", "/characteristic-wind", r#"{"vehicle_speeds_kmh": [80]}"#).await;
    assert_eq!(curve.status, StatusCode::OK);
    let g = curve.json()["curve"][0]["critical_gust_ms"].as_f64().unwrap();
    assert!(g <= 20.0 && g > 17.5, "{g}");

    let bad = send(
        &s,
        "POST",
        "/speed-limits",
        r#"{"gust_speed": 20, "gust_unit": "beaufort"}"#,
    )
    .await;
    assert_eq!(bad.status, StatusCode::BAD_REQUEST);
    let bad = send(&s, "POST", "/speed-limits", r#"{"gust_ladder": [30, 20, 30]}"#).await;
    assert_eq!(bad.status, StatusCode::UNPROCESSABLE_ENTITY);
    assert_eq!(bad.content_type(), "application/problem+json");
    assert_eq!(bad.json()["field"], "gust_ladder");
    // A ladder in any order is the same set of bands: the same table.
    let shuffled = send(&s, "POST", "/speed-limits", r#"{"gust_ladder": [30, 20]}"#).await;
    let sorted = send(&s, "POST", "/speed-limits", r#"{"gust_ladder": [20, 30]}"#).await;
    assert_eq!(shuffled.status, StatusCode::OK);
    assert_eq!(shuffled.json()["table"], sorted.json()["table"]);
}

#[tokio::test]
async fn the_fleet_comes_from_the_configured_folder() {
    let dir = std::env::temp_dir().join(format!("gustlimit-fleet-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let truck = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/config/vehicles/xu-guo-truck.toml"
    ))
    .unwrap();
    let stiff = truck
        .replace("name = \"xu-guo-truck\"", "name = \"stiff-truck\"")
        .replace("suspension_scale = 1.0", "suspension_scale = 100.0");
    std::fs::write(dir.join("a.toml"), truck).unwrap();
    std::fs::write(dir.join("b.toml"), stiff).unwrap();
    // As the service loads `fleet.dir` at start-up (Config::load; its own test covers that path).
    let c = Config {
        vehicles: std::sync::Arc::new(gustlimit::api::fleet::Fleet::load_dir(&dir).unwrap()),
        ..Config::default()
    };
    let s = AppState::new(c);
    let r = send(&s, "GET", "/vehicles", "").await;
    let names: Vec<String> = r.json()["presets"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p["name"].as_str().unwrap().to_string())
        .collect();
    assert_eq!(names, vec!["stiff-truck", "xu-guo-truck"]);
    // Every class of the fleet is advised by default; the stiff one uses its file's scale.
    let r = send(&s, "POST", "/speed-limits", r#"{"gust_speed": 20}"#).await;
    let v = r.json();
    assert_eq!(v["classes"][0]["model"]["vehicle"]["suspension_scale"], 100.0);
    assert_eq!(v["table"][0]["limits"].as_array().unwrap().len(), 2);
    let r = send(
        &s,
        "POST",
        "/accident-speed",
        r#"{"gust_speed_ms": 20, "vehicle": {"preset": "bus"}}"#,
    )
    .await;
    assert_eq!(r.json()["field"], "vehicle.preset");
    assert!(r.json()["allowed"].as_str().unwrap().contains("stiff-truck"));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[tokio::test]
async fn the_operators_page_is_served_with_a_same_origin_policy() {
    let s = state();
    for (path, content_type) in [
        ("/", "text/html; charset=utf-8"),
        ("/ui/app.js", "text/javascript; charset=utf-8"),
        ("/ui/app.css", "text/css; charset=utf-8"),
    ] {
        let r = send(&s, "GET", path, "").await;
        assert_eq!(r.status, StatusCode::OK, "{path}");
        assert_eq!(r.content_type(), content_type);
        let csp = r.headers["content-security-policy"].to_str().unwrap();
        assert!(csp.starts_with("default-src 'self'"), "{csp}");
        assert!(!csp.contains("unsafe-inline"), "{csp}");
    }
    let page = String::from_utf8(send(&s, "GET", "/", "").await.body).unwrap();
    assert!(page.contains("<script src=\"/ui/app.js\""));
    assert!(page.contains("Xu and W.H. Guo"));
}
