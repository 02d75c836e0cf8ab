//! The listener's limits against real sockets on loopback (issue 11, rows 2 and 5): idle,
//! slowloris and half-sent connections are closed by their timeouts while `/healthz` keeps
//! answering, the connection cap closes the excess on arrival, and an answer nobody reads is
//! freed by the write timeout, its bytes held against a budget meanwhile; one client at its own
//! bound leaves the slots to the others, and a reader slower than the minimum rate loses its
//! connection and the bytes it held; a client flooding replays never starves another's live
//! calls.
//!
//! Every loop is bounded in count and time; only loopback addresses are used (127.0.0.1, and
//! 127.0.0.2 as a second client).

use std::net::SocketAddr;
use std::time::{Duration, Instant};

use gustlimit::service::config::Config;
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::TcpStream;
use tokio::sync::oneshot;

/// Serves `config` on an ephemeral loopback port until the returned sender is dropped.
async fn start(config: Config) -> (SocketAddr, oneshot::Sender<()>) {
    let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
    let addr = listener.local_addr().unwrap();
    let (tx, rx) = oneshot::channel::<()>();
    tokio::spawn(gustlimit::service::serve_with(config, listener, async move {
        let _ = rx.await;
    }));
    (addr, tx)
}

/// A config with short connection timeouts.
fn config(edit: impl FnOnce(&mut Config)) -> Config {
    let mut c = Config::default();
    c.server.readiness_grace_s = 0.0;
    c.server.shutdown_drain_s = 1.0;
    c.log.level = "warn".into();
    // No sites: these tests need no site table computed beside them.
    c.site_list = Default::default();
    // No system of record: these tests keep no file.
    c.store.path = String::new();
    edit(&mut c);
    c
}

/// One `GET path` on a new connection: the status line's code and the time it took, or `None`
/// when no answer came within 5 s.
async fn get(addr: SocketAddr, path: &str) -> Option<(u16, Duration)> {
    let started = Instant::now();
    let exchange = async {
        let mut s = TcpStream::connect(addr).await.ok()?;
        s.write_all(format!("GET {path} HTTP/1.1\r\nHost: t\r\nConnection: close\r\n\r\n").as_bytes())
            .await
            .ok()?;
        let mut out = Vec::new();
        s.read_to_end(&mut out).await.ok()?;
        std::str::from_utf8(out.get(9..12)?).ok()?.parse::<u16>().ok()
    };
    let code = tokio::time::timeout(Duration::from_secs(5), exchange).await.ok()??;
    Some((code, started.elapsed()))
}

/// A gauge or counter of `/metrics`.
async fn metric(addr: SocketAddr, name: &str) -> f64 {
    series(addr, name)
        .await
        .unwrap_or_else(|| panic!("{name} not in /metrics"))
}

/// A series of `/metrics`, if it exists yet (a labelled one appears at its first count).
async fn series(addr: SocketAddr, name: &str) -> Option<f64> {
    let mut s = TcpStream::connect(addr).await.unwrap();
    s.write_all(b"GET /metrics HTTP/1.1\r\nHost: t\r\nConnection: close\r\n\r\n")
        .await
        .unwrap();
    let mut out = String::new();
    s.read_to_string(&mut out).await.unwrap();
    out.lines()
        .find_map(|l| l.strip_prefix(name)?.strip_prefix(' ')?.trim().parse().ok())
}

