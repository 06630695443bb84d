//! The ECU node as its hosts see it: sessions run after run without a reset, lockstep over the
//! in-process bus, real time on the host's clock, bad input counted and never fatal, and
//! regen-ecu's errors on a machine without the interface.

#![allow(clippy::unwrap_used)] // test code: a failed unwrap is a failed test

use std::time::Duration;

use controller::Strategy;
use dbc::messages::{
    EcuBrake, EcuFast, EcuInfo, EcuInfoSessionState, EcuStatus, PlantBattery, PlantBms, PlantChassis, PlantDriver,
    PlantFast, PlantSession, PlantSessionCommand, PlantSessionSessionMode, PlantStatus, PlantStatusRunState,
};
use ecu::{EcuNode, INFO_PERIOD_US, SessionState};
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

fn session(command: PlantSessionCommand, id: u8, lockstep: bool, step_us: u16, counter: u8) -> Frame {
    let mut m = PlantSession::new();
    m.set_command(command).set_session_mode(if lockstep {
        PlantSessionSessionMode::Lockstep
    } else {
        PlantSessionSessionMode::Realtime
    });
    m.set_session_id_raw(id.max(1)).unwrap().set_step_length_raw(step_us).unwrap();
    m.set_protocol_major_raw(2).unwrap().set_msg_set_major_raw(dbc::messages::MESSAGE_SET_VERSION.0).unwrap();
    m.protect(counter);
    Frame::from_message(&m)
}

fn info(frames: &ecu::StepFrames) -> Option<EcuInfo> {
    frames.iter().find(|f| f.id() == EcuInfo::ID).map(|f| EcuInfo::from_bytes(f.data()).unwrap())
}

/// One lockstep run of `steps` steps against `node`, as a bench drives it: Start, step 0..n with
/// LastStep on the last. Returns every frame the node sent during the run, in order.
fn lockstep_run(node: &mut EcuNode, id: u8, steps: u32, brake_pct: f64) -> Vec<Frame> {
    let answer = node.receive(0, &session(PlantSessionCommand::Start, id, true, 1000, 0));
    let i = info(&answer).expect("Ready at once");
    assert_eq!((i.session_state().unwrap(), i.session_echo_raw()), (EcuInfoSessionState::Ready, id));
    let mut sent = Vec::new();
    for k in 0..steps {
        for f in plant_step_frames(k, brake_pct) {
            assert!(node.receive(u64::from(k) * 1000, &f).is_empty());
        }
        let out = node.receive(u64::from(k) * 1000, &lockstep::tick_frame(k, k + 1 == steps, (k % 15) as u8));
        assert_eq!(out.iter().last().map(|f| f.id()), Some(EcuFast::ID), "EcuFast last in step {k}");
        sent.extend(out.iter().copied());
    }
    sent
}

