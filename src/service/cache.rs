//! The result cache of the solver and decision endpoints.
//!
//! Keyed by the canonical JSON of the validated plan (every input that changes the answer,
//! seed and convention included), holding the serialised response. Concurrent identical misses
//! are computed once: moka runs one initialiser per key and the other callers wait for it.
//! Failures are not cached.
//!
//! In front of it, an index by the request's own bytes: a request whose body is byte for byte
//! one already answered gets that answer without being parsed, validated or keyed again (the
//! canonical key is a function of the body and of the configuration, which an instance does
//! not change). A body that differs only in spacing or field order misses the index and finds
//! the answer by its canonical key. The index is bounded as the cache is (entries and bytes,
//! each entry weighing its body and its answer) and expires with it.

use std::future::Future;
use std::time::Duration;

use axum::body::Bytes;
use moka::future::Cache;

/// Whether a value came from the cache.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Lookup {
    /// Served from the cache, or from a concurrent identical request's run.
    Hit,
    /// Computed for this request.
    Miss,
}

/// A bounded, expiring cache of serialised responses.
///
/// Bounded twice over with one weigher: an entry weighs its bytes (key and answer), but at
/// least `max_bytes / max_entries`, and the total weight is at most `max_bytes`. So the cache
/// holds at most `max_entries` answers and at most `max_bytes` bytes of them, whether they are
/// many small ones or a few of a few hundred kB each.
#[derive(Debug, Clone)]
pub struct ResultCache {
    inner: Cache<String, Bytes>,
    /// The answers by operation and request body.
    by_request: Cache<(&'static str, Bytes), Bytes>,
}

impl ResultCache {
    /// At most `max_entries` answers and `max_bytes` bytes, each kept for `ttl`.
    pub fn new(max_entries: u64, max_bytes: u64, ttl: Duration) -> Self {
        let floor = (max_bytes / max_entries.max(1)).max(1);
        let weigh = move |key: &String, value: &Bytes| -> u32 {
            let bytes = (key.len() + value.len()) as u64;
            u32::try_from(bytes.max(floor)).unwrap_or(u32::MAX)
        };
        let weigh_request = move |key: &(&'static str, Bytes), value: &Bytes| -> u32 {
            let bytes = (key.1.len() + value.len()) as u64;
            u32::try_from(bytes.max(floor)).unwrap_or(u32::MAX)
        };
        Self {
            inner: Cache::builder()
                .max_capacity(max_bytes)
                .weigher(weigh)
                .time_to_live(ttl)
                .build(),
            by_request: Cache::builder()
                .max_capacity(max_bytes)
                .weigher(weigh_request)
                .time_to_live(ttl)
                .build(),
        }
    }

    /// The answer already given to a request of `operation` with exactly this body.
    pub async fn answer_of_request(&self, operation: &'static str, body: &Bytes) -> Option<Bytes> {
        self.by_request.get(&(operation, body.clone())).await
    }

    /// Remembers the answer to a request of `operation` with this body.
    pub async fn remember_request(&self, operation: &'static str, body: Bytes, answer: Bytes) {
        self.by_request.insert((operation, body), answer).await;
    }

    /// The cached value for `key`, or `compute`'s, computed once however many ask at once.
    pub async fn get_or_compute<E, F>(&self, key: String, compute: F) -> Result<(Bytes, Lookup), std::sync::Arc<E>>
    where
        F: Future<Output = Result<Bytes, E>>,
        E: Send + Sync + 'static,
    {
        let entry = self.inner.entry(key).or_try_insert_with(compute).await?;
        let lookup = if entry.is_fresh() { Lookup::Miss } else { Lookup::Hit };
        Ok((entry.into_value(), lookup))
    }

    /// Entries held now (approximate until pending maintenance runs).
    pub fn entries(&self) -> u64 {
        self.inner.entry_count()
    }

