//! The live stream of one tab: a WebSocket on which the page sends views and the server answers
//! each with coarse-to-fine passes of smooth values and distance estimates. Only the newest view of a connection is
//! worked on: a new one raises the previous render's cancel flag, which the renderer reads at
//! every batch of rows. The frame layout is in `docs/serve.md`.

use super::{AppState, parse_request};
use crate::render_cmd::{Job, RunArgs};
use axum::extract::State;
use axum::extract::ws::{Message, WebSocket, WebSocketUpgrade};
use axum::response::Response;
use jungck_render::{Buffers, Outcome, Rect, RenderControl, RenderError};
use serde_json::json;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use tokio::sync::mpsc::UnboundedSender;

/// Magic of a binary frame.
pub const FRAME_MAGIC: &[u8; 4] = b"JGK2";
/// Bytes before a frame's values.
pub const FRAME_HEADER: usize = 20;
/// Subsampling of the passes, coarse to fine. Each pass computes its pixels anew, so the
/// coarse ones cost 1/64 + 1/16 of the full frame (a 1/2 pass would add another quarter).
const PASSES: [u32; 3] = [8, 4, 1];

pub async fn upgrade(State(state): State<Arc<AppState>>, ws: WebSocketUpgrade) -> Response {
    let limit = state.limits.body_bytes;
    ws.max_message_size(limit)
        .on_upgrade(move |socket| session(state, socket))
}

/// Reads views and writes frames until the tab goes away; then cancels what is running.
async fn session(state: Arc<AppState>, mut socket: WebSocket) {
    let (tx, mut rx) = tokio::sync::mpsc::unbounded_channel::<Message>();
    let mut current: Option<Arc<AtomicBool>> = None;
    loop {
        tokio::select! {
            incoming = socket.recv() => match incoming {
                Some(Ok(Message::Text(text))) => {
                    if let Some(c) = current.take() {
                        c.store(true, Ordering::Relaxed);
                    }
                    current = start(&state, text.as_str(), &tx);
                }
                Some(Ok(Message::Binary(_))) => {
                    let _ = tx.send(text(json!({
                        "type": "error",
                        "error": "requests are JSON text frames, not binary ones",
                    })));
                }
                Some(Ok(Message::Close(_))) | Some(Err(_)) | None => break,
                Some(Ok(_)) => {}
            },
            Some(out) = rx.recv() => {
                if socket.send(out).await.is_err() {
                    break;
                }
            }
        }
    }
    if let Some(c) = current {
        c.store(true, Ordering::Relaxed);
    }
}

fn text(v: serde_json::Value) -> Message {
    Message::Text(v.to_string().into())
}

/// Parses one request (`{"seq": n, "view": {…}}`) and starts its render; answers an error at
/// once for a request that cannot be parsed. Returns the render's cancel flag.
fn start(
    state: &Arc<AppState>,
    request: &str,
    tx: &UnboundedSender<Message>,
) -> Option<Arc<AtomicBool>> {
    let parsed: Result<serde_json::Value, _> = serde_json::from_str(request);
    let seq = parsed
        .as_ref()
        .ok()
        .and_then(|v| v.get("seq"))
        .and_then(|s| s.as_u64())
        .unwrap_or(0);
    let fail = |e: String| {
        let _ = tx.send(text(json!({"type": "error", "seq": seq, "error": e})));
        None
    };
    let v = match parsed {
        Ok(v) => v,
        Err(e) => return fail(format!("the request is not valid JSON: {e}")),
    };
    let Some(view) = v.get("view") else {
        return fail("the request lacks \"view\"".into());
    };
    let (job, run) = match parse_request(view, &state.limits) {
        Ok(r) => r,
        Err(e) => return fail(e.0),
    };
    let cancel = Arc::new(AtomicBool::new(false));
    let (flag, tx, slots, state) = (
        cancel.clone(),
        tx.clone(),
        state.renders.clone(),
        state.clone(),
    );
    tokio::spawn(async move {
        // Wait for a render slot; a view replaced meanwhile is dropped without rendering.
        let Ok(_slot) = slots.acquire_owned().await else {
            return;
        };
        if flag.load(Ordering::Relaxed) {
            return;
        }
        let _ =
            tokio::task::spawn_blocking(move || stream_job(&state, &job, &run, seq, &flag, &tx))
                .await;
    });
    Some(cancel)
}

