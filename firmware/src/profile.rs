//! `--features profile`: at boot, before serving the bus, times the parts a control step is made
//! of on the board's own clock (under QEMU's -icount, instructions) and reports them, so that a
//! step's cost can be attributed: the fuzzy inference, the controller's whole step, and each
//! frame's encoding. Not in the images CI measures the step cost of.

use core::fmt::Write as _;
use core::hint::black_box;

use controller::{Controller, Inputs, Params, Strategy};
use dbc::messages::{EcuBrake, EcuFast, EcuStatus};

use crate::board::Board;
use crate::clock::Clock;
use crate::heapless_line::Line;

fn time(clock: &mut Clock, f: impl FnOnce()) -> u64 {
    let t0 = clock.cycles();
    f();
    clock.cycles() - t0
}

pub fn run(board: &mut Board, clock: &mut Clock) {
    let inputs = Inputs {
        motor_speed_rpm: 1500.0,
        armature_current_a: -150.0,
        dc_link_voltage_v: 74.0,
        back_emf_v: 60.0,
        wheel_speed_front_radps: 52.0,
        wheel_speed_rear_radps: 52.3,
        long_accel_mps2: -3.0,
        brake_pedal_pct: 30.0,
        soc: 0.6,
        pack_voltage_v: 74.0,
        pack_current_a: -80.0,
        max_charge_current_a: 300.0,
        max_discharge_current_a: 600.0,
        pack_temperature_degc: 25.0,
        ..Inputs::default()
    };
    let mut c = Controller::new(Params::default(), Strategy::Paper);
    let fuzzy = time(clock, || {
        black_box(controller::fuzzy::infer(black_box(2400.0), black_box(0.6), black_box(56.0)));
    });
    // The first step runs the slow layer (the fuzzy inference and the distribution); the next
    // nine do not.
    let slow = time(clock, || {
        black_box(c.step(black_box(&inputs), 0.001));
    });
    let fast = time(clock, || {
        black_box(c.step(black_box(&inputs), 0.001));
    });
    let out = c.step(&inputs, 0.001);
    let enc_fast = time(clock, || {
        let mut m = EcuFast::new();
        let _ = m.set_boost_duty_saturating(f64::from(black_box(out.boost_duty)));
        let _ = m.set_regen_current_cmd_a_saturating(f64::from(black_box(out.regen_current_cmd_a)));
        let _ = m.set_drive_torque_req_nm_saturating(f64::from(black_box(out.drive_torque_nm)));
        m.protect(black_box(3));
        black_box(m);
    });
    let enc_brake = time(clock, || {
        let mut m = EcuBrake::new();
        let _ = m.set_friction_torque_front_nm_saturating(f64::from(black_box(out.friction_torque_front_nm)));
        let _ = m.set_friction_torque_rear_nm_saturating(f64::from(black_box(out.friction_torque_rear_nm)));
        m.protect(black_box(3));
        black_box(m);
    });
    let enc_status = time(clock, || {
        let mut m = EcuStatus::new();
        let _ = m.set_fuzzy_ratio_saturating(f64::from(black_box(out.fuzzy_ratio)));
        let _ = m.set_regen_force_n_saturating(f64::from(black_box(out.regen_force_n)));
        m.protect(black_box(3));
        black_box(m);
    });
    let mut line = Line::default();
    let _ = writeln!(
        line,
        "regen-firmware profile (cycles): fuzzy {fuzzy} slow-step {slow} fast-step {fast} EcuFast {enc_fast} EcuBrake {enc_brake} EcuStatus {enc_status}"
    );
    board.report(line.as_bytes());
}
