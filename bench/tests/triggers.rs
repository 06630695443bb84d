//! Events and faults that start and stop on the car's state (issue 35): a trigger fires on the
//! record of the step that satisfied it for its hold time, its action takes effect at the next
//! step, and the evidence says when and why. Also: what a run-time injection may say, checked by
//! the scenario's rules.

#![allow(clippy::unwrap_used)] // test code: a failed unwrap is a failed test

use std::path::Path;

use bench::port::{BuiltinVirtual, calibration};
use bench::record::{Column, StepRecord};
use bench::run::{Command, Observer, RunOptions, RunResult, StopFlag, run};
use bench::scenario::{Injected, Scenario};

const BRAKE: &str = "[driver]\nbraking = { initial_speed_kph = 60, z = 0.3, cruise_s = 1.0 }\n[run]\nduration_s = 6\n";

fn parse(extra: &str) -> Result<Scenario, bench::scenario::ScenarioError> {
    Scenario::parse(&format!("{BRAKE}{extra}"), "t.toml", Path::new("."))
}

/// Keeps every step's record, and hands the run whatever `inject` holds at its step.
#[derive(Default)]
struct Keep {
    rows: Vec<StepRecord>,
    inject: Vec<(u64, Command)>,
}

impl Observer for Keep {
    fn on_step(&mut self, r: &StepRecord) -> Result<(), bench::BenchError> {
        self.rows.push(*r);
        Ok(())
    }
    fn wants_commands(&self) -> bool {
        !self.inject.is_empty()
    }
    fn commands(&mut self, k: u64, out: &mut Vec<Command>) {
        while self.inject.first().is_some_and(|(at, _)| *at == k) {
            out.push(self.inject.remove(0).1);
        }
    }
}

fn run_keep(scn: &Scenario, obs: &mut Keep) -> RunResult {
    let mut port = BuiltinVirtual::new(calibration(&scn.plant), scn.run.strategy.strategy(), None);
    let opts = RunOptions { mode: bench::plan::Mode::Lockstep, seed: 1, rate_hz: 1000.0, progress: false };
    run(scn, &opts, &mut port, obs, &StopFlag::default()).unwrap()
}

fn problems(extra: &str) -> Vec<(Option<usize>, String, String)> {
    parse(extra).unwrap_err().problems.into_iter().map(|p| (p.line, p.field, p.message)).collect()
}

#[test]
fn ice_comes_when_regen_has_peaked_for_20_ms_and_not_before() {
    let scn =
        parse("[[event]]\nwhen = { signal = \"armature_current_a\", below = -100, for_ms = 20 }\nsurface = \"ice\"\n")
            .unwrap();
    let mut keep = Keep::default();
    let r = run_keep(&scn, &mut keep);
    assert_eq!(r.triggers.len(), 1, "{:?}", r.triggers);
    let fired = &r.triggers[0];
    assert_eq!(fired.what, "event[0] applied");
    assert!(
        fired.why.starts_with("armature_current_a -") && fired.why.ends_with("below -100 for 20 ms"),
        "{}",
        fired.why
    );
    // The condition held, unbroken, over the 20 ms before the firing step's end, and not over
    // any earlier 20 ms window.
    // (The current first dips below -100 A for a few steps at the start of regen: that dip is
    // shorter than the hold and must not fire.)
    let below = |k: usize| keep.rows[k].sensors.armature_current_a < -100.0;
    let first_held = (20..keep.rows.len()).find(|&k| (k - 20..=k).all(below)).unwrap();
    let fire_k = keep.rows.iter().position(|s| (s.t_end_s() - fired.t_s).abs() < 1e-9).unwrap();
    assert_eq!(fire_k, first_held, "fires at the end of the first 20 ms below -100 A");
    let first_below = (0..keep.rows.len()).find(|&k| below(k)).unwrap();
    assert!(first_below + 20 < fire_k, "a shorter dip came first (else this test shows no hold)");
    // The ice is there from the next step, not before.
    let mu = |k: usize| Column::SurfaceMu.value(&keep.rows[k]);
    assert_eq!(mu(fire_k), 1.0);
    assert!((mu(fire_k + 1) - 0.1).abs() < 1e-12, "mu after the trigger: {}", mu(fire_k + 1));
    // Deterministic: the same run twice.
    let mut again = Keep::default();
    assert_eq!(run_keep(&scn, &mut again).triggers, r.triggers);
}

