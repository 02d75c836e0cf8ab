//! Answers held for clients still reading them, bounded by bytes.
//!
//! A 300-byte `/simulate` request can ask for a 19 MB answer; a hundred of them read by nobody
//! pinned 1.9 GB until the clients left. Every answer of at least [`HELD_FROM_BYTES`] takes
//! permits for its size from `server.max_answer_bytes_in_flight` before it is sent, and keeps
//! them until its body is dropped: written out, or its connection closed (a client that stops
//! reading is closed by `server.write_timeout_s`, [`super::connections`]). When the budget is
//! taken, the answer is a 503 with `Retry-After` instead. The body goes out in chunks of
//! [`CHUNK_BYTES`], so hyper buffers one chunk at a time and the rest stays (counted) here.

use std::pin::Pin;
use std::sync::Arc;
use std::task::{Context, Poll};

use axum::body::{Body, Bytes};
use axum::extract::{Request, State};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};
use http_body::{Frame, SizeHint};
use tokio::sync::{OwnedSemaphorePermit, Semaphore};

use super::AppState;
use super::error::AppError;

/// Answers smaller than this go out as they are (they fit in the socket's buffers).
pub const HELD_FROM_BYTES: usize = 64 * 1024;

/// The size of the pieces a held answer is written in.
pub const CHUNK_BYTES: usize = 64 * 1024;

/// The answer-bytes budget, counted in KiB.
#[derive(Debug)]
pub struct AnswerBudget {
    permits: Arc<Semaphore>,
    capacity_kib: usize,
}

impl AnswerBudget {
    /// A budget of `max_bytes`.
    pub fn new(max_bytes: u64) -> Self {
        let capacity_kib = (max_bytes / 1024).clamp(1, Semaphore::MAX_PERMITS as u64) as usize;
        Self {
            permits: Arc::new(Semaphore::new(capacity_kib)),
            capacity_kib,
        }
    }

    /// Bytes held now.
    pub fn held_bytes(&self) -> u64 {
        (self.capacity_kib - self.permits.available_permits()) as u64 * 1024
    }

    fn try_hold(&self, bytes: usize) -> Option<OwnedSemaphorePermit> {
        let kib = bytes.div_ceil(1024).min(self.capacity_kib).min(u32::MAX as usize) as u32;
        self.permits.clone().try_acquire_many_owned(kib).ok()
    }
}

/// The middleware: holds a large answer's bytes against the budget while it is sent.
pub async fn hold(State(state): State<AppState>, request: Request, next: Next) -> Response {
    let response = next.run(request).await;
    let Some(len) = http_body::Body::size_hint(response.body()).exact() else {
        return response;
    };
    let len = len as usize;
    if len < HELD_FROM_BYTES {
        return response;
    }
    let Some(permit) = state.answers.try_hold(len) else {
        state.metrics.answer_refused();
        tracing::debug!(bytes = len, "answer budget taken: 503");
        return AppError::Overloaded { retry_after_s: 1 }.into_response();
    };
    let (parts, body) = response.into_parts();
    Response::from_parts(parts, Body::new(HeldBody::new(body, permit)))
}

/// A body that keeps its permits until dropped, and yields its data in chunks.
struct HeldBody {
    inner: Body,
    pending: Bytes,
    _permit: OwnedSemaphorePermit,
}

impl HeldBody {
    fn new(inner: Body, permit: OwnedSemaphorePermit) -> Self {
        Self {
            inner,
            pending: Bytes::new(),
            _permit: permit,
        }
    }
}

impl http_body::Body for HeldBody {
    type Data = Bytes;
    type Error = axum::Error;

    fn poll_frame(mut self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<Option<Result<Frame<Bytes>, axum::Error>>> {
        loop {
            if !self.pending.is_empty() {
                let n = self.pending.len().min(CHUNK_BYTES);
                let chunk = self.pending.split_to(n);
                return Poll::Ready(Some(Ok(Frame::data(chunk))));
            }
            match Pin::new(&mut self.inner).poll_frame(cx) {
                Poll::Ready(Some(Ok(frame))) => match frame.into_data() {
                    Ok(data) => self.pending = data,
                    Err(frame) => return Poll::Ready(Some(Ok(frame))),
                },
                other => return other,
            }
        }
    }

    fn is_end_stream(&self) -> bool {
        self.pending.is_empty() && self.inner.is_end_stream()
    }

    fn size_hint(&self) -> SizeHint {
        let mut hint = self.inner.size_hint();
        let extra = self.pending.len() as u64;
        hint.set_lower(hint.lower() + extra);
        if let Some(upper) = hint.upper() {
            hint.set_upper(upper + extra);
        }
        hint
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use http_body_util::BodyExt;

    #[tokio::test]
    async fn a_held_answer_keeps_its_bytes_until_dropped_and_arrives_whole_in_chunks() {
        let budget = AnswerBudget::new(1024 * 1024);
        let data: Vec<u8> = (0..300_000u32).map(|i| (i % 251) as u8).collect();
        let permit = budget.try_hold(data.len()).unwrap();
        assert_eq!(budget.held_bytes(), 293 * 1024, "300,000 bytes are 293 KiB rounded up");
        assert!(
            budget.try_hold(800 * 1024).is_none(),
            "the rest of the budget is too small"
        );
        let mut body = HeldBody::new(Body::from(data.clone()), permit);
        let mut out = Vec::new();
        let mut frames = 0;
        while let Some(frame) = body.frame().await {
            let chunk = frame.unwrap().into_data().unwrap();
            assert!(chunk.len() <= CHUNK_BYTES);
            out.extend_from_slice(&chunk);
            frames += 1;
        }
        assert_eq!(out, data);
        assert_eq!(frames, 300_000usize.div_ceil(CHUNK_BYTES));
        assert_eq!(budget.held_bytes(), 293 * 1024, "held while the body lives");
        drop(body);
        assert_eq!(budget.held_bytes(), 0);
    }
}
