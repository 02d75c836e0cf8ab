//! The listener's accept loop and each connection's limits.
//!
//! `axum::serve` has no header, idle or write timeout and no connection cap: 20,000 idle
//! sockets ran the process out of file descriptors. Here each accepted connection is served by
//! hyper's HTTP/1.1 connection with:
//!
//! * a **connection cap** (`server.max_connections`): past it a new connection is closed at
//!   once, and the cap is kept below the process's file-descriptor limit ([`fd_headroom`]);
//! * a **cap per client** (`server.max_connections_per_client`): one address (an IPv6 client
//!   by its /64, the block one host is usually given) holds at most this many, so that one
//!   client cannot take every slot ([`ClientSlots`]); behind a proxy every connection is the
//!   proxy's, and the proxy's own per-client limit takes its place (docs/reliability.md);
//! * a **header-read timeout** (`server.header_read_timeout_s`, hyper's): from the moment the
//!   connection is ready for a request (it opened, or the previous answer went out) until the
//!   request's head is in, however slowly it trickles (slowloris);
//! * an **idle timeout** (`server.keep_alive_idle_s`): no byte in or out for that long while no
//!   request is in flight and no answer waits on the client closes the connection;
//! * a **write timeout** (`server.write_timeout_s`): a write that waits that long with nothing
//!   of the answer read by the client meanwhile (the kernel's send queue for it did not fall)
//!   closes the connection, freeing the answer it pinned — as nginx's `send_timeout`;
//! * a **minimum send rate** (`server.min_send_rate_bytes_per_s`): once the client has kept an
//!   answer waiting for `server.write_timeout_s`, it must have taken it at this rate on average
//!   since it first fell behind, or the connection closes — a reader that drains a few bytes
//!   now and then counts as progress for the write timeout, but not here.
//!
//! (The body-read deadline, `server.body_read_timeout_s`, is a layer of the router, so that a
//! half-sent body answers 408.) Shutdown is graceful: the listener closes, each connection
//! finishes its request in flight and closes.

use std::collections::HashMap;
use std::future::Future;
use std::io;
use std::net::IpAddr;
use std::pin::Pin;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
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
    /// Most connections of one client (0: no bound of its own).
    pub max_connections_per_client: usize,
    pub header_read_timeout: Duration,
    pub keep_alive_idle: Duration,
    pub write_timeout: Duration,
    /// The slowest a client may take an answer that waits on it (bytes/s; 0: no bound).
    pub min_send_rate_bytes_per_s: f64,
}

/// Whom a connection counts against: its IPv4 address, or its IPv6 address's /64 (an
/// IPv4-mapped IPv6 address as the IPv4 one).
pub fn client_of(ip: IpAddr) -> IpAddr {
    match ip {
        IpAddr::V4(v4) => IpAddr::V4(v4),
        IpAddr::V6(v6) => match v6.to_ipv4_mapped() {
            Some(v4) => IpAddr::V4(v4),
            None => {
                let s = v6.segments();
                IpAddr::V6(std::net::Ipv6Addr::new(s[0], s[1], s[2], s[3], 0, 0, 0, 0))
            }
        },
    }
}

/// How many connections each client holds, bounded per client; a client's entry goes when its
/// last connection does, so the map is never larger than the connections open.
#[derive(Debug)]
pub struct ClientSlots {
    per_client: usize,
    open: Mutex<HashMap<IpAddr, usize>>,
}

/// One connection's place in [`ClientSlots`], given back when dropped.
#[derive(Debug)]
pub struct ClientSlot {
    slots: Arc<ClientSlots>,
    client: IpAddr,
}

impl ClientSlots {
    /// At most `per_client` connections a client (0: no bound).
    pub fn new(per_client: usize) -> Arc<Self> {
        Arc::new(Self {
            per_client,
            open: Mutex::new(HashMap::new()),
        })
    }

    /// A place for a connection from `ip`, or `None` when its client holds its bound.
    pub fn acquire(self: &Arc<Self>, ip: IpAddr) -> Option<ClientSlot> {
        let client = client_of(ip);
        let mut open = self.open.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
        let n = open.entry(client).or_insert(0);
        if self.per_client > 0 && *n >= self.per_client {
            return None;
        }
        *n += 1;
        Some(ClientSlot {
            slots: self.clone(),
            client,
        })
    }

    /// The clients holding a connection.
    pub fn clients(&self) -> usize {
        self.open.lock().unwrap_or_else(|poisoned| poisoned.into_inner()).len()
    }
}

