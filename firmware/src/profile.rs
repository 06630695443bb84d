//! `--features profile`: at boot, before serving the bus, times what a control step is made of on
//! the board's own clock (under QEMU's -icount, instructions × 0.168) and reports it, so that a
//! step's cost can be attributed — the fuzzy inference, the controller's slow and fast steps, each
//! frame's encoding — and then runs 30 whole node steps of a lockstep session, each with its
//! input frames (PlantFast every step, the 10 ms messages every tenth, PlantStatus once), as the
//! bench would send them. Not in the images CI measures the step cost of.
//!
//! `tools/firmware cpi` runs this image under QEMU with an instruction trace: the markers
//! [`regen_trace_begin`] and [`regen_trace_end`] delimit the 30 steps, [`regen_trace_step`] and
//! [`regen_trace_pause`] the node's part of each (making the frames is the plant's work), and the
//! script prices each executed instruction with the Cortex-M4's cycle table.

use core::fmt::Write as _;
use core::hint::black_box;

use controller::{Controller, Inputs, Params, Strategy};
use dbc::message::Message;
use dbc::messages::{
    EcuBrake, EcuFast, EcuStatus, PlantBattery, PlantBms, PlantChassis, PlantDriver, PlantFast, PlantStatus,
    PlantStatusRunState, PlantStep,
};
use ecu::{EcuNode, Frame, SessionStart};

use crate::board::Board;
use crate::clock::Clock;
use crate::heapless_line::Line;

fn time(clock: &mut Clock, f: impl FnOnce()) -> u64 {
    let t0 = clock.cycles();
    f();
    clock.cycles() - t0
}

/// Trace markers: calls the trace script finds by symbol. Each body is an `asm!` block, which the
/// compiler must keep (it cannot see what it does), and each a different one, so that the
/// compiler does not merge the three into one function.
#[unsafe(no_mangle)]
#[inline(never)]
pub extern "C" fn regen_trace_begin() {
    // SAFETY: no-ops.
    unsafe { core::arch::asm!("nop", options(nomem, nostack, preserves_flags)) };
}

#[unsafe(no_mangle)]
#[inline(never)]
pub extern "C" fn regen_trace_step() {
    // SAFETY: no-ops.
    unsafe { core::arch::asm!("nop", "nop", options(nomem, nostack, preserves_flags)) };
}

#[unsafe(no_mangle)]
#[inline(never)]
pub extern "C" fn regen_trace_pause() {
    // SAFETY: no-ops.
    unsafe { core::arch::asm!("nop", "nop", "nop", "nop", options(nomem, nostack, preserves_flags)) };
}

#[unsafe(no_mangle)]
#[inline(never)]
pub extern "C" fn regen_trace_end() {
    // SAFETY: no-ops.
    unsafe { core::arch::asm!("nop", "nop", "nop", options(nomem, nostack, preserves_flags)) };
}

const INPUTS: Inputs = Inputs {
    motor_speed_rpm: 1500.0,
    armature_current_a: -150.0,
    dc_link_voltage_v: 74.0,
    back_emf_v: 60.0,
    wheel_speed_front_radps: 52.0,
    wheel_speed_rear_radps: 52.3,
    long_accel_mps2: -3.0,
    brake_pedal_pct: 30.0,
    accel_pedal_pct: 0.0,
    soc: 0.6,
    pack_voltage_v: 74.0,
    pack_current_a: -80.0,
    max_charge_current_a: 300.0,
    max_discharge_current_a: 600.0,
    pack_temperature_degc: 25.0,
    health: controller::InputHealth {
        motor: controller::Health::Ok,
        chassis: controller::Health::Ok,
        driver: controller::Health::Ok,
        battery: controller::Health::Ok,
        bms: controller::Health::Ok,
    },
};

fn frame<M: Message>(mut m: M, counter: u8) -> Frame {
    m.protect_with(counter);
    Frame::from_message(&m)
}

