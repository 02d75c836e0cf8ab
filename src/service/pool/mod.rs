//! The solver pool: bounded concurrency on tokio's blocking threads, admission by cost.
//!
//! Every job states its worst-case work in integration steps ([`crate::model::cost`], computed
//! at validation). Two lanes take them (docs/reliability.md §8):
//!
//! * **small** jobs (at most `solver.small_request_steps`, and every chart or table drawn) take
//!   one of `solver.workers` permits and run on their blocking thread at [`SOLVER_NICE`]; their
//!   parallel parts use rayon's global pool, which only small jobs use;
//! * **large** jobs take permits weighted in steps from `solver.large_steps_in_flight` (by default
//!   the request budget: one largest request at a time, or several smaller ones, at most
//!   `solver.large_workers`), and each runs in a rayon pool of its own
//!   (`solver.threads_per_large_request` threads) at [`LARGE_NICE`].
//!
//! So a large request's parallel work never queues in front of a small request's: they share no
//! work queue, and the kernel's scheduler shares the cores by nice value, which favours the
//! small lane about three to one. tokio's semaphores are fair (first come, first served) within
//! a lane; a large request waiting for steps never holds up a small one.
//!
//! A third lane, **live**, takes the live calls of a bridge's control room
//! (`/sites/{name}/postings`, [`Work::Live`]): they cost microseconds, so they never
//! wait behind solver work. It has as many workers as the small lane and
//! [`LIVE_QUEUE_FACTOR`] times its queue.
//!
//! **No client holds more than its share of a lane**: half its places (workers and queue; for
//! the large lane, `large_workers` and its queue), at least one. A client is the connection's
//! address (an IPv6 client's /64, as the connection cap counts it), which the server sets for
//! each request ([`CLIENT`]); past its share a client is refused at once (503) while others
//! still find places. A request with no client (a test driving the router directly) has no
//! share to keep.
//!
//! A queue counter per lane bounds the requests waiting for permits: past it the pool refuses
//! at once (the handler answers 503 with `Retry-After`) instead of queueing without bound. The
//! permit moves into the blocking job and is released when the job really ends, so a request
//! that times out cannot free a slot its run still occupies; it sets the run's cancellation
//! flag instead, and the run stops within 64 steps.

use std::collections::HashMap;
use std::net::IpAddr;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use tokio::sync::{OwnedSemaphorePermit, Semaphore};
use tokio::time::Instant;

use crate::api::Limits;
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

/// How the pool is sized (from `[solver]` of the configuration).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PoolSettings {
    /// Small jobs at once.
    pub small_workers: usize,
    /// Small jobs that may wait.
    pub small_queue: usize,
    /// The most worst-case steps of a small job.
    pub small_request_steps: f64,
    /// Worst-case steps of large jobs running at once.
    pub large_steps_in_flight: f64,
    /// Large jobs that may wait.
    pub large_queue: usize,
    /// Most large jobs at once: each takes at least this share of the lane's steps.
    pub large_workers: usize,
    /// Rayon threads of one large job.
    pub threads_per_large_job: usize,
}

impl PoolSettings {
    /// `workers` small workers with `queue` places and a large lane as wide as the cores,
    /// taking one job of `budget_steps` at a time.
    pub fn simple(workers: usize, queue: usize, budget_steps: f64) -> Self {
        let cores = std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1);
        Self {
            small_workers: workers,
            small_queue: queue,
            small_request_steps: 2e6,
            large_steps_in_flight: budget_steps,
            large_queue: queue,
            large_workers: 2,
            threads_per_large_job: cores,
        }
    }
}

/// Permits of the large lane are counted in thousands of steps (a semaphore holds `u32`s).
const STEPS_PER_PERMIT: f64 = 1000.0;

/// The live lane's queue is this many times the small lane's.
pub const LIVE_QUEUE_FACTOR: usize = 8;

tokio::task_local! {
    /// The client of the request being served (set by the server for each request).
    pub static CLIENT: IpAddr;
}

/// How many places of a lane each client holds.
type Holders = Arc<Mutex<HashMap<IpAddr, usize>>>;

/// A client's place in a lane, given back when dropped.
#[derive(Debug)]
struct Place(Option<(Holders, IpAddr)>);

impl Drop for Place {
    fn drop(&mut self) {
        if let Some((holders, client)) = self.0.take() {
            let mut held = holders.lock().unwrap_or_else(|p| p.into_inner());
            if let Some(n) = held.get_mut(&client) {
                *n -= 1;
                if *n == 0 {
                    held.remove(&client);
                }
            }
        }
    }
}

