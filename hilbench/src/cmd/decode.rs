//! `hilbench decode`: a candump `-L` log (with or without `-x`'s R/T) decoded with any DBC, as
//! JSON lines or as a table people read (`--format table`, like `cantools decode`).
//!
//! One object (or block) per frame on stdout. A malformed line, one that is not UTF-8, or one
//! longer than any candump line is reported on stderr with its line number and skipped, so one bad
//! line never loses the rest of a capture; lines are read in bounded memory whatever their length. Error frames are reported as error frames, remote frames as remote frames. Only the
//! active branch of a multiplexed message is decoded; unsigned 64-bit signals stay unsigned;
//! integer values print as integers.

use std::io::{BufRead, BufWriter, Write};
use std::path::PathBuf;
use std::process::ExitCode;

use dbc::candump;
use serde_json::{Map, Value, json};

/// Arguments.
#[derive(clap::Args)]
pub struct Args {
    /// DBC file (default: the embedded dbc/regen.dbc).
    #[arg(long)]
    dbc: Option<PathBuf>,
    /// Output: one JSON object per line, or a table.
    #[arg(long, value_enum, default_value_t = Format::Json)]
    format: Format,
    /// candump -L log file ("-" for standard input).
    log: PathBuf,
}

/// Output format.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
enum Format {
    /// JSON lines.
    Json,
    /// A human-readable table, like `cantools decode`.
    Table,
}

fn id_text(id: u32, extended: bool) -> String {
    if extended { format!("0x{id:08X}") } else { format!("0x{id:03X}") }
}

/// An integer-valued number as an integer (5, not 5.0).
fn value_text(v: f64) -> String {
    if v.fract() == 0.0 && v.abs() < 9.0e15 { format!("{v:.0}") } else { format!("{v}") }
}

fn hex(data: &[u8]) -> String {
    data.iter().map(|b| format!("{b:02X}")).collect()
}

fn number(v: f64) -> Value {
    if v.fract() == 0.0 && v.abs() < 9.0e15 {
        return json!(v as i64);
    }
    if v.fract() == 0.0 && v >= 9.0e15 && v <= u64::MAX as f64 {
        return json!(v as u64);
    }
    serde_json::Number::from_f64(v).map_or(Value::Null, Value::Number)
}

/// Why decoding stopped early.
enum Stop {
    /// The log could not be read.
    Read(std::io::Error),
    /// Standard output could not be written.
    Write(std::io::Error),
}

impl From<std::io::Error> for Stop {
    fn from(e: std::io::Error) -> Self {
        Stop::Write(e)
    }
}

impl From<serde_json::Error> for Stop {
    fn from(e: serde_json::Error) -> Self {
        Stop::Write(e.into())
    }
}

/// Decodes the log; exit 0 (malformed lines are reported, not fatal, and a closed standard output
/// — `hilbench decode LOG | head` — ends the decoding quietly, as other Unix tools do), 2 if the
/// DBC or the log cannot be read or standard output fails otherwise.
pub fn main(args: &Args) -> anyhow::Result<ExitCode> {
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
    let result = decode(args, &decoder, reader, &name, &mut out).and_then(|()| out.flush().map_err(Stop::Write));
    match result {
        Ok(()) => Ok(ExitCode::SUCCESS),
        Err(Stop::Write(e)) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(ExitCode::SUCCESS),
        Err(Stop::Write(e)) => {
            eprintln!("hilbench: standard output: cannot write: {e}");
            Ok(ExitCode::from(2))
        }
        Err(Stop::Read(e)) => {
            eprintln!("hilbench: {e}");
            Ok(ExitCode::from(2))
        }
    }
}

