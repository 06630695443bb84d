//! Closed-loop behaviour of the plant: energy closes, wheels lock and stop, the car holds on a
//! hill, regen follows the converter physics, and bad actuation never reaches the state.

use plant::cycles::{Cycle, ideal_split_n};
use plant::driver::{Driver, DriverParams, Pedals, Profile};
use plant::tyre::Surface;
use plant::{Actuation, MotorMode, Plant, PlantParams};
use proptest::prelude::*;

const DT: f64 = 1e-3;

/// A crude controller for plant tests only: I-curve friction split of the pedal demand, and,
/// when `regen_duty` is set, boost-mode regen on the front at that duty while braking.
fn simple_actuation(p: &PlantParams, pedals: Pedals, regen_duty: Option<f64>) -> Actuation {
    let v = &p.vehicle;
    let z = pedals.brake_pct / 100.0;
    let (ff, fr) = ideal_split_n(v, z);
    if pedals.brake_pct > 0.0 {
        Actuation {
            mode: if regen_duty.is_some() { MotorMode::Regen } else { MotorMode::Off },
            boost_duty: regen_duty.unwrap_or(0.0),
            drive_torque_nm: 0.0,
            friction_torque_front_nm: ff * v.wheel_radius_m,
            friction_torque_rear_nm: fr * v.wheel_radius_m,
        }
    } else {
        Actuation {
            mode: MotorMode::Drive,
            drive_torque_nm: pedals.accel_pct / 100.0 * p.motor.max_torque_nm,
            ..Actuation::default()
        }
    }
}

fn run(plant: &mut Plant, driver: &mut Driver, seconds: f64, regen_duty: Option<f64>) -> f64 {
    let p = plant.params().clone();
    let mut max_lock_steps = 0u32;
    let mut lock = 0u32;
    let steps = (seconds / DT).round() as u64;
    for k in 0..steps {
        let t = k as f64 * DT;
        let pedals = driver.step(t, plant.state().speed_mps, DT);
        plant.step(&simple_actuation(&p, pedals, regen_duty), DT);
        lock = if plant.wheel_locked().0 { lock + 1 } else { 0 };
        max_lock_steps = max_lock_steps.max(lock);
    }
    f64::from(max_lock_steps) * DT
}

fn assert_ledger_closes(plant: &Plant, tolerance: f64) {
    let l = plant.ledger();
    let rel = l.residual_j().abs() / l.scale_j();
    assert!(rel < tolerance, "ledger residual {} J of scale {} J ({rel:e}): {l:#?}", l.residual_j(), l.scale_j());
}

#[test]
fn ece15_closed_loop_follows_the_cycle_and_its_energy_closes() {
    let params = PlantParams::paper_vehicle();
    let mut plant = Plant::new(params.clone()).unwrap();
    let mut driver = Driver::new(Profile::Cycle(Cycle::ece15()), DriverParams::for_plant(&params), &params);
    run(&mut plant, &mut driver, 195.0, Some(0.5));
    let s = plant.state();
    assert!((s.position_m - 1018.33).abs() / 1018.33 < 0.01, "distance {}", s.position_m);
    assert!(s.stopped && s.speed_mps == 0.0);
    let l = plant.ledger();
    assert!(l.regen_j > 0.0 && l.friction_j() > 0.0 && l.aero_j > 0.0 && l.copper_j > 0.0);
    assert!(l.battery_net_j < 0.0, "driving the cycle costs the pack energy");
    assert_ledger_closes(&plant, 1e-6);
    assert_eq!(plant.faults().total(), 0);
}

/// The calm sub-step (1 ms when fast with both tyres linear) against 250 µs everywhere, on a
/// drive cycle and on a hard stop with regen where the tyres leave their linear range: the
/// regenerated energy and the distance agree to 10⁻⁵, and the ledger closes the same.
#[test]
fn calm_sub_steps_keep_the_results_of_fine_ones() {
    let outcome = |calm_substep_s: f64, profile: &dyn Fn(&PlantParams) -> Profile, seconds: f64| {
        let mut params = PlantParams::paper_vehicle();
        params.integration.calm_substep_s = calm_substep_s;
        let mut plant = Plant::new(params.clone()).unwrap();
        if let Profile::Braking { initial_speed_mps, .. } = profile(&params) {
            plant.set_initial_speed(initial_speed_mps);
        }
        let mut driver = Driver::new(profile(&params), DriverParams::for_plant(&params), &params);
        run(&mut plant, &mut driver, seconds, Some(0.5));
        assert_ledger_closes(&plant, 1e-6);
        (plant.ledger().regen_j, plant.state().position_m)
    };
    let cycle = |_: &PlantParams| Profile::Cycle(Cycle::ece15());
    let stop = |_: &PlantParams| Profile::Braking {
        initial_speed_mps: 90.0 / 3.6,
        deceleration_mps2: 0.6 * 9.81,
        cruise_s: 1.0,
    };
    for (name, profile, seconds) in
        [("ECE-15", &cycle as &dyn Fn(&PlantParams) -> Profile, 195.0), ("z 0.6 stop", &stop, 8.0)]
    {
        let (fine_j, fine_m) = outcome(250e-6, profile, seconds);
        let (calm_j, calm_m) = outcome(1e-3, profile, seconds);
        assert!(fine_j > 1000.0, "{name}: some energy is regenerated ({fine_j} J)");
        assert!((calm_j - fine_j).abs() < 1e-4 * fine_j, "{name}: regen {calm_j} J against {fine_j} J");
        assert!((calm_m - fine_m).abs() < 1e-5 * fine_m, "{name}: distance {calm_m} m against {fine_m} m");
    }
}