/// What a job holds while it runs: its permits and its client's place.
#[derive(Debug)]
struct Admission(#[allow(dead_code)] OwnedSemaphorePermit, #[allow(dead_code)] Place);

/// One lane: its permits, its waiting count, and each client's places.
#[derive(Debug)]
struct Lane {
    permits: Arc<Semaphore>,
    capacity: u32,
    queue_capacity: usize,
    waiting: AtomicUsize,
    holders: Holders,
    /// The most places (running or waiting) one client may hold.
    share: usize,
}

impl Lane {
    /// A lane of `capacity` permits and `queue_capacity` waiting places, whose jobs run at most
    /// `places` at once (with the queue: the places a client takes half of).
    fn new(capacity: u32, queue_capacity: usize, places: usize) -> Self {
        let capacity = capacity.max(1);
        Self {
            permits: Arc::new(Semaphore::new(capacity as usize)),
            capacity,
            queue_capacity,
            waiting: AtomicUsize::new(0),
            holders: Arc::default(),
            share: ((places + queue_capacity) / 2).max(1),
        }
    }

    /// A place for the current request's client, or `Full` when it holds its share.
    fn place(&self) -> Result<Place, PoolError> {
        let Ok(client) = CLIENT.try_with(|c| *c) else {
            return Ok(Place(None));
        };
        let mut held = self.holders.lock().unwrap_or_else(|p| p.into_inner());
        let n = held.entry(client).or_insert(0);
        if *n >= self.share {
            return Err(PoolError::Full);
        }
        *n += 1;
        Ok(Place(Some((self.holders.clone(), client))))
    }

    /// `n` permits (at most the lane's capacity) by `deadline`, or at once if free; `Full` when
    /// the queue is full or the client holds its share.
    async fn admit(&self, n: u32, deadline: Instant) -> Result<Admission, PoolError> {
        let place = self.place()?;
        Ok(Admission(self.acquire(n, deadline).await?, place))
    }

    /// `n` permits (at most the lane's capacity) by `deadline`, or at once if free; `Full` when
    /// the queue is full.
    async fn acquire(&self, n: u32, deadline: Instant) -> Result<OwnedSemaphorePermit, PoolError> {
        let n = n.clamp(1, self.capacity);
        if let Ok(p) = self.permits.clone().try_acquire_many_owned(n) {
            return Ok(p);
        }
        if self.waiting.fetch_add(1, Ordering::SeqCst) >= self.queue_capacity {
            self.waiting.fetch_sub(1, Ordering::SeqCst);
            return Err(PoolError::Full);
        }
        let acquired = tokio::time::timeout_at(deadline, self.permits.clone().acquire_many_owned(n)).await;
        self.waiting.fetch_sub(1, Ordering::SeqCst);
        match acquired {
            Ok(Ok(p)) => Ok(p),
            _ => Err(PoolError::TimedOut),
        }
    }
}

/// Bounded solver concurrency in two lanes, and a lane of its own for live calls.
#[derive(Debug)]
pub struct SolverPool {
    small: Lane,
    large: Lane,
    live: Lane,
    settings: PoolSettings,
    running: Arc<AtomicUsize>,
}

/// Which lane a job takes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Work {
    /// Solver work of this many worst-case steps (the small or the large lane).
    Solver(f64),
    /// A live call (the live lane).
    Live,
}

impl SolverPool {
    /// A pool of `workers` concurrent small jobs with `queue_capacity` waiting places, and a
    /// large lane of one `budget_steps` job at a time ([`PoolSettings::simple`]).
    pub fn new(workers: usize, queue_capacity: usize) -> Self {
        Self::with_settings(PoolSettings::simple(
            workers,
            queue_capacity,
            Limits::default().max_steps_per_request,
        ))
    }

    /// A pool sized by `settings`.
    pub fn with_settings(settings: PoolSettings) -> Self {
        let large_permits = (settings.large_steps_in_flight / STEPS_PER_PERMIT)
            .ceil()
            .clamp(1.0, u32::MAX as f64) as u32;
        let small_workers = settings.small_workers.max(1);
        Self {
            small: Lane::new(small_workers as u32, settings.small_queue, small_workers),
            large: Lane::new(large_permits, settings.large_queue, settings.large_workers.max(1)),
            live: Lane::new(
                small_workers as u32,
                LIVE_QUEUE_FACTOR * settings.small_queue,
                small_workers,
            ),
            settings,
            running: Arc::new(AtomicUsize::new(0)),
        }
    }

