//! `hilbench run` and `hilbench list` as users run them: exit codes, evidence, determinism,
//! real time, and errors that name the file, line and field.

#![allow(clippy::unwrap_used)] // test code: a failed unwrap is a failed test

mod common;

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
    assert_eq!(s["schema"], "hilbench.summary/2");
    assert_eq!((&s["status"], &s["verdict"], &s["passed"]), (&"completed".into(), &"pass".into(), &true.into()));
    assert_eq!(s["seed"], 1);
    let m = &s["metrics"];
    for k in
        ["distance_m", "max_front_slip", "energy.braking_j", "energy.regen_j", "energy.recovery_ratio", "soc.start"]
    {
        assert!(m[k].is_number(), "metrics.{k}: {m}");
    }
    assert!(s["timing"].is_object());
    // The link counters are their own object (a metric named link.* can no longer overwrite it).
    assert!(s["link"]["plant_rx"]["ok"].as_u64().unwrap() > 1000, "{}", s["link"]);
    assert!(s["link"]["controller_rx"]["ok"].as_u64().unwrap() > 1000, "the builtin controller's side too");
    assert_eq!(s["versions"]["message_set"], "2.0");
    let verdicts = s["expectations"].as_array().unwrap();
    assert!(verdicts.iter().any(|o| o["source"] == "hardware_limit"), "default hardware limits are judged");
    // report.html shows what the bus did, as summary.json does.
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(html.contains("<h2>Bus health</h2>") && html.contains("worst_state"), "report.html without bus health");
    let junit = std::fs::read_to_string(out.join("junit.xml")).unwrap();
    let tests = verdicts.len() + 1;
    assert!(junit.contains(&format!("tests=\"{tests}\" failures=\"0\" errors=\"0\"")), "{junit}");
    assert!(junit.contains("<property name=\"seed\" value=\"1\"/>") && junit.contains("hostname="), "{junit}");
    // Every frame of the log is candump -L and decodes with the project's DBC.
    let log = std::fs::read_to_string(out.join("frames.log")).unwrap();
    let n = log.lines().count();
    assert!(n > 5000, "{n} frames");
    let decoder = dbc::runtime::Decoder::regen();
    for line in log.lines() {
        let f = dbc::candump::parse_line(line).unwrap();
        decoder.decode_raw(f.id, f.extended, &f.data).unwrap();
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
    assert!(junit.contains("<failure type=\"expectation\" message=\"distance_m = "), "{junit}");
    assert!(junit.contains("(max 1)"), "the failure names its bound: {junit}");
}

