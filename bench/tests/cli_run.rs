//! `hilbench run` and `hilbench list` as users run them: exit codes, evidence, determinism,
//! real time, and errors that name the file, line and field.

#![allow(clippy::unwrap_used)] // test code: a failed unwrap is a failed test

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn hilbench(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_hilbench")).args(args).current_dir(root()).output().unwrap()
}

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("hilbench-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn write_scenario(dir: &Path, text: &str) -> String {
    let p = dir.join("s.toml");
    std::fs::write(&p, text).unwrap();
    p.display().to_string()
}

#[test]
fn a_braking_scenario_passes_and_leaves_all_its_evidence() {
    let out = tmp("evidence");
    let o = hilbench(&["run", "scenarios/brake_60kph_z03.toml", "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    for f in [
        "summary.json",
        "frames.log",
        "signals.csv",
        "junit.xml",
        "report.html",
        "speed.svg",
        "braking_force.svg",
        "soc.svg",
        "current.svg",
        "duty.svg",
        "slip.svg",
        "faults.svg",
    ] {
        assert!(out.join(f).metadata().is_ok_and(|m| m.len() > 0), "{f} missing or empty");
    }
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["passed"], true);
    assert_eq!(s["seed"], 1);
    for k in ["distance_m", "max_front_slip", "timing"] {
        assert!(!s[k].is_null(), "{k} in summary");
    }
    for k in ["braking_j", "regen_j", "friction_j", "recovery_ratio"] {
        assert!(s["energy"][k].is_number(), "energy.{k}");
    }
    assert!(s["soc"]["start"].is_number() && s["soc"]["end"].is_number());
    assert!(s["link_counters"]["plant_rx.ok"].as_u64().unwrap() > 1000);
    assert_eq!(s["versions"]["message_set"], "1.0");
    let junit = std::fs::read_to_string(out.join("junit.xml")).unwrap();
    assert!(junit.contains("tests=\"5\" failures=\"0\""), "{junit}");
    // Every frame of the log is candump -L and decodes with the project's DBC.
    let log = std::fs::read_to_string(out.join("frames.log")).unwrap();
    let n = log.lines().count();
    assert!(n > 5000, "{n} frames");
    let decoder = regen_dbc::runtime::Decoder::regen();
    for line in log.lines() {
        let f = regen_dbc::candump::parse_line(line).unwrap();
        decoder.decode(f.id, f.extended, &f.data).unwrap();
    }
}

#[test]
fn lockstep_runs_are_byte_identical_and_the_seed_is_recorded() {
    let (a, b) = (tmp("det-a"), tmp("det-b"));
    for d in [&a, &b] {
        let o = hilbench(&["run", "scenarios/can_drop.toml", "--out", d.to_str().unwrap(), "--seed", "11"]);
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    }
    let read = |d: &Path, f: &str| std::fs::read(d.join(f)).unwrap();
    assert_eq!(read(&a, "frames.log"), read(&b, "frames.log"));
    assert_eq!(read(&a, "signals.csv"), read(&b, "signals.csv"));
    let c = tmp("det-c");
    hilbench(&["run", "scenarios/can_drop.toml", "--out", c.to_str().unwrap(), "--seed", "12"]);
    assert_ne!(read(&a, "frames.log"), read(&c, "frames.log"), "another seed drops other frames");
    let s: serde_json::Value = serde_json::from_slice(&read(&a, "summary.json")).unwrap();
    assert_eq!(s["seed"], 11);
    assert!(s["faults_injected"]["dropped"].as_u64().unwrap() > 100);
}

