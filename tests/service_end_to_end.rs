//! The service on a real port: requests over TCP, then a graceful shutdown.

use std::io::{Read, Write};
use std::net::TcpStream;
use std::time::Duration;

use gustlimit::service::config::Config;

fn http(addr: std::net::SocketAddr, method: &str, path: &str, body: &str) -> (u16, String) {
    let mut s = TcpStream::connect(addr).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
    write!(
        s,
        "{method} {path} HTTP/1.1\r\nHost: {addr}\r\nContent-Type: application/json\r\nContent-Length: {}\r\nConnection: close\r\n\r\n{body}",
        body.len()
    )
    .unwrap();
    let mut out = String::new();
    s.read_to_string(&mut out).unwrap();
    let status = out.split_whitespace().nth(1).and_then(|c| c.parse().ok()).unwrap_or(0);
    let body = out
        .split_once("\r\n\r\n")
        .map(|(_, b)| b.to_string())
        .unwrap_or_default();
    (status, body)
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn serves_on_a_bound_port_and_drains_on_shutdown() {
    let mut config = Config::default();
    // No system of record: these tests keep no file.
    config.store.path = String::new();
    config.server.readiness_grace_s = 0.5;
    let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
    let addr = listener.local_addr().unwrap();
    let (stop_tx, stop_rx) = tokio::sync::oneshot::channel::<()>();
    let server = tokio::spawn(gustlimit::service::serve_with(config, listener, async {
        let _ = stop_rx.await;
    }));

    let (status, body) =
        tokio::task::spawn_blocking(move || http(addr, "POST", "/accident-speed", r#"{"gust_speed_ms": 25}"#))
            .await
            .unwrap();
    assert_eq!(status, 200, "{body}");
    let v: serde_json::Value = serde_json::from_str(&body).unwrap();
    assert_eq!(v["accident_speed_kmh"], 55.0);
    assert_eq!(v["accident_type"], "overturning");

    stop_tx.send(()).unwrap();
    // During the readiness grace /readyz turns 503 while the listener still answers (the stop
    // signal is seen asynchronously, so ask until it shows, well within the grace).
    let ready = tokio::task::spawn_blocking(move || {
        let deadline = std::time::Instant::now() + Duration::from_millis(400);
        loop {
            let (status, _) = http(addr, "GET", "/readyz", "");
            if status == 503 || std::time::Instant::now() > deadline {
                return status;
            }
            std::thread::sleep(Duration::from_millis(5));
        }
    })
    .await
    .unwrap();
    assert_eq!(ready, 503);
    let result = tokio::time::timeout(Duration::from_secs(5), server)
        .await
        .expect("the server stops")
        .unwrap();
    assert!(result.is_ok());
    assert!(TcpStream::connect(addr).is_err(), "the listener is closed");
}
