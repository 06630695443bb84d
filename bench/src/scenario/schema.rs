//! The scenario file's schema: the types a file deserialises into, each with the serde rules that
//! make a misplaced or misspelt key an error. What the values must satisfy is in `check`.

use std::path::PathBuf;

use controller::Strategy;
use dbc::spec::MessageSpec;
use plant::PlantParams;
use plant::cycles::Cycle;
use plant::tyre::Surface;
use serde::{Deserialize, Serialize};

use crate::adapter::ControllerState;
use crate::metrics::Metric;
use crate::record::{Column, Signal};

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
    pub(super) fn cycle(self) -> Cycle {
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
pub(super) struct RawDriver {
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
pub(super) const MAX_SCRIPT_STEPS: usize = 10_000;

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
    /// When a condition over the step record holds (instead of `at_s` or `at_m`).
    pub when: Option<TriggerSpec>,
    /// `when`, validated (set by the loader; `None` for a timed or placed event).
    #[serde(skip)]
    pub trigger: Option<Trigger>,
}

/// A condition over the step record, as written:
/// `{ signal = "armature_current_a", below = -100, for_ms = 20, hysteresis = 5 }`,
/// `{ controller_state = "Blended" }` or `{ controller_fault = "BmsLimit", not = true }`.
#[derive(Clone, Debug, Default, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct TriggerSpec {
    /// A column of `signals.csv`, compared with `above` or `below`.
    pub signal: Option<String>,
    /// Holds while the signal is above this.
    pub above: Option<f64>,
    /// Holds while the signal is below this.
    pub below: Option<f64>,
    /// Once holding, it keeps holding until the signal is this far back past the threshold.
    pub hysteresis: Option<f64>,
    /// Holds while the controller reports this state (EcuStatus.ControllerState's DBC label).
    pub controller_state: Option<String>,
    /// Holds while the controller reports this fault bit (EcuStatus.FaultBits' BitNames).
    pub controller_fault: Option<String>,
    /// The condition inverted.
    #[serde(default)]
    pub not: bool,
    /// It must have held for this long, ms, before it fires.
    pub for_ms: Option<f64>,
}

/// What a trigger compares.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Condition {
    /// A column above a threshold (hysteresis below it once holding).
    Above {
        /// The column.
        column: Column,
        /// The threshold.
        threshold: f64,
        /// The release margin.
        hysteresis: f64,
    },
    /// A column below a threshold (hysteresis above it once holding).
    Below {
        /// The column.
        column: Column,
        /// The threshold.
        threshold: f64,
        /// The release margin.
        hysteresis: f64,
    },
    /// The controller in a state (heard on the bus).
    ControllerState(ControllerState),
    /// A fault bit of the controller set (heard on the bus).
    ControllerFault {
        /// The bit.
        bit: u8,
        /// Its name.
        name: &'static str,
    },
}

/// A validated trigger.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Trigger {
    /// What must hold.
    pub condition: Condition,
    /// Inverted.
    pub not: bool,
    /// For how long, µs.
    pub hold_us: u64,
}

impl Trigger {
    /// The plain condition in `r` (before `not`), given what it was at the previous step: a
    /// comparison is a Schmitt trigger, true from the threshold and false again only
    /// `hysteresis` back past it. `None` while it cannot be known: a controller condition before
    /// the controller has been heard.
    pub fn raw(&self, r: &crate::record::StepRecord, raw_was: bool) -> Option<bool> {
        let c = &r.controller;
        match self.condition {
            Condition::Above { column, threshold, hysteresis } => {
                Some(column.value(r) > if raw_was { threshold - hysteresis } else { threshold })
            }
            Condition::Below { column, threshold, hysteresis } => {
                Some(column.value(r) < if raw_was { threshold + hysteresis } else { threshold })
            }
            Condition::ControllerState(s) => c.heard.then_some(c.state == s),
            Condition::ControllerFault { bit, .. } => c.heard.then(|| c.fault_code() & (1 << bit) != 0),
        }
    }

