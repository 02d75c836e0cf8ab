//! The listener's accept loop and each connection's limits (issue 11, row 2).
//!
//! `axum::serve` has no header, idle or write timeout and no connection cap: 20,000 idle
//! sockets ran the process out of file descriptors. Here each accepted connection is served by
//! hyper's HTTP/1.1 connection with:
//!
//! * a **connection cap** (`server.max_connections`): past it a new connection is closed at
//!   once, and the cap is kept below the process's file-descriptor limit ([`fd_headroom`]);
//! * a **header-read timeout** (`server.header_read_timeout_s`, hyper's): from the moment the
//!   connection is ready for a request (it opened, or the previous answer went out) until the
//!   request's head is in, however slowly it trickles (slowloris);
//! * an **idle timeout** (`server.keep_alive_idle_s`): no byte in or out for that long while no
//!   request is in flight and no answer waits on the client closes the connection;
//! * a **write timeout** (`server.write_timeout_s`): a write that waits that long with nothing
//!   of the answer read by the client meanwhile (the kernel's send queue for it did not fall)
//!   closes the connection, freeing the answer it pinned — as nginx's `send_timeout`.
//!
//! (The body-read deadline, `server.body_read_timeout_s`, is a layer of the router, so that a
//! half-sent body answers 408.) Shutdown is graceful: the listener closes, each connection
//! finishes its request in flight and closes.

use std::future::Future;
use std::io;
use std::pin::Pin;
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::task::{Context, Poll};
use std::time::Duration;

use axum::Router;
use hyper::body::Incoming;
use hyper_util::rt::{TokioIo, TokioTimer};
use tokio::io::{AsyncRead, AsyncWrite, ReadBuf};
use tokio::net::{TcpListener, TcpStream};
use tokio::sync::Semaphore;
use tokio::time::{Instant, Sleep};
use tower::ServiceExt;

use super::metrics::Metrics;

/// The limits of each connection (from `[server]`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ConnectionLimits {
    pub max_connections: usize,
    pub header_read_timeout: Duration,
    pub keep_alive_idle: Duration,
    pub write_timeout: Duration,
}

/// The most a connection buffers of what the client sends (hyper's read buffer).
pub const READ_BUFFER_BYTES: usize = 64 * 1024;

/// File descriptors kept for everything but client connections (the listener, logs, the
/// configuration and fleet files, tokio's own).
pub const FD_RESERVE: usize = 64;

/// Raises the soft file-descriptor limit to the hard one and returns how many connections it
/// leaves room for (`None` where it cannot be read): the connection cap in force is the lower
/// of this and `server.max_connections`, so the fd limit is never the limit.
pub fn fd_headroom() -> Option<usize> {
    #[cfg(unix)]
    // SAFETY: getrlimit and setrlimit read and write the struct we pass, nothing else.
    unsafe {
        let mut r = libc::rlimit {
            rlim_cur: 0,
            rlim_max: 0,
        };
        if libc::getrlimit(libc::RLIMIT_NOFILE, &mut r) != 0 {
            return None;
        }
        if r.rlim_cur < r.rlim_max {
            let raised = libc::rlimit {
                rlim_cur: r.rlim_max,
                rlim_max: r.rlim_max,
            };
            if libc::setrlimit(libc::RLIMIT_NOFILE, &raised) == 0 {
                r.rlim_cur = r.rlim_max;
            }
        }
        Some((r.rlim_cur as usize).saturating_sub(FD_RESERVE))
    }
    #[cfg(not(unix))]
    None
}

