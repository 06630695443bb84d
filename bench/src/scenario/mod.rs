//! Scenario files: what to drive, what to change, what to break, and what must hold.
//!
//! The format is documented in `scenarios/README.md`. The file is deserialised straight into
//! types: enums for the driver profile, the strategy, sensors, signals, metrics and fault kinds
//! (`kind = "…"` selects a fault's own fields, so a field that does not belong to its kind is an
//! error), `deny_unknown_fields` everywhere, and the plant's parameter table in place. Syntax and
//! type errors carry the parser's line; every unknown key is reported, not only the first (see
//! [`spans::deserialize_reporting_unknown`]). Then every semantic rule runs and *every* problem of the
//! file is reported, each with its file, line (found from its path, see [`spans`]), field and
//! what was expected; a file with any problem does not run (exit 2).
//!
//! The rules also bound what a run can cost: at most a day of simulated time, at most
//! [`MAX_EVENTS`] events and [`MAX_FAULTS`] faults, files of at most [`MAX_FILE_BYTES`], so
//! nothing a scenario can say makes a run hang or exhaust memory.

mod check;
mod schema;
pub mod shipped;
pub mod spans;

pub use schema::*;

use std::io::Read as _;
use std::path::Path;

use plant::PlantParams;
use plant::driver::Profile;

use spans::Lines;

/// Largest scenario file read.
pub const MAX_FILE_BYTES: u64 = 1 << 20;
/// Largest CSV drive cycle read (a day at 0.5 s resolution is about 3 MB).
pub const MAX_CYCLE_BYTES: u64 = 16 << 20;
/// Most events in one scenario.
pub const MAX_EVENTS: usize = 10_000;
/// Most faults in one scenario.
pub const MAX_FAULTS: usize = 1_000;
/// Most unknown keys reported from one file (each costs a deserialisation of the whole file);
/// past them the next is reported alone, as the first problem it meets.
pub const MAX_UNKNOWN_KEYS: usize = 100;
/// Most expectations in one scenario.
pub const MAX_EXPECTS: usize = 1_000;
/// Longest run, simulated seconds (a day).
pub const MAX_DURATION_S: f64 = 86_400.0;

/// One problem in a scenario file.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Problem {
    /// Line in the file (none for a problem of the whole file).
    pub line: Option<usize>,
    /// Dotted path of the field (`event[2].soc`), empty for the whole file.
    pub field: String,
    /// What is wrong and what was expected.
    pub message: String,
}

/// A scenario that cannot be loaded: every problem found, in file order.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{}", render(.file, .problems))]
pub struct ScenarioError {
    /// The file.
    pub file: String,
    /// What is wrong with it.
    pub problems: Vec<Problem>,
}

/// Every misspelt key as a problem of its own, with its line and its path (after `prefix`).
fn unknown_problems(unknown: Vec<spans::UnknownKey>, lines: &Lines<'_>, prefix: &str) -> Vec<Problem> {
    unknown
        .into_iter()
        .map(|u| Problem {
            line: Some(lines.line_of_offset(u.offset)),
            message: named_unknown(&u.message, &u.path),
            field: format!("{prefix}{}", u.path),
        })
        .collect()
}

/// Serde's "unknown field `typo`, expected …" with the key's whole path after its name, so that
/// the rendered line reads `s.toml:7: unknown field `typo` (event[0].surface.typo), expected …`.
fn named_unknown(message: &str, path: &str) -> String {
    match message.find("`, ") {
        Some(i) if message.starts_with("unknown field `") => {
            format!("{} ({path}){}", &message[..=i], &message[i + 1..])
        }
        _ => format!("{message} ({path})"),
    }
}

fn render(file: &str, problems: &[Problem]) -> String {
    let lines: Vec<String> = problems
        .iter()
        .map(|p| {
            let at = p.line.map_or_else(|| file.to_string(), |l| format!("{file}:{l}"));
            // A message that names its field's whole path (an unknown key's) is not prefixed with it.
            if p.field.is_empty() || p.message.contains(&format!("({})", p.field)) {
                format!("{at}: {}", p.message)
            } else {
                format!("{at}: {}: {}", p.field, p.message)
            }
        })
        .collect();
    lines.join("\n")
}

