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

pub mod shipped;
pub mod spans;

use std::io::Read as _;
use std::path::{Path, PathBuf};

use controller::Strategy;
use dbc::messages::{MESSAGES, PlantStep};
use dbc::spec::MessageSpec;
use plant::PlantParams;
use plant::cycles::Cycle;
use plant::driver::Profile;
use plant::tyre::Surface;
use serde::{Deserialize, Serialize};

use crate::metrics::Metric;
use crate::record::Signal;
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

/// A built-in drive cycle.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum BuiltinCycle {
    /// ECE-15 urban cycle.
    #[serde(alias = "ece-15")]
    Ece15,
    /// ADVISOR's ECE.
    AdvisorEce,
    /// EUDC extra-urban cycle.
    Eudc,
    /// NEDC (4 × ECE-15 + EUDC).
    Nedc,
}

impl BuiltinCycle {
    fn cycle(self) -> Cycle {
        match self {
            BuiltinCycle::Ece15 => Cycle::ece15(),
            BuiltinCycle::AdvisorEce => Cycle::advisor_ece(),
            BuiltinCycle::Eudc => Cycle::eudc(),
            BuiltinCycle::Nedc => Cycle::nedc(),
        }
    }
}

/// The driver's profile: exactly one of the four keys.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(try_from = "RawDriver")]
pub enum DriverSpec {
    /// A built-in cycle.
    Cycle(BuiltinCycle),
    /// A cycle from a CSV file (relative to the scenario file).
    Csv(PathBuf),
    /// A braking event.
    Braking(BrakingSpec),
    /// A fixed brake pedal from a speed.
    Pedal(PedalSpec),
    /// A pedal script.
    Script(ScriptSpec),
}

/// `[driver]` as written, so that "two profiles" is an error that says so.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawDriver {
    cycle: Option<BuiltinCycle>,
    csv: Option<PathBuf>,
    braking: Option<BrakingSpec>,
    pedal: Option<PedalSpec>,
    script: Option<ScriptSpec>,
}

impl TryFrom<RawDriver> for DriverSpec {
    type Error = String;
    fn try_from(d: RawDriver) -> Result<Self, String> {
        let given = [d.cycle.is_some(), d.csv.is_some(), d.braking.is_some(), d.pedal.is_some(), d.script.is_some()];
        let n = given.iter().filter(|g| **g).count();
        match (d.cycle, d.csv, d.braking, d.pedal, d.script) {
            (Some(c), None, None, None, None) => Ok(DriverSpec::Cycle(c)),
            (None, Some(c), None, None, None) => Ok(DriverSpec::Csv(c)),
            (None, None, Some(b), None, None) => Ok(DriverSpec::Braking(b)),
            (None, None, None, Some(p), None) => Ok(DriverSpec::Pedal(p)),
            (None, None, None, None, Some(s)) => Ok(DriverSpec::Script(s)),
            _ => Err(format!("[driver]: set exactly one of cycle, csv, braking, pedal, script ({n} given)")),
        }
    }
}

/// A braking event: cruise, then brake along a deceleration ramp to a stop.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct BrakingSpec {
    /// Initial speed.
    pub initial_speed_kph: f64,
    /// Target deceleration as braking strength z (deceleration / g); or give `deceleration_mps2`.
    pub z: Option<f64>,
    /// Target deceleration.
    pub deceleration_mps2: Option<f64>,
    /// Cruise before braking.
    #[serde(default = "default_cruise")]
    pub cruise_s: f64,
}

fn default_cruise() -> f64 {
    1.0
}

/// A fixed brake pedal from a speed (the paper's light / 50 % / full pedal runs).
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PedalSpec {
    /// Initial speed.
    pub initial_speed_kph: f64,
    /// Brake pedal from `at_s`.
    pub brake_pct: f64,
    /// When the pedal is pressed.
    #[serde(default = "default_cruise")]
    pub at_s: f64,
}

/// A pedal script, a rig's test plan: `steps = [[time_s, accel_pct, brake_pct], …]`, each held
/// until the next, the run ending at the last.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ScriptSpec {
    /// Initial speed.
    #[serde(default)]
    pub initial_speed_kph: f64,
    /// `[time_s, accel_pct, brake_pct]` rows.
    pub steps: Vec<[f64; 3]>,
}

/// Most steps a pedal script may have.
const MAX_SCRIPT_STEPS: usize = 10_000;

/// Initial battery state.
#[derive(Clone, Debug, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct InitialSpec {
    /// SOC 0..1.
    pub soc: Option<f64>,
    /// Pack and ambient temperature.
    pub temperature_degc: Option<f64>,
}

