#![allow(clippy::unwrap_used)] // test code: a failed unwrap is a failed test

use super::*;

fn parse(text: &str) -> Result<Scenario, ScenarioError> {
    Scenario::parse(text, "s.toml", Path::new("."))
}

/// The problems' (line, field) for a text that must be rejected.
fn problems(text: &str) -> Vec<(Option<usize>, String, String)> {
    match parse(text) {
        Ok(_) => panic!("accepted:\n{text}"),
        Err(e) => e.problems.into_iter().map(|p| (p.line, p.field, p.message)).collect(),
    }
}

fn rejected_at(text: &str, field: &str) {
    let p = problems(text);
    assert!(p.iter().any(|(_, f, _)| f == field), "{field} not among {p:?}");
}

const ECE: &str = "[driver]\ncycle = \"ece15\"\n";
const BRAKE: &str = "[driver]\nbraking = { initial_speed_kph = 30, z = 0.3 }\n";

#[test]
fn every_shipped_scenario_loads() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios");
    let mut n = 0;
    for e in std::fs::read_dir(&dir).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_some_and(|x| x == "toml") {
            Scenario::load(&p).unwrap_or_else(|e| panic!("{e}"));
            n += 1;
        }
    }
    assert!(n >= 21, "{n} scenarios");
}

#[test]
fn values_that_used_to_panic_hang_or_exhaust_memory_are_rejected_with_their_line() {
    let cases: &[(&str, &str)] = &[
        ("[[event]]\nat_s = 1\ntemperature_degc = nan\n", "event[0].temperature_degc"),
        ("[[event]]\nat_s = 1\ntemperature_degc = inf\n", "event[0].temperature_degc"),
        ("[[event]]\nat_s = 1\nbattery_resistance_scale = 0.0\n", "event[0].battery_resistance_scale"),
        ("[[event]]\nat_s = 1\nbattery_resistance_scale = inf\n", "event[0].battery_resistance_scale"),
        ("[[event]]\nat_s = 1\nbattery_resistance_scale = nan\n", "event[0].battery_resistance_scale"),
        ("[plant.motor]\nke_vs_per_rad = 50.0\n", "plant.motor.ke_vs_per_rad"),
        ("[plant.integration]\nmax_substep_s = 1e-12\n", "plant.integration.max_substep_s"),
        ("[plant.vehicle]\nmass_kg = 1e300\n", "plant.vehicle.mass_kg"),
        ("[[event]]\nat_s = 4.3e9\nmu = 0.3\n", "event[0].at_s"),
        ("[[event]]\nat_s = inf\nmu = 0.3\n", "event[0].at_s"),
        ("[[event]]\nat_s = 1\ngrade_pct = nan\n", "event[0].grade_pct"),
        ("[[event]]\nat_s = 1\nmax_charge_a = nan\n", "event[0].max_charge_a"),
        ("[[event]]\nat_s = 1\nmax_discharge_a = -inf\n", "event[0].max_discharge_a"),
        ("[[event]]\nat_s = 1\nsensor = { signal = \"soc\", noise = nan }\n", "event[0].sensor.noise"),
        ("[[event]]\nat_s = 1\nsensor = { signal = \"soc\", offset = inf }\n", "event[0].sensor.offset"),
        ("[[event]]\nat_s = 5\nsensor = { signal = \"soc\", stuck = true, until_s = 2 }\n", "event[0].sensor.until_s"),
        ("[[fault]]\nkind = \"drop\"\nprobability = 0.1\nuntil_s = nan\n", "fault[0].until_s"),
        ("[[fault]]\nkind = \"drop\"\nprobability = 0.1\nfrom_s = nan\n", "fault[0].from_s"),
        ("[[expect]]\nmetric = \"soc.end\"\nmin = 0.9\nmax = 0.1\n", "expect[0].min"),
        ("[[expect]]\nsignal = \"soc\"\nfrom_s = 9\nuntil_s = 3\nmax = 1\n", "expect[0].until_s"),
        ("[[expect]]\nmetric = \"soc.end\"\nmax = nan\n", "expect[0].max"),
        ("[initial]\nsoc = 1.9\n", "initial.soc"),
    ];
    for (tail, field) in cases {
        let text = format!("{ECE}{tail}");
        let p = problems(&text);
        let hit = p.iter().find(|(_, f, _)| f == field).unwrap_or_else(|| panic!("{field} not among {p:?}"));
        assert!(hit.0.is_some(), "{field} has a line: {p:?}");
    }
    // The line is the one the value is written on.
    let p = problems(&format!("{ECE}[initial]\n\nsoc = 1.9\n"));
    assert_eq!(p[0].0, Some(5), "{p:?}");
    // Profiles that would take longer than a day, or decelerate at nothing.
    rejected_at("[driver]\nbraking = { initial_speed_kph = 30, z = 1e-300 }\n", "driver.braking.z");
    rejected_at(
        "[driver]\nbraking = { initial_speed_kph = 30, z = 0.3, cruise_s = 4.3e9 }\n",
        "driver.braking.cruise_s",
    );
    rejected_at("[driver]\npedal = { initial_speed_kph = 30, brake_pct = 5, at_s = inf }\n", "driver.pedal.at_s");
}

