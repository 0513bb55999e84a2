//! The HTTP server: axum on its own tokio runtime in a background thread.
//!
//! Routes: `/` (the page), `/api/sweep`, `/api/field`, `/api/cell`,
//! `/api/simulate`, `/api/trace.csv`; everything else is a JSON 404. No route reads a file,
//! so no path can reach one. Queries longer than [`MAX_QUERY`] bytes are
//! refused; simulations run on blocking threads, at most
//! [`Options::max_simulations`] at once, each bounded by
//! [`Limits`](super::simulate::Limits).
//!
//! Connections: at most [`Options::max_connections`] at once (one more is
//! answered 503 and closed); a request's headers must arrive within
//! [`Options::header_timeout`], which is also how long a kept-alive
//! connection may sit idle; a connection is closed gracefully after
//! [`Options::connection_lifetime`]. A request whose `Host` is neither
//! `localhost` nor the address the server is bound to is refused with 403,
//! so a page of another site that a DNS-rebinding trick points at this
//! port cannot drive it.

use std::net::{IpAddr, SocketAddr};
use std::sync::Arc;
use std::time::Duration;

use axum::extract::{RawQuery, Request, State};
use axum::http::{header, HeaderValue, StatusCode, Uri};
use axum::response::{IntoResponse, Response};
use axum::routing::get;
use axum::{Json, Router};
use hyper_util::rt::{TokioIo, TokioTimer};
use hyper_util::service::TowerToHyperService;
use serde_json::Value;
use tokio::sync::{watch, Semaphore};

use super::data::Explorer;
use super::error::{one_of, ApiError, ExploreError};
use super::simulate::{parse_query, simulate_json, trace_csv, Limits};

/// Longest query string accepted (bytes).
pub const MAX_QUERY: usize = 4096;

/// How the server runs.
#[derive(Clone, Copy, Debug)]
pub struct Options {
    pub limits: Limits,
    /// Simulation requests integrating at the same time; more wait.
    pub max_simulations: usize,
    /// How long a simulation request waits for a free slot before a 503.
    pub queue_timeout: Duration,
    /// Open connections served at once; more are answered 503 and closed.
    pub max_connections: usize,
    /// Time a client has to send a request's headers, and that a kept-alive
    /// connection may wait for its next request.
    pub header_timeout: Duration,
    /// After this long a connection is closed once its request is answered.
    pub connection_lifetime: Duration,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            limits: Limits::default(),
            max_simulations: std::thread::available_parallelism().map_or(2, |n| n.get()),
            queue_timeout: Duration::from_secs(20),
            max_connections: 64,
            header_timeout: Duration::from_secs(10),
            connection_lifetime: Duration::from_secs(120),
        }
    }
}

struct App {
    explorer: Explorer,
    page: String,
    opts: Options,
    slots: Semaphore,
    /// The address the server is bound to (what `Host` may name).
    bind: IpAddr,
}

/// A server running in the background; stopped when dropped.
pub struct Running {
    addr: SocketAddr,
    stop: Option<watch::Sender<bool>>,
    thread: Option<std::thread::JoinHandle<std::io::Result<()>>>,
}

