//! The command-line operations: one JSON request in, one JSON response out.
//!
//! The bodies are exactly those of the HTTP API ([`crate::api`]), so the two cannot disagree.

use std::io::Read;
use std::path::Path;

use serde::Serialize;

use crate::api::operation::{self, Operation};
use crate::api::render::Renderers;
use crate::api::{ApiError, Context};
use crate::model::simulate::Cancel;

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

/// The format of a command's answer.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum Format {
    /// Pretty JSON (the default).
    #[default]
    Json,
    /// An SVG chart (as the service's `?format=svg`).
    Svg,
    /// A CSV table (as the service's `?format=csv`).
    Csv,
}

/// The answer in the chosen format (`renderers` is `None` for a JSON-only command).
fn emit<T: Serialize>(value: &T, format: Format, renderers: Option<Renderers<T>>) -> Result<String, ApiError> {
    let unavailable = || {
        ApiError::Invalid(crate::api::FieldError::new(
            "format",
            "not available for this command",
            Some("json".into()),
        ))
    };
    match (format, renderers) {
        (Format::Json, _) => Ok(serde_json::to_string_pretty(value).unwrap_or_default()),
        (Format::Svg, Some(r)) => (r.svg)(value).map_err(ApiError::Render),
        (Format::Csv, Some(r)) => Ok((r.csv)(value)),
        (_, None) => Err(unavailable()),
    }
}

/// Runs operation `O` on a request body and returns the answer in `format`.
pub fn execute<O: Operation>(body: &[u8], ctx: &Context, format: Format) -> Result<String, ApiError> {
    emit(
        &operation::answer::<O>(body, ctx, &Cancel::new())?,
        format,
        O::renderers(),
    )
}

/// The error as a JSON object for standard error: `{error, field, message, allowed}`, `error`
/// the same name as the HTTP problem type's ([`ApiError::kind`]).
/// A replay of `body` (a CSV record, or JSON: a `ReplayRequest`) for `site`, as pretty JSON.
pub fn replay(site: &gustlimit_site::Site, body: &[u8], ctx: &Context) -> Result<String, ApiError> {
    let text = String::from_utf8_lossy(body);
    let record = if text.trim_start().starts_with('{') {
        let request: gustlimit_site::ReplayRequest = crate::api::error::parse(body)?;
        gustlimit_site::Record::Readings(request.readings)
    } else {
        gustlimit_site::Record::Csv(text.into_owned())
    };
    let answer = gustlimit_site::replay(site, &record, ctx)?;
    Ok(serde_json::to_string_pretty(&answer).unwrap_or_default())
}

use crate::api::sites as gustlimit_site;

pub fn error_json(e: &ApiError) -> String {
    let field = e.field();
    let v = serde_json::json!({
        "error": e.kind().slug(),
        "field": field.as_ref().map(|f| &f.field),
        "message": e.to_string(),
        "allowed": field.as_ref().and_then(|f| f.allowed.as_ref()),
    });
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