/// Step `k`'s input frames as the plant sends them, then its tick.
fn step_frames(k: u32, out: &mut [Option<Frame>; 7]) {
    let i = &INPUTS;
    let c = (k % 15) as u8;
    let mut n = 0;
    let mut put = |f: Frame| {
        out[n] = Some(f);
        n += 1;
    };
    let mut m = PlantFast::new();
    let _ = m.set_motor_speed_rpm_f32_saturating(i.motor_speed_rpm);
    let _ = m.set_armature_current_a_f32_saturating(i.armature_current_a);
    let _ = m.set_dc_link_voltage_v_f32_saturating(i.dc_link_voltage_v);
    let _ = m.set_back_emf_v_f32_saturating(i.back_emf_v);
    put(frame(m, c));
    if k.is_multiple_of(10) {
        let c = ((k / 10) % 15) as u8;
        let mut m = PlantChassis::new();
        let _ = m.set_wheel_speed_front_radps_f32_saturating(i.wheel_speed_front_radps);
        let _ = m.set_wheel_speed_rear_radps_f32_saturating(i.wheel_speed_rear_radps);
        let _ = m.set_long_accel_mps2_f32_saturating(i.long_accel_mps2);
        put(frame(m, c));
        let mut m = PlantDriver::new();
        let _ = m.set_brake_pedal_pct_f32_saturating(i.brake_pedal_pct);
        let _ = m.set_accel_pedal_pct_f32_saturating(i.accel_pedal_pct);
        put(frame(m, c));
        let mut m = PlantBattery::new();
        let _ = m.set_soc_f32_saturating(i.soc);
        let _ = m.set_pack_voltage_v_f32_saturating(i.pack_voltage_v);
        let _ = m.set_pack_current_a_f32_saturating(i.pack_current_a);
        put(frame(m, c));
        let mut m = PlantBms::new();
        let _ = m.set_max_charge_current_a_f32_saturating(i.max_charge_current_a);
        let _ = m.set_max_discharge_current_a_f32_saturating(i.max_discharge_current_a);
        let _ = m.set_pack_temperature_degc_f32_saturating(i.pack_temperature_degc);
        put(frame(m, c));
    }
    if k == 0 {
        let mut m = PlantStatus::new();
        let _ = m.set_msg_set_major_raw(dbc::messages::MESSAGE_SET_VERSION.0);
        let _ = m.set_msg_set_minor_raw(dbc::messages::MESSAGE_SET_VERSION.1);
        m.set_run_state(PlantStatusRunState::Running);
        put(frame(m, 0));
    }
    let mut m = PlantStep::new();
    let _ = m.set_step_raw(k);
    put(frame(m, c));
}

pub fn run(board: &mut Board, clock: &mut Clock) {
    let mut c = Controller::new(Params::default(), Strategy::Paper);
    let fuzzy = time(clock, || {
        black_box(controller::fuzzy::infer(black_box(2400.0), black_box(0.6), black_box(56.0)));
    });
    // The first step runs the slow layer (the fuzzy inference and the distribution); the next
    // nine do not.
    let slow = time(clock, || {
        black_box(c.step(black_box(&INPUTS), 0.001));
    });
    let fast = time(clock, || {
        black_box(c.step(black_box(&INPUTS), 0.001));
    });
    let out = c.step(&INPUTS, 0.001);
    let enc_fast = time(clock, || {
        let mut m = EcuFast::new();
        let _ = m.set_boost_duty_f32_saturating(black_box(out.boost_duty));
        let _ = m.set_regen_current_cmd_a_f32_saturating(black_box(out.regen_current_cmd_a));
        let _ = m.set_drive_torque_req_nm_f32_saturating(black_box(out.drive_torque_nm));
        black_box(frame(m, black_box(3)));
    });
    let enc_brake = time(clock, || {
        let mut m = EcuBrake::new();
        let _ = m.set_friction_torque_front_nm_f32_saturating(black_box(out.friction_torque_front_nm));
        let _ = m.set_friction_torque_rear_nm_f32_saturating(black_box(out.friction_torque_rear_nm));
        black_box(frame(m, black_box(3)));
    });
    let enc_status = time(clock, || {
        let mut m = EcuStatus::new();
        let _ = m.set_fuzzy_ratio_f32_saturating(black_box(out.fuzzy_ratio));
        let _ = m.set_regen_force_n_f32_saturating(black_box(out.regen_force_n));
        black_box(frame(m, black_box(3)));
    });
    // Whole node steps, with the frames made beforehand (the plant's work, not the node's).
    let mut node = EcuNode::new(Strategy::Paper);
    let _ = node.start_session(SessionStart::new(1, true, 1000));
    let (mut worst, mut worst_k, mut total, mut answered) = (0u64, 0u32, 0u64, 0u32);
    regen_trace_begin();
    for k in 0..30u32 {
        let mut frames = [None; 7];
        step_frames(k, &mut frames);
        let t0 = clock.cycles();
        regen_trace_step();
        let mut sent = 0;
        for f in frames.iter().flatten() {
            sent += black_box(node.receive(0, f)).len();
        }
        regen_trace_pause();
        let dt = clock.cycles() - t0;
        answered += u32::from(sent > 0);
        total += dt;
        if dt > worst {
            (worst, worst_k) = (dt, k);
        }
    }
    regen_trace_end();
    let mut line = Line::default();
    let _ = write!(
        line,
        "regen-firmware profile ({}): fuzzy {fuzzy} slow-step {slow} fast-step {fast} EcuFast {enc_fast} EcuBrake {enc_brake} EcuStatus {enc_status} node-steps {answered} of 30 answered, worst {worst} (step {worst_k}) mean {}\r\n",
        clock.unit(),
        total / 30
    );
    board.report(line.as_bytes());
}
