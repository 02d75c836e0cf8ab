//! The command-line operations: one JSON request in, one JSON response out.
//!
//! The bodies are exactly those of the HTTP API ([`crate::api`]), so the two cannot disagree.

use std::io::Read;
use std::path::Path;

use serde::Serialize;

use crate::api::error::parse;
use crate::api::{ApiError, Limits, ops};

/// Which operation a command runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Operation {
    Simulate,
    AccidentSpeed,
    Sweep,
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
pub fn execute(op: Operation, body: &[u8], limits: &Limits) -> Result<String, ApiError> {
    fn json<T: Serialize>(v: &T) -> String {
        serde_json::to_string_pretty(v).unwrap_or_default()
    }
    Ok(match op {
        Operation::Simulate => json(&ops::run_simulate(&ops::plan_simulate(&parse(body)?, limits)?)?),
        Operation::AccidentSpeed => json(&ops::run_accident_speed(&ops::plan_accident_speed(
            &parse(body)?,
            limits,
        )?)?),
        Operation::Sweep => json(&ops::run_sweep(&ops::plan_sweep(&parse(body)?, limits)?)?),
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
