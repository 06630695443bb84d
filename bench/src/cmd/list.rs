//! `hilbench list`: the shipped scenarios, a line each.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use bench::scenario::Scenario;

/// Arguments.
#[derive(clap::Args)]
pub struct Args {
    /// Directory of scenarios.
    #[arg(long, default_value = "scenarios")]
    dir: PathBuf,
}

/// Lists `dir/*.toml`: name, file, description; a broken file is listed with its error.
pub fn main(args: &Args) -> anyhow::Result<ExitCode> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(&args.dir)
        .map_err(|e| anyhow::anyhow!("{}: {e}", args.dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    files.sort();
    let mut bad = 0;
    for f in &files {
        match Scenario::load(f) {
            Ok(s) => println!("{:<28} {:<40} {}", s.name, display(f), s.description),
            Err(e) => {
                bad += 1;
                println!("{:<28} {:<40} INVALID: {e}", "-", display(f));
            }
        }
    }
    Ok(if bad == 0 { ExitCode::SUCCESS } else { ExitCode::from(2) })
}

fn display(p: &Path) -> String {
    p.display().to_string()
}
