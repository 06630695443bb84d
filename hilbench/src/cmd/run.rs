//! `hilbench run`: one scenario against a controller, with its evidence and an honest exit code.
//!
//! Exit codes: 0 the run completed and every verdict held (the scenario's expectations, the
//! hardware limits, and for real time the timing budget); 1 it completed and a verdict failed;
//! 2 it could not start or could not complete (bad input, the link failed, the evidence could not
//! be written, SIGTERM); 130 it was interrupted by SIGINT. A run that did not complete never
//! leaves a summary that claims a verdict.

use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;

use bench::BenchError;
use bench::evidence::{Evidence, RunHeader, Summary, write_atomic};
use bench::expect::{Source, fmt_value};
use bench::metrics::{Metric, Metrics};
use bench::port::{BuiltinVirtual, DEFAULT_BITRATE_BPS, EcuPort, calibration};
use bench::run::{RunOptions, Status, StopFlag, Tee, run};
use bench::scenario::{Scenario, StrategyName};
use bench_live::{FINAL_WAIT, LiveServer};

/// lockstep or realtime.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Mode {
    /// The plant waits for the controller every step: deterministic, as fast as it computes.
    Lockstep,
    /// Paced by the wall clock, judged on its timing.
    Realtime,
}

impl Mode {
    fn name(self) -> &'static str {
        match self {
            Mode::Lockstep => "lockstep",
            Mode::Realtime => "realtime",
        }
    }
}

/// Where the controller runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Ecu {
    /// The reference controller, in this process.
    Builtin,
    /// A board or `regen-ecu` on the bus.
    External,
}

/// The bus: `virtual`, `socketcan:IFACE` or `slcan:tcp:HOST:PORT`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Bus {
    /// The in-process virtual bus.
    Virtual,
    /// A SocketCAN interface.
    SocketCan(String),
    /// An slcan adapter over TCP (`host:port`): the emulated firmware's UART, or ser2net.
    Slcan(String),
}

impl std::str::FromStr for Bus {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "virtual" => Ok(Bus::Virtual),
            _ => match (s.strip_prefix("socketcan:"), s.strip_prefix("slcan:tcp:")) {
                (Some(i), _) if !i.is_empty() => Ok(Bus::SocketCan(i.to_string())),
                (_, Some(peer))
                    if peer.rsplit_once(':').is_some_and(|(h, p)| !h.is_empty() && p.parse::<u16>().is_ok()) =>
                {
                    Ok(Bus::Slcan(peer.to_string()))
                }
                _ => Err(format!("{s:?}: expected virtual, socketcan:IFACE or slcan:tcp:HOST:PORT")),
            },
        }
    }
}

impl std::fmt::Display for Bus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Bus::Virtual => f.write_str("virtual"),
            Bus::SocketCan(i) => write!(f, "socketcan:{i}"),
            Bus::Slcan(p) => write!(f, "slcan:tcp:{p}"),
        }
    }
}

/// Arguments.
#[derive(clap::Args, Clone)]
pub struct Args {
    /// Scenario file, or the name of a shipped scenario (`hilbench list`).
    pub scenario: PathBuf,
    /// virtual, socketcan:IFACE, or slcan:tcp:HOST:PORT (an slcan adapter over TCP: the emulated firmware).
    #[arg(long, default_value = "virtual")]
    pub bus: Bus,
    /// How the plant keeps time.
    #[arg(long, value_enum, default_value_t = Mode::Lockstep)]
    pub mode: Mode,
    /// Where the controller runs.
    #[arg(long, value_enum, default_value_t = Ecu::Builtin)]
    pub ecu: Ecu,
    /// Fitted plant parameters (`hilbench fit --out`): [plant] tables merged over the scenario's.
    #[arg(long, value_name = "FIT.toml")]
    pub plant: Option<PathBuf>,
    /// Strategy of the builtin controller (default: the scenario's).
    #[arg(long, value_parser = super::strategy_parser())]
    pub strategy: Option<StrategyName>,
    /// Loop rate (default: the scenario's, 1000 Hz unless it says otherwise).
    #[arg(long)]
    pub rate: Option<f64>,
    /// Seed (default: the scenario's).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Output directory (default: out/SCENARIO).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Skip frames.log (faster sweeps).
    #[arg(long)]
    pub no_frames: bool,
    /// Bitrate the virtual bus models (arbitration, frame times), bit/s; 0 delivers at once.
    #[arg(long, default_value_t = DEFAULT_BITRATE_BPS)]
    pub bitrate: u32,
    /// Lockstep over SocketCAN: how long a step may wait for the controller's answer, s.
    #[arg(long, default_value_t = bench::port::STEP_TIMEOUT.as_secs_f64())]
    pub step_timeout: f64,
    /// frames.log's time base, s since the Unix epoch (default: 2026-01-01T00:00:00Z in lockstep,
    /// so logs are reproducible; the wall clock at the start in real time).
    #[arg(long, value_name = "S")]
    pub log_epoch: Option<f64>,
    /// Serve a live view of the run at ADDR (default 127.0.0.1 on a free port; the URL is printed).
    #[arg(long, value_name = "ADDR", num_args = 0..=1, default_missing_value = "127.0.0.1:0")]
    pub live: Option<std::net::SocketAddr>,
    /// With --live in lockstep: simulated seconds per wall second, for watching (0: as fast as it runs).
    #[arg(long, value_name = "FACTOR", default_value_t = 1.0)]
    pub live_pace: f64,
}

