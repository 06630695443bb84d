//! `regen-ecu`: the reference controller as a CAN node on a SocketCAN interface (vcan0, or can0).
//!
//! `regen-ecu --iface vcan0 [--strategy paper|friction-only|constant-current|limits-only] [--lockstep]`
//!
//! Free-running, it runs the controller every 1 ms on its own clock and sends EcuFast / EcuBrake /
//! EcuStatus on their cycle times. With `--lockstep` it runs once per `PlantStep` tick and answers
//! with EcuFast last. SIGINT or SIGTERM ends it cleanly with a summary on stderr (exit 0); a
//! missing interface or a kernel without SocketCAN is exit 2, a link that fails mid-run exit 1.
//!
//! This file is the template for wrapping other controller logic for vcan: replace `EcuNode`'s
//! controller, keep the link handling.

use std::process::ExitCode;
use std::time::Instant;

use clap::Parser;
use controller::Strategy;
use ecu::EcuNode;

#[derive(Parser)]
#[command(name = "regen-ecu", version, about = "Reference regen-braking controller on a SocketCAN interface")]
struct Args {
    /// SocketCAN interface (vcan0, can0, ...).
    #[arg(long)]
    iface: String,
    /// Control strategy.
    #[arg(long, default_value = "paper", value_parser = parse_strategy)]
    strategy: Strategy,
    /// Run once per PlantStep tick instead of on the node's own clock.
    #[arg(long)]
    lockstep: bool,
    /// Control period, ms: the plant's step (hilbench run --rate 1000 / 500 / 250 / 200 / 125 / 100
    /// is 1 / 2 / 4 / 5 / 8 / 10 ms). A controller that assumes another step than the plant's
    /// integrates every rate wrongly.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u64).range(1..=10))]
    step_ms: u64,
}

fn parse_strategy(s: &str) -> Result<Strategy, String> {
    Strategy::from_name(s).ok_or_else(|| {
        let names: Vec<&str> = Strategy::ALL.iter().map(|s| s.name()).collect();
        format!("unknown strategy {s:?}: expected one of {}", names.join(", "))
    })
}

fn main() -> ExitCode {
    let args = Args::parse();
    // Log events (CAN error frames, bus-off) on stderr; RUST_LOG sets the level (default warn).
    let filter = tracing_subscriber::EnvFilter::try_from_default_env()
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("warn"));
    let _ = tracing_subscriber::fmt().with_env_filter(filter).with_writer(std::io::stderr).try_init();
    let rt = match tokio::runtime::Builder::new_current_thread().enable_all().build() {
        Ok(rt) => rt,
        Err(e) => {
            eprintln!("regen-ecu: cannot start the runtime: {e}");
            return ExitCode::from(2);
        }
    };
    rt.block_on(run(args))
}

#[cfg(not(target_os = "linux"))]
async fn run(_: Args) -> ExitCode {
    eprintln!("regen-ecu: SocketCAN needs Linux");
    ExitCode::from(2)
}

/// Poll timeout in lockstep once the run is under way: only how soon a signal that arrives just
/// before the wait is noticed (a signal during the wait ends it at once).
#[cfg(target_os = "linux")]
const STOP_CHECK_MS: i32 = 200;