/// The builtin controller's strategy, by its command-line name.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Deserialize, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum StrategyName {
    /// The paper's fuzzy + PID strategy.
    #[default]
    Paper,
    /// No regen.
    FrictionOnly,
    /// A fixed regen current.
    ConstantCurrent,
    /// As much regen as the limits allow.
    LimitsOnly,
}

impl StrategyName {
    /// Every strategy, in the order `--help` lists them.
    pub const ALL: [StrategyName; 4] =
        [StrategyName::Paper, StrategyName::FrictionOnly, StrategyName::ConstantCurrent, StrategyName::LimitsOnly];

    /// The controller's strategy.
    pub fn strategy(self) -> Strategy {
        match self {
            StrategyName::Paper => Strategy::Paper,
            StrategyName::FrictionOnly => Strategy::FrictionOnly,
            StrategyName::ConstantCurrent => Strategy::ConstantCurrent,
            StrategyName::LimitsOnly => Strategy::LimitsOnly,
        }
    }

    /// From the controller's strategy.
    pub fn of(s: Strategy) -> Self {
        match s {
            Strategy::Paper => StrategyName::Paper,
            Strategy::FrictionOnly => StrategyName::FrictionOnly,
            Strategy::ConstantCurrent => StrategyName::ConstantCurrent,
            Strategy::LimitsOnly => StrategyName::LimitsOnly,
        }
    }

    /// The name.
    pub fn name(self) -> &'static str {
        self.strategy().name()
    }
}

/// A real-time run's timing budget (`[run.timing]`). Lockstep runs are not judged on timing.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct TimingBudget {
    /// Latest any step may wake after its deadline, µs (default: one period).
    pub max_latency_us: Option<f64>,
    /// Largest share of steps whose deadline may be missed (default 0.001, 0.1 %).
    pub max_overrun_ratio: f64,
    /// Oldest the newest controller command (EcuFast) may be at a judged step, ms (default: its
    /// DBC timeout, 10 cycles).
    pub max_command_age_ms: Option<f64>,
}

impl Default for TimingBudget {
    fn default() -> Self {
        Self { max_latency_us: None, max_overrun_ratio: 0.001, max_command_age_ms: None }
    }
}

/// Run settings.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct RunSpec {
    /// Plant and link rate.
    pub rate_hz: f64,
    /// Length of the run (default: the driver profile's).
    pub duration_s: Option<f64>,
    /// Strategy of the builtin controller.
    pub strategy: StrategyName,
    /// Real-time budget.
    pub timing: TimingBudget,
}

impl Default for RunSpec {
    fn default() -> Self {
        Self { rate_hz: 1000.0, duration_s: None, strategy: StrategyName::Paper, timing: TimingBudget::default() }
    }
}

/// A sensor the bench can falsify.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Sensor {
    /// Front wheel speed.
    WheelSpeedFront,
    /// Rear wheel speed.
    WheelSpeedRear,
    /// Brake pedal.
    BrakePedal,
    /// Accelerator pedal.
    AccelPedal,
    /// Motor speed.
    MotorSpeed,
    /// State of charge.
    Soc,
}

/// A sensor fault.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SensorFault {
    /// Which sensor.
    pub signal: Sensor,
    /// Hold the value it had when the fault began.
    #[serde(default)]
    pub stuck: bool,
    /// Add this.
    pub offset: Option<f64>,
    /// Add Gaussian noise with this standard deviation (seeded).
    pub noise: Option<f64>,
    /// End of the fault (default: the end of the run).
    pub until_s: Option<f64>,
}

/// A plant event.
#[derive(Clone, Debug, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct EventSpec {
    /// When (simulated time).
    pub at_s: Option<f64>,
    /// Where (distance travelled).
    pub at_m: Option<f64>,
    /// New surface.
    pub surface: Option<Surface>,
    /// New peak adhesion (dry curve shape).
    pub mu: Option<f64>,
    /// New grade, percent.
    pub grade_pct: Option<f64>,
    /// SOC override.
    pub soc: Option<f64>,
    /// Temperature override.
    pub temperature_degc: Option<f64>,
    /// Battery resistance multiplier.
    pub battery_resistance_scale: Option<f64>,
    /// BMS charge limit override, A.
    pub max_charge_a: Option<f64>,
    /// BMS discharge limit override, A.
    pub max_discharge_a: Option<f64>,
    /// A sensor fault from here.
    pub sensor: Option<SensorFault>,
}

fn star() -> String {
    "*".into()
}

fn one() -> f64 {
    1.0
}