    /// What it is and what it saw, for the evidence: `armature_current_a -101.3 below -100 for 20 ms`.
    pub fn why(&self, r: &crate::record::StepRecord) -> String {
        let not = if self.not { "not " } else { "" };
        let held = if self.hold_us > 0 { format!(" for {} ms", self.hold_us as f64 / 1000.0) } else { String::new() };
        match self.condition {
            Condition::Above { column, threshold, .. } => {
                format!("{} {} {not}above {threshold}{held}", column.name(), column.value(r))
            }
            Condition::Below { column, threshold, .. } => {
                format!("{} {} {not}below {threshold}{held}", column.name(), column.value(r))
            }
            Condition::ControllerState(s) => format!("controller {not}in {}{held}", s.label()),
            Condition::ControllerFault { name, .. } => format!("controller fault {name} {not}set{held}"),
        }
    }
}

/// A trigger being watched through a run: fires once, when its condition has held for its hold
/// time (a step's record is judged at the step's end).
#[derive(Clone, Copy, Debug)]
pub struct TriggerWatch {
    /// The trigger.
    pub trigger: Trigger,
    /// The plain condition at the previous step (false before the first: entering the band
    /// takes the threshold itself, with or without `not`).
    raw_was: bool,
    since_us: Option<u64>,
    fired: bool,
}

impl TriggerWatch {
    /// Watches `trigger`.
    pub fn new(trigger: Trigger) -> Self {
        Self { trigger, raw_was: false, since_us: None, fired: false }
    }

    /// Looks at the record of a step that ended at `end_us`; `true` once, when it fires (a
    /// condition that cannot be known yet does not hold).
    pub fn fires(&mut self, r: &crate::record::StepRecord, end_us: u64) -> bool {
        if self.fired {
            return false;
        }
        let raw = self.trigger.raw(r, self.raw_was);
        self.raw_was = raw.unwrap_or(false);
        if raw.is_some_and(|v| v != self.trigger.not) {
            let since = *self.since_us.get_or_insert(end_us);
            if end_us - since >= self.trigger.hold_us {
                self.fired = true;
                return true;
            }
        } else {
            self.since_us = None;
        }
        false
    }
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
        when: Option<TriggerSpec>,
        stop_when: Option<TriggerSpec>,
        for_s: Option<f64>,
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
        when: Option<TriggerSpec>,
        stop_when: Option<TriggerSpec>,
        for_s: Option<f64>,
        delay_ms: f64,
    },
    /// Frames sent twice (each with `probability`, default 1).
    Duplicate {
        #[serde(default = "star")]
        message: String,
        #[serde(default)]
        from_s: f64,
        until_s: Option<f64>,
        when: Option<TriggerSpec>,
        stop_when: Option<TriggerSpec>,
        for_s: Option<f64>,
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
        when: Option<TriggerSpec>,
        stop_when: Option<TriggerSpec>,
        for_s: Option<f64>,
    },
    /// One bit flipped after the CRC (each frame with `probability`, default 1).
    Corrupt {
        #[serde(default = "star")]
        message: String,
        #[serde(default)]
        from_s: f64,
        until_s: Option<f64>,
        when: Option<TriggerSpec>,
        stop_when: Option<TriggerSpec>,
        for_s: Option<f64>,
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
        when: Option<TriggerSpec>,
        stop_when: Option<TriggerSpec>,
        for_s: Option<f64>,
    },
    /// A flood of random payloads on the message's id from a third node.
    Babble {
        message: String,
        #[serde(default)]
        from_s: f64,
        until_s: Option<f64>,
        when: Option<TriggerSpec>,
        stop_when: Option<TriggerSpec>,
        for_s: Option<f64>,
        rate_per_ms: u32,
    },
    /// Every controller frame (or one controller message) lost.
    Silence {
        #[serde(default = "star")]
        message: String,
        #[serde(default)]
        from_s: f64,
        until_s: Option<f64>,
        when: Option<TriggerSpec>,
        stop_when: Option<TriggerSpec>,
        for_s: Option<f64>,
    },
    /// The plant's node off the bus in both directions.
    BusOff {
        #[serde(default)]
        from_s: f64,
        until_s: Option<f64>,
        when: Option<TriggerSpec>,
        stop_when: Option<TriggerSpec>,
        for_s: Option<f64>,
    },
    /// A third node sends well-formed frames of the message (right CRC, the next counter) with
    /// random signal values, once per cycle.
    Masquerade {
        message: String,
        #[serde(default)]
        from_s: f64,
        until_s: Option<f64>,
        when: Option<TriggerSpec>,
        stop_when: Option<TriggerSpec>,
        for_s: Option<f64>,
    },
    /// The message's payload sent under another message's id (incorrect addressing).
    Misaddress {
        message: String,
        as_message: String,
        #[serde(default)]
        from_s: f64,
        until_s: Option<f64>,
        when: Option<TriggerSpec>,
        stop_when: Option<TriggerSpec>,
        for_s: Option<f64>,
    },
}