/// The outcome of a run, for `run` and `sweep`.
pub struct Done {
    /// The summary written.
    pub summary: Summary,
    /// The metrics.
    pub metrics: Metrics,
    /// Exit code it means.
    pub code: u8,
}

impl Done {
    /// Completed with every verdict held.
    pub fn passed(&self) -> bool {
        self.code == 0
    }
}

/// Two significant digits: 0.18, 5.6, 560.
pub fn sig2(x: f64) -> String {
    if !(x.is_finite() && x > 0.0) {
        return format!("{x}");
    }
    let mag = x.log10().floor() as i32;
    let step = 10f64.powi(mag - 1);
    let r = (x / step).round() * step;
    let decimals = (1 - mag).max(0) as usize;
    format!("{r:.decimals$}")
}

fn open_port(args: &Args, scn: &Scenario, step_us: u64) -> Result<(Box<dyn EcuPort>, String), BenchError> {
    let lockstep = args.mode == Mode::Lockstep;
    let strategy = args.strategy.unwrap_or(scn.run.strategy).strategy();
    let cal = calibration(&scn.plant);
    match (&args.bus, args.ecu) {
        (Bus::Virtual, Ecu::External) => {
            Err(BenchError::Input("--ecu external needs a real bus: --bus socketcan:IFACE or slcan:tcp:HOST:PORT".into()))
        }
        (Bus::Virtual, Ecu::Builtin) => {
            let bitrate = (args.bitrate > 0).then_some(args.bitrate);
            Ok((Box::new(BuiltinVirtual::with_step(cal, strategy, bitrate, step_us)), "vbus0".into()))
        }
        (Bus::SocketCan(iface), ecu) => {
            open_socketcan(iface, (ecu == Ecu::Builtin).then_some((cal, strategy)), step_us, args.step_timeout, lockstep)
                .map(|p| (p, iface.clone()))
        }
        (Bus::Slcan(_), Ecu::Builtin) => Err(BenchError::Input(
            "--bus slcan: an slcan adapter is point to point, so the controller is the one behind it: use --ecu external".into(),
        )),
        (Bus::Slcan(peer), Ecu::External) => {
            let mut p = bench::port::SlcanPort::connect(peer, step_us)?;
            p.set_step_timeout(step_timeout(args.step_timeout)?);
            p.join_session(lockstep, bench::port::HEARTBEAT_TIMEOUT)?;
            Ok((Box::new(p) as Box<dyn EcuPort>, "slcan0".into()))
        }
    }
}

#[cfg(target_os = "linux")]
fn open_socketcan(
    iface: &str,
    builtin: Option<(controller::Params, controller::Strategy)>,
    step_us: u64,
    step_timeout_s: f64,
    lockstep: bool,
) -> Result<Box<dyn EcuPort>, BenchError> {
    let timeout = step_timeout(step_timeout_s)?;
    let external = builtin.is_none();
    let mut p = bench::port::SocketCanPort::open(iface, builtin, step_us)?;
    p.set_step_timeout(timeout);
    if external {
        // Both modes: every run is a session the board joins (docs/board-contract.md).
        p.join_session(lockstep, bench::port::HEARTBEAT_TIMEOUT)?;
    }
    Ok(Box::new(p))
}

#[cfg(not(target_os = "linux"))]
fn open_socketcan(
    _: &str,
    _: Option<(controller::Params, controller::Strategy)>,
    _: u64,
    _: f64,
    _: bool,
) -> Result<Box<dyn EcuPort>, BenchError> {
    Err(BenchError::Input("SocketCAN needs Linux".into()))
}