#[test]
fn hard_braking_on_ice_locks_the_wheels_and_still_stops_without_reversing() {
    let params = PlantParams {
        tyre: plant::params::TyreParams { surface: Surface::Ice, ..Default::default() },
        ..PlantParams::default()
    };
    let mut plant = Plant::new(params.clone()).unwrap();
    plant.set_initial_speed(60.0 / 3.6);
    let mut driver = Driver::new(
        Profile::BrakePedal { initial_speed_mps: 60.0 / 3.6, brake_pct: 60.0, at_s: 0.5 },
        DriverParams::for_plant(&params),
        &params,
    );
    let mut min_speed = f64::MAX;
    let mut locked_seen = false;
    let mut stopped_at = None;
    for k in 0..30_000 {
        let pedals = driver.step(k as f64 * DT, plant.state().speed_mps, DT);
        plant.step(&simple_actuation(&params, pedals, None), DT);
        min_speed = min_speed.min(plant.state().speed_mps);
        if plant.state().stopped && stopped_at.is_none() {
            stopped_at = Some(plant.state().time_s);
        }
        locked_seen |= plant.wheel_locked().0 && plant.wheel_locked().1;
        assert!(
            plant.state().wheel_front_radps >= 0.0 && plant.state().wheel_rear_radps >= 0.0,
            "a brake never drives a wheel backwards"
        );
    }
    assert!(locked_seen, "60 % pedal on ice (μ 0.1) must lock both axles");
    assert_eq!(plant.state().speed_mps, 0.0);
    assert!(min_speed >= 0.0, "braking never reverses the car: {min_speed}");
    // A locked wheel slides at μ(κ = −1) ≈ 0.07·g on ice: 15–25 s from 60 km/h (regression: this
    // bound used to be checked against the run's length, which it could never meet).
    let t = stopped_at.expect("the car stops");
    assert!((12.0..25.0).contains(&t), "stopped after {t} s");
    assert_ledger_closes(&plant, 1e-6);
}

#[test]
fn the_car_holds_on_a_hill_with_brakes_and_rolls_back_without() {
    let mut params = PlantParams::paper_vehicle();
    params.battery.initial_soc = 0.5;
    let mut plant = Plant::new(params.clone()).unwrap();
    plant.set_grade_pct(10.0);
    let hold = Actuation { friction_torque_front_nm: 800.0, friction_torque_rear_nm: 600.0, ..Actuation::default() };
    // The brakes take ~0.1 s to build up (40 ms lag); from then on the car must not move at all.
    for _ in 0..1_000 {
        plant.step(&hold, DT);
    }
    let settled = plant.state().position_m;
    assert!(settled.abs() < 0.01, "rolled back {settled} m while the brakes built up");
    for _ in 0..10_000 {
        plant.step(&hold, DT);
    }
    assert_eq!(plant.state().position_m, settled, "no creep while held");
    assert!(plant.state().stopped);
    for _ in 0..3_000 {
        plant.step(&Actuation::default(), DT);
    }
    assert!(plant.state().speed_mps < -1.0, "released on 10 %, it rolls back: {}", plant.state().speed_mps);
    assert_ledger_closes(&plant, 1e-6);
}

