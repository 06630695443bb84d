//! The results table, `results.csv` and `results.json`, written as a stream and read as one.
//!
//! Rows go to disk as their points finish (in point order), so a sweep's memory does not grow
//! with its grid. Both files hold one row per line: `results.json` is one JSON document whose
//! `rows` array has a row on each line, which is what lets `sweep merge` read shards as streams
//! and copy their rows byte for byte (a row parsed and printed again could differ in a float's
//! last digit; a row copied cannot). The files are written under a `.partial` name and renamed
//! when complete, so a folder never holds half a table under the final name.

use std::fs::File;
use std::io::{BufRead, BufReader, BufWriter, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};

use anyhow::{Context, anyhow, bail};
use bench::metrics::Metric;
use serde::ser::{SerializeMap, Serializer};
use serde::{Deserialize, Serialize};

use super::manifest::GridDef;

/// `results.json`'s schema.
pub const SCHEMA: &str = "hilbench.sweep-results/1";

/// The metrics each row carries, in column order.
pub const COLUMNS: [Metric; 10] = [
    Metric::DistanceM,
    Metric::EnergyBrakingJ,
    Metric::EnergyRegenJ,
    Metric::EnergyFrictionJ,
    Metric::EnergyRecoveryRatio,
    Metric::SocEnd,
    Metric::MaxFrontSlip,
    Metric::MaxFrontLockS,
    Metric::ChargeLimitExceededS,
    Metric::StoppingDistanceM,
];

/// One point's row.
#[derive(Serialize)]
pub struct Row<'a> {
    /// The point's number.
    pub index: u64,
    /// Its parameter values, by name in the grid's order.
    #[serde(serialize_with = "ordered_params")]
    pub params: (&'a [String], &'a [f64]),
    /// As summary.json's `status` (`completed`, `aborted`, `output_failed`), or `error` (the run
    /// could not start) or `invalid` (the point's scenario did not validate).
    pub status: &'a str,
    /// Completed with every verdict held: what `hilbench run` of this point would exit 0 for.
    pub passed: bool,
    /// The verdicts that failed, by name (a run that did not complete was not judged: none).
    pub failed_expectations: Vec<String>,
    /// The metrics of [`COLUMNS`] (null: not measured).
    #[serde(serialize_with = "ordered_metrics")]
    pub metrics: [Option<f64>; COLUMNS.len()],
    /// Why it did not complete.
    pub reason: Option<String>,
}

fn ordered_params<S: Serializer>(p: &(&[String], &[f64]), s: S) -> Result<S::Ok, S::Error> {
    let mut m = s.serialize_map(Some(p.0.len()))?;
    for (k, v) in p.0.iter().zip(p.1) {
        m.serialize_entry(k, v)?;
    }
    m.end()
}

fn ordered_metrics<S: Serializer>(v: &[Option<f64>; COLUMNS.len()], s: S) -> Result<S::Ok, S::Error> {
    let mut m = s.serialize_map(Some(COLUMNS.len()))?;
    for (c, v) in COLUMNS.iter().zip(v) {
        m.serialize_entry(c.name(), v)?;
    }
    m.end()
}

impl Row<'_> {
    /// The row as a line of `results.json` (without the separating comma).
    pub fn json_line(&self) -> String {
        serde_json::to_string(self).unwrap_or_default()
    }

    /// The row as a line of `results.csv`.
    pub fn csv_line(&self) -> String {
        let num = |v: f64| serde_json::to_string(&v).unwrap_or_default();
        let mut cells = vec![self.index.to_string()];
        cells.extend(self.params.1.iter().map(|&v| num(v)));
        cells.push(self.passed.to_string());
        cells.push(self.status.to_string());
        cells.push(csv_cell(&self.failed_expectations.join("; ")));
        cells.extend(self.metrics.iter().map(|m| m.map(num).unwrap_or_default()));
        cells.push(csv_cell(self.reason.as_deref().unwrap_or("")));
        cells.join(",")
    }
}

