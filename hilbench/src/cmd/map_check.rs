//! `hilbench map check MAP`: a bus map read against its DBC before any run (issue 33).
//!
//! It prints what the map makes of the bus (the controller, the simulated nodes, what the bench
//! sends and takes, the rest of the bus, the controller's signals nothing maps, the bus load) and
//! every problem with its file, line and field. Errors (the map cannot work) exit 1; warnings
//! (values that saturate, a schedule the step grid delays, a signal the controller reads that
//! nothing fills) are printed and exit 0 unless `--strict`. A map, TOML or DBC that cannot be
//! read exits 2.

use std::io::Write as _;
use std::path::PathBuf;
use std::process::ExitCode;

use bench::busmap::{self, CheckOptions, Severity};

/// Arguments.
#[derive(clap::Args)]
pub struct Args {
    /// The bus map (TOML; its `dbc` path is relative to it).
    map: PathBuf,
    /// The run's step rate, Hz (cycles the step grid cannot keep are reported).
    #[arg(long, default_value_t = 1000.0)]
    rate_hz: f64,
    /// The bus's bit rate, bit/s (bus load).
    #[arg(long, default_value_t = 1_000_000)]
    bitrate: u32,
    /// Warnings fail the check too.
    #[arg(long)]
    strict: bool,
}

/// Runs the check: exit 0 usable, 1 problems, 2 unreadable input.
pub fn main(args: &Args) -> anyhow::Result<ExitCode> {
    if !(args.rate_hz.is_finite() && args.rate_hz > 0.0 && args.rate_hz <= 10_000.0) {
        anyhow::bail!("--rate-hz {}: expected a rate within (0, 10000] Hz", args.rate_hz);
    }
    if args.bitrate == 0 {
        anyhow::bail!("--bitrate: expected a positive number of bit/s");
    }
    let opts = CheckOptions { rate_hz: args.rate_hz, bitrate_bps: args.bitrate, ..CheckOptions::default() };
    let report = match busmap::check(&args.map, &opts) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("hilbench: {e}");
            return Ok(ExitCode::from(2));
        }
    };
    let file = args.map.display().to_string();
    let mut out = std::io::stdout().lock();
    if let Some(m) = &report.map {
        writeln!(
            out,
            "{file}: controller {} on {} ({} messages); the bench simulates {}",
            m.controller,
            m.dbc.file,
            m.dbc.messages.len(),
            m.simulated.join(" ")
        )?;
        writeln!(out)?;
        writeln!(out, "the bench sends ({} signals):", m.send.len())?;
        for r in &m.send {
            writeln!(out, "  {:<40} <- {}", format!("{}.{}", r.message, r.signal), describe(r))?;
        }
        writeln!(out, "the bench takes ({} signals):", m.receive.len())?;
        for r in &m.receive {
            writeln!(out, "  {:<40} -> {}", format!("{}.{}", r.message, r.signal), describe(r))?;
        }
        writeln!(
            out,
            "protected: {}",
            if m.protection.is_empty() {
                "none".into()
            } else {
                m.protection.keys().cloned().collect::<Vec<_>>().join(" ")
            }
        )?;
        match m.lockstep_tick {
            Some(id) => writeln!(out, "lockstep: the tick on {}", id_text(id))?,
            None => writeln!(out, "lockstep: no tick placed (real time only)")?,
        }
    }
    if !report.restbus.is_empty() {
        writeln!(
            out,
            "the rest of the bus (no signal mapped; sent on their cycles with their start values): {}",
            report.restbus.join(" ")
        )?;
    }
    if !report.unmapped_received.is_empty() {
        writeln!(out, "the controller's signals no rule takes (decoded only): {}", report.unmapped_received.join(" "))?;
    }
    writeln!(out, "bus load {:.1} % at {} bit/s", report.bus_load * 100.0, args.bitrate)?;
    writeln!(out)?;
    for p in &report.problems {
        let kind = match p.severity {
            Severity::Error => "error",
            Severity::Warning => "warning",
        };
        let at = p.line.map_or_else(|| file.clone(), |l| format!("{file}:{l}"));
        if p.field.is_empty() || p.message.contains(&format!("({})", p.field)) {
            writeln!(out, "{kind}: {at}: {}", p.message)?;
        } else {
            writeln!(out, "{kind}: {at}: {}: {}", p.field, p.message)?;
        }
    }
    let (errors, warnings) = (report.errors(), report.warnings());
    if errors > 0 || (args.strict && warnings > 0) {
        writeln!(out, "{errors} error(s), {warnings} warning(s)")?;
        Ok(ExitCode::from(1))
    } else if warnings > 0 {
        writeln!(out, "ok: no errors; {warnings} warning(s)")?;
        Ok(ExitCode::SUCCESS)
    } else {
        writeln!(out, "ok: no problems")?;
        Ok(ExitCode::SUCCESS)
    }
}

fn describe(r: &busmap::Rule) -> String {
    let mut s = r.quantity.name.to_string();
    if r.sign < 0.0 {
        s.push_str(" (negated)");
    }
    match r.bridge {
        busmap::Bridge::None => {}
        busmap::Bridge::WheelRadius(m) => s.push_str(&format!(" (times the wheel radius, {m} m)")),
        busmap::Bridge::TorquePerBar(k) => s.push_str(&format!(" ({k} N·m per bar)")),
    }
    if !r.states.is_empty() {
        let st: Vec<String> = r.states.iter().map(|(n, v)| format!("{n} = {v}")).collect();
        s.push_str(&format!(" [{}]", st.join(", ")));
    }
    s
}

fn id_text(id: firmware_link::frame::Id) -> String {
    match id {
        firmware_link::frame::Id::Standard(s) => format!("{:#05x}", s.as_raw()),
        firmware_link::frame::Id::Extended(e) => format!("{:#010x} (extended)", e.as_raw()),
    }
}