impl ScenarioError {
    fn whole(file: &str, message: String) -> Self {
        Self { file: file.to_string(), problems: vec![Problem { line: None, field: String::new(), message }] }
    }
}

/// A validated scenario.
#[derive(Clone, Debug)]
pub struct Scenario {
    /// File it came from (`<builtin>` for generated ones).
    pub file: String,
    /// Name (letters, digits, `-`, `_`, `.`: it names the output folder).
    pub name: String,
    /// Description.
    pub description: String,
    /// Seed of every random choice (overridable with --seed).
    pub seed: u64,
    /// Plant parameters with overrides and initial state applied.
    pub plant: PlantParams,
    /// A file of fitted `[plant]` tables merged over the scenario's (`hilbench run --plant`).
    pub plant_file: Option<String>,
    /// Driver profile.
    pub profile: Profile,
    /// Run settings.
    pub run: RunSpec,
    /// Plant events.
    pub events: Vec<EventSpec>,
    /// Bus faults.
    pub faults: Vec<Fault>,
    /// Expectations.
    pub expects: Vec<Expect>,
}

/// Whether a name may be a folder name: 1–64 of letters, digits, `-`, `_`, `.`, not starting
/// with `.`.
pub fn is_safe_name(name: &str) -> bool {
    !name.is_empty()
        && name.len() <= 64
        && !name.starts_with('.')
        && name.bytes().all(|b| b.is_ascii_alphanumeric() || b == b'-' || b == b'_' || b == b'.')
}

impl Scenario {
    /// Merges a file of `[plant]` tables (the output of `hilbench fit`) over this scenario's
    /// plant: what the file names replaces the scenario's value, the rest (including `[initial]`)
    /// stays. The merged parameters are validated.
    pub fn with_plant_file(mut self, path: &Path) -> Result<Self, ScenarioError> {
        let file = path.display().to_string();
        let text = read_limited(path, MAX_FILE_BYTES).map_err(|e| ScenarioError::whole(&file, e))?;
        self.plant = self.plant.merged_with_toml(&text, &file).map_err(|e| match e {
            plant::ParamError::Toml { message, .. } => ScenarioError::whole(&file, message),
            e => ScenarioError::whole(&file, e.to_string()),
        })?;
        self.plant_file = Some(file);
        Ok(self)
    }

    /// Reads and validates a scenario file (at most [`MAX_FILE_BYTES`]).
    pub fn load(path: &Path) -> Result<Self, ScenarioError> {
        let file = path.display().to_string();
        let text = read_limited(path, MAX_FILE_BYTES).map_err(|e| ScenarioError::whole(&file, e))?;
        Self::parse(&text, &file, path.parent().unwrap_or(Path::new(".")))
    }

    /// Parses scenario text; `dir` resolves relative paths (CSV cycles).
    pub fn parse(text: &str, file: &str, dir: &Path) -> Result<Self, ScenarioError> {
        let lines = Lines::new(text);
        let (raw, unknown) = spans::deserialize_reporting_unknown::<RawScenario>(text, MAX_UNKNOWN_KEYS);
        // Every misspelt key is a problem of its own, with the line of the key and its path.
        let mut problems = unknown_problems(unknown, &lines, "");
        match raw {
            Ok(raw) => check::validate(raw, &lines, file, dir, problems),
            Err(e) => {
                problems.push(Problem {
                    line: e.span().map(|s| lines.line_of_offset(s.start)),
                    field: String::new(),
                    message: e.message().trim().to_string(),
                });
                problems.sort_by_key(|p| p.line.unwrap_or(0));
                Err(ScenarioError { file: file.to_string(), problems })
            }
        }
    }

