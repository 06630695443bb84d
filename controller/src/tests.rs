extern crate std;

use super::*;
use proptest::prelude::{prop_assert, proptest};

/// Inputs for a car at `kph` with rolling wheels, braking at `brake_pct`, generating `regen_a`.
fn braking_at(kph: f32, brake_pct: f32, regen_a: f32) -> Inputs {
    let v = kph / 3.6;
    let w = v / 0.3;
    Inputs {
        motor_speed_rpm: w * 30.0 / core::f32::consts::PI,
        armature_current_a: -regen_a,
        dc_link_voltage_v: 74.0,
        back_emf_v: 0.868 * w,
        wheel_speed_front_radps: w,
        wheel_speed_rear_radps: w,
        long_accel_mps2: -brake_pct / 100.0 * 9.81,
        brake_pedal_pct: brake_pct,
        soc: 0.6,
        pack_voltage_v: 74.0,
        max_charge_current_a: 150.0,
        max_discharge_current_a: 300.0,
        pack_temperature_degc: 25.0,
        ..Inputs::default()
    }
}

/// Steps 300 ms on constant inputs so the slew-limited current command settles.
fn settle(c: &mut Controller, i: &Inputs) -> Outputs {
    for _ in 0..300 {
        c.step(i, 1e-3);
    }
    c.step(i, 1e-3)
}

#[test]
fn regen_current_rises_at_its_slew_rate_and_drops_at_once() {
    let mut c = Controller::new(Params::default(), Strategy::ConstantCurrent);
    let i = braking_at(60.0, 20.0, 0.0);
    let first = c.step(&i, 1e-3);
    assert!((first.regen_current_cmd_a - 3.0).abs() < 1e-4, "3000 A/s for 1 ms: {first:?}");
    let later = settle(&mut c, &i);
    assert!((later.regen_current_cmd_a - 100.0).abs() < 1e-3);
    let released = c.step(&braking_at(60.0, 0.0, 0.0), 1e-3);
    assert_eq!(released.regen_current_cmd_a, 0.0);
}

#[test]
fn fuzzy_ratio_is_finite_and_bounded_on_a_grid_covering_every_universe() {
    for fi in 0..=22 {
        for si in 0..=24 {
            for vi in 0..=26 {
                let f = fi as f32 * 100.0 - 100.0; // −100..2100 N, beyond the universe on both sides
                let s = si as f32 * 0.05 - 0.1;
                let v = vi as f32 * 20.0 - 10.0;
                let r = fuzzy::infer(f, s, v).ratio;
                assert!(r.is_finite() && (0.0..=1.0).contains(&r), "({f}, {s}, {v}) → {r}");
            }
        }
    }
}

proptest! {
    #[test]
    fn fuzzy_ratio_is_finite_and_bounded_for_any_input(f in proptest::num::f32::ANY, s in proptest::num::f32::ANY, v in proptest::num::f32::ANY) {
        let r = fuzzy::infer(f, s, v).ratio;
        prop_assert!(r.is_finite() && (0.0..=1.0).contains(&r));
    }
}

#[test]
fn fuzzy_trends_are_the_papers() {
    // More regen at higher speed.
    for &(f, s) in &[(300.0, 0.5), (850.0, 0.5), (1500.0, 0.5), (400.0, 0.1), (850.0, 0.85)] {
        let slow = fuzzy::infer(f, s, 10.0).ratio;
        let fast = fuzzy::infer(f, s, 80.0).ratio;
        assert!(fast > slow, "F {f}, SOC {s}: {slow} at 10 km/h vs {fast} at 80 km/h");
    }
    // Less at high and at low SOC than in the middle.
    for &(f, v) in &[(400.0, 60.0), (850.0, 60.0), (400.0, 10.0)] {
        let mid = fuzzy::infer(f, 0.5, v).ratio;
        assert!(fuzzy::infer(f, 0.05, v).ratio < mid, "low SOC at F {f}, {v} km/h");
        assert!(fuzzy::infer(f, 0.95, v).ratio < mid, "high SOC at F {f}, {v} km/h");
    }
}

#[test]
fn light_braking_goes_all_to_the_front_and_stronger_follows_the_i_curve() {
    let c = Controller::new(Params::default(), Strategy::Paper);
    let (f, r) = c.distribution_n(0.05);
    assert!((f - 0.05 * 1325.0 * 9.81).abs() < 1e-2 && r == 0.0);
    let (f, r) = c.distribution_n(0.3);
    assert!((f - 2174.7).abs() < 0.5 && (r - 1724.8).abs() < 0.5, "{f} {r}");
    let fo = Controller::new(Params::default(), Strategy::FrictionOnly);
    assert!(fo.distribution_n(0.05).1 > 0.0, "friction-only brakes the rear too");
}