/// Accepts connections on `listener` and serves `app` on each within `limits` until
/// `shutdown` resolves; then stops accepting and waits for the open connections to finish
/// their requests in flight.
pub async fn serve<S>(
    listener: TcpListener,
    app: Router,
    limits: ConnectionLimits,
    metrics: Arc<Metrics>,
    shutdown: S,
) -> io::Result<()>
where
    S: Future<Output = ()> + Send,
{
    let cap = match fd_headroom() {
        Some(room) if room < limits.max_connections => {
            tracing::warn!(
                configured = limits.max_connections,
                in_force = room,
                "server.max_connections is above what the file-descriptor limit allows; using the lower"
            );
            room
        }
        _ => limits.max_connections,
    };
    let slots = Arc::new(Semaphore::new(cap));
    let graceful = hyper_util::server::graceful::GracefulShutdown::new();
    let mut http = hyper::server::conn::http1::Builder::new();
    http.timer(TokioTimer::new())
        .header_read_timeout(limits.header_read_timeout)
        // A connection's read buffer, and so the largest request head, is 64 KiB (hyper's
        // default, ~400 kB, times the connection cap was most of the worst-case memory).
        .max_buf_size(READ_BUFFER_BYTES)
        .keep_alive(true);
    tokio::pin!(shutdown);
    loop {
        let (tcp, _peer) = tokio::select! {
            accepted = listener.accept() => match accepted {
                Ok(a) => a,
                Err(e) => {
                    // Out of descriptors or a connection reset before it was taken: wait a
                    // little rather than spin, and go on.
                    tracing::debug!("accept failed: {e}");
                    tokio::time::sleep(Duration::from_millis(20)).await;
                    continue;
                }
            },
            _ = &mut shutdown => break,
        };
        let Ok(slot) = slots.clone().try_acquire_owned() else {
            metrics.connection_refused();
            drop(tcp);
            continue;
        };
        // Without TCP_NODELAY a response that leaves in two segments waits for the client's
        // delayed ACK (~40 ms): it showed as a 50 ms p99 under load.
        let _ = tcp.set_nodelay(true);
        let busy = Arc::new(AtomicUsize::new(0));
        let io = TokioIo::new(GuardedIo::new(tcp, limits, busy.clone()));
        let app = app.clone();
        let service = hyper::service::service_fn(move |request: hyper::Request<Incoming>| {
            let app = app.clone();
            let in_flight = InFlight::new(busy.clone());
            async move {
                let response = app.oneshot(request.map(axum::body::Body::new)).await;
                drop(in_flight);
                response
            }
        });
        let connection = graceful.watch(http.serve_connection(io, service));
        let metrics = metrics.clone();
        metrics.connection_opened();
        tokio::spawn(async move {
            if let Err(e) = connection.await {
                tracing::debug!("connection closed: {e}");
            }
            metrics.connection_closed();
            drop(slot);
        });
    }
    drop(listener);
    graceful.shutdown().await;
    Ok(())
}

/// Counts a request in flight on its connection while alive.
struct InFlight(Arc<AtomicUsize>);

impl InFlight {
    fn new(busy: Arc<AtomicUsize>) -> Self {
        busy.fetch_add(1, Ordering::SeqCst);
        Self(busy)
    }
}

impl Drop for InFlight {
    fn drop(&mut self) {
        self.0.fetch_sub(1, Ordering::SeqCst);
    }
}

/// A TCP stream with the idle and write timeouts: an idle read (no request in flight) or a
/// write that stays pending past its time fails with `TimedOut`, which closes the connection.
struct GuardedIo {
    inner: TcpStream,
    busy: Arc<AtomicUsize>,
    idle: Duration,
    write: Duration,
    idle_timer: Pin<Box<Sleep>>,
    idle_armed: bool,
    write_timer: Pin<Box<Sleep>>,
    write_armed: bool,
    /// What the kernel still held for the client when the write timer was last armed.
    queued_at_arm: Option<usize>,
}

impl GuardedIo {
    fn new(inner: TcpStream, limits: ConnectionLimits, busy: Arc<AtomicUsize>) -> Self {
        Self {
            inner,
            busy,
            idle: limits.keep_alive_idle,
            write: limits.write_timeout,
            idle_timer: Box::pin(tokio::time::sleep(Duration::ZERO)),
            idle_armed: false,
            write_timer: Box::pin(tokio::time::sleep(Duration::ZERO)),
            write_armed: false,
            queued_at_arm: None,
        }
    }

    /// Called when a write is pending: arms the write timer on the first, fails once it fires
    /// with nothing read by the client since it was armed.
    ///
    /// A pending write is not by itself a stalled client: the kernel wakes a writer only once a
    /// good part of the send buffer (megabytes on a fast link) has drained, which a client
    /// reading steadily but slowly can take longer than the timeout to do. So where the kernel
    /// says how much it still holds for the client ([`queued_bytes`]), a fall since the timer
    /// was armed is progress and re-arms it; only a queue that did not move times out.
    fn write_pending<T>(&mut self, cx: &mut Context<'_>) -> Poll<io::Result<T>> {
        if !self.write_armed {
            self.arm_write_timer();
        }
        loop {
            match self.write_timer.as_mut().poll(cx) {
                Poll::Pending => return Poll::Pending,
                Poll::Ready(()) => {
                    let before = self.queued_at_arm;
                    self.arm_write_timer();
                    match (before, self.queued_at_arm) {
                        (Some(before), Some(now)) if now < before => continue,
                        _ => {
                            return Poll::Ready(Err(io::Error::new(
                                io::ErrorKind::TimedOut,
                                "the client read nothing within server.write_timeout_s",
                            )));
                        }
                    }
                }
            }
        }
    }