/// Lockstep without a runtime: one `poll` and one `recvmmsg` take a step's frames, one `sendmmsg`
/// sends the answer, so the node wakes once per step and reads no clock (its frames carry
/// simulated time). Until step 0 a heartbeat every EcuStatus cycle tells the plant the node is
/// ready (the start-up handshake). Returns on SIGINT/SIGTERM or a link error.
#[cfg(target_os = "linux")]
fn lockstep(
    node: &mut EcuNode,
    tx: &mut firmware_link::socketcan::SocketCanTx,
    rx: &mut firmware_link::socketcan::SocketCanRx,
) -> Result<(), firmware_link::LinkError> {
    use std::sync::atomic::Ordering;
    let stop = firmware_link::socketcan::stop_on_signals()
        .map_err(|e| firmware_link::LinkError::Io { context: "signal handlers".into(), source: e })?;
    let beat_ms = u128::from(dbc::messages::EcuStatus::CYCLE_TIME_MS);
    let mut last_beat: Option<Instant> = None;
    let mut inbox = Vec::with_capacity(64);
    let mut outbox = Vec::with_capacity(16);
    while !stop.load(Ordering::SeqCst) {
        let timeout_ms = if node.steps() == 0 {
            let since = last_beat.map_or(beat_ms, |t| t.elapsed().as_millis());
            if since >= beat_ms {
                tx.send_batch_blocking(&[node.heartbeat()])?;
                last_beat = Some(Instant::now());
                beat_ms
            } else {
                beat_ms - since
            }
        } else {
            STOP_CHECK_MS as u128
        };
        inbox.clear();
        rx.wait_batch(timeout_ms as i32, false, &mut inbox)?;
        outbox.clear();
        for env in &inbox {
            if let Some(frames) = node.receive(&env.frame) {
                outbox.extend(frames.iter().copied());
            }
        }
        tx.send_batch_blocking(&outbox)?;
    }
    Ok(())
}

#[cfg(target_os = "linux")]
async fn run(args: Args) -> ExitCode {
    use firmware_link::transport::{CanRx, CanTx};
    use tokio::signal::unix::{SignalKind, signal};

    let (mut tx, mut rx) = match firmware_link::socketcan::open(&args.iface, &[]) {
        Ok(halves) => halves,
        Err(e) => {
            eprintln!("regen-ecu: {e}");
            return ExitCode::from(2);
        }
    };
    let mut node = EcuNode::new(args.strategy).with_step_us(args.step_ms * 1000);
    eprintln!(
        "regen-ecu: {} strategy on {}, {}",
        args.strategy.name(),
        args.iface,
        if args.lockstep { "lockstep" } else { "free-running at 1 kHz" }
    );
    let outcome: Result<(), firmware_link::LinkError> = if args.lockstep {
        // Blocking inside the runtime is what this node wants: nothing else runs on it.
        lockstep(&mut node, &mut tx, &mut rx)
    } else {
        let (Ok(mut term), Ok(mut int)) = (signal(SignalKind::terminate()), signal(SignalKind::interrupt())) else {
            eprintln!("regen-ecu: cannot install signal handlers");
            return ExitCode::from(2);
        };
        let start = Instant::now();
        let now_us = |start: &Instant| start.elapsed().as_micros() as u64;
        let mut interval = tokio::time::interval(std::time::Duration::from_micros(node.step_us()));
        interval.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Burst);
        loop {
            let frames = tokio::select! {
                _ = term.recv() => break Ok(()),
                _ = int.recv() => break Ok(()),
                _ = interval.tick() => {
                    let mut failed = None;
                    loop {
                        match rx.try_recv() {
                            Ok(Some(env)) => { node.on_frame(env.time.as_micros(), &env.frame); }
                            Ok(None) => break,
                            Err(e) => { failed = Some(e); break; }
                        }
                    }
                    if let Some(e) = failed { break Err(e); }
                    node.tick(now_us(&start))
                }
            };
            let mut failed = None;
            for f in frames.iter() {
                if let Err(e) = tx.send(f).await {
                    failed = Some(e);
                    break;
                }
            }
            if let Some(e) = failed {
                break Err(e);
            }
        }
    };
    let c = node.link_counters();
    let st = tx.stats();
    eprintln!(
        "regen-ecu: {} steps; sent {} frames ({} retried, {} dropped); received ok {}, lost {}, repeated {}, wrong sequence {}, wrong CRC {}, wrong length {}, unknown id {}, timeouts {}",
        node.steps(),
        st.tx_frames,
        st.tx_retries,
        st.tx_dropped,
        c.ok + c.ok_some_lost,
        c.lost_frames,
        c.repeated,
        c.wrong_sequence,
        c.wrong_crc,
        c.wrong_length,
        c.unknown_id,
        c.timeouts
    );
    match outcome {
        Ok(()) => {
            eprintln!("regen-ecu: stopped by signal");
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("regen-ecu: {e}");
            ExitCode::from(1)
        }
    }
}
