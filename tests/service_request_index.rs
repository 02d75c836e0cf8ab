//! The cache's index by request bytes: a body answered before is answered again from it, a
//! body that differs only in spacing still finds its answer by the canonical key, failures
//! are not remembered, and the index is bounded as the cache is.

use crate::common;

use common::router::post_json;
use gustlimit::service::AppState;
use gustlimit::service::config::Config;
use serde_json::Value;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_body_answered_before_is_answered_again_from_the_index() {
    let state = AppState::new(Config::default());
    let body = r#"{"gust_speed_ms": 20}"#;
    let first = post_json(&state, "/accident-speed", body).await;
    assert_eq!(first.header("x-cache"), Some("miss"));
    state.cache.sync().await;
    assert_eq!(state.cache.request_entries(), 1);
    let again = post_json(&state, "/accident-speed", body).await;
    assert_eq!(again.header("x-cache"), Some("hit"));
    // The same answer as the solver's, but for the flag that says where it came from.
    let strip = |mut v: Value| {
        v.as_object_mut().unwrap().remove("cached");
        v
    };
    assert_eq!(strip(again.json()), strip(first.json()));
    assert_eq!(again.json()["cached"], Value::Bool(true));
    // Other spacing: not in the index, but the canonical key finds the answer.
    let spaced = post_json(&state, "/accident-speed", "{ \"gust_speed_ms\" : 20 }").await;
    assert_eq!(spaced.header("x-cache"), Some("hit"));
    assert_eq!(strip(spaced.json()), strip(first.json()));
    state.cache.sync().await;
    assert_eq!(state.cache.request_entries(), 2);
    // A refused body is not remembered, and is refused again.
    for _ in 0..2 {
        let bad = post_json(&state, "/accident-speed", r#"{"gust_speed_ms": -1}"#).await;
        assert_eq!(bad.status.as_u16(), 422);
    }
    state.cache.sync().await;
    assert_eq!(state.cache.request_entries(), 2);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_index_is_bounded_by_the_cache_settings() {
    let mut config = Config::default();
    config.cache.max_entries = 3;
    let state = AppState::new(config);
    for g in 0..12 {
        let body = format!(r#"{{"gust_speed_ms": {}}}"#, 15 + g);
        assert!(post_json(&state, "/accident-speed", &body).await.status.is_success());
    }
    state.cache.sync().await;
    assert!(state.cache.request_entries() <= 3, "{}", state.cache.request_entries());
    assert!(state.cache.entries() <= 3);
}