/// Renders `job` in passes, sending each pass as a frame, until done or cancelled; on kept
/// references where they serve it.
fn stream_job(
    state: &AppState,
    job: &Job,
    run: &RunArgs,
    seq: u64,
    cancel: &AtomicBool,
    tx: &UnboundedSender<Message>,
) {
    let started = std::time::Instant::now();
    let send_error = |e: String| {
        let _ = tx.send(text(json!({"type": "error", "seq": seq, "error": e})));
    };
    // Every pass carries distance estimates, so the page switches its shading without a
    // new render.
    let asked = jungck_render::RenderOptions {
        de: true,
        ..run.render_options()
    };
    let (renderer, reused) = match state.references.renderer(&job.spec, &asked, Some(cancel)) {
        Ok(p) => (p.renderer, p.reused),
        Err(RenderError::Cancelled) => return,
        Err(e) => return send_error(e.to_string()),
    };
    let v = &job.spec.view;
    let _ = tx.send(text(json!({
        "type": "view",
        "seq": seq,
        "center": v.center.to_string(),
        "radius": v.radius.to_string(),
        "width": v.width,
        "height": v.height,
        "max_iter": job.spec.max_iter,
        "engine": renderer.engine().name(),
        "bits": renderer.bits(),
        "reused": reused,
        "caption": v.caption(),
        "prepare_ms": started.elapsed().as_secs_f64() * 1e3,
    })));
    let ctl = RenderControl {
        cancel: Some(cancel),
        ..RenderControl::default()
    };
    let largest = v.width.max(v.height);
    for step in PASSES.into_iter().filter(|&s| s == 1 || s * 4 <= largest) {
        if cancel.load(Ordering::Relaxed) {
            return;
        }
        let rect = Rect::preview(v, step);
        let (mut counts, mut smooth) = (vec![0u32; rect.len()], vec![0f32; rect.len()]);
        let mut de = vec![[0f32; 2]; rect.len()];
        match renderer.render_rect(
            &rect,
            Buffers {
                counts: &mut counts,
                smooth: &mut smooth,
                de: &mut de,
            },
            &ctl,
        ) {
            Ok(Outcome::Complete { .. }) => {}
            Ok(Outcome::Cancelled) => return,
            Err(e) => return send_error(e.to_string()),
        }
        let frame = encode_frame(seq, step, &rect, &counts, &smooth, &de, job.spec.max_iter);
        if tx.send(Message::Binary(frame.into())).is_err() {
            return;
        }
    }
    let _ = tx.send(text(json!({
        "type": "done",
        "seq": seq,
        "ms": started.elapsed().as_secs_f64() * 1e3,
        "engine": renderer.engine().name(),
    })));
}

/// One pass: `JGK2`, then little-endian u32 seq (low 32 bits), step, cols, rows, then one f32
/// per pixel, row-major: the smooth count ν of an escaped pixel (its count where ν is not
/// finite), NaN for a pixel that did not escape — what the page colours, exactly the values the
/// CLI's colouring reads; then two f32 per pixel, the distance estimate as a vector in pixels
/// of the full image, x right and y up (0, 0 inside), which its shadings read.
pub fn encode_frame(
    seq: u64,
    step: u32,
    rect: &Rect,
    counts: &[u32],
    smooth: &[f32],
    de: &[[f32; 2]],
    max_iter: u32,
) -> Vec<u8> {
    let mut b = Vec::with_capacity(FRAME_HEADER + 12 * counts.len());
    b.extend_from_slice(FRAME_MAGIC);
    for v in [seq as u32, step, rect.cols, rect.rows] {
        b.extend_from_slice(&v.to_le_bytes());
    }
    for (&k, &s) in counts.iter().zip(smooth) {
        let v = if k >= max_iter {
            f32::NAN
        } else if s.is_finite() {
            s
        } else {
            k as f32
        };
        b.extend_from_slice(&v.to_le_bytes());
    }
    for v in de.iter().flatten() {
        b.extend_from_slice(&v.to_le_bytes());
    }
    b
}
