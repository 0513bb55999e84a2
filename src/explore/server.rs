//! The HTTP server: axum on its own tokio runtime in a background thread.
//!
//! Routes: `/` (the page), `/api/sweep`, `/api/field`, `/api/cell`,
//! `/api/simulate`; everything else is a JSON 404. No route reads a file,
//! so no path can reach one. Queries longer than [`MAX_QUERY`] bytes are
//! refused; simulations run on blocking threads, at most
//! [`Options::max_simulations`] at once, each bounded by
//! [`Limits`](super::simulate::Limits).

use std::net::SocketAddr;
use std::sync::Arc;
use std::time::Duration;

use axum::extract::{RawQuery, State};
use axum::http::{header, HeaderValue, StatusCode, Uri};
use axum::response::{IntoResponse, Response};
use axum::routing::get;
use axum::{Json, Router};
use serde_json::Value;
use tokio::sync::{watch, Semaphore};

use super::data::Explorer;
use super::error::{ApiError, ExploreError};
use super::simulate::{parse_query, simulate_json, Limits};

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
}

impl Default for Options {
    fn default() -> Self {
        Options {
            limits: Limits::default(),
            max_simulations: std::thread::available_parallelism().map_or(2, |n| n.get()),
            queue_timeout: Duration::from_secs(20),
        }
    }
}

struct App {
    explorer: Explorer,
    page: String,
    opts: Options,
    slots: Semaphore,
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
    });
    let router = router(app);
    let (tx, rx) = watch::channel(false);
    let thread = std::thread::Builder::new()
        .name("flapscape-explore".into())
        .spawn(move || {
            let r = runtime.block_on(async move {
                let listener = tokio::net::TcpListener::from_std(listener)?;
                let mut graceful = rx.clone();
                let mut hard = rx;
                let server = axum::serve(listener, router).with_graceful_shutdown(async move {
                    let _ = graceful.wait_for(|s| *s).await;
                });
                tokio::select! {
                    r = server => r,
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

fn router(app: Arc<App>) -> Router {
    Router::new()
        .route("/", get(page))
        .route("/index.html", get(page))
        .route("/api/sweep", get(sweep))
        .route("/api/field", get(field))
        .route("/api/cell", get(cell))
        .route("/api/simulate", get(simulate))
        .fallback(not_found)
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
                return Err(ApiError::bad(
                    k,
                    x,
                    format!("a known key: one of {}", known.join(", ")),
                ));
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

async fn simulate(State(app): State<Arc<App>>, RawQuery(q): RawQuery) -> Response {
    let parsed = pairs(&q, None).and_then(|v| parse_query(&v, &app.opts.limits));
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
    let r = tokio::task::spawn_blocking(move || simulate_json(&p, &num)).await;
    drop(permit);
    match r {
        Ok(v) => answer(Ok(v)),
        Err(e) => error(ApiError {
            status: 500,
            field: None,
            value: None,
            allowed: None,
            message: format!("simulation failed: {e}"),
        }),
    }
}

async fn not_found(uri: Uri) -> Response {
    let path: String = uri.path().chars().take(200).collect();
    error(ApiError::not_found(&path))
}
