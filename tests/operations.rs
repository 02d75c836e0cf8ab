//! Each operation's one definition (`api::operation::Operation`) agrees with what the service
//! documents, does and the command line takes: its route is in the OpenAPI document, its
//! subcommand exists, and its answer's schema states the `cached` flag exactly when the
//! service, asked the same request twice, answers the second time from its cache.

use crate::common;

use std::process::Command;

use gustlimit::api::operation::Operation;
use gustlimit::api::{decision, ops};
use gustlimit::service::AppState;
use gustlimit::service::config::Config;
use serde_json::Value;

/// Whether the service answers `body`, sent a second time, from its cache: the `x-cache`
/// header and the answer's own `cached` field, which must agree.
async fn answered_from_cache(state: &AppState, path: &str, body: &str) -> bool {
    let first = common::router::post_json(state, path, body).await;
    assert!(first.status.is_success(), "{path}: {}", first.text());
    let again = common::router::post_json(state, path, body).await;
    assert!(again.status.is_success(), "{path}: {}", again.text());
    let header = again.header("x-cache") == Some("hit");
    let field = again.json()["cached"] == true;
    assert_eq!(header, field, "{path}: x-cache and the cached field disagree");
    header
}

async fn check<O: Operation>(doc: &Value, state: &AppState, body: &str) {
    let path = format!("/{}", O::NAME);
    let post = &doc["paths"][&path]["post"];
    assert!(post.is_object(), "{path} is not a documented POST");
    let answer = post["responses"]["200"]["content"]["application/json"]["schema"]["$ref"]
        .as_str()
        .unwrap_or_else(|| panic!("{path}: no JSON answer schema"));
    let name = answer.rsplit('/').next().unwrap();
    let flagged = doc["components"]["schemas"][name]["properties"]["cached"].is_object();
    let cached = answered_from_cache(state, &path, body).await;
    assert_eq!(flagged, cached, "{path}: the cached flag documented for {name}");
    let help = Command::new(env!("CARGO_BIN_EXE_gustlimit"))
        .args([O::NAME, "--help"])
        .output()
        .unwrap();
    assert!(help.status.success(), "no subcommand {}", O::NAME);
    assert_eq!(
        O::LABEL,
        O::NAME.replace('-', "_"),
        "the label is the name in snake case"
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn every_operation_is_routed_documented_and_a_subcommand() {
    let doc = gustlimit::service::openapi();
    let state = AppState::new(Config::default());
    // Small requests, smooth road where the operation allows one.
    check::<ops::Simulate>(
        &doc,
        &state,
        r#"{"vehicle_speed_kmh": 40, "gust_speed_ms": 20, "output": {"decimation": 50}}"#,
    )
    .await;
    check::<ops::AccidentSpeed>(&doc, &state, r#"{"gust_speed_ms": 20}"#).await;
    check::<ops::Sweep>(
        &doc,
        &state,
        r#"{"gust_speeds_ms": [15, 25], "suspension_scales": [100, 1]}"#,
    )
    .await;
    check::<decision::AccidentProbability>(
        &doc,
        &state,
        r#"{"gust_speed_ms": 25, "seeds": 2, "road": {"class": "very_good"}}"#,
    )
    .await;
    check::<decision::CrossingProbability>(
        &doc,
        &state,
        r#"{"gust_speed_ms": 20, "speeds": {"min_speed_kmh": 50, "step_kmh": 5, "count": 5}}"#,
    )
    .await;
    check::<decision::CharacteristicWind>(&doc, &state, r#"{"vehicle_speeds_kmh": [40, 80]}"#).await;
    check::<decision::SpeedLimits>(&doc, &state, r#"{"gust_ladder": [15, 20]}"#).await;
    // Both kinds were seen: the check can tell them apart.
    assert!(!answered_from_cache(&state, "/simulate", r#"{"vehicle_speed_kmh": 50, "gust_speed_ms": 20}"#).await);
    assert!(answered_from_cache(&state, "/accident-speed", r#"{"gust_speed_ms": 22}"#).await);
}
