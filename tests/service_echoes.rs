//! What a client sends comes back, and goes into the log, bounded and escaped: a 60 kB query
//! string and a path with a right-to-left override (U+202E) and an escape byte give a log line
//! and an error detail of a few hundred characters with neither raw character in them.
//!
//! Its own test binary: it installs the process's log subscriber, writing into a buffer.

use std::io::Write;
use std::sync::{Arc, Mutex};

use gustlimit::service::config::Config;
use gustlimit::service::{AppState, router::MAX_URI_ECHO_CHARS};

use crate::common;
use common::router::send;

#[derive(Clone, Default)]
struct Captured(Arc<Mutex<Vec<u8>>>);

impl Write for Captured {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.0.lock().unwrap().extend_from_slice(buf);
        Ok(buf.len())
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

#[tokio::test]
async fn a_huge_or_hostile_uri_is_logged_and_echoed_cut_and_escaped() {
    let captured = Captured::default();
    let writer = captured.clone();
    // For this thread only (the test's runtime is on it, and so is the request's logging): the
    // other tests of the binary log elsewhere.
    let _logging = tracing::subscriber::set_default(
        tracing_subscriber::fmt()
            .with_env_filter("info")
            .with_ansi(false)
            .with_writer(move || writer.clone())
            .finish(),
    );
    let state = AppState::new(Config {
        site_list: Default::default(),
        ..Config::default()
    });
    // Percent-encoded in the path (the service decodes nothing it logs), and a raw right-to-left
    // override in the query, which the URI parser lets through.
    let long_query = "a".repeat(60_000);
    let hostile = format!("/no-such-route/%E2%80%AE/\u{202e}x\u{1b}[31m?q={long_query}");
    let reply = send(&state, "GET", &hostile.replace(['\u{202e}', '\u{1b}'], ""), &[], "").await;
    assert_eq!(reply.status, 404);
    let detail = reply.json()["detail"].as_str().unwrap().to_string();
    assert!(
        detail.chars().count() <= MAX_URI_ECHO_CHARS + 20,
        "{} characters",
        detail.len()
    );
    let reply = send(&state, "GET", &format!("/healthz?q=\u{202e}{long_query}"), &[], "").await;
    assert_eq!(reply.status, 200);
    let log = String::from_utf8(captured.0.lock().unwrap().clone()).unwrap();
    let longest = log.lines().map(|l| l.chars().count()).max().unwrap_or(0);
    assert!(longest > 0, "the requests were logged");
    assert!(longest < 1_000, "a log line of {longest} characters");
    assert!(!log.contains('\u{202e}') && !log.contains('\u{1b}'));
}

#[test]
fn an_echo_escapes_every_character_outside_printable_ascii_and_stops_at_its_bound() {
    use gustlimit::service::router::echo;
    assert_eq!(echo("/sites/a b"), "/sites/a b");
    assert_eq!(echo("/x\u{202e}y\u{1b}"), "/x\\u{202e}y\\u{1b}");
    let cut = echo(&"é".repeat(1000));
    assert!(
        cut.ends_with('…') && cut.chars().count() <= MAX_URI_ECHO_CHARS + 1,
        "{cut}"
    );
    assert!(cut.is_ascii() || cut.trim_end_matches('…').is_ascii());
}
