//! `hilbench monitor` against a recorded log replayed on the virtual bus: the table's counts,
//! rates and E2E column match the log, a corrupted frame shows as such, a bad line is reported
//! with its number and loses nothing else.

#![allow(clippy::unwrap_used)] // test code: a failed unwrap is a failed test

use std::path::PathBuf;
use std::process::{Command, Output};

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