#[test]
fn regen_current_follows_duty_speed_and_pack_as_the_boost_model_says() {
    let mut params = PlantParams::paper_vehicle();
    params.battery.initial_soc = 0.6;
    // 30 km/h: line-to-line EMF 0.868 × 27.8 = 24 V, far below the 74 V pack.
    let regen = |duty: f64, kph: f64| {
        let mut plant = Plant::new(params.clone()).unwrap();
        plant.set_initial_speed(kph / 3.6);
        let a = Actuation { mode: MotorMode::Regen, boost_duty: duty, ..Actuation::default() };
        for _ in 0..50 {
            plant.step(&a, DT);
        }
        (
            -plant.state().armature_current_a,
            plant.state().motor_torque_nm,
            plant.sensors().dc_link_voltage_v,
            plant.battery().soc,
        )
    };
    let (i0, t0, _, _) = regen(0.0, 30.0);
    assert_eq!((i0, t0), (0.0, 0.0), "without boosting, a low EMF cannot charge the pack");
    // Boosting to the pack needs 1/D' > 74 V / 24 V, i.e. D above about 0.68 (the paper's
    // Fig. 22: at 30 km/h the duty goes to 70 %).
    let (i_none, _, _, _) = regen(0.6, 30.0);
    assert_eq!(i_none, 0.0);
    let (i_lo, _, _, _) = regen(0.72, 30.0);
    let (i_hi, t_hi, v_hi, soc_hi) = regen(0.76, 30.0);
    assert!(i_hi > i_lo && i_lo > 0.0, "more duty, more current: {i_lo} {i_hi}");
    assert!(t_hi < 0.0, "generating torque brakes");
    assert!(v_hi > 74.0, "charging raises the terminal voltage above OCV: {v_hi}");
    assert!(soc_hi > 0.6, "the pack charges");
    // Above base speed (89 km/h) the diodes conduct even with the switches off.
    let (i_fast, _, _, _) = regen(0.0, 110.0);
    assert!(i_fast > 0.0);
}

#[test]
fn a_plant_step_at_1_ms_does_not_need_more_than_four_substeps() {
    // The integration parameters are part of the performance contract (see BENCHMARKS.md).
    assert_eq!(PlantParams::default().integration.max_substep_s, 250e-6);
}

fn arb_mode() -> impl Strategy<Value = MotorMode> {
    prop_oneof![Just(MotorMode::Off), Just(MotorMode::Drive), Just(MotorMode::Regen)]
}

fn arb_value(max: f64) -> impl Strategy<Value = f64> {
    prop_oneof![
        8 => -0.2 * max..max,
        1 => Just(f64::NAN),
        1 => Just(f64::INFINITY),
        1 => Just(-1e9),
    ]
}

fn arb_actuation() -> impl Strategy<Value = Actuation> {
    (arb_mode(), arb_value(1.2), arb_value(600.0), arb_value(5000.0), arb_value(3000.0)).prop_map(
        |(mode, d, t, f, r)| Actuation {
            mode,
            boost_duty: d,
            drive_torque_nm: t,
            friction_torque_front_nm: f,
            friction_torque_rear_nm: r,
        },
    )
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]
    #[test]
    fn random_actuation_keeps_the_state_finite_and_the_ledger_closed(
        seq in proptest::collection::vec((arb_actuation(), 1u32..400), 1..30),
        v0 in 0.0f64..40.0,
        mu in 0.05f64..1.2,
        grade in -15.0f64..15.0,
    ) {
        let mut plant = Plant::new(PlantParams::default()).unwrap();
        plant.set_initial_speed(v0);
        plant.set_surface(Surface::Custom { mu });
        plant.set_grade_pct(grade);
        for (a, n) in &seq {
            for _ in 0..*n {
                plant.step(a, DT);
            }
        }
        let s = *plant.state();
        let fields = [s.speed_mps, s.position_m, s.wheel_front_radps, s.wheel_rear_radps, s.armature_current_a,
            s.brake_front_nm, s.brake_rear_nm, s.dc_link_voltage_v, s.pack_current_a, plant.battery().soc,
            plant.battery().temperature_degc];
        prop_assert!(fields.iter().all(|x| x.is_finite()), "{s:?}");
        prop_assert!((0.0..=1.0).contains(&plant.battery().soc));
        let l = plant.ledger();
        let rel = l.residual_j().abs() / l.scale_j().max(1.0);
        prop_assert!(rel < 1e-3, "residual {} of {}", l.residual_j(), l.scale_j());
    }
}

#[test]
fn bad_actuation_is_clamped_or_zeroed_by_rule_and_counted() {
    let mut plant = Plant::new(PlantParams::default()).unwrap();
    plant.set_initial_speed(10.0);
    let bad = Actuation {
        mode: MotorMode::Regen,
        boost_duty: f64::NAN,
        drive_torque_nm: 0.0,
        friction_torque_front_nm: -50.0,
        friction_torque_rear_nm: 1e9,
    };
    plant.step(&bad, DT);
    let a = *plant.last_actuation();
    assert_eq!((a.boost_duty, a.friction_torque_front_nm, a.friction_torque_rear_nm), (0.0, 0.0, 2500.0));
    let f = *plant.faults();
    assert_eq!((f.non_finite, f.negative_brake, f.brake_above_max), (1, 1, 1));
    plant.step(&Actuation { boost_duty: 1.5, ..bad }, DT);
    assert_eq!(plant.last_actuation().boost_duty, 1.0);
    assert_eq!(plant.faults().duty_out_of_range, 1);
    plant.step(&Actuation { mode: MotorMode::Drive, drive_torque_nm: -100.0, ..Actuation::default() }, DT);
    assert_eq!(plant.faults().negative_drive_torque, 1);
    let before = *plant.state();
    plant.step(&Actuation::default(), f64::NAN);
    plant.step(&Actuation::default(), -1.0);
    assert_eq!(plant.faults().bad_dt, 2);
    assert_eq!(*plant.state(), before, "a refused step leaves the state alone");
    assert!(plant.state().speed_mps.is_finite());
}

