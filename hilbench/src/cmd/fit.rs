//! `hilbench fit`: the plant's parameters from a recorded run, written as `[plant]` tables and a
//! report (`bench_fit` has the models).
//!
//! Exit codes: 0 fitted; 2 unreadable input, a missing quantity, or data that do not excite what
//! was asked for (the error says what is missing; nothing is written).

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::Context as _;
use bench_fit::{self as fit, What, data::ColumnMap, data::Dataset};
use plant::PlantParams;

/// Arguments.
#[derive(clap::Args)]
pub struct Args {
    /// A candump -L log (the bench's frames.log, or a rig's), or a CSV (`.csv`) with a header.
    pub log: PathBuf,
    /// What to fit.
    #[arg(long, value_enum, default_value_t = What::All)]
    pub what: What,
    /// The DBC to decode the log with (default: the embedded regen.dbc).
    #[arg(long)]
    pub dbc: Option<PathBuf>,
    /// Column map: `quantity = "Message.Signal"` (or a CSV column), `{ source, scale, offset }`.
    #[arg(long, value_name = "MAP")]
    pub columns: Option<PathBuf>,
    /// Starting parameters: any TOML with [plant] tables (a scenario, an earlier fit); default
    /// the paper's vehicle. Mass, radius, inertias and frontal area are taken from here.
    #[arg(long)]
    pub prior: Option<PathBuf>,
    /// Share of the log, at its end, kept out of the fit and re-simulated to validate it.
    #[arg(long, default_value_t = 0.25)]
    pub holdout: f64,
    /// Where to write the fitted [plant] tables; FIT.json and FIT.html go beside it.
    #[arg(long)]
    pub out: PathBuf,
}

fn read(path: &Path) -> anyhow::Result<String> {
    std::fs::read_to_string(path).with_context(|| format!("{}: cannot read", path.display()))
}

/// `hilbench fit`.
pub fn main(args: &Args) -> anyhow::Result<ExitCode> {
    if !(0.0..=0.9).contains(&args.holdout) {
        anyhow::bail!("--holdout {}: expected 0 to 0.9", args.holdout);
    }
    let prior = match &args.prior {
        Some(p) => fit::merge_plant(&PlantParams::default(), &read(p)?, &p.display().to_string())?,
        None => PlantParams::default(),
    };
    let map = match &args.columns {
        Some(p) => Some(ColumnMap::from_toml(&read(p)?, &p.display().to_string())?),
        None => None,
    };
    let decoder = super::load_dbc(args.dbc.as_deref())?;
    let started = std::time::Instant::now();
    let ds = Dataset::read(&args.log, &decoder, map.as_ref())?;
    let report = fit::fit(&ds, args.what, &prior, args.holdout)?;
    let elapsed = started.elapsed().as_secs_f64();
    let toml = report.plant_toml()?;
    std::fs::write(&args.out, toml).with_context(|| format!("{}: cannot write", args.out.display()))?;
    let json = args.out.with_extension("json");
    let html = args.out.with_extension("html");
    std::fs::write(&json, fit::report::json(&report)).with_context(|| format!("{}: cannot write", json.display()))?;
    std::fs::write(&html, fit::report::html(&report)).with_context(|| format!("{}: cannot write", html.display()))?;
    let span = ds.time_s.last().copied().unwrap_or(0.0) - ds.time_s.first().copied().unwrap_or(0.0);
    println!("hilbench: {} rows ({span:.1} s of log), fitted on {} in {elapsed:.2} s", report.rows, report.fit_rows);
    for m in &report.models {
        println!(
            "  {}: {} rows, residual RMS {:.4} {}, condition {:.1e}",
            m.model, m.rows, m.residual_rms, m.residual_unit, m.condition
        );
        for e in m.estimates.iter().filter(|e| !e.name.contains(' ')) {
            // A combination the data observe (written: false) is printed as well: where only it is
            // observable, the parameters written are its split, and the notes say how.
            let tag = if e.written { "" } else { "  [observed; not a parameter]" };
            println!("    {} = {:.6} ± {:.2e} (prior {:.6}){tag}", e.name, e.value, e.ci95, e.prior);
        }
        for n in &m.notes {
            println!("    note: {n}");
        }
        let cells = m.estimates.iter().filter(|e| e.name.contains(' ')).count();
        if cells > 0 {
            println!("    {cells} cell-table nodes corrected (see the report)");
        }
    }
    for s in &report.skipped {
        println!("  skipped {s}");
    }
    match (&report.validation, &report.validation_skipped) {
        (Some(v), _) => println!(
            "  held out {:.1}–{:.1} s: speed RMS {:.3} km/h (prior {:.3}), pack current RMS {:.2} A (prior {:.2})",
            v.from_s, v.to_s, v.speed_rms_kph, v.speed_rms_kph_prior, v.pack_current_rms_a, v.pack_current_rms_a_prior
        ),
        (None, Some(why)) => println!("  no held-out validation: {why}"),
        (None, None) => {}
    }
    println!("hilbench: wrote {}, {}, {}", args.out.display(), json.display(), html.display());
    Ok(ExitCode::SUCCESS)
}
