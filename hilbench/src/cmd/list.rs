//! `hilbench list`: the shipped scenarios (compiled into the binary, so from any folder), or the
//! scenario files of a folder (`--dir`), a line each.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use bench::scenario::Scenario;

/// Arguments.
#[derive(clap::Args)]
pub struct Args {
    /// List the scenario files of this folder instead of the shipped ones.
    #[arg(long)]
    dir: Option<PathBuf>,
}

/// Lists `dir/*.toml`: name, file, description; a broken file is listed with its error.
pub fn main(args: &Args) -> anyhow::Result<ExitCode> {
    // A closed pipe (`hilbench list | head`) ends the listing, never in a panic.
    let mut out = std::io::stdout().lock();
    let Some(dir) = &args.dir else {
        let mut bad = 0;
        for name in bench::scenario::shipped::names() {
            let line = match bench::scenario::shipped::load(name) {
                Some(Ok(s)) => format!("{:<28} {}", s.name, s.description),
                Some(Err(e)) => {
                    bad += 1;
                    format!("{name:<28} INVALID: {e}")
                }
                None => continue,
            };
            if writeln!(out, "{line}").is_err() {
                break;
            }
        }
        return Ok(if bad == 0 { ExitCode::SUCCESS } else { ExitCode::from(2) });
    };
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(|e| anyhow::anyhow!("{}: {e}", dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    files.sort();
    let mut bad = 0;
    for f in &files {
        let line = match Scenario::load(f) {
            Ok(s) => format!("{:<28} {:<40} {}", s.name, display(f), s.description),
            Err(e) => {
                bad += 1;
                format!("{:<28} {:<40} INVALID: {e}", "-", display(f))
            }
        };
        if writeln!(out, "{line}").is_err() {
            break;
        }
    }
    Ok(if bad == 0 { ExitCode::SUCCESS } else { ExitCode::from(2) })
}

fn display(p: &Path) -> String {
    p.display().to_string()
}
