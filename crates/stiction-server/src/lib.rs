#![doc = include_str!("../README.md")]
#![forbid(unsafe_code)]
#![deny(missing_docs)]

pub mod api;
pub mod error;
pub mod intake;
pub mod memo;
pub mod traces;
pub mod work;

use std::future::Future;
use std::net::{IpAddr, SocketAddr};
use std::time::Duration;

use axum::Router;
use axum::http::{HeaderValue, Method, StatusCode, header};
use axum::response::{IntoResponse, Response};
use axum::routing::{get, post};
use tower_http::catch_panic::CatchPanicLayer;
use tower_http::set_header::SetResponseHeaderLayer;

pub use api::AppState;
pub use error::ApiError;

/// What one request may cost, and how many may run at once.
#[derive(Clone, Debug, PartialEq)]
pub struct Limits {
    /// Largest request body, bytes (413 past it).
    pub max_body_bytes: usize,
    /// Largest body of `POST /api/replay`, which carries a lab record, bytes (413 past it).
    pub max_replay_bytes: usize,
    /// Most samples one request may simulate: `duration / sample_time + 1` summed over every
    /// structure of every scenario (422 past it).
    pub max_samples: u64,
    /// Most rows of a CSV download (422 past it; the rows are held in memory).
    pub max_csv_samples: u64,
    /// Wall-clock time a request's work may take once it runs; also the longest wait for a run
    /// slot (503 past either).
    pub time_limit: Duration,
    /// Requests whose work runs at once.
    pub max_running: usize,
    /// Requests that may wait for a run slot; past that a request is refused at once (503).
    pub max_waiting: usize,
    /// Samples per curve of a simulation's traces unless the request asks (`?points=`).
    pub default_points: usize,
    /// Most samples per curve a request may ask for.
    pub max_points: usize,
    /// Memory for remembered designs and runs, bytes.
    pub memory_bytes: usize,
}

impl Default for Limits {
    fn default() -> Self {
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
        Limits {
            max_body_bytes: 1 << 20,
            max_replay_bytes: 8 << 20,
            max_samples: 2_000_000,
            max_csv_samples: 200_000,
            time_limit: Duration::from_secs(10),
            max_running: cores,
            max_waiting: 64,
            default_points: 2500,
            max_points: 20_000,
            memory_bytes: 64 << 20,
        }
    }
}

/// Every route: method and path. The router is built from the same handlers; a test checks this
/// list against the router and against the OpenAPI document.
pub const ROUTES: [(&str, &str); 13] = [
    ("GET", "/"),
    ("GET", "/app.js"),
    ("GET", "/app.css"),
    ("GET", "/api/openapi.json"),
    ("GET", "/api/scenarios"),
    ("GET", "/api/limits"),
    ("GET", "/api/schema"),
    ("POST", "/api/scenario"),
    ("POST", "/api/design"),
    ("POST", "/api/simulate"),
    ("POST", "/api/simulate/csv"),
    ("POST", "/api/compare"),
    ("POST", "/api/replay"),
];

/// The OpenAPI 3 document of the API (written by hand; a test keeps it equal to [`ROUTES`]).
pub const OPENAPI: &str = include_str!("openapi.json");

const INDEX_HTML: &str = include_str!("page/index.html");
const APP_JS: &str = include_str!("page/app.js");
const APP_CSS: &str = include_str!("page/app.css");

fn asset(body: &'static str, content_type: &'static str) -> Response {
    let mut r = (StatusCode::OK, body).into_response();
    let h = r.headers_mut();
    h.insert(header::CONTENT_TYPE, HeaderValue::from_static(content_type));
    h.insert(header::CACHE_CONTROL, HeaderValue::from_static("no-cache"));
    r
}

/// The application: the page, its assets and the API, with `limits`.
pub fn router(limits: Limits) -> Router {
    router_with(AppState::new(limits))
}

