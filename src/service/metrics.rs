//! Prometheus metrics, in the text exposition format.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::sync::Mutex;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Duration;

/// Upper bounds of the latency histogram buckets (s).
const BUCKETS_S: [f64; 14] = [
    0.0005, 0.001, 0.0025, 0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1.0, 2.5, 5.0, 10.0,
];

#[derive(Debug, Default, Clone)]
struct Histogram {
    counts: [u64; BUCKETS_S.len()],
    count: u64,
    sum_s: f64,
}

impl Histogram {
    fn observe(&mut self, elapsed: Duration) {
        let s = elapsed.as_secs_f64();
        for (count, bound) in self.counts.iter_mut().zip(BUCKETS_S) {
            if s <= bound {
                *count += 1;
            }
        }
        self.count += 1;
        self.sum_s += s;
    }

    fn render(&self, out: &mut String, name: &str, label: &str, value: &str) {
        for (bound, count) in BUCKETS_S.iter().zip(self.counts) {
            let _ = writeln!(out, "{name}_bucket{{{label}=\"{value}\",le=\"{bound}\"}} {count}");
        }
        let _ = writeln!(out, "{name}_bucket{{{label}=\"{value}\",le=\"+Inf\"}} {}", self.count);
        let _ = writeln!(out, "{name}_sum{{{label}=\"{value}\"}} {}", self.sum_s);
        let _ = writeln!(out, "{name}_count{{{label}=\"{value}\"}} {}", self.count);
    }
}

/// The service's counters, gauges and histograms.
#[derive(Debug, Default)]
pub struct Metrics {
    /// (route, method, status) → count.
    requests: Mutex<BTreeMap<(String, String, u16), u64>>,
    /// route → latency histogram.
    latency: Mutex<BTreeMap<String, Histogram>>,
    /// operation → time inside the solver (the request minus this is the service's overhead).
    solve_time: Mutex<BTreeMap<&'static str, Histogram>>,
    /// operation → (cache hits, cache misses, solver runs).
    operations: Mutex<BTreeMap<&'static str, [u64; 3]>>,
    rejected: AtomicU64,
    timed_out: AtomicU64,
    panicked: AtomicU64,
}

/// Pool gauges read at scrape time.
#[derive(Debug, Clone, Copy)]
pub struct PoolGauges {
    pub workers: usize,
    pub running: usize,
    pub queue_depth: usize,
    pub cache_entries: u64,
    /// The cache's weight: its bytes, each entry counted as at least `max_bytes / max_entries`.
    pub cache_bytes: u64,
}

impl Metrics {
    /// Counts one answered request.
    pub fn record_request(&self, route: &str, method: &str, status: u16, elapsed: Duration) {
        if let Ok(mut r) = self.requests.lock() {
            *r.entry((route.to_string(), method.to_string(), status)).or_default() += 1;
        }
        if let Ok(mut l) = self.latency.lock() {
            l.entry(route.to_string()).or_default().observe(elapsed);
        }
    }

    fn bump(&self, op: &'static str, i: usize) {
        if let Ok(mut o) = self.operations.lock() {
            o.entry(op).or_default()[i] += 1;
        }
    }

    /// A result came from the cache (or from a concurrent identical request's run).
    pub fn cache_hit(&self, op: &'static str) {
        self.bump(op, 0);
    }

    /// A result had to be computed.
    pub fn cache_miss(&self, op: &'static str) {
        self.bump(op, 1);
    }

    /// A solver job ran, spending `solve` in the model itself.
    pub fn solver_run(&self, op: &'static str, solve: Duration) {
        self.bump(op, 2);
        if let Ok(mut t) = self.solve_time.lock() {
            t.entry(op).or_default().observe(solve);
        }
    }

    /// The queue was full.
    pub fn rejected(&self) {
        self.rejected.fetch_add(1, Ordering::Relaxed);
    }

    /// A request ran out of time.
    pub fn timed_out(&self) {
        self.timed_out.fetch_add(1, Ordering::Relaxed);
    }

    /// A solver job panicked.
    pub fn panicked(&self) {
        self.panicked.fetch_add(1, Ordering::Relaxed);
    }

