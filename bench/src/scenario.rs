//! Scenario files: what to drive, what to change, what to break, and what must hold.
//!
//! The format is documented in `scenarios/README.md`. Loading never half-succeeds: syntax and type
//! errors come from the TOML parser with their line; every semantic check (exactly one trigger per
//! event, a fault's kind with its parameters, an expectation with a bound) names the file, the
//! line of the entry, the entry, and what was expected.

use std::path::{Path, PathBuf};

use regen_plant::PlantParams;
use regen_plant::cycles::Cycle;
use regen_plant::driver::Profile;
use regen_plant::tyre::Surface;
use serde::Deserialize;
use toml::Spanned;

use crate::BenchError;

/// The driver's profile: exactly one of the four.
#[derive(Clone, Debug, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct DriverSpec {
    /// A built-in cycle: ece15, advisor-ece, eudc, nedc.
    pub cycle: Option<String>,
    /// A cycle from a CSV file (relative to the scenario file).
    pub csv: Option<PathBuf>,
    /// A braking event.
    pub braking: Option<BrakingSpec>,
    /// A fixed brake pedal from a speed.
    pub pedal: Option<PedalSpec>,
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

/// Initial battery state.
#[derive(Clone, Debug, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct InitialSpec {
    /// SOC 0..1.
    pub soc: Option<f64>,
    /// Pack and ambient temperature.
    pub temperature_degc: Option<f64>,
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
    pub strategy: String,
}

impl Default for RunSpec {
    fn default() -> Self {
        Self { rate_hz: 1000.0, duration_s: None, strategy: "paper".into() }
    }
}

/// A sensor fault.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SensorFault {
    /// wheel_speed_front, wheel_speed_rear, brake_pedal, accel_pedal, motor_speed, soc.
    pub signal: String,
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

/// A bus fault, on one message (or `*`) over a time window.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct FaultSpec {
    /// drop, delay, duplicate, reorder, corrupt, freeze, babble, silence, bus_off.
    pub kind: String,
    /// DBC message name, or `*` for every message of its direction (not for silence/bus_off).
    #[serde(default = "star")]
    pub message: String,
    /// Start.
    #[serde(default)]
    pub from_s: f64,
    /// End (default: the end of the run).
    pub until_s: Option<f64>,
    /// drop: probability per frame.
    pub probability: Option<f64>,
    /// drop: drop this many frames in a row, once.
    pub burst: Option<u32>,
    /// delay: how long.
    pub delay_ms: Option<f64>,
    /// babble: frames per millisecond.
    pub rate_per_ms: Option<u32>,
}

fn star() -> String {
    "*".into()
}

/// Something that must hold.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ExpectSpec {
    /// Name in reports (default: derived).
    pub name: Option<String>,
    /// A summary metric (`energy.recovery_ratio`, `max_front_slip`, …).
    pub metric: Option<String>,
    /// A recorded signal, bounded over a window.
    pub signal: Option<String>,
    /// Window start (signals).
    pub from_s: Option<f64>,
    /// Window end (signals).
    pub until_s: Option<f64>,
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
    driver: Spanned<DriverSpec>,
    #[serde(default)]
    initial: InitialSpec,
    #[serde(default)]
    run: RunSpec,
    plant: Option<toml::Table>,
    #[serde(default)]
    event: Vec<Spanned<EventSpec>>,
    #[serde(default)]
    fault: Vec<Spanned<FaultSpec>>,
    #[serde(default)]
    expect: Vec<Spanned<ExpectSpec>>,
}

/// A validated scenario.
#[derive(Clone, Debug)]
pub struct Scenario {
    /// File it came from (`<builtin>` for generated ones).
    pub file: String,
    /// Name.
    pub name: String,
    /// Description.
    pub description: String,
    /// Seed of every random choice (overridable with --seed).
    pub seed: u64,
    /// Plant parameters with overrides and initial state applied.
    pub plant: PlantParams,
    /// Driver profile.
    pub profile: Profile,
    /// Run settings.
    pub run: RunSpec,
    /// Plant events, sorted by trigger.
    pub events: Vec<EventSpec>,
    /// Bus faults.
    pub faults: Vec<FaultSpec>,
    /// Expectations.
    pub expects: Vec<ExpectSpec>,
}

