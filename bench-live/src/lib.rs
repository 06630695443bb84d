//! `--live`: a web page, served by the bench itself, that shows a run as it happens.
//!
//! Why it is built this way: the page must cost the real-time loop nothing it can measure. The
//! loop's only work is [`LiveFeed`], an [`Observer`] that copies each step's record into a
//! bounded, wait-free single-producer ring ([`rtrb`]); when the ring is full the step is dropped
//! and counted, the loop never waits and never takes a lock. Everything else runs on the server's
//! own thread: a drain task empties the ring every 50 ms into a [`view::View`] (bounded history,
//! latency histogram), and each page gets 10 updates a second over Server-Sent Events. The page
//! and its script are compiled into the binary: it loads with no network.
//!
//! The server listens on loopback unless told otherwise (`--live 0.0.0.0:8080` is the user's
//! choice, never the default, and is served with a warning on stderr: the page has no
//! authentication). When the run ends, the verdict goes to every connected page
//! before the bench exits (waiting at most [`FINAL_WAIT`]).

pub mod view;

use std::net::SocketAddr;
use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::time::{Duration, Instant};

use axum::Router;
use axum::extract::State;
use axum::http::header;
use axum::response::sse::{Event, KeepAlive, Sse};
use axum::response::{IntoResponse, Response};
use axum::routing::get;
use futures_util::Stream;
use serde_json::{Value, json};

use bench::BenchError;
use bench::record::StepRecord;
use bench::run::{Health, Observer};
use view::View;

/// Steps the ring holds (4 s at 1 kHz) before the feed starts dropping them.
pub const QUEUE_STEPS: usize = 4096;
/// How long the bench waits, after the run, for connected pages to receive the verdict.
pub const FINAL_WAIT: Duration = Duration::from_secs(3);
/// How often a page is updated.
pub const UPDATE_PERIOD: Duration = Duration::from_millis(100);
const DRAIN_PERIOD: Duration = Duration::from_millis(50);

const PAGE_HTML: &str = include_str!("page.html");
const PAGE_JS: &str = include_str!("page.js");

/// The default address: loopback, a free port.
pub fn default_addr() -> SocketAddr {
    SocketAddr::from(([127, 0, 0, 1], 0))
}

/// What to tell the user when the page is served beyond this machine (`--live 0.0.0.0:8080`, or
/// any address that is not loopback): the server has no authentication and no encryption, so
/// anyone who can reach the address sees the run. None on loopback.
pub fn exposure_warning(addr: SocketAddr) -> Option<String> {
    if addr.ip().is_loopback() {
        return None;
    }
    let reach = if addr.ip().is_unspecified() {
        "on every network interface of this machine".to_string()
    } else {
        format!("on {}", addr.ip())
    };
    Some(format!(
        "warning: the live view at {addr} is served {reach} with no authentication and no encryption: anyone who \
         can reach it can watch the run (the page is read-only); leave --live's address out to serve loopback only"
    ))
}

#[derive(Default)]
struct Inner {
    view: View,
    /// The verdict, waiting for the ring to drain before it is shown.
    pending_verdict: Option<Value>,
    /// The run's last step, when the ring dropped it: shown after the ring drains.
    tail: Option<Item>,
    clients: usize,
    delivered: usize,
    closing: bool,
}

struct Shared {
    inner: Mutex<Inner>,
    changed: Condvar,
}

impl Shared {
    fn lock(&self) -> MutexGuard<'_, Inner> {
        self.inner.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
    }
}

type Item = (StepRecord, Health, u64);

/// The running server.
pub struct LiveServer {
    addr: SocketAddr,
    shared: Arc<Shared>,
    thread: Option<std::thread::JoinHandle<()>>,
}

/// The loop's side: an [`Observer`] that pushes into the ring and never waits for the server.
pub struct LiveFeed {
    tx: rtrb::Producer<Item>,
    dropped: u64,
    pending: Option<StepRecord>,
    /// The newest step the ring had no room for: shown when the run ends.
    last_dropped: Option<(StepRecord, Health)>,
    pace: Option<f64>,
    start: Option<Instant>,
}

impl LiveFeed {
    /// Paces a lockstep run for viewing: `factor` simulated seconds per wall second (None or 0:
    /// as fast as it runs). Real-time runs are paced by the clock; leave this unset for them.
    pub fn pace(mut self, factor: Option<f64>) -> Self {
        self.pace = factor.filter(|f| *f > 0.0);
        self
    }

    /// Steps dropped because the ring was full.
    pub fn dropped(&self) -> u64 {
        self.dropped
    }
}

