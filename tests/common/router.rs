//! Requests through the service's router (`tower::ServiceExt::oneshot`), as axum's examples
//! drive `fn app()`: one helper for every test crate that calls the service in process.

use axum::body::{Body, to_bytes};
use axum::http::{HeaderMap, Request, StatusCode};
use gustlimit::service::{AppState, app};
use serde_json::Value;
use tower::ServiceExt;

/// An answer: status, headers and the whole body.
pub struct Reply {
    pub status: StatusCode,
    pub headers: HeaderMap,
    pub body: Vec<u8>,
}

impl Reply {
    /// The body as JSON (a panic naming the body when it is not).
    pub fn json(&self) -> Value {
        serde_json::from_slice(&self.body)
            .unwrap_or_else(|e| panic!("not JSON ({e}): {}", String::from_utf8_lossy(&self.body)))
    }

    /// The body as text.
    pub fn text(&self) -> String {
        String::from_utf8(self.body.clone()).expect("a UTF-8 body")
    }

    /// A header's value, if present and text.
    pub fn header(&self, name: &str) -> Option<&str> {
        self.headers.get(name).and_then(|v| v.to_str().ok())
    }

    /// The `content-type`, or "".
    pub fn content_type(&self) -> &str {
        self.header("content-type").unwrap_or("")
    }
}

/// A service on the default configuration with its sites' tables computed, as a started
/// service has them once `/readyz` answers: computed once per test binary, shared by every
/// state it returns.
pub fn ready_state() -> AppState {
    static CONFIG: std::sync::OnceLock<gustlimit::service::config::Config> = std::sync::OnceLock::new();
    let config = CONFIG.get_or_init(|| {
        let c = gustlimit::service::config::Config::default();
        c.site_list
            .compute_all(&c.context())
            .expect("the sites' tables compute");
        c
    });
    AppState::new(config.clone())
}

/// The embedded sites of [`ready_state`], their tables, exposures and audits computed (once for
/// the whole run), and the context they were computed in.
pub fn ready_sites() -> (gustlimit::api::sites::Sites, gustlimit::api::Context) {
    let state = ready_state();
    ((*state.sites).clone(), (*state.ctx).clone())
}

/// [`ready_state`] with an hour for each request: for tests that check what an answer says,
/// however busy the machine is, not how soon it comes (the 30 s default can pass on a busy
/// two-core machine for a 2,000-entry advisory run beside other tests).
pub fn ready_state_unhurried() -> AppState {
    let mut config = (*ready_state().config).clone();
    config.server.request_timeout_s = 3600.0;
    AppState::new(config)
}

/// Sends `method uri` with `headers` and `body` to a router of `state`.
pub async fn send(state: &AppState, method: &str, uri: &str, headers: &[(&str, &str)], body: &str) -> Reply {
    let mut request = Request::builder().method(method).uri(uri);
    for (k, v) in headers {
        request = request.header(*k, *v);
    }
    let response = app(state.clone())
        .oneshot(request.body(Body::from(body.to_string())).unwrap())
        .await
        .unwrap();
    let status = response.status();
    let headers = response.headers().clone();
    let body = to_bytes(response.into_body(), usize::MAX).await.unwrap().to_vec();
    Reply { status, headers, body }
}

/// Sends `method uri` with a JSON `body` (`content-type: application/json`).
pub async fn send_json(state: &AppState, method: &str, uri: &str, body: &str) -> Reply {
    send(state, method, uri, &[("content-type", "application/json")], body).await
}

/// POSTs a JSON `body` to `uri`.
pub async fn post_json(state: &AppState, uri: &str, body: &str) -> Reply {
    send_json(state, "POST", uri, body).await
}
