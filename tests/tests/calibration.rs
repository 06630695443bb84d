//! The controller's default calibration describes the plant's default vehicle: where the two
//! share a quantity they must agree, or a default run would test a mis-calibrated controller.

use controller::Params;
use plant::PlantParams;

#[test]
fn controller_defaults_match_the_plant_defaults() {
    let c = Params::default();
    let p = PlantParams::default();
    let close =
        |a: f32, b: f64, what: &str| assert!((f64::from(a) - b).abs() <= 1e-6 * b.abs().max(1.0), "{what}: {a} vs {b}");
    close(c.vehicle.mass_kg, p.vehicle.mass_kg, "mass");
    close(c.vehicle.wheel_radius_m, p.vehicle.wheel_radius_m, "wheel radius");
    close(c.vehicle.cg_height_m, p.vehicle.cg_height_m, "CG height");
    close(c.vehicle.wheelbase_m, p.vehicle.wheelbase_m, "wheelbase");
    close(c.vehicle.cg_to_rear_axle_m, p.vehicle.cg_to_rear_axle_m, "CG to rear axle");
    close(c.vehicle.gravity_mps2, p.vehicle.gravity_mps2, "gravity");
    close(c.motor.gear_ratio, p.motor.gear_ratio, "gear ratio");
    close(c.motor.ke_vs_per_rad, p.motor.ke_vs_per_rad, "ke");
    close(c.motor.max_regen_torque_nm, p.motor.max_regen_torque_nm, "max regen torque");
    close(c.motor.max_drive_torque_nm, p.motor.max_torque_nm, "max torque");
    close(c.motor.max_current_a, p.motor.max_current_a, "max current");
    close(c.motor.max_power_w, p.motor.max_power_w, "max power");
    let loop_r = 2.0 * p.motor.phase_resistance_ohm + p.motor.converter_resistance_ohm;
    close(c.motor.loop_resistance_ohm, loop_r, "loop resistance");
    close(c.pedal.brake_full_decel_mps2, plant::driver::DriverParams::for_plant(&p).brake_full_decel_mps2, "pedal map");
}