#[test]
fn blending_makes_up_with_friction_what_regen_does_not_deliver() {
    let mut c = Controller::new(Params::default(), Strategy::Paper);
    let z = 0.3;
    let (front, _) = c.distribution_n(z);
    let k1 = c.params().k1_a_per_n();
    for regen_a in [0.0, 50.0, 150.0] {
        let out = c.step(&braking_at(60.0, 30.0, regen_a), 1e-3);
        let achieved = regen_a / k1;
        assert!((out.friction_torque_front_nm / 0.3 - (front - achieved).max(0.0)).abs() < 1.0, "{regen_a} A: {out:?}");
        assert_eq!(out.mode, Mode::Regen);
        assert!(out.regen_current_cmd_a > 0.0 && out.boost_duty > 0.0);
    }
}

#[test]
fn friction_only_never_regenerates_and_constant_current_asks_its_current() {
    let mut fo = Controller::new(Params::default(), Strategy::FrictionOnly);
    let out = fo.step(&braking_at(60.0, 20.0, 0.0), 1e-3);
    assert_eq!((out.mode, out.regen_current_cmd_a), (Mode::Off, 0.0));
    assert!(out.friction_torque_front_nm > 0.0 && out.friction_torque_rear_nm > 0.0);
    let mut cc = Controller::new(Params::default(), Strategy::ConstantCurrent);
    let out = settle(&mut cc, &braking_at(60.0, 20.0, 0.0));
    assert!((out.regen_current_cmd_a - 100.0).abs() < 1e-3, "{out:?}");
    let mut lo = Controller::new(Params::default(), Strategy::LimitsOnly);
    let out = lo.step(&braking_at(60.0, 5.0, 0.0), 1e-3);
    // At 5 % pedal the whole front demand fits the motor: limits-only regenerates all of it.
    let (front, _) = lo.distribution_n(0.05);
    assert!((out.regen_force_n - front * 0.98).abs() < 1.0, "{out:?}");
}

#[test]
fn regen_fades_out_at_low_speed() {
    for s in [Strategy::Paper, Strategy::LimitsOnly] {
        let mut c = Controller::new(Params::default(), s);
        let out = c.step(&braking_at(3.0, 20.0, 0.0), 1e-3);
        assert_eq!(out.regen_current_cmd_a, 0.0, "{s:?} at 3 km/h");
        assert!(out.friction_torque_front_nm > 0.0);
    }
}

#[test]
fn the_bms_limit_caps_regen_and_is_flagged() {
    let mut c = Controller::new(Params::default(), Strategy::LimitsOnly);
    let mut i = braking_at(60.0, 8.0, 0.0);
    i.max_charge_current_a = 10.0;
    let out = settle(&mut c, &i);
    // Battery current D'·i ≈ (E·i)/V must stay near 10 A: E = 0.868 × 55.6 = 48 V, V = 74 V.
    let battery_a = 48.2 * out.regen_current_cmd_a / 74.0;
    assert!(battery_a < 11.0 && battery_a > 8.0, "{out:?}");
    assert!(out.faults.bms_limit);
    i.max_charge_current_a = 0.0;
    let out = Controller::new(Params::default(), Strategy::LimitsOnly).step(&i, 1e-3);
    assert_eq!(out.regen_current_cmd_a, 0.0);
}

#[test]
fn stale_or_invalid_inputs_give_the_safe_state_with_friction_from_the_last_pedal() {
    let mut c = Controller::new(Params::default(), Strategy::Paper);
    let ok = c.step(&braking_at(60.0, 30.0, 0.0), 1e-3);
    assert_eq!(ok.mode, Mode::Regen);
    let mut i = braking_at(60.0, 30.0, 0.0);
    i.health.battery = Health::Stale;
    let out = c.step(&i, 1e-3);
    assert_eq!((out.state, out.mode, out.regen_current_cmd_a), (State::SafeState, Mode::Off, 0.0));
    assert!(out.faults.inputs_stale);
    let (front, rear) = c.distribution_n(0.3);
    assert!(
        (out.friction_torque_front_nm - front * 0.3).abs() < 1.0
            && (out.friction_torque_rear_nm - rear * 0.3).abs() < 1.0
    );
    // The driver message lost too: the last valid pedal holds, whatever the frame says now.
    i.health.driver = Health::Invalid;
    i.brake_pedal_pct = 0.0;
    let out = c.step(&i, 1e-3);
    assert!(out.faults.inputs_invalid);
    assert!((out.friction_torque_front_nm - front * 0.3).abs() < 1.0);
}

#[test]
fn a_wheel_that_decelerates_faster_than_the_car_cuts_regen_and_releases_friction() {
    let mut c = Controller::new(Params::default(), Strategy::Paper);
    let mut i = braking_at(60.0, 40.0, 0.0);
    for _ in 0..20 {
        c.step(&i, 1e-3);
    }
    let before = c.step(&i, 1e-3);
    assert!(before.regen_current_cmd_a > 0.0);
    // The front wheel drops to 70 % of the body speed within 20 ms: low adhesion.
    for k in 0..20 {
        i.wheel_speed_front_radps = 60.0 / 3.6 / 0.3 * (1.0 - 0.015 * (k + 1) as f32);
        c.step(&i, 1e-3);
    }
    let out = c.step(&i, 1e-3);
    assert!(out.slip_control_front);
    assert!(out.faults.slip_front);
    assert_eq!(out.regen_current_cmd_a, 0.0, "regen cut on front slip");
    assert!(
        out.friction_torque_front_nm < before.friction_torque_front_nm + before.regen_force_n * 0.3,
        "friction released"
    );
    // The wheel recovers: friction is re-applied; regen waits out its hold-off.
    i.wheel_speed_front_radps = 60.0 / 3.6 / 0.3;
    for _ in 0..2000 {
        c.step(&i, 1e-3);
    }
    let after = c.step(&i, 1e-3);
    assert!(!after.slip_control_front && after.regen_current_cmd_a > 0.0, "{after:?}");
}

