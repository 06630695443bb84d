//! `hilbench monitor`: watch a live bus, decoded with a DBC, in the terminal and (with `--live`)
//! in the live page.
//!
//! Passive: it only listens. Sources: a SocketCAN interface (`--bus socketcan:IFACE`), or a
//! candump `-L` log replayed on the in-process virtual bus (`--replay LOG`, at its recorded pace
//! or faster), which is how it is tested without a kernel CAN stack. The terminal view is redrawn
//! four times a second when stdout is a terminal; the final table is always printed at the end.
//!
//! It stops on Ctrl-C, SIGTERM or `--duration` at once, whatever it is doing: a replay waiting out
//! a gap in the log's timestamps (an hour between two lines is an hour's wait at `--speed 1`)
//! waits on the signal and the deadline as well as on the next frame's time. A replay reads its
//! log as it plays it, in bounded memory.
//! Exit codes: 0 it ran (also when stopped); 2 bad input (an unreadable DBC or log, a missing
//! interface).

use std::io::{IsTerminal, Write};
use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::{Duration, Instant};

use bench::monitor::Monitor;
use bench_live::{FINAL_WAIT, LiveServer};
use firmware_link::frame::{Envelope, Frame};
use firmware_link::transport::CanRx;
use firmware_link::vbus::VirtualBus;
use serde_json::json;
use tokio::signal::unix::{Signal, SignalKind, signal};

use super::run::Bus;

/// Arguments.
#[derive(clap::Args)]
pub struct Args {
    /// The bus to listen on: socketcan:IFACE.
    #[arg(long, required_unless_present = "replay")]
    bus: Option<Bus>,
    /// Replay a candump -L log on the in-process virtual bus and monitor that.
    #[arg(long, conflicts_with = "bus", value_name = "LOG")]
    replay: Option<PathBuf>,
    /// Replay speed: 1 as recorded, 0 as fast as it goes.
    #[arg(long, default_value_t = 1.0)]
    speed: f64,
    /// DBC file (default: the embedded dbc/regen.dbc).
    #[arg(long)]
    dbc: Option<PathBuf>,
    /// Stop after this many seconds (default: Ctrl-C, or the end of the replay).
    #[arg(long)]
    duration: Option<f64>,
    /// Serve the table in the live page at ADDR (default 127.0.0.1 on a free port).
    #[arg(long, value_name = "ADDR", num_args = 0..=1, default_missing_value = "127.0.0.1:0")]
    live: Option<SocketAddr>,
}

const REDRAW: Duration = Duration::from_millis(250);

/// Runs the monitor.
pub fn main(args: &Args) -> anyhow::Result<ExitCode> {
    match monitor(args) {
        Ok(()) => Ok(ExitCode::SUCCESS),
        Err(e) => {
            eprintln!("hilbench: {e}");
            Ok(ExitCode::from(2))
        }
    }
}

fn monitor(args: &Args) -> Result<(), String> {
    if !(args.speed.is_finite() && args.speed >= 0.0) {
        return Err(format!("--speed {}: expected a factor ≥ 0", args.speed));
    }
    if let Some(d) = args.duration
        && !(d.is_finite() && d > 0.0)
    {
        return Err(format!("--duration {d}: expected seconds > 0"));
    }
    let decoder = super::load_dbc(args.dbc.as_deref()).map_err(|e| e.to_string())?;
    let replay = match &args.replay {
        Some(path) => Some(open_log(path)?),
        None => None,
    };
    let source = match (&args.bus, &args.replay) {
        (_, Some(p)) => format!("replay of {} at {}", p.display(), speed_text(args.speed)),
        (Some(Bus::SocketCan(i)), None) => format!("socketcan:{i}"),
        (Some(Bus::Slcan(_)), None) => {
            return Err("--bus slcan: an slcan adapter over TCP is point to point with the plant, so there is no bus to listen to beside a run; monitor the run's frames.log with --replay".into());
        }
        (Some(Bus::Virtual), None) => {
            return Err("--bus virtual: the in-process bus has nothing on it outside a run; use --replay LOG or --bus socketcan:IFACE".into());
        }
        (None, None) => return Err("expected --bus socketcan:IFACE or --replay LOG".into()),
    };
    let live = match args.live {
        Some(addr) => {
            let s = LiveServer::start_monitor(addr, json!({"kind": "monitor", "source": source}))
                .map_err(|e| e.to_string())?;
            eprintln!("hilbench: live view at {}", s.url());
            Some(s)
        }
        None => None,
    };
    let rt = tokio::runtime::Builder::new_current_thread().enable_all().build().map_err(|e| e.to_string())?;
    let mut mon = Monitor::new(decoder);
    let result = rt.block_on(watch(args, &source, replay, &mut mon, live.as_ref()));
    if let Some(s) = live {
        s.publish_monitor(mon.table());
        s.finish(None, json!({"verdict": "ENDED", "text": "the monitor stopped"}), FINAL_WAIT);
    }
    let mut out = std::io::stdout().lock();
    let _ = out.write_all(mon.render().as_bytes());
    let _ = out.flush();
    result
}

