//! The pool's lanes, queues, shares, timeouts and panics, on jobs that block on purpose.

use super::*;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_full_queue_refuses_at_once_and_recovers() {
    let pool = Arc::new(SolverPool::new(1, 1));
    let (tx, rx) = std::sync::mpsc::channel::<()>();
    let p = pool.clone();
    let first = tokio::spawn(async move { p.run(0.0, Duration::from_secs(10), move |_| rx.recv().ok()).await });
    while pool.running() == 0 {
        tokio::task::yield_now().await;
    }
    let p = pool.clone();
    let second = tokio::spawn(async move { p.run(0.0, Duration::from_secs(10), |_| 2).await });
    while pool.queue_depth() == 0 {
        tokio::task::yield_now().await;
    }
    let started = std::time::Instant::now();
    assert_eq!(
        pool.run(0.0, Duration::from_secs(10), |_| 3).await,
        Err(PoolError::Full)
    );
    assert!(started.elapsed() < Duration::from_millis(50), "refused at once");
    tx.send(()).unwrap();
    assert_eq!(first.await.unwrap(), Ok(Some(())));
    assert_eq!(second.await.unwrap(), Ok(2));
    assert_eq!(pool.run(0.0, Duration::from_secs(1), |_| 4).await, Ok(4));
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_client_holds_at_most_half_of_a_lane_and_live_calls_never_wait_behind_solver_work() {
    // 1 worker and 5 places: a client's share is (1 + 5) / 2 = 3.
    let pool = Arc::new(SolverPool::new(1, 5));
    let (tx, rx) = std::sync::mpsc::channel::<()>();
    let rx = Arc::new(std::sync::Mutex::new(rx));
    let stranger: IpAddr = "127.0.0.2".parse().unwrap();
    let mut held = Vec::new();
    for _ in 0..3 {
        let (p, rx) = (pool.clone(), rx.clone());
        held.push(tokio::spawn(CLIENT.scope(stranger, async move {
            p.run(0.0, Duration::from_secs(10), move |_| rx.lock().unwrap().recv().ok())
                .await
        })));
    }
    while pool.running() + pool.queue_depth() < 3 {
        tokio::task::yield_now().await;
    }
    // Its fourth is refused at once; another client's is taken (it waits for the worker).
    let fourth = CLIENT
        .scope(stranger, pool.run(0.0, Duration::from_secs(10), |_| 0))
        .await;
    assert_eq!(fourth, Err(PoolError::Full));
    let p = pool.clone();
    let other = tokio::spawn(CLIENT.scope("127.0.0.1".parse().unwrap(), async move {
        p.run(0.0, Duration::from_secs(10), |_| 5).await
    }));
    // A live call runs while the solver lane is full, for either client.
    let live = CLIENT
        .scope(stranger, pool.run_on(Work::Live, Duration::from_secs(1), |_| 6))
        .await;
    assert_eq!(live, Ok(6));
    for _ in 0..3 {
        tx.send(()).unwrap();
    }
    for h in held {
        assert_eq!(h.await.unwrap(), Ok(Some(())));
    }
    assert_eq!(other.await.unwrap(), Ok(5));
    // Its places given back, the stranger is taken again.
    assert_eq!(
        CLIENT
            .scope(stranger, pool.run(0.0, Duration::from_secs(1), |_| 7))
            .await,
        Ok(7)
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_timeout_cancels_the_job_and_frees_its_slot() {
    let pool = SolverPool::new(1, 0);
    let r = pool
        .run(0.0, Duration::from_millis(50), |cancel: Cancel| {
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
    assert_eq!(pool.run(0.0, Duration::from_secs(1), |_| 7).await, Ok(7));
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_abandoned_request_cancels_its_run() {
    let pool = Arc::new(SolverPool::new(1, 0));
    let (seen_tx, seen_rx) = std::sync::mpsc::channel::<bool>();
    let p = pool.clone();
    let request = tokio::spawn(async move {
        p.run(0.0, Duration::from_secs(30), move |cancel: Cancel| {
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

fn two_lanes() -> SolverPool {
    SolverPool::with_settings(PoolSettings {
        small_workers: 1,
        small_queue: 4,
        small_request_steps: 1000.0,
        large_steps_in_flight: 100_000.0,
        large_queue: 4,
        large_workers: 2,
        threads_per_large_job: 2,
    })
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_running_large_job_does_not_hold_up_a_small_one() {
    let pool = Arc::new(two_lanes());
    let release = Arc::new(std::sync::atomic::AtomicBool::new(false));
    let busy_threads = Arc::new(AtomicUsize::new(0));
    let p = pool.clone();
    let (r, b) = (release.clone(), busy_threads.clone());
    // The largest job there can be, every thread of its parallel part busy until told.
    let large = tokio::spawn(async move {
        p.run(100_000.0, Duration::from_secs(10), move |_| {
            rayon::scope(|s| {
                for _ in 0..rayon::current_num_threads() {
                    s.spawn(|_| {
                        b.fetch_add(1, Ordering::SeqCst);
                        while !r.load(Ordering::SeqCst) {
                            std::thread::sleep(Duration::from_millis(1));
                        }
                    });
                }
            });
        })
        .await
    });
    while busy_threads.load(Ordering::SeqCst) < 2 {
        tokio::task::yield_now().await;
    }
    // A second large job waits (the lane's steps are taken) ...
    let p = pool.clone();
    let waiting = tokio::spawn(async move { p.run(50_000.0, Duration::from_secs(10), |_| 5).await });
    while pool.queue_depth() == 0 {
        tokio::task::yield_now().await;
    }
    // ... and a small one runs at once, its parallel part included (with one shared rayon
    // pool it would wait for the large job's tasks).
    let small = pool
        .run(10.0, Duration::from_secs(2), |_| {
            use rayon::prelude::*;
            (0..1000u64).into_par_iter().sum::<u64>()
        })
        .await;
    assert_eq!(small, Ok(499_500));
    release.store(true, Ordering::SeqCst);
    assert_eq!(large.await.unwrap(), Ok(()));
    assert_eq!(waiting.await.unwrap(), Ok(5));
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn large_jobs_are_admitted_by_their_steps_and_run_in_a_pool_of_their_own() {
    let pool = Arc::new(two_lanes());
    // Two jobs of half the lane's steps run together: each waits for the other to start.
    let barrier = Arc::new(std::sync::Barrier::new(2));
    let job = |b: Arc<std::sync::Barrier>| {
        move |_| {
            b.wait();
            (rayon::current_thread_index().is_some(), rayon::current_num_threads())
        }
    };
    let (a, b) = tokio::join!(
        pool.run(50_000.0, Duration::from_secs(5), job(barrier.clone())),
        pool.run(50_000.0, Duration::from_secs(5), job(barrier.clone())),
    );
    assert_eq!(a, Ok((true, 2)), "inside a rayon pool of the configured two threads");
    assert_eq!(b, Ok((true, 2)));
    // A small job is not in a pool of its own.
    assert_eq!(
        pool.run(10.0, Duration::from_secs(5), |_| rayon::current_thread_index())
            .await,
        Ok(None)
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_panicking_job_is_reported_and_the_pool_goes_on() {
    let pool = SolverPool::new(1, 0);
    // Generous deadlines: the answers come at once, and a busy machine must not turn them
    // into time-outs.
    let r: Result<(), _> = pool.run(0.0, Duration::from_secs(60), |_| panic!("injected")).await;
    assert_eq!(r, Err(PoolError::Panicked));
    assert_eq!(pool.run(0.0, Duration::from_secs(60), |_| 1).await, Ok(1));
}
