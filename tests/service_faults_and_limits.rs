//! Faults and limits through the router: a panicking solver job, and every kind of oversized or
//! absurd input, each answered 4xx problem+json naming the problem.

use crate::common;

use axum::http::StatusCode;
use gustlimit::service::AppState;
use gustlimit::service::config::Config;
use serde_json::Value;

/// POSTs `body` to `uri`: the status, the content type and the body as JSON (null if not).
async fn send(state: &AppState, uri: &str, body: String) -> (StatusCode, String, Value) {
    let reply = common::router::post_json(state, uri, &body).await;
    let json = serde_json::from_slice(&reply.body).unwrap_or(Value::Null);
    (reply.status, reply.content_type().to_string(), json)
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_panic_inside_a_solver_job_fails_that_request_only() {
    let state = AppState::new(Config::default()).with_fault_hook(|operation| {
        if operation == "simulate" {
            panic!("injected fault");
        }
    });
    let (status, content_type, body) = send(
        &state,
        "/simulate",
        r#"{"vehicle_speed_kmh": 40, "gust_speed_ms": 20}"#.into(),
    )
    .await;
    assert_eq!(status, StatusCode::INTERNAL_SERVER_ERROR);
    assert_eq!(content_type, "application/problem+json");
    assert_eq!(body["type"], "urn:gustlimit:problem:internal");
    assert!(
        !body["detail"].as_str().unwrap().contains("injected"),
        "internals stay in the log"
    );
    // The service goes on: other operations answer, and the worker is free again.
    let (status, _, body) = send(&state, "/accident-speed", r#"{"gust_speed_ms": 20}"#.into()).await;
    assert_eq!(status, StatusCode::OK);
    assert_eq!(body["accident_speed_kmh"], 80.0);
    assert_eq!(state.pool.running(), 0);
    let metrics = state.metrics.render(state.gauges());
    assert!(metrics.contains("gustlimit_solver_panics_total 1"));
}

#[tokio::test]
async fn every_kind_of_absurd_input_is_a_4xx_naming_the_problem() {
    let state = AppState::new(Config::default());
    let nested = format!("{}{}", "[".repeat(5000), "]".repeat(5000));
    let deep_object = format!(
        r#"{{"gust_speed_ms": 20, "vehicle": {}1{}}}"#,
        r#"{"a":"#.repeat(200),
        "}".repeat(200)
    );
    let huge_array = format!(r#"{{"gust_speeds_ms": [{}]}}"#, vec!["20"; 100_000].join(","));
    let many_gusts = format!(r#"{{"gust_speeds_ms": [{}]}}"#, vec!["20"; 501].join(","));
    let cases: Vec<(&str, &str, String, StatusCode, &str)> = vec![
        (
            "oversized body",
            "/sweep",
            huge_array,
            StatusCode::PAYLOAD_TOO_LARGE,
            "body",
        ),
        (
            "deeply nested arrays",
            "/accident-speed",
            nested,
            StatusCode::BAD_REQUEST,
            "body",
        ),
        (
            "deeply nested objects",
            "/accident-speed",
            deep_object,
            StatusCode::BAD_REQUEST,
            "vehicle.a",
        ),
        (
            "too many sweep combinations",
            "/sweep",
            many_gusts,
            StatusCode::UNPROCESSABLE_ENTITY,
            "gust_speeds_ms",
        ),
        (
            "NaN as a string",
            "/accident-speed",
            r#"{"gust_speed_ms": "NaN"}"#.into(),
            StatusCode::BAD_REQUEST,
            "gust_speed_ms",
        ),
        (
            "+Inf as a string",
            "/accident-speed",
            r#"{"gust_speed_ms": "+Inf"}"#.into(),
            StatusCode::BAD_REQUEST,
            "gust_speed_ms",
        ),
        (
            "-Infinity as a string",
            "/simulate",
            r#"{"vehicle_speed_kmh": "-Infinity", "gust_speed_ms": 1}"#.into(),
            StatusCode::BAD_REQUEST,
            "vehicle_speed_kmh",
        ),
        (
            "a number beyond f64",
            "/accident-speed",
            r#"{"gust_speed_ms": 1e400}"#.into(),
            StatusCode::BAD_REQUEST,
            "gust_speed_ms",
        ),
        (
            "negative vehicle speed",
            "/simulate",
            r#"{"vehicle_speed_kmh": -40, "gust_speed_ms": 20}"#.into(),
            StatusCode::UNPROCESSABLE_ENTITY,
            "vehicle_speed_kmh",
        ),
        (
            "negative search speed",
            "/accident-speed",
            r#"{"gust_speed_ms": 20, "search": {"min_speed_kmh": -5}}"#.into(),
            StatusCode::UNPROCESSABLE_ENTITY,
            "search.min_speed_kmh",
        ),
        (
            "a 10⁶ m/s gust",
            "/accident-speed",
            r#"{"gust_speed_ms": 1e6}"#.into(),
            StatusCode::UNPROCESSABLE_ENTITY,
            "gust_speed_ms",
        ),
        (
            "Δt = 0",
            "/simulate",
            r#"{"vehicle_speed_kmh": 40, "gust_speed_ms": 20, "solver": {"dt_s": 0}}"#.into(),
            StatusCode::UNPROCESSABLE_ENTITY,
            "solver.dt_s",
        ),
        (
            "θ below 1.37",
            "/accident-speed",
            r#"{"gust_speed_ms": 20, "solver": {"theta": 1.36}}"#.into(),
            StatusCode::UNPROCESSABLE_ENTITY,
            "solver.theta",
        ),
        (
            "a run too long",
            "/simulate",
            r#"{"vehicle_speed_kmh": 0.1, "gust_speed_ms": 20, "road": {"class": "good"}, "solver": {"dt_s": 0.0001}}"#
                .into(),
            StatusCode::UNPROCESSABLE_ENTITY,
            "vehicle_speed_kmh",
        ),
        (
            "a window too long",
            "/simulate",
            r#"{"vehicle_speed_kmh": 40, "gust_speed_ms": 20, "criteria": {"window_s": 3600}}"#.into(),
            StatusCode::UNPROCESSABLE_ENTITY,
            "criteria.window_s",
        ),
        (
            "too many grid speeds",
            "/accident-speed",
            r#"{"gust_speed_ms": 20, "search": {"step_kmh": 0.05}}"#.into(),
            StatusCode::UNPROCESSABLE_ENTITY,
            "search.step_kmh",
        ),
        (
            "a negative count",
            "/simulate",
            r#"{"vehicle_speed_kmh": 40, "gust_speed_ms": 20, "output": {"decimation": -1}}"#.into(),
            StatusCode::BAD_REQUEST,
            "output.decimation",
        ),
        (
            "a seed beyond u64",
            "/accident-speed",
            r#"{"gust_speed_ms": 20, "road": {"seed": 18446744073709551616}}"#.into(),
            StatusCode::BAD_REQUEST,
            "road.seed",
        ),
    ];
    for (what, uri, body, status, field) in cases {
        let (got, content_type, problem) = send(&state, uri, body).await;
        assert_eq!(got, status, "{what}: {problem}");
        assert_eq!(content_type, "application/problem+json", "{what}");
        assert_eq!(problem["field"].as_str(), Some(field), "{what}: {problem}");
        assert!(!problem["detail"].as_str().unwrap_or("").is_empty(), "{what}");
    }
}

/// Every case schemathesis found, kept (see docs/reliability.md).
#[tokio::test]
async fn schemathesis_findings_stay_fixed() {
    let state = AppState::new(Config::default());
    // 1. Integers sent as floats with no fractional part are integers (JSON Schema says so).
    let (status, _, body) = send(
        &state,
        "/accident-speed",
        r#"{"gust_speed_ms": 20, "road": {"seed": 15014.0}}"#.into(),
    )
    .await;
    assert_eq!(status, StatusCode::OK, "{body}");
    assert_eq!(body["model"]["road"]["seed"], 15014);
    let (status, _, body) = send(
        &state,
        "/simulate",
        r#"{"vehicle_speed_kmh": 40, "gust_speed_ms": 20, "output": {"decimation": 25.0}}"#.into(),
    )
    .await;
    assert_eq!(status, StatusCode::OK, "{body}");
    assert_eq!(body["time_s"].as_array().unwrap().len(), 5);
    let (status, _, body) = send(
        &state,
        "/accident-speed",
        r#"{"gust_speed_ms": 20, "road": {"seed": 1.5}}"#.into(),
    )
    .await;
    assert_eq!(
        (status, body["field"].as_str()),
        (StatusCode::BAD_REQUEST, Some("road.seed"))
    );
    // 2. Ranges the validation enforces are in the schema, so generated "valid" data is valid.
    let doc: Value = gustlimit::service::openapi();
    let schemas = &doc["components"]["schemas"];
    assert_eq!(schemas["RoadBlock"]["properties"]["points"]["minimum"], 16);
    assert_eq!(schemas["RoadBlock"]["properties"]["points"]["multipleOf"], 2);
    assert_eq!(schemas["SweepRequest"]["properties"]["road_classes"]["minItems"], 1);
    assert_eq!(
        schemas["SweepRequest"]["properties"]["gust_speeds_ms"]["items"]["$ref"],
        "#/components/schemas/GustSpeed"
    );
    assert_eq!(schemas["GustSpeed"]["maximum"], 80.0);
    assert_eq!(
        schemas["ParameterOverrides"]["properties"]["body_mass_kg"]["minimum"],
        100.0
    );
    assert_eq!(schemas["ParameterOverrides"]["additionalProperties"], false);
    let (status, _, body) = send(
        &state,
        "/accident-speed",
        r#"{"gust_speed_ms": 20, "road": {"points": 0}}"#.into(),
    )
    .await;
    assert_eq!(
        (status, body["allowed"].as_str()),
        (StatusCode::UNPROCESSABLE_ENTITY, Some("[16, 1048576]"))
    );
    let (status, _, body) = send(
        &state,
        "/sweep",
        r#"{"gust_speeds_ms": [20], "road_classes": []}"#.into(),
    )
    .await;
    assert_eq!(
        (status, body["field"].as_str()),
        (StatusCode::UNPROCESSABLE_ENTITY, Some("road_classes"))
    );
    // 3. Found once the schema stated the cross-field rules (issue 12), all answered 200 before:
    // a block sent as an array of its fields (serde reads a struct from a sequence) ...
    let (status, _, body) = send(
        &state,
        "/simulate",
        r#"{"vehicle_speed_kmh": 40, "gust_speed_ms": 20, "output": [null, null]}"#.into(),
    )
    .await;
    assert_eq!(
        (status, body["field"].as_str()),
        (StatusCode::BAD_REQUEST, Some("output")),
        "{body}"
    );
    // ... a sweep's coefficient out of range, or with no `custom` row to use it ...
    for road in [
        r#"{"class": "custom", "roughness_coefficient_m3": -1.0}"#,
        r#"{"class": "custom", "roughness_coefficient_m3": 1e-5}"#,
        r#"{"roughness_coefficient_m3": 0}"#,
    ] {
        let body = format!(r#"{{"gust_speeds_ms": [20], "road_classes": ["good"], "road": {road}}}"#);
        let (status, _, body) = send(&state, "/sweep", body).await;
        assert_eq!(
            (status, body["field"].as_str()),
            (StatusCode::UNPROCESSABLE_ENTITY, Some("road.roughness_coefficient_m3")),
            "{road}: {body}"
        );
    }
    // ... a seed beyond 2^53 − 1, which JavaScript clients cannot hold exactly ...
    let (status, _, body) = send(
        &state,
        "/accident-speed",
        r#"{"gust_speed_ms": 20, "road": {"seed": 9223372036854775808}}"#.into(),
    )
    .await;
    assert_eq!(
        (status, body["field"].as_str()),
        (StatusCode::UNPROCESSABLE_ENTITY, Some("road.seed"))
    );
    // ... and /accident-speed's format said json, svg or csv where it gives json only.
    let params = &doc["paths"]["/accident-speed"]["post"]["parameters"][0];
    assert_eq!(params["schema"]["enum"], serde_json::json!(["json"]));
}
