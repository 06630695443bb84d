use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;

use super::*;
use bench::port::{BuiltinVirtual, calibration};
use bench::run::{RunOptions, StopFlag, run};
use bench::scenario::Scenario;

fn get(addr: SocketAddr, path: &str) -> (String, String) {
    let mut s = TcpStream::connect(addr).expect("connect");
    write!(s, "GET {path} HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n").expect("write");
    let mut text = String::new();
    s.read_to_string(&mut text).expect("read");
    let (head, body) = text.split_once("\r\n\r\n").unwrap_or((&text, ""));
    (head.to_string(), body.to_string())
}

fn scenario() -> Scenario {
    let text = r#"
        [driver]
        braking = { initial_speed_kph = 30, z = 0.3, cruise_s = 0.2 }
    "#;
    Scenario::parse(text, "live.toml", std::path::Path::new(".")).expect("scenario")
}

#[test]
fn the_page_and_its_script_are_served_from_the_binary() {
    let server = LiveServer::start_monitor(default_addr(), json!({"kind": "monitor"})).expect("start");
    assert!(server.addr().ip().is_loopback(), "{}", server.addr());
    let (head, body) = get(server.addr(), "/");
    assert!(head.starts_with("HTTP/1.1 200"), "{head}");
    assert!(body.contains("<script src=\"/live.js\">"), "{body}");
    let (head, body) = get(server.addr(), "/live.js");
    assert!(head.contains("text/javascript"), "{head}");
    assert!(body.contains("EventSource"));
    // No other origin is referenced: the page loads with no network.
    assert!(!PAGE_HTML.contains("http") && !PAGE_JS.contains("http"));
}

#[test]
fn a_run_streams_its_steps_and_then_its_verdict() {
    let scn = scenario();
    let (server, mut feed) = LiveServer::start(default_addr(), json!({"kind": "run"})).expect("start");
    // A page connects before the run starts and reads its first events.
    let mut sse = TcpStream::connect(server.addr()).expect("connect");
    write!(sse, "GET /api/events HTTP/1.1\r\nHost: x\r\n\r\n").expect("write");
    let mut lines = BufReader::new(sse.try_clone().expect("clone"));
    let mut first = String::new();
    while !first.starts_with("data:") {
        first.clear();
        lines.read_line(&mut first).expect("read");
    }
    assert!(first.contains("\"reset\":true"), "{first}");
    let mut port = BuiltinVirtual::new(calibration(&scn.plant), scn.run.strategy.strategy(), None);
    let opts = RunOptions { mode: bench::plan::Mode::Lockstep, seed: 1, rate_hz: 1000.0, progress: false };
    let r = run(&scn, &opts, &mut port, &mut feed, &StopFlag::default()).expect("run");
    // Keep reading the page's stream on a thread, as a browser would, until the verdict comes.
    let reader = std::thread::spawn(move || {
        let mut line = String::new();
        loop {
            line.clear();
            if lines.read_line(&mut line).unwrap_or(0) == 0 {
                return None;
            }
            if line.starts_with("data:") && line.contains("\"verdict\":{") {
                return Some(line);
            }
        }
    });
    let dropped = feed.dropped();
    let delivered = server.finish(Some(feed), json!({"verdict": "PASS", "outcomes": []}), Duration::from_secs(30));
    assert_eq!(delivered, 1, "the connected page got the verdict before the server stopped");
    let last = reader.join().expect("reader").expect("a verdict event");
    let v: Value = serde_json::from_str(last.trim_start_matches("data:").trim()).expect("json");
    assert_eq!(v["verdict"]["verdict"], "PASS");
    let steps = v["status"]["steps"].as_u64().expect("steps");
    assert_eq!(steps, r.timing.steps, "the view ends on the run's last step");
    assert_eq!(v["status"]["dropped"].as_u64(), Some(dropped), "and says how many it skipped");
    assert!((v["status"]["t_s"].as_f64().expect("t") - r.timing.sim_s).abs() < 1e-9);
}

#[test]
fn a_full_queue_drops_steps_and_counts_them_rather_than_wait() {
    let scn = scenario();
    let (tx, _rx) = rtrb::RingBuffer::new(16);
    let mut feed = LiveFeed { tx, dropped: 0, pending: None, last_dropped: None, pace: None, start: None };
    let mut port = BuiltinVirtual::new(calibration(&scn.plant), scn.run.strategy.strategy(), None);
    let opts = RunOptions { mode: bench::plan::Mode::Lockstep, seed: 1, rate_hz: 1000.0, progress: false };
    let r = run(&scn, &opts, &mut port, &mut feed, &StopFlag::default()).expect("run");
    assert_eq!(feed.dropped(), r.timing.steps - 16);
}

#[test]
fn an_address_in_use_is_a_clear_error() {
    let taken = std::net::TcpListener::bind(default_addr()).expect("bind");
    let addr = taken.local_addr().expect("addr");
    let err = LiveServer::start_monitor(addr, Value::Null).err().expect("refused");
    assert!(err.to_string().starts_with(&format!("--live {addr}: cannot listen")), "{err}");
}

#[test]
fn an_address_beyond_loopback_gets_a_warning_and_loopback_none() {
    let at = |a: &str| exposure_warning(a.parse().expect("address"));
    assert_eq!(at("127.0.0.1:8080"), None);
    assert_eq!(at("[::1]:8080"), None);
    let w = at("0.0.0.0:8080").expect("a warning");
    assert!(w.contains("every network interface") && w.contains("no authentication"), "{w}");
    assert!(at("[::]:8080").expect("a warning").contains("every network interface"));
    let w = at("192.168.1.20:8080").expect("a warning");
    assert!(w.contains("on 192.168.1.20 with no authentication"), "{w}");
}
