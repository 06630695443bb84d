//! `hilbench monitor` against a recorded log replayed on the virtual bus: the table's counts,
//! rates and E2E column match the log, a corrupted frame shows as such, a bad line is reported
//! with its number and loses nothing else; a replay stops at once on a signal or its duration,
//! even in the middle of an hour-long gap between two frames; a page served beyond loopback is
//! announced with a warning.

#![allow(clippy::unwrap_used)] // test code: a failed unwrap is a failed test

use std::io::{BufRead, BufReader};
use std::path::PathBuf;
mod common;
use common::exits_within;

use std::process::{Child, Command, Output, Stdio};
use std::time::Duration;

fn hilbench(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_hilbench")).args(args).current_dir(root()).output().unwrap()
}

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// The table's line for `name`: count, rate and E2E text.
fn row(table: &str, name: &str) -> (u64, f64, String) {
    let line = table
        .lines()
        .find(|l| l.split_whitespace().nth(1) == Some(name))
        .unwrap_or_else(|| panic!("no {name} in\n{table}"));
    let f: Vec<&str> = line.split_whitespace().collect();
    (f[2].parse().unwrap(), f[3].parse().unwrap(), f[4..].join(" "))
}

#[test]
fn a_replayed_log_shows_every_message_with_its_rate_and_e2e_status() {
    let dir = std::env::temp_dir().join(format!("hilbench-monitor-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let o = hilbench(&["run", "scenarios/brake_30kph_z03.toml", "--out", dir.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    let log = std::fs::read_to_string(dir.join("frames.log")).unwrap();
    let ecu_fast = log.lines().filter(|l| l.contains(" 100#")).count() as u64;
    let chassis = log.lines().filter(|l| l.contains(" 090#")).count() as u64;
    // Corrupt one EcuBrake frame's payload (its CRC no longer holds) and add a line that is not CAN.
    let mut lines: Vec<String> = log.lines().map(str::to_string).collect();
    let i = lines.iter().position(|l| l.contains(" 110#")).unwrap();
    let (head, data) = lines[i].split_once('#').unwrap();
    let mut bytes = data.to_string().into_bytes();
    bytes[5] = if bytes[5] == b'0' { b'1' } else { b'0' };
    lines[i] = format!("{head}#{}", String::from_utf8(bytes).unwrap());
    lines.insert(3, "not a candump line".into());
    let edited = dir.join("edited.log");
    std::fs::write(&edited, lines.join("\n") + "\n").unwrap();

    let o = hilbench(&["monitor", "--replay", edited.to_str().unwrap(), "--speed", "0"]);
    let (table, err) = (String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr));
    assert_eq!(o.status.code(), Some(0), "{err}");
    assert!(err.contains("edited.log:4: skipped"), "{err}");
    let (n, rate, e2e) = row(&table, "EcuFast");
    assert_eq!(n, ecu_fast);
    assert!((rate - 1000.0).abs() <= 2.0, "EcuFast at {rate} Hz");
    assert_eq!(e2e, format!("ok {ecu_fast}"));
    let (n, rate, e2e) = row(&table, "PlantChassis");
    assert_eq!(n, chassis);
    assert!((rate - 100.0).abs() <= 1.0, "PlantChassis at {rate} Hz");
    assert!(e2e.starts_with("ok "), "{e2e}");
    let (_, _, e2e) = row(&table, "EcuBrake");
    assert_eq!(e2e, "1 wrong crc", "{table}");
    assert!(table.contains("FrictionTorqueFront = "), "{table}");
    assert!(table.starts_with(&format!("{} frames", log.lines().count())), "{table}");
}

#[test]
fn the_monitor_refuses_what_it_cannot_watch() {
    let o = hilbench(&["monitor", "--bus", "virtual"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--replay LOG or --bus socketcan:IFACE"));
    let o = hilbench(&["monitor", "--replay", "no/such.log"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("no/such.log: cannot open"));
}

/// Two frames an hour apart: at `--speed 1` the replay waits an hour between them. The line
/// between them is not a frame: the monitor reports it once it has played the first frame and
/// read on, so a test that has seen the report knows the monitor is in the gap (or about to be).
fn gap_log(tag: &str) -> (PathBuf, PathBuf) {
    let dir = std::env::temp_dir().join(format!("hilbench-monitor-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let log = dir.join("gap.log");
    let frame = "vbus0 080#1B100300004C0B00";
    std::fs::write(&log, format!("(1767225600.000000) {frame}\nnot a frame\n(1767229200.000000) {frame}\n")).unwrap();
    (dir, log)
}

fn spawn(args: &[&str]) -> Child {
    Command::new(env!("CARGO_BIN_EXE_hilbench"))
        .args(args)
        .current_dir(root())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

#[test]
fn a_replay_in_a_gap_between_frames_stops_at_once_on_its_duration() {
    let (dir, log) = gap_log("duration");
    let child = spawn(&["monitor", "--replay", log.to_str().unwrap(), "--duration", "0.5"]);
    let o = exits_within(child, Duration::from_secs(60), "--duration 0.5 in an hour-long gap");
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    let table = String::from_utf8_lossy(&o.stdout);
    assert!(table.starts_with("1 frames"), "the first frame was shown, the second not yet: {table}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_replay_in_a_gap_between_frames_stops_at_once_on_sigterm_and_ctrl_c() {
    let (dir, log) = gap_log("signal");
    for sig in ["-TERM", "-INT"] {
        let mut child = spawn(&["monitor", "--replay", log.to_str().unwrap()]);
        // Line 2's report comes after the first frame was played and before the wait for the
        // second: the signal arrives in the gap, not before it.
        let err = BufReader::new(child.stderr.take().unwrap());
        let (tx, rx) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            for line in err.lines().map_while(Result::ok) {
                if line.contains("gap.log:2: skipped") {
                    let _ = tx.send(());
                }
            }
        });
        if rx.recv_timeout(Duration::from_secs(60)).is_err() {
            let _ = child.kill();
            panic!("{sig}: the monitor did not report line 2 within 60 s");
        }
        let killed = Command::new("kill").args([sig, &child.id().to_string()]).status().unwrap();
        assert!(killed.success());
        let o = exits_within(child, Duration::from_secs(60), sig);
        assert_eq!(o.status.code(), Some(0), "{sig}: the monitor ends cleanly, not by the signal");
        assert!(String::from_utf8_lossy(&o.stdout).starts_with("1 frames"), "{sig}: the table is printed");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_live_page_beyond_loopback_is_served_with_a_warning() {
    let (dir, log) = gap_log("live");
    let o = hilbench(&["monitor", "--replay", log.to_str().unwrap(), "--speed", "0", "--live", "0.0.0.0:0"]);
    assert_eq!(o.status.code(), Some(0));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("served on every network interface of this machine with no authentication"), "{err}");
    // Loopback, the default: no warning.
    let o = hilbench(&["monitor", "--replay", log.to_str().unwrap(), "--speed", "0", "--live"]);
    assert_eq!(o.status.code(), Some(0));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("live view at http://127.0.0.1:") && !err.contains("warning"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}