    /// Configured small-lane worker count.
    pub fn workers(&self) -> usize {
        self.small.capacity as usize
    }

    /// Requests waiting for a worker now (every lane).
    pub fn queue_depth(&self) -> usize {
        [&self.small, &self.large, &self.live]
            .iter()
            .map(|l| l.waiting.load(Ordering::Relaxed))
            .sum()
    }

    /// Jobs running now (both lanes).
    pub fn running(&self) -> usize {
        self.running.load(Ordering::Relaxed)
    }

    /// Whether a job of `cost_steps` takes the large lane.
    pub fn is_large(&self, cost_steps: f64) -> bool {
        cost_steps > self.settings.small_request_steps
    }

    /// Runs `job`, whose worst case is `cost_steps` integration steps, on a blocking thread
    /// once its lane admits it, within `timeout` of now.
    ///
    /// The job receives the cancellation flag that a timeout sets. The current tracing span
    /// goes with the job, so its log lines keep the request id.
    pub async fn run<T, F>(&self, cost_steps: f64, timeout: Duration, job: F) -> Result<T, PoolError>
    where
        F: FnOnce(Cancel) -> T + Send + 'static,
        T: Send + 'static,
    {
        self.run_on(Work::Solver(cost_steps), timeout, job).await
    }

    /// Runs `job` on the lane `work` takes (a live call's never waits behind solver work),
    /// within `timeout` of now.
    pub async fn run_on<T, F>(&self, work: Work, timeout: Duration, job: F) -> Result<T, PoolError>
    where
        F: FnOnce(Cancel) -> T + Send + 'static,
        T: Send + 'static,
    {
        let deadline = Instant::now() + timeout;
        let large = matches!(work, Work::Solver(cost_steps) if self.is_large(cost_steps));
        let permit = match work {
            Work::Solver(cost_steps) if large => {
                // At least 1/large_workers of the lane, so that at most that many run at once.
                let floor = self.large.capacity / self.settings.large_workers.max(1) as u32;
                let n = (cost_steps / STEPS_PER_PERMIT).ceil().min(u32::MAX as f64) as u32;
                let n = n.max(floor);
                self.large.admit(n, deadline).await?
            }
            Work::Solver(_) => self.small.admit(1, deadline).await?,
            Work::Live => self.live.admit(1, deadline).await?,
        };
        let threads = self.settings.threads_per_large_job.max(1);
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
            if large {
                // A rayon pool of the job's own: its parallel work queues behind nobody's and
                // nobody's behind it. (Failing to start threads, it runs on this one.)
                let span = tracing::Span::current();
                match rayon::ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .thread_name(|i| format!("gustlimit-large-{i}"))
                    .start_handler(|_| set_thread_nice(LARGE_NICE))
                    .build()
                {
                    Ok(pool) => pool.install(move || {
                        let _entered = span.enter();
                        job(job_cancel)
                    }),
                    Err(_) => job(job_cancel),
                }
            } else {
                job(job_cancel)
            }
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

/// Nice value of a large job's threads: below the small jobs', so that the kernel gives a
/// small job about three times a large thread's share of a core (weights 110 and 36).
pub const LARGE_NICE: i32 = 15;

/// Lowers the calling thread's scheduling priority to [`SOLVER_NICE`]. Used for the blocking
/// threads that run solver jobs and for rayon's global workers.
pub fn lower_thread_priority() {
    set_thread_nice(SOLVER_NICE);
}

/// Sets the calling thread's nice value (Linux: nice values are per thread). Raising it needs
/// no privilege; a failure leaves the priority as it was.
pub fn set_thread_nice(nice: i32) {
    #[cfg(target_os = "linux")]
    // SAFETY: gettid and setpriority take no pointers.
    unsafe {
        let tid = libc::syscall(libc::SYS_gettid) as libc::id_t;
        let _ = libc::setpriority(libc::PRIO_PROCESS, tid, nice);
    }
    #[cfg(not(target_os = "linux"))]
    let _ = nice;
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

/// Holds a worker's permit, its client's place and its place in the running count until the
/// job ends.
struct SlotGuard(#[allow(dead_code)] Admission, Arc<AtomicUsize>);

impl Drop for SlotGuard {
    fn drop(&mut self) {
        self.1.fetch_sub(1, Ordering::SeqCst);
    }
}

#[cfg(test)]
mod tests;