fn record(k: u64, soc: f64) -> StepRecord {
    let sensors = plant::Sensors { soc, ..Default::default() };
    StepRecord {
        k,
        t_s: k as f64 * 1e-3,
        dt_s: 1e-3,
        state: Default::default(),
        sensors,
        pedals_sent: Default::default(),
        pedals_true: Default::default(),
        ref_speed_mps: 0.0,
        actuation: Default::default(),
        controller: Default::default(),
        plant_safe: false,
        fault_active: false,
        locked: (false, false),
        regen_force_n: 0.0,
        friction_force_front_n: 0.0,
        friction_force_rear_n: 0.0,
        demand_force_n: 0.0,
    }
}

/// The step (1 ms each) at which a trigger on `soc` fires over `values`, if any.
fn fires_at(when: &str, values: &[f64]) -> Option<usize> {
    let scn = parse(&format!("[[event]]\nwhen = {when}\nmu = 0.1\n")).unwrap();
    let mut w = bench::scenario::TriggerWatch::new(scn.events[0].trigger.unwrap());
    values.iter().enumerate().position(|(k, v)| w.fires(&record(k as u64, *v), (k as u64 + 1) * 1000))
}

#[test]
fn hold_time_and_hysteresis_as_a_schmitt_trigger() {
    let dip = [0.5, 0.91, 0.92, 0.89, 0.93, 0.94, 0.95, 0.96];
    // Without hysteresis the dip to 0.89 restarts the 3 ms hold: fires 3 ms after 0.93 at k = 4.
    assert_eq!(fires_at("{ signal = \"soc\", above = 0.9, for_ms = 3 }", &dip), Some(7));
    // With 0.02 of hysteresis the dip does not break the hold begun at k = 1.
    assert_eq!(fires_at("{ signal = \"soc\", above = 0.9, for_ms = 3, hysteresis = 0.02 }", &dip), Some(4));
    // Without a hold time, at the first step it holds; inverted, at the first it does not.
    assert_eq!(fires_at("{ signal = \"soc\", above = 0.9 }", &dip), Some(1));
    assert_eq!(fires_at("{ signal = \"soc\", above = 0.9, not = true }", &dip[1..]), Some(2));
    // Inverted with a band: "not above 0.5" holds from a first value below 0.5, as "below 0.5"
    // would; the band applies only once the plain condition has been true.
    assert_eq!(fires_at("{ signal = \"soc\", above = 0.5, hysteresis = 0.1, not = true }", &[0.48, 0.6]), Some(0));
    assert_eq!(fires_at("{ signal = \"soc\", above = 0.5, hysteresis = 0.1, not = true }", &[0.6, 0.45, 0.3]), Some(2));
    // A controller condition is unknown until the controller is heard: inverted, it does not
    // hold either (these records have never heard it).
    assert_eq!(fires_at("{ controller_fault = \"BmsLimit\", not = true }", &[0.5; 20]), None);
    assert_eq!(fires_at("{ controller_state = \"Init\" }", &[0.5; 20]), None);
    // Fires once.
    let scn = parse("[[event]]\nwhen = { signal = \"soc\", above = 0.9 }\nmu = 0.1\n").unwrap();
    let mut w = bench::scenario::TriggerWatch::new(scn.events[0].trigger.unwrap());
    let n = (0..10).filter(|k| w.fires(&record(*k, 0.95), (k + 1) * 1000)).count();
    assert_eq!(n, 1);
}

#[test]
fn a_fault_window_opens_on_a_controller_state_and_closes_on_its_stop() {
    let scn = parse(
        "[[fault]]\nkind = \"drop\"\nmessage = \"EcuFast\"\nprobability = 1.0\nwhen = { controller_state = \"Blended\" }\nstop_when = { signal = \"plant_safe_state\", above = 0.5 }\n",
    )
    .unwrap();
    let mut keep = Keep::default();
    let r = run_keep(&scn, &mut keep);
    assert_eq!(r.triggers.len(), 2, "{:?}", r.triggers);
    assert_eq!(r.triggers[0].what, "fault[0] drop EcuFast opens");
    assert_eq!(r.triggers[0].why, "controller in Blended");
    assert_eq!(r.triggers[1].what, "fault[0] drop EcuFast closes");
    let (open_s, close_s) = (r.triggers[0].t_s, r.triggers[1].t_s);
    // Opened at the first Blended report; closed once the plant took its safe state, within the
    // contract's timeout of EcuFast (command_timeout_ms) plus a step.
    let first_blended = keep.rows.iter().find(|s| s.controller.heard && s.controller.state_code() == 4).unwrap();
    assert!((first_blended.t_end_s() - open_s).abs() < 1e-9);
    let timeout_s = bench::run::command_timeout_ms() / 1000.0;
    assert!(close_s > open_s && close_s - open_s <= timeout_s + 0.002, "{open_s} → {close_s}");
    assert!(r.fault_counts.dropped > 0);
    assert_eq!(r.fault_windows.len(), 1);
    let (label, from, until) = &r.fault_windows[0];
    assert_eq!((label.as_str(), *from, *until), ("drop EcuFast", open_s, close_s));
    // Nothing was dropped outside the window: the plant left its safe state again afterwards.
    assert!(keep.rows.iter().any(|s| s.t_s > close_s + 0.5 && !s.plant_safe));
}

