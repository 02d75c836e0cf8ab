//! The live state is authenticated: a token altered in any way, re-encoded with other numbers,
//! of another site, of another version of the site's table or older than the age limit is not
//! taken, with one message that confirms nothing, and the call starts strict (closed); a genuine
//! token works on every replica that shares the key.

use gustlimit::api::Context;
use gustlimit::api::sites::{PostingsRequest, PostingsResponse, ReadingBlock, Sites, StateKey, postings_at};
use gustlimit::model::operating::CLOSED;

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

/// A replica: the example site and a copy of it named `other-bridge`, with their tables computed.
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
    // A live call needs the table only (not the exposure a replay's costs read).
    for site in sites.iter() {
        site.compute(&ctx).unwrap();
    }
    sites
}

fn call_at(
    sites: &Sites,
    site: &str,
    state: Option<String>,
    (time, gust_ms): (&str, f64),
    now_s: f64,
) -> PostingsResponse {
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
    postings_at(sites.get(site).unwrap(), &req, &Context::default(), now_s).unwrap()
}

fn call(sites: &Sites, site: &str, state: Option<String>, time: &str, gust_ms: f64) -> PostingsResponse {
    call_at(sites, site, state, (time, gust_ms), NOW_S)
}

/// The state was not taken: the answer says so, in the one message every refusal gives, and
/// posts closed for every class (a 5 m/s reading posts the calm posting from a state it took).
fn refused(answer: PostingsResponse) {
    let why = answer.state_refused.as_deref().expect("the state was not taken");
    assert!(why.starts_with("not a state this service issued"), "{why}");
    assert!(answer.settling);
    assert!(answer.postings.iter().all(|p| p.posting == CLOSED), "{answer:?}");
}

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

#[test]
fn an_altered_or_foreign_token_is_refused_and_a_genuine_one_works_on_a_replica() {
    let a = replica(key('k'), EXAMPLE);
    // Twenty minutes of calm readings settle a new state, which starts closed.
    let mut token = None;
    for m in 20..=40 {
        token = Some(call(&a, "example-bridge", token, &format!("2026-12-15T16:{m:02}:00Z"), 3.0).state);
    }
    let token = token.unwrap();
    assert!(token.starts_with("v3."));
    // A second replica with the same key takes it: a 5 m/s reading a minute later posts the
    // calm posting, not closed.
    let b = replica(key('k'), EXAMPLE);
    let taken = call(&b, "example-bridge", Some(token.clone()), "2026-12-15T16:41:00Z", 5.0);
    assert_eq!(taken.state_refused, None);
    assert!(taken.postings.iter().all(|p| p.posting != CLOSED), "{taken:?}");
    // A flipped byte anywhere in the payload or the tag, or a digit in upper case.
    for at in [5, token.len() / 2, token.len() - 3] {
        let mut bytes = token.clone().into_bytes();
        bytes[at] = if bytes[at] == b'a' { b'b' } else { b'a' };
        let flipped = String::from_utf8(bytes).unwrap();
        refused(call(&a, "example-bridge", Some(flipped), "2026-12-15T16:41:00Z", 5.0));
    }
    let upper = format!("v3.{}", token["v3.".len()..].to_ascii_uppercase());
    refused(call(&a, "example-bridge", Some(upper), "2026-12-15T16:41:00Z", 5.0));
    // The payload of a closed state re-encoded with the steps set to 0 (open) and the hold
    // cleared, the tag kept.
    let closed = call(&a, "example-bridge", Some(token.clone()), "2026-12-15T16:41:00Z", 27.0).state;
    let (payload, tag) = closed["v3.".len()..].split_once('.').unwrap();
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
    let forged = format!("v3.{}.{tag}", hex(&serde_json::to_vec(&state).unwrap()));
    refused(call(&a, "example-bridge", Some(forged), "2026-12-15T16:42:00Z", 5.0));
    // Another key (a replica not configured alike), another site, another table, too old.
    let c = replica(key('j'), EXAMPLE);
    refused(call(
        &c,
        "example-bridge",
        Some(token.clone()),
        "2026-12-15T16:41:00Z",
        5.0,
    ));
    refused(call(
        &a,
        "other-bridge",
        Some(token.clone()),
        "2026-12-15T16:41:00Z",
        5.0,
    ));
    let edited = EXAMPLE.replace("hold_s = 1200.0", "hold_s = 600.0");
    let d = replica(key('k'), &edited);
    refused(call(
        &d,
        "example-bridge",
        Some(token.clone()),
        "2026-12-15T16:41:00Z",
        5.0,
    ));
    let a_day = Context::default().limits.max_state_age_s;
    refused(call_at(
        &a,
        "example-bridge",
        Some(token),
        ("2026-12-15T16:41:00Z", 5.0),
        NOW_S + a_day + 1.0,
    ));
}

#[test]
fn a_key_kept_in_a_file_survives_a_restart() {
    let dir = std::env::temp_dir().join(format!(
        "gustlimit-state-key-{}-{}",
        std::process::id(),
        std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .unwrap()
            .as_nanos()
    ));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("state.key");
    // The first start makes the file, readable by its owner only; the second reads it.
    let first = replica(gustlimit::service::config::state_key_from_file(&file).unwrap(), EXAMPLE);
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        assert_eq!(std::fs::metadata(&file).unwrap().permissions().mode() & 0o777, 0o600);
    }
    let token = call(&first, "example-bridge", None, "2026-12-15T16:40:00Z", 27.0).state;
    let restarted = replica(gustlimit::service::config::state_key_from_file(&file).unwrap(), EXAMPLE);
    let taken = call(
        &restarted,
        "example-bridge",
        Some(token.clone()),
        "2026-12-15T16:41:00Z",
        5.0,
    );
    assert_eq!(taken.state_refused, None);
    // A key of its own (the random default) refuses it.
    let other = replica(StateKey::default(), EXAMPLE);
    refused(call(&other, "example-bridge", Some(token), "2026-12-15T16:41:00Z", 5.0));
    std::fs::remove_dir_all(&dir).unwrap();
}
