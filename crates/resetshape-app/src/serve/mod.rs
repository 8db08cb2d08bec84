//! `resetshape serve`: the interactive loop-shaping designer in the browser (issue 31).
//!
//! A local web server, one more client of the command line's jobs ([`designer`]): the page
//! edits the configuration, and on every change the server runs the design job and
//! returns the key numbers and the report's figures as SVG: the page stage (the loops,
//! their stability verdicts, the exact step and sine responses of the reset loop at κ = 1
//! and κ̄, the frequency-domain figures) after every change, and the full one (the DF
//! prediction — the exact steady state's peak error —, the whole report, what `design`
//! prints) when the user asks for it. A newer change abandons either.
//!
//! Security (the rules of the issue): the server binds 127.0.0.1 only; every request must
//! carry the random 128-bit token printed in the URL (query `token=` or the header
//! `X-Resetshape-Token`; missing 401, wrong 403) and a `Host` header naming the loopback
//! address and the port (DNS rebinding; else 421); requests are bounded in size
//! ([`http::MAX_HEAD_BYTES`], [`http::MAX_BODY_BYTES`]: 413), open connections
//! ([`MAX_CONNECTIONS`]) and concurrent jobs ([`MAX_JOBS`]) are bounded (503 beyond); the
//! only files read are the CONFIG, the files it names and the uploads.

pub mod designer;
pub mod http;
pub mod text;

use std::net::{SocketAddr, TcpListener, TcpStream};
use std::path::Path;
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Condvar, Mutex};
use std::time::Duration;

use serde_json::{json, Value as Json};

use crate::choice::Choice;
use crate::commands::ExportedLoop;
use designer::{apply_edits, JobError, Session, Stage};
use http::{read_request, write_response, HttpError, Request, Response};
use resetshape::error::{Error, Result};
use resetshape::progress::Progress;

/// Connections served at once; more are answered 503 at once.
pub const MAX_CONNECTIONS: usize = 16;
/// Jobs (update, tune, save, export, load) run at once; a request waits for a free one up
/// to [`JOB_WAIT`], then gets 503.
pub const MAX_JOBS: usize = 2;
/// How long a request waits for a free job.
pub const JOB_WAIT: Duration = Duration::from_secs(20);
/// How long a client may take to send its request.
pub const READ_TIMEOUT: Duration = Duration::from_secs(5);
/// The header that may carry the token instead of the query.
pub const TOKEN_HEADER: &str = "x-resetshape-token";

const PAGE_HTML: &str = include_str!("page.html");
const PAGE_JS: &str = include_str!("page.js");
const PAGE_CSS: &str = include_str!("page.css");

/// What `resetshape serve` asks for.
#[derive(Debug, Clone, Default)]
pub struct ServeRequest<'a> {
    /// The configuration the designer starts from (the built-in P-621 one when `None`).
    pub config: Option<&'a Path>,
    /// The port on 127.0.0.1; 0 picks a free one.
    pub port: u16,
}

/// A counting semaphore: the bound on concurrent jobs.
struct Slots {
    busy: Mutex<usize>,
    freed: Condvar,
    max: usize,
}

/// A job's slot, given back on drop.
struct Slot<'a>(&'a Slots);

impl Slots {
    fn acquire(&self, wait: Duration) -> Option<Slot<'_>> {
        let guard = self.busy.lock().ok()?;
        let (mut busy, _) = self
            .freed
            .wait_timeout_while(guard, wait, |b| *b >= self.max)
            .ok()?;
        if *busy >= self.max {
            return None;
        }
        *busy += 1;
        Some(Slot(self))
    }
}

impl Drop for Slot<'_> {
    fn drop(&mut self) {
        if let Ok(mut b) = self.0.busy.lock() {
            *b -= 1;
        }
        self.0.freed.notify_one();
    }
}

/// Counts the evaluations of a tuning (the page shows them).
#[derive(Default)]
struct Count(AtomicU64);

impl Progress for Count {
    fn advance(&self, n: u64) {
        self.0.fetch_add(n, Ordering::Relaxed);
    }
}

struct State {
    token: String,
    port: u16,
    session: Session,
    jobs: Slots,
    /// The newest generation of the update job a page asked for: an older job stops
    /// between its stages.
    latest: AtomicU64,
    connections: AtomicUsize,
    /// Evaluations of the tuning running now (for `/api/progress`).
    tuning: Count,
    /// Set by [`Stop::stop`]: [`Server::run`] returns at the next connection.
    stopped: AtomicBool,
}

/// Ends a running [`Server`] from another thread (Python's `shutdown()`).
#[derive(Clone)]
pub struct Stop(Arc<State>);