impl Drop for ClientSlot {
    fn drop(&mut self) {
        let mut open = self.slots.open.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
        if let Some(n) = open.get_mut(&self.client) {
            *n -= 1;
            if *n == 0 {
                open.remove(&self.client);
            }
        }
    }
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
    let clients = ClientSlots::new(limits.max_connections_per_client);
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
        let (tcp, peer) = tokio::select! {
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
        // The client's own bound first, so that a client at its bound takes no slot at all.
        let Some(client) = clients.acquire(peer.ip()) else {
            metrics.connection_refused();
            drop(tcp);
            continue;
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
        // Each request runs as its client's: the pool keeps every client to its share of a lane.
        let client_ip = client_of(peer.ip());
        let service = hyper::service::service_fn(move |request: hyper::Request<Incoming>| {
            let app = app.clone();
            let in_flight = InFlight::new(busy.clone());
            super::pool::CLIENT.scope(client_ip, async move {
                let response = app.oneshot(request.map(axum::body::Body::new)).await;
                // A live stream (Server-Sent Events) is in flight for as long as its body: it
                // sends nothing between events and heartbeats, and the idle timer must not take
                // it for a connection waiting on nothing.
                Ok::<_, std::convert::Infallible>(match response {
                    Ok(r) if is_event_stream(&r) => r.map(|inner| {
                        axum::body::Body::new(HeldBody {
                            inner,
                            _in_flight: in_flight,
                        })
                    }),
                    Ok(r) => r,
                    Err(never) => match never {},
                })
            })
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
            drop(client);
        });
    }
    drop(listener);
    graceful.shutdown().await;
    Ok(())
}

/// Whether an answer is a live stream (`text/event-stream`).
fn is_event_stream(response: &axum::http::Response<axum::body::Body>) -> bool {
    response
        .headers()
        .get(axum::http::header::CONTENT_TYPE)
        .is_some_and(|v| v.as_bytes().starts_with(b"text/event-stream"))
}

/// An answer's body that keeps its request counted in flight until it ends or is dropped.
struct HeldBody {
    inner: axum::body::Body,
    _in_flight: InFlight,
}

impl http_body::Body for HeldBody {
    type Data = axum::body::Bytes;
    type Error = axum::Error;

    fn poll_frame(
        self: Pin<&mut Self>,
        cx: &mut Context<'_>,
    ) -> Poll<Option<Result<http_body::Frame<Self::Data>, Self::Error>>> {
        Pin::new(&mut self.get_mut().inner).poll_frame(cx)
    }

    fn is_end_stream(&self) -> bool {
        self.inner.is_end_stream()
    }

    fn size_hint(&self) -> http_body::SizeHint {
        self.inner.size_hint()
    }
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
    /// Bytes handed to the kernel so far.
    sent: u64,
    /// Since the client first kept an answer waiting: when, and how much it had taken by then
    /// (bytes sent less those the kernel still held); none while it keeps up.
    behind_since: Option<(Instant, u64)>,
    min_rate: f64,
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
            sent: 0,
            behind_since: None,
            min_rate: limits.min_send_rate_bytes_per_s,
        }
    }

    /// The error that closes a connection whose client does not take its answer. The socket is
    /// reset rather than closed (`SO_LINGER` 0): a close would leave the kernel sending what it
    /// holds, megabytes at the client's pace, and the memory held with it.
    fn abort(&self, why: &'static str) -> io::Error {
        let _ = self.inner.set_zero_linger();
        io::Error::new(io::ErrorKind::TimedOut, why)
    }

    /// The bytes the client has taken: sent, less what the kernel still holds for it.
    fn taken(&self) -> Option<u64> {
        queued_bytes(&self.inner).map(|q| self.sent.saturating_sub(q as u64))
    }

    /// Whether a client that has kept an answer waiting for at least the write timeout took it
    /// slower than the minimum rate on average since it fell behind.
    fn too_slow(&mut self) -> bool {
        if self.min_rate <= 0.0 {
            return false;
        }
        let now = Instant::now();
        let Some(taken) = self.taken() else {
            return false;
        };
        let (since, taken_then) = *self.behind_since.get_or_insert((now, taken));
        let waited = now.duration_since(since);
        waited >= self.write && (taken.saturating_sub(taken_then) as f64) < self.min_rate * waited.as_secs_f64()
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
            if self.too_slow() {
                return Poll::Ready(Err(
                    self.abort("the client took the answer slower than server.min_send_rate_bytes_per_s")
                ));
            }
            match self.write_timer.as_mut().poll(cx) {
                Poll::Pending => return Poll::Pending,
                Poll::Ready(()) => {
                    let before = self.queued_at_arm;
                    self.arm_write_timer();
                    match (before, self.queued_at_arm) {
                        (Some(before), Some(now)) if now < before => continue,
                        _ => {
                            return Poll::Ready(Err(
                                self.abort("the client read nothing within server.write_timeout_s")
                            ));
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
                // A client that has taken everything sent has caught up.
                if self.behind_since.is_some() && queued_bytes(&self.inner) == Some(0) {
                    self.behind_since = None;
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
        let before = buf.filled().len();
        match Pin::new(&mut this.inner).poll_read(cx, buf) {
            Poll::Ready(r) => {
                this.idle_armed = false;
                // A new request: the answer before it is done with.
                if buf.filled().len() > before {
                    this.behind_since = None;
                }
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
        if let Poll::Ready(Ok(n)) = &r {
            this.sent += *n as u64;
        }
        this.written(cx, r, |n| *n > 0)
    }

    fn poll_write_vectored(
        self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        bufs: &[io::IoSlice<'_>],
    ) -> Poll<io::Result<usize>> {
        let this = self.get_mut();
        let r = Pin::new(&mut this.inner).poll_write_vectored(cx, bufs);
        if let Poll::Ready(Ok(n)) = &r {
            this.sent += *n as u64;
        }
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