/// A bus fault as written: `kind` selects the fields that belong to it.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
#[allow(missing_docs)]
pub enum FaultSpec {
    /// Frames lost: at random (`probability`) or a `burst` in a row, once.
    Drop {
        #[serde(default = "star")]
        message: String,
        #[serde(default)]
        from_s: f64,
        until_s: Option<f64>,
        probability: Option<f64>,
        burst: Option<u32>,
    },
    /// Frames held back for `delay_ms`.
    Delay {
        #[serde(default = "star")]
        message: String,
        #[serde(default)]
        from_s: f64,
        until_s: Option<f64>,
        delay_ms: f64,
    },
    /// Frames sent twice (each with `probability`, default 1).
    Duplicate {
        #[serde(default = "star")]
        message: String,
        #[serde(default)]
        from_s: f64,
        until_s: Option<f64>,
        #[serde(default = "one")]
        probability: f64,
    },
    /// Neighbouring frames swapped.
    Reorder {
        #[serde(default = "star")]
        message: String,
        #[serde(default)]
        from_s: f64,
        until_s: Option<f64>,
    },
    /// One bit flipped after the CRC (each frame with `probability`, default 1).
    Corrupt {
        #[serde(default = "star")]
        message: String,
        #[serde(default)]
        from_s: f64,
        until_s: Option<f64>,
        #[serde(default = "one")]
        probability: f64,
    },
    /// The last payload before the fault repeated, stale counter and all.
    Freeze {
        #[serde(default = "star")]
        message: String,
        #[serde(default)]
        from_s: f64,
        until_s: Option<f64>,
    },
    /// A flood of random payloads on the message's id from a third node.
    Babble {
        message: String,
        #[serde(default)]
        from_s: f64,
        until_s: Option<f64>,
        rate_per_ms: u32,
    },
    /// Every controller frame (or one controller message) lost.
    Silence {
        #[serde(default = "star")]
        message: String,
        #[serde(default)]
        from_s: f64,
        until_s: Option<f64>,
    },
    /// The plant's node off the bus in both directions.
    BusOff {
        #[serde(default)]
        from_s: f64,
        until_s: Option<f64>,
    },
    /// A third node sends well-formed frames of the message (right CRC, the next counter) with
    /// random signal values, once per cycle.
    Masquerade {
        message: String,
        #[serde(default)]
        from_s: f64,
        until_s: Option<f64>,
    },
    /// The message's payload sent under another message's id (incorrect addressing).
    Misaddress {
        message: String,
        as_message: String,
        #[serde(default)]
        from_s: f64,
        until_s: Option<f64>,
    },
}

/// How drop picks its frames.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum DropMode {
    /// Each frame with this probability.
    Probability(f64),
    /// This many frames in a row, once.
    Burst(u32),
}

/// A validated fault kind with its parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FaultKind {
    /// Frames lost.
    Drop(DropMode),
    /// Frames held back, µs.
    Delay {
        /// How long.
        delay_us: u64,
    },
    /// Frames sent twice.
    Duplicate {
        /// Per frame.
        probability: f64,
    },
    /// Neighbours swapped.
    Reorder,
    /// One bit flipped.
    Corrupt {
        /// Per frame.
        probability: f64,
    },
    /// Stale payload repeated.
    Freeze,
    /// Random frames on the id.
    Babble {
        /// Frames per millisecond.
        rate_per_ms: u32,
    },
    /// Controller frames lost.
    Silence,
    /// Plant node off the bus.
    BusOff,
    /// Well-formed forged frames from a third node.
    Masquerade,
    /// Payload under another id.
    Misaddress {
        /// The id it is sent under.
        as_message: &'static MessageSpec,
    },
}

impl FaultKind {
    /// The name in scenarios.
    pub fn name(self) -> &'static str {
        match self {
            FaultKind::Drop(_) => "drop",
            FaultKind::Delay { .. } => "delay",
            FaultKind::Duplicate { .. } => "duplicate",
            FaultKind::Reorder => "reorder",
            FaultKind::Corrupt { .. } => "corrupt",
            FaultKind::Freeze => "freeze",
            FaultKind::Babble { .. } => "babble",
            FaultKind::Silence => "silence",
            FaultKind::BusOff => "bus_off",
            FaultKind::Masquerade => "masquerade",
            FaultKind::Misaddress { .. } => "misaddress",
        }
    }
}

/// A validated bus fault.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Fault {
    /// What it does.
    pub kind: FaultKind,
    /// The message it acts on (`None`: every message of its kind's reach).
    pub message: Option<&'static MessageSpec>,
    /// Window start, s.
    pub from_s: f64,
    /// Window end, s (`None`: the end of the run).
    pub until_s: Option<f64>,
}

impl Fault {
    /// A label for reports: `corrupt PlantChassis`.
    pub fn label(&self) -> String {
        format!("{} {}", self.kind.name(), self.message.map_or("*", |m| m.name))
    }
}

/// An expectation as written.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
struct ExpectSpec {
    name: Option<String>,
    metric: Option<Metric>,
    signal: Option<Signal>,
    from_s: Option<f64>,
    until_s: Option<f64>,
    min: Option<f64>,
    max: Option<f64>,
}