    /// The entries' weight now: their bytes, each counted as at least `max_bytes / max_entries`
    /// (approximate until pending maintenance runs).
    pub fn weight(&self) -> u64 {
        self.inner.weighted_size()
    }

    /// Runs pending maintenance (evictions), so `entries` is exact.
    pub async fn sync(&self) {
        self.inner.run_pending_tasks().await;
        self.by_request.run_pending_tasks().await;
    }

    /// Entries of the index by request bytes (approximate until pending maintenance runs).
    pub fn request_entries(&self) -> u64 {
        self.by_request.entry_count()
    }
}

#[cfg(test)]
mod tests {
    use std::sync::Arc;
    use std::sync::atomic::{AtomicUsize, Ordering};

    use super::*;

    #[tokio::test]
    async fn concurrent_identical_misses_compute_once() {
        let cache = ResultCache::new(10, 1 << 20, Duration::from_secs(60));
        let runs = Arc::new(AtomicUsize::new(0));
        let calls = (0..8).map(|_| {
            let (cache, runs) = (cache.clone(), runs.clone());
            tokio::spawn(async move {
                cache
                    .get_or_compute("k".into(), async move {
                        runs.fetch_add(1, Ordering::SeqCst);
                        tokio::time::sleep(Duration::from_millis(20)).await;
                        Ok::<_, ()>(Bytes::from_static(b"{}"))
                    })
                    .await
                    .unwrap()
            })
        });
        let results = futures_join(calls).await;
        assert_eq!(runs.load(Ordering::SeqCst), 1);
        assert_eq!(results.iter().filter(|(_, l)| *l == Lookup::Miss).count(), 1);
    }

    async fn futures_join<T: Send + 'static>(handles: impl Iterator<Item = tokio::task::JoinHandle<T>>) -> Vec<T> {
        let mut out = Vec::new();
        for h in handles.collect::<Vec<_>>() {
            out.push(h.await.unwrap());
        }
        out
    }

    #[tokio::test]
    async fn failures_are_not_cached_and_the_cache_is_bounded() {
        let cache = ResultCache::new(3, 1 << 20, Duration::from_secs(60));
        assert!(
            cache
                .get_or_compute("e".into(), async { Err::<Bytes, _>("boom") })
                .await
                .is_err()
        );
        let (_, l) = cache
            .get_or_compute("e".into(), async { Ok::<_, ()>(Bytes::from_static(b"1")) })
            .await
            .unwrap();
        assert_eq!(l, Lookup::Miss, "the error was not kept");
        for i in 0..20 {
            cache
                .get_or_compute(format!("k{i}"), async { Ok::<_, ()>(Bytes::from_static(b"x")) })
                .await
                .unwrap();
        }
        cache.sync().await;
        assert!(cache.entries() <= 3, "{} entries", cache.entries());
    }

    #[tokio::test]
    async fn large_answers_are_bounded_by_bytes_and_small_ones_by_count() {
        // 64 kB budget, 100 entries: 40 answers of 10 kB fit six at a time; 500 of 10 bytes
        // fit 100 at a time (each weighs at least 640 bytes).
        let cache = ResultCache::new(100, 64_000, Duration::from_secs(60));
        let big = Bytes::from(vec![b'x'; 10_000]);
        for i in 0..40 {
            let v = big.clone();
            cache
                .get_or_compute(format!("big{i}"), async move { Ok::<_, ()>(v) })
                .await
                .unwrap();
        }
        cache.sync().await;
        assert!(cache.weight() <= 64_000, "{} bytes", cache.weight());
        assert!((4..=6).contains(&cache.entries()), "{} large entries", cache.entries());
        for i in 0..500 {
            cache
                .get_or_compute(format!("s{i}"), async {
                    Ok::<_, ()>(Bytes::from_static(b"0123456789"))
                })
                .await
                .unwrap();
        }
        cache.sync().await;
        assert!(cache.weight() <= 64_000, "{} bytes", cache.weight());
        assert!(cache.entries() <= 100, "{} small entries", cache.entries());
    }
}
