//! `hilbench dbc check` and `hilbench decode` as a user runs them: the real binary, its exit codes
//! and its output.

use std::path::PathBuf;
use std::process::{Command, Output};

fn hilbench(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_hilbench")).args(args).output().expect("hilbench runs")
}

fn fixture(name: &str) -> String {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../tests/fixtures").join(name).display().to_string()
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

#[test]
fn dbc_check_passes_the_project_dbc_and_prints_its_bus_load() {
    let o = hilbench(&["dbc", "check"]);
    assert_eq!(o.status.code(), Some(0), "{}", stdout(&o));
    let out = stdout(&o);
    assert!(out.contains("PlantFast        0x80    8         1        135   13.500"), "{out}");
    assert!(out.contains("ok: no problems, bus load 45.5 % (limit 50 %)"), "{out}");
}

#[test]
fn dbc_check_exits_1_on_problems_with_file_and_line() {
    let o = hilbench(&["dbc", "check", "--dbc", &fixture("broken.dbc")]);
    assert_eq!(o.status.code(), Some(1));
    let out = stdout(&o);
    assert!(out.contains("error: ") && out.contains("broken.dbc:11: First.Overlap: overlaps Speed"), "{out}");
    assert!(out.contains("lint: ") && out.contains("broken.dbc:13: First.NoUnit: no unit"), "{out}");
    assert!(out.contains("3 error(s), 3 lint(s)"), "{out}");
}

#[test]
fn dbc_check_tells_a_broken_dbc_from_one_that_breaks_our_contract() {
    // Valid, but multiplexed and without units or cycle times: lints, which fail only --strict.
    let o = hilbench(&["dbc", "check", "--dbc", &fixture("mux.dbc")]);
    assert_eq!(o.status.code(), Some(0), "{}", stdout(&o));
    assert!(stdout(&o).contains("ok: no errors; 8 lint(s)"), "{}", stdout(&o));
    let o = hilbench(&["dbc", "check", "--strict", "--dbc", &fixture("mux.dbc")]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stdout(&o).contains("0 error(s), 8 lint(s) (strict: lints fail)"), "{}", stdout(&o));
    // A file with no messages is not a message set.
    let dir = std::env::temp_dir().join(format!("hilbench-empty-dbc-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let empty = dir.join("empty.dbc");
    std::fs::write(&empty, "VERSION \"\"\nNS_ :\nBS_:\nBU_: A\n").expect("write");
    let o = hilbench(&["dbc", "check", "--dbc", &empty.display().to_string()]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stdout(&o).contains("no messages (BO_): expected at least one"), "{}", stdout(&o));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn dbc_check_exits_1_when_the_schedule_overloads_a_slower_bus() {
    let o = hilbench(&["dbc", "check", "--bitrate", "500000"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stdout(&o).contains("bus load 90.9 % exceeds 50 % at 500000 bit/s"), "{}", stdout(&o));
}

#[test]
fn dbc_check_exits_2_on_unreadable_input() {
    let o = hilbench(&["dbc", "check", "--dbc", &fixture("syntax.dbc")]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("syntax.dbc:5: not valid DBC syntax"));
    let o = hilbench(&["dbc", "check", "--dbc", "/nonexistent.dbc"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("/nonexistent.dbc: cannot read"));
}

#[test]
fn decode_prints_one_json_object_per_frame_and_skips_malformed_lines() {
    let dir = std::env::temp_dir().join(format!("hilbench-decode-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let log = dir.join("t.log");
    // EcuFast with Mode = Regen (raw 2 at bits 12..13), an unknown id, a malformed line.
    std::fs::write(&log, "(1.500000) vcan0 100#0020000000000000\n(1.6) vcan0 7AB#0102\nnot a frame\n")
        .expect("write log");
    let o = hilbench(&["decode", &log.display().to_string()]);
    assert_eq!(o.status.code(), Some(0));
    let lines: Vec<serde_json::Value> = stdout(&o).lines().map(|l| serde_json::from_str(l).expect("json")).collect();
    assert_eq!(lines.len(), 2);
    assert_eq!(lines[0]["t"], 1.5);
    assert_eq!(lines[0]["iface"], "vcan0");
    assert_eq!(lines[0]["id"], 256);
    assert_eq!(lines[0]["message"], "EcuFast");
    assert_eq!(lines[0]["signals"]["Mode"], 2.0);
    assert_eq!(lines[0]["labels"]["Mode"], "Regen");
    assert_eq!(lines[1]["message"], serde_json::Value::Null);
    assert_eq!(lines[1]["data"], "0102");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("t.log:3: skipped: timestamp \"not\": expected (seconds.micros)"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn decode_reads_what_candump_x_writes_and_only_the_active_mux_branch() {
    let dir = std::env::temp_dir().join(format!("hilbench-decode-x-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let log = dir.join("x.log");
    let mut text = b"(1.0) can0 100#0110000700000000 R\n".to_vec();
    text.extend_from_slice(b"(1.1) can0 100#02FE000700000000 T\n");
    text.extend_from_slice(b"\xff\xfe not utf-8\n");
    text.extend_from_slice(b"(1.2) can0 200#FFFFFFFFFFFFFFFF\n");
    text.extend_from_slice(b"(1.3) can0 20000004#0004000000000000\n");
    text.extend_from_slice(b"(1.4) can0 123#R\n");
    std::fs::write(&log, text).expect("write log");
    let o = hilbench(&["decode", "--dbc", &fixture("mux.dbc"), &log.display().to_string()]);
    assert_eq!(o.status.code(), Some(0));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("x.log:3: skipped: not UTF-8"), "{err}");
    let lines: Vec<serde_json::Value> = stdout(&o).lines().map(|l| serde_json::from_str(l).expect("json")).collect();
    assert_eq!(lines.len(), 5, "{}", stdout(&o));
    let keys = |v: &serde_json::Value| -> Vec<String> {
        v["signals"].as_object().map(|m| m.keys().cloned().collect()).unwrap_or_default()
    };
    assert_eq!(keys(&lines[0]), ["Always", "Speed", "Switch"]);
    assert_eq!(lines[0]["signals"]["Speed"], 1.6);
    assert_eq!(lines[0]["units"]["Speed"], "km/h");
    assert_eq!(keys(&lines[1]), ["Always", "Switch", "Temp"]);
    assert_eq!(lines[1]["signals"]["Temp"].as_i64(), Some(-2));
    assert_eq!(lines[2]["signals"]["Big"].as_u64(), Some(u64::MAX), "{}", lines[2]);
    assert_eq!(lines[3]["error_frame"], true);
    assert_eq!(lines[3]["id_hex"], "0x004");
    assert_eq!(lines[4]["remote"], true);
    let o = hilbench(&["decode", "--format", "table", "--dbc", &fixture("mux.dbc"), &log.display().to_string()]);
    let table = stdout(&o);
    assert!(table.contains("(1.000000) can0 0x100 [8] 01 10 00 07 00 00 00 00 ::\nMuxed(\n    Switch: 1,\n    Speed: 1.6 km/h,\n    Always: 7\n)"), "{table}");
    assert!(table.contains(":: error frame"), "{table}");
    let _ = std::fs::remove_dir_all(&dir);
}
