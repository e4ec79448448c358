//! `jungck serve`: the explorer page, its live stream (`stream.rs`) and an HTTP API that renders
//! exactly what the command line renders, because every request is parsed as the command line
//! parses its options ([`crate::render_cmd::job_from_options`]). The protocol is documented in
//! `docs/serve.md`.
//!
//! A local server is still a server: it listens on loopback unless told otherwise, refuses
//! `Host` headers that are not its own (DNS rebinding) and `Origin`s that are not its page's,
//! checks every limit before work starts, and answers bad requests with a 4xx and the CLI's
//! words. Renders run on blocking threads (and rayon inside the renderer), never on the async
//! workers, and stop when their client goes away.

mod cache;
mod stream;

use crate::args::UsageError;
use crate::render_cmd::{Job, RunArgs, encode_job, job_from_options};
use anyhow::{Context, Result};
use axum::Router;
use axum::body::Bytes;
use axum::extract::{DefaultBodyLimit, Request, State};
use axum::http::Uri;
use axum::http::{HeaderValue, StatusCode, header};
use axum::middleware::{self, Next};
use axum::response::{IntoResponse, Response};
use axum::routing::{get, post};
use clap::Args;
use jungck_render::npy::npy_u32;
use jungck_render::view::default_memory_limit;
use jungck_render::{Counts, Partial, RenderControl, Renderer};
use std::collections::HashMap;
use std::net::{IpAddr, Ipv4Addr, SocketAddr};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use tokio::sync::Semaphore;

/// `jungck serve`.
#[derive(Args, Debug, Clone)]
pub struct ServeArgs {
    /// Address to listen on. Anything but loopback exposes the renderer to the network.
    #[arg(long, default_value_t = IpAddr::V4(Ipv4Addr::LOCALHOST))]
    pub listen: IpAddr,
    /// Port (0 takes any free port; the URL printed says which).
    #[arg(long, default_value_t = 8421)]
    pub port: u16,
    /// Start the system's browser on the page, when there is one.
    #[arg(long)]
    pub open: bool,
    /// Memory one render may use, e.g. 8G, 512M (default: half the machine's RAM).
    #[arg(long, value_parser = crate::render_cmd::parse_bytes)]
    pub max_memory: Option<u64>,
    /// Renders that may run at once; an API request beyond them is refused with 429 (a view of
    /// the live stream waits for a slot instead).
    #[arg(long, default_value_t = 2, value_parser = clap::value_parser!(u32).range(1..=64))]
    pub max_renders: u32,
}

/// What the server refuses before any work, and why.
#[derive(Clone, Debug)]
pub struct Limits {
    /// Largest request body, in bytes.
    pub body_bytes: usize,
    /// Largest `width × height`.
    pub pixels: u64,
    /// Largest `max_iter`.
    pub max_iter: u32,
    /// Largest MPFR precision, given or needed by the radius, in bits.
    pub precision: u32,
    /// Memory one render may use.
    pub memory: u64,
}

impl Limits {
    fn new(a: &ServeArgs) -> Limits {
        Limits {
            body_bytes: 64 << 10,
            pixels: 4096 * 4096,
            max_iter: 10_000_000,
            precision: 65_536,
            memory: a.max_memory.unwrap_or_else(default_memory_limit),
        }
    }

    /// Refuses a parsed request that is over a limit, naming the limit.
    fn check(&self, job: &Job, run: &RunArgs) -> Result<(), UsageError> {
        let v = &job.spec.view;
        let pixels = u64::from(v.width) * u64::from(v.height);
        if pixels > self.pixels {
            return Err(UsageError(format!(
                "width x height = {pixels} pixels is above this server's limit of {} pixels",
                self.pixels
            )));
        }
        if job.spec.max_iter > self.max_iter {
            return Err(UsageError(format!(
                "max_iter = {} is above this server's limit of {}",
                job.spec.max_iter, self.max_iter
            )));
        }
        if let Some(p) = run.precision.filter(|&p| p > self.precision) {
            return Err(UsageError(format!(
                "precision = {p} bits is above this server's limit of {} bits",
                self.precision
            )));
        }
        let need = jungck_render::deep::bits_needed(&job.spec);
        if need > u64::from(self.precision) {
            return Err(UsageError(format!(
                "radius = {} needs {need} bits of precision, more than this server's limit of {} \
                 bits",
                v.radius, self.precision
            )));
        }
        Ok(())
    }
}