    /// The exposition text.
    pub fn render(&self, pool: PoolGauges) -> String {
        let mut out = String::new();
        let _ = writeln!(
            out,
            "# HELP http_requests_total HTTP requests answered, by route, method and status."
        );
        let _ = writeln!(out, "# TYPE http_requests_total counter");
        if let Ok(r) = self.requests.lock() {
            for ((route, method, status), n) in r.iter() {
                let _ = writeln!(
                    out,
                    "http_requests_total{{route=\"{route}\",method=\"{method}\",status=\"{status}\"}} {n}"
                );
            }
        }
        let _ = writeln!(
            out,
            "# HELP http_request_duration_seconds Time to answer a request, by route."
        );
        let _ = writeln!(out, "# TYPE http_request_duration_seconds histogram");
        if let Ok(l) = self.latency.lock() {
            for (route, h) in l.iter() {
                h.render(&mut out, "http_request_duration_seconds", "route", route);
            }
        }
        let _ = writeln!(
            out,
            "# HELP gustlimit_solve_duration_seconds Time inside the model per solver job, by operation."
        );
        let _ = writeln!(out, "# TYPE gustlimit_solve_duration_seconds histogram");
        if let Ok(t) = self.solve_time.lock() {
            for (op, h) in t.iter() {
                h.render(&mut out, "gustlimit_solve_duration_seconds", "operation", op);
            }
        }
        let ops = self.operations.lock().map(|o| o.clone()).unwrap_or_default();
        for (i, (name, help)) in [
            (
                "gustlimit_cache_hits_total",
                "Results served from the cache or from a concurrent identical request.",
            ),
            ("gustlimit_cache_misses_total", "Results that had to be computed."),
            ("gustlimit_solver_runs_total", "Solver jobs run, by operation."),
        ]
        .iter()
        .enumerate()
        {
            let _ = writeln!(out, "# HELP {name} {help}");
            let _ = writeln!(out, "# TYPE {name} counter");
            for (op, counts) in &ops {
                let _ = writeln!(out, "{name}{{operation=\"{op}\"}} {}", counts[i]);
            }
        }
        for (name, help, value) in [
            (
                "gustlimit_solver_rejected_total",
                "Requests refused because the queue was full.",
                self.rejected.load(Ordering::Relaxed),
            ),
            (
                "gustlimit_solver_timeouts_total",
                "Requests that ran out of time.",
                self.timed_out.load(Ordering::Relaxed),
            ),
            (
                "gustlimit_solver_panics_total",
                "Solver jobs that panicked.",
                self.panicked.load(Ordering::Relaxed),
            ),
        ] {
            let _ = writeln!(out, "# HELP {name} {help}\n# TYPE {name} counter\n{name} {value}");
        }
        for (name, help, value) in [
            ("gustlimit_solver_workers", "Solver workers.", pool.workers as u64),
            (
                "gustlimit_solver_running",
                "Solver jobs running now.",
                pool.running as u64,
            ),
            (
                "gustlimit_solver_queue_depth",
                "Requests waiting for a worker.",
                pool.queue_depth as u64,
            ),
            (
                "gustlimit_cache_entries",
                "Entries in the result cache.",
                pool.cache_entries,
            ),
            (
                "gustlimit_cache_bytes",
                "Weight of the result cache: its bytes, each entry at least cache.max_bytes / cache.max_entries.",
                pool.cache_bytes,
            ),
        ] {
            let _ = writeln!(out, "# HELP {name} {help}\n# TYPE {name} gauge\n{name} {value}");
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_exposition_counts_and_buckets() {
        let m = Metrics::default();
        m.record_request("/healthz", "GET", 200, Duration::from_micros(300));
        m.record_request("/healthz", "GET", 200, Duration::from_millis(3));
        m.cache_hit("accident_speed");
        let text = m.render(PoolGauges {
            workers: 2,
            running: 1,
            queue_depth: 0,
            cache_entries: 5,
            cache_bytes: 5000,
        });
        assert!(text.contains("http_requests_total{route=\"/healthz\",method=\"GET\",status=\"200\"} 2"));
        assert!(text.contains("http_request_duration_seconds_bucket{route=\"/healthz\",le=\"0.0005\"} 1"));
        assert!(text.contains("http_request_duration_seconds_bucket{route=\"/healthz\",le=\"0.005\"} 2"));
        assert!(text.contains("gustlimit_cache_hits_total{operation=\"accident_speed\"} 1"));
        assert!(text.contains("gustlimit_solver_running 1"));
    }
}