    /// Parses `[[event]]` and `[[fault]]` tables to inject into a run under way (the Python
    /// package's `Bench.inject`), checked by the scenario's rules; `file` names the text in errors.
    pub fn parse_injection(text: &str, file: &str) -> Result<Vec<Injected>, ScenarioError> {
        let lines = Lines::new(text);
        let (raw, unknown) = spans::deserialize_reporting_unknown::<RawInjection>(text, MAX_UNKNOWN_KEYS);
        let problems = unknown_problems(unknown, &lines, "");
        match raw {
            Ok(raw) => check::injection(raw, &lines, file, problems),
            Err(e) => Err(ScenarioError {
                file: file.to_string(),
                problems: vec![Problem {
                    line: e.span().map(|s| lines.line_of_offset(s.start)),
                    field: String::new(),
                    message: e.message().trim().to_string(),
                }],
            }),
        }
    }

    /// Parses a trigger's fields (`signal = "speed_kph"`, `below = 30`, …: a `when` table's
    /// contents) on their own, checked by the scenario's rules; fields are named `when.…`.
    pub fn parse_trigger(text: &str, file: &str) -> Result<Trigger, ScenarioError> {
        let lines = Lines::new(text);
        let (raw, unknown) = spans::deserialize_reporting_unknown::<TriggerSpec>(text, MAX_UNKNOWN_KEYS);
        let problems = unknown_problems(unknown, &lines, "when.");
        match raw {
            Ok(raw) => check::trigger(&raw, &lines, file, problems),
            Err(e) => Err(ScenarioError::whole(file, e.message().trim().to_string())),
        }
    }

    /// Parses scenario text with values set at dotted paths (a sweep's grid point); lines refer
    /// to `text`, and a problem at an overridden path says so.
    pub fn parse_with(text: &str, file: &str, dir: &Path, overrides: &[(String, f64)]) -> Result<Self, ScenarioError> {
        let lines = Lines::new(text);
        let whole = |m: String| ScenarioError::whole(file, m);
        let mut table: toml::Table = toml::from_str(text).map_err(|e| whole(e.message().trim().to_string()))?;
        for (path, value) in overrides {
            set_path(&mut table, path, *value).map_err(|m| whole(format!("--param {path}: {m}")))?;
        }
        let raw: RawScenario = toml::Value::Table(table)
            .try_into()
            .map_err(|e: toml::de::Error| whole(format!("with the --param values: {}", e.message().trim())))?;
        check::validate(raw, &lines, file, dir, Vec::new())
    }

    /// Length of the run.
    pub fn duration_s(&self) -> f64 {
        self.run.duration_s.unwrap_or_else(|| self.profile.duration_s())
    }
}

/// Reads a file of at most `limit` bytes as UTF-8.
fn read_limited(path: &Path, limit: u64) -> Result<String, String> {
    // A FIFO with no writer would block open(2) forever, a device read without end: only a
    // regular file is read (stat does not block).
    let meta = std::fs::metadata(path).map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    if !meta.is_file() {
        return Err(format!("{}: not a regular file (a directory, FIFO or device)", path.display()));
    }
    let f = std::fs::File::open(path).map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    let mut buf = Vec::new();
    f.take(limit + 1).read_to_end(&mut buf).map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    if buf.len() as u64 > limit {
        return Err(format!("{}: larger than {limit} bytes", path.display()));
    }
    String::from_utf8(buf)
        .map_err(|e| format!("{}: not UTF-8 text (byte {})", path.display(), e.utf8_error().valid_up_to()))
}

/// Sets a float at a dotted path of a table, creating tables on the way.
fn set_path(table: &mut toml::Table, path: &str, value: f64) -> Result<(), String> {
    let parts: Vec<&str> = path.split('.').collect();
    let Some((last, parents)) = parts.split_last() else { return Err("empty parameter name".into()) };
    let mut t = table;
    for p in parents {
        t = t
            .entry(p.to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()))
            .as_table_mut()
            .ok_or_else(|| format!("{p} is not a table in the scenario"))?;
    }
    let v = match t.get(*last) {
        // An integer field (seed, burst) keeps its type when the value is whole.
        Some(toml::Value::Integer(_)) if value.fract() == 0.0 && value.abs() < 9e15 => {
            toml::Value::Integer(value as i64)
        }
        _ => toml::Value::Float(value),
    };
    t.insert(last.to_string(), v);
    Ok(())
}

#[cfg(test)]
mod tests;