impl Observer for LiveFeed {
    fn on_step(&mut self, r: &StepRecord) -> Result<(), BenchError> {
        if let Some(f) = self.pace {
            let start = *self.start.get_or_insert_with(Instant::now);
            let due = start + Duration::from_secs_f64(r.t_end_s() / f);
            let now = Instant::now();
            if due > now {
                std::thread::sleep(due - now);
            }
        }
        self.pending = Some(*r);
        Ok(())
    }

    fn wants_health(&self) -> bool {
        true
    }

    fn on_health(&mut self, h: &Health) -> Result<(), BenchError> {
        if let Some(r) = self.pending.take() {
            match self.tx.push((r, *h, self.dropped)) {
                Ok(()) => self.last_dropped = None,
                Err(_) => {
                    self.dropped += 1;
                    self.last_dropped = Some((r, *h));
                }
            }
        }
        Ok(())
    }
}

impl LiveServer {
    /// Listens on `addr` and serves `meta` (what is being run) with the page; returns the server
    /// and the feed the run loop observes with.
    pub fn start(addr: SocketAddr, meta: Value) -> Result<(LiveServer, LiveFeed), BenchError> {
        let (tx, rx) = rtrb::RingBuffer::new(QUEUE_STEPS);
        let server = Self::serve(addr, meta, Some(rx))?;
        Ok((server, LiveFeed { tx, dropped: 0, pending: None, last_dropped: None, pace: None, start: None }))
    }

    /// A server with no run behind it (the bus monitor publishes its table instead).
    pub fn start_monitor(addr: SocketAddr, meta: Value) -> Result<LiveServer, BenchError> {
        Self::serve(addr, meta, None)
    }

    fn serve(addr: SocketAddr, meta: Value, rx: Option<rtrb::Consumer<Item>>) -> Result<LiveServer, BenchError> {
        let listener = std::net::TcpListener::bind(addr)
            .and_then(|l| l.set_nonblocking(true).map(|()| l))
            .map_err(|e| BenchError::Input(format!("--live {addr}: cannot listen: {e}")))?;
        let addr = listener.local_addr().map_err(|e| BenchError::Input(format!("--live {addr}: {e}")))?;
        // Printed here, where `run --live` and `monitor --live` both pass, and not only logged:
        // `-q` must not hide that the page is open to the network.
        if let Some(w) = exposure_warning(addr) {
            eprintln!("hilbench: {w}");
        }
        let rt = tokio::runtime::Builder::new_current_thread()
            .enable_all()
            .build()
            .map_err(|e| BenchError::Input(format!("--live: cannot start the server's runtime: {e}")))?;
        let shared = Arc::new(Shared {
            inner: Mutex::new(Inner { view: View::new(meta), ..Inner::default() }),
            changed: Condvar::new(),
        });
        let s = Arc::clone(&shared);
        let thread = std::thread::Builder::new()
            .name("hilbench-live".into())
            .spawn(move || rt.block_on(server_main(listener, s, rx)))
            .map_err(|e| BenchError::Input(format!("--live: cannot start the server's thread: {e}")))?;
        Ok(LiveServer { addr, shared, thread: Some(thread) })
    }

    /// Where the page is.
    pub fn url(&self) -> String {
        format!("http://{}/", self.addr)
    }