#[tokio::test]
async fn lockstep_over_the_virtual_bus_answers_every_step_with_ecufast_last() {
    let bus = VirtualBus::new();
    let (plant_tx, mut plant_rx) = bus.node().split();
    let (ecu_tx, mut ecu_rx) = bus.node().split();
    let mut node = EcuNode::new(Strategy::Paper);
    node.start_session(ecu::SessionStart::new(1, true, 1000));
    let mut seen = Vec::new();
    for k in 0..40u32 {
        for f in plant_step_frames(k, 30.0) {
            plant_tx.send_now(&f).unwrap();
        }
        plant_tx.send_now(&lockstep::tick_frame(k, k == 39, (k % 15) as u8)).unwrap();
        // The ECU side, in-process: every frame to the node, its answers onto the bus.
        while let Some(env) = ecu_rx.try_recv().unwrap() {
            for f in node.receive(u64::from(k) * 1000, &env.frame).iter() {
                ecu_tx.send_now(f).unwrap();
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
    assert_eq!(node.session_state(), SessionState::Idle, "LastStep answered: the session is over");
}

#[test]
fn a_second_session_starts_from_power_up_state_and_sends_the_same_frames() {
    // The regression of issue 29: a node served one run, then waited forever. Here three runs in a
    // row against one node send exactly what a fresh node sends (counters from 0, integrators
    // reset), whatever the earlier runs left behind.
    let mut fresh = EcuNode::new(Strategy::Paper);
    let first = lockstep_run(&mut fresh, 1, 120, 40.0);
    let mut reused = EcuNode::new(Strategy::Paper);
    lockstep_run(&mut reused, 1, 77, 80.0);
    lockstep_run(&mut reused, 2, 33, 5.0);
    let third = lockstep_run(&mut reused, 3, 120, 40.0);
    assert_eq!(first, third);
    assert_eq!(reused.protocol_counters().sessions, 3);
}

#[test]
fn outside_a_session_the_node_heartbeats_every_20_ms_and_ignores_plant_frames() {
    let mut node = EcuNode::new(Strategy::Paper);
    let mut beats = Vec::new();
    for t in (0..100_000u64).step_by(500) {
        let out = node.poll(t);
        if let Some(i) = info(&out) {
            assert_eq!(i.session_state().unwrap(), EcuInfoSessionState::Idle);
            assert_eq!((i.protocol_major_raw(), i.msg_set_major_raw()), (2, dbc::messages::MESSAGE_SET_VERSION.0));
            beats.push(t);
        }
        assert!(node.next_poll_us() > t);
    }
    assert_eq!(beats, (0..100_000).step_by(INFO_PERIOD_US as usize).collect::<Vec<_>>());
    for f in plant_step_frames(0, 50.0) {
        node.receive(0, &f);
    }
    assert_eq!(node.link_counters().ok, 0, "no session, no supervision");
    assert!(node.receive(0, &lockstep::tick_frame(0, false, 0)).is_empty(), "no session, no step");
    assert_eq!(node.protocol_counters().steps_outside_session, 1);
}

#[test]
fn a_duplicated_or_out_of_sequence_tick_is_not_run_again() {
    let mut node = EcuNode::new(Strategy::Paper);
    node.start_session(ecu::SessionStart::new(1, true, 1000));
    let tick0 = lockstep::tick_frame(0, false, 0);
    assert!(!node.receive(0, &tick0).is_empty());
    assert!(node.receive(0, &tick0).is_empty(), "a double reception (same counter) is not a step");
    assert!(node.receive(0, &lockstep::tick_frame(5, false, 1)).is_empty(), "a gap is not run");
    assert!(!node.receive(0, &lockstep::tick_frame(1, false, 2)).is_empty(), "the next step is");
    assert_eq!(node.steps(), 2);
    let c = node.protocol_counters();
    assert_eq!((c.repeated_steps, c.out_of_sequence_steps), (1, 1));
}

#[test]
fn a_start_for_another_protocol_or_an_odd_step_is_refused_with_the_nodes_versions() {
    let mut node = EcuNode::new(Strategy::Paper);
    let mut m = PlantSession::from_bytes(session(PlantSessionCommand::Start, 4, true, 1000, 0).data()).unwrap();
    m.set_protocol_major_raw(1).unwrap();
    m.protect(0);
    let i = info(&node.receive(0, &Frame::from_message(&m))).unwrap();
    assert_eq!(
        (i.session_state().unwrap(), i.session_echo_raw(), i.protocol_major_raw()),
        (EcuInfoSessionState::Refused, 4, 2)
    );
    let i = info(&node.receive(0, &session(PlantSessionCommand::Start, 5, true, 3000, 1))).unwrap();
    assert_eq!(i.session_state().unwrap(), EcuInfoSessionState::Refused, "3 ms is not a step this node runs");
    let i = info(&node.receive(0, &session(PlantSessionCommand::Start, 6, true, 4000, 2))).unwrap();
    assert_eq!(i.session_state().unwrap(), EcuInfoSessionState::Ready);
    assert_eq!(node.step_us(), 4000, "the session's step is the control period");
}

#[test]
fn a_real_time_session_runs_from_the_first_measurement_and_ends_on_finished_or_silence() {
    let mut node = EcuNode::new(Strategy::Paper);
    node.receive(0, &session(PlantSessionCommand::Start, 1, false, 1000, 0));
    assert_eq!(node.session_state(), SessionState::Ready);
    let t0 = 1_000_000u64;
    let mut fast = 0;
    for k in 0..50u32 {
        let t = t0 + u64::from(k) * 1000;
        for f in plant_step_frames(k, 20.0) {
            node.receive(t, &f);
        }
        assert_eq!(node.session_state(), SessionState::Running);
        let out = node.poll(t);
        fast += out.iter().filter(|f| f.id() == EcuFast::ID).count();
        assert!(info(&out).is_none(), "no EcuInfo during a run");
    }
    assert_eq!(fast, 50, "one EcuFast per period");
    assert_eq!(node.link_counters().timeouts, 0, "the run's clock starts at the first measurement");
    // Finished ends a real-time run; the node says Idle at once.
    let mut st = PlantStatus::new();
    st.set_run_state(PlantStatusRunState::Finished)
        .set_msg_set_major_raw(dbc::messages::MESSAGE_SET_VERSION.0)
        .unwrap();
    st.protect(0);
    let out = node.receive(t0 + 60_000, &Frame::from_message(&st));
    assert_eq!(info(&out).unwrap().session_state().unwrap(), EcuInfoSessionState::Idle);
    // A new session, then silence: the node leaves it after 1 s by itself.
    node.receive(t0 + 70_000, &session(PlantSessionCommand::Start, 2, false, 1000, 1));
    node.receive(t0 + 71_000, &plant_step_frames(0, 0.0)[0]);
    assert_eq!(node.session_state(), SessionState::Running);
    node.poll(t0 + 71_000 + ecu::session::BENCH_LOST_REALTIME_US);
    assert_eq!(node.session_state(), SessionState::Running, "exactly the limit is not yet lost");
    node.poll(t0 + 72_000 + ecu::session::BENCH_LOST_REALTIME_US);
    assert_eq!(node.session_state(), SessionState::Idle);
    assert_eq!(node.protocol_counters().bench_lost, 1);
}

#[test]
fn malformed_frames_are_counted_and_rejected_never_fatal() {
    let mut node = EcuNode::new(Strategy::Paper);
    node.start_session(ecu::SessionStart::new(1, true, 1000));
    let good = plant_step_frames(0, 10.0);
    for f in &good {
        node.receive(0, f);
    }
    let before = node.link_counters();
    // Wrong length, bad CRC, unknown id, stale counter, an empty frame, an extended id.
    let mut corrupt = good[0];
    corrupt.data_mut()[3] ^= 0x08;
    let frame = |id, extended, data: &[u8]| Frame::from_raw(id, extended, data).unwrap();
    node.receive(1000, &frame(good[0].raw_id(), false, &good[0].data()[..5]));
    node.receive(1000, &corrupt);
    node.receive(1000, &frame(0x7AB, false, &[1, 2, 3]));
    node.receive(1000, &good[0]);
    node.receive(1000, &frame(good[0].raw_id(), false, &[]));
    node.receive(1000, &frame(0x1234_5678, true, &[0; 8]));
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
        node.receive(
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
    let frames = node.receive(1_000_000, &lockstep::tick_frame(0, false, 0));
    assert!(!frames.is_empty());
    assert_eq!(node.last_outputs().state, controller::State::SafeState);
    assert_eq!(node.dropped_frames(), 0);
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
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("invalid value 'fuzzy'") && err.contains("paper, friction-only"), "{err}");
}
