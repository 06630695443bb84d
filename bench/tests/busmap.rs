//! Bus maps (issue 33): regen.dbc's own map describes what the adapter does, a foreign vehicle's
//! map checks clean, and each kind of mistake is reported at its line.

#![allow(clippy::unwrap_used)] // test code: a failed unwrap is a failed test

use std::path::{Path, PathBuf};

use bench::adapter::{PlantAdapter, RunState};
use bench::busmap::{self, Bridge, CheckOptions, Report, Severity};
use dbc::runtime::Decoder;
use plant::Sensors;
use plant::driver::Pedals;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap().to_path_buf()
}

fn fixtures() -> PathBuf {
    root().join("tests/fixtures/busmap")
}

fn vehicle_map() -> String {
    std::fs::read_to_string(fixtures().join("vehicle.map.toml")).unwrap()
}

fn check(text: &str) -> Report {
    busmap::check_text(text, "m.toml", &fixtures(), &CheckOptions::default()).unwrap()
}

/// Decodes, with `decoder`, the first frame of each message `map` sends and checks that each
/// mapped signal carries the map's conversion of the plant's value (within half a step of the
/// signal); returns how many signals were compared.
fn assert_frames_carry_the_map(
    map: &busmap::BusMap,
    decoder: &Decoder,
    frames: &[firmware_link::frame::Frame],
    s: &Sensors,
    pedals: &Pedals,
    speed_mps: f64,
) -> usize {
    let mut compared = 0;
    for r in &map.send {
        let Some(v) = busmap::quantity::plant_value(r.quantity.name, s, pedals, speed_mps) else { continue };
        let f = frames.iter().find(|f| decoder.message(f.id()).is_some_and(|m| m.name == r.message)).unwrap();
        let d = decoder.decode(f.id(), f.data()).unwrap();
        let sig = d.signals.iter().find(|x| x.name == r.signal).unwrap();
        let factor = d.message.signal(&r.signal).unwrap().layout.factor;
        let want = r.to_signal(v);
        assert!(
            (sig.value - want).abs() <= factor * 0.5 + 1e-9,
            "{}.{}: the adapter sent {}, the map says {want}",
            r.message,
            r.signal,
            sig.value
        );
        compared += 1;
    }
    compared
}

#[test]
fn regen_dbcs_map_checks_clean_and_describes_what_the_adapter_sends() {
    let report = busmap::check(&root().join("dbc/regen.map.toml"), &CheckOptions::default()).unwrap();
    assert!(report.problems.is_empty(), "{:?}", report.problems);
    let map = report.map.unwrap();
    assert!((report.bus_load - 0.455).abs() < 0.001, "the schedule dbc check costs: {}", report.bus_load);
    assert_eq!(report.restbus, Vec::<String>::new(), "every PLANT message is mapped or the contract's");

    // The adapter's frames over one 100 ms cycle of every message, at sensor values inside every
    // signal's range, decoded with regen.dbc: each mapped signal carries the rule's conversion
    // of the plant's value.
    let s = Sensors {
        motor_speed_rpm: 2_345.0,
        armature_current_a: -87.5,
        dc_link_voltage_v: 74.3,
        back_emf_v: 61.2,
        hall_sector: 4,
        wheel_speed_front_radps: 41.7,
        wheel_speed_rear_radps: 42.1,
        long_accel_mps2: -3.9,
        soc: 0.8123,
        pack_voltage_v: 75.1,
        pack_current_a: -43.25,
        max_charge_current_a: 70.0,
        max_discharge_current_a: 210.0,
        pack_temperature_degc: 24.6,
    };
    let pedals = Pedals { accel_pct: 12.5, brake_pct: 37.1 };
    let mut a = PlantAdapter::new(bench::plan::Mode::Lockstep);
    let mut frames = Vec::new();
    for ms in 0..100 {
        a.outbound(ms * 1000, &s, &pedals, 0.0, RunState::Running, &mut frames);
    }
    let checked = assert_frames_carry_the_map(&map, &Decoder::regen(), &frames, &s, &pedals, 0.0);
    assert_eq!(checked, 16, "every sensor and pedal signal compared");
}

