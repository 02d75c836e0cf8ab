//! The contract (issue 12): a body the served schema allows is answered, or refused by the cost
//! budget alone; a body it does not allow is refused naming the field. Each body below was once
//! schema-valid and refused, found by schemathesis's `positive_data_acceptance` check. Here an
//! outside validator (the `jsonschema` crate, JSON Schema 2020-12) says whether the document
//! allows it, and the router gives the answer.

use crate::common;

use axum::http::StatusCode;
use gustlimit::service::AppState;
use gustlimit::service::config::Config;
use serde_json::{Value, json};

/// Whether the served document's schema `name` allows `body`.
fn allowed(doc: &Value, name: &str, body: &Value) -> bool {
    let schema = json!({
        "$ref": format!("#/components/schemas/{name}"),
        "components": doc["components"].clone(),
    });
    let validator = jsonschema::options()
        .with_draft(jsonschema::Draft::Draft202012)
        .build(&schema)
        .expect("the document's schemas compile");
    validator.is_valid(body)
}

/// A route, its request schema, a body and what to check in the answer.
type Case = (&'static str, &'static str, Value, fn(&Value));

async fn post(state: &AppState, route: &str, body: &Value) -> (StatusCode, Value) {
    let reply = common::router::post_json(state, route, &body.to_string()).await;
    (reply.status, serde_json::from_slice(&reply.body).unwrap_or(Value::Null))
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn bodies_the_schema_allows_are_answered() {
    let state = AppState::new(Config::default());
    let doc = gustlimit::service::openapi();
    let two_rows = json!({"rows": [
        {"side": 0, "lift": 1, "roll": 0, "pitch": 0, "yaw": 0},
        {"side": 6, "lift": 1, "roll": 8, "pitch": 0, "yaw": 0}]});
    let cases: Vec<Case> = vec![
        // A profile that starts after the vehicle does, or ends before the window: periodic.
        (
            "/accident-speed",
            "AccidentSpeedRequest",
            json!({"gust_speed_ms": 20, "road": {"class": "good", "start_m": 0}}),
            |_| {},
        ),
        (
            "/accident-speed",
            "AccidentSpeedRequest",
            json!({"gust_speed_ms": 20, "road": {"class": "good", "length_m": 70}}),
            |_| {},
        ),
        // One iteration per step: accepted with its last iterate, and counted.
        (
            "/simulate",
            "SimulateRequest",
            json!({"vehicle_speed_kmh": 40, "gust_speed_ms": 20, "solver": {"max_iterations": 1}}),
            |v| {
                assert!(
                    v["summary"]["unconverged_steps"].as_u64().unwrap() > 0,
                    "{}",
                    v["summary"]
                );
            },
        ),
        // A grid is a bottom, a step and a count: any of them make one, here up to 900 km/h.
        (
            "/accident-speed",
            "AccidentSpeedRequest",
            json!({"gust_speed_ms": 20, "search": {"min_speed_kmh": 300, "step_kmh": 300, "count": 3}}),
            |v| {
                assert_eq!(v["search"]["requested"]["max_speed_kmh"], 900.0);
            },
        ),
        (
            "/characteristic-wind",
            "CharacteristicWindRequest",
            json!({"vehicle_speeds_kmh": [80], "gusts": {"min_ms": 30, "span_ms": 0}}),
            |v| {
                assert_eq!(v["gusts"]["max_ms"], 30.0);
            },
        ),
        // A table's rows span 0°–90°, whatever their number; here with a gust from behind.
        (
            "/accident-speed",
            "AccidentSpeedRequest",
            json!({"gust_speed_ms": 20, "gust": {"direction_deg": 150}, "aero": {"coefficients": two_rows}}),
            |v| {
                assert_eq!(v["model"]["aero"]["coefficients"]["yaw_angle_deg"], json!([0.0, 90.0]));
            },
        ),
        // The ladder is a set: any order; the table is ascending.
        (
            "/speed-limits",
            "SpeedLimitsRequest",
            json!({"gust_ladder": [30, 10, 20]}),
            |v| {
                let tops: Vec<f64> = v["table"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .map(|r| r["gust_up_to"].as_f64().unwrap())
                    .collect();
                assert_eq!(tops, [10.0, 20.0, 30.0]);
            },
        ),
        // A design gust over 80 m/s is assessed.
        (
            "/speed-limits",
            "SpeedLimitsRequest",
            json!({"gust_speed": 70, "margin": {"gust_factor": 1.5}}),
            |v| {
                assert_eq!(v["table"][0]["design_gust_ms"], 105.0);
            },
        ),
        // A label may be shared.
        (
            "/speed-limits",
            "SpeedLimitsRequest",
            json!({"gust_speed": 20, "vehicle_classes": [{}, {}]}),
            |v| {
                assert_eq!(v["table"][0]["limits"].as_array().unwrap().len(), 2);
            },
        ),
        // Bisection on a custom road with a zero coefficient: smooth, so allowed.
        (
            "/accident-speed",
            "AccidentSpeedRequest",
            json!({"gust_speed_ms": 20, "search": {"method": "bisect"}, "road": {"class": "custom", "roughness_coefficient_m3": 0}}),
            |v| {
                assert_eq!(v["accident_speed_kmh"], 80.0);
            },
        ),
    ];
    for (route, schema, body, check) in cases {
        assert!(
            allowed(&doc, schema, &body),
            "{route} {body}: the schema should allow it"
        );
        let (status, answer) = post(&state, route, &body).await;
        assert_eq!(status, StatusCode::OK, "{route} {body}: {answer}");
        check(&answer);
    }
}

#[tokio::test]
async fn the_budget_is_the_one_refusal_of_an_allowed_body() {
    let state = AppState::new(Config::default());
    let doc = gustlimit::service::openapi();
    // A step of 0.01 km/h from 2.5 km/h reaches 200 km/h in 19,751 speeds, over the 2,000 grid
    // points a request may have: the count left out, the budget refuses it, naming the step.
    let body = json!({"gust_speed_ms": 20, "speeds": {"step_kmh": 0.01}});
    assert!(allowed(&doc, "CrossingProbabilityRequest", &body));
    let (status, answer) = post(&state, "/crossing-probability", &body).await;
    assert_eq!(status, StatusCode::UNPROCESSABLE_ENTITY);
    assert_eq!(answer["type"], "urn:gustlimit:problem:over-budget");
    assert_eq!(answer["field"], "speeds.step_kmh");
    assert!(
        answer["allowed"].as_str().unwrap().contains("limits.max_grid_points"),
        "{answer}"
    );
}

#[tokio::test]
async fn bodies_the_schema_refuses_are_refused_naming_the_field() {
    let state = AppState::new(Config::default());
    let doc = gustlimit::service::openapi();
    for (route, schema, body, field) in [
        (
            "/accident-speed",
            "AccidentSpeedRequest",
            json!({"gust_speed_ms": 20, "road": {"class": "good"}, "search": {"method": "bisect"}}),
            "search.method",
        ),
        (
            "/sweep",
            "SweepRequest",
            json!({"gust_speeds_ms": [20], "road_classes": ["none", "good"], "search": {"method": "bisect"}}),
            "search.method",
        ),
        (
            "/accident-speed",
            "AccidentSpeedRequest",
            json!({"gust_speed_ms": 20, "vehicle": {"preset": "bus"}}),
            "vehicle.preset",
        ),
        (
            "/speed-limits",
            "SpeedLimitsRequest",
            json!({"gust_ladder": [20, 10, 20]}),
            "gust_ladder",
        ),
        (
            "/accident-speed",
            "AccidentSpeedRequest",
            json!({"gust_speed_ms": 20, "aero": {"coefficients": {"rows": [{"side": 0, "lift": 1, "roll": 0, "pitch": 0, "yaw": 0}]}}}),
            "aero.coefficients.rows",
        ),
        (
            "/accident-speed",
            "AccidentSpeedRequest",
            json!({"gust_speed_ms": 20, "search": {"count": 2001}}),
            "search.count",
        ),
    ] {
        assert!(
            !allowed(&doc, schema, &body),
            "{route} {body}: the schema should refuse it"
        );
        let (status, answer) = post(&state, route, &body).await;
        assert_eq!(status, StatusCode::UNPROCESSABLE_ENTITY, "{route} {body}: {answer}");
        assert_eq!(answer["field"], field, "{route} {body}: {answer}");
    }
}
