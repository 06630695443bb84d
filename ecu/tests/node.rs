//! The ECU node as its hosts see it: over the in-process bus in lockstep, bad input counted and
//! never fatal, and regen-ecu's errors on a machine without the interface.

#![allow(clippy::unwrap_used)] // test code: a failed unwrap is a failed test

use std::time::Duration;

use controller::Strategy;
use dbc::messages::{EcuBrake, EcuFast, EcuStatus, PlantBattery, PlantBms, PlantChassis, PlantDriver, PlantFast};
use ecu::EcuNode;
use firmware_link::frame::Frame;
use firmware_link::lockstep;
use firmware_link::transport::CanRx;
use firmware_link::vbus::VirtualBus;

/// Plant frames of one 1 ms step with every 10 ms message, as the bench sends them.
fn plant_step_frames(k: u32, brake_pct: f64) -> Vec<Frame> {
    let c = (k % 15) as u8;
    let mut out = Vec::new();
    let mut f = PlantFast::new();
    f.set_motor_speed_rpm(500.0).unwrap().set_dc_link_voltage_v(74.0).unwrap().set_hall_sector_raw(1).unwrap();
    f.protect(c);
    out.push(Frame::new(PlantFast::ID, f.bytes()).unwrap());
    if k.is_multiple_of(10) {
        let c = ((k / 10) % 15) as u8;
        let mut ch = PlantChassis::new();
        ch.set_wheel_speed_front_radps(52.36).unwrap().set_wheel_speed_rear_radps(52.36).unwrap();
        ch.protect(c);
        let mut d = PlantDriver::new();
        d.set_brake_pedal_pct(brake_pct).unwrap();
        d.protect(c);
        let mut b = PlantBattery::new();
        b.set_soc(0.6).unwrap().set_pack_voltage_v(74.0).unwrap();
        b.protect(c);
        let mut m = PlantBms::new();
        m.set_max_charge_current_a(150.0)
            .unwrap()
            .set_max_discharge_current_a(300.0)
            .unwrap()
            .set_pack_temperature_degc(25.0)
            .unwrap();
        m.protect(c);
        for (id, bytes) in [
            (PlantChassis::ID, &ch.bytes()[..]),
            (PlantDriver::ID, &d.bytes()[..]),
            (PlantBattery::ID, &b.bytes()[..]),
            (PlantBms::ID, &m.bytes()[..]),
        ] {
            out.push(Frame::new(id, bytes).unwrap());
        }
    }
    out
}

#[tokio::test]
async fn lockstep_over_the_virtual_bus_answers_every_step_with_ecufast_last() {
    let bus = VirtualBus::new();
    let (plant_tx, mut plant_rx) = bus.node().split();
    let (ecu_tx, mut ecu_rx) = bus.node().split();
    let mut node = EcuNode::new(Strategy::Paper);
    let mut seen = Vec::new();
    for k in 0..40u32 {
        for f in plant_step_frames(k, 30.0) {
            plant_tx.send_now(&f).unwrap();
        }
        plant_tx.send_now(&lockstep::tick_frame(k, k == 39, (k % 15) as u8)).unwrap();
        // The ECU side, in-process: drain, step on the tick, answer.
        while let Some(env) = ecu_rx.try_recv().unwrap() {
            if let Some(step) = node.on_frame(u64::from(k) * 1000, &env.frame) {
                for f in node.lockstep_step(step).iter() {
                    ecu_tx.send_now(f).unwrap();
                }
            }
        }
        let mut ids = Vec::new();
        lockstep::wait_answer(&mut plant_rx, k, Duration::from_secs(1), |e| ids.push(e.frame.id())).await.unwrap();
        assert_eq!(ids.last(), Some(&EcuFast::ID), "EcuFast comes last in step {k}");
        seen.push(ids);
    }
    assert_eq!(seen[0], vec![EcuBrake::ID, EcuStatus::ID, EcuFast::ID]);
    assert_eq!(seen[1], vec![EcuFast::ID]);
    assert_eq!(seen[10], vec![EcuBrake::ID, EcuFast::ID]);
    assert_eq!(node.steps(), 40);
    // At 30 % pedal and 56 km/h the paper controller regenerates once its inputs are all valid.
    let out = node.last_outputs();
    assert_eq!(out.mode, controller::Mode::Regen, "{out:?}");
    assert_eq!(node.link_counters().errors(), 0, "{:?}", node.link_counters());
}

#[test]
fn malformed_frames_are_counted_and_rejected_never_fatal() {
    let mut node = EcuNode::new(Strategy::Paper);
    let good = plant_step_frames(0, 10.0);
    for f in &good {
        node.on_frame(0, f);
    }
    let before = node.link_counters();
    // Wrong length, bad CRC, unknown id, stale counter, an empty frame, an extended id.
    let mut corrupt = good[0];
    corrupt.data_mut()[3] ^= 0x08;
    let frame = |id, extended, data: &[u8]| Frame::from_raw(id, extended, data).unwrap();
    node.on_frame(1000, &frame(good[0].raw_id(), false, &good[0].data()[..5]));
    node.on_frame(1000, &corrupt);
    node.on_frame(1000, &frame(0x7AB, false, &[1, 2, 3]));
    node.on_frame(1000, &good[0]);
    node.on_frame(1000, &frame(good[0].raw_id(), false, &[]));
    node.on_frame(1000, &frame(0x1234_5678, true, &[0; 8]));
    let c = node.link_counters();
    assert_eq!(c.wrong_length - before.wrong_length, 2);
    assert_eq!(c.wrong_crc - before.wrong_crc, 1);
    assert_eq!(c.unknown_id - before.unknown_id, 2);
    assert_eq!(c.repeated - before.repeated, 1);
    // A flood of garbage: bounded work per frame, every one counted.
    let mut x = 0x9E37_79B9u32;
    for _ in 0..100_000 {
        x ^= x << 13;
        x ^= x >> 17;
        x ^= x << 5;
        let len = (x % 9) as usize;
        let data = x.to_le_bytes().repeat(2);
        node.on_frame(
            2000,
            &frame([PlantFast::RAW_ID, PlantChassis::RAW_ID, 0x555][(x % 3) as usize], false, &data[..len]),
        );
    }
    let after = node.link_counters();
    assert_eq!(
        after.ok + after.ok_some_lost + after.errors() - after.timeouts,
        c.ok + c.ok_some_lost + c.errors() - c.timeouts + 100_000
    );
    // The controller, fed nothing valid any more, ends in its safe state.
    let frames = node.tick(1_000_000);
    assert!(!frames.is_empty());
    assert_eq!(node.last_outputs().state, controller::State::SafeState);
}

#[cfg(target_os = "linux")]
#[test]
fn regen_ecu_reports_a_missing_interface_or_kernel_can_clearly() {
    let out =
        std::process::Command::new(env!("CARGO_BIN_EXE_regen-ecu")).args(["--iface", "nosuchcan0"]).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("nosuchcan0: no such CAN interface") || err.contains("nosuchcan0: this kernel has no SocketCAN"),
        "{err}"
    );
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_regen-ecu"))
        .args(["--iface", "vcan0", "--strategy", "fuzzy"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&out.stderr)
            .contains("unknown strategy \"fuzzy\": expected one of paper, friction-only")
    );
}