#[test]
fn a_fault_for_a_time_after_its_trigger_and_one_that_never_fires() {
    let scn = parse(
        "[[fault]]\nkind = \"corrupt\"\nmessage = \"PlantChassis\"\nwhen = { signal = \"speed_kph\", below = 40 }\nfor_s = 0.5\n\
         [[fault]]\nkind = \"corrupt\"\nmessage = \"PlantBattery\"\nwhen = { signal = \"speed_kph\", above = 200 }\n",
    )
    .unwrap();
    let r = run_keep(&scn, &mut Keep::default());
    assert_eq!(r.triggers.len(), 1, "{:?}", r.triggers);
    assert_eq!(r.fault_windows.len(), 1, "the window that never opened is not in the report");
    let (_, from, until) = &r.fault_windows[0];
    assert!((until - from - 0.5).abs() < 1e-9, "{from} → {until}");
    assert!(r.metrics.get(bench::metrics::Metric::FaultDetectedMs).is_some());
}

#[test]
fn commands_between_steps_act_at_their_step() {
    let scn = parse("").unwrap();
    let Injected::Event(e) = Scenario::parse_injection("[[event]]\nsoc = 0.95\n", "inject").unwrap().remove(0) else {
        panic!("an event")
    };
    let Injected::Fault(f) =
        Scenario::parse_injection("[[fault]]\nkind = \"silence\"\nfor_s = 0.1\n", "inject").unwrap().remove(0)
    else {
        panic!("a fault")
    };
    let mut keep = Keep { rows: Vec::new(), inject: vec![(1500, Command::Event(e)), (2000, Command::Fault(f))] };
    let r = run_keep(&scn, &mut keep);
    assert!(keep.rows[1499].sensors.soc < 0.9 && (keep.rows[1500].sensors.soc - 0.95).abs() < 1e-3);
    let what: Vec<(&str, f64)> = r.triggers.iter().map(|t| (t.what.as_str(), t.t_s)).collect();
    assert_eq!(what, [("event (injected) applied", 1.5), ("fault (injected) silence * opens", 2.0)]);
    let (_, from, until) = &r.fault_windows[0];
    assert_eq!((*from, *until), (2.0, 2.1));
}

#[test]
fn a_clear_closes_the_open_windows_and_a_trigger_past_its_until_s_opens_none() {
    // fault[0]'s trigger fires at 2.9 s, after its until_s: it does not open, and says so. A
    // clear at 1 s closes fault[1]'s open window and leaves fault[0] waiting on its trigger.
    let scn = parse(
        "[[fault]]\nkind = \"drop\"\nmessage = \"EcuFast\"\nprobability = 1.0\nwhen = { signal = \"speed_kph\", below = 40 }\nuntil_s = 2.0\n\
         [[fault]]\nkind = \"corrupt\"\nmessage = \"PlantBattery\"\nfrom_s = 0.5\nuntil_s = 5\n",
    )
    .unwrap();
    let mut keep = Keep { rows: Vec::new(), inject: vec![(1000, Command::ClearFaults)] };
    let r = run_keep(&scn, &mut keep);
    let what: Vec<&str> = r.triggers.iter().map(|t| t.what.as_str()).collect();
    assert_eq!(
        what,
        ["every open fault closes (1 bus fault windows, 0 sensor faults)", "fault[0] drop EcuFast does not open"],
        "{:?}",
        r.triggers
    );
    assert_eq!(r.fault_counts.dropped, 0);
    // The timed window is reported as it happened: 0.5 s to the clear at 1 s, not to 5 s.
    assert_eq!(r.fault_windows, [("corrupt PlantBattery".to_string(), 0.5, 1.0)]);
}

