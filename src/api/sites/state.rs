//! The state a live call hands its client and takes back: an authenticated token.
//!
//! `POST /sites/{name}/postings` is stateless (any replica answers any call): the rule's memory
//! between calls travels with the client as a token, `v3.<payload>.<tag>`, both lower-case hex
//! (one encoding per state: upper case is refused). The payload is the JSON of the site's name,
//! its table's identity ([`super::Site::table_id`]), when it was issued (the service's clock)
//! and the rule's [`State`]; the tag is HMAC-SHA256 of the payload under the service's state key
//! (`sites.state_key`, which replicas must share). A token whose tag does not verify (any byte
//! changed, or a payload re-encoded with other numbers), a genuine token of another site or of
//! a table of another version, and one issued longer ago than `limits.max_state_age_s` are all
//! refused with one and the same message ([`TokenRefused`]): the refusal confirms nothing about
//! what the token holds. A refused token is never an error to the control room: the call goes
//! on from a new state, which starts strict (`model::operating`).
//!
//! What a token cannot prevent: a client replaying an older genuine token of its own (the
//! service keeps no memory between calls to tell). What it can do is never post less strictly
//! than the readings sent with it demand; docs/reliability.md says what a deployment should do
//! about the rest.

use std::sync::{Arc, OnceLock};

use hmac::{KeyInit, Mac};
use serde::{Deserialize, Serialize};
use sha2::Sha256;

use crate::model::operating::State;

/// The version of the state this build writes and reads: the token's prefix.
pub const STATE_PREFIX: &str = "v3.";

/// The longest state token (characters): a state holds a few numbers per class, and under a
/// count trigger the readings that may still count ([`worst_case_chars`] bounds a site's).
pub const STATE_MAX_CHARS: usize = 32_768;

/// The most characters a token of a site's state can take: `classes` classes, each holding at
/// most `pending_per_class` readings that may still count toward a count trigger. In the JSON a
/// class's fixed fields take at most 150 bytes (its settling run included) and a reading 34
/// (`[time,step,weight],` with the time as serde writes an f64, at most 24 characters); the
/// site's and table's names, the issue time, the last reading and the frame take at most 350;
/// the hex doubles every byte, and the tag and prefix add 67.
pub fn worst_case_chars(classes: usize, pending_per_class: usize) -> usize {
    2 * (350 + classes * (150 + 34 * pending_per_class)) + 67
}

/// The fewest bytes of a configured state key.
pub const STATE_KEY_MIN_BYTES: usize = 32;

/// The secret a token's tag is made with. Its `Debug` shows no byte of it.
#[derive(Clone)]
pub struct StateKey {
    bytes: Arc<[u8]>,
    /// Whether the key was made at random at start-up (replicas then cannot share states).
    pub random: bool,
}

impl std::fmt::Debug for StateKey {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("StateKey")
            .field("random", &self.random)
            .finish_non_exhaustive()
    }
}

/// The process's random key: one for every [`StateKey::default`], made on first use.
static RANDOM_KEY: OnceLock<Arc<[u8]>> = OnceLock::new();

impl Default for StateKey {
    /// A random key, the same for the whole process.
    fn default() -> Self {
        let bytes = RANDOM_KEY
            .get_or_init(|| {
                let mut key = [0u8; 32];
                getrandom::fill(&mut key).expect("the operating system gives random bytes");
                Arc::from(&key[..])
            })
            .clone();
        Self { bytes, random: true }
    }
}

/// Why a configured key was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("sites.state_key has {0} bytes; at least {STATE_KEY_MIN_BYTES} (e.g. `openssl rand -hex 32`)")]
pub struct ShortKey(pub usize);

impl StateKey {
    /// A configured secret (its bytes as written), at least [`STATE_KEY_MIN_BYTES`] long.
    pub fn from_secret(secret: &str) -> Result<Self, ShortKey> {
        if secret.len() < STATE_KEY_MIN_BYTES {
            return Err(ShortKey(secret.len()));
        }
        Ok(Self {
            bytes: Arc::from(secret.as_bytes()),
            random: false,
        })
    }