/// What an expectation bounds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ExpectTarget {
    /// A summary metric.
    Metric(Metric),
    /// A signal over a window.
    Signal {
        /// The signal.
        signal: Signal,
        /// Window start, s.
        from_s: Option<f64>,
        /// Window end, s.
        until_s: Option<f64>,
    },
}

/// Something that must hold.
#[derive(Clone, Debug, PartialEq)]
pub struct Expect {
    /// Name in reports (default: derived from the target and bounds).
    pub name: Option<String>,
    /// What is bounded.
    pub target: ExpectTarget,
    /// Lower bound.
    pub min: Option<f64>,
    /// Upper bound.
    pub max: Option<f64>,
}

/// The file as written.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawScenario {
    name: Option<String>,
    description: Option<String>,
    #[serde(default)]
    seed: u64,
    driver: DriverSpec,
    #[serde(default)]
    initial: InitialSpec,
    #[serde(default)]
    run: RunSpec,
    #[serde(default)]
    plant: PlantParams,
    #[serde(default)]
    event: Vec<EventSpec>,
    #[serde(default)]
    fault: Vec<FaultSpec>,
    #[serde(default)]
    expect: Vec<ExpectSpec>,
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

/// Collects problems with their lines.
struct Check<'a> {
    lines: &'a Lines<'a>,
    problems: Vec<Problem>,
}

impl Check<'_> {
    fn bad(&mut self, field: impl Into<String>, message: impl Into<String>) {
        let field = field.into();
        let line = self.lines.line(&field);
        self.problems.push(Problem { line, field, message: message.into() });
    }

    /// `v` finite within [lo, hi].
    fn within(&mut self, field: impl Into<String>, v: f64, lo: f64, hi: f64, unit: &str) -> bool {
        self.range(field, v, (lo, true), hi, unit)
    }

    /// `v` finite within (lo, hi].
    fn above(&mut self, field: impl Into<String>, v: f64, lo: f64, hi: f64, unit: &str) -> bool {
        self.range(field, v, (lo, false), hi, unit)
    }

    /// `v` finite, above `lo` (or at it when the bound is closed), at most `hi`.
    fn range(&mut self, field: impl Into<String>, v: f64, (lo, closed): (f64, bool), hi: f64, unit: &str) -> bool {
        let ok = v.is_finite() && (v > lo || (closed && v == lo)) && v <= hi;
        if !ok {
            let open = if closed { '[' } else { '(' };
            self.bad(field, format!("expected a number within {open}{lo}, {hi}]{unit} (got {})", num(v)));
        }
        ok
    }
}

/// A number as written, in scientific notation when plain digits would be unreadable.
fn num(v: f64) -> String {
    if v != 0.0 && v.is_finite() && !(1e-4..1e9).contains(&v.abs()) { format!("{v:e}") } else { format!("{v}") }
}

impl std::str::FromStr for StrategyName {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Self::ALL.into_iter().find(|n| n.name() == s).ok_or_else(|| {
            let names: Vec<&str> = Self::ALL.iter().map(|n| n.name()).collect();
            format!("unknown strategy {s:?}: expected one of {}", names.join(", "))
        })
    }
}

