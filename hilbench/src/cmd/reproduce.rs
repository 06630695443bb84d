//! `hilbench reproduce [--out DIR] [--quick]`: the paper's and the report's results beside ours.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use bench_reproduce::{Agreement, markdown, reproduce};

/// Arguments.
#[derive(clap::Args)]
pub struct Args {
    /// Output directory.
    #[arg(long, default_value = "out/reproduction")]
    out: PathBuf,
    /// Shorter grids and ECE-15 only (what CI runs).
    #[arg(long)]
    quick: bool,
}

/// Exit 0 when every row's check holds and could fail, 1 when one does not, 2 when something could not run.
pub fn main(args: &Args) -> anyhow::Result<ExitCode> {
    let started = std::time::Instant::now();
    let mut progress =
        |section: &str| eprintln!("hilbench: reproduce: [{:5.1} s] {section}", started.elapsed().as_secs_f64());
    let (rows, figures) = match reproduce(args.quick, &mut progress) {
        Ok(x) => x,
        Err(e) => {
            eprintln!("hilbench: reproduce: {e}");
            return Ok(ExitCode::from(2));
        }
    };
    std::fs::create_dir_all(&args.out).with_context(|| format!("{}", args.out.display()))?;
    std::fs::write(args.out.join("reproduction.md"), markdown(&rows, args.quick))?;
    std::fs::write(args.out.join("reproduction.json"), serde_json::to_string_pretty(&rows)? + "\n")?;
    let mut png_missing = None;
    for f in &figures {
        let svg = args.out.join(format!("{}.svg", f.name));
        std::fs::write(&svg, &f.svg)?;
        // Rasterised in-process (resvg): no external program, no system fonts.
        match bench_reproduce::png::svg_to_png(&f.svg, 900) {
            Ok(png) => std::fs::write(args.out.join(format!("{}.png", f.name)), png)?,
            Err(e) => png_missing = Some(format!("{}: {e}", f.name)),
        }
    }
    if let Some(why) = &png_missing {
        eprintln!("hilbench: reproduce: PNG figures not written: {why}");
    }
    let failed: Vec<_> = rows.iter().filter(|r| !r.holds || !r.sensitive).collect();
    for r in &rows {
        eprintln!(
            "  {} {:<44} ours {:>12.4} {:<5} {}{}",
            match (r.holds, r.sensitive) {
                (true, true) => "ok  ",
                (false, _) => "FAIL",
                (true, false) => "WEAK",
            },
            r.id,
            r.ours,
            r.unit,
            r.agreement.as_str(),
            if r.broken_limits.is_empty() { "" } else { " (on a run that broke a hardware limit)" }
        );
    }
    let count = |a: Agreement| rows.iter().filter(|r| r.agreement == a).count();
    println!(
        "{} rows ({} agree with a printed value, {} with a stated trend, {} self-consistency checks with no paper value, {} differ with a stated reason; {} built on a run that broke a hardware limit, and say so), {} figures; {} check(s) failed or cannot fail; {}",
        rows.len(),
        count(Agreement::PrintedValue),
        count(Agreement::StatedTrend),
        count(Agreement::SelfCheck),
        count(Agreement::Differs),
        rows.iter().filter(|r| !r.broken_limits.is_empty()).count(),
        figures.len(),
        failed.len(),
        args.out.join("reproduction.md").display()
    );
    Ok(if failed.is_empty() && png_missing.is_none() {
        ExitCode::SUCCESS
    } else if failed.is_empty() {
        ExitCode::from(2)
    } else {
        ExitCode::from(1)
    })
}
