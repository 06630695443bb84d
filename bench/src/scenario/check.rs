//! The scenario's semantic rules: every value checked against its bounds and against the rest
//! of the file, every problem collected with its line and field (see [`Check`]), so that one
//! pass reports all of them. The types are in `schema`.

use std::path::Path;

use dbc::messages::{MESSAGES, Node, PlantStep};
use dbc::spec::MessageSpec;
use plant::cycles::Cycle;
use plant::driver::Profile;

use super::schema::*;
use super::spans::Lines;
use super::{
    MAX_CYCLE_BYTES, MAX_DURATION_S, MAX_EVENTS, MAX_EXPECTS, MAX_FAULTS, Problem, Scenario, ScenarioError,
    is_safe_name, read_limited, shipped,
};
use crate::adapter::ControllerState;
use crate::record::Column;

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

fn message_by_name(name: &str) -> Option<&'static MessageSpec> {
    MESSAGES.iter().copied().find(|m| m.name == name)
}

/// Runs every semantic rule on `raw`; `problems` (unknown keys) are reported with its own.
pub(super) fn validate(
    raw: RawScenario,
    lines: &Lines<'_>,
    file: &str,
    dir: &Path,
    problems: Vec<Problem>,
) -> Result<Scenario, ScenarioError> {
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
    let profile = check_driver(&mut c, &raw.driver, g, dir);

    let run = raw.run;
    let ms_per_step = 1000.0 / run.rate_hz;
    if !(run.rate_hz.is_finite() && (1.0..=10.0).contains(&ms_per_step) && ms_per_step.fract() == 0.0) {
        c.bad(
            "run.rate_hz",
            format!("expected 1000, 500, 250, 200, 125 or 100 Hz (a step of whole milliseconds), got {}", run.rate_hz),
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
    let mut events = raw.event;
    for (i, e) in events.iter_mut().enumerate().take(MAX_EVENTS) {
        check_event(&mut c, i, e, duration);
    }

    if raw.fault.len() > MAX_FAULTS {
        c.bad("fault", format!("{} faults: at most {MAX_FAULTS}", raw.fault.len()));
    }
    let mut faults = Vec::new();
    for (i, f) in raw.fault.iter().enumerate().take(MAX_FAULTS) {
        if let Some(f) = check_fault(&mut c, i, f, duration, false) {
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
        events,
        faults,
        expects,
    })
}

/// The driver's profile from `[driver]`, each value within its bounds (`g` turns a braking
/// strength z into a deceleration); `None` after a problem.
fn check_driver(c: &mut Check<'_>, driver: &DriverSpec, g: f64, dir: &Path) -> Option<Profile> {
    match driver {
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
                c.bad("driver.script.steps", format!("expected 1 to {MAX_SCRIPT_STEPS} steps, got {}", sc.steps.len()));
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
    }
}

/// A trigger's fields, at `field`, validated: exactly one condition, a known column, state or
/// fault bit, finite thresholds and times.
fn check_trigger(c: &mut Check<'_>, field: &str, t: &TriggerSpec) -> Option<Trigger> {
    let at = |f: &str| format!("{field}.{f}");
    let mut ok = true;
    let hold_us = match t.for_ms {
        None => 0,
        Some(ms) => {
            ok &= c.within(at("for_ms"), ms, 0.0, MAX_DURATION_S * 1000.0, " ms");
            (ms * 1000.0).round() as u64
        }
    };
    let hysteresis = match t.hysteresis {
        None => 0.0,
        Some(h) => {
            ok &= c.within(at("hysteresis"), h, 0.0, 1e9, "");
            h
        }
    };
    let condition = match (&t.signal, &t.controller_state, &t.controller_fault) {
        (Some(name), None, None) => {
            let column = Column::from_name(name);
            if column.is_none() {
                let names: Vec<&str> = Column::ALL.iter().map(|c| c.name()).collect();
                c.bad(
                    at("signal"),
                    format!("{name:?} is not a signal: expected a column of signals.csv ({})", names.join(", ")),
                );
            }
            let threshold = match (t.above, t.below) {
                (Some(v), None) | (None, Some(v)) => {
                    ok &= c.within(if t.above.is_some() { at("above") } else { at("below") }, v, -1e12, 1e12, "");
                    Some(v)
                }
                _ => {
                    c.bad(field, "a signal's trigger takes exactly one of above or below");
                    None
                }
            };
            match (column, threshold) {
                (Some(column), Some(threshold)) if t.above.is_some() => {
                    Some(Condition::Above { column, threshold, hysteresis })
                }
                (Some(column), Some(threshold)) => Some(Condition::Below { column, threshold, hysteresis }),
                _ => None,
            }
        }
        (None, Some(state), None) => {
            let found = ControllerState::ALL.iter().copied().find(|s| s.label() == state);
            if found.is_none() {
                let names: Vec<&str> = ControllerState::ALL.iter().map(|s| s.label()).collect();
                c.bad(at("controller_state"), format!("{state:?}: expected one of {}", names.join(", ")));
            }
            found.map(Condition::ControllerState)
        }
        (None, None, Some(name)) => {
            let names = crate::adapter::FaultBits::NAMES;
            let bit = names.iter().position(|n| n == name);
            if bit.is_none() {
                c.bad(at("controller_fault"), format!("{name:?}: expected one of {}", names.join(", ")));
            }
            bit.map(|b| Condition::ControllerFault { bit: b as u8, name: names[b] })
        }
        _ => {
            c.bad(field, "expected exactly one of signal (with above or below), controller_state or controller_fault");
            None
        }
    };
    if t.signal.is_none() && (t.above.is_some() || t.below.is_some() || t.hysteresis.is_some()) {
        c.bad(field, "above, below and hysteresis belong to a signal's trigger");
        ok = false;
    }
    let condition = condition?;
    ok.then_some(Trigger { condition, not: t.not, hold_us })
}

fn check_event(c: &mut Check<'_>, i: usize, e: &mut EventSpec, duration: f64) {
    let at = |f: &str| format!("event[{i}].{f}");
    if let Some(w) = &e.when {
        e.trigger = check_trigger(c, &at("when"), w);
    }
    match (e.at_s, e.at_m) {
        (None, None) if e.when.is_some() => {}
        (Some(_), _) | (_, Some(_)) if e.when.is_some() => {
            c.bad(format!("event[{i}]"), "set exactly one of at_s, at_m or when");
        }
        (Some(t), None) => {
            if c.within(at("at_s"), t, 0.0, MAX_DURATION_S, " s") && t >= duration {
                c.bad(at("at_s"), format!("at {t} s the run ({duration} s) is over: the event would never happen"));
            }
        }
        (None, Some(m)) => {
            c.within(at("at_m"), m, 0.0, 1e7, " m");
        }
        _ => c.bad(format!("event[{i}]"), "set exactly one of at_s, at_m or when"),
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

fn check_fault(c: &mut Check<'_>, i: usize, f: &FaultSpec, duration: f64, now: bool) -> Option<Fault> {
    let at = |field: &str| format!("fault[{i}].{field}");
    let (when, stop_when, for_s) = f.triggers();
    let start = when.map(|w| check_trigger(c, &at("when"), w));
    let stop = stop_when.map(|w| check_trigger(c, &at("stop_when"), w));
    if stop_when.is_some() && when.is_none() {
        c.bad(at("stop_when"), "stop_when closes a window that when opens: set when too");
    }
    let for_us = match for_s {
        None => None,
        // Injected at run time, a window opens now: for_s is its length from now.
        Some(d) if when.is_none() && !now => {
            c.bad(
                at("for_s"),
                format!("for_s ({d} s) is the length of a window that when opens: set when, or until_s"),
            );
            None
        }
        Some(d) => c.above(at("for_s"), d, 0.0, MAX_DURATION_S, " s").then(|| (d * 1e6).round() as u64),
    };
    if matches!(start, Some(None)) || matches!(stop, Some(None)) {
        return None;
    }
    let (message, from_s, until_s) = match f {
        FaultSpec::Drop { message, from_s, until_s, .. }
        | FaultSpec::Delay { message, from_s, until_s, .. }
        | FaultSpec::Duplicate { message, from_s, until_s, .. }
        | FaultSpec::Reorder { message, from_s, until_s, .. }
        | FaultSpec::Corrupt { message, from_s, until_s, .. }
        | FaultSpec::Freeze { message, from_s, until_s, .. }
        | FaultSpec::Babble { message, from_s, until_s, .. }
        | FaultSpec::Silence { message, from_s, until_s, .. }
        | FaultSpec::Masquerade { message, from_s, until_s, .. }
        | FaultSpec::Misaddress { message, from_s, until_s, .. } => (Some(message.as_str()), *from_s, *until_s),
        FaultSpec::BusOff { from_s, until_s, .. } => (None, *from_s, *until_s),
    };
    let mut ok = true;
    if when.is_some() && from_s != 0.0 {
        c.bad(at("from_s"), "set from_s or when, not both");
        ok = false;
    }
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
                Some(m) if Node::of(m) != Some(Node::Ecu) => {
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
    .then_some(Fault { kind, message: msg, from_s, until_s, start: start.flatten(), stop: stop.flatten(), for_us })
}

/// Events and faults for a run that is under way (the Python package's `inject`): the same rules
/// as a scenario's, except that an event takes no `at_s` or `at_m` (it acts at the next step, or
/// when its `when` fires) and a fault no `from_s` (its window opens at the next step, or when its
/// `when` fires).
pub(super) fn injection(
    raw: RawInjection,
    lines: &Lines<'_>,
    file: &str,
    problems: Vec<Problem>,
) -> Result<Vec<Injected>, ScenarioError> {
    let mut c = Check { lines, problems };
    let mut out = Vec::new();
    if raw.event.len() > MAX_EVENTS {
        c.bad("event", format!("{} events: at most {MAX_EVENTS} at once", raw.event.len()));
    }
    if raw.fault.len() > MAX_FAULTS {
        c.bad("fault", format!("{} faults: at most {MAX_FAULTS} at once", raw.fault.len()));
    }
    for (i, mut e) in raw.event.into_iter().enumerate().take(MAX_EVENTS) {
        if e.at_s.is_some() || e.at_m.is_some() {
            c.bad(
                format!("event[{i}]"),
                "an event injected at run time acts at the next step, or when its when fires: no at_s or at_m",
            );
            continue;
        }
        let now = e.when.is_none();
        if now {
            e.at_s = Some(0.0);
        }
        check_event(&mut c, i, &mut e, MAX_DURATION_S + 1.0);
        if now {
            e.at_s = None;
        }
        out.push(Injected::Event(Box::new(e)));
    }
    for (i, f) in raw.fault.iter().enumerate().take(MAX_FAULTS) {
        if f.from_s() != 0.0 {
            c.bad(
                format!("fault[{i}].from_s"),
                "a fault injected at run time opens at the next step, or when its when fires: no from_s",
            );
            continue;
        }
        if let Some(fault) = check_fault(&mut c, i, f, MAX_DURATION_S + 1.0, true) {
            out.push(Injected::Fault(fault));
        }
    }
    if out.is_empty() && c.problems.is_empty() {
        c.bad("", "nothing to inject: expected an [[event]] or a [[fault]]");
    }
    if c.problems.is_empty() {
        Ok(out)
    } else {
        c.problems.sort_by_key(|p| p.line.unwrap_or(0));
        Err(ScenarioError { file: file.to_string(), problems: c.problems })
    }
}

/// A trigger on its own (the Python package's `run_until`), by the scenario's rules.
pub(super) fn trigger(
    raw: &TriggerSpec,
    lines: &Lines<'_>,
    file: &str,
    problems: Vec<Problem>,
) -> Result<Trigger, ScenarioError> {
    let mut c = Check { lines, problems };
    let t = check_trigger(&mut c, "when", raw);
    match t {
        Some(t) if c.problems.is_empty() => Ok(t),
        _ => Err(ScenarioError { file: file.to_string(), problems: c.problems }),
    }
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