fn message_by_name(name: &str) -> Option<&'static MessageSpec> {
    MESSAGES.iter().copied().find(|m| m.name == name)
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
        let mut problems: Vec<Problem> = unknown
            .into_iter()
            .map(|u| Problem {
                line: Some(lines.line_of_offset(u.offset)),
                message: named_unknown(&u.message, &u.path),
                field: u.path,
            })
            .collect();
        match raw {
            Ok(raw) => Self::validate(raw, &lines, file, dir, problems),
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
        Self::validate(raw, &lines, file, dir, Vec::new())
    }

    /// Runs every semantic rule on `raw`; `problems` (unknown keys) are reported with its own.
    fn validate(
        raw: RawScenario,
        lines: &Lines<'_>,
        file: &str,
        dir: &Path,
        problems: Vec<Problem>,
    ) -> Result<Self, ScenarioError> {
        let mut c = Check { lines, problems };

        let stem = Path::new(file).file_stem().map_or_else(|| "scenario".into(), |s| s.to_string_lossy().into_owned());
        let name = raw.name.clone().unwrap_or(stem);
        if !is_safe_name(&name) {
            let field = if raw.name.is_some() { "name" } else { "" };
            c.bad(
                field,
                format!(
                    "name {name:?}: expected 1 to 64 letters, digits, '-', '_' or '.', not starting with '.' (it names the output folder)"
                ),
            );
        }

        // Plant: the paper's vehicle with the [plant] overrides, then [initial].
        let mut plant = raw.plant;
        if let Some(soc) = raw.initial.soc
            && c.within("initial.soc", soc, 0.0, 1.0, "")
        {
            plant.battery.initial_soc = soc;
        }
        if let Some(t) = raw.initial.temperature_degc
            && c.within("initial.temperature_degc", t, -60.0, 100.0, " °C")
        {
            plant.battery.initial_temperature_degc = t;
            plant.battery.ambient_temperature_degc = t;
        }
        for e in plant.problems() {
            match e {
                plant::params::ParamError::Invalid { field, problem } => c.bad(format!("plant.{field}"), problem),
                other => c.bad("plant", other.to_string()),
            }
        }

        let g = plant.vehicle.gravity_mps2;
        let profile = match &raw.driver {
            DriverSpec::Cycle(b) => Some(Profile::Cycle(b.cycle())),
            DriverSpec::Csv(csv) => {
                let p = dir.join(csv);
                let text = if dir == Path::new(shipped::DIR) {
                    shipped::file(&csv.display().to_string())
                        .map(str::to_string)
                        .ok_or_else(|| format!("{}: not a shipped file", csv.display()))
                } else {
                    read_limited(&p, MAX_CYCLE_BYTES)
                };
                match text {
                    Err(e) => {
                        c.bad("driver.csv", e);
                        None
                    }
                    Ok(t) => match Cycle::from_csv(&csv.display().to_string(), &t, &p.display().to_string()) {
                        Ok(cy) if cy.duration_s() <= MAX_DURATION_S => Some(Profile::Cycle(cy)),
                        Ok(cy) => {
                            c.bad(
                                "driver.csv",
                                format!("the cycle lasts {} s: at most {MAX_DURATION_S} s", cy.duration_s()),
                            );
                            None
                        }
                        Err(e) => {
                            c.bad("driver.csv", e.to_string());
                            None
                        }
                    },
                }
            }
            DriverSpec::Braking(b) => {
                let ok_v = c.above("driver.braking.initial_speed_kph", b.initial_speed_kph, 0.0, 250.0, " km/h");
                let ok_c = c.within("driver.braking.cruise_s", b.cruise_s, 0.0, 3600.0, " s");
                let decel = match (b.z, b.deceleration_mps2) {
                    (Some(z), None) => c.within("driver.braking.z", z, 0.01, 1.5, "").then_some(z * g),
                    (None, Some(a)) => c.within("driver.braking.deceleration_mps2", a, 0.1, 15.0, " m/s²").then_some(a),
                    _ => {
                        c.bad("driver.braking", "set exactly one of z or deceleration_mps2");
                        None
                    }
                };
                match decel {
                    Some(d) if ok_v && ok_c => Some(Profile::Braking {
                        initial_speed_mps: b.initial_speed_kph / 3.6,
                        deceleration_mps2: d,
                        cruise_s: b.cruise_s,
                    }),
                    _ => None,
                }
            }
            DriverSpec::Pedal(pd) => {
                let a = c.above("driver.pedal.initial_speed_kph", pd.initial_speed_kph, 0.0, 250.0, " km/h");
                let b = c.within("driver.pedal.brake_pct", pd.brake_pct, 0.0, 100.0, " %");
                let t = c.within("driver.pedal.at_s", pd.at_s, 0.0, 3600.0, " s");
                (a && b && t).then(|| Profile::BrakePedal {
                    initial_speed_mps: pd.initial_speed_kph / 3.6,
                    brake_pct: pd.brake_pct,
                    at_s: pd.at_s,
                })
            }
            DriverSpec::Script(sc) => {
                let mut ok = c.within("driver.script.initial_speed_kph", sc.initial_speed_kph, 0.0, 250.0, " km/h");
                if sc.steps.is_empty() || sc.steps.len() > MAX_SCRIPT_STEPS {
                    c.bad(
                        "driver.script.steps",
                        format!("expected 1 to {MAX_SCRIPT_STEPS} steps, got {}", sc.steps.len()),
                    );
                    ok = false;
                }
                let mut last = 0.0;
                for (i, [t, a, b]) in sc.steps.iter().enumerate() {
                    let field = format!("driver.script.steps[{i}]");
                    if !(t.is_finite() && *t >= last && *t <= MAX_DURATION_S) {
                        c.bad(&field, format!("time {t} s: expected at least {last} s (the previous step's) and at most {MAX_DURATION_S} s"));
                        ok = false;
                    }
                    for (what, v) in [("accel_pct", a), ("brake_pct", b)] {
                        if !(v.is_finite() && (0.0..=100.0).contains(v)) {
                            c.bad(&field, format!("{what} {v}: expected 0 to 100 %"));
                            ok = false;
                        }
                    }
                    last = if t.is_finite() { t.max(last) } else { last };
                }
                ok.then(|| Profile::Script {
                    initial_speed_mps: sc.initial_speed_kph / 3.6,
                    steps: sc
                        .steps
                        .iter()
                        .map(|[t, a, b]| plant::driver::ScriptStep { at_s: *t, accel_pct: *a, brake_pct: *b })
                        .collect(),
                })
            }
        };

        let run = raw.run;
        let ms_per_step = 1000.0 / run.rate_hz;
        if !(run.rate_hz.is_finite() && (1.0..=10.0).contains(&ms_per_step) && ms_per_step.fract() == 0.0) {
            c.bad(
                "run.rate_hz",
                format!(
                    "expected 1000, 500, 250, 200, 125 or 100 Hz (a step of whole milliseconds), got {}",
                    run.rate_hz
                ),
            );
        }
        if let Some(d) = run.duration_s {
            c.above("run.duration_s", d, 0.0, MAX_DURATION_S, " s");
        }
        let t = &run.timing;
        if let Some(l) = t.max_latency_us {
            c.within("run.timing.max_latency_us", l, 0.0, 1e9, " µs");
        }
        c.within("run.timing.max_overrun_ratio", t.max_overrun_ratio, 0.0, 1.0, "");
        if let Some(a) = t.max_command_age_ms {
            c.within("run.timing.max_command_age_ms", a, 0.0, 1e9, " ms");
        }
        let duration = run.duration_s.or_else(|| profile.as_ref().map(Profile::duration_s)).unwrap_or(0.0);
        if run.duration_s.is_none() && profile.is_some() && !(duration > 0.0 && duration <= MAX_DURATION_S) {
            c.bad("driver", format!("the profile lasts {duration} s: at most {MAX_DURATION_S} s (set run.duration_s)"));
        }

        if raw.event.len() > MAX_EVENTS {
            c.bad("event", format!("{} events: at most {MAX_EVENTS}", raw.event.len()));
        }
        for (i, e) in raw.event.iter().enumerate().take(MAX_EVENTS) {
            check_event(&mut c, i, e, duration);
        }

        if raw.fault.len() > MAX_FAULTS {
            c.bad("fault", format!("{} faults: at most {MAX_FAULTS}", raw.fault.len()));
        }
        let mut faults = Vec::new();
        for (i, f) in raw.fault.iter().enumerate().take(MAX_FAULTS) {
            if let Some(f) = check_fault(&mut c, i, f, duration) {
                faults.push(f);
            }
        }

        if raw.expect.len() > MAX_EXPECTS {
            c.bad("expect", format!("{} expectations: at most {MAX_EXPECTS}", raw.expect.len()));
        }
        let mut expects = Vec::new();
        for (i, x) in raw.expect.into_iter().enumerate().take(MAX_EXPECTS) {
            if let Some(x) = check_expect(&mut c, i, x) {
                expects.push(x);
            }
        }

        if !c.problems.is_empty() {
            c.problems.sort_by_key(|p| p.line.unwrap_or(0));
            return Err(ScenarioError { file: file.to_string(), problems: c.problems });
        }
        let Some(profile) = profile else {
            return Err(ScenarioError::whole(file, "no driver profile".into()));
        };
        Ok(Scenario {
            file: file.to_string(),
            name,
            description: raw.description.unwrap_or_default(),
            seed: raw.seed,
            plant,
            plant_file: None,
            profile,
            run,
            events: raw.event,
            faults,
            expects,
        })
    }

    /// Length of the run.
    pub fn duration_s(&self) -> f64 {
        self.run.duration_s.unwrap_or_else(|| self.profile.duration_s())
    }
}

