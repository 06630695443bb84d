//! The fault-class table of scenarios/README.md is what the bench measures: every communication
//! fault class of ISO 26262-6 Annex D / AUTOSAR E2E is injected into the same drive, and what
//! detected it, how fast, and what the plant and controller did are computed and compared with
//! the table's rows. `HILBENCH_BLESS=1 cargo test -p bench --test fault_classes` rewrites the
//! table from the measurements.

#![allow(clippy::unwrap_used)] // test code: a failed unwrap is a failed test

use std::path::{Path, PathBuf};

use bench::metrics::Metric;
use bench::port::{BuiltinVirtual, calibration};
use bench::run::{Discard, RunOptions, RxCounters, StopFlag, run};
use bench::scenario::Scenario;

/// (class, fault as written in a scenario).
const CLASSES: &[(&str, &str)] = &[
    ("repetition", "kind = \"duplicate\"\nmessage = \"PlantChassis\""),
    ("loss", "kind = \"drop\"\nmessage = \"PlantChassis\"\nburst = 2"),
    ("loss, long", "kind = \"drop\"\nmessage = \"PlantChassis\"\nprobability = 1.0"),
    ("delay", "kind = \"delay\"\nmessage = \"EcuFast\"\ndelay_ms = 20"),
    ("insertion (babble)", "kind = \"babble\"\nmessage = \"PlantChassis\"\nrate_per_ms = 1"),
    ("masquerade", "kind = \"masquerade\"\nmessage = \"PlantChassis\""),
    ("incorrect addressing", "kind = \"misaddress\"\nmessage = \"PlantBattery\"\nas_message = \"PlantChassis\""),
    ("incorrect sequence", "kind = \"reorder\"\nmessage = \"PlantChassis\""),
    ("incorrect sequence, controller", "kind = \"reorder\"\nmessage = \"EcuFast\""),
    ("corruption", "kind = \"corrupt\"\nmessage = \"PlantChassis\""),
    ("freeze (stale data)", "kind = \"freeze\"\nmessage = \"PlantBattery\""),
    ("controller silent", "kind = \"silence\""),
    ("heartbeat lost", "kind = \"silence\"\nmessage = \"EcuStatus\""),
    ("heartbeat frozen", "kind = \"freeze\"\nmessage = \"EcuStatus\""),
    ("plant bus-off", "kind = \"bus_off\""),
];

fn classes_of(c: &RxCounters) -> Vec<&'static str> {
    let mut v = Vec::new();
    for (n, name) in [
        (c.counts.repeated, "REPEATED"),
        (c.counts.lost_frames, "OKSOMELOST"),
        (c.counts.wrong_sequence, "WRONGSEQUENCE"),
        (c.counts.wrong_crc, "WRONGCRC"),
        (c.counts.wrong_length, "wrong length"),
        (c.counts.timeouts, "timeout"),
        (c.counts.unknown_id, "unknown id"),
    ] {
        if n > 0 {
            v.push(name);
        }
    }
    v
}

struct Measured {
    row: String,
    plant_safe: bool,
    detected_ms: Option<f64>,
}

fn row(class: &str, fault: &str) -> String {
    measure(class, fault).row
}

/// Seeds every class runs with: a fault's random choices (which frames, which values) differ per
/// seed, and one lucky seed must not stand for the class (issue 30: a masquerade stopped the car
/// with seed 1 and not with 11 of 20 others).
const SEEDS: u64 = 5;

fn scenario(fault: Option<&str>) -> Scenario {
    let fault = fault.map_or(String::new(), |f| format!("[[fault]]\n{f}\nfrom_s = 2.0\nuntil_s = 3.0\n"));
    let text = format!("[driver]\nbraking = {{ initial_speed_kph = 60, z = 0.2, cruise_s = 1.5 }}\n{fault}");
    Scenario::parse(&text, "class.toml", Path::new(".")).unwrap()
}

fn run_once(scn: &Scenario, seed: u64) -> bench::run::RunResult {
    let mut port = BuiltinVirtual::new(calibration(&scn.plant), scn.run.strategy.strategy(), None);
    let opts = RunOptions { mode: bench::plan::Mode::Lockstep, seed, rate_hz: 1000.0, progress: false };
    run(scn, &opts, &mut port, &mut Discard, &StopFlag::default()).unwrap()
}

