//! The live state is authenticated: a token altered in any way, re-encoded with other numbers,
//! of another site or of another version of the site's table is refused (409 naming `state`),
//! and a genuine token works on every replica that shares the key.

use gustlimit::api::sites::{PostingsRequest, ReadingBlock, Sites, StateKey, postings_at};
use gustlimit::api::{ApiError, Context};

/// A small site (one class, one sector, two bands): its table is quick to compute for each of
/// the replicas below.
const EXAMPLE: &str = r#"
name = "example-bridge"
description = "A test site"
deck_bearing_deg = 60.0
road_class = "none"
gust_ladder_ms = [15.0, 25.0]
mean_to_gust_factor = 1.5
direction_sector_deg = 90.0

[hysteresis]
hold_s = 1200.0
margin_ms = 2.0
stale_after_s = 900.0

[[vehicle_classes]]
name = "lorry"
preset = "xu-guo-truck"

[[vehicle_classes]]
name = "lorry, soft suspension"
preset = "xu-guo-truck"
suspension_scale = 0.5
"#;
/// 2026-12-15T17:00:00Z: the live calls' clock.
const NOW_S: f64 = 1_797_354_000.0;

fn key(secret: char) -> StateKey {
    StateKey::from_secret(&secret.to_string().repeat(40)).unwrap()
}

/// A replica: the example site and a copy of it named `other-bridge`, with the tables computed.
fn replica(key: StateKey, example: &str) -> Sites {
    let ctx = Context::default();
    let other = example.replace("name = \"example-bridge\"", "name = \"other-bridge\"");
    let sites = Sites::from_files_keyed(
        [
            ("example-bridge.toml".to_string(), example.to_string()),
            ("other-bridge.toml".to_string(), other),
        ],
        &ctx,
        key,
    )
    .unwrap();
    sites.compute_all(&ctx).unwrap();
    sites
}

fn call(sites: &Sites, site: &str, state: Option<String>, time: &str, gust_ms: f64) -> Result<String, ApiError> {
    let req = PostingsRequest {
        state,
        readings: vec![ReadingBlock {
            time: time.into(),
            gust_ms: Some(gust_ms),
            mean_ms: None,
            direction_from_deg: 330.0,
        }],
        as_of: None,
    };
    postings_at(sites.get(site).unwrap(), &req, &Context::default(), NOW_S).map(|a| a.state)
}

fn refused(answer: Result<String, ApiError>, why: &str) {
    match answer {
        Err(ApiError::Conflict(f)) => {
            assert_eq!(f.field, "state");
            assert!(f.message.contains(why), "{}", f.message);
        }
        other => panic!("not refused: {other:?}"),
    }
}

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

#[test]
fn an_altered_or_foreign_token_is_refused_and_a_genuine_one_works_on_a_replica() {
    let a = replica(key('k'), EXAMPLE);
    // A 27 m/s gust closes the bridge; the token carries that.
    let token = call(&a, "example-bridge", None, "2026-12-15T16:40:00Z", 27.0).unwrap();
    assert!(token.starts_with("v2."));
    // A second replica with the same key takes it: a 5 m/s reading a minute later holds.
    let b = replica(key('k'), EXAMPLE);
    assert!(call(&b, "example-bridge", Some(token.clone()), "2026-12-15T16:41:00Z", 5.0).is_ok());
    // A flipped byte anywhere in the payload or the tag.
    for at in [5, token.len() / 2, token.len() - 3] {
        let mut bytes = token.clone().into_bytes();
        bytes[at] = if bytes[at] == b'a' { b'b' } else { b'a' };
        let flipped = String::from_utf8(bytes).unwrap();
        refused(
            call(&a, "example-bridge", Some(flipped), "2026-12-15T16:41:00Z", 5.0),
            "not a state",
        );
    }
    // The payload re-encoded with the steps set to 0 (open) and the hold cleared, the tag kept.
    let (payload, tag) = token["v2.".len()..].split_once('.').unwrap();
    let bytes: Vec<u8> = (0..payload.len())
        .step_by(2)
        .map(|i| u8::from_str_radix(&payload[i..i + 2], 16).unwrap())
        .collect();
    let mut state: serde_json::Value = serde_json::from_slice(&bytes).unwrap();
    for class in state["memory"]["classes"].as_array_mut().unwrap() {
        assert_ne!(class["step"], 0, "the gust put every class above the first step");
        class["step"] = 0.into();
        class["clear_since_s"] = serde_json::Value::Null;
    }
    state["memory"]["last_time_s"] = serde_json::Value::Null;
    let forged = format!("v2.{}.{tag}", hex(&serde_json::to_vec(&state).unwrap()));
    refused(
        call(&a, "example-bridge", Some(forged), "2026-12-15T16:41:00Z", 5.0),
        "not a state",
    );
    // Another key (a replica not configured alike), another site, another table.
    let c = replica(key('j'), EXAMPLE);
    refused(
        call(&c, "example-bridge", Some(token.clone()), "2026-12-15T16:41:00Z", 5.0),
        "not a state",
    );
    refused(
        call(&a, "other-bridge", Some(token.clone()), "2026-12-15T16:41:00Z", 5.0),
        "another site",
    );
    let edited = EXAMPLE.replace("hold_s = 1200.0", "hold_s = 600.0");
    let d = replica(key('k'), &edited);
    refused(
        call(&d, "example-bridge", Some(token), "2026-12-15T16:41:00Z", 5.0),
        "another version",
    );
}