fn check_event(c: &mut Check<'_>, i: usize, e: &EventSpec, duration: f64) {
    let at = |f: &str| format!("event[{i}].{f}");
    match (e.at_s, e.at_m) {
        (Some(t), None) => {
            if c.within(at("at_s"), t, 0.0, MAX_DURATION_S, " s") && t >= duration {
                c.bad(at("at_s"), format!("at {t} s the run ({duration} s) is over: the event would never happen"));
            }
        }
        (None, Some(m)) => {
            c.within(at("at_m"), m, 0.0, 1e7, " m");
        }
        _ => c.bad(format!("event[{i}]"), "set exactly one of at_s or at_m"),
    }
    let actions = [
        e.surface.is_some(),
        e.mu.is_some(),
        e.grade_pct.is_some(),
        e.soc.is_some(),
        e.temperature_degc.is_some(),
        e.battery_resistance_scale.is_some(),
        e.max_charge_a.is_some(),
        e.max_discharge_a.is_some(),
        e.sensor.is_some(),
    ];
    if !actions.contains(&true) {
        c.bad(
            format!("event[{i}]"),
            "nothing to do: expected surface, mu, grade_pct, soc, temperature_degc, battery_resistance_scale, max_charge_a, max_discharge_a or sensor",
        );
    }
    if let Some(s) = e.surface
        && let Err(err) = s.validate("surface")
    {
        c.bad(at("surface"), err.to_string());
    }
    if let Some(mu) = e.mu {
        c.above(at("mu"), mu, 0.0, 2.0, "");
    }
    if let Some(g) = e.grade_pct {
        c.within(at("grade_pct"), g, -50.0, 50.0, " %");
    }
    if let Some(s) = e.soc {
        c.within(at("soc"), s, 0.0, 1.0, "");
    }
    if let Some(t) = e.temperature_degc {
        c.within(at("temperature_degc"), t, -60.0, 100.0, " °C");
    }
    if let Some(r) = e.battery_resistance_scale {
        c.within(at("battery_resistance_scale"), r, 0.01, 100.0, "");
    }
    if let Some(a) = e.max_charge_a {
        c.within(at("max_charge_a"), a, 0.0, 10_000.0, " A");
    }
    if let Some(a) = e.max_discharge_a {
        c.within(at("max_discharge_a"), a, 0.0, 10_000.0, " A");
    }
    if let Some(s) = &e.sensor {
        let sf = |f: &str| format!("event[{i}].sensor.{f}");
        if !s.stuck && s.offset.is_none() && s.noise.is_none() {
            c.bad(format!("event[{i}].sensor"), "expected stuck = true, offset or noise");
        }
        if let Some(o) = s.offset {
            c.within(sf("offset"), o, -1e4, 1e4, "");
        }
        if let Some(n) = s.noise {
            c.within(sf("noise"), n, 0.0, 1e4, "");
        }
        if let Some(u) = s.until_s {
            let start = e.at_s.unwrap_or(0.0);
            if c.within(sf("until_s"), u, 0.0, MAX_DURATION_S, " s") && e.at_s.is_some() && u <= start {
                c.bad(sf("until_s"), format!("must be after the event's at_s ({start} s)"));
            }
        }
    }
}