#[test]
fn accelerator_gives_drive_torque_within_the_bms_power() {
    let mut c = Controller::new(Params::default(), Strategy::Paper);
    let mut i = braking_at(50.0, 0.0, 0.0);
    i.accel_pedal_pct = 100.0;
    i.max_discharge_current_a = 100.0;
    let out = c.step(&i, 1e-3);
    assert_eq!(out.mode, Mode::Drive);
    let omega = 50.0 / 3.6 / 0.3;
    assert!((out.drive_torque_nm - 74.0 * 100.0 / omega).abs() < 0.5, "{out:?}");
    assert_eq!(out.state, State::Drive);
}

#[test]
fn strategies_have_stable_names() {
    // The names are a contract (scenario files, --strategy, EcuStatus reports): pinned literally.
    let names: std::vec::Vec<&str> = Strategy::ALL.iter().map(|s| s.name()).collect();
    assert_eq!(names, ["paper", "friction-only", "constant-current", "limits-only"]);
    for s in Strategy::ALL {
        assert_eq!(Strategy::from_name(s.name()), Some(s));
    }
    assert_eq!(Strategy::from_name("fuzzy"), None);
}

#[test]
fn a_forged_wheel_speed_is_rejected_and_the_safe_state_keeps_the_friction_on() {
    let mut c = Controller::new(Params::default(), Strategy::Paper);
    let mut i = braking_at(40.0, 60.0, 0.0);
    let normal = settle(&mut c, &i);
    assert!(normal.friction_torque_front_nm > 100.0, "{normal:?}");
    // A frame that passed its CRC by chance: the front wheel at 290 rad/s (87 m/s) at 11 m/s.
    i.wheel_speed_front_radps = 290.0;
    let out = c.step(&i, 1e-3);
    assert!(out.faults.implausible_input, "{out:?}");
    assert_eq!(out.state, State::SafeState);
    assert!(c.speed_estimate_mps() < 12.0, "the estimate ignores it: {}", c.speed_estimate_mps());
    // Garbage keeps arriving (and forged slip): friction follows the pedal, never released.
    for k in 0..200 {
        i.wheel_speed_front_radps = if k % 2 == 0 { 290.0 } else { 36.0 };
        i.wheel_speed_rear_radps = if k % 2 == 0 { 36.0 } else { -290.0 };
        let o = c.step(&i, 1e-3);
        assert_eq!(o.state, State::SafeState);
        let (front_n, rear_n) = c.distribution_n(0.6);
        assert!((o.friction_torque_front_nm - front_n * 0.3).abs() < 1.0, "step {k}: {o:?}");
        assert!((o.friction_torque_rear_nm - rear_n * 0.3).abs() < 1.0, "step {k}: {o:?}");
        assert_eq!(o.regen_current_cmd_a, 0.0);
    }
    // Plausible again: normal control resumes.
    i.wheel_speed_front_radps = 40.0 / 3.6 / 0.3;
    i.wheel_speed_rear_radps = 40.0 / 3.6 / 0.3;
    let o = c.step(&i, 1e-3);
    assert!(!o.faults.implausible_input);
    assert_ne!(o.state, State::SafeState);
    // The chassis message invalid, and the fallback speed (the motor's) falling like a slipping
    // wheel: the safe state does no slip control on it, friction stays on the pedal.
    i.health.chassis = Health::Invalid;
    let rpm0 = i.motor_speed_rpm;
    for k in 0..40 {
        i.motor_speed_rpm = rpm0 * (1.0 - 0.015 * (k + 1) as f32).max(0.2);
        let o = c.step(&i, 1e-3);
        let (front_n, _) = c.distribution_n(0.6);
        assert!(!o.slip_control_front, "step {k}: {o:?}");
        assert!((o.friction_torque_front_nm - front_n * 0.3).abs() < 1.0, "step {k}: {o:?}");
    }
}

#[test]
fn the_step_length_is_the_plants_not_an_assumed_millisecond() {
    // Braking at 4 ms steps: a wheel decelerating with the car must not read as slip.
    let mut c = Controller::new(Params::default(), Strategy::Paper);
    let mut v = 30.0 / 3.6;
    let mut slipped = false;
    while v > 2.0 {
        let mut i = braking_at(v * 3.6, 30.0, 0.0);
        i.long_accel_mps2 = -0.3 * 9.81;
        let o = c.step(&i, 4e-3);
        slipped |= o.slip_control_front;
        v -= 0.3 * 9.81 * 4e-3;
    }
    assert!(!slipped, "no slip control while the wheels follow the car");
}
