//! The committed OpenAPI document is the one the code generates. Regenerate it with
//! `cargo run --release -- openapi > openapi/openapi.json`.

#[test]
fn the_committed_openapi_document_matches_the_code() {
    let generated = gustlimit::service::openapi();
    let committed: serde_json::Value =
        serde_json::from_str(include_str!("../openapi/openapi.json")).expect("openapi/openapi.json is JSON");
    assert!(
        generated == committed,
        "openapi/openapi.json is out of date: run `cargo run --release -- openapi > openapi/openapi.json`"
    );
}

/// Every `$ref` of a JSON value, with where it stands.
fn refs(v: &serde_json::Value, path: &str, out: &mut Vec<(String, String)>) {
    match v {
        serde_json::Value::Object(m) => {
            for (k, x) in m {
                if k == "$ref" {
                    out.push((path.to_string(), x.as_str().unwrap_or_default().to_string()));
                } else {
                    refs(x, &format!("{path}/{k}"), out);
                }
            }
        }
        serde_json::Value::Array(a) => {
            for (i, x) in a.iter().enumerate() {
                refs(x, &format!("{path}/{i}"), out);
            }
        }
        _ => {}
    }
}

#[test]
fn every_reference_of_the_document_resolves() {
    // A generator or validator stops at a dangling `$ref` (the `format` parameter's enum once
    // was one: `#[utoipa::path]` does not register the schemas of parameters).
    let doc: serde_json::Value = serde_json::from_str(include_str!("../openapi/openapi.json")).unwrap();
    let mut found = Vec::new();
    refs(&doc, "", &mut found);
    assert!(found.len() > 50, "the document uses references: {}", found.len());
    for (at, target) in &found {
        let pointer = target
            .strip_prefix('#')
            .unwrap_or_else(|| panic!("{at}: {target} is not local"));
        assert!(doc.pointer(pointer).is_some(), "{at}: {target} does not resolve");
    }
    assert!(found.iter().any(|(_, t)| t == "#/components/schemas/OutputFormat"));
}

/// `/openapi.json` of a service with `config`.
async fn served(config: gustlimit::service::config::Config) -> serde_json::Value {
    use tower::ServiceExt;
    let state = gustlimit::service::AppState::new(config);
    let response = gustlimit::service::app(state)
        .oneshot(
            axum::http::Request::get("/openapi.json")
                .body(axum::body::Body::empty())
                .unwrap(),
        )
        .await
        .unwrap();
    let bytes = axum::body::to_bytes(response.into_body(), usize::MAX).await.unwrap();
    serde_json::from_slice(&bytes).unwrap()
}

#[tokio::test]
async fn the_served_document_states_the_configured_limits() {
    let mut config = gustlimit::service::config::Config::default();
    config.limits.max_seeds = 7;
    config.limits.max_grid_points = 33;
    config.limits.max_window_s = 2.5;
    config.limits.max_road_points = 20_000;
    let doc = served(config.clone()).await;
    let schema = |name: &str, property: &str| doc[&"components"]["schemas"][name]["properties"][property].clone();
    assert_eq!(schema("AccidentProbabilityRequest", "seeds")["maximum"], 7);
    assert_eq!(
        schema("CharacteristicWindRequest", "vehicle_speeds_kmh")["maxItems"],
        33
    );
    assert_eq!(schema("CriteriaBlock", "window_s")["maximum"], 2.5);
    assert_eq!(schema("RoadBlock", "points")["maximum"], 20_000);
    // ... and validation refuses just past them, stating the same bound.
    let state = gustlimit::service::AppState::new(config);
    let req: gustlimit::api::request::AccidentProbabilityRequest =
        serde_json::from_str(r#"{"gust_speed_ms": 20, "seeds": 8}"#).unwrap();
    let e = gustlimit::api::decision::plan_accident_probability(&req, &state.ctx).unwrap_err();
    assert!(
        e.to_string().contains("seeds") && e.to_string().contains("[1, 7]"),
        "{e}"
    );
    // The defaults' document is the committed one.
    let default = served(gustlimit::service::config::Config::default()).await;
    let committed: serde_json::Value = serde_json::from_str(include_str!("../openapi/openapi.json")).unwrap();
    assert_eq!(
        default["components"]["schemas"]["AccidentProbabilityRequest"],
        committed["components"]["schemas"]["AccidentProbabilityRequest"]
    );
    assert_eq!(
        default["components"]["schemas"]["AccidentProbabilityRequest"]["properties"]["seeds"]["maximum"],
        1000
    );
}

#[test]
fn every_rule_is_stated_in_the_document_with_its_default() {
    // Each rule's bounds and default, read back from the committed document.
    let doc: serde_json::Value = serde_json::from_str(include_str!("../openapi/openapi.json")).unwrap();
    let limits = gustlimit::api::Limits::default();
    for rule in gustlimit::api::rules::RULES {
        for (schema, property) in rule.at {
            let mut s = &doc["components"]["schemas"][*schema];
            if !property.is_empty() {
                s = &s["properties"][*property];
            }
            let min_key = if rule.min_exclusive {
                "exclusiveMinimum"
            } else {
                "minimum"
            };
            assert_eq!(s[min_key].as_f64(), Some(rule.min), "{schema}.{property}: {s}");
            assert_eq!(
                s["maximum"].as_f64(),
                Some(rule.max_value(&limits)),
                "{schema}.{property}"
            );
            if let Some(d) = rule.default {
                assert_eq!(s["default"].as_f64(), Some(d()), "{schema}.{property}");
            }
        }
    }
}
