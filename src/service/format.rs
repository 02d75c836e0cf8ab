//! Content negotiation: JSON (the default), SVG charts or CSV tables of the same answer.
//!
//! The `format` query parameter (`json`, `svg`, `csv`) wins; otherwise the `Accept` header's
//! media ranges in order of their q-values: `image/svg+xml`, `text/csv`, and `application/json`
//! or a wildcard. An `Accept` that names only formats the route cannot give is answered 406;
//! one that names nothing known (e.g. `text/html`) gets JSON. The cache holds the JSON; a
//! picture or a table is drawn from it ([`draw`]) as a job of the bounded solver pool.

use axum::http::{HeaderMap, HeaderValue, header};
use axum::response::{IntoResponse, Response};
use serde::Deserialize;
use serde::de::DeserializeOwned;
use utoipa::{IntoParams, ToSchema};

use super::error::AppError;
pub use crate::api::render::{RenderError, Renderers};

/// An answer format.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, ToSchema)]
#[serde(rename_all = "lowercase")]
pub enum OutputFormat {
    /// `application/json` (the default).
    Json,
    /// `image/svg+xml`: a chart with axes labelled in units.
    Svg,
    /// `text/csv`: a header row of column names that end in their units, then one row per sample or row.
    Csv,
}

impl OutputFormat {
    fn media_type(self) -> &'static str {
        match self {
            OutputFormat::Json => "application/json",
            OutputFormat::Svg => "image/svg+xml",
            OutputFormat::Csv => "text/csv; charset=utf-8",
        }
    }

    /// The name as the `format` parameter takes it.
    pub fn name(self) -> &'static str {
        match self {
            OutputFormat::Json => "json",
            OutputFormat::Svg => "svg",
            OutputFormat::Csv => "csv",
        }
    }
}

/// The `format` query parameter.
#[derive(Debug, Clone, Default, Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
pub struct FormatQuery {
    /// `json` (default), `svg` or `csv`; takes precedence over the `Accept` header.
    pub format: Option<OutputFormat>,
}

/// Chooses the format of an answer; `allowed` always holds `Json`.
pub fn negotiate(
    query: Option<OutputFormat>,
    headers: &HeaderMap,
    allowed: &[OutputFormat],
) -> Result<OutputFormat, AppError> {
    let names = || allowed.iter().map(|f| f.name()).collect::<Vec<_>>().join(", ");
    if let Some(f) = query {
        return if allowed.contains(&f) {
            Ok(f)
        } else {
            Err(AppError::NotAcceptable {
                asked: f.name().into(),
                allowed: names(),
            })
        };
    }
    let Some(accept) = headers.get(header::ACCEPT).and_then(|v| v.to_str().ok()) else {
        return Ok(OutputFormat::Json);
    };
    // (format, q) of every known media range, in header order, then sorted by q (stable).
    let mut ranges: Vec<(Option<OutputFormat>, f64)> = accept
        .split(',')
        .map(|range| {
            let mut parts = range.split(';').map(str::trim);
            let media = parts.next().unwrap_or("").to_ascii_lowercase();
            let q = parts
                .filter_map(|p| p.strip_prefix("q="))
                .find_map(|v| v.parse::<f64>().ok())
                .unwrap_or(1.0);
            let format = match media.as_str() {
                "image/svg+xml" => Some(OutputFormat::Svg),
                "text/csv" => Some(OutputFormat::Csv),
                "application/json" | "application/*" | "*/*" | "application/problem+json" => Some(OutputFormat::Json),
                _ => None,
            };
            (format, q)
        })
        .filter(|(_, q)| *q > 0.0)
        .collect();
    ranges.sort_by(|a, b| b.1.total_cmp(&a.1));
    let known: Vec<OutputFormat> = ranges.iter().filter_map(|r| r.0).collect();
    match known.iter().find(|f| allowed.contains(f)) {
        Some(f) => Ok(*f),
        None if known.is_empty() => Ok(OutputFormat::Json),
        None => Err(AppError::NotAcceptable {
            asked: known.iter().map(|f| f.media_type()).collect::<Vec<_>>().join(", "),
            allowed: names(),
        }),
    }
}

/// Draws the answer (the JSON the solver or the cache produced) as SVG or CSV: the caller
/// runs this in the solver pool, since a chart of a large answer is real work.
pub fn draw<T>(json: &[u8], format: OutputFormat, renderers: &Renderers<T>) -> Result<String, RenderError>
where
    T: DeserializeOwned,
{
    let value: T = serde_json::from_slice(json).map_err(|e| RenderError::NotTheAnswer(e.to_string()))?;
    match format {
        OutputFormat::Svg => (renderers.svg)(&value),
        _ => Ok((renderers.csv)(&value)),
    }
}

/// A drawn answer as a response of its media type.
pub fn drawn_response(text: String, format: OutputFormat) -> Response {
    let mut response = text.into_response();
    response
        .headers_mut()
        .insert(header::CONTENT_TYPE, HeaderValue::from_static(format.media_type()));
    response
}

#[cfg(test)]
mod tests {
    use super::*;

    fn accept(v: &str) -> HeaderMap {
        let mut h = HeaderMap::new();
        h.insert(header::ACCEPT, HeaderValue::from_str(v).unwrap());
        h
    }

    const ALL: &[OutputFormat] = &[OutputFormat::Json, OutputFormat::Svg, OutputFormat::Csv];

    #[test]
    fn the_query_wins_then_the_accept_header_by_q_value() {
        use OutputFormat::*;
        assert_eq!(negotiate(Some(Csv), &accept("image/svg+xml"), ALL).unwrap(), Csv);
        assert_eq!(negotiate(None, &HeaderMap::new(), ALL).unwrap(), Json);
        assert_eq!(negotiate(None, &accept("image/svg+xml"), ALL).unwrap(), Svg);
        assert_eq!(
            negotiate(None, &accept("text/csv;q=0.5, image/svg+xml;q=0.9"), ALL).unwrap(),
            Svg
        );
        assert_eq!(negotiate(None, &accept("text/html, */*;q=0.8"), ALL).unwrap(), Json);
        assert_eq!(negotiate(None, &accept("text/html"), ALL).unwrap(), Json);
        assert_eq!(
            negotiate(None, &accept("image/svg+xml;q=0, text/csv"), ALL).unwrap(),
            Csv
        );
        // A route that only answers JSON.
        assert!(matches!(
            negotiate(None, &accept("image/svg+xml"), &[Json]),
            Err(AppError::NotAcceptable { .. })
        ));
        assert!(negotiate(Some(Svg), &HeaderMap::new(), &[Json]).is_err());
        assert_eq!(
            negotiate(None, &accept("image/svg+xml, application/json;q=0.1"), &[Json]).unwrap(),
            Json
        );
    }
}