    /// The address it listens on.
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }

    /// Replaces the bus monitor's table.
    pub fn publish_monitor(&self, table: Value) {
        self.shared.lock().view.monitor = Some(table);
    }

    /// Shows `verdict` once every queued step is shown (and the run's last step, if the ring had
    /// no room for it), waits (at most `wait`) until every connected page has received it, then
    /// stops the server. Returns the pages that got it.
    pub fn finish(mut self, feed: Option<LiveFeed>, verdict: Value, wait: Duration) -> usize {
        let deadline = Instant::now() + wait;
        let mut g = self.shared.lock();
        g.pending_verdict = Some(verdict);
        g.tail = feed.and_then(|f| f.last_dropped.map(|(r, h)| (r, h, f.dropped)));
        loop {
            let done = g.view.verdict.is_some() && g.delivered >= g.clients;
            let now = Instant::now();
            if done || now >= deadline {
                break;
            }
            g = match self.shared.changed.wait_timeout(g, deadline - now) {
                Ok((g, _)) => g,
                Err(p) => p.into_inner().0,
            };
        }
        let delivered = g.delivered;
        drop(g);
        self.stop();
        delivered
    }

    fn stop(&mut self) {
        self.shared.lock().closing = true;
        self.shared.changed.notify_all();
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

impl Drop for LiveServer {
    fn drop(&mut self) {
        self.stop();
    }
}

async fn server_main(listener: std::net::TcpListener, shared: Arc<Shared>, rx: Option<rtrb::Consumer<Item>>) {
    let Ok(listener) = tokio::net::TcpListener::from_std(listener) else { return };
    let drain = tokio::spawn(drain(Arc::clone(&shared), rx));
    let app = Router::new()
        .route("/", get(|| async { ([(header::CONTENT_TYPE, "text/html; charset=utf-8")], PAGE_HTML) }))
        .route("/live.js", get(|| async { ([(header::CONTENT_TYPE, "text/javascript; charset=utf-8")], PAGE_JS) }))
        .route("/api/snapshot", get(snapshot))
        .route("/api/events", get(events))
        .with_state(Arc::clone(&shared));
    let closing = Arc::clone(&shared);
    let shutdown = async move {
        let mut tick = tokio::time::interval(DRAIN_PERIOD);
        while !closing.lock().closing {
            tick.tick().await;
        }
    };
    let _ = axum::serve(listener, app).with_graceful_shutdown(shutdown).await;
    drain.abort();
}

/// Empties the ring into the view; shows the verdict once the ring is empty.
async fn drain(shared: Arc<Shared>, mut rx: Option<rtrb::Consumer<Item>>) {
    let mut tick = tokio::time::interval(DRAIN_PERIOD);
    loop {
        tick.tick().await;
        let mut g = shared.lock();
        if let Some(rx) = rx.as_mut() {
            while let Ok((r, h, dropped)) = rx.pop() {
                g.view.ingest(&r, &h, dropped);
            }
        }
        let empty = rx.as_ref().is_none_or(|rx| rx.is_empty());
        if empty
            && g.view.verdict.is_none()
            && let Some(v) = g.pending_verdict.take()
        {
            if let Some((r, h, dropped)) = g.tail.take() {
                g.view.ingest(&r, &h, dropped);
            }
            g.view.verdict = Some(v);
            shared.changed.notify_all();
        }
        if g.closing {
            return;
        }
    }
}

async fn snapshot(State(shared): State<Arc<Shared>>) -> Response {
    let body = shared.lock().view.snapshot();
    ([(header::CONTENT_TYPE, "application/json"), (header::CACHE_CONTROL, "no-store")], body).into_response()
}

/// One page's place in the stream.
struct Client {
    shared: Arc<Shared>,
    epoch: Option<u64>,
    sent: usize,
    delivered: bool,
    tick: tokio::time::Interval,
}

impl Drop for Client {
    fn drop(&mut self) {
        let mut g = self.shared.lock();
        g.clients -= 1;
        if self.delivered {
            g.delivered -= 1;
        }
        drop(g);
        self.shared.changed.notify_all();
    }
}

impl Client {
    /// The next update, or None when the server is closing.
    async fn next(&mut self) -> Option<String> {
        self.tick.tick().await;
        let mut g = self.shared.lock();
        if g.closing {
            return None;
        }
        let v = &g.view;
        let points = v.history.points();
        let reset = self.epoch != Some(v.history.epoch());
        let from = if reset { 0 } else { self.sent.min(points.len()) };
        let mut msg = json!({
            "reset": reset,
            "epoch": v.history.epoch(),
            "status": v.status(),
            "monitor": v.monitor,
            "verdict": v.verdict,
        });
        if reset {
            msg["meta"] = v.meta.clone();
            msg["columns"] = json!(view::COLUMNS);
        }
        let msg = view::with_points(&msg, &points[from..]);
        self.epoch = Some(v.history.epoch());
        self.sent = points.len();
        if v.verdict.is_some() && !self.delivered {
            self.delivered = true;
            g.delivered += 1;
            drop(g);
            self.shared.changed.notify_all();
        }
        Some(msg)
    }
}

async fn events(State(shared): State<Arc<Shared>>) -> Sse<impl Stream<Item = Result<Event, std::convert::Infallible>>> {
    shared.lock().clients += 1;
    let client = Client { shared, epoch: None, sent: 0, delivered: false, tick: tokio::time::interval(UPDATE_PERIOD) };
    let stream = futures_util::stream::unfold(client, |mut c| async move {
        let msg = c.next().await?;
        Some((Ok(Event::default().data(msg)), c))
    });
    Sse::new(stream).keep_alive(KeepAlive::default())
}

#[cfg(test)]
mod tests;
