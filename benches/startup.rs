//! Time to `/readyz` (issue 37), measured with criterion: the release binary started on the four
//! shipped sites, from its spawn to the first `/readyz` that answers 200, then killed.
//!
//! (a) from a cold store: an empty SQLite file, so every site's table, exposure and audit is
//!     computed (and kept);
//! (b) from a warm store: the file (a) left, so everything is loaded;
//! (c) the previous build's start-up, side by side in the same run, where
//!     `GUSTLIMIT_BENCH_PREVIOUS_BIN` names its binary (the commit before the tables were kept:
//!     it computes everything at every start, whatever its store holds).
//!
//! Each sample is one start; ten samples a case (criterion's least), so (a) and (c) take some
//! minutes each.

use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use criterion::{Criterion, criterion_group, criterion_main};

fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

/// The status of `GET /readyz`, none while nothing listens.
fn readyz(port: u16) -> Option<u16> {
    let mut s = std::net::TcpStream::connect(("127.0.0.1", port)).ok()?;
    s.set_read_timeout(Some(Duration::from_secs(5))).ok()?;
    write!(s, "GET /readyz HTTP/1.1\r\nHost: b\r\nconnection: close\r\n\r\n").ok()?;
    let mut text = String::new();
    s.read_to_string(&mut text).ok()?;
    text.get(9..12)?.parse().ok()
}

/// Starts `bin` on the shipped sites with the SQLite file `store` and waits for `/readyz`:
/// the time it took. The process is killed before this returns.
fn time_to_ready(bin: &Path, store: &Path) -> Duration {
    let port = free_port();
    let started = Instant::now();
    let mut command = Command::new(bin);
    // The instance reads every GUSTLIMIT_ variable as configuration, and refuses one it does not
    // know (this bench's own among them).
    for (name, _) in std::env::vars_os() {
        if name.to_string_lossy().starts_with("GUSTLIMIT_") {
            command.env_remove(name);
        }
    }
    let mut child: Child = command
        .arg("serve")
        .env("GUSTLIMIT_SERVER__BIND", "127.0.0.1")
        .env("GUSTLIMIT_SERVER__PORT", port.to_string())
        .env("GUSTLIMIT_STORE__PATH", store)
        .env("GUSTLIMIT_LOG__LEVEL", "warn")
        .env_remove("RUST_LOG")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("the binary starts");
    while readyz(port) != Some(200) {
        assert!(child.try_wait().unwrap().is_none(), "the instance exited");
        assert!(started.elapsed() < Duration::from_secs(600), "not ready in 10 minutes");
        std::thread::sleep(Duration::from_millis(10));
    }
    let took = started.elapsed();
    let _ = child.kill();
    let _ = child.wait();
    took
}

/// A fresh folder under the system's temporary one.
fn fresh_dir(tag: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("gustlimit-bench-startup-{}-{tag}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn startup(c: &mut Criterion) {
    let bin = PathBuf::from(env!("CARGO_BIN_EXE_gustlimit"));
    let mut group = c.benchmark_group("time to /readyz, the four shipped sites");
    // One start a sample, ten samples, a single warm-up start.
    group.sample_size(10);
    group.sampling_mode(criterion::SamplingMode::Flat);
    group.warm_up_time(Duration::from_millis(1));
    group.measurement_time(Duration::from_secs(1));
    let warm = fresh_dir("warm");
    let mut n = 0;
    group.bench_function("cold store", |b| {
        b.iter_custom(|iters| {
            (0..iters)
                .map(|_| {
                    n += 1;
                    let dir = fresh_dir(&format!("cold-{n}"));
                    let took = time_to_ready(&bin, &dir.join("store.sqlite3"));
                    // The last cold start's file is the warm store.
                    let _ = std::fs::remove_dir_all(&warm);
                    std::fs::rename(&dir, &warm).unwrap();
                    took
                })
                .sum()
        })
    });
    group.bench_function("warm store", |b| {
        b.iter_custom(|iters| {
            (0..iters)
                .map(|_| time_to_ready(&bin, &warm.join("store.sqlite3")))
                .sum()
        })
    });
    if let Some(previous) = std::env::var_os("GUSTLIMIT_BENCH_PREVIOUS_BIN") {
        let previous = PathBuf::from(previous);
        group.bench_function("previous build (computes at every start)", |b| {
            b.iter_custom(|iters| {
                (0..iters)
                    .map(|_| {
                        n += 1;
                        let dir = fresh_dir(&format!("previous-{n}"));
                        let took = time_to_ready(&previous, &dir.join("store.sqlite3"));
                        let _ = std::fs::remove_dir_all(&dir);
                        took
                    })
                    .sum()
            })
        });
    }
    group.finish();
    let _ = std::fs::remove_dir_all(&warm);
}

criterion_group!(benches, startup);
criterion_main!(benches);