/// Fault kinds and the directions they act on.
pub const FAULT_KINDS: &[&str] =
    &["drop", "delay", "duplicate", "reorder", "corrupt", "freeze", "babble", "silence", "bus_off"];

/// Signals an expectation can bound (recorded every step).
pub const SIGNALS: &[&str] = &[
    "speed_kph",
    "front_slip",
    "rear_slip",
    "soc",
    "pack_current_a",
    "charge_over_limit_a",
    "dc_link_voltage_v",
    "armature_current_a",
    "boost_duty",
    "friction_front_nm",
    "friction_rear_nm",
    "motor_torque_nm",
    "plant_safe_state",
    "controller_safe_state",
];

fn line_of(text: &str, offset: usize) -> usize {
    text[..offset.min(text.len())].bytes().filter(|&b| b == b'\n').count() + 1
}

impl Scenario {
    /// Reads and validates a scenario file.
    pub fn load(path: &Path) -> Result<Self, BenchError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| BenchError::Input(format!("{file}: cannot read: {e}")))?;
        Self::parse(&text, &file, path.parent().unwrap_or(Path::new(".")))
    }

    /// Parses scenario text; `dir` resolves relative paths (CSV cycles).
    pub fn parse(text: &str, file: &str, dir: &Path) -> Result<Self, BenchError> {
        let raw: RawScenario = toml::from_str(text).map_err(|e| {
            let line = e.span().map(|s| line_of(text, s.start));
            let msg = e.message().to_string();
            BenchError::Input(match line {
                Some(l) => format!("{file}:{l}: {msg}"),
                None => format!("{file}: {msg}"),
            })
        })?;
        let at = |span: std::ops::Range<usize>| line_of(text, span.start);
        let bad =
            |line: usize, what: &str, problem: String| BenchError::Input(format!("{file}:{line}: {what}: {problem}"));

        // Plant parameters: the paper's vehicle with the [plant] table's overrides.
        let mut plant = match &raw.plant {
            Some(t) => PlantParams::from_toml_str(&toml::to_string(t).unwrap_or_default(), file)
                .map_err(|e| BenchError::Input(format!("{file}: [plant] {e}")))?,
            None => PlantParams::default(),
        };
        if let Some(soc) = raw.initial.soc {
            plant.battery.initial_soc = soc;
        }
        if let Some(t) = raw.initial.temperature_degc {
            plant.battery.initial_temperature_degc = t;
            plant.battery.ambient_temperature_degc = t;
        }
        plant.validate().map_err(|e| BenchError::Input(format!("{file}: [initial] or [plant]: {e}")))?;

        // Driver.
        let dline = at(raw.driver.span());
        let d = raw.driver.into_inner();
        let given =
            [d.cycle.is_some(), d.csv.is_some(), d.braking.is_some(), d.pedal.is_some()].iter().filter(|x| **x).count();
        if given != 1 {
            return Err(bad(
                dline,
                "[driver]",
                format!("set exactly one of cycle, csv, braking, pedal ({given} given)"),
            ));
        }
        let g = plant.vehicle.gravity_mps2;
        let profile = if let Some(name) = &d.cycle {
            Profile::Cycle(Cycle::by_name(name).ok_or_else(|| {
                bad(
                    dline,
                    "[driver] cycle",
                    format!("unknown cycle {name:?}: expected one of {}", Cycle::NAMES.join(", ")),
                )
            })?)
        } else if let Some(csv) = &d.csv {
            let p = dir.join(csv);
            let t =
                std::fs::read_to_string(&p).map_err(|e| bad(dline, "[driver] csv", format!("{}: {e}", p.display())))?;
            Profile::Cycle(
                Cycle::from_csv(&csv.display().to_string(), &t, &p.display().to_string())
                    .map_err(|e| BenchError::Input(e.to_string()))?,
            )
        } else if let Some(b) = &d.braking {
            let decel = match (b.z, b.deceleration_mps2) {
                (Some(z), None) => z * g,
                (None, Some(a)) => a,
                _ => return Err(bad(dline, "[driver.braking]", "set exactly one of z or deceleration_mps2".into())),
            };
            let valid = decel > 0.0
                && decel <= 15.0
                && b.initial_speed_kph > 0.0
                && b.initial_speed_kph <= 250.0
                && b.cruise_s >= 0.0;
            if !valid {
                return Err(bad(
                    dline,
                    "[driver.braking]",
                    "expected 0 < deceleration ≤ 15 m/s², 0 < initial_speed_kph ≤ 250, cruise_s ≥ 0".into(),
                ));
            }
            Profile::Braking {
                initial_speed_mps: b.initial_speed_kph / 3.6,
                deceleration_mps2: decel,
                cruise_s: b.cruise_s,
            }
        } else if let Some(pd) = &d.pedal {
            let valid = (0.0..=100.0).contains(&pd.brake_pct) && pd.initial_speed_kph > 0.0 && pd.at_s >= 0.0;
            if !valid {
                return Err(bad(
                    dline,
                    "[driver.pedal]",
                    "expected brake_pct within 0..100, initial_speed_kph > 0, at_s ≥ 0".into(),
                ));
            }
            Profile::BrakePedal {
                initial_speed_mps: pd.initial_speed_kph / 3.6,
                brake_pct: pd.brake_pct,
                at_s: pd.at_s,
            }
        } else {
            unreachable!("exactly one profile was checked above")
        };

        let run = raw.run;
        let ms_per_step = 1000.0 / run.rate_hz;
        if !(1.0..=10.0).contains(&ms_per_step) || ms_per_step.fract() != 0.0 {
            return Err(BenchError::Input(format!(
                "{file}: [run] rate_hz: expected 1000, 500, 250, 200, 125 or 100 Hz (a step of whole milliseconds), got {}",
                run.rate_hz
            )));
        }
        if let Some(d) = run.duration_s
            && !(d > 0.0 && d <= 86_400.0)
        {
            return Err(BenchError::Input(format!("{file}: [run] duration_s: expected (0, 86400] s, got {d}")));
        }
        if regen_controller::Strategy::from_name(&run.strategy).is_none() {
            return Err(BenchError::Input(format!("{file}: [run] strategy: unknown {:?}", run.strategy)));
        }

        let mut events = Vec::new();
        for (i, e) in raw.event.into_iter().enumerate() {
            let line = at(e.span());
            let e = e.into_inner();
            let what = format!("event[{i}]");
            if e.at_s.is_some() == e.at_m.is_some() {
                return Err(bad(line, &what, "set exactly one of at_s or at_m".into()));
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
                return Err(bad(line, &what, "nothing to do: expected surface, mu, grade_pct, soc, temperature_degc, battery_resistance_scale, max_charge_a, max_discharge_a or sensor".into()));
            }
            if let Some(mu) = e.mu
                && !(mu > 0.0 && mu <= 2.0)
            {
                return Err(bad(line, &what, format!("mu must be within (0, 2] (got {mu})")));
            }
            if let Some(soc) = e.soc
                && !(0.0..=1.0).contains(&soc)
            {
                return Err(bad(line, &what, format!("soc must be within 0..1 (got {soc})")));
            }
            if let Some(s) = &e.sensor {
                const SENSORS: &[&str] =
                    &["wheel_speed_front", "wheel_speed_rear", "brake_pedal", "accel_pedal", "motor_speed", "soc"];
                if !SENSORS.contains(&s.signal.as_str()) {
                    return Err(bad(
                        line,
                        &what,
                        format!("sensor signal {:?}: expected one of {}", s.signal, SENSORS.join(", ")),
                    ));
                }
                if !s.stuck && s.offset.is_none() && s.noise.is_none() {
                    return Err(bad(line, &what, "sensor: expected stuck = true, offset or noise".into()));
                }
            }
            events.push(e);
        }

        let mut faults = Vec::new();
        for (i, f) in raw.fault.into_iter().enumerate() {
            let line = at(f.span());
            let f = f.into_inner();
            let what = format!("fault[{i}]");
            if !FAULT_KINDS.contains(&f.kind.as_str()) {
                return Err(bad(line, &what, format!("kind {:?}: expected one of {}", f.kind, FAULT_KINDS.join(", "))));
            }
            if f.message != "*" && regen_dbc::messages::MESSAGES.iter().all(|m| m.name != f.message) {
                return Err(bad(line, &what, format!("message {:?} is not in regen.dbc", f.message)));
            }
            if f.message == "PlantStep" {
                return Err(bad(line, &what, "PlantStep is the lockstep clock, not a fault target".into()));
            }
            match f.kind.as_str() {
                "drop" if f.probability.is_none() == f.burst.is_none() => {
                    return Err(bad(line, &what, "drop: set exactly one of probability or burst".into()));
                }
                "drop" if f.probability.is_some_and(|p| !(0.0..=1.0).contains(&p)) => {
                    return Err(bad(line, &what, "drop: probability must be within 0..1".into()));
                }
                "delay" if !f.delay_ms.is_some_and(|d| d > 0.0 && d <= 10_000.0) => {
                    return Err(bad(line, &what, "delay: expected delay_ms within (0, 10000]".into()));
                }
                "babble" if !f.rate_per_ms.is_some_and(|r| (1..=8).contains(&r)) => {
                    return Err(bad(line, &what, "babble: expected rate_per_ms within 1..8".into()));
                }
                "babble" if f.message == "*" => {
                    return Err(bad(line, &what, "babble: name the message whose id floods the bus".into()));
                }
                _ => {}
            }
            if f.until_s.is_some_and(|u| u <= f.from_s) {
                return Err(bad(line, &what, "until_s must be after from_s".into()));
            }
            faults.push(f);
        }

        let mut expects = Vec::new();
        for (i, x) in raw.expect.into_iter().enumerate() {
            let line = at(x.span());
            let x = x.into_inner();
            let what = format!("expect[{i}]");
            if x.metric.is_some() == x.signal.is_some() {
                return Err(bad(line, &what, "set exactly one of metric or signal".into()));
            }
            if x.min.is_none() && x.max.is_none() {
                return Err(bad(line, &what, "expected a bound: min, max or both".into()));
            }
            if let Some(s) = &x.signal
                && !SIGNALS.contains(&s.as_str())
            {
                return Err(bad(line, &what, format!("signal {s:?}: expected one of {}", SIGNALS.join(", "))));
            }
            if let Some(m) = &x.metric
                && !crate::expect::METRICS.contains(&m.as_str())
            {
                return Err(bad(
                    line,
                    &what,
                    format!("metric {m:?}: expected one of {}", crate::expect::METRICS.join(", ")),
                ));
            }
            expects.push(x);
        }

        let stem = Path::new(file).file_stem().map_or_else(|| "scenario".into(), |s| s.to_string_lossy().into_owned());
        Ok(Scenario {
            file: file.to_string(),
            name: raw.name.unwrap_or(stem),
            description: raw.description.unwrap_or_default(),
            seed: raw.seed,
            plant,
            profile,
            run,
            events,
            faults,
            expects,
        })
    }

    /// Length of the run.
    pub fn duration_s(&self) -> f64 {
        self.run.duration_s.unwrap_or_else(|| self.profile.duration_s())
    }
}
