//! Prometheus metrics, by the Prometheus project's own client (`prometheus-client`), in the
//! OpenMetrics text format.
//!
//! Every label comes from a closed set, by type: the matched route (the router's own patterns,
//! else `unmatched`), the method ([`MethodLabel`], else `other`), the status the service
//! answered and the operation's name (`&'static str`). So no request can add a series: keyed
//! by raw strings, 20,000 random methods would grow `/metrics` 100-fold.

use std::sync::atomic::AtomicU64;
use std::time::Duration;

use axum::http::Method;
use prometheus_client::encoding::{EncodeLabelSet, EncodeLabelValue, LabelValueEncoder};
use prometheus_client::metrics::counter::Counter;
use prometheus_client::metrics::family::Family;
use prometheus_client::metrics::gauge::Gauge;
use prometheus_client::metrics::histogram::Histogram;
use prometheus_client::registry::Registry;

/// The media type of the exposition.
pub const CONTENT_TYPE: &str = "application/openmetrics-text; version=1.0.0; charset=utf-8";

/// Upper bounds of the latency histogram buckets (s).
const BUCKETS_S: [f64; 14] = [
    0.0005, 0.001, 0.0025, 0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1.0, 2.5, 5.0, 10.0,
];

fn histogram() -> Histogram {
    Histogram::new(BUCKETS_S)
}

/// An HTTP method as a label: the usual ones by name, any other as `other`.
#[derive(Debug, Clone, Copy, Hash, PartialEq, Eq)]
pub enum MethodLabel {
    Get,
    Post,
    Head,
    Options,
    Put,
    Delete,
    Patch,
    Other,
}

impl MethodLabel {
    /// The label of `method`: a stranger's `PROBE123` is `other`.
    pub fn of(method: &Method) -> Self {
        match *method {
            Method::GET => Self::Get,
            Method::POST => Self::Post,
            Method::HEAD => Self::Head,
            Method::OPTIONS => Self::Options,
            Method::PUT => Self::Put,
            Method::DELETE => Self::Delete,
            Method::PATCH => Self::Patch,
            _ => Self::Other,
        }
    }

    /// As written in the exposition.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Get => "GET",
            Self::Post => "POST",
            Self::Head => "HEAD",
            Self::Options => "OPTIONS",
            Self::Put => "PUT",
            Self::Delete => "DELETE",
            Self::Patch => "PATCH",
            Self::Other => "other",
        }
    }
}

impl EncodeLabelValue for MethodLabel {
    fn encode(&self, encoder: &mut LabelValueEncoder) -> Result<(), std::fmt::Error> {
        use std::fmt::Write;
        encoder.write_str(self.as_str())
    }
}

#[derive(Debug, Clone, Hash, PartialEq, Eq, EncodeLabelSet)]
struct RequestLabels {
    /// The matched route pattern (a closed set: the router's), or `unmatched`.
    route: String,
    method: MethodLabel,
    status: u16,
}

#[derive(Debug, Clone, Hash, PartialEq, Eq, EncodeLabelSet)]
struct RouteLabels {
    route: String,
}

#[derive(Debug, Clone, Hash, PartialEq, Eq, EncodeLabelSet)]
struct OperationLabels {
    operation: &'static str,
}

/// The service's counters, gauges and histograms.
#[derive(Debug)]
pub struct Metrics {
    registry: Registry,
    requests: Family<RequestLabels, Counter>,
    latency: Family<RouteLabels, Histogram, fn() -> Histogram>,
    solve_time: Family<OperationLabels, Histogram, fn() -> Histogram>,
    cache_hits: Family<OperationLabels, Counter>,
    cache_misses: Family<OperationLabels, Counter>,
    solver_runs: Family<OperationLabels, Counter>,
    rejected: Counter,
    timed_out: Counter,
    panicked: Counter,
    answers_refused: Counter,
    connections_refused: Counter,
    connections_accepted: Counter,
    connections_open: Gauge,
    workers: Gauge,
    running: Gauge,
    queue_depth: Gauge,
    cache_entries: Gauge,
    cache_bytes: Gauge,
    answer_bytes_in_flight: Gauge<u64, AtomicU64>,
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
    /// Bytes of answers held for clients still reading them.
    pub answer_bytes_in_flight: u64,
}

