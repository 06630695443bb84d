//! `hilbench fit` end to end on the shipped example: the fit_rig scenario's plant (its [plant]
//! tables play the real hardware) runs against the paper controller, and its frames.log alone —
//! CAN-quantised signals, seeded speed-sensor noise, a closed loop — must give the parameters
//! back within the tolerances of docs/fitting.md; the fitted file then drives `hilbench run`.

#![allow(clippy::unwrap_used)] // test code: a failed unwrap is a failed test

use std::path::PathBuf;
use std::process::{Command, Output};

use serde_json::Value;

fn hilbench(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_hilbench")).args(args).current_dir(root()).output().unwrap()
}

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn estimate<'a>(fit: &'a Value, name: &str) -> &'a Value {
    fit["models"]
        .as_array()
        .unwrap()
        .iter()
        .flat_map(|m| m["estimates"].as_array().unwrap())
        .find(|e| e["name"] == name)
        .unwrap_or_else(|| panic!("no estimate {name}"))
}

fn value(fit: &Value, name: &str) -> f64 {
    estimate(fit, name)["value"].as_f64().unwrap()
}

fn within(got: f64, want: f64, rel: f64, what: &str) {
    assert!((got / want - 1.0).abs() < rel, "{what}: {got} vs {want} (tolerance {} %)", rel * 100.0);
}