fn step_timeout(s: f64) -> Result<std::time::Duration, BenchError> {
    if !(s.is_finite() && s > 0.0 && s <= 3600.0) {
        return Err(BenchError::Input(format!("--step-timeout {s}: expected (0, 3600] s")));
    }
    Ok(std::time::Duration::from_secs_f64(s))
}

/// Runs with already-parsed arguments, writing evidence; `quiet` suppresses the report lines.
pub fn execute(args: &Args, scn: &Scenario, quiet: bool, stop: &StopFlag) -> Result<Done, BenchError> {
    execute_inner(args, scn, quiet, stop, true)
}

/// As [`execute`] but nothing is written: no folder, no frames.log, signals.csv or report, only
/// the summary and metrics in memory (a sweep's points, whose table is the product; a sweep re-runs
/// with evidence the points it keeps).
pub fn execute_unrecorded(args: &Args, scn: &Scenario, stop: &StopFlag) -> Result<Done, BenchError> {
    execute_inner(args, scn, true, stop, false)
}

/// An observer that keeps nothing.
struct Unrecorded;

impl bench::run::Observer for Unrecorded {}

fn execute_inner(args: &Args, scn: &Scenario, quiet: bool, stop: &StopFlag, record: bool) -> Result<Done, BenchError> {
    let lockstep = args.mode == Mode::Lockstep;
    let rate_hz = args.rate.unwrap_or(scn.run.rate_hz);
    let ms_per_step = 1000.0 / rate_hz;
    if !(rate_hz.is_finite() && (1.0..=10.0).contains(&ms_per_step) && ms_per_step.fract() == 0.0) {
        return Err(BenchError::Input(format!("--rate {rate_hz}: expected 1000, 500, 250, 200, 125 or 100 Hz")));
    }
    if let Some(e) = args.log_epoch
        && !(e.is_finite() && (0.0..=4.0e9).contains(&e))
    {
        return Err(BenchError::Input(format!("--log-epoch {e}: expected seconds since 1970 (0 to 4e9)")));
    }
    let seed = args.seed.unwrap_or(scn.seed);
    let strategy = args.strategy.unwrap_or(scn.run.strategy);
    let step_us = (1e6 / rate_hz).round() as u64;
    let (mut port, iface) = open_port(args, scn, step_us)?;
    let header = RunHeader {
        mode: args.mode.name().into(),
        bus: args.bus.to_string(),
        controller: match args.ecu {
            Ecu::Builtin => format!("builtin {}", strategy.name()),
            Ecu::External => "external".into(),
        },
        strategy: strategy.name().into(),
        seed,
        iface,
        rate_hz,
        log_epoch_us: bench::evidence::log_epoch_us(args.log_epoch, lockstep),
    };
    let out = args.out.clone().unwrap_or_else(|| PathBuf::from("out").join(&scn.name));
    let record_every = ((0.01 * rate_hz).round() as u64).max(1);
    let (mut evidence, cleared) = if record {
        let (e, cleared) = Evidence::create(&out, scn, &header, !args.no_frames, record_every)?;
        (Some(e), cleared)
    } else {
        (None, Vec::new())
    };
    if !quiet {
        eprintln!(
            "hilbench: {} ({}), seed {seed}, {} at {rate_hz} Hz, {}",
            scn.name,
            scn.file,
            args.mode.name(),
            port.describe()
        );
        if !cleared.is_empty() {
            eprintln!("hilbench: removed the previous run's {} from {}", cleared.join(", "), out.display());
        }
        eprintln!("hilbench: running; evidence streams to {}", out.display());
    }
    tracing::info!(scenario = %scn.name, seed, mode = args.mode.name(), rate_hz, port = %port.describe(), out = %out.display(), "run starts");
    let opts = RunOptions { lockstep, seed, rate_hz, progress: !quiet && std::io::stderr().is_terminal() };
    let mut live = match args.live {
        None => None,
        Some(addr) => {
            if !(args.live_pace.is_finite() && args.live_pace >= 0.0) {
                return Err(BenchError::Input(format!("--live-pace {}: expected a factor ≥ 0", args.live_pace)));
            }
            let (server, feed) = LiveServer::start(addr, live_meta(scn, &header, args.mode))?;
            eprintln!("hilbench: live view at {}", server.url());
            Some((server, feed.pace(lockstep.then_some(args.live_pace))))
        }
    };
    let mut unrecorded = Unrecorded;
    let observer: &mut dyn bench::run::Observer = match evidence.as_mut() {
        Some(e) => e,
        None => &mut unrecorded,
    };
    let outcome = match live.as_mut() {
        Some((_, feed)) => run(scn, &opts, port.as_mut(), &mut Tee(observer, feed), stop),
        None => run(scn, &opts, port.as_mut(), observer, stop),
    };
    let result = match outcome {
        Ok(r) => r,
        Err(e) => {
            // The run could not start: say so in the folder, with no verdict.
            let mut s = serde_json::json!({
                "schema": bench::evidence::SUMMARY_SCHEMA, "status": "error", "verdict": "none", "passed": false,
                "reason": e.to_string(), "scenario": {"name": scn.name, "file": scn.file},
            })
            .to_string();
            s.push('\n');
            if record {
                let _ = write_atomic(&out, "summary.json", s.as_bytes());
            }
            if let Some((server, _)) = live {
                server.finish(None, serde_json::json!({"verdict": "NO VERDICT", "text": e.to_string()}), FINAL_WAIT);
            }
            return Err(e);
        }
    };
    let summary = match evidence {
        Some(e) => e.finish(scn, &header, &result),
        None => Ok(Summary::of(scn, &header, &result)),
    };
    let code = match &result.status {
        Status::Completed if result.passed() => 0,
        Status::Completed => 1,
        Status::Interrupted(sig) if *sig == SIGINT => 130,
        _ => 2,
    };
    if let Some((server, feed)) = live {
        let dropped = feed.dropped();
        let verdict = live_verdict(&result, summary.as_ref().err(), &out, dropped);
        server.finish(Some(feed), verdict, FINAL_WAIT);
        if dropped > 0 && !quiet && !lockstep {
            eprintln!(
                "hilbench: the live view missed {dropped} steps (its queue was full; the run and its evidence did not)"
            );
        }
    }
    let summary = summary?;
    if !quiet {
        for o in &result.outcomes {
            eprintln!("  {} {}: {}", if o.pass { "pass" } else { "FAIL" }, o.name, o.detail);
        }
        let m = |k: Metric| result.metrics.or_nan(k);
        eprintln!(
            "hilbench: {:.1} m, regen {:.1} kJ of {:.1} kJ braking (recovery {:.3}), SOC {:.4} → {:.4}; {}× real time",
            m(Metric::DistanceM),
            m(Metric::EnergyRegenJ) / 1e3,
            m(Metric::EnergyBrakingJ) / 1e3,
            m(Metric::EnergyRecoveryRatio),
            m(Metric::SocStart),
            m(Metric::SocEnd),
            sig2(result.timing.speedup),
        );
        let t = &result.timing;
        let timing_failed = result.outcomes.iter().any(|o| o.source == Source::Timing && !o.pass);
        match t.budget {
            None => eprintln!(
                "hilbench: timing not judged (lockstep: simulated time); {} late commands in {} steps",
                t.late_commands, t.steps
            ),
            Some(_) => eprintln!(
                "hilbench: timing {}: latency p50 {} µs, p99 {} µs, max {} µs; {} overruns in {} steps; {} late commands, oldest command {} ms",
                if timing_failed { "FAIL" } else { "pass" },
                t.latency_p50_us.map_or("-".into(), |v| v.to_string()),
                t.latency_p99_us.map_or("-".into(), |v| v.to_string()),
                t.latency_max_us.map_or("-".into(), |v| v.to_string()),
                t.overruns.unwrap_or(0),
                t.steps,
                t.late_commands,
                t.max_command_age_ms.map_or("-".into(), fmt_value),
            ),
        }
        let failed = result.outcomes.iter().filter(|o| !o.pass).count();
        match &result.status {
            Status::Completed if failed == 0 => {
                eprintln!("hilbench: PASS: {} verdicts held; evidence in {}", result.outcomes.len(), out.display())
            }
            Status::Completed => eprintln!(
                "hilbench: FAIL: {failed} of {} verdicts failed; evidence in {}",
                result.outcomes.len(),
                out.display()
            ),
            s => eprintln!(
                "hilbench: NO VERDICT: the run did not complete ({}) at {:.3} s simulated: {}; evidence so far in {}",
                s.name(),
                t.sim_s,
                s.reason().unwrap_or_default(),
                out.display()
            ),
        }
    }
    Ok(Done { summary, metrics: result.metrics, code })
}

