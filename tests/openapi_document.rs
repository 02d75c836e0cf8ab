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