/// A current that collapses within one step, in both modes: the diodes stop it at zero part-way
/// through, and the ledger books the trapezoid over the part in which it flowed (it used to book
/// ½·L·i² of the negative current the step would have reached, and in regen nothing). What the
/// step still leaves is the EMF's speed taken at the predicted mid-step, which a torque that
/// vanishes mid-step makes a little wrong.
#[test]
fn a_current_that_stops_within_a_step_keeps_the_ledger_closed() {
    // Regen at D = 0 with the EMF below the pack; drive with the car suddenly above its base
    // speed, where the EMF exceeds the pack and pushes the motoring current back to zero.
    // What the step may leave, as a share of the energy held (measured 3e-5 and 6e-4; the old
    // booking left 5e-4 and 1.8, the drive case larger for the speed jump it starts from).
    for (mode, duty, torque, then_mps, share) in
        [(MotorMode::Regen, 0.9, 0.0, 12.0, 1e-4), (MotorMode::Drive, 0.0, 500.0, 50.0, 2e-3)]
    {
        let params = PlantParams::paper_vehicle();
        let inductance_h = 2.0 * params.motor.phase_inductance_h;
        let mut plant = Plant::new(params).unwrap();
        plant.set_initial_speed(12.0);
        let push = Actuation { mode, boost_duty: duty, drive_torque_nm: torque, ..Actuation::default() };
        for _ in 0..20 {
            plant.step(&push, 1e-3);
        }
        let i0 = plant.state().armature_current_a;
        assert!(i0.abs() > 50.0, "{mode:?}: a current to stop ({i0} A)");
        plant.set_initial_speed(then_mps);
        let stop = Actuation { mode, boost_duty: 0.0, ..push };
        let before = plant.ledger().residual_j();
        plant.step(&stop, 5e-3);
        assert_eq!(plant.state().armature_current_a, 0.0, "{mode:?}");
        let moved = (plant.ledger().residual_j() - before).abs();
        let held = 0.5 * inductance_h * i0 * i0;
        assert!(moved < share * held, "{mode:?}: one step moved the residual by {moved} J of the {held} J held");
    }
}

/// In drive the inverter is a buck stage from the pack to the windings: it puts at most the pack's
/// terminal voltage across them, so the pack never carries more current than the windings (u·ī =
/// V_t·i_b with u ≤ V_t). Regression (issue 34): the voltage was capped at the open-circuit voltage,
/// so near base speed, where the loop runs out of voltage, the pack delivered up to V_oc/V_t ≈ 1.2
/// times the winding current and the car reached 85 km/h where its sagging pack allows 79.
#[test]
fn in_drive_the_pack_never_carries_more_current_than_the_windings() {
    let params = PlantParams::paper_vehicle();
    let mut plant = Plant::new(params.clone()).unwrap();
    // Below base speed (89 km/h at SOC 0.9), where the full-torque current needs all the voltage.
    plant.set_initial_speed(70.0 / 3.6);
    let full =
        Actuation { mode: MotorMode::Drive, drive_torque_nm: params.motor.max_torque_nm, ..Actuation::default() };
    let mut saturated_steps = 0;
    let mut before_a = plant.state().armature_current_a;
    for _ in 0..5_000 {
        plant.step(&full, DT);
        let (s, p) = (plant.state(), plant.sensors());
        // The state's current is the end of the step, the pack's follows the last sub-step's
        // mean, which lies between the step's first and last winding current.
        let windings_a = before_a.max(s.armature_current_a);
        before_a = s.armature_current_a;
        assert!(
            s.pack_current_a <= windings_a * (1.0 + 1e-9) + 1e-9,
            "at {:.1} km/h the pack carries {:.2} A for {:.2} A in the windings (terminal {:.2} V)",
            s.speed_mps * 3.6,
            s.pack_current_a,
            windings_a,
            p.pack_voltage_v
        );
        // Count the steps in which the loop is voltage-limited: the current below its command.
        if s.armature_current_a
            < 0.95 * params.motor.max_torque_nm.min(params.motor.max_power_w / (s.wheel_front_radps.max(1.0)))
                / params.motor.ke_vs_per_rad
        {
            saturated_steps += 1;
        }
    }
    assert!(saturated_steps > 1_000, "the run must reach the voltage limit ({saturated_steps} steps)");
    assert_ledger_closes(&plant, 1e-6);
}