/// The application on a given state (a test or a benchmark keeps the state to look at its
/// memory).
pub fn router_with(state: AppState) -> Router {
    let schema = stiction_workbench::schema().to_string();
    Router::new()
        .route(
            "/",
            get(|| async { asset(INDEX_HTML, "text/html; charset=utf-8") }),
        )
        .route(
            "/app.js",
            get(|| async { asset(APP_JS, "text/javascript; charset=utf-8") }),
        )
        .route(
            "/app.css",
            get(|| async { asset(APP_CSS, "text/css; charset=utf-8") }),
        )
        .route(
            "/api/openapi.json",
            get(|| async { asset(OPENAPI, "application/json") }),
        )
        .route(
            "/api/schema",
            get(move || {
                let s = schema.clone();
                async move {
                    let mut r = (StatusCode::OK, s).into_response();
                    r.headers_mut().insert(
                        header::CONTENT_TYPE,
                        HeaderValue::from_static("application/schema+json"),
                    );
                    r
                }
            }),
        )
        .route("/api/scenarios", get(api::scenarios))
        .route("/api/limits", get(api::limits))
        .route("/api/scenario", post(api::scenario))
        .route("/api/design", post(api::design))
        .route("/api/simulate", post(api::simulate))
        .route("/api/simulate/csv", post(api::simulate_csv))
        .route("/api/compare", post(api::compare))
        .route("/api/replay", post(api::replay))
        .fallback(api::not_found)
        .method_not_allowed_fallback(api::method_not_allowed)
        .with_state(state)
        .layer(CatchPanicLayer::custom(|_| {
            ApiError::Internal {
                message: "a handler panicked".into(),
            }
            .into_response()
        }))
        .layer(SetResponseHeaderLayer::if_not_present(
            header::X_CONTENT_TYPE_OPTIONS,
            HeaderValue::from_static("nosniff"),
        ))
        .layer(SetResponseHeaderLayer::if_not_present(
            header::CONTENT_SECURITY_POLICY,
            HeaderValue::from_static(
                "default-src 'self'; img-src 'self' data: blob:; style-src 'self'; \
                 script-src 'self'; connect-src 'self'; frame-ancestors 'none'",
            ),
        ))
}

/// The server could not start or stopped with an error.
#[derive(Debug, thiserror::Error)]
pub enum ServerError {
    /// The address could not be bound (in use, not local, no permission).
    #[error("cannot listen on {addr}: {source}")]
    Bind {
        /// The address asked for.
        addr: SocketAddr,
        /// Why.
        source: std::io::Error,
    },
    /// The runtime could not start, or serving failed.
    #[error("server: {0}")]
    Io(#[from] std::io::Error),
}

/// A bound server: [`Server::local_addr`] says where (the real port for port 0).
pub struct Server {
    listener: tokio::net::TcpListener,
    app: Router,
}

impl Server {
    /// Binds `ip:port` (port 0: a free port) for the application with `limits`.
    pub async fn bind(ip: IpAddr, port: u16, limits: Limits) -> Result<Server, ServerError> {
        let addr = SocketAddr::new(ip, port);
        let listener = tokio::net::TcpListener::bind(addr)
            .await
            .map_err(|source| ServerError::Bind { addr, source })?;
        Ok(Server {
            listener,
            app: router(limits),
        })
    }

    /// The address it listens on.
    pub fn local_addr(&self) -> Result<SocketAddr, ServerError> {
        Ok(self.listener.local_addr()?)
    }

    /// Serves until `shutdown` completes, then lets open requests finish.
    pub async fn run_until(
        self,
        shutdown: impl Future<Output = ()> + Send + 'static,
    ) -> Result<(), ServerError> {
        axum::serve(self.listener, self.app)
            .with_graceful_shutdown(shutdown)
            .await?;
        Ok(())
    }
}

/// `stiction serve`: binds `ip:port` on a new runtime, calls `ready` with the real address, and
/// serves until Ctrl-C.
pub fn serve_blocking(
    ip: IpAddr,
    port: u16,
    limits: Limits,
    ready: impl FnOnce(SocketAddr),
) -> Result<(), ServerError> {
    let rt = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()?;
    rt.block_on(async move {
        let server = Server::bind(ip, port, limits).await?;
        ready(server.local_addr()?);
        server
            .run_until(async {
                // Without a signal handler the server runs until the process is killed.
                if tokio::signal::ctrl_c().await.is_err() {
                    std::future::pending::<()>().await;
                }
            })
            .await
    })
}

/// The methods of [`ROUTES`] as `http` methods (for tests and tools).
pub fn route_method(m: &str) -> Method {
    Method::from_bytes(m.as_bytes()).unwrap_or(Method::GET)
}
