//! SIGTERM during in-flight solves, against the real binary: `/readyz` turns 503 first, the
//! in-flight requests finish and are answered, new connections are then refused, and the
//! process exits 0 within the drain limit.

use std::io::{Read, Write};
use std::net::{SocketAddr, TcpListener, TcpStream};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn free_port() -> u16 {
    TcpListener::bind("127.0.0.1:0").unwrap().local_addr().unwrap().port()
}

fn http(addr: SocketAddr, method: &str, path: &str, body: &str) -> std::io::Result<(u16, String)> {
    let mut s = TcpStream::connect_timeout(&addr, Duration::from_secs(2))?;
    s.set_read_timeout(Some(Duration::from_secs(30)))?;
    write!(
        s,
        "{method} {path} HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\nContent-Length: {}\r\nConnection: close\r\n\r\n{body}",
        body.len()
    )?;
    let mut out = String::new();
    s.read_to_string(&mut out)?;
    let status = out.split_whitespace().nth(1).and_then(|c| c.parse().ok()).unwrap_or(0);
    Ok((
        status,
        out.split_once("\r\n\r\n")
            .map(|(_, b)| b.to_string())
            .unwrap_or_default(),
    ))
}

/// The release binary serving on `addr` with `env` (and no `RUST_LOG`), its standard output
/// to `stdout`, once `/healthz` answers.
fn serve(addr: SocketAddr, env: &[(&str, &str)], stdout: Stdio) -> std::process::Child {
    let child = Command::new(env!("CARGO_BIN_EXE_gustlimit"))
        .arg("serve")
        .env("GUSTLIMIT_SERVER__BIND", "127.0.0.1")
        .env("GUSTLIMIT_SERVER__PORT", addr.port().to_string())
        // No system of record: these tests are of the shutdown, and keep no file.
        .env("GUSTLIMIT_STORE__PATH", "")
        .envs(env.iter().copied())
        .env_remove("RUST_LOG")
        .stdout(stdout)
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let started = Instant::now();
    while http(addr, "GET", "/healthz", "").is_err() {
        assert!(started.elapsed() < Duration::from_secs(10), "the service did not start");
        std::thread::sleep(Duration::from_millis(20));
    }
    child
}

#[test]
fn sigterm_drains_in_flight_solves_and_exits_zero() {
    let port = free_port();
    let addr: SocketAddr = format!("127.0.0.1:{port}").parse().unwrap();
    let mut child = serve(
        addr,
        &[
            ("GUSTLIMIT_SERVER__READINESS_GRACE_S", "0.5"),
            ("GUSTLIMIT_SERVER__SHUTDOWN_DRAIN_S", "20"),
            ("GUSTLIMIT_LOG__LEVEL", "warn"),
        ],
        Stdio::null(),
    );

    // Two slow searches (a climb on a rough road with a fine time step: about a second each).
    let slow = |seed: u64| {
        format!(
            r#"{{"gust_speed_ms": 10, "road": {{"class": "very_good", "seed": {seed}}}, "solver": {{"dt_s": 0.0002}}}}"#
        )
    };
    let in_flight: Vec<_> = (1..=2)
        .map(|seed| {
            let body = slow(seed);
            std::thread::spawn(move || {
                let t = Instant::now();
                (http(addr, "POST", "/accident-speed", &body), t.elapsed())
            })
        })
        .collect();
    std::thread::sleep(Duration::from_millis(150));
    let term_sent = Instant::now();
    // SAFETY: kill takes no pointers; the pid is our own child's.
    let killed = unsafe { libc::kill(child.id() as libc::pid_t, libc::SIGTERM) };
    assert_eq!(killed, 0);

    // Readiness turns 503 first, while the listener still answers.
    let deadline = Instant::now() + Duration::from_millis(400);
    let ready = loop {
        let (status, _) = http(addr, "GET", "/readyz", "").expect("the listener answers during the grace period");
        if status == 503 || Instant::now() > deadline {
            break status;
        }
        std::thread::sleep(Duration::from_millis(5));
    };
    assert_eq!(ready, 503);

    // The in-flight solves finish and are answered.
    for handle in in_flight {
        let (reply, took) = handle.join().unwrap();
        let (status, body) = reply.expect("the in-flight request was answered");
        assert_eq!(status, 200, "{body}");
        let v: serde_json::Value = serde_json::from_str(&body).unwrap();
        assert!(v["accident_speed_kmh"].is_number(), "{body}");
        assert!(
            took > Duration::from_millis(150),
            "the request was still in flight at SIGTERM"
        );
    }

    // The process exits 0 within the drain limit, and new connections are refused.
    let deadline = Instant::now() + Duration::from_secs(20);
    let status = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break status;
        }
        assert!(
            Instant::now() < deadline,
            "the service did not exit within the drain limit"
        );
        std::thread::sleep(Duration::from_millis(20));
    };
    assert_eq!(status.code(), Some(0));
    assert!(term_sent.elapsed() < Duration::from_secs(20));
    assert!(
        http(addr, "GET", "/healthz", "").is_err(),
        "new requests are refused after shutdown"
    );
}

#[test]
fn text_logs_written_to_a_file_carry_no_terminal_colours() {
    let port = free_port();
    let addr: SocketAddr = format!("127.0.0.1:{port}").parse().unwrap();
    let log = std::env::temp_dir().join(format!("gustlimit-log-{port}.txt"));
    let mut child = serve(
        addr,
        &[
            ("GUSTLIMIT_SERVER__READINESS_GRACE_S", "0"),
            ("GUSTLIMIT_LOG__LEVEL", "info"),
            ("GUSTLIMIT_LOG__FORMAT", "text"),
        ],
        std::fs::File::create(&log).unwrap().into(),
    );
    let (status, _) = http(addr, "POST", "/accident-speed", r#"{"gust_speed_ms": 20}"#).unwrap();
    assert_eq!(status, 200);
    // SAFETY: kill takes no pointers; the pid is our own child's.
    assert_eq!(unsafe { libc::kill(child.id() as libc::pid_t, libc::SIGTERM) }, 0);
    assert_eq!(child.wait().unwrap().code(), Some(0));
    let text = std::fs::read_to_string(&log).unwrap();
    let _ = std::fs::remove_file(&log);
    assert!(text.contains("/accident-speed"), "the request is logged: {text}");
    assert!(!text.contains('\u{1b}'), "an ANSI escape in a log file: {text:?}");
}