/// The header of `results.csv`.
pub fn csv_header(names: &[String]) -> String {
    let mut cells = vec!["index".to_string()];
    cells.extend(names.iter().map(|n| csv_cell(n)));
    cells.extend(["passed", "status", "failed_expectations"].map(String::from));
    cells.extend(COLUMNS.iter().map(|m| m.name().to_string()));
    cells.push("reason".into());
    cells.join(",")
}

/// A CSV cell (RFC 4180): quoted when it holds a comma or a quote; a line break becomes a space
/// so that every row stays one line.
fn csv_cell(s: &str) -> String {
    let s = s.replace(['\r', '\n'], " ");
    if s.contains([',', '"']) { format!("\"{}\"", s.replace('"', "\"\"")) } else { s }
}

/// The lines of `results.json` before the rows.
fn json_head(grid: &GridDef) -> anyhow::Result<String> {
    let names: Vec<&str> = grid.params.iter().map(|p| p.name.as_str()).collect();
    Ok(format!(
        "{{\n  \"schema\": {},\n  \"grid\": {},\n  \"params\": {},\n  \"rows\": [\n",
        serde_json::to_string(SCHEMA)?,
        serde_json::to_string(grid)?,
        serde_json::to_string(&names)?
    ))
}

const JSON_ROW_INDENT: &str = "    ";
const JSON_TAIL: &str = "  ]\n}\n";

/// Streams a table to `DIR/results.{csv,json}.partial`; [`TableWriter::finish`] renames them.
pub struct TableWriter {
    dir: PathBuf,
    csv: BufWriter<File>,
    json: BufWriter<File>,
    rows: u64,
}

impl TableWriter {
    /// Starts a table of `grid` in `dir`.
    pub fn create(dir: &Path, grid: &GridDef) -> anyhow::Result<Self> {
        let open = |name: &str| -> anyhow::Result<BufWriter<File>> {
            let p = dir.join(format!("{name}.partial"));
            Ok(BufWriter::with_capacity(1 << 16, File::create(&p).with_context(|| format!("{}", p.display()))?))
        };
        let mut w =
            TableWriter { dir: dir.to_path_buf(), csv: open("results.csv")?, json: open("results.json")?, rows: 0 };
        let names: Vec<String> = grid.params.iter().map(|p| p.name.clone()).collect();
        let head = json_head(grid)?;
        w.write(|w| {
            writeln!(w.csv, "{}", csv_header(&names))?;
            w.json.write_all(head.as_bytes())
        })?;
        Ok(w)
    }

    fn write(&mut self, f: impl FnOnce(&mut Self) -> std::io::Result<()>) -> anyhow::Result<()> {
        let dir = self.dir.clone();
        f(self).with_context(|| format!("{}: cannot write results.csv/results.json", dir.display()))
    }

    /// Appends a row given as its two lines.
    pub fn push(&mut self, json_line: &str, csv_line: &str) -> anyhow::Result<()> {
        let sep = if self.rows == 0 { "" } else { ",\n" };
        self.rows += 1;
        self.write(|w| {
            writeln!(w.csv, "{csv_line}")?;
            write!(w.json, "{sep}{JSON_ROW_INDENT}{json_line}")
        })
    }

    /// Ends both files and gives them their final names.
    pub fn finish(mut self) -> anyhow::Result<()> {
        let nl = if self.rows == 0 { "" } else { "\n" };
        self.write(|w| {
            write!(w.json, "{nl}{JSON_TAIL}")?;
            w.json.flush()?;
            w.csv.flush()?;
            w.json.get_ref().sync_all()?;
            w.csv.get_ref().sync_all()
        })?;
        for name in ["results.csv", "results.json"] {
            let from = self.dir.join(format!("{name}.partial"));
            std::fs::rename(&from, self.dir.join(name)).with_context(|| format!("{}", from.display()))?;
        }
        Ok(())
    }
}