fn live_meta(scn: &Scenario, header: &RunHeader, mode: Mode) -> serde_json::Value {
    let windows: Vec<serde_json::Value> = bench::run::fault_windows(scn, scn.duration_s())
        .into_iter()
        .map(|(label, from_s, until_s)| serde_json::json!({"label": label, "from_s": from_s, "until_s": until_s}))
        .collect();
    serde_json::json!({
        "kind": "run",
        "scenario": scn.name,
        "file": scn.file,
        "mode": mode.name(),
        "bus": header.bus,
        "controller": header.controller,
        "seed": header.seed,
        "rate_hz": header.rate_hz,
        "duration_s": scn.duration_s(),
        "fault_windows": windows,
    })
}

fn live_verdict(
    result: &bench::run::RunResult,
    write_error: Option<&BenchError>,
    out: &std::path::Path,
    dropped: u64,
) -> serde_json::Value {
    let failed = result.outcomes.iter().filter(|o| !o.pass).count();
    let (verdict, text) = match (&result.status, write_error) {
        (_, Some(e)) => ("NO VERDICT", format!("the evidence could not be written: {e}")),
        (Status::Completed, None) if failed == 0 => {
            ("PASS", format!("{} verdicts held; evidence in {}", result.outcomes.len(), out.display()))
        }
        (Status::Completed, None) => {
            ("FAIL", format!("{failed} of {} verdicts failed; evidence in {}", result.outcomes.len(), out.display()))
        }
        (s, None) => {
            ("NO VERDICT", format!("the run did not complete ({}): {}", s.name(), s.reason().unwrap_or_default()))
        }
    };
    let outcomes: Vec<serde_json::Value> = result
        .outcomes
        .iter()
        .map(|o| serde_json::json!({"name": o.name, "pass": o.pass, "detail": o.detail}))
        .collect();
    serde_json::json!({
        "verdict": verdict, "text": text, "status": result.status.name(), "outcomes": outcomes,
        "live_dropped_steps": dropped,
    })
}