impl FaultSpec {
    /// `when`, `stop_when` and `for_s`: when its window opens and closes if a condition says so.
    pub fn triggers(&self) -> (Option<&TriggerSpec>, Option<&TriggerSpec>, Option<f64>) {
        match self {
            FaultSpec::Drop { when, stop_when, for_s, .. }
            | FaultSpec::Delay { when, stop_when, for_s, .. }
            | FaultSpec::Duplicate { when, stop_when, for_s, .. }
            | FaultSpec::Reorder { when, stop_when, for_s, .. }
            | FaultSpec::Corrupt { when, stop_when, for_s, .. }
            | FaultSpec::Freeze { when, stop_when, for_s, .. }
            | FaultSpec::Babble { when, stop_when, for_s, .. }
            | FaultSpec::Silence { when, stop_when, for_s, .. }
            | FaultSpec::BusOff { when, stop_when, for_s, .. }
            | FaultSpec::Masquerade { when, stop_when, for_s, .. }
            | FaultSpec::Misaddress { when, stop_when, for_s, .. } => (when.as_ref(), stop_when.as_ref(), *for_s),
        }
    }

    /// `from_s`.
    pub fn from_s(&self) -> f64 {
        match self {
            FaultSpec::Drop { from_s, .. }
            | FaultSpec::Delay { from_s, .. }
            | FaultSpec::Duplicate { from_s, .. }
            | FaultSpec::Reorder { from_s, .. }
            | FaultSpec::Corrupt { from_s, .. }
            | FaultSpec::Freeze { from_s, .. }
            | FaultSpec::Babble { from_s, .. }
            | FaultSpec::Silence { from_s, .. }
            | FaultSpec::BusOff { from_s, .. }
            | FaultSpec::Masquerade { from_s, .. }
            | FaultSpec::Misaddress { from_s, .. } => *from_s,
        }
    }
}

/// What can be injected into a run under way, as written: `[[event]]` and `[[fault]]` tables.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub(super) struct RawInjection {
    #[serde(default)]
    pub(super) event: Vec<EventSpec>,
    #[serde(default)]
    pub(super) fault: Vec<FaultSpec>,
}

/// An event or a fault for a run under way, validated.
#[derive(Clone, Debug, PartialEq)]
pub enum Injected {
    /// A plant event.
    Event(Box<EventSpec>),
    /// A bus fault.
    Fault(Fault),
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
    /// The window opens when this fires (`from_s` is then 0).
    pub start: Option<Trigger>,
    /// The window closes when this fires.
    pub stop: Option<Trigger>,
    /// The window closes this long after it opened, µs.
    pub for_us: Option<u64>,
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
pub(super) struct ExpectSpec {
    pub(super) name: Option<String>,
    pub(super) metric: Option<Metric>,
    pub(super) signal: Option<Signal>,
    pub(super) from_s: Option<f64>,
    pub(super) until_s: Option<f64>,
    pub(super) min: Option<f64>,
    pub(super) max: Option<f64>,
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
pub(super) struct RawScenario {
    pub(super) name: Option<String>,
    pub(super) description: Option<String>,
    #[serde(default)]
    pub(super) seed: u64,
    pub(super) driver: DriverSpec,
    #[serde(default)]
    pub(super) initial: InitialSpec,
    #[serde(default)]
    pub(super) run: RunSpec,
    #[serde(default)]
    pub(super) plant: PlantParams,
    #[serde(default)]
    pub(super) event: Vec<EventSpec>,
    #[serde(default)]
    pub(super) fault: Vec<FaultSpec>,
    #[serde(default)]
    pub(super) expect: Vec<ExpectSpec>,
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