fn check_fault(c: &mut Check<'_>, i: usize, f: &FaultSpec, duration: f64) -> Option<Fault> {
    let at = |field: &str| format!("fault[{i}].{field}");
    let (message, from_s, until_s) = match f {
        FaultSpec::Drop { message, from_s, until_s, .. }
        | FaultSpec::Delay { message, from_s, until_s, .. }
        | FaultSpec::Duplicate { message, from_s, until_s, .. }
        | FaultSpec::Reorder { message, from_s, until_s }
        | FaultSpec::Corrupt { message, from_s, until_s, .. }
        | FaultSpec::Freeze { message, from_s, until_s }
        | FaultSpec::Babble { message, from_s, until_s, .. }
        | FaultSpec::Silence { message, from_s, until_s }
        | FaultSpec::Masquerade { message, from_s, until_s }
        | FaultSpec::Misaddress { message, from_s, until_s, .. } => (Some(message.as_str()), *from_s, *until_s),
        FaultSpec::BusOff { from_s, until_s } => (None, *from_s, *until_s),
    };
    let mut ok = true;
    if c.within(at("from_s"), from_s, 0.0, MAX_DURATION_S, " s") {
        if from_s >= duration {
            c.bad(at("from_s"), format!("at {from_s} s the run ({duration} s) is over: the fault would never act"));
            ok = false;
        }
    } else {
        ok = false;
    }
    if let Some(u) = until_s {
        if !c.within(at("until_s"), u, 0.0, MAX_DURATION_S, " s") {
            ok = false;
        } else if u <= from_s {
            c.bad(at("until_s"), format!("must be after from_s ({from_s} s)"));
            ok = false;
        }
    }
    let msg = match message {
        None | Some("*") => None,
        Some(name) => match message_by_name(name) {
            Some(m) if m.id == PlantStep::ID => {
                c.bad(at("message"), "PlantStep is the lockstep clock, not a fault target");
                return None;
            }
            Some(m) => Some(m),
            None => {
                let names: Vec<&str> = MESSAGES.iter().filter(|m| m.id != PlantStep::ID).map(|m| m.name).collect();
                c.bad(
                    at("message"),
                    format!("{name:?} is not in regen.dbc: expected \"*\" or one of {}", names.join(", ")),
                );
                return None;
            }
        },
    };
    let need_one = |c: &mut Check<'_>, kind: &str| {
        if msg.is_none() {
            c.bad(at("message"), format!("{kind}: name the message it acts on (not \"*\")"));
        }
    };
    let kind = match f {
        FaultSpec::Drop { probability, burst, .. } => match (probability, burst) {
            (Some(p), None) => {
                c.within(at("probability"), *p, 0.0, 1.0, "").then_some(FaultKind::Drop(DropMode::Probability(*p)))
            }
            (None, Some(b)) if *b >= 1 => Some(FaultKind::Drop(DropMode::Burst(*b))),
            (None, Some(_)) => {
                c.bad(at("burst"), "expected at least 1 frame");
                None
            }
            _ => {
                c.bad(format!("fault[{i}]"), "drop: set exactly one of probability or burst");
                None
            }
        },
        FaultSpec::Delay { delay_ms, .. } => c
            .above(at("delay_ms"), *delay_ms, 0.0, 10_000.0, " ms")
            .then(|| FaultKind::Delay { delay_us: (delay_ms * 1000.0).round() as u64 }),
        FaultSpec::Duplicate { probability, .. } => c
            .within(at("probability"), *probability, 0.0, 1.0, "")
            .then_some(FaultKind::Duplicate { probability: *probability }),
        FaultSpec::Reorder { .. } => Some(FaultKind::Reorder),
        FaultSpec::Corrupt { probability, .. } => c
            .within(at("probability"), *probability, 0.0, 1.0, "")
            .then_some(FaultKind::Corrupt { probability: *probability }),
        FaultSpec::Freeze { .. } => Some(FaultKind::Freeze),
        FaultSpec::Babble { rate_per_ms, .. } => {
            need_one(c, "babble");
            if !(1..=8).contains(rate_per_ms) {
                c.bad(at("rate_per_ms"), format!("expected 1..8 frames per millisecond (got {rate_per_ms})"));
                None
            } else {
                Some(FaultKind::Babble { rate_per_ms: *rate_per_ms })
            }
        }
        FaultSpec::Silence { .. } => {
            match msg {
                Some(m) if m.sender != "ECU" => {
                    c.bad(
                    at("message"),
                    format!("silence acts on the controller's frames: {} is the plant's (use drop with probability = 1)", m.name),
                );
                    None
                }
                _ => Some(FaultKind::Silence),
            }
        }
        FaultSpec::BusOff { .. } => Some(FaultKind::BusOff),
        FaultSpec::Masquerade { .. } => {
            need_one(c, "masquerade");
            Some(FaultKind::Masquerade)
        }
        FaultSpec::Misaddress { as_message, .. } => {
            need_one(c, "misaddress");
            match message_by_name(as_message) {
                Some(t) if t.id == PlantStep::ID => {
                    c.bad(at("as_message"), "PlantStep is the lockstep clock, not a fault target");
                    None
                }
                Some(t) if msg.is_some_and(|m| m.id == t.id) => {
                    c.bad(at("as_message"), "must differ from message");
                    None
                }
                Some(t) if msg.is_some_and(|m| m.sender != t.sender) => {
                    c.bad(
                        at("as_message"),
                        format!("must be sent by the same node as message ({})", msg.map_or("", |m| m.sender)),
                    );
                    None
                }
                Some(t) => Some(FaultKind::Misaddress { as_message: t }),
                None => {
                    c.bad(at("as_message"), format!("{as_message:?} is not in regen.dbc"));
                    None
                }
            }
        }
    };
    let kind = kind?;
    (ok && (msg.is_some()
        || !matches!(kind, FaultKind::Babble { .. } | FaultKind::Masquerade | FaultKind::Misaddress { .. })))
    .then_some(Fault { kind, message: msg, from_s, until_s })
}