#[test]
fn a_foreign_vehicles_map_checks_clean_with_its_conversions() {
    let report = check(&vehicle_map());
    let w: Vec<&str> = report.problems.iter().map(|p| p.message.as_str()).collect();
    assert_eq!(w.len(), 1, "{w:?}");
    assert!(w[0].contains("BMS_Limits.CoolantTemp is read by RBC and nothing maps it"), "{w:?}");
    assert_eq!(report.problems[0].severity, Severity::Warning);
    let map = report.map.unwrap();
    assert_eq!(map.simulated, ["ESC", "VCU", "BMS", "INV"]);
    assert_eq!((map.send.len(), map.receive.len(), map.protection.len()), (17, 7, 9));
    assert_eq!(map.restbus, ["VCU_Status", "ESC_Diag"]);
    assert_eq!(report.unmapped_received, ["RBC_Diag.DiagMux", "RBC_Diag.BoardTemp", "RBC_Diag.SwVersion"]);

    let rule = |sig: &str| map.send.iter().chain(&map.receive).find(|r| r.signal == sig).unwrap();
    // 50 rad/s on a 0.3 m wheel is 15 m/s, 54 km/h.
    let fl = rule("WhlSpd_FL");
    assert_eq!(fl.bridge, Bridge::WheelRadius(0.3));
    assert!((fl.to_signal(50.0) - 54.0).abs() < 1e-9);
    // 1 g is 9.80665 m/s²; 3000 rpm is 100π rad/s; 0.8 SOC is 80 %; 25 °C stays 25 °C.
    assert!((rule("LongAccel").to_signal(-9.806_65) + 1.0).abs() < 1e-12);
    assert!((rule("MotorSpeed").to_signal(100.0 * std::f64::consts::PI) - 3000.0).abs() < 1e-9);
    assert!((rule("StateOfCharge").to_signal(0.8) - 80.0).abs() < 1e-12);
    assert!((rule("PackTemp").to_signal(25.0) - 25.0).abs() < 1e-12);
    // 100 bar at 30 N·m per bar is 3000 N·m at the front, at 15 N·m per bar 1500 at the rear.
    assert!((rule("BrakePressFront").to_plant(100.0) - 3000.0).abs() < 1e-9);
    assert!((rule("BrakePressRear").to_plant(100.0) - 1500.0).abs() < 1e-9);
    assert_eq!(rule("InverterMode").states, [("off".into(), 1), ("drive".into(), 2), ("regen".into(), 3)]);
    // Profiles from the named signals' bits.
    assert_eq!(
        map.protection["ESC_WheelSpeeds"],
        dbc::e2e::Profile::P1 {
            data_id: 0x1234,
            mode: dbc::e2e::DataIdMode::Both,
            crc_offset: 0,
            counter_offset: 8,
            nibble_offset: 0
        }
    );
    assert_eq!(map.protection["BMS_State"], dbc::e2e::Profile::P5 { data_id: 0x50E5, offset: 0 });
    assert_eq!(map.protection["ESC_Vehicle"], dbc::e2e::Profile::Counter { offset: 32, bits: 4, max: 15 });
    assert_eq!(map.lockstep_tick, firmware_link::frame::StandardId::new(0x7F0).map(firmware_link::frame::Id::Standard));
}

/// The map with `from` replaced by `to`, and the errors its check reports, as (line, text).
fn broken(from: &str, to: &str) -> (String, Vec<(Option<usize>, String)>) {
    let text = vehicle_map();
    assert!(text.contains(from), "{from}");
    let edited = text.replacen(from, to, 1);
    let r = check(&edited);
    assert!(r.map.is_none() || r.problems.iter().all(|p| p.severity == Severity::Warning));
    let errors =
        r.problems.into_iter().filter(|p| p.severity == Severity::Error).map(|p| (p.line, p.message)).collect();
    (edited, errors)
}