fn decode(
    args: &Args,
    decoder: &dbc::runtime::Decoder,
    reader: Box<dyn BufRead>,
    name: &str,
    out: &mut impl Write,
) -> Result<(), Stop> {
    for item in super::log_frames(reader, name) {
        let (line_no, frame) = item.map_err(Stop::Read)?;
        if args.format == Format::Table {
            table(out, decoder, &frame, name, line_no)?;
            continue;
        }
        let mut obj = Map::new();
        obj.insert("t".into(), serde_json::Number::from_f64(frame.time_s).map_or(Value::Null, Value::Number));
        obj.insert("iface".into(), json!(frame.iface));
        obj.insert("id".into(), json!(frame.id));
        obj.insert("id_hex".into(), json!(id_text(frame.id, frame.extended)));
        if frame.error {
            obj.insert("error_frame".into(), json!(true));
            obj.insert("message".into(), Value::Null);
            obj.insert("data".into(), json!(hex(&frame.data)));
            serde_json::to_writer(&mut *out, &Value::Object(obj))?;
            out.write_all(b"\n")?;
            continue;
        }
        match decoder.decode_raw(frame.id, frame.extended, &frame.data) {
            Ok(d) if !frame.remote => {
                obj.insert("message".into(), json!(d.message.name));
                let mut signals = Map::new();
                let mut labels = Map::new();
                let mut units = Map::new();
                for s in &d.signals {
                    signals.insert(s.name.to_string(), number(s.value));
                    if let Some(l) = s.label {
                        labels.insert(s.name.to_string(), json!(l));
                    }
                    if let Some(u) = unit_of(d.message, s.name) {
                        units.insert(s.name.to_string(), json!(u));
                    }
                }
                obj.insert("signals".into(), Value::Object(signals));
                if !labels.is_empty() {
                    obj.insert("labels".into(), Value::Object(labels));
                }
                if !units.is_empty() {
                    obj.insert("units".into(), Value::Object(units));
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
                eprintln!("{name}:{line_no}: {e}");
                obj.insert(
                    "message".into(),
                    frame.can_id().and_then(|id| decoder.message(id)).map_or(Value::Null, |m| json!(m.name)),
                );
                obj.insert("data".into(), json!(hex(&frame.data)));
                obj.insert("error".into(), json!(e.to_string()));
            }
        }
        if frame.extended {
            obj.insert("extended".into(), json!(true));
        }
        serde_json::to_writer(&mut *out, &Value::Object(obj))?;
        out.write_all(b"\n")?;
    }
    Ok(())
}

/// A signal's unit, if it has one that says something ("" and "-" do not).
fn unit_of<'a>(m: &'a dbc::model::Message, signal: &str) -> Option<&'a str> {
    m.signals.iter().find(|s| s.name == signal).map(|s| s.unit.as_str()).filter(|u| !u.is_empty() && *u != "-")
}

/// One frame as `cantools decode` prints it: the frame, then the message with its signals.
fn table(
    out: &mut impl Write,
    decoder: &dbc::runtime::Decoder,
    frame: &candump::LogFrame,
    name: &str,
    line: usize,
) -> std::io::Result<()> {
    let bytes: Vec<String> = frame.data.iter().map(|b| format!("{b:02X}")).collect();
    let head = format!(
        "({:.6}) {} {} [{}] {}",
        frame.time_s,
        frame.iface,
        id_text(frame.id, frame.extended),
        frame.data.len(),
        bytes.join(" ")
    );
    if frame.error {
        writeln!(out, "{head} :: error frame (class bits {:#010X})", frame.id)?;
        return Ok(());
    }
    if frame.remote {
        writeln!(out, "{head} :: remote request")?;
        return Ok(());
    }
    match decoder.decode_raw(frame.id, frame.extended, &frame.data) {
        Ok(d) => {
            writeln!(out, "{head} ::\n{}(", d.message.name)?;
            for (k, s) in d.signals.iter().enumerate() {
                let value = match s.label {
                    Some(l) => format!("'{l}'"),
                    None => value_text(s.value),
                };
                let unit = unit_of(d.message, s.name).map(|u| format!(" {u}")).unwrap_or_default();
                let comma = if k + 1 < d.signals.len() { "," } else { "" };
                writeln!(out, "    {}: {value}{unit}{comma}", s.name)?;
            }
            writeln!(out, ")")?;
        }
        Err(dbc::runtime::DecodeError::UnknownId { .. }) => writeln!(out, "{head} :: Unknown frame id")?,
        Err(e) => {
            eprintln!("{name}:{line}: {e}");
            writeln!(out, "{head} :: {e}")?;
        }
    }
    Ok(())
}
