//! `hilbench dbc check` and `hilbench decode` as a user runs them: the real binary, its exit codes
//! and its output.

use std::io::{BufRead, BufReader, Read};
use std::path::PathBuf;
use std::process::{Command, Output, Stdio};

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

fn temp_dir(tag: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("hilbench-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir
}

#[test]
fn a_file_that_is_not_a_dbc_is_unreadable_input_and_the_message_says_what_it_is() {
    // Exit 2 (unreadable input) in every command, with what the file is instead of the parser's
    // grammar rules; exit 1 is for a DBC that loads and has problems.
    let dir = temp_dir("not-dbc");
    let text = dir.join("notes.txt");
    std::fs::write(&text, "hello\nworld\n").expect("write");
    let binary = dir.join("image.dbc");
    std::fs::write(&binary, [0x7F, b'E', b'L', b'F', 0xFF, 0xFE, 0x00, 0x01]).expect("write");
    let regen =
        std::fs::read_to_string(PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../dbc/regen.dbc")).expect("dbc");
    let colon = regen.replacen("BO_ 128 PlantFast: 8 PLANT", "BO_ 128 PlantFast 8 PLANT", 1);
    assert_ne!(colon, regen);
    let line = regen.lines().position(|l| l.starts_with("BO_ 128 PlantFast")).expect("PlantFast") + 1;
    let broken = dir.join("broken.dbc");
    std::fs::write(&broken, colon).expect("write");
    let empty = dir.join("empty.dbc");
    std::fs::write(&empty, "").expect("write");
    let stderr = |o: &Output| String::from_utf8_lossy(&o.stderr).into_owned();

    let o = hilbench(&["dbc", "check", "--dbc", text.to_str().expect("path")]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("notes.txt:1: not a DBC file: nothing in it is DBC syntax"), "{}", stderr(&o));
    let o = hilbench(&["dbc", "check", "--dbc", binary.to_str().expect("path")]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("image.dbc: not a DBC file: binary data (NUL bytes), not text"), "{}", stderr(&o));
    let o = hilbench(&["dbc", "check", "--dbc", broken.to_str().expect("path")]);
    assert_eq!(o.status.code(), Some(2));
    let err = stderr(&o);
    assert!(
        err.contains(&format!("broken.dbc:{line}: not valid DBC syntax: this line starts no DBC statement")),
        "{err}"
    );
    assert!(err.contains(" BO_, ") && err.contains("or the end of the file"), "{err}");
    assert!(!err.contains("env_var") && !err.contains("EOI"), "grammar rule names: {err}");
    // The same loader behind decode (and monitor, fit): the same message and exit code.
    let log = dir.join("one.log");
    std::fs::write(&log, "(1.0) vcan0 100#00\n").expect("write");
    let o = hilbench(&["decode", "--dbc", text.to_str().expect("path"), log.to_str().expect("path")]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("not a DBC file"), "{}", stderr(&o));
    // An empty file loads (it is a DBC without messages): a problem, exit 1, the file named once.
    let o = hilbench(&["dbc", "check", "--dbc", empty.to_str().expect("path")]);
    assert_eq!(o.status.code(), Some(1));
    let out = stdout(&o);
    assert!(out.contains("error: ") && out.contains("empty.dbc:1: no messages (BO_)"), "{out}");
    assert!(!out.contains("empty.dbc: no messages"), "the file named twice: {out}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_dbc_in_the_windows_code_page_loads_as_candb_writes_it() {
    // CANdb++ saves a DBC in Windows-1252: "°C" is 0xB0 0x43, "Kühlmittel" has 0xFC. Such a file
    // is not UTF-8, and it must load (issue 33).
    let dir = temp_dir("cp1252");
    let regen =
        std::fs::read_to_string(PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../dbc/regen.dbc")).expect("dbc");
    let edited = regen.replacen("[-40|160] \"degC\"", "[-40|160] \"\u{B0}C\"", 1).replacen(
        "CM_ SG_ 128 HallSector \"Hall",
        "CM_ SG_ 128 HallSector \"K\u{FC}hlmittel \u{2013} Hall",
        1,
    );
    assert_ne!(edited, regen);
    // To Windows-1252: U+0000..U+00FF are its own bytes, the en dash is 0x96.
    let bytes: Vec<u8> =
        edited.chars().map(|c| if c == '\u{2013}' { 0x96 } else { u8::try_from(c).expect("Latin-1") }).collect();
    assert!(std::str::from_utf8(&bytes).is_err());
    let path = dir.join("cp1252.dbc");
    std::fs::write(&path, &bytes).expect("write");

    let o = hilbench(&["dbc", "check", "--dbc", path.to_str().expect("path")]);
    let out = stdout(&o);
    assert!(out.contains("read as Windows-1252 (the file is not UTF-8)"), "{out}");
    assert!(!out.contains("error: "), "{out}");

    // The unit comes out as the author wrote it.
    let log = dir.join("bms.log");
    std::fs::write(&log, "(1.000000) vbus0 093#00000000000000\n").expect("write");
    let o = hilbench(&["decode", "--dbc", path.to_str().expect("path"), log.to_str().expect("path")]);
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(stdout(&o).contains("\u{B0}C"), "{}", stdout(&o));
}

#[test]
fn decode_skips_a_line_longer_than_any_candump_line_and_reads_on() {
    let dir = temp_dir("decode-long");
    let log = dir.join("long.log");
    let mut text = b"(1.000000) vcan0 100#0020000000000000\n(1.1) vcan0 ".to_vec();
    text.extend(std::iter::repeat_n(b'F', 5_000_000));
    text.extend_from_slice(b"\n(1.200000) vcan0 7AB#0102\n");
    std::fs::write(&log, text).expect("write log");
    let o = hilbench(&["decode", log.to_str().expect("path")]);
    assert_eq!(o.status.code(), Some(0));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("long.log:2: skipped: 5000012 bytes long, longer than any candump line"), "{err}");
    let lines: Vec<serde_json::Value> = stdout(&o).lines().map(|l| serde_json::from_str(l).expect("json")).collect();
    assert_eq!(lines.len(), 2, "{}", stdout(&o));
    assert_eq!((lines[0]["message"].as_str(), lines[1]["t"].as_f64()), (Some("EcuFast"), Some(1.2)));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn decode_into_a_closed_pipe_ends_quietly_with_exit_0() {
    // `hilbench decode LOG | head -1`: far more output than a pipe holds, the reader gone after
    // one line. Like other Unix tools: no "Broken pipe" error, exit 0.
    let dir = temp_dir("decode-pipe");
    let log = dir.join("many.log");
    let text: String =
        (0..100_000).map(|k| format!("({}.{:06}) vcan0 100#0020000000000000\n", k / 1000, k % 1000 * 1000)).collect();
    std::fs::write(&log, text).expect("write log");
    for format in ["json", "table"] {
        let mut child = Command::new(env!("CARGO_BIN_EXE_hilbench"))
            .args(["decode", "--format", format, log.to_str().expect("path")])
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("spawn");
        let mut first = String::new();
        BufReader::new(child.stdout.take().expect("stdout")).read_line(&mut first).expect("a line");
        assert!(first.contains("0x100") || first.contains("EcuFast"), "{first}");
        // The reader is dropped here: the pipe is closed with most of the output unwritten.
        let status = child.wait().expect("wait");
        let mut err = String::new();
        child.stderr.take().expect("stderr").read_to_string(&mut err).expect("stderr");
        assert_eq!(status.code(), Some(0), "{format}: {err}");
        assert!(err.is_empty(), "{format}: {err}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn decode_help_names_both_output_formats() {
    let o = hilbench(&["--help"]);
    let help = stdout(&o);
    let line = help.lines().find(|l| l.trim_start().starts_with("decode")).expect("decode in --help");
    assert!(line.contains("one JSON object per frame, or a table"), "{line}");
}