fn check_expect(c: &mut Check<'_>, i: usize, x: ExpectSpec) -> Option<Expect> {
    let at = |f: &str| format!("expect[{i}].{f}");
    let mut ok = true;
    for (f, v) in [("min", x.min), ("max", x.max), ("from_s", x.from_s), ("until_s", x.until_s)] {
        if let Some(v) = v
            && !v.is_finite()
        {
            c.bad(at(f), format!("expected a finite number (got {v})"));
            ok = false;
        }
    }
    if x.min.is_none() && x.max.is_none() {
        c.bad(format!("expect[{i}]"), "expected a bound: min, max or both");
        ok = false;
    }
    if let (Some(lo), Some(hi)) = (x.min, x.max)
        && lo > hi
    {
        c.bad(at("min"), format!("min ({lo}) is above max ({hi}): nothing could pass"));
        ok = false;
    }
    if let (Some(f), Some(u)) = (x.from_s, x.until_s)
        && f >= u
    {
        c.bad(at("until_s"), format!("the window {f}..{u} s is empty or reversed"));
        ok = false;
    }
    let target = match (x.metric, x.signal) {
        (Some(m), None) => {
            if x.from_s.is_some() || x.until_s.is_some() {
                c.bad(at("from_s"), "a window (from_s, until_s) bounds a signal, not a metric");
                ok = false;
            }
            ExpectTarget::Metric(m)
        }
        (None, Some(signal)) => ExpectTarget::Signal { signal, from_s: x.from_s, until_s: x.until_s },
        _ => {
            c.bad(format!("expect[{i}]"), "set exactly one of metric or signal");
            return None;
        }
    };
    ok.then_some(Expect { name: x.name, target, min: x.min, max: x.max })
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
