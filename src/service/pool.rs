//! The solver pool: bounded concurrency on tokio's blocking threads.
//!
//! tokio's blocking pool is unbounded, so a semaphore with one permit per worker bounds the
//! solver runs, and a queue counter bounds the requests waiting for a permit: past it the pool
//! refuses at once (the handler answers 503 with `Retry-After`) instead of queueing without
//! bound. The permit moves into the blocking job and is released when the job really ends, so
//! a request that times out cannot free a slot its run still occupies; it sets the run's
//! cancellation flag instead, and the run stops within 64 steps.

use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Duration;

use tokio::sync::Semaphore;
use tokio::time::Instant;

use crate::model::simulate::Cancel;

/// Why a job did not produce a result.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PoolError {
    /// Every worker is busy and the queue is full.
    Full,
    /// The deadline passed (waiting or running); a running job was cancelled.
    TimedOut,
    /// The job panicked.
    Panicked,
}

/// Bounded solver concurrency.
#[derive(Debug)]
pub struct SolverPool {
    permits: Arc<Semaphore>,
    workers: usize,
    queue_capacity: usize,
    waiting: AtomicUsize,
    running: Arc<AtomicUsize>,
}

impl SolverPool {
    /// A pool of `workers` concurrent jobs with `queue_capacity` waiting places.
    pub fn new(workers: usize, queue_capacity: usize) -> Self {
        let workers = workers.max(1);
        Self {
            permits: Arc::new(Semaphore::new(workers)),
            workers,
            queue_capacity,
            waiting: AtomicUsize::new(0),
            running: Arc::new(AtomicUsize::new(0)),
        }
    }

    /// Configured worker count.
    pub fn workers(&self) -> usize {
        self.workers
    }

    /// Requests waiting for a worker now.
    pub fn queue_depth(&self) -> usize {
        self.waiting.load(Ordering::Relaxed)
    }

    /// Jobs running now.
    pub fn running(&self) -> usize {
        self.running.load(Ordering::Relaxed)
    }

    /// Runs `job` on a blocking thread once a worker is free, within `timeout` of now.
    ///
    /// The job receives the cancellation flag that a timeout sets. The current tracing span
    /// goes with the job, so its log lines keep the request id.
    pub async fn run<T, F>(&self, timeout: Duration, job: F) -> Result<T, PoolError>
    where
        F: FnOnce(Cancel) -> T + Send + 'static,
        T: Send + 'static,
    {
        let deadline = Instant::now() + timeout;
        let permit = match self.permits.clone().try_acquire_owned() {
            Ok(p) => p,
            Err(_) => {
                if self.waiting.fetch_add(1, Ordering::SeqCst) >= self.queue_capacity {
                    self.waiting.fetch_sub(1, Ordering::SeqCst);
                    return Err(PoolError::Full);
                }
                let acquired = tokio::time::timeout_at(deadline, self.permits.clone().acquire_owned()).await;
                self.waiting.fetch_sub(1, Ordering::SeqCst);
                match acquired {
                    Ok(Ok(p)) => p,
                    _ => return Err(PoolError::TimedOut),
                }
            }
        };
        let cancel = Cancel::new();
        let job_cancel = cancel.clone();
        let span = tracing::Span::current();
        let running = self.running.clone();
        running.fetch_add(1, Ordering::SeqCst);
        let handle = tokio::task::spawn_blocking(move || {
            lower_thread_priority();
            let _entered = span.enter();
            // Released when the job ends, whatever happens to the request that started it.
            let _slot = SlotGuard(permit, running);
            job(job_cancel)
        });
        // If the request goes away (the client disconnects and the handler is dropped), the
        // run is cancelled too rather than finishing for nobody.
        let mut abandon = CancelOnDrop(Some(cancel.clone()));
        let outcome = match tokio::time::timeout_at(deadline, handle).await {
            Ok(Ok(value)) => Ok(value),
            Ok(Err(_)) => Err(PoolError::Panicked),
            Err(_) => {
                cancel.cancel();
                Err(PoolError::TimedOut)
            }
        };
        abandon.0 = None;
        outcome
    }
}

/// Nice value of solver threads: below the async workers, so that `/healthz`, `/readyz`,
/// `/metrics` and cache hits keep their latency while every core is solving.
pub const SOLVER_NICE: i32 = 10;