    fn arm_write_timer(&mut self) {
        self.write_timer.as_mut().reset(Instant::now() + self.write);
        self.write_armed = true;
        self.queued_at_arm = queued_bytes(&self.inner);
    }

    /// Passes on a write's result, disarming the write timer when it is done. Bytes written are
    /// activity too: an answer still going out to a slow but reading client (after its handler
    /// returned, so with no request counted in flight) restarts the idle timer. (A flush or a
    /// shutdown moves no bytes of its own: it must not, or hyper's flush on every wake-up would
    /// keep an idle connection open for ever.)
    fn written<T>(
        &mut self,
        cx: &mut Context<'_>,
        result: Poll<io::Result<T>>,
        moved: impl Fn(&T) -> bool,
    ) -> Poll<io::Result<T>> {
        match result {
            Poll::Ready(r) => {
                self.write_armed = false;
                if let Ok(v) = &r
                    && moved(v)
                {
                    self.idle_armed = false;
                }
                Poll::Ready(r)
            }
            Poll::Pending => self.write_pending(cx),
        }
    }
}

/// The bytes the kernel still holds for the peer, unsent or unacknowledged (Linux's
/// `SIOCOUTQ`); `None` where it cannot say, and then a write timer that fires always times out.
fn queued_bytes(stream: &TcpStream) -> Option<usize> {
    #[cfg(target_os = "linux")]
    {
        use std::os::fd::AsRawFd;
        let mut queued: libc::c_int = 0;
        // SAFETY: TIOCOUTQ on a socket writes one int, into the one we pass.
        let r = unsafe { libc::ioctl(stream.as_raw_fd(), libc::TIOCOUTQ, &mut queued) };
        (r == 0).then_some(queued as usize)
    }
    #[cfg(not(target_os = "linux"))]
    {
        let _ = stream;
        None
    }
}

impl AsyncRead for GuardedIo {
    fn poll_read(self: Pin<&mut Self>, cx: &mut Context<'_>, buf: &mut ReadBuf<'_>) -> Poll<io::Result<()>> {
        let this = self.get_mut();
        match Pin::new(&mut this.inner).poll_read(cx, buf) {
            Poll::Ready(r) => {
                this.idle_armed = false;
                Poll::Ready(r)
            }
            // A request in flight may wait on the solver as long as its own time limit allows.
            Poll::Pending if this.busy.load(Ordering::SeqCst) > 0 => {
                this.idle_armed = false;
                Poll::Pending
            }
            // An answer waiting on the client's reading is the write timer's to judge, here too:
            // the kernel may hold a writer back for longer than the idle time while a slow client
            // drains its buffer (an answer of 9.5 MB lost its last 2.3 MB to the idle timer).
            Poll::Pending if this.write_armed => {
                this.idle_armed = false;
                this.write_pending(cx)
            }
            Poll::Pending => {
                if !this.idle_armed {
                    this.idle_timer.as_mut().reset(Instant::now() + this.idle);
                    this.idle_armed = true;
                }
                match this.idle_timer.as_mut().poll(cx) {
                    Poll::Ready(()) => Poll::Ready(Err(io::Error::new(
                        io::ErrorKind::TimedOut,
                        "idle for server.keep_alive_idle_s",
                    ))),
                    Poll::Pending => Poll::Pending,
                }
            }
        }
    }
}

impl AsyncWrite for GuardedIo {
    fn poll_write(self: Pin<&mut Self>, cx: &mut Context<'_>, buf: &[u8]) -> Poll<io::Result<usize>> {
        let this = self.get_mut();
        let r = Pin::new(&mut this.inner).poll_write(cx, buf);
        this.written(cx, r, |n| *n > 0)
    }

    fn poll_write_vectored(
        self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        bufs: &[io::IoSlice<'_>],
    ) -> Poll<io::Result<usize>> {
        let this = self.get_mut();
        let r = Pin::new(&mut this.inner).poll_write_vectored(cx, bufs);
        this.written(cx, r, |n| *n > 0)
    }

    fn is_write_vectored(&self) -> bool {
        self.inner.is_write_vectored()
    }

    fn poll_flush(self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<io::Result<()>> {
        let this = self.get_mut();
        let r = Pin::new(&mut this.inner).poll_flush(cx);
        this.written(cx, r, |_| false)
    }

    fn poll_shutdown(self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<io::Result<()>> {
        let this = self.get_mut();
        let r = Pin::new(&mut this.inner).poll_shutdown(cx);
        this.written(cx, r, |_| false)
    }
}