fn measure(class: &str, fault: &str) -> Measured {
    let scn = scenario(Some(fault));
    let clean = run_once(&scenario(None), 1).metrics.get(Metric::StoppingDistanceM).unwrap();
    // The post-window phase over every seed: does the car stop, and how much farther than
    // without the fault.
    let (mut stopped, mut worst_extra_m) = (0, 0.0f64);
    for seed in 2..=SEEDS {
        let r = run_once(&scn, seed);
        assert!(r.status.is_completed(), "{class}, seed {seed}: {:?}", r.status);
        if r.metrics.get(Metric::SpeedEndKph).is_some_and(|v| v < 0.5) {
            stopped += 1;
        }
        let d = r.metrics.get(Metric::StoppingDistanceM).unwrap_or(f64::INFINITY);
        worst_extra_m = worst_extra_m.max(d - clean);
    }
    let r = run_once(&scn, 1);
    assert!(r.status.is_completed(), "{class}: {:?}", r.status);
    let mut by = Vec::new();
    for (side, c) in [("controller", r.link.controller_rx.unwrap_or_default()), ("plant", r.link.plant_rx)] {
        let k = classes_of(&c);
        if !k.is_empty() {
            by.push(format!("{side}: {}", k.join(", ")));
        }
    }
    let detected = r.metrics.get(Metric::FaultDetectedMs).map_or("not detected".into(), |ms| format!("{ms:.0} ms"));
    let mut reaction = Vec::new();
    if r.metrics.get(Metric::ControllerSafeState) == Some(1.0) {
        reaction.push("controller safe state");
    }
    if r.metrics.get(Metric::PlantSafeState) == Some(1.0) {
        reaction.push("plant safe state");
    }
    if reaction.is_empty() {
        reaction.push("tolerated");
    }
    if r.metrics.get(Metric::SpeedEndKph).is_some_and(|v| v < 0.5) {
        stopped += 1;
    }
    let d = r.metrics.get(Metric::StoppingDistanceM).unwrap_or(f64::INFINITY);
    worst_extra_m = worst_extra_m.max(d - clean);
    let stops = if stopped == SEEDS { "yes".to_string() } else { format!("no ({stopped} of {SEEDS} seeds)") };
    let farther =
        if worst_extra_m.is_finite() { format!("{:+.1} m", worst_extra_m.max(0.0)) } else { "no stop".into() };
    let fault_cell = fault.replace('\n', ", ");
    let row = format!(
        "| {class} | `{fault_cell}` | {} | {detected} | {} | {stops} | {farther} |",
        if by.is_empty() { "nothing".to_string() } else { by.join("; ") },
        reaction.join(", ")
    );
    Measured {
        row,
        plant_safe: r.metrics.get(Metric::PlantSafeState) == Some(1.0),
        detected_ms: r.metrics.get(Metric::FaultDetectedMs),
    }
}

#[test]
fn after_a_masquerade_the_brakes_hold_and_the_car_stops_as_without_it_on_every_seed() {
    // Regression (issue 30): forged PlantChassis frames pulled the speed estimate up, and once
    // they stopped, slip control kept the brakes released for seconds (12 of 20 seeds).
    let text =
        |fault: &str| format!("[driver]\nbraking = {{ initial_speed_kph = 60, z = 0.5, cruise_s = 1.5 }}\n{fault}");
    let clean = Scenario::parse(&text(""), "clean.toml", Path::new(".")).unwrap();
    let clean_m = run_once(&clean, 1).metrics.get(Metric::StoppingDistanceM).unwrap();
    let forged = Scenario::parse(
        &text("[[fault]]\nkind = \"masquerade\"\nmessage = \"PlantChassis\"\nfrom_s = 2.0\nuntil_s = 3.0\n"),
        "masquerade.toml",
        Path::new("."),
    )
    .unwrap();
    for seed in 1..=12 {
        let r = run_once(&forged, seed);
        let d = r.metrics.get(Metric::StoppingDistanceM);
        assert!(
            d.is_some_and(|d| d < clean_m + 1.0),
            "seed {seed}: stopped in {d:?} m, {clean_m:.1} m without the fault"
        );
    }
}

#[test]
fn a_lost_or_frozen_heartbeat_puts_the_plant_in_its_safe_state_within_its_timeout() {
    // EcuStatus: 20 ms cycle, timeout 10 cycles; frozen, its repeated counter turns it invalid
    // after 3 frames.
    for (fault, within_ms) in
        [("kind = \"silence\"\nmessage = \"EcuStatus\"", 220.0), ("kind = \"freeze\"\nmessage = \"EcuStatus\"", 80.0)]
    {
        let m = measure("heartbeat", fault);
        assert!(m.plant_safe, "{fault}: {}", m.row);
        assert!(m.detected_ms.is_some_and(|d| d <= within_ms), "{fault}: {}", m.row);
    }
}

const BEGIN: &str = "<!-- fault-classes:begin (generated by bench/tests/fault_classes.rs) -->";
const END: &str = "<!-- fault-classes:end -->";

fn readme() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../scenarios/README.md")
}

#[test]
fn the_fault_class_table_is_what_the_bench_measures() {
    let mut table = String::from(
        "| class | fault injected (2–3 s of a 60 km/h stop at z = 0.2) | detected by (receiver: E2E class) | first sign after (seed 1) | reaction (seed 1) | car stops (seeds 1–5) | stopping distance, worst seed, vs no fault |\n|---|---|---|---|---|---|---|\n",
    );
    for (class, fault) in CLASSES {
        table.push_str(&row(class, fault));
        table.push('\n');
    }
    let text = std::fs::read_to_string(readme()).unwrap();
    let (Some(a), Some(b)) = (text.find(BEGIN), text.find(END)) else {
        panic!("scenarios/README.md has no {BEGIN} … {END} block");
    };
    let current = text[a + BEGIN.len()..b].trim();
    if std::env::var_os("HILBENCH_BLESS").is_some() {
        let new = format!("{}{BEGIN}\n{}\n{}", &text[..a], table.trim(), &text[b..]);
        std::fs::write(readme(), new).unwrap();
        return;
    }
    assert_eq!(
        current,
        table.trim(),
        "scenarios/README.md's fault-class table differs from what the bench measures; rerun with HILBENCH_BLESS=1 and review the diff"
    );
}