fn line_of(text: &str, needle: &str) -> Option<usize> {
    text.lines().position(|l| l.contains(needle)).map(|i| i + 1)
}

/// After the edit, an error that `says` this at the line of the edited text that holds
/// `line_text` (the empty string: a problem of a section, at its own line).
fn assert_problem(from: &str, to: &str, line_text: &str, says: &str) {
    let (edited, p) = broken(from, to);
    let want = line_of(&edited, line_text);
    assert!(
        p.iter().any(|(l, m)| *l == want && m.contains(says)),
        "expected {says:?} at line {want:?} after {from:?} -> {to:?}; got {p:?}"
    );
}

#[test]
fn every_mistake_is_reported_at_its_line() {
    assert_problem(
        "\"wheel_speed_rear\"\nWhlSpd_RR",
        "\"wheel_speed_back\"\nWhlSpd_RR",
        "WhlSpd_RL",
        "no quantity \"wheel_speed_back\"",
    );
    assert_problem(
        "VehicleSpeed = \"vehicle_speed\"",
        "VehicleSpeed = \"soc\"",
        "VehicleSpeed",
        "is a speed (\"km/h\") and soc is a ratio",
    );
    assert_problem(
        "BoostDuty = \"boost_duty\"",
        "BoostDuty = \"soc\"",
        "BoostDuty",
        "soc is a quantity to send, not to receive",
    );
    assert_problem(
        "[brake]\nfront_nm_per_bar = 30.0\nrear_nm_per_bar = 15.0\n",
        "",
        "BrakePressFront",
        "is a pressure (bar) and friction_torque_front a torque",
    );
    assert_problem(
        "counter = \"ESC_Counter\"",
        "counter = \"WhlSpd_FL\"",
        "counter = \"WhlSpd_FL\"",
        "WhlSpd_FL's bits are not one run (a Motorola signal across bytes)",
    );
    assert_problem(
        "counter = \"ESC_Counter\"",
        "counter = \"ESC_Crc\"",
        "counter = \"ESC_Crc\"",
        "ESC_WheelSpeeds.ESC_Crc is 8 bits: the profile's counter is 4 bits",
    );
    assert_problem(
        "profile = \"p1\"\ncrc = \"INV_Crc\"\ncounter = \"INV_Counter\"\ndata_id = 0x0201",
        "profile = \"p2\"\ncrc = \"INV_Crc\"\ncounter = \"INV_Counter\"\ndata_ids = [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16]",
        "[e2e.INV_Status]",
        "Profile 2 puts its CRC in byte 0 and its counter in byte 1's low nibble",
    );
    assert_problem("tick_id = 0x7F0", "tick_id = 0x201", "tick_id", "is INV_Status's id");
    assert_problem(
        "BrakePressRear = \"friction_torque_rear\"\n",
        "",
        "[receive.RBC_Request]",
        "no signal carries friction_torque_rear",
    );
    assert_problem(
        "RbcState = \"controller_state\"",
        "RbcState = \"controller_state\"\n[receive.RBC_Diag]\nBoardTemp = \"controller_faults\"",
        "BoardTemp",
        "is multiplexed",
    );
    assert_problem("controller = \"RBC\"", "controller = \"ABS\"", "controller = ", "\"ABS\" is not a node");
    assert_problem(
        "[send.INV_Status]",
        "[send.RBC_Status]",
        "[send.RBC_Status]",
        "RBC_Status is sent by RBC, which the bench does not simulate",
    );
    assert_problem(
        "off = 1, drive = 2, regen = 3",
        "off = 1, drive = 2, regen = 4",
        "InverterMode",
        "raw 4 does not fit",
    );
    assert_problem("data_id = 0x1234\n", "data_id = 0x1234\ncrc_width = 8\n", "crc_width", "unknown field `crc_width`");
    // Inside a rule's table too: the key, at its line (not "did not match any variant").
    assert_problem(
        "InverterMode = { quantity = \"motor_mode\",",
        "InverterMode = { quantity = \"motor_mode\", sgn = -1,",
        "InverterMode",
        "unknown field `sgn`",
    );
    // A command from two signals, however far apart (RegenCurrentReq lies between them).
    assert_problem(
        "TorqueRequest = \"drive_torque\"",
        "TorqueRequest = \"friction_torque_front\"",
        "BrakePressFront",
        "friction_torque_front is already carried by RBC_Request.TorqueRequest",
    );
    // The E2E fields are the profile's to write.
    assert_problem(
        "WhlSpd_RR = \"wheel_speed_rear\"",
        "WhlSpd_RR = \"wheel_speed_rear\"\nESC_Counter = \"hall_sector\"",
        "ESC_Counter = ",
        "holds the message's E2E fields",
    );
}