fn speed_text(speed: f64) -> String {
    if speed == 0.0 { "full speed".into() } else { format!("{speed}× the recorded pace") }
}

/// A candump log being replayed: its frames are read as they are played.
struct Replay {
    name: String,
    lines: dbc::candump::LogReader<std::io::BufReader<std::fs::File>>,
    t0_s: Option<f64>,
}

fn open_log(path: &Path) -> Result<Replay, String> {
    let name = path.display().to_string();
    let file = std::fs::File::open(path).map_err(|e| format!("{name}: cannot open: {e}"))?;
    Ok(Replay { name, lines: dbc::candump::LogReader::new(std::io::BufReader::new(file)), t0_s: None })
}

impl Replay {
    /// The next CAN frame with its time, µs from the first; lines that are not frames are
    /// reported with their numbers and skipped (error and remote frames silently: the virtual
    /// bus carries data frames only).
    fn next_frame(&mut self) -> Result<Option<(u64, Frame)>, String> {
        for item in self.lines.by_ref() {
            let (line, f) = match item {
                Ok((line, Ok(f))) => (line, f),
                Ok((line, Err(skip))) => {
                    eprintln!("{}:{line}: skipped: {skip}", self.name);
                    continue;
                }
                Err(e) => return Err(format!("{}: {e}", self.name)),
            };
            if f.remote || f.error {
                continue;
            }
            match Frame::from_raw(f.id, f.extended, &f.data) {
                Some(frame) => {
                    let t0 = *self.t0_s.get_or_insert(f.time_s);
                    return Ok(Some((((f.time_s - t0).max(0.0) * 1e6).round() as u64, frame)));
                }
                None => eprintln!("{}:{line}: skipped: not a CAN frame", self.name),
            }
        }
        Ok(None)
    }
}

/// What ends the monitor: SIGINT, SIGTERM or the `--duration` deadline. Waited on beside whatever
/// the monitor waits for, so a stop is never held up by a quiet bus or a gap in a replay.
struct Stop {
    sigint: Signal,
    sigterm: Signal,
    deadline: Option<tokio::time::Instant>,
    stopped: bool,
}

impl Stop {
    /// Installs the handlers; from here on Ctrl-C and SIGTERM stop the monitor instead of the
    /// process.
    fn install(duration_s: Option<f64>) -> Result<Self, String> {
        let handler = |kind: SignalKind, name: &str| signal(kind).map_err(|e| format!("cannot handle {name}: {e}"));
        Ok(Self {
            sigint: handler(SignalKind::interrupt(), "SIGINT")?,
            sigterm: handler(SignalKind::terminate(), "SIGTERM")?,
            deadline: duration_s.map(|d| tokio::time::Instant::now() + Duration::from_secs_f64(d)),
            stopped: false,
        })
    }

    /// Resolves when the monitor is to stop.
    async fn wait(&mut self) {
        if self.stopped {
            return;
        }
        let deadline = async {
            match self.deadline {
                Some(d) => tokio::time::sleep_until(d).await,
                None => std::future::pending().await,
            }
        };
        tokio::select! {
            _ = self.sigint.recv() => {}
            _ = self.sigterm.recv() => {}
            () = deadline => {}
        }
        self.stopped = true;
    }

