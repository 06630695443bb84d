//! Drives the paper car over ECE-15 with a crude open-loop actuation (I-curve friction split,
//! regen at a fixed 50 % duty while braking) and prints the energy ledger.
//!
//! Run: `cargo run --release -p plant --example ece15_ledger`

use plant::cycles::{Cycle, ideal_split_n};
use plant::driver::{Driver, DriverParams, Profile};
use plant::{Actuation, MotorMode, Plant, PlantParams};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let params = PlantParams::paper_vehicle();
    let mut plant = Plant::new(params.clone())?;
    let mut driver = Driver::new(Profile::Cycle(Cycle::ece15()), DriverParams::for_plant(&params), &params);
    for k in 0..195_000u32 {
        let p = driver.step(f64::from(k) * 1e-3, plant.state().speed_mps, 1e-3);
        let a = if p.brake_pct > 0.0 {
            let (f, r) = ideal_split_n(&params.vehicle, p.brake_pct / 100.0);
            let radius = params.vehicle.wheel_radius_m;
            Actuation {
                mode: MotorMode::Regen,
                boost_duty: 0.5,
                friction_torque_front_nm: f * radius,
                friction_torque_rear_nm: r * radius,
                ..Actuation::default()
            }
        } else {
            Actuation {
                mode: MotorMode::Drive,
                drive_torque_nm: p.accel_pct / 100.0 * params.motor.max_torque_nm,
                ..Actuation::default()
            }
        };
        plant.step(&a, 1e-3);
    }
    let l = plant.ledger();
    println!(
        "distance {:.2} m, SOC {:.4} → {:.4}",
        plant.state().position_m,
        params.battery.initial_soc,
        plant.battery().soc
    );
    for (name, v) in [
        ("aerodynamic drag", l.aero_j),
        ("rolling resistance", l.rolling_j),
        ("grade", l.grade_j),
        ("friction brakes front", l.friction_front_j),
        ("friction brakes rear", l.friction_rear_j),
        ("tyre slip", l.tyre_slip_j),
        ("motor copper", l.copper_j),
        ("motor iron", l.iron_j),
        ("converter", l.converter_j),
        ("battery internal", l.battery_loss_j),
        ("battery net chemical", l.battery_net_j),
        ("standstill snap", l.standstill_j),
    ] {
        println!("{name:<24} {:>12.1} J", v);
    }
    println!("{:<24} {:>12.1} J", "regenerated", l.regen_j);
    println!("{:<24} {:>12.1} J", "wheel braking", l.braking_j());
    println!("{:<24} {:>12.4}", "recovery ratio", l.recovery_ratio());
    println!(
        "{:<24} {:>12.3e} J ({:.2e} of {:.0} J moved)",
        "residual",
        l.residual_j(),
        l.residual_j() / l.scale_j(),
        l.scale_j()
    );
    Ok(())
}