#[test]
fn a_signal_that_cannot_carry_the_plants_range_is_a_warning() {
    // Wheel speeds in 0.01 km/h steps on 12 bits end at 40.95 km/h: the paper's car goes faster.
    // A rule may name the unit the DBC gets wrong or leaves out.
    let text = vehicle_map().replacen(
        "VehicleSpeed = \"vehicle_speed\"",
        "VehicleSpeed = { quantity = \"vehicle_speed\", unit = \"mph\" }",
        1,
    );
    let r = check(&text);
    let map = r.map.unwrap();
    let v = map.send.iter().find(|r| r.signal == "VehicleSpeed").unwrap();
    assert!((v.to_signal(0.44704) - 1.0).abs() < 1e-12);

    let dbc_text = std::fs::read_to_string(fixtures().join("vehicle.dbc")).unwrap();
    let narrow =
        dbc_text.replacen("WhlSpd_FL : 23|12@0+ (0.05,0) [0|204.75]", "WhlSpd_FL : 23|12@0+ (0.01,0) [0|40.95]", 1);
    let dir = std::env::temp_dir().join(format!("busmap-narrow-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("vehicle.dbc"), narrow).unwrap();
    let r = busmap::check_text(&vehicle_map(), "m.toml", &dir, &CheckOptions::default()).unwrap();
    let _ = std::fs::remove_dir_all(&dir);
    let p = r.problems.iter().find(|p| p.field == "send.ESC_WheelSpeeds.WhlSpd_FL").unwrap();
    assert_eq!(p.severity, Severity::Warning);
    assert!(
        p.message.contains("carries 0..40.95 km/h") && p.message.contains("values beyond saturate"),
        "{}",
        p.message
    );
    assert_eq!(p.line, line_of(&vehicle_map(), "WhlSpd_FL"));
}

#[test]
fn the_adapter_speaks_a_foreign_matrix_as_its_map_says() {
    // The adapter built from the foreign map: Motorola wheel speeds in km/h on an extended id
    // under Profile 1, a counter alone, a J1850 CRC, Profile 5, offsets and 0.1 A steps. Its
    // frames over 100 ms, decoded with vehicle.dbc by the run-time decoder (another code path):
    // every mapped signal carries the map's conversion, every protected frame checks.
    let report = check(&vehicle_map());
    let map = report.map.unwrap();
    let mut a = PlantAdapter::with_map(&map, bench::plan::Mode::Realtime).unwrap();
    let s = Sensors {
        motor_speed_rpm: 2_345.0,
        armature_current_a: -87.5,
        dc_link_voltage_v: 74.3,
        wheel_speed_front_radps: 41.7,
        wheel_speed_rear_radps: 42.1,
        long_accel_mps2: -3.9,
        soc: 0.8123,
        pack_voltage_v: 75.1,
        pack_current_a: -43.25,
        max_charge_current_a: 70.0,
        max_discharge_current_a: 210.0,
        pack_temperature_degc: 24.6,
        ..Sensors::default()
    };
    let pedals = Pedals { accel_pct: 12.5, brake_pct: 37.1 };
    let speed_mps = 12.34;
    let mut frames = Vec::new();
    for ms in 0..100 {
        a.outbound(ms * 1000, &s, &pedals, speed_mps, RunState::Running, &mut frames);
    }
    // 10 ms messages ten times, 20 ms five times, 100 ms once.
    let count = |name: &str| {
        frames.iter().filter(|f| map.dbc.messages.iter().any(|m| m.name == name && m.can_id() == Some(f.id()))).count()
    };
    assert_eq!(
        [count("ESC_WheelSpeeds"), count("ESC_Vehicle"), count("VCU_Pedals"), count("BMS_State"), count("INV_Status")],
        [10, 5, 10, 1, 10]
    );
    let decoder = Decoder::new(map.dbc.clone());
    let compared = assert_frames_carry_the_map(&map, &decoder, &frames, &s, &pedals, speed_mps);
    assert_eq!(compared, 17);
    for f in &frames {
        let name = &decoder.message(f.id()).unwrap().name;
        let Some(profile) = map.protection.get(name.as_str()) else { continue };
        assert!(
            matches!(profile.check(f.data()), dbc::e2e::E2eCheck::Ok { .. }),
            "{name}: {:?}",
            profile.check(f.data())
        );
    }
}

#[test]
fn a_mapped_message_that_is_not_cyclic_needs_the_maps_cycle_and_then_goes_out_on_it() {
    let dbc_text = std::fs::read_to_string(fixtures().join("vehicle.dbc")).unwrap();
    let noncyclic = dbc_text.replacen(
        "BA_ \"GenMsgSendType\" BO_ 1952 8;",
        "BA_ \"GenMsgSendType\" BO_ 1952 8;\nBA_ \"GenMsgSendType\" BO_ 929 8;",
        1,
    );
    assert_ne!(noncyclic, dbc_text);
    let dir = std::env::temp_dir().join(format!("busmap-noncyclic-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("vehicle.dbc"), noncyclic).unwrap();
    let r = busmap::check_text(&vehicle_map(), "m.toml", &dir, &CheckOptions::default()).unwrap();
    assert!(
        r.problems
            .iter()
            .any(|p| p.severity == Severity::Error && p.message.contains("BMS_Limits is not a cyclic message")),
        "{:?}",
        r.problems
    );
    let map_text = format!("{}\n[message.BMS_Limits]\ncycle_ms = 50\n", vehicle_map());
    let r = busmap::check_text(&map_text, "m.toml", &dir, &CheckOptions::default()).unwrap();
    let _ = std::fs::remove_dir_all(&dir);
    let map = r.map.unwrap_or_else(|| panic!("{:?}", r.problems));
    let mut a = PlantAdapter::with_map(&map, bench::plan::Mode::Realtime).unwrap();
    let mut frames = Vec::new();
    for ms in 0..100 {
        a.outbound(ms * 1000, &Sensors::default(), &Pedals::default(), 0.0, RunState::Running, &mut frames);
    }
    let id = map.dbc.message_by_name("BMS_Limits").and_then(|m| m.can_id()).unwrap();
    assert_eq!(frames.iter().filter(|f| f.id() == id).count(), 2, "every 50 ms over 100 ms");
}

#[test]
fn the_adapter_takes_a_foreign_controllers_commands_as_its_map_says() {
    // RBC's request (its own raw values for the inverter's modes), its brake pressures in bar
    // (Motorola, through [brake]'s N·m per bar) and its status, each protected as the map says (Profile 1,
    // Profile 5, a counter alone) and laid out as vehicle.dbc says: the plant obeys them in its
    // own units. Then three brake frames with a broken CRC: the plant brakes on its own.
    use firmware_link::frame::Frame;
    use plant::{MotorMode, PlantParams};
    let map = check(&vehicle_map()).map.unwrap();
    let mut a = PlantAdapter::with_map(&map, bench::plan::Mode::Realtime).unwrap();
    let frame = |name: &str, values: &[(&str, f64)], counter: u8| -> Frame {
        let m = map.dbc.message_by_name(name).unwrap();
        let mut data = vec![0u8; m.size];
        for (sig, v) in values {
            let l = m.signal(sig).unwrap().layout;
            dbc::bits::insert(&mut data, &l, dbc::codec::round(l.raw_of(*v)));
        }
        map.protection[name].protect(&mut data, counter);
        Frame::new(m.can_id().unwrap(), &data).unwrap()
    };
    let request = [("InverterMode", 3.0), ("BoostDuty", 0.42), ("TorqueRequest", 0.0), ("RegenCurrentReq", 87.5)];
    let (p, pedals) = (PlantParams::default(), Pedals::default());
    assert_eq!(a.actuation(0, &pedals, &p).mode, MotorMode::Off);
    assert!(a.safe_state() && !a.report().heard);
    for step in 0..5u8 {
        let t_us = u64::from(step) * 10_000;
        a.inbound(t_us, &frame("RBC_Request", &request, step));
        // Before the brake message has been heard the plant does not obey the request alone.
        if step == 0 {
            a.actuation(t_us, &pedals, &p);
            assert!(a.safe_state());
        }
        a.inbound(t_us, &frame("RBC_Brake", &[("BrakePressFront", 12.3), ("BrakePressRear", 4.5)], step));
        a.inbound(t_us, &frame("RBC_Status", &[("RbcState", 3.0)], step));
    }
    let act = a.actuation(40_000, &pedals, &p);
    assert!(!a.safe_state());
    assert_eq!(act.mode, MotorMode::Regen);
    assert!((act.boost_duty - 0.42).abs() < 1e-12, "{}", act.boost_duty);
    assert!((act.friction_torque_front_nm - 12.3 * 30.0).abs() < 1e-9, "{}", act.friction_torque_front_nm);
    assert!((act.friction_torque_rear_nm - 4.5 * 15.0).abs() < 1e-9, "{}", act.friction_torque_rear_nm);
    assert!((a.report().regen_current_cmd_a - 87.5).abs() < 1e-9);
    assert!(a.report().heard);
    assert_eq!(a.report().state_code(), 3);
    assert_eq!(a.last_command_us(), Some(40_000));
    for step in 5..8u8 {
        let t_us = u64::from(step) * 10_000;
        a.inbound(t_us, &frame("RBC_Request", &request, step));
        let good = frame("RBC_Brake", &[("BrakePressFront", 12.3), ("BrakePressRear", 4.5)], step);
        let mut data = good.data().to_vec();
        data[4] ^= 0x5A; // RBC_BrakeCrc's low byte
        a.inbound(t_us, &Frame::new(good.id(), &data).unwrap());
        a.inbound(t_us, &frame("RBC_Status", &[("RbcState", 3.0)], step));
    }
    let act = a.actuation(70_000, &pedals, &p);
    assert!(a.safe_state());
    assert_eq!(act.mode, MotorMode::Off);
    assert_eq!(a.link_counters().wrong_crc, 3);
}

#[test]
fn the_rest_of_the_bus_goes_out_on_its_cycles_with_its_start_values() {
    // VCU_Status and ESC_Diag carry nothing the map fills: over 100 ms VCU_Status goes out on its
    // 50 ms cycle with its start values and a counter that counts, ESC_Diag once with the group
    // its switch's start value (2) selects; BMS_Limits' unmapped CoolantTemp carries its start
    // value (raw 65: 25 °C).
    let map = check(&vehicle_map()).map.unwrap();
    let mut a = PlantAdapter::with_map(&map, bench::plan::Mode::Realtime).unwrap();
    let mut frames = Vec::new();
    for ms in 0..100 {
        a.outbound(ms * 1000, &Sensors::default(), &Pedals::default(), 0.0, RunState::Running, &mut frames);
    }
    let decoder = Decoder::new(map.dbc.clone());
    let of = |name: &str| -> Vec<&firmware_link::frame::Frame> {
        frames.iter().filter(|f| decoder.message(f.id()).is_some_and(|m| m.name == name)).collect()
    };
    let value = |f: &firmware_link::frame::Frame, sig: &str| {
        decoder.decode(f.id(), f.data()).unwrap().signals.iter().find(|s| s.name == sig).map(|s| s.value)
    };
    let status = of("VCU_Status");
    assert_eq!(status.len(), 2);
    for (i, f) in status.iter().enumerate() {
        assert_eq!(value(f, "VcuState"), Some(3.0));
        assert_eq!(value(f, "VcuReady"), Some(1.0));
        assert_eq!(value(f, "AmbientTemp"), Some(25.0));
        assert_eq!(map.protection["VCU_Status"].check(f.data()), dbc::e2e::E2eCheck::Ok { counter: i as u8 });
    }
    let diag = of("ESC_Diag");
    assert_eq!(diag.len(), 1);
    assert_eq!(diag[0].data(), [2, 2222u16.to_le_bytes()[0], 2222u16.to_le_bytes()[1]]);
    let limits = of("BMS_Limits");
    assert_eq!(value(limits[0], "CoolantTemp"), Some(25.0));
}

#[test]
fn a_command_message_that_cannot_time_out_is_an_error_and_an_unsent_restbus_message_a_warning() {
    // RBC_Status as an event message: a silent controller would keep it valid for ever. ESC_Diag
    // without a cycle: the bench cannot send it, and says so.
    let dbc_text = std::fs::read_to_string(fixtures().join("vehicle.dbc")).unwrap();
    let edited = dbc_text.replacen("BA_ \"GenMsgCycleTime\" BO_ 1300 100;", "", 1).replacen(
        "BA_ \"GenMsgSendType\" BO_ 1952 8;",
        "BA_ \"GenMsgSendType\" BO_ 1952 8;\nBA_ \"GenMsgSendType\" BO_ 529 8;",
        1,
    );
    assert_ne!(edited, dbc_text);
    let dir = std::env::temp_dir().join(format!("busmap-cycles-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("vehicle.dbc"), edited).unwrap();
    let r = busmap::check_text(&vehicle_map(), "m.toml", &dir, &CheckOptions::default()).unwrap();
    let _ = std::fs::remove_dir_all(&dir);
    let p = r.problems.iter().find(|p| p.field == "receive.RBC_Status").unwrap();
    assert_eq!(p.severity, Severity::Error);
    assert!(p.message.contains("RBC_Status is not a cyclic message"), "{}", p.message);
    let p = r.problems.iter().find(|p| p.message.contains("ESC_Diag (the rest of the bus)")).unwrap();
    assert_eq!(p.severity, Severity::Warning);
    assert!(p.message.contains("it is not sent"), "{}", p.message);
    // With the map's own cycle, RBC_Status is supervised on it.
    let text = format!("{}\n[message.RBC_Status]\ncycle_ms = 100\n", vehicle_map());
    let dir = std::env::temp_dir().join(format!("busmap-cycles2-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(
        dir.join("vehicle.dbc"),
        dbc_text.replacen(
            "BA_ \"GenMsgSendType\" BO_ 1952 8;",
            "BA_ \"GenMsgSendType\" BO_ 1952 8;\nBA_ \"GenMsgSendType\" BO_ 529 8;",
            1,
        ),
    )
    .unwrap();
    let r = busmap::check_text(&text, "m.toml", &dir, &CheckOptions::default()).unwrap();
    let _ = std::fs::remove_dir_all(&dir);
    assert!(!r.problems.iter().any(|p| p.field == "receive.RBC_Status"), "{:?}", r.problems);
}