impl Running {
    /// The address it listens on (the real port when 0 was asked for).
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }

    /// `http://ADDR:PORT/`.
    pub fn url(&self) -> String {
        format!("http://{}/", self.addr)
    }

    /// Block until the server stops (it stops only on [`Running::stop`] or
    /// a fatal error).
    pub fn wait(mut self) -> Result<(), ExploreError> {
        match self.thread.take().map(|t| t.join()) {
            Some(Ok(r)) => r.map_err(ExploreError::Runtime),
            Some(Err(_)) => Err(ExploreError::Runtime(std::io::Error::other(
                "server thread panicked",
            ))),
            None => Ok(()),
        }
    }

    /// Stop accepting, finish (for up to 3 s) the requests in flight, return.
    pub fn stop(mut self) {
        self.shutdown();
    }

    fn shutdown(&mut self) {
        if let Some(tx) = self.stop.take() {
            let _ = tx.send(true);
        }
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

impl Drop for Running {
    fn drop(&mut self) {
        self.shutdown();
    }
}

/// Listen on `addr` and serve `explorer` from a background thread.
pub fn start(explorer: Explorer, addr: SocketAddr, opts: Options) -> Result<Running, ExploreError> {
    let bind_err = |source| ExploreError::Bind {
        addr: addr.to_string(),
        source,
    };
    let listener = std::net::TcpListener::bind(addr).map_err(bind_err)?;
    listener.set_nonblocking(true).map_err(bind_err)?;
    let local = listener.local_addr().map_err(bind_err)?;
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(4)
        .thread_name("flapscape-explore")
        .enable_all()
        .build()
        .map_err(ExploreError::Runtime)?;
    let app = Arc::new(App {
        page: super::page::server_page(&explorer.title),
        explorer,
        slots: Semaphore::new(opts.max_simulations.max(1)),
        opts,
        bind: local.ip(),
    });
    let router = router(app);
    let (tx, rx) = watch::channel(false);
    let thread = std::thread::Builder::new()
        .name("flapscape-explore".into())
        .spawn(move || {
            let r = runtime.block_on(async move {
                let listener = tokio::net::TcpListener::from_std(listener)?;
                let mut hard = rx.clone();
                tokio::select! {
                    r = serve(listener, router, opts, rx) => r,
                    _ = async move {
                        let _ = hard.wait_for(|s| *s).await;
                        tokio::time::sleep(Duration::from_secs(3)).await;
                    } => Ok(()),
                }
            });
            runtime.shutdown_timeout(Duration::from_secs(2));
            r
        })
        .map_err(ExploreError::Runtime)?;
    Ok(Running {
        addr: local,
        stop: Some(tx),
        thread: Some(thread),
    })
}

/// Accept connections until `stop` turns true, each served on its own task
/// under the connection bounds of `opts`.
async fn serve(
    listener: tokio::net::TcpListener,
    router: Router,
    opts: Options,
    mut stop: watch::Receiver<bool>,
) -> std::io::Result<()> {
    let max = opts.max_connections.clamp(1, Semaphore::MAX_PERMITS) as u32;
    let conns = Arc::new(Semaphore::new(max as usize));
    loop {
        let (stream, _) = tokio::select! {
            a = listener.accept() => match a {
                Ok(c) => c,
                // Out of descriptors and the like: wait, then go on.
                Err(_) => {
                    tokio::time::sleep(Duration::from_millis(50)).await;
                    continue;
                }
            },
            _ = stop.wait_for(|s| *s) => {
                // Let the connections finish what they were answering.
                let _ = conns.acquire_many(max).await;
                return Ok(());
            }
        };
        let Ok(permit) = conns.clone().try_acquire_owned() else {
            tokio::spawn(async move {
                use tokio::io::{AsyncReadExt, AsyncWriteExt};
                let mut stream = stream;
                // A few hundred bytes: one write into an empty socket buffer.
                if let Ok(Ok(())) =
                    tokio::time::timeout(Duration::from_secs(1), stream.writable()).await
                {
                    let _ = stream.try_write(busy_response().as_bytes());
                }
                // Half-close, then drain what the client still sends for a
                // moment: closing with unread input would reset the
                // connection and could discard the 503 before it is read.
                let _ = stream.shutdown().await;
                let mut sink = [0u8; 1024];
                let _ = tokio::time::timeout(Duration::from_millis(500), async {
                    while matches!(stream.read(&mut sink).await, Ok(n) if n > 0) {}
                })
                .await;
            });
            continue;
        };
        let service = TowerToHyperService::new(router.clone());
        let mut stop = stop.clone();
        tokio::spawn(async move {
            let mut builder = hyper::server::conn::http1::Builder::new();
            builder
                .timer(TokioTimer::new())
                .header_read_timeout(opts.header_timeout);
            let conn = builder.serve_connection(TokioIo::new(stream), service);
            tokio::pin!(conn);
            let lifetime = tokio::time::sleep(opts.connection_lifetime);
            tokio::pin!(lifetime);
            let mut closing = false;
            loop {
                tokio::select! {
                    _ = conn.as_mut() => break,
                    _ = &mut lifetime, if !closing => {
                        closing = true;
                        conn.as_mut().graceful_shutdown();
                    }
                    _ = stop.wait_for(|s| *s), if !closing => {
                        closing = true;
                        conn.as_mut().graceful_shutdown();
                    }
                }
            }
            drop(permit);
        });
    }
}

/// What a connection beyond [`Options::max_connections`] receives.
fn busy_response() -> String {
    let body = ApiError::busy("too many open connections to this server; try again in a moment")
        .to_json()
        .to_string();
    format!(
        "HTTP/1.1 503 Service Unavailable\r\ncontent-type: application/json\r\ncontent-length: {}\r\nconnection: close\r\n\r\n{body}",
        body.len()
    )
}

/// Whether `host` (a `Host` header: name or address, optional port) names
/// this server: `localhost`, the bound address, or, when bound to every
/// address, any address literal (never a DNS name, which a rebinding page
/// controls).
pub fn host_allowed(host: &str, bind: IpAddr) -> bool {
    let name = match host.strip_prefix('[') {
        Some(rest) => match rest.split_once(']') {
            Some((ip, tail)) if tail.is_empty() || tail.starts_with(':') => ip,
            _ => return false,
        },
        None => host.rsplit_once(':').map_or(host, |(h, _)| h),
    };
    if name.eq_ignore_ascii_case("localhost") {
        return true;
    }
    match name.parse::<IpAddr>() {
        Ok(ip) => ip == bind || bind.is_unspecified() || (ip.is_loopback() && bind.is_loopback()),
        Err(_) => false,
    }
}

/// Refuse (403) a request whose `Host` does not name this server.
async fn check_host(
    State(app): State<Arc<App>>,
    req: Request,
    next: axum::middleware::Next,
) -> Response {
    let host = req
        .headers()
        .get(header::HOST)
        .and_then(|h| h.to_str().ok())
        .unwrap_or("");
    if host_allowed(host, app.bind) {
        return next.run(req).await;
    }
    let shown: String = host.chars().take(100).collect();
    error(ApiError {
        status: 403,
        field: Some("Host".into()),
        value: Some(shown),
        allowed: Some(format!("localhost or {}", app.bind)),
        message: "this server answers requests for its own address only".into(),
    })
}

fn router(app: Arc<App>) -> Router {
    Router::new()
        .route("/", get(page))
        .route("/index.html", get(page))
        .route("/api/sweep", get(sweep))
        .route("/api/field", get(field))
        .route("/api/cell", get(cell))
        .route("/api/simulate", get(simulate))
        .route("/api/trace.csv", get(trace_download))
        .fallback(not_found)
        .layer(axum::middleware::from_fn_with_state(
            app.clone(),
            check_host,
        ))
        .with_state(app)
}

fn error(e: ApiError) -> Response {
    let code = StatusCode::from_u16(e.status).unwrap_or(StatusCode::BAD_REQUEST);
    (code, Json(e.to_json())).into_response()
}

fn answer(r: Result<Value, ApiError>) -> Response {
    match r {
        Ok(v) => {
            let mut resp = Json(v).into_response();
            resp.headers_mut()
                .insert(header::CACHE_CONTROL, HeaderValue::from_static("no-store"));
            resp
        }
        Err(e) => error(e),
    }
}

/// The query's key/value pairs, refusing oversized queries and, when
/// `known` is given, unknown or repeated keys.
fn pairs(q: &Option<String>, known: Option<&[&str]>) -> Result<Vec<(String, String)>, ApiError> {
    let q = q.as_deref().unwrap_or("");
    if q.len() > MAX_QUERY {
        return Err(ApiError::bad(
            "query",
            format!("{} bytes", q.len()),
            format!("at most {MAX_QUERY} bytes"),
        ));
    }
    let v: Vec<(String, String)> = form_urlencoded::parse(q.as_bytes())
        .map(|(k, v)| (k.into_owned(), v.into_owned()))
        .collect();
    if let Some(known) = known {
        for (k, x) in &v {
            if !known.contains(&k.as_str()) {
                let allowed = if known.is_empty() {
                    "left out (this endpoint takes no query)".to_string()
                } else {
                    format!("a known key: {}", one_of(known))
                };
                return Err(ApiError::bad(k, x, allowed));
            }
            if v.iter().filter(|(q, _)| q == k).count() > 1 {
                return Err(ApiError::bad(k, x, "given once"));
            }
        }
    }
    Ok(v)
}

fn get_key<'a>(v: &'a [(String, String)], k: &str) -> Option<&'a str> {
    v.iter().find(|(q, _)| q == k).map(|(_, x)| x.as_str())
}