impl Stop {
    /// Makes [`Server::run`] return: it sets the flag, then connects once to wake the
    /// accept loop. Jobs running finish on their own threads.
    pub fn stop(&self) {
        self.0.stopped.store(true, Ordering::SeqCst);
        let _ = TcpStream::connect((std::net::Ipv4Addr::LOCALHOST, self.0.port));
    }
}

/// A bound designer server: [`Server::url`] is what `resetshape serve` prints,
/// [`Server::run`] serves until the process ends.
pub struct Server {
    listener: TcpListener,
    state: Arc<State>,
}

impl Server {
    /// Loads the configuration (every command's checks), binds 127.0.0.1:`port` and draws
    /// the token from the operating system's random source.
    ///
    /// # Errors
    /// The configuration's errors; the port cannot be bound; no randomness.
    pub fn bind(request: &ServeRequest<'_>) -> Result<Self> {
        Self::bind_session(Session::new(request.config)?, request.port)
    }

    /// [`Server::bind`] for a session already made ([`Session::from_text`]: a
    /// configuration given as text, as Python's `resetshape.serve` gives it).
    ///
    /// # Errors
    /// The port cannot be bound; no randomness.
    pub fn bind_session(session: Session, port: u16) -> Result<Self> {
        let listener =
            TcpListener::bind(SocketAddr::from(([127, 0, 0, 1], port))).map_err(|source| {
                Error::Io {
                    path: format!("127.0.0.1:{port}"),
                    source,
                }
            })?;
        let port = listener
            .local_addr()
            .map_err(|source| Error::Io {
                path: "127.0.0.1".into(),
                source,
            })?
            .port();
        let mut bytes = [0u8; 16];
        getrandom::fill(&mut bytes)
            .map_err(|e| Error::Numerics(format!("no random token from the OS: {e}")))?;
        Ok(Self {
            listener,
            state: Arc::new(State {
                token: designer::hex(&bytes),
                port,
                session,
                jobs: Slots {
                    busy: Mutex::new(0),
                    freed: Condvar::new(),
                    max: MAX_JOBS,
                },
                latest: AtomicU64::new(0),
                connections: AtomicUsize::new(0),
                tuning: Count::default(),
                stopped: AtomicBool::new(false),
            }),
        })
    }

    /// `http://127.0.0.1:PORT/?token=TOKEN`.
    pub fn url(&self) -> String {
        format!(
            "http://127.0.0.1:{}/?token={}",
            self.state.port, self.state.token
        )
    }

    pub fn port(&self) -> u16 {
        self.state.port
    }

    /// A handle that ends [`Server::run`].
    pub fn stop_handle(&self) -> Stop {
        Stop(Arc::clone(&self.state))
    }

    /// Serves requests, each connection on its own thread, until the process ends or
    /// [`Stop::stop`] is called.
    ///
    /// # Errors
    /// Only when the listener itself fails.
    pub fn run(self) -> Result<()> {
        for stream in self.listener.incoming() {
            if self.state.stopped.load(Ordering::SeqCst) {
                break;
            }
            let Ok(stream) = stream else { continue };
            let state = Arc::clone(&self.state);
            if state.connections.fetch_add(1, Ordering::SeqCst) >= MAX_CONNECTIONS {
                state.connections.fetch_sub(1, Ordering::SeqCst);
                let _ = stream.set_write_timeout(Some(Duration::from_secs(1)));
                let _ = write_response(&stream, &Response::text(503, "too many connections"));
                continue;
            }
            let spawned = std::thread::Builder::new()
                .name("resetshape-serve".into())
                .spawn(move || {
                    let _open = Open(&state.connections);
                    serve_connection(&state, &stream);
                });
            if spawned.is_err() {
                self.state.connections.fetch_sub(1, Ordering::SeqCst);
            }
        }
        Ok(())
    }
}

/// An open connection, counted until dropped.
struct Open<'a>(&'a AtomicUsize);

impl Drop for Open<'_> {
    fn drop(&mut self) {
        self.0.fetch_sub(1, Ordering::SeqCst);
    }
}

/// `resetshape serve`: binds, tells `on_url` the URL, serves.
///
/// # Errors
/// As [`Server::bind`] and [`Server::run`].
pub fn run_serve(
    request: &ServeRequest<'_>,
    on_url: &mut dyn FnMut(&str) -> Result<()>,
) -> Result<()> {
    let server = Server::bind(request)?;
    on_url(&server.url())?;
    server.run()
}

