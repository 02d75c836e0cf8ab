//! The command-line operations: one JSON request in, one JSON response out.
//!
//! The bodies are exactly those of the HTTP API ([`crate::api`]), so the two cannot disagree.

use std::io::Read;
use std::path::Path;

use serde::Serialize;

use crate::api::error::parse;
use crate::api::{ApiError, Context, decision, ops};
use crate::model::simulate::Cancel;

/// Which operation a command runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Operation {
    Simulate,
    AccidentSpeed,
    Sweep,
    AccidentProbability,
    CharacteristicWind,
    SpeedLimits,
}

/// Reads a request from a file, or from standard input when `path` is `None` or `-`.
pub fn read_input(path: Option<&Path>) -> std::io::Result<Vec<u8>> {
    match path {
        Some(p) if p != Path::new("-") => std::fs::read(p),
        _ => {
            let mut buf = Vec::new();
            std::io::stdin().read_to_end(&mut buf)?;
            Ok(buf)
        }
    }
}

/// Runs one operation on a request body and returns the response as pretty JSON.
pub fn execute(op: Operation, body: &[u8], ctx: &Context) -> Result<String, ApiError> {
    fn json<T: Serialize>(v: &T) -> String {
        serde_json::to_string_pretty(v).unwrap_or_default()
    }
    Ok(match op {
        Operation::Simulate => json(&ops::run_simulate(
            &ops::plan_simulate(&parse(body)?, ctx)?,
            &Cancel::new(),
        )?),
        Operation::AccidentSpeed => json(&ops::run_accident_speed(
            &ops::plan_accident_speed(&parse(body)?, ctx)?,
            &Cancel::new(),
        )?),
        Operation::Sweep => json(&ops::run_sweep(&ops::plan_sweep(&parse(body)?, ctx)?, &Cancel::new())?),
        Operation::AccidentProbability => json(&decision::run_accident_probability(
            &decision::plan_accident_probability(&parse(body)?, ctx)?,
            &Cancel::new(),
        )?),
        Operation::CharacteristicWind => json(&decision::run_characteristic_wind(
            &decision::plan_characteristic_wind(&parse(body)?, ctx)?,
            &Cancel::new(),
        )?),
        Operation::SpeedLimits => json(&decision::run_speed_limits(
            &decision::plan_speed_limits(&parse(body)?, ctx)?,
            &Cancel::new(),
        )?),
    })
}

/// The error as a JSON object for standard error: `{error, field, message, allowed}`.
pub fn error_json(e: &ApiError) -> String {
    let v = match e {
        ApiError::Malformed(f) => {
            serde_json::json!({"error": "malformed_request", "field": f.field, "message": f.message, "allowed": f.allowed})
        }
        ApiError::Invalid(f) => {
            serde_json::json!({"error": "invalid_request", "field": f.field, "message": f.message, "allowed": f.allowed})
        }
        ApiError::Model(m) => serde_json::json!({"error": "model_error", "message": m.to_string()}),
    };
    serde_json::to_string_pretty(&v).unwrap_or_default()
}

/// A minimal HTTP/1.1 GET of `url` (`http://host:port/path`), true on a 200 answer within 2 s.
///
/// The container image has no curl; its health check runs `gustlimit healthcheck`.
pub fn healthcheck(url: &str) -> bool {
    use std::io::{Read, Write};
    use std::net::{TcpStream, ToSocketAddrs};
    use std::time::Duration;
    let Some(rest) = url.strip_prefix("http://") else {
        return false;
    };
    let (authority, path) = rest
        .split_once('/')
        .map(|(a, p)| (a, format!("/{p}")))
        .unwrap_or((rest, "/".into()));
    let Some(addr) = authority.to_socket_addrs().ok().and_then(|mut a| a.next()) else {
        return false;
    };
    let Ok(mut stream) = TcpStream::connect_timeout(&addr, Duration::from_secs(2)) else {
        return false;
    };
    let _ = stream.set_read_timeout(Some(Duration::from_secs(2)));
    if write!(
        stream,
        "GET {path} HTTP/1.1\r\nHost: {authority}\r\nConnection: close\r\n\r\n"
    )
    .is_err()
    {
        return false;
    }
    let mut head = [0u8; 12];
    stream.read_exact(&mut head).is_ok() && head.starts_with(b"HTTP/1.1 200")
}
