//! Each operation's one definition (`api::operation::Operation`) agrees with what the service
//! documents and the command line takes: its route is in the OpenAPI document, its subcommand
//! exists, and its answer's schema states the `cached` flag exactly when it is cached.

use std::process::Command;

use gustlimit::api::operation::Operation;
use gustlimit::api::{decision, ops};
use serde_json::Value;

fn check<O: Operation>(doc: &Value) {
    let path = format!("/{}", O::NAME);
    let post = &doc["paths"][&path]["post"];
    assert!(post.is_object(), "{path} is not a documented POST");
    let answer = post["responses"]["200"]["content"]["application/json"]["schema"]["$ref"]
        .as_str()
        .unwrap_or_else(|| panic!("{path}: no JSON answer schema"));
    let name = answer.rsplit('/').next().unwrap();
    let flagged = doc["components"]["schemas"][name]["properties"]["cached"].is_object();
    assert_eq!(flagged, O::CACHED, "{path}: the cached flag documented for {name}");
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

#[test]
fn every_operation_is_routed_documented_and_a_subcommand() {
    let doc = gustlimit::service::openapi();
    check::<ops::Simulate>(&doc);
    check::<ops::AccidentSpeed>(&doc);
    check::<ops::Sweep>(&doc);
    check::<decision::AccidentProbability>(&doc);
    check::<decision::CrossingProbability>(&doc);
    check::<decision::CharacteristicWind>(&doc);
    check::<decision::SpeedLimits>(&doc);
}