fn serve_connection(state: &State, stream: &TcpStream) {
    let _ = stream.set_read_timeout(Some(READ_TIMEOUT));
    let _ = stream.set_write_timeout(Some(Duration::from_secs(30)));
    let response = match read_request(stream) {
        Err(e) => Response::text(e.status, &e.reason),
        Ok(request) => match admit(state, &request) {
            Err(e) => Response::text(e.status, &e.reason),
            // A bug in a job must not end the server: its request gets 500.
            Ok(()) => {
                std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| route(state, &request)))
                    .unwrap_or_else(|_| Response::text(500, "the job failed unexpectedly"))
            }
        },
    };
    let _ = write_response(stream, &response);
    let _ = stream.shutdown(std::net::Shutdown::Both);
}

/// Equal in time independent of where `a` and `b` differ.
fn same_token(a: &str, b: &str) -> bool {
    a.len() == b.len() && a.bytes().zip(b.bytes()).fold(0u8, |d, (x, y)| d | (x ^ y)) == 0
}

/// The Host and token rules.
fn admit(state: &State, request: &Request) -> std::result::Result<(), HttpError> {
    let Some(host) = request.header("host") else {
        return Err(HttpError::new(400, "a Host header is required"));
    };
    let port = state.port;
    if host != format!("127.0.0.1:{port}") && host != format!("localhost:{port}") {
        return Err(HttpError::new(
            421,
            "this server answers only for 127.0.0.1 and localhost on its port",
        ));
    }
    let token = request
        .query("token")
        .or_else(|| request.header(TOKEN_HEADER));
    match token {
        None => Err(HttpError::new(
            401,
            "a token is required: open the URL `resetshape serve` printed",
        )),
        Some(t) if same_token(t, &state.token) => Ok(()),
        Some(_) => Err(HttpError::new(403, "wrong token")),
    }
}

fn route(state: &State, request: &Request) -> Response {
    let get = request.method == "GET";
    let post = request.method == "POST";
    match (request.path.as_str(), get, post) {
        ("/", true, _) => {
            let mut r = Response::new(
                200,
                "text/html; charset=utf-8",
                PAGE_HTML.replace("{{TOKEN}}", &state.token),
            );
            r.headers.push((
                "Content-Security-Policy",
                "default-src 'none'; script-src 'self'; style-src 'self' 'unsafe-inline'; \
                 img-src 'self' data:; connect-src 'self'; base-uri 'none'; form-action 'none'"
                    .into(),
            ));
            r
        }
        ("/page.js", true, _) => Response::new(200, "text/javascript; charset=utf-8", PAGE_JS),
        ("/page.css", true, _) => Response::new(200, "text/css; charset=utf-8", PAGE_CSS),
        ("/api/start", true, _) => job(state, start),
        ("/api/progress", true, _) => Response::json(
            200,
            &json!({ "evaluations": state.tuning.0.load(Ordering::Relaxed) }),
        ),
        ("/api/update", _, true) => job(state, |s| update(s, &request.body)),
        ("/api/tune", _, true) => job(state, |s| tune(s, &request.body)),
        ("/api/save", _, true) => job(state, |s| save(s, &request.body)),
        ("/api/export", _, true) => job(state, |s| export(s, &request.body)),
        ("/api/upload", _, true) => job(state, |s| upload(s, &request.body)),
        ("/" | "/page.js" | "/page.css" | "/api/start" | "/api/progress", _, _)
        | ("/api/update" | "/api/tune" | "/api/save" | "/api/export" | "/api/upload", _, _) => {
            Response::text(405, "method not allowed")
        }
        _ => Response::text(404, "not found"),
    }
}

/// A job's outcome: the JSON reply, or the error the page shows beside its field.
type JobResult = std::result::Result<Json, Reply>;

/// A reply other than 200.
enum Reply {
    /// Bad input: 422 with `{error: {field, message}}`.
    Job(JobError),
    /// A request the page would not send: 400.
    Malformed(String),
}

impl From<Error> for Reply {
    fn from(e: Error) -> Self {
        Reply::Job(e.into())
    }
}

fn job(state: &State, f: impl FnOnce(&State) -> JobResult) -> Response {
    let Some(_slot) = state.jobs.acquire(JOB_WAIT) else {
        return Response::text(503, "every worker is busy; try again");
    };
    match f(state) {
        Ok(v) => Response::json(200, &v),
        Err(Reply::Job(e)) => Response::json(422, &json!({ "error": e })),
        Err(Reply::Malformed(m)) => Response::text(400, &m),
    }
}

fn body_json(body: &[u8]) -> std::result::Result<Json, Reply> {
    serde_json::from_slice(body).map_err(|e| Reply::Malformed(format!("the body is not JSON: {e}")))
}

fn str_of<'a>(v: &'a Json, key: &str) -> std::result::Result<&'a str, Reply> {
    v.get(key)
        .and_then(Json::as_str)
        .ok_or_else(|| Reply::Malformed(format!("`{key}` (a string) is required")))
}