/// Shared by every connection.
pub struct AppState {
    limits: Limits,
    /// Renders at once.
    renders: Arc<Semaphore>,
    max_renders: u32,
    /// `Host` headers that name this server; empty when listening on every address.
    hosts: Vec<String>,
    /// The live views' references, for the next views to reuse.
    references: cache::References,
    /// Rows done and rows in all of the API renders that asked for progress, by token.
    progress: std::sync::Mutex<HashMap<String, Arc<Progress>>>,
}

/// How far an API render is: rows done of rows (0 of 0 while it is prepared).
#[derive(Default)]
struct Progress {
    done: AtomicU64,
    total: AtomicU64,
}

/// Removes a render's progress entry when it ends, however it ends.
struct Unlisted<'a>(&'a AppState, String);

impl Drop for Unlisted<'_> {
    fn drop(&mut self) {
        let mut map = self.0.progress.lock().unwrap_or_else(|e| e.into_inner());
        map.remove(&self.1);
    }
}

/// The progress token of a request's query (`?KEY=TOKEN`), checked: the only query key the
/// renders (`progress`) and the progress report (`token`) take.
fn progress_token(uri: &Uri, key: &str) -> Result<Option<String>, UsageError> {
    let mut token = None;
    for pair in uri
        .query()
        .unwrap_or("")
        .split('&')
        .filter(|p| !p.is_empty())
    {
        let (k, v) = pair.split_once('=').unwrap_or((pair, ""));
        match k {
            k if k == key && valid_token(v) => token = Some(v.to_string()),
            k if k == key => {
                return Err(UsageError(format!(
                    "{k} = {v:?}: a progress token is 1 to 64 letters, digits, '-' or '_'"
                )));
            }
            _ => return Err(UsageError(format!("unknown query parameter {k:?}"))),
        }
    }
    Ok(token)
}

fn valid_token(t: &str) -> bool {
    (1..=64).contains(&t.len())
        && t.bytes()
            .all(|b| b.is_ascii_alphanumeric() || b == b'-' || b == b'_')
}

pub fn run(a: &ServeArgs) -> Result<()> {
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .context("starting the server's runtime")?;
    rt.block_on(serve(a))
}

async fn serve(a: &ServeArgs) -> Result<()> {
    let listener = tokio::net::TcpListener::bind(SocketAddr::new(a.listen, a.port))
        .await
        .map_err(|e| UsageError(format!("cannot listen on {}:{}: {e}", a.listen, a.port)))?;
    let addr = listener.local_addr()?;
    if !a.listen.is_loopback() {
        eprintln!(
            "warning: listening on {}: anyone who can reach this address can use the renderer",
            a.listen
        );
    }
    let limits = Limits::new(a);
    let state = Arc::new(AppState {
        references: cache::References::new(limits.memory),
        progress: Default::default(),
        limits,
        renders: Arc::new(Semaphore::new(a.max_renders as usize)),
        max_renders: a.max_renders,
        hosts: allowed_hosts(addr),
    });
    let url = match addr.ip() {
        ip if ip.is_unspecified() => format!("http://127.0.0.1:{}/", addr.port()),
        IpAddr::V6(ip) => format!("http://[{ip}]:{}/", addr.port()),
        ip => format!("http://{ip}:{}/", addr.port()),
    };
    crate::out::outln!("jungck serve: {url}")?;
    if a.open {
        open_browser(&url);
    }
    axum::serve(listener, router(state))
        .with_graceful_shutdown(async {
            let _ = tokio::signal::ctrl_c().await;
        })
        .await
        .context("serving")?;
    Ok(())
}

/// The routes, behind the `Host` and `Origin` checks.
pub fn router(state: Arc<AppState>) -> Router {
    let body_limit = state.limits.body_bytes;
    Router::new()
        .route("/", get(page))
        .route("/api/palettes", get(palettes))
        .route("/favicon.ico", get(|| async { StatusCode::NO_CONTENT }))
        .route("/api/render", post(render_npy))
        .route("/api/render.png", post(render_png))
        .route("/api/progress", get(progress))
        .route("/api/nucleus", post(nucleus))
        .route("/ws", get(stream::upgrade))
        .layer(DefaultBodyLimit::max(body_limit))
        .layer(middleware::from_fn_with_state(state.clone(), guard))
        .with_state(state)
}

/// The `Host` values that name a server bound to `addr`: its address and, on loopback, the
/// names of loopback, each with the port.
fn allowed_hosts(addr: SocketAddr) -> Vec<String> {
    let port = addr.port();
    if addr.ip().is_unspecified() {
        return Vec::new();
    }
    let mut hosts = vec![match addr.ip() {
        IpAddr::V6(ip) => format!("[{ip}]:{port}"),
        ip => format!("{ip}:{port}"),
    }];
    if addr.ip().is_loopback() {
        for h in ["127.0.0.1", "localhost", "[::1]"] {
            let h = format!("{h}:{port}");
            if !hosts.contains(&h) {
                hosts.push(h);
            }
        }
    }
    hosts
}

