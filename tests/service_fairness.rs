//! No head-of-line blocking (issue 11, row 3): while the largest request the default budget
//! admits runs (a rough-road speed-limit ladder of ~40 million worst-case steps, several
//! seconds on two cores), a smooth `/accident-speed` still answers in under 50 ms at p99.
//!
//! One test in its own binary, so that no other test of this crate shares the cores with it.

use std::net::SocketAddr;
use std::time::{Duration, Instant};

use gustlimit::service::config::Config;
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::TcpStream;

/// The nine-band ladder of the docs' speed-limit examples, on the average road: near the default budget (45 million steps).
const LARGEST: &str = r#"{"gust_ladder": [10, 12.5, 15, 17.5, 20, 22.5, 25, 27.5, 30], "road": {"class": "average"}}"#;

/// POSTs `body` to `path` on a new connection; the status and the time to the whole answer.
async fn post(addr: SocketAddr, path: &str, body: &str) -> (u16, Duration) {
    let started = Instant::now();
    let mut s = TcpStream::connect(addr).await.unwrap();
    let request = format!(
        "POST {path} HTTP/1.1\r\nHost: t\r\ncontent-type: application/json\r\ncontent-length: {}\r\nconnection: close\r\n\r\n{body}",
        body.len()
    );
    s.write_all(request.as_bytes()).await.unwrap();
    let mut out = Vec::new();
    s.read_to_end(&mut out).await.unwrap();
    let code = std::str::from_utf8(&out[9..12]).unwrap().parse().unwrap();
    (code, started.elapsed())
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_small_request_answers_within_50_ms_at_p99_beside_the_largest_admitted_one() {
    let mut config = Config::default();
    // No system of record: these tests keep no file.
    config.store.path = String::new();
    config.log.level = "warn".into();
    config.server.request_timeout_s = 120.0;
    let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
    let addr = listener.local_addr().unwrap();
    tokio::spawn(gustlimit::service::serve_with(config, listener, std::future::pending()));

    // The large request is admitted (it is within the budget) and takes the large lane.
    let large = tokio::spawn(async move { post(addr, "/speed-limits", LARGEST).await });
    tokio::time::sleep(Duration::from_millis(300)).await;
    let mut latencies = Vec::new();
    let mut k = 0;
    while !large.is_finished() && k < 400 {
        // A new gust each time: never a cache hit.
        let body = format!(r#"{{"gust_speed_ms": {}}}"#, 15.0 + 0.01 * k as f64);
        let (code, took) = post(addr, "/accident-speed", &body).await;
        assert_eq!(code, 200);
        latencies.push(took);
        k += 1;
    }
    let (code, large_took) = large.await.unwrap();
    assert_eq!(code, 200, "the largest admitted request answers");
    assert!(
        latencies.len() >= 20,
        "the large request ended after {} small ones ({large_took:?}): too short to show anything",
        latencies.len()
    );
    latencies.sort();
    let p99 = latencies[(latencies.len() * 99).div_ceil(100) - 1];
    assert!(
        p99 < Duration::from_millis(50),
        "p99 {p99:?} of {} small requests beside a {large_took:?} one (median {:?})",
        latencies.len(),
        latencies[latencies.len() / 2]
    );
}