async fn page(State(app): State<Arc<App>>) -> Response {
    let mut resp = axum::response::Html(app.page.clone()).into_response();
    let h = resp.headers_mut();
    // The page needs nothing but itself and this server's API.
    h.insert(
        header::CONTENT_SECURITY_POLICY,
        HeaderValue::from_static(
            "default-src 'none'; script-src 'unsafe-inline'; style-src 'unsafe-inline'; connect-src 'self'; img-src data:",
        ),
    );
    h.insert(
        header::X_CONTENT_TYPE_OPTIONS,
        HeaderValue::from_static("nosniff"),
    );
    resp
}

async fn sweep(State(app): State<Arc<App>>, RawQuery(q): RawQuery) -> Response {
    answer(pairs(&q, Some(&[])).map(|_| app.explorer.sweep_json(true)))
}

async fn field(State(app): State<Arc<App>>, RawQuery(q): RawQuery) -> Response {
    answer((|| {
        let v = pairs(&q, Some(&["name", "x", "y", "at"]))?;
        let name = get_key(&v, "name")
            .map(str::to_string)
            .unwrap_or_else(|| app.explorer.default_field());
        let at = parse_at(get_key(&v, "at").unwrap_or(""))?;
        app.explorer
            .field_json(&name, get_key(&v, "x"), get_key(&v, "y"), &at)
    })())
}