#[test]
fn malformed_scenarios_name_file_line_and_what_was_expected() {
    let dir = tmp("bad");
    for (text, needle) in [
        (
            "[driver]\ncycle = \"ece15\"\n[[event]]\nat_s = 1.0\nat_m = 2.0\nmu = 0.3\n",
            "s.toml:3: event[0]: set exactly one of at_s, at_m or when",
        ),
        ("[driver]\ncycle = \"ece16\"\n", "s.toml:2: unknown variant `ece16`, expected one of"),
        (
            "[driver]\ncycle = \"ece15\"\n\n[[fault]]\nkind = \"melt\"\n",
            "s.toml:5: unknown variant `melt`, expected one of `drop`",
        ),
        (
            "[driver]\ncycle = \"ece15\"\n[[expect]]\nmetric = \"speed\"\nmax = 1\n",
            "s.toml:4: unknown variant `speed`, expected one of `distance_m`",
        ),
        ("[driver]\ncycle = \"ece15\"\nspeed = 3\n", "s.toml:3: unknown field `speed`"),
        (
            "[driver]\ncycle = \"ece15\"\n[plant.vehicle]\nmass_kg = -5.0\n",
            "s.toml:4: plant.vehicle.mass_kg: must be within (0, 100000] (got -5)",
        ),
        (
            "[driver]\ncycle = \"ece15\"\n[[fault]]\nkind = \"drop\"\nmessage = \"PlantFast\"\n",
            "s.toml:3: fault[0]: drop: set exactly one of probability or burst",
        ),
        (
            "[driver]\ncycle = \"ece15\"\n[initial]\nsoc = 1.9\n[[expect]]\nmetric = \"soc.end\"\nmin = 2\nmax = 1\n",
            "s.toml:7: expect[0].min: min (2) is above max (1): nothing could pass",
        ),
    ] {
        let s = write_scenario(&dir, text);
        let o = hilbench(&["run", &s, "--out", dir.join("o").to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(2), "{text}");
        assert!(stderr(&o).contains(needle), "{text}\n→ {}", stderr(&o));
        assert!(!dir.join("o/summary.json").exists(), "a scenario that does not load writes no evidence");
    }
    let o = hilbench(&["run", "scenarios/ece15.toml", "--bus", "can0"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("\"can0\": expected virtual, socketcan:IFACE or slcan:tcp:HOST:PORT"),
        "{}",
        stderr(&o)
    );
    let o = hilbench(&["run", "scenarios/ece15.toml", "--ecu", "external"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--ecu: external needs a real bus"));
    let o = hilbench(&["run", "--help"]);
    let help = String::from_utf8_lossy(&o.stdout);
    for v in ["lockstep", "realtime", "builtin", "external", "friction-only"] {
        assert!(help.contains(v), "--help lists {v}:\n{help}");
    }
}

#[test]
fn a_short_real_time_run_completes_and_reports_its_timing() {
    let dir = tmp("rt");
    let s = write_scenario(
        &dir,
        // A budget no loaded machine can break: this test pins the figures, not the machine.
        "[driver]\nbraking = { initial_speed_kph = 20, z = 0.3, cruise_s = 0.2 }\n[run]\nduration_s = 1.0\n\
         [run.timing]\nmax_latency_us = 1e8\nmax_overrun_ratio = 1.0\nmax_command_age_ms = 1e8\n",
    );
    let o = hilbench(&["run", &s, "--mode", "realtime", "--out", dir.join("o").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(stderr(&o).contains("hilbench: timing pass: latency p50 "), "{}", stderr(&o));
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
    assert_eq!(t["budget"]["max_overrun_ratio"], 1.0);
    let timing: Vec<&serde_json::Value> =
        s["expectations"].as_array().unwrap().iter().filter(|o| o["source"] == "timing").collect();
    assert_eq!(timing.len(), 3, "latency, overruns, command age are judged");
}

/// Starts a run and returns once it says it is running (its stderr's "running" line).
#[allow(clippy::zombie_processes)] // every caller waits for the child it is given
fn start(args: &[&str]) -> (std::process::Child, std::io::BufReader<std::process::ChildStderr>) {
    use std::io::BufRead as _;
    let mut child = Command::new(env!("CARGO_BIN_EXE_hilbench"))
        .args(args)
        .current_dir(root())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut err = std::io::BufReader::new(child.stderr.take().unwrap());
    let mut line = String::new();
    loop {
        line.clear();
        if err.read_line(&mut line).unwrap() == 0 {
            let code = child.wait().unwrap();
            panic!("the run ended ({code}) before it said it was running");
        }
        if line.contains("hilbench: running;") {
            return (child, err);
        }
    }
}

/// Waits until the stream has reached the disk (an event: the file holds a few buffers).
fn grown(path: &Path, bytes: u64) {
    let t0 = std::time::Instant::now();
    while std::fs::metadata(path).map_or(0, |m| m.len()) < bytes {
        assert!(t0.elapsed() < std::time::Duration::from_secs(300), "{} never grew", path.display());
        std::thread::sleep(std::time::Duration::from_millis(5)); // polling an event, not deciding a verdict
    }
}

fn signal(child: &std::process::Child, sig: &str) {
    let ok = Command::new("kill").args([sig, &child.id().to_string()]).status().unwrap().success();
    assert!(ok, "kill {sig}");
}

fn rest(mut err: std::io::BufReader<std::process::ChildStderr>) -> String {
    use std::io::Read as _;
    let mut s = String::new();
    err.read_to_string(&mut s).unwrap();
    s
}

#[test]
fn a_real_time_run_that_stalls_fails_on_its_timing() {
    // The regression: 3,314 of 5,832 deadlines missed in a 571 ms stall, and exit 0. Here the
    // stall is forced: the process is stopped for at least 300 ms, however fast the machine.
    let dir = tmp("stall");
    let s = write_scenario(
        &dir,
        "[driver]\nbraking = { initial_speed_kph = 20, z = 0.3, cruise_s = 1.0 }\n[run]\nduration_s = 4.0\n",
    );
    let (mut child, err) = start(&["run", &s, "--mode", "realtime", "--out", dir.join("o").to_str().unwrap()]);
    // The loop is running once its first 64 KB of frames.log reach the disk.
    grown(&dir.join("o/frames.log"), 1);
    signal(&child, "-STOP");
    std::thread::sleep(std::time::Duration::from_millis(300)); // the fault injected, not a wait for an event
    signal(&child, "-CONT");
    let code = child.wait().unwrap().code();
    let text = rest(err);
    assert_eq!(code, Some(1), "{text}");
    assert!(text.contains("FAIL timing: no step woke more than 1000 µs late"), "{text}");
    assert!(text.contains("hilbench: timing FAIL"), "{text}");
    let junit = std::fs::read_to_string(dir.join("o/junit.xml")).unwrap();
    assert!(junit.contains("<failure type=\"timing\""), "{junit}");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("o/summary.json")).unwrap()).unwrap();
    assert_eq!(summary["verdict"], "fail");
    assert!(summary["timing"]["latency_max_us"].as_u64().unwrap() >= 250_000);
}

#[test]
fn sigint_ends_a_run_cleanly_with_its_evidence_and_no_verdict() {
    let dir = tmp("sigint");
    // A day of simulated time: it is certainly still running when the signal comes.
    let s = write_scenario(&dir, "[driver]\ncycle = \"ece15\"\n[run]\nduration_s = 86400\n");
    let out = dir.join("o");
    let (mut child, err) = start(&["run", &s, "--out", out.to_str().unwrap()]);
    grown(&out.join("frames.log"), 200_000);
    signal(&child, "-INT");
    let code = child.wait().unwrap().code();
    let text = rest(err);
    assert_eq!(code, Some(130), "{text}");
    assert!(text.contains("NO VERDICT: the run did not complete (interrupted)"), "{text}");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(
        (&summary["status"], &summary["verdict"], &summary["passed"]),
        (&"interrupted".into(), &"none".into(), &false.into())
    );
    assert!(summary["sim_time_s"].as_f64().unwrap() > 0.0);
    let junit = std::fs::read_to_string(out.join("junit.xml")).unwrap();
    assert!(junit.contains("<error type=\"interrupted\""), "{junit}");
    // The evidence so far: whole candump lines, every one decodable.
    let log = std::fs::read_to_string(out.join("frames.log")).unwrap();
    assert!(log.ends_with('\n') && log.lines().count() > 0);
    for line in log.lines() {
        dbc::candump::parse_line(line).unwrap();
    }
}

#[test]
fn a_killed_run_leaves_a_valid_log_prefix_and_no_verdict() {
    let dir = tmp("sigkill");
    let s = write_scenario(&dir, "[driver]\ncycle = \"ece15\"\n[run]\nduration_s = 86400\n");
    let out = dir.join("o");
    let (mut child, _err) = start(&["run", &s, "--out", out.to_str().unwrap()]);
    grown(&out.join("frames.log"), 200_000);
    child.kill().unwrap();
    child.wait().unwrap();
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!((&summary["status"], &summary["verdict"]), (&"running".into(), &"none".into()));
    let log = std::fs::read_to_string(out.join("frames.log")).unwrap();
    assert!(log.ends_with('\n'), "whole lines only");
    for line in log.lines() {
        dbc::candump::parse_line(line).unwrap();
    }
    // junit.xml says "not finished" from the start (a CI reading it after a crash shows an
    // error, not an old or green file); no report claims anything.
    let junit = std::fs::read_to_string(out.join("junit.xml")).unwrap();
    assert!(junit.contains("errors=\"1\"") && junit.contains("not_finished"), "{junit}");
    assert!(!out.join("report.html").exists());
}

#[test]
fn a_folder_holds_one_runs_evidence() {
    let dir = tmp("reuse");
    let out = dir.join("o");
    let pass = write_scenario(&dir, "[driver]\nbraking = { initial_speed_kph = 20, z = 0.3, cruise_s = 0.2 }\n");
    assert_eq!(hilbench(&["run", &pass, "--out", out.to_str().unwrap()]).status.code(), Some(0));
    assert!(out.join("frames.log").exists());
    // A second run into the same folder that cannot start removes nothing it has not replaced…
    let o = hilbench(&["run", &pass, "--out", out.to_str().unwrap(), "--no-frames"]);
    assert_eq!(o.status.code(), Some(0));
    assert!(stderr(&o).contains("removed the previous run's summary.json, frames.log"), "{}", stderr(&o));
    assert!(!out.join("frames.log").exists(), "no frames.log of another run beside this run's summary");
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert!(!s["files"].as_array().unwrap().iter().any(|f| f == "frames.log"));
}

#[test]
fn an_unwritable_output_folder_is_an_error_before_the_run() {
    let dir = tmp("unwritable");
    let file = dir.join("plain-file");
    std::fs::write(&file, "x").unwrap();
    let s = write_scenario(&dir, "[driver]\nbraking = { initial_speed_kph = 20, z = 0.3 }\n");
    for out in [file.join("sub"), PathBuf::from("/proc/hilbench-cannot-exist")] {
        let o = hilbench(&["run", &s, "--out", out.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
        assert!(stderr(&o).contains("cannot create the output folder"), "{}", stderr(&o));
    }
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
    assert!(a.starts_with("index,initial.soc,driver.braking.initial_speed_kph,passed,status,"), "{a}");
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

#[test]
fn a_sweep_keeps_evidence_only_for_the_points_asked() {
    let d = tmp("sweep-points");
    // The 30 km/h point brakes over more than 15 m and fails; the 20 km/h point passes.
    let s = write_scenario(
        &d,
        "[driver]\nbraking = { initial_speed_kph = 30, z = 0.3, cruise_s = 0.5 }\n\
         [[expect]]\nmetric = \"distance_m\"\nmax = 15\n",
    );
    let points = |keep: &str| {
        let out = d.join(keep);
        let o = hilbench(&[
            "sweep",
            &s,
            "--param",
            "driver.braking.initial_speed_kph=20..30:2",
            "--points",
            keep,
            "--out",
            out.to_str().unwrap(),
        ]);
        assert_eq!(o.status.code(), Some(1), "one point fails: {}", stderr(&o));
        let csv = std::fs::read_to_string(out.join("results.csv")).unwrap();
        assert_eq!(csv.lines().count(), 3, "every point is in the table:\n{csv}");
        let mut dirs: Vec<String> = std::fs::read_dir(&out)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .filter(|n| n.starts_with("point-"))
            .collect();
        dirs.sort();
        (out, dirs)
    };
    let (out, dirs) = points("failed");
    assert_eq!(dirs, ["point-00001"], "only the failed point keeps a folder");
    let summary = std::fs::read_to_string(out.join("point-00001/summary.json")).unwrap();
    assert!(summary.contains("\"verdict\": \"fail\""), "{summary}");
    assert!(out.join("point-00001/report.html").exists());
    assert!(points("none").1.is_empty());
    assert_eq!(points("all").1, ["point-00000", "point-00001"]);
}

#[test]
fn on_the_modelled_1_mbit_bus_babble_starves_lower_priority_frames() {
    // Real time on the virtual bus: the bus clock follows the step grid, so this is deterministic
    // on a loaded machine too; the budget is one no machine can break (this test is about the bus).
    let dir = tmp("babble-bus");
    let s = write_scenario(
        &dir,
        "[driver]\nbraking = { initial_speed_kph = 30, z = 0.3, cruise_s = 0.5 }\n[run]\nduration_s = 1.5\n\
         [run.timing]\nmax_latency_us = 1e8\nmax_overrun_ratio = 1.0\nmax_command_age_ms = 1e8\n\
         [[fault]]\nkind = \"babble\"\nmessage = \"PlantFast\"\nrate_per_ms = 8\nfrom_s = 0.5\nuntil_s = 1.0\n\
         [[expect]]\nmetric = \"plant_safe_state\"\nmin = 1\n",
    );
    let out = dir.join("o");
    let o = hilbench(&["run", &s, "--mode", "realtime", "--out", out.to_str().unwrap()]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "8 frames/ms of the highest plant id leave no room for EcuFast:\n{}",
        stderr(&o)
    );
    let o = hilbench(&["run", &s, "--mode", "realtime", "--bitrate", "0", "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1), "without a bitrate nothing is blocked:\n{}", stderr(&o));
}

#[test]
fn shipped_scenarios_run_by_name_from_any_folder() {
    let elsewhere = tmp("by-name");
    let run = |args: &[&str]| {
        Command::new(env!("CARGO_BIN_EXE_hilbench")).args(args).current_dir(&elsewhere).output().unwrap()
    };
    let o = run(&["list"]);
    assert_eq!(o.status.code(), Some(0));
    assert!(String::from_utf8_lossy(&o.stdout).lines().any(|l| l.starts_with("downhill_high_soc ")));
    // The CSV cycle it names is shipped with it.
    let o = run(&["run", "downhill_high_soc", "--no-frames", "--out", "out"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(elsewhere.join("out/summary.json").exists());
    // The README's path, typed in another folder, finds the shipped copy too.
    let o = run(&["run", "scenarios/brake_30kph_z03.toml", "--no-frames", "--out", "out2"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let o = run(&["run", "no_such_scenario"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("no such file, and no shipped scenario of that name"), "{}", stderr(&o));
}

#[test]
fn the_log_says_when_faults_open_and_safe_states_begin() {
    let out = tmp("log");
    let o = hilbench(&["-v", "run", "scenarios/ecu_silence.toml", "--no-frames", "--out", out.to_str().unwrap()]);
    let err = stderr(&o);
    assert!(err.contains("INFO") && err.contains("run starts") && err.contains("scenario=ecu_silence"), "{err}");
    assert!(err.contains("fault window opens") && err.contains("t_s=20.000"), "{err}");
    assert!(err.contains("WARN") && err.contains("plant enters its safe state"), "{err}");
    let o = hilbench(&["-q", "run", "scenarios/ecu_silence.toml", "--no-frames", "--out", out.to_str().unwrap()]);
    assert!(!stderr(&o).contains("WARN"), "{}", stderr(&o));
    let o = Command::new(env!("CARGO_BIN_EXE_hilbench"))
        .args(["run", "scenarios/ecu_silence.toml", "--no-frames", "--out", out.to_str().unwrap()])
        .env("RUST_LOG", "bench::run=debug")
        .current_dir(root())
        .output()
        .unwrap();
    assert!(stderr(&o).contains("DEBUG") && stderr(&o).contains("link supervision flagged frames"), "{}", stderr(&o));
}

#[test]
fn a_fifo_or_directory_as_the_scenario_is_refused_at_once() {
    // open(2) on a FIFO without a writer blocks forever: the loader must not open one.
    let dir = tmp("fifo");
    let fifo = dir.join("scenario.toml");
    let made = Command::new("mkfifo").arg(&fifo).status().unwrap();
    assert!(made.success());
    for path in [dir.to_str().unwrap(), fifo.to_str().unwrap()] {
        let child = Command::new(env!("CARGO_BIN_EXE_hilbench"))
            .args(["run", path, "--out", dir.join("out").to_str().unwrap()])
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        // A loader that opened the FIFO would wait for ever: give it a minute, then fail.
        let o = common::exits_within(child, std::time::Duration::from_secs(60), path);
        assert_eq!(o.status.code(), Some(2), "{path}: {}", stderr(&o));
        assert!(stderr(&o).contains("not a regular file"), "{path}: {}", stderr(&o));
    }
}
