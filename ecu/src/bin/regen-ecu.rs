//! `regen-ecu`: the reference controller as a CAN node on a SocketCAN interface (vcan0, or can0).
//!
//! `regen-ecu --iface vcan0 [--strategy paper|friction-only|constant-current|limits-only]`
//!
//! One process serves run after run: outside a run it sends the EcuInfo heartbeat, and every
//! `hilbench run` against it is a session (message set 2.0) that resets its run state and says the
//! mode (lockstep or real time) and the step length; docs/board-contract.md has the protocol.
//! SIGINT or SIGTERM ends it cleanly with a summary on stderr (exit 0); a missing interface or a
//! kernel without SocketCAN is exit 2, a link that fails mid-run exit 1.
//!
//! The loop is the one every host of the node runs: wait (in the kernel, until a frame or the
//! node's next deadline), hand every frame to `EcuNode::receive`, call `EcuNode::poll`, send what
//! they returned in one `sendmmsg`. This file is the template for wrapping other controller logic
//! for vcan: replace `EcuNode`'s controller, keep the link handling.

use std::process::ExitCode;

use clap::Parser;
use controller::Strategy;
use ecu::EcuNode;

#[derive(Parser)]
#[command(
    name = "regen-ecu",
    version = concat!(env!("CARGO_PKG_VERSION"), " (message set 2.0, session protocol 2.0)"),
    about = "Reference regen-braking controller on a SocketCAN interface",
    long_about = "Reference regen-braking controller on a SocketCAN interface. It serves run after run: \
        each `hilbench run --ecu external` against it is a session (docs/board-contract.md) that resets \
        its state and sets the mode and the step length; between runs it sends the EcuInfo heartbeat."
)]
struct Args {
    /// SocketCAN interface (vcan0, can0, ...).
    #[arg(long)]
    iface: String,
    /// Control strategy.
    #[arg(long, default_value = "paper", value_parser = strategy_parser())]
    strategy: Strategy,
}

fn strategy_parser() -> impl clap::builder::TypedValueParser<Value = Strategy> {
    use clap::builder::TypedValueParser as _;
    clap::builder::PossibleValuesParser::new(Strategy::ALL.map(|s| s.name()))
        .map(|s| Strategy::from_name(&s).unwrap_or_default())
}

fn main() -> ExitCode {
    let args = Args::parse();
    // Log events (CAN error frames, bus-off) on stderr; RUST_LOG sets the level (default warn).
    let filter = tracing_subscriber::EnvFilter::try_from_default_env()
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("warn"));
    let _ = tracing_subscriber::fmt().with_env_filter(filter).with_writer(std::io::stderr).try_init();
    run(&args)
}

#[cfg(not(target_os = "linux"))]
fn run(_: &Args) -> ExitCode {
    eprintln!("regen-ecu: SocketCAN needs Linux");
    ExitCode::from(2)
}

/// Longest wait in the kernel: how soon a signal that arrives just before the wait is noticed (a
/// signal during the wait ends it at once).
#[cfg(target_os = "linux")]
const STOP_CHECK_US: u64 = 200_000;

/// The node's loop: see the module's doc. Returns on SIGINT/SIGTERM or a link error.
#[cfg(target_os = "linux")]
fn serve(
    node: &mut EcuNode,
    tx: &mut firmware_link::socketcan::SocketCanTx,
    rx: &mut firmware_link::socketcan::SocketCanRx,
    stop: &std::sync::atomic::AtomicBool,
) -> Result<(), firmware_link::LinkError> {
    use firmware_link::transport::CanRx as _;
    use std::sync::atomic::Ordering;
    let mut inbox = Vec::with_capacity(64);
    let mut outbox = Vec::with_capacity(16);
    while !stop.load(Ordering::SeqCst) {
        let now = rx.now_us();
        let wait_us = node.next_poll_us().saturating_sub(now).min(STOP_CHECK_US);
        inbox.clear();
        rx.wait_batch(wait_us as i64, true, &mut inbox)?;
        outbox.clear();
        for env in &inbox {
            outbox.extend(node.receive(env.time.as_micros(), &env.frame).iter().copied());
        }
        outbox.extend(node.poll(rx.now_us()).iter().copied());
        node.set_bus_health(bus_health(rx.bus_state(), rx.error_counters()));
        tx.send_batch_blocking(&outbox)?;
    }
    Ok(())
}

/// What the node reports of its own interface (EcuStatus.CanBusState, EcuInfo TEC/REC).
#[cfg(target_os = "linux")]
fn bus_health(state: firmware_link::BusState, counters: Option<(u8, u8)>) -> ecu::BusHealth {
    use firmware_link::BusState as B;
    let (tec, rec) = counters.unwrap_or((0, 0));
    ecu::BusHealth {
        state: match state {
            B::ErrorActive => ecu::CanState::ErrorActive,
            B::ErrorWarning => ecu::CanState::ErrorWarning,
            B::ErrorPassive => ecu::CanState::ErrorPassive,
            B::BusOff => ecu::CanState::BusOff,
        },
        tec,
        rec,
    }
}

#[cfg(target_os = "linux")]
fn run(args: &Args) -> ExitCode {
    use firmware_link::transport::CanTx as _;
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        if let Err(e) = signal_hook::flag::register(sig, std::sync::Arc::clone(&stop)) {
            eprintln!("regen-ecu: cannot handle signal {sig}: {e}");
            return ExitCode::from(2);
        }
    }
    // The socket registers with a runtime's reactor when it opens; the loop itself waits in the
    // kernel (ppoll, recvmmsg, sendmmsg), so the runtime only has to exist.
    let rt = match tokio::runtime::Builder::new_current_thread().enable_all().build() {
        Ok(rt) => rt,
        Err(e) => {
            eprintln!("regen-ecu: cannot start the runtime: {e}");
            return ExitCode::from(2);
        }
    };
    let _guard = rt.enter();
    let (mut tx, mut rx) = match firmware_link::socketcan::open(&args.iface, &[]) {
        Ok(halves) => halves,
        Err(e) => {
            eprintln!("regen-ecu: {e}");
            return ExitCode::from(2);
        }
    };
    let mut node = EcuNode::new(args.strategy);
    eprintln!(
        "regen-ecu: {} strategy on {}, message set {}.{}, session protocol {}.{}; waiting for a session",
        args.strategy.name(),
        args.iface,
        dbc::messages::MESSAGE_SET_VERSION.0,
        dbc::messages::MESSAGE_SET_VERSION.1,
        ecu::session::PROTOCOL_VERSION.0,
        ecu::session::PROTOCOL_VERSION.1,
    );
    let outcome = serve(&mut node, &mut tx, &mut rx, &stop);
    let c = node.link_counters();
    let p = node.protocol_counters();
    let st = tx.stats();
    eprintln!(
        "regen-ecu: {} sessions ({} refused, {} ended by a silent bench); last session {} steps; sent {} frames ({} retried, {} dropped); received ok {}, lost {}, repeated {}, wrong sequence {}, wrong CRC {}, wrong length {}, unknown id {}, timeouts {}; ticks not run: {} repeated, {} out of sequence",
        p.sessions,
        p.refused,
        p.bench_lost,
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
        c.timeouts,
        p.repeated_steps,
        p.out_of_sequence_steps,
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
