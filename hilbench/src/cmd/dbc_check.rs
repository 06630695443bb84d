//! `hilbench dbc check`: the checks the codec generator applies, on any DBC, and the bus-load
//! table of its cyclic schedule at worst-case bit stuffing.
//!
//! Problems come in two kinds. Errors mean the DBC is broken (duplicate ids, overlapping or
//! out-of-frame signals, a zero factor, no messages): exit 1 always. Lints are this project's
//! contract (units, cycle times, ranges that fit their raw bits, no multiplexing, the E2E layout,
//! bus load ≤ 50 %): printed, and exit 1 only with `--strict`, which is the default for the
//! embedded regen.dbc. Most public DBCs (opendbc's) are valid and break our lints.

use std::io::Write as _;
use std::path::PathBuf;
use std::process::ExitCode;

use dbc::model::Severity;

/// Bus load above this share fails the check (engineering practice; see docs/reference/can-and-rt.md).
const MAX_BUS_LOAD: f64 = 0.5;

/// Arguments.
#[derive(clap::Args)]
pub struct Args {
    /// DBC file (default: the project's dbc/regen.dbc, embedded in the binary).
    #[arg(long)]
    dbc: Option<PathBuf>,
    /// Bitrate for the bus-load table, bit/s.
    #[arg(long, default_value_t = 1_000_000)]
    bitrate: u32,
    /// Lints (the project's contract) fail the check too; the default without --dbc.
    #[arg(long)]
    strict: bool,
}

/// Runs the check: exit 0 valid, 1 problems found, 2 unreadable input (a missing file, or one
/// that is not a DBC at all: no check can run on it).
pub fn main(args: &Args) -> anyhow::Result<ExitCode> {
    if args.bitrate == 0 {
        anyhow::bail!("--bitrate: expected a positive number of bit/s");
    }
    let mut out = std::io::stdout().lock();
    let decoder = match super::load_dbc(args.dbc.as_deref()) {
        Ok(d) => d,
        Err(e) => {
            eprintln!("hilbench: {e}");
            return Ok(ExitCode::from(2));
        }
    };
    let db = decoder.database();
    let problems = db.problems();
    let load = db.bus_load(args.bitrate);
    writeln!(
        out,
        "{}: {} messages, VERSION \"{}\", nodes {}",
        db.file,
        db.messages.len(),
        db.version,
        db.nodes.join(" ")
    )?;
    if db.encoding != dbc::model::TextEncoding::Utf8 {
        // Not a problem: CANdb++ writes the Windows code page. Said, so a unit that reads oddly
        // can be traced to the file's encoding.
        writeln!(out, "read as {} (the file is not UTF-8)", db.encoding.name())?;
    }
    writeln!(out)?;
    writeln!(out, "bus load at {} bit/s, worst-case bit stuffing:", args.bitrate)?;
    writeln!(out, "{:<14} {:>6} {:>4} {:>9} {:>10} {:>8}", "message", "id", "dlc", "cycle ms", "bits/frame", "load %")?;
    for m in &load.messages {
        let dlc = db.message_by_name(&m.name).map_or(0, |x| x.size);
        writeln!(
            out,
            "{:<14} {:>#6x} {:>4} {:>9} {:>10} {:>8.3}",
            m.name,
            m.id,
            dlc,
            m.cycle_time_ms,
            m.frame_bits,
            m.load * 100.0 + 0.0 // + 0.0: a message without a cycle time prints 0.000, not -0.000
        )?;
    }
    writeln!(out, "{:<14} {:>6} {:>4} {:>9} {:>10} {:>8.3}", "total", "", "", "", "", load.total * 100.0 + 0.0)?;
    let strict = args.strict || args.dbc.is_none();
    writeln!(out)?;
    for p in &problems {
        let kind = match p.severity {
            Severity::Error => "error",
            Severity::Lint => "lint",
        };
        // A problem of the whole file names no message or signal: its place is the file.
        if p.place == db.file {
            writeln!(out, "{kind}: {}:{}: {}", db.file, p.line, p.text)?;
        } else {
            writeln!(out, "{kind}: {}:{p}", db.file)?;
        }
    }
    let overloaded = load.total > MAX_BUS_LOAD;
    if overloaded {
        writeln!(
            out,
            "lint: bus load {:.1} % exceeds {:.0} % at {} bit/s",
            load.total * 100.0,
            MAX_BUS_LOAD * 100.0,
            args.bitrate
        )?;
    }
    let errors = problems.iter().filter(|p| p.severity == Severity::Error).count();
    let lints = problems.len() - errors + usize::from(overloaded);
    let mode = if strict { "strict: lints fail" } else { "lints do not fail without --strict" };
    if errors > 0 || (strict && lints > 0) {
        writeln!(out, "{errors} error(s), {lints} lint(s) ({mode})")?;
        Ok(ExitCode::from(1))
    } else if lints > 0 {
        writeln!(out, "ok: no errors; {lints} lint(s) ({mode}), bus load {:.1} %", load.total * 100.0 + 0.0)?;
        Ok(ExitCode::SUCCESS)
    } else {
        writeln!(out, "ok: no problems, bus load {:.1} % (limit {:.0} %)", load.total * 100.0, MAX_BUS_LOAD * 100.0)?;
        Ok(ExitCode::SUCCESS)
    }
}