    fn mac(&self) -> hmac::Hmac<Sha256> {
        <hmac::Hmac<Sha256> as KeyInit>::new_from_slice(&self.bytes).expect("HMAC takes a key of any length")
    }
}

/// What a token carries.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SiteState {
    pub site: String,
    /// The identity of the table the state's steps index ([`super::Site::table_id`]).
    pub table: String,
    /// When the service issued it (s since the Unix epoch, the service's clock).
    pub issued_s: f64,
    pub memory: State,
}

/// A token refused: whatever the reason, one message, so that the refusal tells a forger
/// nothing (neither whether a tag verified nor which site a genuine token is of).
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error(
    "not a state this service issued for this site and its current table within limits.max_state_age_s; the call went on from a new state, which starts at the strictest posting"
)]
pub struct TokenRefused;

fn hex(bytes: &[u8]) -> String {
    let mut s = String::with_capacity(2 * bytes.len());
    for b in bytes {
        s.push_str(&format!("{b:02x}"));
    }
    s
}

/// The bytes of lower-case hex: one spelling per byte, so one token per state.
fn unhex(s: &str) -> Option<Vec<u8>> {
    if !s.len().is_multiple_of(2) || !s.bytes().all(|b| matches!(b, b'0'..=b'9' | b'a'..=b'f')) {
        return None;
    }
    (0..s.len())
        .step_by(2)
        .map(|i| u8::from_str_radix(&s[i..i + 2], 16).ok())
        .collect()
}

/// The token of a state.
pub fn encode(state: &SiteState, key: &StateKey) -> String {
    let payload = serde_json::to_vec(state).expect("a state serialises");
    let mut mac = key.mac();
    mac.update(&payload);
    let tag = mac.finalize().into_bytes();
    format!("{STATE_PREFIX}{}.{}", hex(&payload), hex(&tag))
}

/// Where a token must come from to be taken: the site, its table, the key, the service's clock
/// now (s since the Unix epoch) and the oldest issue time taken (`limits.max_state_age_s`).
#[derive(Debug, Clone, Copy)]
pub struct Issuer<'a> {
    pub key: &'a StateKey,
    pub site: &'a str,
    pub table: &'a str,
    pub now_s: f64,
    pub max_age_s: f64,
}