    /// Whether the monitor is to stop, without waiting (for a replay at full speed, which never
    /// waits for anything else).
    fn now(&mut self) -> bool {
        if !self.stopped {
            let mut cx = std::task::Context::from_waker(std::task::Waker::noop());
            let signalled = self.sigint.poll_recv(&mut cx).is_ready() || self.sigterm.poll_recv(&mut cx).is_ready();
            self.stopped = signalled || self.deadline.is_some_and(|d| tokio::time::Instant::now() >= d);
        }
        self.stopped
    }
}

/// Redraws the terminal and publishes to the live page, at most every [`REDRAW`].
struct Screen<'a> {
    tty: bool,
    live: Option<&'a LiveServer>,
    last: Option<Instant>,
}

impl Screen<'_> {
    fn show(&mut self, mon: &Monitor, force: bool) {
        if !force && self.last.is_some_and(|t| t.elapsed() < REDRAW) {
            return;
        }
        self.last = Some(Instant::now());
        if self.tty {
            let mut out = std::io::stdout().lock();
            let _ = write!(out, "\x1b[H\x1b[2J{}", mon.render());
            let _ = out.flush();
        }
        if let Some(s) = self.live {
            s.publish_monitor(mon.table());
        }
    }
}

async fn watch(
    args: &Args,
    source: &str,
    replay: Option<Replay>,
    mon: &mut Monitor,
    live: Option<&LiveServer>,
) -> Result<(), String> {
    let mut stop = Stop::install(args.duration)?;
    let mut screen = Screen { tty: std::io::stdout().is_terminal(), live, last: None };
    match (replay, &args.bus) {
        (Some(mut log), _) => {
            // The log goes out on one node of the virtual bus and the monitor listens on another.
            let bus = VirtualBus::new();
            let (tx, _) = bus.node().split();
            let (_, mut rx) = bus.node().split();
            eprintln!("hilbench: monitoring {source}; Ctrl-C stops");
            let start = tokio::time::Instant::now();
            while !stop.now() {
                let Some((t_us, frame)) = log.next_frame()? else { break };
                if args.speed > 0.0 {
                    let due = start + Duration::from_secs_f64(t_us as f64 * 1e-6 / args.speed);
                    tokio::select! {
                        () = tokio::time::sleep_until(due) => {}
                        () = stop.wait() => break,
                    }
                }
                bus.set_time_us(t_us);
                tx.send_now(&frame).map_err(|e| e.to_string())?;
                while let Some(env) = rx.try_recv().map_err(|e| e.to_string())? {
                    mon.on_frame(env.time.as_micros(), env.frame.id(), env.frame.data());
                }
                screen.show(mon, false);
            }
        }
        (None, Some(Bus::SocketCan(iface))) => {
            let mut rx = open_socketcan(iface)?;
            // Said once the socket is bound: from here on no frame on the bus is missed.
            eprintln!("hilbench: monitoring {source}; Ctrl-C stops");
            let mut tick = tokio::time::interval(REDRAW);
            loop {
                tokio::select! {
                    r = rx.recv() => {
                        let env: Envelope = r.map_err(|e| format!("{iface}: {e}"))?;
                        mon.on_frame(env.time.as_micros(), env.frame.id(), env.frame.data());
                    }
                    _ = tick.tick() => {}
                    () = stop.wait() => break,
                }
                screen.show(mon, false);
            }
            // Frames already queued when the stop came are counted too.
            while let Some(env) = rx.try_recv().map_err(|e| format!("{iface}: {e}"))? {
                mon.on_frame(env.time.as_micros(), env.frame.id(), env.frame.data());
            }
        }
        _ => return Err("expected --bus socketcan:IFACE or --replay LOG".into()),
    }
    screen.show(mon, true);
    Ok(())
}

#[cfg(target_os = "linux")]
fn open_socketcan(iface: &str) -> Result<firmware_link::socketcan::SocketCanRx, String> {
    firmware_link::socketcan::open(iface, &[]).map(|(_, rx)| rx).map_err(|e| e.to_string())
}

#[cfg(not(target_os = "linux"))]
fn open_socketcan(_: &str) -> Result<firmware_link::vbus::VirtualRx, String> {
    Err("SocketCAN needs Linux".into())
}
