//! `hilbench run`: one scenario against a controller, with its evidence.

use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;

use hilbench::port::{BuiltinVirtual, EcuPort};
use hilbench::run::{RunOptions, run};
use hilbench::scenario::Scenario;
use hilbench::{BenchError, evidence};
use regen_controller::Strategy;

/// Arguments.
#[derive(clap::Args, Clone)]
pub struct Args {
    /// Scenario file.
    pub scenario: PathBuf,
    /// virtual, or socketcan:IFACE.
    #[arg(long, default_value = "virtual")]
    pub bus: String,
    /// lockstep or realtime.
    #[arg(long, default_value = "lockstep")]
    pub mode: String,
    /// builtin, builtin:STRATEGY, or external (a board or regen-ecu on the bus).
    #[arg(long, default_value = "builtin")]
    pub ecu: String,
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
}

/// The outcome of a run, for `run` and `sweep`.
pub struct Done {
    /// The summary written.
    pub summary: serde_json::Value,
    /// All expectations held.
    pub passed: bool,
}

/// Runs with already-parsed arguments, writing evidence; `quiet` suppresses the report lines.
pub fn execute(args: &Args, scn: &Scenario, quiet: bool) -> Result<Done, BenchError> {
    let lockstep = match args.mode.as_str() {
        "lockstep" => true,
        "realtime" => false,
        m => return Err(BenchError::Input(format!("--mode {m:?}: expected lockstep or realtime"))),
    };
    let strategy_name = match args.ecu.as_str() {
        "builtin" | "external" => scn.run.strategy.as_str(),
        e => e
            .strip_prefix("builtin:")
            .ok_or_else(|| BenchError::Input(format!("--ecu {e:?}: expected builtin, builtin:STRATEGY or external")))?,
    };
    let strategy = Strategy::from_name(strategy_name).ok_or_else(|| {
        let names: Vec<&str> = Strategy::ALL.iter().map(|s| s.name()).collect();
        BenchError::Input(format!("--ecu: unknown strategy {strategy_name:?}: expected one of {}", names.join(", ")))
    })?;
    let external = args.ecu == "external";
    let rate_hz = args.rate.unwrap_or(scn.run.rate_hz);
    let ms_per_step = 1000.0 / rate_hz;
    if !(1.0..=10.0).contains(&ms_per_step) || ms_per_step.fract() != 0.0 {
        return Err(BenchError::Input(format!("--rate {rate_hz}: expected 1000, 500, 250, 200, 125 or 100 Hz")));
    }
    let seed = args.seed.unwrap_or(scn.seed);
    let (mut port, iface): (Box<dyn EcuPort>, String) = match args.bus.as_str() {
        "virtual" => {
            if external {
                return Err(BenchError::Input("--ecu external needs a real bus: --bus socketcan:IFACE".into()));
            }
            (Box::new(BuiltinVirtual::new(strategy)), "vbus0".into())
        }
        b => match b.strip_prefix("socketcan:") {
            Some(iface) if !iface.is_empty() => {
                (open_socketcan(iface, (!external).then_some(strategy), lockstep)?, iface.to_string())
            }
            _ => return Err(BenchError::Input(format!("--bus {b:?}: expected virtual or socketcan:IFACE"))),
        },
    };
    let opts = RunOptions {
        lockstep,
        seed,
        rate_hz,
        record_frames: !args.no_frames,
        iface,
        progress: !quiet && std::io::stderr().is_terminal(),
    };
    if !quiet {
        eprintln!(
            "hilbench: {} ({}), seed {seed}, {} at {rate_hz} Hz, {}",
            scn.name,
            scn.file,
            args.mode,
            port.describe()
        );
    }
    let result = run(scn, &opts, port.as_mut())?;
    let out = args.out.clone().unwrap_or_else(|| PathBuf::from("out").join(&scn.name));
    let summary = evidence::write_all(&out, scn, seed, &args.mode, &result)?;
    if !quiet {
        for o in &result.outcomes {
            eprintln!("  {} {}: {}", if o.pass { "pass" } else { "FAIL" }, o.name, o.detail);
        }
        let m = |k: &str| result.metrics.get(k).copied().flatten().unwrap_or(f64::NAN);
        eprintln!(
            "hilbench: {:.1} m, regen {:.1} kJ of {:.1} kJ braking (recovery {:.3}), SOC {:.4} → {:.4}; {:.0}× real time; evidence in {}",
            m("distance_m"),
            m("energy.regen_j") / 1e3,
            m("energy.braking_j") / 1e3,
            m("energy.recovery_ratio"),
            m("soc.start"),
            m("soc.end"),
            result.timing.speedup,
            out.display()
        );
        if let Some(a) = &result.aborted {
            eprintln!("hilbench: run aborted: {a}");
        }
    }
    if let Some(a) = &result.aborted {
        return Err(BenchError::Link(format!("{}: run could not complete: {a}", scn.name)));
    }
    Ok(Done { passed: result.passed(), summary })
}

#[cfg(target_os = "linux")]
fn open_socketcan(iface: &str, builtin: Option<Strategy>, lockstep: bool) -> Result<Box<dyn EcuPort>, BenchError> {
    let mut p = hilbench::port::SocketCanPort::open(iface, builtin)?;
    if builtin.is_none() && !lockstep {
        p.wait_heartbeat(hilbench::port::HEARTBEAT_TIMEOUT)?;
    }
    Ok(Box::new(p))
}

#[cfg(not(target_os = "linux"))]
fn open_socketcan(_: &str, _: Option<Strategy>, _: bool) -> Result<Box<dyn EcuPort>, BenchError> {
    Err(BenchError::Input("SocketCAN needs Linux".into()))
}

/// `hilbench run`: exit 0 every expectation held, 1 one failed, 2 bad input or no completion.
pub fn main(args: &Args) -> anyhow::Result<ExitCode> {
    let scn = match Scenario::load(&args.scenario) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("hilbench: {e}");
            return Ok(ExitCode::from(2));
        }
    };
    match execute(args, &scn, false) {
        Ok(d) if d.passed => Ok(ExitCode::SUCCESS),
        Ok(_) => Ok(ExitCode::from(1)),
        Err(e) => {
            eprintln!("hilbench: {e}");
            Ok(ExitCode::from(2))
        }
    }
}
