//! Reading candump `-L` logs line by line, for every command that reads one (`decode`,
//! `convert`, `monitor --replay`, `fit`): bad lines are reported and skipped in one place.

use std::io::BufRead;

use dbc::candump::{self, LogFrame};

/// The frames of a candump `-L` log with their 1-based line numbers, for `decode`, `convert` and
/// `monitor --replay`. A line that is not UTF-8 or not a frame is reported on stderr as
/// `NAME:LINE: skipped: why` and skipped, so one bad line never loses the rest; only a read error
/// ends the iteration (as an `Err` naming the line).
pub fn log_frames<'a>(
    reader: impl BufRead + 'a,
    name: &'a str,
) -> impl Iterator<Item = std::io::Result<(usize, LogFrame)>> + 'a {
    reader.split(b'\n').enumerate().filter_map(move |(i, line)| {
        let line = match line {
            Ok(l) => l,
            Err(e) => return Some(Err(std::io::Error::new(e.kind(), format!("{name}: reading line {}: {e}", i + 1)))),
        };
        let Ok(text) = std::str::from_utf8(&line) else {
            eprintln!("{name}:{}: skipped: not UTF-8", i + 1);
            return None;
        };
        if text.trim().is_empty() {
            return None;
        }
        match candump::parse_line(text) {
            Ok(f) => Some(Ok((i + 1, f))),
            Err(e) => {
                eprintln!("{name}:{}: skipped: {e}", i + 1);
                None
            }
        }
    })
}