/// Whether the server has closed `s` (a read sees the end, or an error), waiting up to `within`.
async fn closed_within(s: &mut TcpStream, within: Duration) -> bool {
    let mut buf = [0u8; 4096];
    let deadline = Instant::now() + within;
    loop {
        let left = deadline.saturating_duration_since(Instant::now());
        match tokio::time::timeout(left, s.read(&mut buf)).await {
            Ok(Ok(0)) | Ok(Err(_)) => return true,
            Ok(Ok(_)) => continue, // an answer (a 408) before the close
            Err(_) => return false,
        }
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn idle_slow_and_half_sent_connections_are_closed_while_healthz_answers() {
    // Every connection here is from 127.0.0.1: the per-client bound is off, to show the
    // timeouts alone (`one_client_at_its_bound_leaves_the_others_served` shows the bound).
    let (addr, _stop) = start(config(|c| {
        c.server.max_connections = 2200;
        c.server.max_connections_per_client = 0;
        c.server.keep_alive_idle_s = 1.0;
        c.server.header_read_timeout_s = 2.0;
        c.server.body_read_timeout_s = 2.0;
    }))
    .await;
    // 2,000 connections that send nothing ...
    let mut idle = Vec::new();
    for _ in 0..2000 {
        idle.push(TcpStream::connect(addr).await.unwrap());
    }
    // ... 50 that send a head one byte at a time (slowloris) ...
    let mut slow = Vec::new();
    for _ in 0..50 {
        let mut s = TcpStream::connect(addr).await.unwrap();
        s.write_all(b"GET /healthz HTTP/1.1\r\n").await.unwrap();
        slow.push(s);
    }
    // ... and 50 that send a head and half a body.
    let mut half = Vec::new();
    for _ in 0..50 {
        let mut s = TcpStream::connect(addr).await.unwrap();
        s.write_all(b"POST /accident-speed HTTP/1.1\r\nHost: t\r\ncontent-type: application/json\r\ncontent-length: 100\r\n\r\n{\"gust_")
            .await
            .unwrap();
        half.push(s);
    }
    // The accept loop takes them from the kernel's backlog on its own time (and may already
    // have closed the first idle ones).
    let deadline = Instant::now() + Duration::from_secs(10);
    loop {
        let accepted = metric(addr, "gustlimit_connections_accepted_total").await;
        if accepted >= 2100.0 {
            break;
        }
        assert!(Instant::now() < deadline, "only {accepted} of 2,100 connections taken");
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    assert_eq!(metric(addr, "gustlimit_connections_refused_total").await, 0.0);
    // /healthz answers throughout, on a new connection each time, while the slow ones trickle.
    let mut latencies = Vec::new();
    let until = Instant::now() + Duration::from_secs(4);
    while Instant::now() < until {
        for s in &mut slow {
            let _ = s.write_all(b"X").await;
        }
        let (code, took) = get(addr, "/healthz").await.expect("/healthz answered");
        assert_eq!(code, 200);
        latencies.push(took);
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
    latencies.sort();
    let p99 = latencies[latencies.len() * 99 / 100];
    assert!(p99 < Duration::from_millis(500), "/healthz p99 {p99:?}");
    // By now every one of them has been closed by its timeout (the idle ones at 1 s, the slow
    // heads at 2 s however often they send, the half bodies at 2 s with a 408).
    let mut still_open = 0;
    for s in idle.iter_mut().chain(slow.iter_mut()).chain(half.iter_mut()) {
        if !closed_within(s, Duration::from_secs(3)).await {
            still_open += 1;
        }
    }
    assert_eq!(still_open, 0, "connections left open past their timeouts");
    let open = metric(addr, "gustlimit_connections_open").await;
    assert!(open <= 2.0, "the server holds {open} connections");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_half_sent_body_is_answered_408_naming_the_body() {
    let (addr, _stop) = start(config(|c| c.server.body_read_timeout_s = 0.5)).await;
    let mut s = TcpStream::connect(addr).await.unwrap();
    s.write_all(b"POST /accident-speed HTTP/1.1\r\nHost: t\r\ncontent-type: application/json\r\ncontent-length: 100\r\n\r\n{\"gust_")
        .await
        .unwrap();
    let mut out = vec![0u8; 2048];
    let n = tokio::time::timeout(Duration::from_secs(5), s.read(&mut out))
        .await
        .expect("answered")
        .unwrap();
    let text = String::from_utf8_lossy(&out[..n]);
    assert!(text.starts_with("HTTP/1.1 408"), "{text}");
    assert!(text.contains("urn:gustlimit:problem:body-timed-out"), "{text}");
    assert!(text.contains("\"field\":\"body\""), "{text}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn connections_beyond_the_cap_are_closed_on_arrival() {
    let (addr, _stop) = start(config(|c| c.server.max_connections = 40)).await;
    let mut held = Vec::new();
    for _ in 0..40 {
        held.push(TcpStream::connect(addr).await.unwrap());
    }
    // Wait until the server has taken all 40 (the accept loop runs on its own task).
    let deadline = Instant::now() + Duration::from_secs(5);
    let mut extra = Vec::new();
    let mut refused = 0;
    for _ in 0..30 {
        let mut s = TcpStream::connect(addr).await.unwrap();
        if closed_within(&mut s, Duration::from_millis(500)).await {
            refused += 1;
        } else {
            extra.push(s);
        }
        assert!(Instant::now() < deadline + Duration::from_secs(15));
    }
    assert!(
        refused >= 25,
        "only {refused} of 30 connections past the cap were closed"
    );
    drop(held);
    drop(extra);
    // Once they are gone the service answers again.
    let deadline = Instant::now() + Duration::from_secs(10);
    loop {
        if let Some((200, _)) = get(addr, "/healthz").await {
            break;
        }
        assert!(Instant::now() < deadline, "/healthz never answered after the cap freed");
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    assert!(metric(addr, "gustlimit_connections_refused_total").await >= 25.0);
}

/// A `/simulate` asking for 24,750 samples of every series (about 15 MB of JSON).
const LARGE_SIMULATE: &str =
    r#"{"vehicle_speed_kmh": 60, "gust_speed_ms": 20, "criteria": {"window_s": 9.9}, "solver": {"dt_s": 0.0004}}"#;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn answers_nobody_reads_are_held_against_a_budget_and_freed_by_the_write_timeout() {
    let (addr, _stop) = start(config(|c| {
        c.server.write_timeout_s = 1.0;
        c.server.keep_alive_idle_s = 1.0;
        c.server.max_answer_bytes_in_flight = 20 * 1024 * 1024;
        c.server.request_timeout_s = 60.0;
    }))
    .await;
    let request = format!(
        "POST /simulate HTTP/1.1\r\nHost: t\r\ncontent-type: application/json\r\ncontent-length: {}\r\n\r\n{LARGE_SIMULATE}",
        LARGE_SIMULATE.len()
    );
    // Four clients ask and never read.
    let mut silent = Vec::new();
    for _ in 0..4 {
        let mut s = TcpStream::connect(addr).await.unwrap();
        s.write_all(request.as_bytes()).await.unwrap();
        silent.push(s);
    }
    // While they are held, the budget is in use and never above its bound; wait until all four
    // have run and nothing is held any more.
    let deadline = Instant::now() + Duration::from_secs(60);
    let mut seen = 0.0f64;
    loop {
        let held = metric(addr, "gustlimit_answer_bytes_in_flight").await;
        assert!(held <= 20.0 * 1024.0 * 1024.0, "{held} bytes held");
        seen = seen.max(held);
        let runs = series(addr, "gustlimit_solver_runs_total{operation=\"simulate\"}")
            .await
            .unwrap_or(0.0);
        if runs >= 4.0 && held == 0.0 {
            break;
        }
        assert!(Instant::now() < deadline, "{runs} runs, {held} bytes still held");
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
    assert!(seen > 5e6, "large answers were held ({seen} bytes at most)");
    // The write timeout closed every silent connection and freed what it held.
    assert_eq!(metric(addr, "gustlimit_answer_bytes_in_flight").await, 0.0);
    for s in &mut silent {
        assert!(
            closed_within(s, Duration::from_secs(5)).await,
            "a silent client kept its connection"
        );
    }
    // One of them fits the 20 MiB budget at a time; the others were answered 503 at once.
    assert!(metric(addr, "gustlimit_answers_refused_total").await >= 1.0);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_slow_but_reading_client_gets_a_large_answer_whole_past_the_idle_timeout() {
    // Idle after 1 s and write-stalled after 2 s, but the client reads steadily for several
    // seconds: the answer's writing is activity, so neither closes the connection. The pace is
    // slow enough that the kernel holds the server's writes back for longer than either timeout
    // while the client drains its buffers (at 150 ms per read the idle timer cut the answer at
    // 7.2 MB; at 250 ms a write timer that counted only returned writes cut it at 5.7 MB).
    let (addr, _stop) = start(config(|c| {
        c.server.keep_alive_idle_s = 1.0;
        c.server.write_timeout_s = 2.0;
    }))
    .await;
    let mut s = TcpStream::connect(addr).await.unwrap();
    let request = format!(
        "POST /simulate HTTP/1.1\r\nHost: t\r\ncontent-type: application/json\r\ncontent-length: {}\r\nconnection: close\r\n\r\n{LARGE_SIMULATE}",
        LARGE_SIMULATE.len()
    );
    s.write_all(request.as_bytes()).await.unwrap();
    let started = Instant::now();
    let mut got = Vec::new();
    let mut buf = vec![0u8; 128 * 1024];
    loop {
        let n = tokio::time::timeout(Duration::from_secs(10), s.read(&mut buf))
            .await
            .expect("the server kept sending")
            .unwrap();
        if n == 0 {
            break;
        }
        got.extend_from_slice(&buf[..n]);
        // About 0.5 MB/s: the 9.5 MB answer takes some twenty seconds to read.
        tokio::time::sleep(Duration::from_millis(250)).await;
        assert!(started.elapsed() < Duration::from_secs(60));
    }
    let text = String::from_utf8_lossy(&got);
    let head_end = text.find("\r\n\r\n").expect("a head");
    let length: usize = text[..head_end]
        .lines()
        .find_map(|l| {
            l.to_ascii_lowercase()
                .strip_prefix("content-length: ")
                .map(|v| v.trim().parse().unwrap())
        })
        .expect("content-length");
    assert!(text.starts_with("HTTP/1.1 200"), "{}", &text[..head_end]);
    assert_eq!(got.len() - head_end - 4, length, "the whole answer arrived");
    assert!(
        started.elapsed() > Duration::from_secs(2),
        "the reading outlasted the idle timeout"
    );
}

/// A connection from the loopback address `from` (a second client of the same machine).
async fn connect_from(from: &str, addr: SocketAddr) -> std::io::Result<TcpStream> {
    let socket = tokio::net::TcpSocket::new_v4()?;
    socket.bind(format!("{from}:0").parse().unwrap())?;
    socket.connect(addr).await
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn one_client_at_its_bound_leaves_the_others_served() {
    // The default settings: 1,024 connections, 64 a client.
    let defaults = Config::default();
    let per_client = defaults.server.max_connections_per_client;
    assert!(per_client > 0 && per_client < defaults.server.max_connections);
    let (addr, _stop) = start(config(|_| {})).await;
    // A stranger at 127.0.0.2 opens three times its bound at once, each starting a request head.
    let mut all = Vec::new();
    for _ in 0..3 * per_client {
        let mut s = connect_from("127.0.0.2", addr).await.unwrap();
        let _ = s.write_all(b"GET /healthz HTTP/1.1\r\n").await;
        all.push(s);
    }
    // Once the accept loop has taken them all, those past the bound were closed on arrival.
    let deadline = Instant::now() + Duration::from_secs(5);
    let taken = async || {
        metric(addr, "gustlimit_connections_accepted_total").await
            + metric(addr, "gustlimit_connections_refused_total").await
    };
    while taken().await < (3 * per_client) as f64 {
        assert!(Instant::now() < deadline, "the server did not take the connections");
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    tokio::time::sleep(Duration::from_millis(200)).await;
    let mut held = Vec::new();
    let mut refused = 0;
    let mut buf = [0u8; 64];
    for s in all {
        match s.try_read(&mut buf) {
            Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => held.push(s),
            _ => refused += 1,
        }
    }
    assert_eq!(held.len(), per_client, "the stranger holds exactly its bound");
    assert_eq!(refused, 2 * per_client, "the rest were closed on arrival");
    // While it holds them (and keeps trickling), everyone else's fresh connections are served.
    for _ in 0..20 {
        for s in &mut held {
            let _ = s.write_all(b"X").await;
        }
        let (code, _) = get(addr, "/healthz")
            .await
            .expect("/healthz answered a fresh connection");
        assert_eq!(code, 200);
    }
    assert!(metric(addr, "gustlimit_connections_refused_total").await >= (2 * per_client) as f64);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_reader_slower_than_the_minimum_rate_loses_its_connection_and_its_bytes() {
    let (addr, _stop) = start(config(|c| {
        c.server.write_timeout_s = 2.0;
        c.server.request_timeout_s = 60.0;
    }))
    .await;
    let min_rate = Config::default().server.min_send_rate_bytes_per_s;
    assert!(
        min_rate > 8.0 * 1024.0,
        "the default minimum is above what this client reads"
    );
    // A small receive buffer, and 8 KB read a second: it always shows some progress, so the write
    // timeout alone would keep it (and the ~15 MB it pins) for as long as it likes.
    let socket = tokio::net::TcpSocket::new_v4().unwrap();
    socket.set_recv_buffer_size(4096).unwrap();
    let mut s = socket.connect(addr).await.unwrap();
    let request = format!(
        "POST /simulate HTTP/1.1\r\nHost: t\r\ncontent-type: application/json\r\ncontent-length: {}\r\n\r\n{LARGE_SIMULATE}",
        LARGE_SIMULATE.len()
    );
    s.write_all(request.as_bytes()).await.unwrap();
    let started = Instant::now();
    let mut buf = vec![0u8; 8 * 1024];
    let mut got = 0usize;
    let mut held_seen = 0.0f64;
    let closed = loop {
        match tokio::time::timeout(Duration::from_secs(10), s.read(&mut buf)).await {
            Ok(Ok(0)) | Ok(Err(_)) => break true,
            Ok(Ok(n)) => got += n,
            Err(_) => break false,
        }
        held_seen = held_seen.max(metric(addr, "gustlimit_answer_bytes_in_flight").await);
        if started.elapsed() > Duration::from_secs(60) {
            break false;
        }
        tokio::time::sleep(Duration::from_secs(1)).await;
    };
    assert!(
        closed,
        "a reader at 8 KB/s kept its connection for {:?}",
        started.elapsed()
    );
    assert!(
        held_seen > 5e6,
        "the answer was held while it was sent ({held_seen} bytes)"
    );
    assert!(got < 5_000_000, "closed long before the end ({got} bytes read)");
    // Its bytes are freed.
    let deadline = Instant::now() + Duration::from_secs(10);
    while metric(addr, "gustlimit_answer_bytes_in_flight").await > 0.0 {
        assert!(Instant::now() < deadline, "the slow reader's bytes stay held");
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
}

/// One request on connection `s` (kept alive): the status code, or `None` when the connection
/// failed or no answer came within 10 s.
async fn exchange(s: &mut TcpStream, method: &str, path: &str, content_type: &str, body: &str) -> Option<u16> {
    let head = format!(
        "{method} {path} HTTP/1.1\r\nHost: t\r\ncontent-type: {content_type}\r\ncontent-length: {}\r\n\r\n",
        body.len()
    );
    let answer = async {
        s.write_all(head.as_bytes()).await.ok()?;
        s.write_all(body.as_bytes()).await.ok()?;
        // Read the head, then exactly the body its content-length states.
        let mut got = Vec::new();
        let mut buf = [0u8; 16 * 1024];
        let (end, length) = loop {
            let n = s.read(&mut buf).await.ok()?;
            if n == 0 {
                return None;
            }
            got.extend_from_slice(&buf[..n]);
            if let Some(end) = got.windows(4).position(|w| w == b"\r\n\r\n") {
                let head = String::from_utf8_lossy(&got[..end]).to_ascii_lowercase();
                let length: usize = head
                    .lines()
                    .find_map(|l| l.strip_prefix("content-length:"))
                    .and_then(|v| v.trim().parse().ok())
                    .unwrap_or(0);
                break (end + 4, length);
            }
        };
        while got.len() < end + length {
            let n = s.read(&mut buf).await.ok()?;
            if n == 0 {
                return None;
            }
            got.extend_from_slice(&buf[..n]);
        }
        std::str::from_utf8(got.get(9..12)?).ok()?.parse::<u16>().ok()
    };
    tokio::time::timeout(Duration::from_secs(10), answer).await.ok()?
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn live_calls_are_answered_while_another_client_floods_replays() {
    // One site, its table computed before the service starts (a live call needs nothing else).
    let ctx = gustlimit::api::Context::default();
    let example = gustlimit::api::sites::EMBEDDED_FILES
        .iter()
        .find(|(f, _)| f.ends_with("example-bridge.toml"))
        .map(|(f, t)| (f.to_string(), t.to_string()))
        .unwrap();
    let sites = gustlimit::api::sites::Sites::from_files([example], &ctx).unwrap();
    sites.get("example-bridge").unwrap().compute(&ctx).unwrap();
    let (addr, _stop) = start(config(|c| {
        c.site_list = std::sync::Arc::new(sites);
        c.server.request_timeout_s = 60.0;
    }))
    .await;
    // A stranger at 127.0.0.2 holds 60 connections (under its bound of 64), each replaying a
    // day of minute readings as CSV again and again: far more than the solver lane's 2 workers
    // and 32 places.
    let mut day = String::from("time,gust_ms,direction_from_deg\n");
    for m in 0..1440 {
        day.push_str(&format!(
            "2026-01-10T{:02}:{:02}:00Z,{},{}\n",
            m / 60,
            m % 60,
            5 + m % 20,
            (m * 7) % 360
        ));
    }
    let day = std::sync::Arc::new(day);
    let stop_flood = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let refused = std::sync::Arc::new(std::sync::atomic::AtomicUsize::new(0));
    let mut flood = Vec::new();
    for _ in 0..60 {
        let (day, stop, refused) = (day.clone(), stop_flood.clone(), refused.clone());
        flood.push(tokio::spawn(async move {
            let started = Instant::now();
            let mut s = connect_from("127.0.0.2", addr).await.unwrap();
            // Bounded in count and time.
            for _ in 0..2000 {
                if stop.load(std::sync::atomic::Ordering::SeqCst) || started.elapsed() > Duration::from_secs(60) {
                    break;
                }
                match exchange(&mut s, "POST", "/sites/example-bridge/replay", "text/csv", &day).await {
                    Some(503) => {
                        refused.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
                    }
                    Some(_) => {}
                    None => s = connect_from("127.0.0.2", addr).await.unwrap(),
                }
            }
        }));
    }
    // Once the flood is refused for want of places, a control room at 127.0.0.1 sends a live
    // reading a second apart: every one is answered.
    let deadline = Instant::now() + Duration::from_secs(30);
    while refused.load(std::sync::atomic::Ordering::SeqCst) < 20 {
        assert!(Instant::now() < deadline, "the flood never filled the solver lane");
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    let mut s = TcpStream::connect(addr).await.unwrap();
    let mut codes = Vec::new();
    for i in 0..40 {
        let body = format!(
            r#"{{"state": null, "readings": [{{"time": "2026-01-10T12:00:{:02}Z", "gust_ms": 12, "direction_from_deg": 330}}]}}"#,
            i
        );
        let code = exchange(
            &mut s,
            "POST",
            "/sites/example-bridge/postings",
            "application/json",
            &body,
        )
        .await;
        codes.push(code);
        if code.is_none() {
            s = TcpStream::connect(addr).await.unwrap();
        }
    }
    stop_flood.store(true, std::sync::atomic::Ordering::SeqCst);
    let flooded = refused.load(std::sync::atomic::Ordering::SeqCst);
    for f in flood {
        f.await.unwrap();
    }
    assert!(
        codes.iter().all(|c| *c == Some(200)),
        "live calls beside a flood of replays ({flooded} of its replays refused): {codes:?}"
    );
}