#[test]
fn the_shipped_rig_run_is_fitted_back_and_the_fit_drives_a_run() {
    let dir = std::env::temp_dir().join(format!("hilbench-fit-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let d = dir.to_str().unwrap();
    let o = hilbench(&["run", "fit_rig", "--out", d, "-q"]);
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    let log = dir.join("frames.log");
    let fit_toml = dir.join("fit.toml");
    let o = hilbench(&["fit", log.to_str().unwrap(), "--out", fit_toml.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    // Only the resistances' sum is observable: the output prints it and says the split is the prior's.
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(out.contains("motor.resistance_sum_ohm =") && out.contains("split in the prior's proportion"), "{out}");
    let fit: Value = serde_json::from_str(&std::fs::read_to_string(dir.join("fit.json")).unwrap()).unwrap();
    assert!(fit["skipped"].as_array().unwrap().is_empty(), "{}", fit["skipped"]);

    // The scenario's [plant] tables are the truth (scenarios/fit_rig.toml).
    within(value(&fit, "motor.ke_vs_per_rad"), 0.92, 0.005, "K_e");
    within(value(&fit, "motor.resistance_sum_ohm"), 2.0 * 0.012 + 0.005, 0.05, "2·R_phase + R_conv");
    within(value(&fit, "motor.phase_inductance_h"), 80e-6, 0.10, "L");
    within(value(&fit, "motor.gear_ratio"), 1.0, 0.002, "gear ratio");
    let (m, g, r) = (1325.0, 9.81, 0.3);
    let (f0, f1, f2) = (0.0096 * m * g, 0.3 / (r * r), 0.5 * 1.2 * 0.27 * 2.57);
    let got = |k| value(&fit, k);
    within(got("road_load.f0_n"), f0, 0.03, "f0");
    within(got("road_load.f2_n_per_mps2"), f2, 0.03, "f2");
    // f1 (the iron loss) is a few percent of the road load at these speeds: its interval is
    // what the data give, and the truth must lie in it; the road-load force itself within 3 %.
    let f1_ci = estimate(&fit, "road_load.f1_n_per_mps")["ci95"].as_f64().unwrap();
    assert!(
        (got("road_load.f1_n_per_mps") - f1).abs() < f1_ci,
        "f1 {} ± {f1_ci} vs {f1}",
        got("road_load.f1_n_per_mps")
    );
    for v in [5.0, 10.0, 15.0, 20.0] {
        let fitted = got("road_load.f0_n") + got("road_load.f1_n_per_mps") * v + got("road_load.f2_n_per_mps2") * v * v;
        within(fitted, f0 + f1 * v + f2 * v * v, 0.03, &format!("road load at {v} m/s"));
    }
    within(value(&fit, "brakes.time_constant_s"), 0.07, 0.05, "brake lag");
    // The pack is the default one: every corrected node stays at the truth (the prior here).
    within(value(&fit, "battery.capacity_scale"), 2.369, 0.01, "capacity scale");
    let mut ocv_nodes = 0;
    for m in fit["models"].as_array().unwrap() {
        for e in m["estimates"].as_array().unwrap() {
            let name = e["name"].as_str().unwrap();
            if name.starts_with("battery.cell.ocv_cell_v") {
                // The truth lies in the node's own 95 % interval, and that interval says
                // something (a node at the edge of the data, SOC 0.2 here, has the widest).
                let err = (e["value"].as_f64().unwrap() - e["prior"].as_f64().unwrap()).abs();
                let ci95 = e["ci95"].as_f64().unwrap();
                assert!(err < ci95 && ci95 < 0.015, "{name}: {err} V per cell from the truth, ± {ci95}");
                ocv_nodes += 1;
            }
        }
    }
    assert!(ocv_nodes >= 3, "{ocv_nodes} OCV nodes fitted");
    let v = &fit["validation"];
    let num = |k: &str| v[k].as_f64().unwrap();
    assert!(num("speed_rms_kph") < 0.5 && num("speed_rms_kph") < num("speed_rms_kph_prior"), "{v}");
    assert!(num("pack_current_rms_a") < 3.0 && num("pack_current_rms_a") < num("pack_current_rms_a_prior"), "{v}");
    let html = std::fs::read_to_string(dir.join("fit.html")).unwrap();
    assert!(html.contains("<svg") && html.contains("Held-out re-simulation"), "{html}");

    // The fitted file drives a run and is recorded in its summary.
    let run_dir = dir.join("run");
    let o = hilbench(&[
        "run",
        "brake_30kph_z03",
        "--plant",
        fit_toml.to_str().unwrap(),
        "--out",
        run_dir.to_str().unwrap(),
        "-q",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    let summary: Value = serde_json::from_str(&std::fs::read_to_string(run_dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["scenario"]["plant_file"].as_str(), fit_toml.to_str());
    // A sweep on the fitted plant; a grid over a parameter the fit sets is refused as ambiguous.
    let fit_arg = fit_toml.to_str().unwrap();
    let sweep_dir = dir.join("sweep");
    let sweep = |param: &str| {
        hilbench(&[
            "sweep",
            "brake_30kph_z03",
            "--param",
            param,
            "--plant",
            fit_arg,
            "--out",
            sweep_dir.to_str().unwrap(),
        ])
    };
    let o = sweep("initial.soc=0.5..0.7:2");
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    let o = sweep("plant.motor.ke_vs_per_rad=0.8..0.9:2");
    assert_eq!(o.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("conflicts with --plant"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bad_input_gets_a_clear_error_and_writes_nothing() {
    let dir = std::env::temp_dir().join(format!("hilbench-fit-bad-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    // A CSV without the DC-link voltage: the motor fit names what it needs.
    let csv = dir.join("rig.csv");
    let mut text = String::from("time_s,motor_speed_rpm,armature_current_a,boost_duty\n");
    for k in 0..500 {
        text.push_str(&format!("{},{},{},0.5\n", f64::from(k) * 1e-3, 600 + k, -100));
    }
    std::fs::write(&csv, text).unwrap();
    let out = dir.join("fit.toml");
    let o = hilbench(&["fit", csv.to_str().unwrap(), "--what", "motor", "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("the motor fit needs dc_link_voltage_v, which the data do not have"), "{err}");
    assert!(!out.exists());
    // A column map naming a signal the DBC does not have.
    let map = dir.join("map.toml");
    std::fs::write(&map, "motor_speed_rpm = \"PlantFast.Speed\"\n").unwrap();
    std::fs::write(dir.join("x.log"), "(0.000000) vcan0 080#0000000000000000\n").unwrap();
    let o = hilbench(&[
        "fit",
        dir.join("x.log").to_str().unwrap(),
        "--columns",
        map.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("motor_speed_rpm: message PlantFast has no signal \"Speed\""), "{err}");
    // A real run at constant speed: nothing to tell the motor's or the road's parameters by.
    std::fs::write(dir.join("cruise.csv"), "time_s,speed_kph\n0,50\n40,50\n").unwrap();
    std::fs::write(dir.join("cruise.toml"), "[driver]\ncsv = \"cruise.csv\"\n").unwrap();
    let run_dir = dir.join("cruise");
    let o = hilbench(&["run", dir.join("cruise.toml").to_str().unwrap(), "--out", run_dir.to_str().unwrap(), "-q"]);
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    let log = run_dir.join("frames.log");
    for (what, says) in [
        ("motor", "the log needs regenerative braking"),
        ("road-load", "a coast-down needs at least 10 s with no motor current"),
        ("brakes", "while friction-braking"),
    ] {
        let o = hilbench(&["fit", log.to_str().unwrap(), "--what", what, "--out", out.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(2), "{what}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(says), "{what}: {err}");
        assert!(!out.exists());
    }
    let _ = std::fs::remove_dir_all(&dir);
}