#[test]
fn every_problem_of_a_file_is_reported_in_line_order() {
    let text = format!(
        "{ECE}[initial]\nsoc = 1.9\n[plant.vehicle]\nmass_kg = 1e300\n[[event]]\nat_s = 1\ngrade_pct = nan\n[[expect]]\nmetric = \"soc.end\"\nmin = 2\nmax = 1\n"
    );
    let p = problems(&text);
    let fields: Vec<&str> = p.iter().map(|(_, f, _)| f.as_str()).collect();
    assert_eq!(fields, ["initial.soc", "plant.vehicle.mass_kg", "event[0].grade_pct", "expect[0].min"]);
    let lines: Vec<usize> = p.iter().map(|(l, _, _)| l.unwrap()).collect();
    assert_eq!(lines, [4, 6, 9, 12]);
    let e = parse(&text).unwrap_err().to_string();
    assert!(e.starts_with("s.toml:4: initial.soc: expected a number within [0, 1] (got 1.9)\n"), "{e}");
}

#[test]
fn unknown_keys_are_errors_everywhere() {
    for (tail, needle) in [
        ("[plant.tyre]\nsurface = { mu = 0.45, typo = 1 }\n", "unknown field `typo`"),
        ("[[event]]\nat_s = 1\nsurface = { mu = 0.45, typo = 1 }\n", "unknown field `typo`"),
        ("[plant.vehicle]\nmass = 3\n", "unknown field `mass`"),
        ("[run]\nrate = 100\n", "unknown field `rate`"),
        ("[run.timing]\nmax_latency = 100\n", "unknown field `max_latency`"),
        ("[[fault]]\nkind = \"duplicate\"\nburst = 3\n", "unknown field `burst`"),
        ("[[fault]]\nkind = \"bus_off\"\nmessage = \"PlantFast\"\n", "unknown field `message`"),
        ("[[fault]]\nkind = \"melt\"\n", "unknown variant `melt`"),
        ("[[expect]]\nmetric = \"speed\"\nmax = 1\n", "unknown variant `speed`"),
        ("[[event]]\nat_s = 1\nsensor = { signal = \"speedo\", stuck = true }\n", "unknown variant `speedo`"),
    ] {
        let text = format!("{ECE}{tail}");
        let e = parse(&text).unwrap_err();
        let msg = e.to_string();
        assert!(msg.contains(needle), "{tail}: {msg}");
        assert!(e.problems[0].line.is_some(), "{tail}: a line: {msg}");
    }
    let e = parse("[driver]\ncycle = \"ece15\"\nbraking = { initial_speed_kph = 30, z = 0.3 }\n").unwrap_err();
    assert!(e.to_string().contains("set exactly one of cycle, csv, braking, pedal, script (2 given)"), "{e}");
}

#[test]
fn faults_that_would_silently_do_nothing_are_rejected() {
    rejected_at(&format!("{ECE}[[fault]]\nkind = \"silence\"\nmessage = \"PlantFast\"\n"), "fault[0].message");
    rejected_at(&format!("{ECE}[[fault]]\nkind = \"drop\"\nprobability = 0.5\nfrom_s = 195\n"), "fault[0].from_s");
    for kind in ["babble\"\nrate_per_ms = 2", "masquerade\""] {
        let e = parse(&format!("{ECE}[[fault]]\nkind = \"{kind}\n")).unwrap_err();
        assert!(e.to_string().contains("s.toml:3: missing field `message`"), "{e}");
    }
    rejected_at(&format!("{ECE}[[fault]]\nkind = \"babble\"\nmessage = \"*\"\nrate_per_ms = 2\n"), "fault[0].message");
    rejected_at(
        &format!("{ECE}[[fault]]\nkind = \"misaddress\"\nmessage = \"PlantFast\"\nas_message = \"EcuFast\"\n"),
        "fault[0].as_message",
    );
    rejected_at(&format!("{ECE}[[fault]]\nkind = \"corrupt\"\nmessage = \"PlantStep\"\n"), "fault[0].message");
    rejected_at(&format!("{ECE}[[fault]]\nkind = \"corrupt\"\nprobability = 1.5\n"), "fault[0].probability");
    rejected_at(&format!("{ECE}[[event]]\nat_s = 300\nmu = 0.3\n"), "event[0].at_s");
}