/// Lowers the calling thread's scheduling priority to [`SOLVER_NICE`] (Linux: nice values are
/// per thread). Used for the blocking threads that run solver jobs and for rayon's workers.
pub fn lower_thread_priority() {
    #[cfg(target_os = "linux")]
    // SAFETY: gettid and setpriority take no pointers; a failure leaves the priority as it was.
    unsafe {
        let tid = libc::syscall(libc::SYS_gettid) as libc::id_t;
        let _ = libc::setpriority(libc::PRIO_PROCESS, tid, SOLVER_NICE);
    }
}

/// Cancels a run when dropped while still armed.
struct CancelOnDrop(Option<Cancel>);

impl Drop for CancelOnDrop {
    fn drop(&mut self) {
        if let Some(c) = self.0.take() {
            c.cancel();
        }
    }
}

/// Holds a worker's permit and its place in the running count until the job ends.
struct SlotGuard(#[allow(dead_code)] tokio::sync::OwnedSemaphorePermit, Arc<AtomicUsize>);

impl Drop for SlotGuard {
    fn drop(&mut self) {
        self.1.fetch_sub(1, Ordering::SeqCst);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[tokio::test(flavor = "multi_thread", worker_threads = 2)]
    async fn a_full_queue_refuses_at_once_and_recovers() {
        let pool = Arc::new(SolverPool::new(1, 1));
        let (tx, rx) = std::sync::mpsc::channel::<()>();
        let p = pool.clone();
        let first = tokio::spawn(async move { p.run(Duration::from_secs(10), move |_| rx.recv().ok()).await });
        while pool.running() == 0 {
            tokio::task::yield_now().await;
        }
        let p = pool.clone();
        let second = tokio::spawn(async move { p.run(Duration::from_secs(10), |_| 2).await });
        while pool.queue_depth() == 0 {
            tokio::task::yield_now().await;
        }
        let started = std::time::Instant::now();
        assert_eq!(pool.run(Duration::from_secs(10), |_| 3).await, Err(PoolError::Full));
        assert!(started.elapsed() < Duration::from_millis(50), "refused at once");
        tx.send(()).unwrap();
        assert_eq!(first.await.unwrap(), Ok(Some(())));
        assert_eq!(second.await.unwrap(), Ok(2));
        assert_eq!(pool.run(Duration::from_secs(1), |_| 4).await, Ok(4));
    }

    #[tokio::test(flavor = "multi_thread", worker_threads = 2)]
    async fn a_timeout_cancels_the_job_and_frees_its_slot() {
        let pool = SolverPool::new(1, 0);
        let r = pool
            .run(Duration::from_millis(50), |cancel: Cancel| {
                while !cancel.is_cancelled() {
                    std::thread::sleep(Duration::from_millis(1));
                }
            })
            .await;
        assert_eq!(r, Err(PoolError::TimedOut));
        // The slot frees as soon as the job sees the flag.
        let deadline = std::time::Instant::now() + Duration::from_secs(1);
        while pool.running() > 0 {
            assert!(
                std::time::Instant::now() < deadline,
                "the cancelled job still holds its slot"
            );
            tokio::time::sleep(Duration::from_millis(1)).await;
        }
        assert_eq!(pool.run(Duration::from_secs(1), |_| 7).await, Ok(7));
    }

    #[tokio::test(flavor = "multi_thread", worker_threads = 2)]
    async fn an_abandoned_request_cancels_its_run() {
        let pool = Arc::new(SolverPool::new(1, 0));
        let (seen_tx, seen_rx) = std::sync::mpsc::channel::<bool>();
        let p = pool.clone();
        let request = tokio::spawn(async move {
            p.run(Duration::from_secs(30), move |cancel: Cancel| {
                while !cancel.is_cancelled() {
                    std::thread::sleep(Duration::from_millis(1));
                }
                let _ = seen_tx.send(true);
            })
            .await
        });
        while pool.running() == 0 {
            tokio::task::yield_now().await;
        }
        request.abort();
        let seen = tokio::task::spawn_blocking(move || seen_rx.recv_timeout(Duration::from_secs(2)))
            .await
            .unwrap();
        assert_eq!(seen, Ok(true), "the run saw the cancellation");
    }

    #[tokio::test(flavor = "multi_thread", worker_threads = 2)]
    async fn a_panicking_job_is_reported_and_the_pool_goes_on() {
        let pool = SolverPool::new(1, 0);
        let r: Result<(), _> = pool.run(Duration::from_secs(1), |_| panic!("injected")).await;
        assert_eq!(r, Err(PoolError::Panicked));
        assert_eq!(pool.run(Duration::from_secs(1), |_| 1).await, Ok(1));
    }
}