impl Default for Metrics {
    #[rustfmt::skip] // the tables below read one metric a row
    fn default() -> Self {
        let mut registry = Registry::default();
        let m = Metrics {
            requests: Family::<RequestLabels, Counter>::default(),
            latency: Family::<RouteLabels, Histogram, fn() -> Histogram>::new_with_constructor(histogram),
            solve_time: Family::<OperationLabels, Histogram, fn() -> Histogram>::new_with_constructor(histogram),
            cache_hits: Family::default(),
            cache_misses: Family::default(),
            solver_runs: Family::default(),
            rejected: Counter::default(),
            timed_out: Counter::default(),
            panicked: Counter::default(),
            answers_refused: Counter::default(),
            connections_refused: Counter::default(),
            connections_accepted: Counter::default(),
            connections_open: Gauge::default(),
            workers: Gauge::default(),
            running: Gauge::default(),
            queue_depth: Gauge::default(),
            cache_entries: Gauge::default(),
            cache_bytes: Gauge::default(),
            answer_bytes_in_flight: Gauge::default(),
            registry: Registry::default(),
        };
        // Every series, one row each: its name, its help and the metric it reads (a metric is a
        // handle: the registry keeps a clone and reads what `Metrics` counts).
        registry.register("http_requests", "HTTP requests answered, by route, method and status", m.requests.clone());
        registry.register("http_request_duration_seconds", "Time to answer a request, by route", m.latency.clone());
        registry.register("gustlimit_solve_duration_seconds", "Time inside the model per solver job, by operation", m.solve_time.clone());
        registry.register("gustlimit_cache_hits", "Results served from the cache or from a concurrent identical request", m.cache_hits.clone());
        registry.register("gustlimit_cache_misses", "Results that had to be computed", m.cache_misses.clone());
        registry.register("gustlimit_solver_runs", "Solver jobs run, by operation", m.solver_runs.clone());
        registry.register("gustlimit_solver_rejected", "Requests refused because the queue was full", m.rejected.clone());
        registry.register("gustlimit_solver_timeouts", "Requests that ran out of time", m.timed_out.clone());
        registry.register("gustlimit_solver_panics", "Solver jobs that panicked", m.panicked.clone());
        registry.register("gustlimit_answers_refused", "Answers replaced by a 503 because server.max_answer_bytes_in_flight were held", m.answers_refused.clone());
        registry.register("gustlimit_connections_refused", "Connections closed on arrival because server.max_connections were open", m.connections_refused.clone());
        registry.register("gustlimit_connections_accepted", "Client connections accepted", m.connections_accepted.clone());
        registry.register("gustlimit_connections_open", "Client connections open now", m.connections_open.clone());
        registry.register("gustlimit_solver_workers", "Small-lane solver workers", m.workers.clone());
        registry.register("gustlimit_solver_running", "Solver jobs running now", m.running.clone());
        registry.register("gustlimit_solver_queue_depth", "Requests waiting for a worker", m.queue_depth.clone());
        registry.register("gustlimit_cache_entries", "Entries in the result cache", m.cache_entries.clone());
        registry.register("gustlimit_cache_bytes", "Weight of the result cache: its bytes, each entry at least cache.max_bytes / cache.max_entries", m.cache_bytes.clone());
        registry.register("gustlimit_answer_bytes_in_flight", "Bytes of answers held for clients still reading them (at most server.max_answer_bytes_in_flight)", m.answer_bytes_in_flight.clone());
        Metrics { registry, ..m }
    }
}

/// The events that only count up: one method each, named for what happened.
impl Metrics {
    /// The queue was full.
    pub fn rejected(&self) {
        self.rejected.inc();
    }

    /// A request ran out of time.
    pub fn timed_out(&self) {
        self.timed_out.inc();
    }

