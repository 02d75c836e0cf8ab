//! The operator's page at `/`: plain HTML, CSS and JavaScript embedded in the binary.
//!
//! It calls only this service's own endpoints, and its Content-Security-Policy says so to the
//! browser (`default-src 'self'`), so the page works on a closed network and cannot be made to
//! load anything from elsewhere.

use axum::Router;
use axum::http::{HeaderValue, header};
use axum::response::{IntoResponse, Response};
use axum::routing::get;

const INDEX_HTML: &str = include_str!("ui/index.html");
const APP_CSS: &str = include_str!("ui/app.css");
const APP_JS: &str = include_str!("ui/app.js");

/// Everything from this origin only; no inline script; no framing.
const CSP: &str = "default-src 'self'; script-src 'self'; style-src 'self'; img-src 'self' data:; connect-src 'self'; \
    base-uri 'none'; form-action 'self'; frame-ancestors 'none'";

fn asset(body: &'static str, content_type: &'static str) -> Response {
    let mut response = body.into_response();
    let h = response.headers_mut();
    h.insert(header::CONTENT_TYPE, HeaderValue::from_static(content_type));
    h.insert(header::CONTENT_SECURITY_POLICY, HeaderValue::from_static(CSP));
    h.insert(header::X_CONTENT_TYPE_OPTIONS, HeaderValue::from_static("nosniff"));
    h.insert(header::CACHE_CONTROL, HeaderValue::from_static("no-cache"));
    response
}

/// The page's routes: `/`, `/ui/app.css`, `/ui/app.js`.
pub fn routes<S: Clone + Send + Sync + 'static>() -> Router<S> {
    Router::new()
        .route("/", get(|| async { asset(INDEX_HTML, "text/html; charset=utf-8") }))
        .route(
            "/ui/app.css",
            get(|| async { asset(APP_CSS, "text/css; charset=utf-8") }),
        )
        .route(
            "/ui/app.js",
            get(|| async { asset(APP_JS, "text/javascript; charset=utf-8") }),
        )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_page_loads_nothing_from_another_origin() {
        for text in [INDEX_HTML, APP_CSS, APP_JS] {
            assert!(
                !text.contains("http://") && !text.contains("https://"),
                "an absolute URL"
            );
            assert!(!text.contains("//cdn"), "a CDN");
        }
        // Every request the script makes goes to a path of this service.
        for path in [
            "\"/vehicles\"",
            "\"/speed-limits\"",
            "\"/sweep?format=svg\"",
            "\"/simulate?format=svg\"",
            "\"/sites\"",
            "\"/replay\"",
        ] {
            assert!(APP_JS.contains(path), "{path}");
        }
        assert!(INDEX_HTML.contains("name=\"viewport\""));
    }
}
