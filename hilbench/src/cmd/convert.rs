//! `hilbench convert LOG --to asc|blf [--out FILE]`: a candump `-L` log (frames.log) as Vector ASC
//! or BLF, for CANoe and CANalyzer. A malformed line is reported with its number and skipped.
//! Exit 0 written, 2 unreadable input or an unwritable output.

use std::io::{BufWriter, Write};
use std::path::PathBuf;
use std::process::ExitCode;

/// Target format.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum To {
    /// Vector ASC (text).
    Asc,
    /// Vector BLF (binary logging format).
    Blf,
}

/// Arguments.
#[derive(clap::Args)]
pub struct Args {
    /// candump -L log file.
    log: PathBuf,
    /// Output format.
    #[arg(long, value_enum)]
    to: To,
    /// Output file (default: the log's name with .asc or .blf).
    #[arg(long)]
    out: Option<PathBuf>,
}

/// Converts; see the module's exit codes.
pub fn main(args: &Args) -> anyhow::Result<ExitCode> {
    let name = args.log.display().to_string();
    let file = match std::fs::File::open(&args.log) {
        Ok(f) => f,
        Err(e) => {
            eprintln!("hilbench: {name}: cannot open: {e}");
            return Ok(ExitCode::from(2));
        }
    };
    let mut frames = Vec::new();
    for item in super::log_frames(std::io::BufReader::new(file), &name) {
        match item {
            Ok((_, f)) => frames.push(f),
            Err(e) => {
                eprintln!("hilbench: {e}");
                return Ok(ExitCode::from(2));
            }
        }
    }
    let ext = match args.to {
        To::Asc => "asc",
        To::Blf => "blf",
    };
    let out_path = args.out.clone().unwrap_or_else(|| args.log.with_extension(ext));
    let written = std::fs::File::create(&out_path).and_then(|f| {
        let mut w = BufWriter::new(f);
        match args.to {
            To::Asc => bench::convert::write_asc(&mut w, &frames)?,
            To::Blf => bench::convert::write_blf(&mut w, &frames)?,
        }
        w.flush()
    });
    match written {
        Ok(()) => {
            eprintln!("hilbench: {} frames from {name} written to {}", frames.len(), out_path.display());
            Ok(ExitCode::SUCCESS)
        }
        Err(e) => {
            eprintln!("hilbench: {}: cannot write: {e}", out_path.display());
            let _ = std::fs::remove_file(&out_path);
            Ok(ExitCode::from(2))
        }
    }
}
