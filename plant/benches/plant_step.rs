//! Benchmarks of the plant, printed as medians over repeated samples (these machines are noisy:
//! read the ratios between lines run side by side, not absolute figures across machines).
//!
//! Run: `cargo bench -p plant --bench plant_step`
//!
//! - `step 1 ms, regen braking at 60 km/h`: one `Plant::step(.., 1e-3)` with its 4 sub-steps.
//! - `step 1 ms, cruising drive`: the same while motoring.
//! - `baseline: 4 × magic formula`: the tyre evaluations one step needs, for scale.
//! - `ECE-15 at 1 ms`: a whole cycle (195 000 steps) with the driver and a simple actuation.

use std::hint::black_box;
use std::time::Instant;

use plant::cycles::{Cycle, ideal_split_n};
use plant::driver::{Driver, DriverParams, Profile};
use plant::tyre::Surface;
use plant::{Actuation, MotorMode, Plant, PlantParams};

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Median time per iteration in ns over `samples` samples of `iters` iterations.
fn bench(name: &str, samples: usize, iters: u64, mut f: impl FnMut()) -> f64 {
    for _ in 0..iters {
        f();
    }
    let times: Vec<f64> = (0..samples)
        .map(|_| {
            let t = Instant::now();
            for _ in 0..iters {
                f();
            }
            t.elapsed().as_nanos() as f64 / iters as f64
        })
        .collect();
    let (lo, hi) = (times.iter().cloned().fold(f64::MAX, f64::min), times.iter().cloned().fold(0.0, f64::max));
    let m = median(times);
    println!("{name:<42} median {m:>10.1} ns   (min {lo:.1}, max {hi:.1}, {samples} samples × {iters})");
    m
}

fn main() {
    let params = PlantParams::paper_vehicle();
    let regen = Actuation {
        mode: MotorMode::Regen,
        boost_duty: 0.3,
        friction_torque_front_nm: 200.0,
        friction_torque_rear_nm: 150.0,
        ..Actuation::default()
    };
    let mut plant = Plant::new(params.clone()).expect("valid");
    let step_regen = bench("step 1 ms, regen braking at 60 km/h", 31, 20_000, || {
        if plant.state().speed_mps < 10.0 {
            plant.set_initial_speed(60.0 / 3.6);
        }
        plant.step(black_box(&regen), 1e-3);
    });
    let drive = Actuation { mode: MotorMode::Drive, drive_torque_nm: 60.0, ..Actuation::default() };
    let mut plant = Plant::new(params.clone()).expect("valid");
    plant.set_initial_speed(15.0);
    bench("step 1 ms, cruising drive", 31, 20_000, || plant.step(black_box(&drive), 1e-3));
    let mf = Surface::Dry.coefficients();
    let mut k = -0.1;
    let tyre = bench("baseline: 4 × magic formula with slope", 31, 200_000, || {
        k = if k > 0.1 { -0.1 } else { k + 1e-5 };
        for _ in 0..4 {
            black_box(mf.mu_and_slope(black_box(k)));
        }
    });
    println!("  ratio step / tyre evaluations: {:.2}", step_regen / tyre);
    let cycle = Cycle::ece15();
    let ece = bench("ECE-15 at 1 ms (195 000 steps + driver)", 7, 1, || {
        let mut plant = Plant::new(params.clone()).expect("valid");
        let mut driver = Driver::new(Profile::Cycle(cycle.clone()), DriverParams::for_plant(&params), &params);
        for k in 0..195_000u32 {
            let t = f64::from(k) * 1e-3;
            let p = driver.step(t, plant.state().speed_mps, 1e-3);
            let a = if p.brake_pct > 0.0 {
                let (f, r) = ideal_split_n(&params.vehicle, p.brake_pct / 100.0);
                Actuation {
                    mode: MotorMode::Regen,
                    boost_duty: 0.5,
                    friction_torque_front_nm: f * 0.3,
                    friction_torque_rear_nm: r * 0.3,
                    ..Actuation::default()
                }
            } else {
                Actuation {
                    mode: MotorMode::Drive,
                    drive_torque_nm: p.accel_pct / 100.0 * 520.88,
                    ..Actuation::default()
                }
            };
            plant.step(&a, 1e-3);
        }
        black_box(plant.ledger().regen_j);
    });
    println!("  ECE-15 runs {:.0}× faster than real time (plant and driver only)", 195.0e9 / ece);
}