/// Refuses requests for other hosts (421) and from other origins (403).
async fn guard(State(state): State<Arc<AppState>>, req: Request, next: Next) -> Response {
    let headers = req.headers();
    let host = headers
        .get(header::HOST)
        .and_then(|h| h.to_str().ok())
        .unwrap_or("");
    if !state.hosts.is_empty() && !state.hosts.iter().any(|h| h.eq_ignore_ascii_case(host)) {
        return error(
            StatusCode::MISDIRECTED_REQUEST,
            &format!(
                "this server answers for {}, not for Host {host:?}",
                state.hosts.join(", ")
            ),
        );
    }
    if let Some(origin) = headers.get(header::ORIGIN) {
        let origin = origin.to_str().unwrap_or("");
        let own = format!("http://{host}");
        if !origin.eq_ignore_ascii_case(&own) {
            return error(
                StatusCode::FORBIDDEN,
                &format!(
                    "requests from the origin {origin:?} are refused; only {own} may use this server"
                ),
            );
        }
    }
    next.run(req).await
}

/// `{"error": message}` with `status`.
fn error(status: StatusCode, message: &str) -> Response {
    (status, axum::Json(serde_json::json!({ "error": message }))).into_response()
}

async fn page() -> Response {
    (
        [
            (
                header::CONTENT_TYPE,
                HeaderValue::from_static("text/html; charset=utf-8"),
            ),
            (header::CACHE_CONTROL, HeaderValue::from_static("no-store")),
        ],
        include_str!("page.html"),
    )
        .into_response()
}

/// `GET /api/palettes`: every built-in palette as 256 colours evenly spaced over its cycle
/// (the first repeated at the end), between which the page interpolates, so that it colours
/// as the CLI does.
async fn palettes() -> Response {
    use jungck_render::colour::Palette;
    let map: serde_json::Map<String, serde_json::Value> = Palette::NAMES
        .iter()
        .filter_map(|n| Palette::built_in(n))
        .map(|p| (p.name().to_string(), serde_json::json!(p.samples(256))))
        .collect();
    axum::Json(serde_json::Value::Object(map)).into_response()
}

/// Keys a request may carry, each the CLI option of the same name (`_` for `-`).
const KEYS: [&str; 24] = [
    "plane",
    "scheme",
    "n",
    "alpha",
    "beta",
    "gamma",
    "jungck_s",
    "jungck_t",
    "c",
    "z0",
    "center",
    "radius",
    "width",
    "height",
    "max_iter",
    "bailout",
    "palette",
    "scale",
    "period",
    "colour",
    "light_angle",
    "light_strength",
    "engine",
    "precision",
];

/// A request body (a JSON object of the CLI's options, numbers as strings or JSON numbers)
/// parsed and framed as the CLI would, then checked against the limits.
pub fn parse_request(v: &serde_json::Value, limits: &Limits) -> Result<(Job, RunArgs), UsageError> {
    let mut options = options_of(v, &KEYS)?;
    let at = options
        .iter()
        .position(|(k, _)| k == "plane")
        .ok_or_else(|| {
            UsageError("the request lacks \"plane\" (\"mandelbrot\" or \"julia\")".into())
        })?;
    let plane = options.remove(at).1;
    // A palette file would be read from the server's disk: a request names a built-in one.
    let names = jungck_render::colour::Palette::NAMES;
    if let Some((_, p)) = options
        .iter()
        .find(|(k, v)| k == "palette" && !names.contains(&v.as_str()))
    {
        return Err(UsageError(format!(
            "invalid palette {p:?}: must be one of {} (palette files are the command line's)",
            names.join(", ")
        )));
    }
    // The server's memory limit applies to every render.
    options.push(("max-memory".into(), limits.memory.to_string()));
    let (job, run) = job_from_options(&plane, &options)?;
    limits.check(&job, &run)?;
    Ok((job, run))
}

/// Sets its flag when dropped: a render whose request goes away stops at the next batch.
struct CancelOnDrop(Arc<AtomicBool>);

impl Drop for CancelOnDrop {
    fn drop(&mut self) {
        self.0.store(true, Ordering::Relaxed);
    }
}

/// Why a request produced no result.
enum Refusal {
    Usage(UsageError),
    Busy(u32),
    Failed(String),
}