/// What merge reads of a row: enough to place it and count it.
#[derive(Deserialize)]
pub struct RowHead {
    /// The point's number.
    pub index: u64,
    /// Its status.
    pub status: String,
    /// Passed.
    pub passed: bool,
    /// Its values by name.
    pub params: serde_json::Map<String, serde_json::Value>,
}

/// A row as read: its head and both lines as written.
pub struct RawRow {
    /// What it says.
    pub head: RowHead,
    /// Its `results.json` line.
    pub json: String,
    /// Its `results.csv` line.
    pub csv: String,
}

/// Where a [`TableReader`] is in its two files, so it can be closed and resumed (a merge of many
/// shards keeps few files open at once).
#[derive(Clone, Copy, Debug)]
pub struct Position {
    json_offset: u64,
    csv_offset: u64,
    line: u64,
    done: bool,
}

/// Reads a folder's table row by row (both files side by side: row k of one is row k of the other).
pub struct TableReader {
    json_path: PathBuf,
    csv_path: PathBuf,
    json: BufReader<File>,
    csv: BufReader<File>,
    at: Position,
}

impl TableReader {
    fn files(dir: &Path, at: Position) -> anyhow::Result<Self> {
        let json_path = dir.join("results.json");
        let csv_path = dir.join("results.csv");
        let open = |p: &Path, offset: u64| -> anyhow::Result<BufReader<File>> {
            let mut f = File::open(p).with_context(|| format!("{}: cannot read", p.display()))?;
            f.seek(SeekFrom::Start(offset)).with_context(|| format!("{}", p.display()))?;
            Ok(BufReader::with_capacity(1 << 16, f))
        };
        Ok(TableReader {
            json: open(&json_path, at.json_offset)?,
            csv: open(&csv_path, at.csv_offset)?,
            json_path,
            csv_path,
            at,
        })
    }

    /// Opens `dir`'s table, checking that its headers are the ones `grid` gives.
    pub fn open(dir: &Path, grid: &GridDef) -> anyhow::Result<Self> {
        let mut r = Self::files(dir, Position { json_offset: 0, csv_offset: 0, line: 0, done: false })?;
        let head = json_head(grid)?;
        for expected in head.lines() {
            let got = r.next_json()?;
            if got.as_deref() != Some(expected) {
                bail!(
                    "{}:{}: not the header this grid gives (expected {expected:?}): the folder is from another grid or was edited",
                    r.json_path.display(),
                    r.at.line
                );
            }
        }
        let names: Vec<String> = grid.params.iter().map(|p| p.name.clone()).collect();
        if r.next_csv()?.as_deref() != Some(csv_header(&names).as_str()) {
            bail!("{}:1: not the header this grid gives", r.csv_path.display());
        }
        Ok(r)
    }

    /// Where it is.
    pub fn position(&self) -> Position {
        self.at
    }

    /// Reopens `dir`'s table where [`TableReader::position`] was.
    pub fn resume(dir: &Path, at: Position) -> anyhow::Result<Self> {
        Self::files(dir, at)
    }

    fn next_json(&mut self) -> anyhow::Result<Option<String>> {
        self.at.line += 1;
        read_line(&mut self.json, &mut self.at.json_offset).with_context(|| format!("{}", self.json_path.display()))
    }

    fn next_csv(&mut self) -> anyhow::Result<Option<String>> {
        read_line(&mut self.csv, &mut self.at.csv_offset).with_context(|| format!("{}", self.csv_path.display()))
    }