#[test]
fn fault_kinds_parse_into_their_own_parameters() {
    let s = parse(&format!(
        "{BRAKE}[[fault]]\nkind = \"duplicate\"\nmessage = \"PlantFast\"\nprobability = 0.25\n\
         [[fault]]\nkind = \"corrupt\"\n\
         [[fault]]\nkind = \"babble\"\nmessage = \"EcuBrake\"\nrate_per_ms = 2\n\
         [[fault]]\nkind = \"misaddress\"\nmessage = \"EcuFast\"\nas_message = \"EcuBrake\"\n\
         [[fault]]\nkind = \"drop\"\nburst = 4\nfrom_s = 1\nuntil_s = 2\n"
    ))
    .unwrap();
    let kinds: Vec<FaultKind> = s.faults.iter().map(|f| f.kind).collect();
    assert_eq!(kinds[0], FaultKind::Duplicate { probability: 0.25 });
    assert_eq!(kinds[1], FaultKind::Corrupt { probability: 1.0 });
    assert_eq!(kinds[2], FaultKind::Babble { rate_per_ms: 2 });
    assert!(matches!(kinds[3], FaultKind::Misaddress { as_message } if as_message.name == "EcuBrake"));
    assert_eq!(kinds[4], FaultKind::Drop(DropMode::Burst(4)));
    assert_eq!(s.faults[1].message, None);
    assert_eq!(s.faults[2].label(), "babble EcuBrake");
}

#[test]
fn a_name_is_a_safe_folder_name() {
    rejected_at(&format!("name = \"../../escape\"\n{ECE}"), "name");
    rejected_at(&format!("name = \"a/b\"\n{ECE}"), "name");
    rejected_at(&format!("name = \".hidden\"\n{ECE}"), "name");
    assert_eq!(parse(&format!("name = \"ok-name_1.2\"\n{ECE}")).unwrap().name, "ok-name_1.2");
    assert!(is_safe_name("ece15") && !is_safe_name("") && !is_safe_name("x y"));
}