impl IntoResponse for Refusal {
    fn into_response(self) -> Response {
        match self {
            Refusal::Usage(e) => error(StatusCode::BAD_REQUEST, &e.0),
            Refusal::Busy(n) => {
                let mut r = error(
                    StatusCode::TOO_MANY_REQUESTS,
                    &format!("the server is busy: it runs {n} renders at once (--max-renders)"),
                );
                r.headers_mut()
                    .insert(header::RETRY_AFTER, HeaderValue::from_static("1"));
                r
            }
            Refusal::Failed(e) => error(StatusCode::INTERNAL_SERVER_ERROR, &e),
        }
    }
}

/// Parses `body`, takes a render slot and renders the whole image on a blocking thread; with
/// `?progress=TOKEN`, `GET /api/progress?token=TOKEN` says how far it is meanwhile.
async fn render_request(
    state: &Arc<AppState>,
    uri: &Uri,
    body: &Bytes,
) -> Result<(Job, Counts), Refusal> {
    let token = progress_token(uri, "progress").map_err(Refusal::Usage)?;
    let v: serde_json::Value = serde_json::from_slice(body)
        .map_err(|e| Refusal::Usage(UsageError(format!("the request is not valid JSON: {e}"))))?;
    let (job, run) = parse_request(&v, &state.limits).map_err(Refusal::Usage)?;
    let _slot = state
        .renders
        .try_acquire()
        .map_err(|_| Refusal::Busy(state.max_renders))?;
    // (Listed only while a slot is held: at most --max-renders entries.)
    let progress = Arc::new(Progress::default());
    let _listed = match token {
        Some(t) => {
            let mut map = state.progress.lock().unwrap_or_else(|e| e.into_inner());
            if map.contains_key(&t) {
                return Err(Refusal::Usage(UsageError(format!(
                    "progress = {t:?} is the token of a render still running; take another"
                ))));
            }
            map.insert(t.clone(), progress.clone());
            Some(Unlisted(state, t))
        }
        None => None,
    };
    let cancel = Arc::new(AtomicBool::new(false));
    let _guard = CancelOnDrop(cancel.clone());
    let task = tokio::task::spawn_blocking(move || -> Result<(Job, Counts), Refusal> {
        let counts = render_whole(&job, &run, &cancel, &progress)?;
        Ok((job, counts))
    });
    task.await
        .map_err(|e| Refusal::Failed(format!("the render stopped: {e}")))?
}

/// `GET /api/progress?token=TOKEN`: `{"done", "total"}` rows of the API render with that
/// progress token (`total` 0 while it is prepared); 404 when none runs.
async fn progress(State(state): State<Arc<AppState>>, uri: Uri) -> Response {
    let token = match progress_token(&uri, "token") {
        Ok(Some(t)) => t,
        Ok(None) => return error(StatusCode::BAD_REQUEST, "the request lacks ?token="),
        Err(e) => return error(StatusCode::BAD_REQUEST, &e.0),
    };
    let map = state.progress.lock().unwrap_or_else(|e| e.into_inner());
    match map.get(&token) {
        Some(p) => axum::Json(serde_json::json!({
            "done": p.done.load(Ordering::Relaxed),
            "total": p.total.load(Ordering::Relaxed),
        }))
        .into_response(),
        None => error(
            StatusCode::NOT_FOUND,
            &format!("no render with progress token {token:?} is running"),
        ),
    }
}

/// The counts of `job` as the CLI renders them (the same renderer, options and batches).
fn render_whole(
    job: &Job,
    run: &RunArgs,
    cancel: &AtomicBool,
    progress: &Progress,
) -> Result<Counts, Refusal> {
    let usage = |e: jungck_render::RenderError| Refusal::Usage(UsageError(e.to_string()));
    // Distance estimates only where the colouring shades by them.
    let opts = jungck_render::RenderOptions {
        de: job.colouring.shading.needs_de(),
        ..run.render_options()
    };
    let renderer = Renderer::new(&job.spec, &opts, Some(cancel)).map_err(usage)?;
    let mut partial = Partial::new_unchecked(&job.spec, opts.de);
    // (A fresh render's rows to do are all of them.)
    progress
        .total
        .store(u64::from(job.spec.view.height), Ordering::Relaxed);
    let rows = |done: usize, _total: usize| progress.done.store(done as u64, Ordering::Relaxed);
    let ctl = RenderControl {
        cancel: Some(cancel),
        progress: Some(&rows),
        ..RenderControl::default()
    };
    if !renderer.render_into(&mut partial, &ctl).map_err(usage)? {
        return Err(Refusal::Failed("the render was cancelled".into()));
    }
    Ok(partial.into_counts())
}

