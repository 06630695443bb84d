//! `hilbench map check` as a user runs it: the real binary, its output and exit codes.

use std::path::PathBuf;
use std::process::{Command, Output};

fn hilbench(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_hilbench")).args(args).output().expect("hilbench runs")
}

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn text(o: &Output) -> String {
    format!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr))
}

#[test]
fn map_check_prints_what_the_bench_would_do_and_exits_by_what_it_found() {
    let vehicle = root().join("tests/fixtures/busmap/vehicle.map.toml");
    let o = hilbench(&["map", "check", vehicle.to_str().expect("path")]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let out = text(&o);
    assert!(out.contains("controller RBC on ") && out.contains("the bench simulates ESC VCU BMS INV"), "{out}");
    assert!(
        out.contains("ESC_WheelSpeeds.WhlSpd_FL") && out.contains("wheel_speed_front (times the wheel radius, 0.3 m)"),
        "{out}"
    );
    assert!(
        out.contains("RBC_Brake.BrakePressFront") && out.contains("friction_torque_front (30 N·m per bar)"),
        "{out}"
    );
    assert!(out.contains("lockstep: the tick on 0x7f0"), "{out}");
    assert!(out.contains("ok: no errors; 1 warning(s)"), "{out}");
    // Warnings fail with --strict.
    let o = hilbench(&["map", "check", "--strict", vehicle.to_str().expect("path")]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));

    // regen.dbc's own map: no problem at all.
    let regen = root().join("dbc/regen.map.toml");
    let o = hilbench(&["map", "check", regen.to_str().expect("path")]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    assert!(text(&o).contains("ok: no problems"), "{}", text(&o));

    // An error: exit 1, with the file and line.
    let dir = std::env::temp_dir().join(format!("cli-map-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("dir");
    let map = std::fs::read_to_string(&vehicle)
        .expect("map")
        .replace("dbc = \"vehicle.dbc\"", &format!("dbc = {:?}", root().join("tests/fixtures/busmap/vehicle.dbc")));
    let bad = dir.join("bad.toml");
    std::fs::write(&bad, map.replacen("LongAccel = \"long_accel\"", "LongAccel = \"soc\"", 1)).expect("write");
    let line = map.lines().position(|l| l.starts_with("LongAccel")).expect("line") + 1;
    let o = hilbench(&["map", "check", bad.to_str().expect("path")]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(text(&o).contains(&format!("error: {}:{line}: send.ESC_Vehicle.LongAccel: ESC_Vehicle.LongAccel is an acceleration (\"g\") and soc is a ratio", bad.display())), "{}", text(&o));

    // Unreadable: exit 2.
    let o = hilbench(&["map", "check", dir.join("missing.toml").to_str().expect("path")]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("missing.toml: cannot read"), "{}", text(&o));
    let _ = std::fs::remove_dir_all(&dir);
}