#[test]
fn oversized_files_and_lists_are_refused_before_parsing() {
    let dir = std::env::temp_dir().join(format!("hilbench-scn-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let big = dir.join("big.toml");
    std::fs::write(&big, vec![b'#'; (MAX_FILE_BYTES + 10) as usize]).unwrap();
    let e = Scenario::load(&big).unwrap_err().to_string();
    assert!(e.contains("larger than 1048576 bytes"), "{e}");
    let e = Scenario::load(Path::new("/dev/zero")).unwrap_err().to_string();
    assert!(e.contains("not a regular file"), "{e}");
    let mut text = String::from(ECE);
    for i in 0..=MAX_EVENTS {
        let _ = writeln!(text, "[[event]]\nat_s = {}\nmu = 0.5", i % 100);
    }
    rejected_at(&text, "event");
    let _ = std::fs::remove_dir_all(&dir);
}

use std::fmt::Write as _;

#[test]
fn sweep_overrides_are_validated_and_keep_the_files_lines() {
    let text = format!("{BRAKE}[initial]\nsoc = 0.5\n");
    let s = Scenario::parse_with(&text, "s.toml", Path::new("."), &[("initial.soc".into(), 0.7)]).unwrap();
    assert_eq!(s.plant.battery.initial_soc, 0.7);
    let e = Scenario::parse_with(&text, "s.toml", Path::new("."), &[("initial.soc".into(), 1.7)]).unwrap_err();
    assert_eq!(e.problems[0].line, Some(4), "{e}");
    let e = Scenario::parse_with(&text, "s.toml", Path::new("."), &[("plant.vehicle.mas_kg".into(), 1.0)]).unwrap_err();
    assert!(e.to_string().contains("unknown field `mas_kg`"), "{e}");
}

#[test]
fn mutations_of_every_shipped_scenario_never_panic() {
    // The stable half of the fuzz campaign (bench/fuzz runs libFuzzer on the same body): 200
    // mutations of each file through the validator, one in 40 of the accepted ones run.
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios");
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    files.sort();
    let (mut rejected, mut ran) = (0, 0);
    for (f, path) in files.iter().enumerate() {
        let text = std::fs::read_to_string(path).unwrap();
        for i in 0..200u64 {
            let m = crate::fuzzing::mutate(&text, f as u64 * 1000 + i);
            match crate::fuzzing::scenario_case(m.as_bytes(), i % 40 == 0) {
                crate::fuzzing::Case::Rejected => rejected += 1,
                crate::fuzzing::Case::Ran => ran += 1,
                _ => {}
            }
        }
    }
    assert!(rejected > 1000 && ran > 20, "the mutations exercise both paths: {rejected} rejected, {ran} run");
}

#[test]
fn a_pedal_script_is_played_as_written_and_bad_steps_name_themselves() {
    let s = parse("[driver.script]\ninitial_speed_kph = 10\nsteps = [[0, 50, 0], [2, 0, 0], [3, 0, 40], [4, 0, 0]]\n")
        .unwrap();
    assert_eq!(s.duration_s(), 4.0);
    let mut d =
        plant::driver::Driver::new(s.profile.clone(), plant::driver::DriverParams::for_plant(&s.plant), &s.plant);
    let at = |d: &mut plant::driver::Driver, t: f64| d.step(t, 3.0, 1e-3);
    assert_eq!(at(&mut d, 0.5), plant::driver::Pedals { accel_pct: 50.0, brake_pct: 0.0 });
    // No speed loop: a coast is no pedal at any speed.
    assert_eq!(at(&mut d, 2.5), plant::driver::Pedals::default());
    assert_eq!(at(&mut d, 3.0), plant::driver::Pedals { accel_pct: 0.0, brake_pct: 40.0 });
    let p = problems("[driver.script]\nsteps = [[0, 50, 0], [5, 120, 0], [4, 0, 0]]\n");
    let fields: Vec<&str> = p.iter().map(|(_, f, _)| f.as_str()).collect();
    assert_eq!(fields, ["driver.script.steps[1]", "driver.script.steps[2]"], "{p:?}");
    assert!(p[0].2.contains("accel_pct 120: expected 0 to 100 %") && p[1].2.contains("expected at least 5 s"), "{p:?}");
    rejected_at("[driver.script]\nsteps = []\n", "driver.script.steps");
}

#[test]
fn every_unknown_key_is_a_problem_of_its_own_with_its_line() {
    // Two misspelt keys in different tables: two problems, each at its own line (issue 38 item 6:
    // the loader stopped at the first and reported "1 problem(s)").
    let p = problems(&format!("{ECE}[initial]\nsocc = 0.5\n[run]\nrate = 100\n"));
    let at: Vec<(Option<usize>, &str)> = p.iter().map(|(l, f, _)| (*l, f.as_str())).collect();
    assert_eq!(at, [(Some(4), "initial.socc"), (Some(6), "run.rate")], "{p:?}");
    assert!(p[0].2.starts_with("unknown field `socc` (initial.socc), expected"), "{p:?}");
    // At every level: the top, a nested table, an inline table in an array of tables, a fault
    // (an internally tagged enum, which reads its table whole), beside a semantic problem.
    let text = format!(
        "nmae = \"x\"\n{ECE}[run.timing]\nmax_latency = 100\n[[event]]\nat_s = 1\nsurface = {{ mu = 0.45, typo = 1 }}\n\
         [[fault]]\nkind = \"duplicate\"\n\nburst = 3\n[initial]\nsoc = 1.9\n"
    );
    let p = problems(&text);
    let at: Vec<(Option<usize>, &str)> = p.iter().map(|(l, f, _)| (*l, f.as_str())).collect();
    assert_eq!(
        at,
        [
            (Some(1), "nmae"),
            (Some(5), "run.timing.max_latency"),
            (Some(8), "event[0].surface.typo"),
            (Some(12), "fault[0].burst"),
            (Some(14), "initial.soc"),
        ],
        "{p:?}"
    );
    let e = parse(&text).unwrap_err().to_string();
    assert!(e.contains("s.toml:12: unknown field `burst` (fault[0].burst), expected"), "{e}");
    // Another kind of error (an unknown variant) still ends the parse, and is reported with the
    // unknown keys deserialisation met before it.
    let p = problems(&format!("{ECE}[[fault]]\nkind = \"melt\"\n"));
    assert_eq!(p.len(), 1, "{p:?}");
    assert!(p[0].0 == Some(4) && p[0].2.contains("unknown variant `melt`"), "{p:?}");
}
