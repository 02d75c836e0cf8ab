//! API keys: who may post readings, and who may read the system of record (`auth` of the
//! configuration). A client sends `Authorization: Bearer <key>`; the service keeps only each
//! key's SHA-256, compares the digest of the key sent with every configured one in constant
//! time, and never writes a key (or its digest) to the log: the log names the key's `name`.

use axum::http::{HeaderMap, header};
use sha2::Digest;

use super::config::{AuthConfig, ReadAccess, Role};
use super::error::AppError;

/// Who called: the name of the key, if one was sent and known.
#[derive(Debug, Clone, PartialEq)]
pub struct Caller {
    pub key: Option<String>,
}

/// The SHA-256 of `key`, in hex: what `auth.keys` holds.
pub fn digest_hex(key: &str) -> String {
    sha2::Sha256::digest(key.as_bytes())
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

/// Whether `a` and `b` are equal, in a time that does not depend on where they differ.
fn same_bytes(a: &[u8], b: &[u8]) -> bool {
    a.len() == b.len() && a.iter().zip(b).fold(0u8, |acc, (x, y)| acc | (x ^ y)) == 0
}

/// The key a request sends, if any (`Authorization: Bearer <key>`); a header of another scheme
/// is refused.
fn presented(headers: &HeaderMap) -> Result<Option<&str>, AppError> {
    let Some(value) = headers.get(header::AUTHORIZATION) else {
        return Ok(None);
    };
    let text = value.to_str().map_err(|_| AppError::Unauthorized {
        why: "the Authorization header is not text",
    })?;
    match text.split_once(' ') {
        Some((scheme, key)) if scheme.eq_ignore_ascii_case("bearer") && !key.trim().is_empty() => Ok(Some(key.trim())),
        _ => Err(AppError::Unauthorized {
            why: "the Authorization header is not `Bearer <key>`",
        }),
    }
}

/// Checks that the request may do what needs `role` (reads need a key only when
/// `auth.reads = "keyed"`).
pub fn authorize(auth: &AuthConfig, headers: &HeaderMap, role: Role) -> Result<Caller, AppError> {
    let key = presented(headers)?;
    let open = role == Role::Read && auth.reads == ReadAccess::Open;
    let Some(key) = key else {
        return if open {
            Ok(Caller { key: None })
        } else {
            Err(AppError::Unauthorized { why: "no key was sent" })
        };
    };
    let sent = hex_digest_bytes(&digest_hex(key));
    // Every configured key is compared, whichever matches, so the time says nothing of which.
    let mut found = None;
    for k in &auth.keys {
        if same_bytes(&hex_digest_bytes(&k.sha256.to_ascii_lowercase()), &sent) {
            found = Some(k);
        }
    }
    let Some(k) = found else {
        return Err(AppError::Unauthorized {
            why: "the key sent is not one of the service's",
        });
    };
    if k.role < role {
        return Err(AppError::Forbidden {
            key: k.name.clone(),
            needed: "ingest",
        });
    }
    Ok(Caller {
        key: Some(k.name.clone()),
    })
}

/// The bytes of a digest written in hex (a configured one is checked at start-up).
fn hex_digest_bytes(hex: &str) -> Vec<u8> {
    hex.as_bytes()
        .chunks(2)
        .map(|pair| u8::from_str_radix(std::str::from_utf8(pair).unwrap_or("00"), 16).unwrap_or(0))
        .collect()
}

/// A new key: 32 random bytes in hex (64 characters).
pub fn new_key() -> Result<String, getrandom::Error> {
    let mut bytes = [0u8; 32];
    getrandom::fill(&mut bytes)?;
    Ok(bytes.iter().map(|b| format!("{b:02x}")).collect())
}
