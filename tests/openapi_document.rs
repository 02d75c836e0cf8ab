//! The committed OpenAPI document is the one the code generates. Regenerate it with
//! `cargo run --release -- openapi > openapi/openapi.json`.

#[test]
fn the_committed_openapi_document_matches_the_code() {
    let generated: serde_json::Value =
        serde_json::from_str(&gustlimit::service::openapi().to_pretty_json().unwrap()).unwrap();
    let committed: serde_json::Value =
        serde_json::from_str(include_str!("../openapi/openapi.json")).expect("openapi/openapi.json is JSON");
    assert!(
        generated == committed,
        "openapi/openapi.json is out of date: run `cargo run --release -- openapi > openapi/openapi.json`"
    );
}