#[test]
fn a_run_without_triggers_has_none_in_its_result() {
    let scn = parse("[[event]]\nat_s = 2.0\nsoc = 0.9\n").unwrap();
    assert!(run_keep(&scn, &mut Keep::default()).triggers.is_empty());
}

#[test]
fn bad_triggers_name_their_line_field_and_what_was_expected() {
    let p = problems("[[event]]\nwhen = { signal = \"armature_current\", below = -100 }\nmu = 0.1\n");
    assert_eq!(p.len(), 1, "{p:?}");
    assert_eq!((p[0].0, p[0].1.as_str()), (Some(6), "event[0].when.signal"));
    assert!(p[0].2.contains("not a signal") && p[0].2.contains("armature_current_a"), "{}", p[0].2);

    let p = problems("[[event]]\nat_s = 1\nwhen = { signal = \"soc\", above = 0.9, below = 1 }\nmu = 0.1\n");
    let fields: Vec<&str> = p.iter().map(|x| x.1.as_str()).collect();
    assert_eq!(fields, ["event[0]", "event[0].when"], "{p:?}");

    let p = problems("[[event]]\nwhen = { controller_state = \"Braking\", for_ms = -1 }\nmu = 0.1\n");
    let msgs: Vec<&str> = p.iter().map(|x| x.2.as_str()).collect();
    assert!(
        msgs.iter().any(|m| m.contains("expected one of Init, Standby, Drive, Regen, Blended, SafeState, Fault")),
        "{msgs:?}"
    );
    assert!(msgs.iter().any(|m| m.contains("within [0,")), "{msgs:?}");

    let p = problems("[[event]]\nwhen = { controller_fault = \"BmsLimit\", hysteresis = 1 }\nmu = 0.1\n");
    assert!(p.iter().any(|x| x.2.contains("belong to a signal's trigger")), "{p:?}");

    let p = problems(
        "[[fault]]\nkind = \"drop\"\nmessage = \"EcuFast\"\nburst = 3\nfrom_s = 1\nwhen = { signal = \"soc\", above = 0.9 }\n",
    );
    assert_eq!((p[0].1.as_str(), p[0].2.as_str()), ("fault[0].from_s", "set from_s or when, not both"));

    let p = problems(
        "[[fault]]\nkind = \"drop\"\nmessage = \"EcuFast\"\nburst = 3\nstop_when = { signal = \"soc\", above = 0.9 }\nfor_s = 1\n",
    );
    let fields: Vec<&str> = p.iter().map(|x| x.1.as_str()).collect();
    assert_eq!(fields, ["fault[0].stop_when", "fault[0].for_s"], "{p:?}");
}

#[test]
fn a_misspelt_key_inside_a_trigger_or_a_triggered_fault_is_unknown_at_its_line() {
    let p = problems("[[event]]\nwhen = { signal = \"soc\", abov = 0.9 }\nmu = 0.1\n");
    assert_eq!(p[0].0, Some(6), "{p:?}");
    assert!(p[0].2.contains("abov"), "{p:?}");
    let p = problems(
        "[[fault]]\nkind = \"drop\"\nmessage = \"EcuFast\"\nburst = 3\nwhen = { signal = \"soc\", above = 0.9 }\nfor_ss = 1\n",
    );
    assert!(p.iter().any(|x| x.2.contains("for_ss")), "{p:?}");
}

#[test]
fn run_time_injections_are_checked_by_the_scenario_rules() {
    let err = |t: &str| Scenario::parse_injection(t, "inject").unwrap_err().to_string();
    assert!(err("[[event]]\nat_s = 3\nsoc = 0.9\n").contains("no at_s or at_m"));
    assert!(err("[[event]]\nsoc = 1.5\n").contains("event[0].soc"));
    assert!(err("[[fault]]\nkind = \"drop\"\nmessage = \"EcuFast\"\nburst = 2\nfrom_s = 1\n").contains("no from_s"));
    assert!(err("[[fault]]\nkind = \"drop\"\nmessage = \"NoSuch\"\nburst = 2\n").contains("not in regen.dbc"));
    assert!(err("").contains("nothing to inject"));
    assert!(err("[[evnt]]\nsoc = 0.9\n").contains("evnt"));
    let ok = Scenario::parse_injection(
        "[[event]]\nwhen = { signal = \"soc\", above = 0.7 }\nmax_charge_a = 10\n[[fault]]\nkind = \"bus_off\"\nfor_s = 0.2\n",
        "inject",
    )
    .unwrap();
    assert_eq!(ok.len(), 2);
}