    /// The next row, or None at the end of the table.
    pub fn next_row(&mut self) -> anyhow::Result<Option<RawRow>> {
        if self.at.done {
            return Ok(None);
        }
        let at = |r: &Self| format!("{}:{}", r.json_path.display(), r.at.line);
        let Some(line) = self.next_json()? else {
            bail!("{}: ends before the rows do (a table cut short)", at(self));
        };
        if line == JSON_TAIL.lines().next().unwrap_or_default() {
            self.at.done = true;
            if self.next_json()?.as_deref() != Some("}") || self.next_csv()?.is_some() {
                bail!("{}: rows after the end of the table", at(self));
            }
            return Ok(None);
        }
        let body = line
            .strip_prefix(JSON_ROW_INDENT)
            .map(|l| l.strip_suffix(',').unwrap_or(l))
            .ok_or_else(|| anyhow!("{}: not a row (the table is one row per line)", at(self)))?;
        let head: RowHead = serde_json::from_str(body).with_context(|| format!("{}: not a row", at(self)))?;
        let csv =
            self.next_csv()?.ok_or_else(|| anyhow!("{}: fewer rows than results.json", self.csv_path.display()))?;
        if !csv.starts_with(&format!("{},", head.index)) {
            bail!(
                "{}: the row of point {} is not results.json's row at line {}",
                self.csv_path.display(),
                head.index,
                self.at.line
            );
        }
        Ok(Some(RawRow { head, json: body.to_string(), csv }))
    }
}

/// A line without its line break, counting the bytes read; None at the end.
fn read_line(r: &mut BufReader<File>, offset: &mut u64) -> std::io::Result<Option<String>> {
    let mut s = String::new();
    let n = r.read_line(&mut s)?;
    if n == 0 {
        return Ok(None);
    }
    *offset += n as u64;
    if s.ends_with('\n') {
        s.pop();
    }
    Ok(Some(s))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cmd::sweep::grid::{Grid, Param};

    fn grid() -> GridDef {
        let g = Grid::new(vec![Param::parse("a=0..1:2").unwrap()]).unwrap();
        GridDef::new("s", ("s.toml", ""), None, None, &g)
    }

    fn row<'a>(names: &'a [String], values: &'a [f64], index: u64, reason: Option<&str>) -> Row<'a> {
        Row {
            index,
            params: (names, values),
            status: if reason.is_some() { "aborted" } else { "completed" },
            passed: reason.is_none(),
            failed_expectations: vec!["stops, \"quickly\"".into()],
            metrics: [Some(1.5), None, None, None, None, None, None, None, None, Some(0.1)],
            reason: reason.map(String::from),
        }
    }

    #[test]
    fn a_table_is_read_back_row_for_row_with_the_lines_it_was_written_with() {
        let dir = std::env::temp_dir().join(format!("hilbench-table-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let names = vec!["a".to_string()];
        let mut w = TableWriter::create(&dir, &grid()).unwrap();
        let (r0, r1) = (row(&names, &[0.0], 0, None), row(&names, &[1.0], 1, Some("link,\nlost")));
        for r in [&r0, &r1] {
            w.push(&r.json_line(), &r.csv_line()).unwrap();
        }
        assert!(!dir.join("results.csv").exists(), "no final name before the table is complete");
        w.finish().unwrap();
        let csv = std::fs::read_to_string(dir.join("results.csv")).unwrap();
        assert_eq!(csv.lines().count(), 3, "{csv}");
        assert!(csv.lines().nth(2).unwrap().ends_with(",\"link, lost\""), "{csv}");
        assert!(csv.contains(",\"stops, \"\"quickly\"\"\","), "{csv}");
        let v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("results.json")).unwrap()).unwrap();
        assert_eq!(v["rows"][1]["reason"], "link,\nlost");
        assert_eq!(v["rows"][0]["metrics"]["distance_m"], 1.5);
        let mut r = TableReader::open(&dir, &grid()).unwrap();
        let a = r.next_row().unwrap().unwrap();
        assert_eq!((a.head.index, a.json, a.csv), (0, r0.json_line(), r0.csv_line()));
        let b = r.next_row().unwrap().unwrap();
        assert_eq!((b.head.index, b.head.status.as_str(), b.head.passed), (1, "aborted", false));
        assert!(r.next_row().unwrap().is_none());
        // An empty table reads as one.
        TableWriter::create(&dir, &grid()).unwrap().finish().unwrap();
        assert!(TableReader::open(&dir, &grid()).unwrap().next_row().unwrap().is_none());
        let _ = std::fs::remove_dir_all(&dir);
    }
}
