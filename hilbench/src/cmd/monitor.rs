//! `hilbench monitor`: watch a live bus, decoded with a DBC, in the terminal and (with `--live`)
//! in the live page.
//!
//! Passive: it only listens. Sources: a SocketCAN interface (`--bus socketcan:IFACE`), or a
//! candump `-L` log replayed on the in-process virtual bus (`--replay LOG`, at its recorded pace
//! or faster), which is how it is tested without a kernel CAN stack. The terminal view is redrawn
//! four times a second when stdout is a terminal; the final table is always printed at the end.
//! Exit codes: 0 it ran; 2 bad input (an unreadable DBC or log, a missing interface).

use std::io::{IsTerminal, Write};
use std::net::SocketAddr;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::{Duration, Instant};

use bench::monitor::Monitor;
use bench_live::{FINAL_WAIT, LiveServer};
use firmware_link::frame::{Envelope, Frame};
use firmware_link::transport::CanRx;
use firmware_link::vbus::VirtualBus;
use serde_json::json;

use super::run::{Bus, stop_on_signals};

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
        Some(path) => Some(read_log(path)?),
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

/// The frames of a candump log with their times, µs from the first; malformed lines are
/// reported with their numbers and skipped.
fn read_log(path: &std::path::Path) -> Result<Vec<(u64, Frame)>, String> {
    let name = path.display().to_string();
    let file = std::fs::File::open(path).map_err(|e| format!("{name}: cannot open: {e}"))?;
    let mut frames = Vec::new();
    let mut t0 = None;
    for item in super::log_frames(std::io::BufReader::new(file), &name) {
        let (line, f) = item.map_err(|e| e.to_string())?;
        if f.remote || f.error {
            continue;
        }
        match Frame::from_raw(f.id, f.extended, &f.data) {
            Some(frame) => {
                let t0 = *t0.get_or_insert(f.time_s);
                frames.push((((f.time_s - t0).max(0.0) * 1e6).round() as u64, frame));
            }
            None => eprintln!("{name}:{line}: skipped: not a CAN frame"),
        }
    }
    Ok(frames)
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
    replay: Option<Vec<(u64, Frame)>>,
    mon: &mut Monitor,
    live: Option<&LiveServer>,
) -> Result<(), String> {
    let stop = stop_on_signals();
    let mut screen = Screen { tty: std::io::stdout().is_terminal(), live, last: None };
    let deadline = args.duration.map(|d| Instant::now() + Duration::from_secs_f64(d));
    let over = || stop.requested().is_some() || deadline.is_some_and(|d| Instant::now() >= d);
    match (replay, &args.bus) {
        (Some(frames), _) => {
            // The log goes out on one node of the virtual bus and the monitor listens on another.
            let bus = VirtualBus::new();
            let (tx, _) = bus.node().split();
            let (_, mut rx) = bus.node().split();
            eprintln!("hilbench: monitoring {source}; Ctrl-C stops");
            let start = tokio::time::Instant::now();
            for (t_us, frame) in frames {
                if args.speed > 0.0 {
                    tokio::time::sleep_until(start + Duration::from_secs_f64(t_us as f64 * 1e-6 / args.speed)).await;
                }
                bus.set_time_us(t_us);
                tx.send_now(&frame).map_err(|e| e.to_string())?;
                while let Some(env) = rx.try_recv().map_err(|e| e.to_string())? {
                    mon.on_frame(env.time.as_micros(), env.frame.id(), env.frame.data());
                }
                screen.show(mon, false);
                if over() {
                    break;
                }
            }
        }
        (None, Some(Bus::SocketCan(iface))) => {
            let mut rx = open_socketcan(iface)?;
            // Said once the socket is bound: from here on no frame on the bus is missed.
            eprintln!("hilbench: monitoring {source}; Ctrl-C stops");
            let mut tick = tokio::time::interval(REDRAW);
            while !over() {
                tokio::select! {
                    r = rx.recv() => {
                        let env: Envelope = r.map_err(|e| format!("{iface}: {e}"))?;
                        mon.on_frame(env.time.as_micros(), env.frame.id(), env.frame.data());
                    }
                    _ = tick.tick() => {}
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
