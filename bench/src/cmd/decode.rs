//! `hilbench decode`: a candump `-L` log as JSON lines, decoded with any DBC.
//!
//! One object per frame on stdout; a malformed line is reported on stderr with its line number and
//! skipped, so one bad line never loses the rest of a capture.

use std::io::{BufRead, BufWriter, Write};
use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use dbc::candump;
use serde_json::{Map, Value, json};

/// Arguments.
#[derive(clap::Args)]
pub struct Args {
    /// DBC file (default: the embedded dbc/regen.dbc).
    #[arg(long)]
    dbc: Option<PathBuf>,
    /// candump -L log file ("-" for standard input).
    log: PathBuf,
}

fn hex(data: &[u8]) -> String {
    data.iter().map(|b| format!("{b:02X}")).collect()
}

fn number(v: f64) -> Value {
    serde_json::Number::from_f64(v).map_or(Value::Null, Value::Number)
}

/// Decodes the log; exit 0 (malformed lines are reported, not fatal), 2 if the DBC or the log
/// cannot be read.
pub fn run(args: &Args) -> anyhow::Result<ExitCode> {
    let decoder = match super::load_dbc(args.dbc.as_deref()) {
        Ok(d) => d,
        Err(e) => {
            eprintln!("hilbench: {e}");
            return Ok(ExitCode::from(2));
        }
    };
    let name = args.log.display().to_string();
    let reader: Box<dyn BufRead> = if name == "-" {
        Box::new(std::io::stdin().lock())
    } else {
        match std::fs::File::open(&args.log) {
            Ok(f) => Box::new(std::io::BufReader::new(f)),
            Err(e) => {
                eprintln!("hilbench: {name}: cannot open: {e}");
                return Ok(ExitCode::from(2));
            }
        }
    };
    let stdout = std::io::stdout();
    let mut out = BufWriter::new(stdout.lock());
    for (i, line) in reader.lines().enumerate() {
        let line = line.with_context(|| format!("{name}: reading line {}", i + 1))?;
        if line.trim().is_empty() {
            continue;
        }
        let frame = match candump::parse_line(&line) {
            Ok(f) => f,
            Err(e) => {
                eprintln!("{name}:{}: skipped: {e}", i + 1);
                continue;
            }
        };
        let mut obj = Map::new();
        obj.insert("t".into(), number(frame.time_s));
        obj.insert("iface".into(), json!(frame.iface));
        obj.insert("id".into(), json!(frame.id));
        match decoder.decode(frame.id, frame.extended, &frame.data) {
            Ok(d) if !frame.remote => {
                obj.insert("message".into(), json!(d.message.name));
                let mut signals = Map::new();
                let mut labels = Map::new();
                for s in &d.signals {
                    signals.insert(s.name.to_string(), number(s.value));
                    if let Some(l) = s.label {
                        labels.insert(s.name.to_string(), json!(l));
                    }
                }
                obj.insert("signals".into(), Value::Object(signals));
                if !labels.is_empty() {
                    obj.insert("labels".into(), Value::Object(labels));
                }
            }
            Ok(_) | Err(dbc::runtime::DecodeError::UnknownId { .. }) => {
                obj.insert("message".into(), Value::Null);
                obj.insert("data".into(), json!(hex(&frame.data)));
                if frame.remote {
                    obj.insert("remote".into(), json!(true));
                }
            }
            Err(e) => {
                eprintln!("{name}:{}: {e}", i + 1);
                obj.insert(
                    "message".into(),
                    decoder.message(frame.id, frame.extended).map_or(Value::Null, |m| json!(m.name)),
                );
                obj.insert("data".into(), json!(hex(&frame.data)));
                obj.insert("error".into(), json!(e.to_string()));
            }
        }
        if frame.extended {
            obj.insert("extended".into(), json!(true));
        }
        serde_json::to_writer(&mut out, &Value::Object(obj))?;
        out.write_all(b"\n")?;
    }
    out.flush()?;
    Ok(ExitCode::SUCCESS)
}