/// `axis=value,axis=value`.
fn parse_at(text: &str) -> Result<Vec<(String, String)>, ApiError> {
    text.split(',')
        .filter(|s| !s.trim().is_empty())
        .map(|s| {
            s.split_once('=')
                .map(|(a, b)| (a.trim().to_string(), b.trim().to_string()))
                .ok_or_else(|| ApiError::bad("at", s, "a comma-separated list of axis=value"))
        })
        .collect()
}

async fn cell(State(app): State<Arc<App>>, RawQuery(q): RawQuery) -> Response {
    answer((|| {
        let v = pairs(&q, Some(&["group", "index"]))?;
        let group = get_key(&v, "group").unwrap_or("");
        let text = get_key(&v, "index")
            .ok_or_else(|| ApiError::bad_msg("index", "index=i,j,… is required"))?;
        let index = text
            .split(',')
            .map(|s| s.trim().parse::<usize>())
            .collect::<Result<Vec<_>, _>>()
            .map_err(|_| ApiError::bad("index", text, "comma-separated non-negative integers"))?;
        app.explorer.cell_json(group, &index)
    })())
}

/// Parse a simulation query, wait for a free slot, run `work` on a
/// blocking thread and answer with what it returns.
async fn run_simulation<F>(app: &App, q: &Option<String>, work: F) -> Response
where
    F: FnOnce(&crate::params::Params, &crate::params::Numerics) -> Response + Send + 'static,
{
    let parsed = pairs(q, None).and_then(|v| parse_query(&v, &app.opts.limits));
    let (p, num) = match parsed {
        Ok(x) => x,
        Err(e) => return error(e),
    };
    let permit = match tokio::time::timeout(app.opts.queue_timeout, app.slots.acquire()).await {
        Ok(Ok(permit)) => permit,
        _ => {
            return error(ApiError::busy(
                "too many simulations in flight; try again in a moment",
            ))
        }
    };
    let r = tokio::task::spawn_blocking(move || work(&p, &num)).await;
    drop(permit);
    r.unwrap_or_else(|e| {
        error(ApiError {
            status: 500,
            field: None,
            value: None,
            allowed: None,
            message: format!("simulation failed: {e}"),
        })
    })
}

async fn simulate(State(app): State<Arc<App>>, RawQuery(q): RawQuery) -> Response {
    run_simulation(&app, &q, |p, num| answer(Ok(simulate_json(p, num)))).await
}

/// `GET /api/trace.csv`: the design's trace as a CSV download.
async fn trace_download(State(app): State<Arc<App>>, RawQuery(q): RawQuery) -> Response {
    run_simulation(&app, &q, |p, num| {
        let mut resp = trace_csv(p, num).into_response();
        let h = resp.headers_mut();
        h.insert(
            header::CONTENT_TYPE,
            HeaderValue::from_static("text/csv; charset=utf-8"),
        );
        h.insert(
            header::CONTENT_DISPOSITION,
            // No filename here: it would override the page's `download` name.
            HeaderValue::from_static("attachment"),
        );
        h.insert(header::CACHE_CONTROL, HeaderValue::from_static("no-store"));
        resp
    })
    .await
}

async fn not_found(uri: Uri) -> Response {
    let path: String = uri.path().chars().take(200).collect();
    error(ApiError::not_found(&path))
}