    /// A solver job panicked.
    pub fn panicked(&self) {
        self.panicked.inc();
    }

    /// An answer could not be held within the answer budget.
    pub fn answer_refused(&self) {
        self.answers_refused.inc();
    }

    /// A connection arrived while the cap was reached, and was closed.
    pub fn connection_refused(&self) {
        self.connections_refused.inc();
    }
}

impl Metrics {
    /// Counts one answered request (`route` is a matched pattern or `unmatched`).
    pub fn record_request(&self, route: &str, method: MethodLabel, status: u16, elapsed: Duration) {
        let route = route.to_string();
        self.requests
            .get_or_create(&RequestLabels {
                route: route.clone(),
                method,
                status,
            })
            .inc();
        self.latency
            .get_or_create(&RouteLabels { route })
            .observe(elapsed.as_secs_f64());
    }

    /// A result came from the cache (or from a concurrent identical request's run).
    pub fn cache_hit(&self, operation: &'static str) {
        self.cache_hits.get_or_create(&OperationLabels { operation }).inc();
    }

    /// A result had to be computed.
    pub fn cache_miss(&self, operation: &'static str) {
        self.cache_misses.get_or_create(&OperationLabels { operation }).inc();
    }

    /// A solver job ran, spending `solve` in the model itself.
    pub fn solver_run(&self, operation: &'static str, solve: Duration) {
        let labels = OperationLabels { operation };
        self.solver_runs.get_or_create(&labels).inc();
        self.solve_time.get_or_create(&labels).observe(solve.as_secs_f64());
    }

    /// A connection was accepted.
    pub fn connection_opened(&self) {
        self.connections_accepted.inc();
        self.connections_open.inc();
    }

    /// A connection closed.
    pub fn connection_closed(&self) {
        self.connections_open.dec();
    }

    /// The exposition text, with the gauges read now.
    pub fn render(&self, pool: PoolGauges) -> String {
        self.workers.set(pool.workers as i64);
        self.running.set(pool.running as i64);
        self.queue_depth.set(pool.queue_depth as i64);
        self.cache_entries.set(pool.cache_entries as i64);
        self.cache_bytes.set(pool.cache_bytes as i64);
        self.answer_bytes_in_flight.set(pool.answer_bytes_in_flight);
        let mut out = String::new();
        // Writing to a String cannot fail.
        let _ = prometheus_client::encoding::text::encode(&mut out, &self.registry);
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_exposition_counts_and_buckets() {
        let m = Metrics::default();
        m.record_request("/healthz", MethodLabel::Get, 200, Duration::from_micros(300));
        m.record_request("/healthz", MethodLabel::Get, 200, Duration::from_millis(3));
        m.cache_hit("accident_speed");
        let text = m.render(PoolGauges {
            workers: 2,
            running: 1,
            queue_depth: 0,
            cache_entries: 5,
            cache_bytes: 5000,
            answer_bytes_in_flight: 0,
        });
        assert!(
            text.contains("http_requests_total{route=\"/healthz\",method=\"GET\",status=\"200\"} 2"),
            "{text}"
        );
        assert!(
            text.contains("http_request_duration_seconds_bucket{le=\"0.0005\",route=\"/healthz\"} 1")
                || text.contains("http_request_duration_seconds_bucket{route=\"/healthz\",le=\"0.0005\"} 1"),
            "{text}"
        );
        assert!(text.contains("gustlimit_cache_hits_total{operation=\"accident_speed\"} 1"));
        assert!(text.contains("gustlimit_solver_running 1"));
        assert!(text.ends_with("# EOF\n"));
    }

    #[test]
    fn methods_outside_the_known_set_share_one_label() {
        for m in ["PROBE123", "BREW", "X"] {
            assert_eq!(
                MethodLabel::of(&Method::from_bytes(m.as_bytes()).unwrap()),
                MethodLabel::Other
            );
        }
        assert_eq!(MethodLabel::of(&Method::POST).as_str(), "POST");
    }
}