/// SIGINT's number.
pub const SIGINT: i32 = 2;
/// SIGTERM's number.
pub const SIGTERM: i32 = 15;

/// A stop flag that SIGINT and SIGTERM raise (the run then ends cleanly between two steps).
pub fn stop_on_signals() -> StopFlag {
    let stop = StopFlag::default();
    for sig in [SIGINT, SIGTERM] {
        if let Err(e) = signal_hook::flag::register_usize(sig, std::sync::Arc::clone(&stop.0), sig as usize) {
            eprintln!("hilbench: cannot handle signal {sig}: {e}");
        }
    }
    stop
}

/// `hilbench run`: see the module's exit codes.
pub fn main(args: &Args) -> anyhow::Result<ExitCode> {
    let resolved = bench::scenario::shipped::resolve(&args.scenario);
    let scn = match resolved.and_then(|s| match &args.plant {
        Some(p) => s.with_plant_file(p),
        None => Ok(s),
    }) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("{e}");
            eprintln!("hilbench: {}: {} problem(s); nothing was run", e.file, e.problems.len());
            return Ok(ExitCode::from(2));
        }
    };
    let stop = stop_on_signals();
    match execute(args, &scn, false, &stop) {
        Ok(d) => Ok(ExitCode::from(d.code)),
        Err(e) => {
            eprintln!("hilbench: {e}");
            Ok(ExitCode::from(2))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn speeds_print_with_two_significant_digits() {
        assert_eq!(sig2(0.18), "0.18");
        assert_eq!(sig2(0.1849), "0.18");
        assert_eq!(sig2(5.64), "5.6");
        assert_eq!(sig2(562.0), "560");
        assert_eq!(sig2(2046.0), "2000");
        assert_eq!(sig2(0.0), "0");
    }

    #[test]
    fn buses_parse() {
        assert_eq!("virtual".parse::<Bus>(), Ok(Bus::Virtual));
        assert_eq!("socketcan:vcan0".parse::<Bus>(), Ok(Bus::SocketCan("vcan0".into())));
        assert_eq!("slcan:tcp:127.0.0.1:5555".parse::<Bus>(), Ok(Bus::Slcan("127.0.0.1:5555".into())));
        assert!("slcan:tcp:127.0.0.1".parse::<Bus>().is_err());
        assert!("slcan:/dev/ttyACM0".parse::<Bus>().is_err());
        assert!("socketcan:".parse::<Bus>().is_err());
        assert!("can0".parse::<Bus>().is_err());
    }
}