#[test]
fn a_failed_expectation_exits_1_and_says_which() {
    let dir = tmp("fail");
    let s = write_scenario(
        &dir,
        "[driver]\nbraking = { initial_speed_kph = 30, z = 0.1 }\n[[expect]]\nmetric = \"distance_m\"\nmax = 1.0\n",
    );
    let o = hilbench(&["run", &s, "--out", dir.join("o").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("FAIL distance_m within [-, 1]"), "{}", stderr(&o));
    let junit = std::fs::read_to_string(dir.join("o/junit.xml")).unwrap();
    assert!(junit.contains("<failure message=\"distance_m = "), "{junit}");
}

#[test]
fn malformed_scenarios_name_file_line_and_what_was_expected() {
    let dir = tmp("bad");
    for (text, needle) in [
        (
            "[driver]\ncycle = \"ece15\"\n[[event]]\nat_s = 1.0\nat_m = 2.0\nmu = 0.3\n",
            "s.toml:3: event[0]: set exactly one of at_s or at_m",
        ),
        ("[driver]\ncycle = \"ece16\"\n", "s.toml:1: [driver] cycle: unknown cycle \"ece16\": expected one of ece15"),
        (
            "[driver]\ncycle = \"ece15\"\n\n[[fault]]\nkind = \"melt\"\n",
            "s.toml:4: fault[0]: kind \"melt\": expected one of drop",
        ),
        (
            "[driver]\ncycle = \"ece15\"\n[[expect]]\nmetric = \"speed\"\nmax = 1\n",
            "s.toml:3: expect[0]: metric \"speed\": expected one of",
        ),
        ("[driver]\ncycle = \"ece15\"\nspeed = 3\n", "s.toml:3"),
        ("[driver]\ncycle = \"ece15\"\n[plant.vehicle]\nmass_kg = -5.0\n", "vehicle.mass_kg: must be positive"),
        (
            "[driver]\ncycle = \"ece15\"\n[[fault]]\nkind = \"drop\"\nmessage = \"PlantFast\"\n",
            "s.toml:3: fault[0]: drop: set exactly one of probability or burst",
        ),
    ] {
        let s = write_scenario(&dir, text);
        let o = hilbench(&["run", &s, "--out", dir.join("o").to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(2), "{text}");
        assert!(stderr(&o).contains(needle), "{text}\n→ {}", stderr(&o));
    }
    let o = hilbench(&["run", "scenarios/ece15.toml", "--bus", "can0"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--bus \"can0\": expected virtual or socketcan:IFACE"));
    let o = hilbench(&["run", "scenarios/ece15.toml", "--ecu", "external"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--ecu external needs a real bus"));
}

#[test]
fn a_short_real_time_run_completes_and_reports_its_timing() {
    let dir = tmp("rt");
    let s = write_scenario(
        &dir,
        "[driver]\nbraking = { initial_speed_kph = 20, z = 0.3, cruise_s = 0.2 }\n[run]\nduration_s = 1.0\n",
    );
    let o = hilbench(&["run", &s, "--mode", "realtime", "--out", dir.join("o").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("o/summary.json")).unwrap()).unwrap();
    let t = &s["timing"];
    assert!(
        t["latency_p50_us"].is_number() && t["latency_p99_us"].is_number() && t["latency_max_us"].is_number(),
        "{t}"
    );
    assert!(t["overruns"].is_number() && t["overrun_policy"].is_string());
    let wall = t["wall_s"].as_f64().unwrap();
    assert!(wall >= 0.99, "real time cannot run faster than the clock: {wall} s");
    assert_eq!(s["mode"], "realtime");
}

#[test]
fn list_shows_every_shipped_scenario() {
    let o = hilbench(&["list"]);
    assert_eq!(o.status.code(), Some(0));
    let out = String::from_utf8_lossy(&o.stdout);
    for name in [
        "ece15",
        "nedc",
        "brake_90kph_z05",
        "high_soc",
        "cold_battery",
        "dry_to_ice",
        "snow",
        "downhill_high_soc",
        "ecu_silence",
    ] {
        assert!(out.lines().any(|l| l.starts_with(name)), "{name} not listed:\n{out}");
    }
}

#[test]
fn a_sweep_in_shards_merges_into_the_same_table_as_one_run() {
    let d = tmp("sweep");
    let grid = ["--param", "initial.soc=0.5..0.7:2", "--param", "driver.braking.initial_speed_kph=20..30:2"];
    let one = d.join("one");
    let mut args = vec!["sweep", "scenarios/brake_30kph_z03.toml", "--out", one.to_str().unwrap(), "--jobs", "2"];
    args.extend(grid);
    let o = hilbench(&args);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let mut shard_dirs = Vec::new();
    for i in 0..2 {
        let sd = d.join(format!("s{i}"));
        let shard = format!("{i}/2");
        let mut a = vec!["sweep", "scenarios/brake_30kph_z03.toml", "--out", sd.to_str().unwrap(), "--shard", &shard];
        a.extend(grid);
        assert_eq!(hilbench(&a).status.code(), Some(0));
        shard_dirs.push(sd);
    }
    let merged = d.join("merged");
    let o = hilbench(&[
        "sweep",
        "merge",
        shard_dirs[0].to_str().unwrap(),
        shard_dirs[1].to_str().unwrap(),
        "--out",
        merged.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let a = std::fs::read_to_string(one.join("results.csv")).unwrap();
    assert_eq!(a, std::fs::read_to_string(merged.join("results.csv")).unwrap());
    assert_eq!(a.lines().count(), 5, "header and four points:\n{a}");
    assert!(a.starts_with("index,initial.soc,driver.braking.initial_speed_kph,passed,distance_m"), "{a}");
    let o = hilbench(&[
        "sweep",
        "scenarios/brake_30kph_z03.toml",
        "--param",
        "initial.soc=0.5..0.7",
        "--out",
        d.join("bad").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("expected NAME=FROM..TO:N"));
}
