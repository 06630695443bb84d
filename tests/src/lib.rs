//! Helpers for the workspace's integration tests: a direct (no CAN) closed loop of plant, driver
//! and controller. The bench's adapter does the same through the DBC; these tests pin the physics
//! and the control, independent of the link.

use controller::{Controller, Inputs, Mode, Params, Strategy};
use plant::driver::{Driver, DriverParams, Pedals, Profile};
use plant::{Actuation, MotorMode, Plant, PlantParams};

/// What a closed-loop run leaves behind.
pub struct Run {
    /// The plant at the end.
    pub plant: Plant,
    /// Longest continuous front-wheel lock, s.
    pub max_lock_s: f64,
    /// Largest front slip magnitude while moving above 2 m/s.
    pub max_front_slip: f64,
}

/// Sensors and pedals as the controller sees them.
pub fn inputs(plant: &Plant, pedals: Pedals) -> Inputs {
    let s = plant.sensors();
    Inputs {
        motor_speed_rpm: s.motor_speed_rpm as f32,
        armature_current_a: s.armature_current_a as f32,
        dc_link_voltage_v: s.dc_link_voltage_v as f32,
        back_emf_v: s.back_emf_v as f32,
        wheel_speed_front_radps: s.wheel_speed_front_radps as f32,
        wheel_speed_rear_radps: s.wheel_speed_rear_radps as f32,
        long_accel_mps2: s.long_accel_mps2 as f32,
        brake_pedal_pct: pedals.brake_pct as f32,
        accel_pedal_pct: pedals.accel_pct as f32,
        soc: s.soc as f32,
        pack_voltage_v: s.pack_voltage_v as f32,
        pack_current_a: s.pack_current_a as f32,
        max_charge_current_a: s.max_charge_current_a as f32,
        max_discharge_current_a: s.max_discharge_current_a as f32,
        pack_temperature_degc: s.pack_temperature_degc as f32,
        health: Default::default(),
    }
}

/// The controller's outputs as plant actuation.
pub fn actuation(o: &controller::Outputs) -> Actuation {
    Actuation {
        mode: match o.mode {
            Mode::Off => MotorMode::Off,
            Mode::Drive => MotorMode::Drive,
            Mode::Regen => MotorMode::Regen,
        },
        boost_duty: f64::from(o.boost_duty),
        drive_torque_nm: f64::from(o.drive_torque_nm),
        friction_torque_front_nm: f64::from(o.friction_torque_front_nm),
        friction_torque_rear_nm: f64::from(o.friction_torque_rear_nm),
    }
}

/// Runs `profile` at 1 ms with `strategy` on a plant built from `params`.
pub fn run(params: PlantParams, profile: Profile, strategy: Strategy) -> Run {
    run_with(params, profile, strategy, |_| {})
}

/// As [`run`], with `setup` applied to the plant first (road segments, overrides).
pub fn run_with(params: PlantParams, profile: Profile, strategy: Strategy, setup: impl FnOnce(&mut Plant)) -> Run {
    run_with_params(params, profile, strategy, Params::default(), setup)
}

/// As [`run_with`], with a controller calibration.
pub fn run_with_params(
    params: PlantParams,
    profile: Profile,
    strategy: Strategy,
    cal: Params,
    setup: impl FnOnce(&mut Plant),
) -> Run {
    let dt = 1e-3;
    let mut plant = Plant::new(params.clone()).expect("valid parameters");
    setup(&mut plant);
    plant.set_initial_speed(profile.initial_speed_mps());
    let duration = profile.duration_s();
    let mut driver = Driver::new(profile, DriverParams::for_plant(&params), &params);
    let mut ctl = Controller::new(cal, strategy);
    let (mut lock, mut max_lock, mut max_slip) = (0u32, 0u32, 0f64);
    for k in 0..(duration / dt).round() as u64 {
        let t = k as f64 * dt;
        let pedals = driver.step(t, plant.state().speed_mps, dt);
        let out = ctl.step(&inputs(&plant, pedals), dt as f32);
        plant.step(&actuation(&out), dt);
        lock = if plant.wheel_locked().0 { lock + 1 } else { 0 };
        max_lock = max_lock.max(lock);
        if plant.state().speed_mps > 2.0 {
            max_slip = max_slip.max(plant.state().slip_front.abs());
        }
    }
    Run { plant, max_lock_s: f64::from(max_lock) * dt, max_front_slip: max_slip }
}