/// The state of a token `issuer` issued, at most `max_age_s` ago (and not from the future).
pub fn decode(token: &str, issuer: &Issuer) -> Result<SiteState, TokenRefused> {
    if token.len() > STATE_MAX_CHARS {
        return Err(TokenRefused);
    }
    let (payload, tag) = token
        .strip_prefix(STATE_PREFIX)
        .and_then(|rest| rest.split_once('.'))
        .ok_or(TokenRefused)?;
    let (payload, tag) = (unhex(payload).ok_or(TokenRefused)?, unhex(tag).ok_or(TokenRefused)?);
    let mut mac = issuer.key.mac();
    mac.update(&payload);
    // Constant time: how far a guess matched says nothing.
    mac.verify_slice(&tag).map_err(|_| TokenRefused)?;
    let state: SiteState = serde_json::from_slice(&payload).map_err(|_| TokenRefused)?;
    let age_s = issuer.now_s - state.issued_s;
    if state.site != issuer.site || state.table != issuer.table || !(0.0..=issuer.max_age_s).contains(&age_s) {
        return Err(TokenRefused);
    }
    Ok(state)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::operating::{ClassState, Exceedance, Reading, Settling};

    fn state() -> SiteState {
        SiteState {
            site: "a".into(),
            table: "t1".into(),
            issued_s: 1000.0,
            memory: State {
                last: Some(Reading {
                    time_s: 100.0,
                    gust_ms: 12.5,
                    deck_angle_deg: 90.0,
                }),
                classes: vec![ClassState {
                    step: 3,
                    clear_since_s: None,
                    ..ClassState::default()
                }],
            },
        }
    }

    fn issuer(key: &StateKey) -> Issuer<'_> {
        Issuer {
            key,
            site: "a",
            table: "t1",
            now_s: 1060.0,
            max_age_s: 3600.0,
        }
    }

    #[test]
    fn a_token_round_trips_and_any_change_is_refused() {
        let key = StateKey::from_secret(&"k".repeat(32)).unwrap();
        let token = encode(&state(), &key);
        assert_eq!(decode(&token, &issuer(&key)), Ok(state()));
        // Every single character changed (to another hex digit, or to upper case) is refused.
        for i in STATE_PREFIX.len()..token.len() {
            let bytes = token.clone().into_bytes();
            if bytes[i] == b'.' {
                continue;
            }
            for other in [
                if bytes[i] == b'0' { b'1' } else { b'0' },
                bytes[i].to_ascii_uppercase(),
            ] {
                if other == bytes[i] {
                    continue;
                }
                let mut altered = bytes.clone();
                altered[i] = other;
                let altered = String::from_utf8(altered).unwrap();
                assert_eq!(decode(&altered, &issuer(&key)), Err(TokenRefused), "at {i}");
            }
        }
        // A payload re-encoded with another step, with the old tag, is refused.
        let (_, tag) = token.rsplit_once('.').unwrap();
        let mut edited = state();
        edited.memory.classes[0].step = 0;
        let forged = format!("{STATE_PREFIX}{}.{tag}", hex(&serde_json::to_vec(&edited).unwrap()));
        assert_eq!(decode(&forged, &issuer(&key)), Err(TokenRefused));
        // Another key, another site, another table, too old, issued in the future: one refusal.
        let other = StateKey::from_secret(&"j".repeat(32)).unwrap();
        assert_eq!(decode(&token, &issuer(&other)), Err(TokenRefused));
        for refused in [
            Issuer {
                site: "b",
                ..issuer(&key)
            },
            Issuer {
                table: "t2",
                ..issuer(&key)
            },
            Issuer {
                now_s: 1000.0 + 3600.5,
                ..issuer(&key)
            },
            Issuer {
                now_s: 999.0,
                ..issuer(&key)
            },
        ] {
            assert_eq!(decode(&token, &refused), Err(TokenRefused));
        }
        assert_eq!(
            decode(
                &token,
                &Issuer {
                    now_s: 1000.0 + 3600.0,
                    ..issuer(&key)
                }
            ),
            Ok(state())
        );
    }

    #[test]
    fn a_short_secret_is_refused_and_a_key_is_never_printed() {
        assert_eq!(StateKey::from_secret("short").unwrap_err(), ShortKey(5));
        let key = StateKey::from_secret("a-secret-of-at-least-thirty-two-bytes").unwrap();
        assert!(!format!("{key:?}").contains("secret"));
        assert!(StateKey::default().random && !key.random);
    }

    #[test]
    fn the_worst_case_bounds_a_full_state_s_token() {
        // Five classes, each at its strictest step with every run in progress and 60 readings
        // pending at the longest times, steps and weights serde writes: the token fits the
        // bound, and the bound the longest token taken.
        let long = -1.797_693_134_862_315_7e308;
        let class = ClassState {
            step: 21,
            clear_since_s: Some(-1.234_567_890_123_456_7e-300),
            pending: (0..60).map(|i| Exceedance(long + i as f64, 99, 10)).collect(),
            clear_max: 21,
            settling: Some(Settling {
                since_s: long,
                strictest: 21,
            }),
        };
        let state = SiteState {
            site: "s".repeat(64),
            table: "t".repeat(32),
            issued_s: long,
            memory: State {
                last: Some(Reading {
                    time_s: long,
                    gust_ms: -1.234_567_890_123_456_7e-300,
                    deck_angle_deg: -1.234_567_890_123_456_7e-300,
                }),
                classes: vec![class; 5],
            },
        };
        let key = StateKey::from_secret(&"k".repeat(32)).unwrap();
        let token = encode(&state, &key);
        assert!(
            token.len() <= worst_case_chars(10, 60),
            "{} > {}",
            token.len(),
            worst_case_chars(10, 60)
        );
        let issuer = Issuer {
            key: &key,
            site: &state.site,
            table: &state.table,
            now_s: long,
            max_age_s: 0.0,
        };
        assert_eq!(decode(&token, &issuer), Ok(state.clone()));
    }
}