/// The configuration text of a request: `toml` with its `edits` (`[[path, literal], …]`).
fn edited_text(state: &State, v: &Json) -> std::result::Result<String, Reply> {
    let text = str_of(v, "toml")?;
    let edits = match v.get("edits") {
        None | Some(Json::Null) => Vec::new(),
        Some(Json::Array(a)) => a
            .iter()
            .map(|e| match e.as_array().map(Vec::as_slice) {
                Some([Json::String(p), Json::String(l)]) => Ok((p.clone(), l.clone())),
                _ => Err(Reply::Malformed(
                    "`edits` is a list of [path, literal] string pairs".into(),
                )),
            })
            .collect::<std::result::Result<_, _>>()?,
        Some(_) => return Err(Reply::Malformed("`edits` must be a list".into())),
    };
    Ok(apply_edits(text, &state.session.origin, &edits)?)
}

fn start(state: &State) -> JobResult {
    let s = &state.session;
    let text = s.start_text(&state.tuning)?;
    Ok(json!({
        "origin": s.origin,
        "toml": text,
        "fields": designer::fields(&text, &s.origin)?,
        "tuner": if s.has_tuner() { "the configuration's [cglp] (mode = \"optimize\")" } else { "the exact tuner with its defaults" },
        "export_controllers": ExportedLoop::names(),
    }))
}

fn update(state: &State, body: &[u8]) -> JobResult {
    let v = body_json(body)?;
    let generation = v
        .get("generation")
        .and_then(Json::as_u64)
        .ok_or_else(|| Reply::Malformed("`generation` (a counter) is required".into()))?;
    let stage = match str_of(&v, "stage")? {
        "fast" => Stage::Fast,
        "page" => Stage::Page,
        "full" => Stage::Full,
        other => return Err(Reply::Malformed(format!("unknown stage `{other}`"))),
    };
    state.latest.fetch_max(generation, Ordering::SeqCst);
    let stale = || state.latest.load(Ordering::SeqCst) > generation;
    let text = edited_text(state, &v)?;
    let out = state
        .session
        .update(&text, stage, &stale, &resetshape::progress::NoProgress)?;
    Ok(match out {
        None => json!({ "generation": generation, "stale": true }),
        Some(u) => {
            let mut j = crate::commands::checked_json(&u)?;
            j["generation"] = json!(generation);
            j["stage"] = json!(stage.name());
            j
        }
    })
}

fn tune(state: &State, body: &[u8]) -> JobResult {
    let v = body_json(body)?;
    let text = edited_text(state, &v)?;
    state.tuning.0.store(0, Ordering::Relaxed);
    let tuned = state.session.tune(&text, &state.tuning)?;
    Ok(json!({
        "toml": tuned,
        "fields": designer::fields(&tuned, &state.session.origin)?,
        "evaluations": state.tuning.0.load(Ordering::Relaxed),
    }))
}

fn save(state: &State, body: &[u8]) -> JobResult {
    let v = body_json(body)?;
    let text = edited_text(state, &v)?;
    Ok(
        json!({ "toml": state.session.fixed(&text, &resetshape::progress::NoProgress)?,
               "name": "resetshape-design.toml" }),
    )
}

fn export(state: &State, body: &[u8]) -> JobResult {
    let v = body_json(body)?;
    let text = edited_text(state, &v)?;
    let fs_hz = str_of(&v, "fs_hz")?;
    let fs_hz: f64 = fs_hz.trim().parse().map_err(|_| {
        Reply::Job(JobError {
            field: Some("fs_hz".into()),
            message: format!("invalid value for `fs_hz`: a sampling rate in Hz, got `{fs_hz}`"),
        })
    })?;
    let controller = match v.get("controller").and_then(Json::as_str) {
        Some(name) => ExportedLoop::parse("controller", name)?,
        None => crate::commands::ExportRequest::DEFAULT_CONTROLLER,
    };
    let files =
        state
            .session
            .export(&text, fs_hz, controller, &resetshape::progress::NoProgress)?;
    Ok(json!({
        "files": files.iter().map(|(n, c)| json!({"name": n, "content": c})).collect::<Vec<_>>()
    }))
}

fn upload(state: &State, body: &[u8]) -> JobResult {
    let v = body_json(body)?;
    let name = str_of(&v, "name")?;
    let content = str_of(&v, "content")?;
    let text = str_of(&v, "toml")?;
    let (new_text, read) = state.session.upload(name, content, text)?;
    Ok(json!({
        "toml": new_text,
        "read": read,
        "fields": designer::fields(&new_text, &state.session.origin)?,
    }))
}