fn octets(content_type: &'static str, bytes: Vec<u8>) -> Response {
    (
        [(header::CONTENT_TYPE, HeaderValue::from_static(content_type))],
        bytes,
    )
        .into_response()
}

/// `POST /api/render`: the NPY `<u4` counts, byte for byte those of `--counts`.
async fn render_npy(State(state): State<Arc<AppState>>, uri: Uri, body: Bytes) -> Response {
    match render_request(&state, &uri, &body).await {
        Ok((_, c)) => octets(
            "application/octet-stream",
            npy_u32(&c.counts, c.height, c.width),
        ),
        Err(r) => r.into_response(),
    }
}

/// `POST /api/render.png`: the PNG `--out` writes, parameters included.
async fn render_png(State(state): State<Arc<AppState>>, uri: Uri, body: Bytes) -> Response {
    match render_request(&state, &uri, &body).await {
        Ok((job, c)) => match encode_job(&job, &c) {
            Ok(png) => {
                let mut r = octets("image/png", png);
                r.headers_mut().insert(
                    header::CONTENT_DISPOSITION,
                    HeaderValue::from_static("attachment; filename=\"jungck.png\""),
                );
                r
            }
            Err(e) => error(StatusCode::INTERNAL_SERVER_ERROR, &e.to_string()),
        },
        Err(r) => r.into_response(),
    }
}

/// Keys of a nucleus request, each the `jungck nucleus` option of the same name.
const NUCLEUS_KEYS: [&str; 11] = [
    "scheme", "n", "alpha", "beta", "gamma", "jungck_s", "jungck_t", "z0", "period", "near",
    "digits",
];

/// Most digits a nucleus request may ask for.
const NUCLEUS_DIGITS: u64 = 2000;

/// `POST /api/nucleus`: the `c` of period `period` that Newton reaches from `near`, as
/// `jungck nucleus` finds it: `{"c", "multiplier_abs", "class"}`.
async fn nucleus(State(state): State<Arc<AppState>>, body: Bytes) -> Response {
    let parsed = (|| -> Result<Vec<(String, String)>, UsageError> {
        let v: serde_json::Value = serde_json::from_slice(&body)
            .map_err(|e| UsageError(format!("the request is not valid JSON: {e}")))?;
        let options = options_of(&v, &NUCLEUS_KEYS)?;
        if let Some((_, d)) = options.iter().find(|(k, _)| k == "digits")
            && d.parse::<u64>().is_ok_and(|d| d > NUCLEUS_DIGITS)
        {
            return Err(UsageError(format!(
                "digits = {d} is above this server's limit of {NUCLEUS_DIGITS}"
            )));
        }
        Ok(options)
    })();
    let options = match parsed {
        Ok(o) => o,
        Err(e) => return Refusal::Usage(e).into_response(),
    };
    let Ok(_slot) = state.renders.try_acquire() else {
        return Refusal::Busy(state.max_renders).into_response();
    };
    let found =
        tokio::task::spawn_blocking(move || crate::points_cmd::nucleus_from_options(&options))
            .await;
    match found {
        Ok(Ok((c, abs, class))) => axum::Json(serde_json::json!({
            "c": c.to_string(),
            "multiplier_abs": abs,
            "class": class,
        }))
        .into_response(),
        Ok(Err(e)) => Refusal::Usage(e).into_response(),
        Err(e) => Refusal::Failed(format!("the search stopped: {e}")).into_response(),
    }
}

/// The options of a JSON object whose keys are among `keys` (`_` becomes `-`), values as text.
fn options_of(v: &serde_json::Value, keys: &[&str]) -> Result<Vec<(String, String)>, UsageError> {
    let obj = v
        .as_object()
        .ok_or_else(|| UsageError("the request must be a JSON object of options".into()))?;
    obj.iter()
        .map(|(k, v)| {
            if !keys.contains(&k.as_str()) {
                return Err(UsageError(format!(
                    "unknown option {k:?}; the options are {}",
                    keys.join(", ")
                )));
            }
            let text = match v {
                serde_json::Value::String(s) => s.clone(),
                serde_json::Value::Number(n) => n.to_string(),
                _ => {
                    return Err(UsageError(format!(
                        "option {k:?}: expected a string or a number"
                    )));
                }
            };
            Ok((k.replace('_', "-"), text))
        })
        .collect()
}

/// Starts the desktop's browser on `url`, if the machine has one.
fn open_browser(url: &str) {
    let opened = std::process::Command::new("xdg-open")
        .arg(url)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .is_ok();
    if !opened {
        eprintln!("no browser could be started (xdg-open is missing): open {url} yourself");
    }
}
