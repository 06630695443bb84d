//! Fits checked against plants with known, changed parameters: our own plant, driven open-loop
//! through a rig-style test sequence, measured at 1 kHz with seeded sensor noise and CAN-like
//! quantisation, must be fitted back within the documented tolerances.

use std::collections::BTreeMap;

use plant::{Actuation, MotorMode, Plant, PlantParams};

use super::data::{Column, Dataset, Quantity as Q};
use super::{FitError, What, fit};
use bench::faults::Rng;

/// One phase of the test sequence.
#[derive(Clone, Copy)]
enum Phase {
    /// Nothing applied until the speed falls to this, or for at most this long.
    Coast { until_mps: f64, max_s: f64 },
    /// Regen with this sequence of duties, each for `each_s`, until the speed falls to `until_mps`.
    Regen { until_mps: f64, each_s: f64 },
    /// Motoring at a torque up to a speed or for at most a time.
    Drive { torque_nm: f64, until_mps: f64, s: f64 },
    /// Friction steps front/rear, on `on_s` off `off_s`, `n` times.
    Friction { front_nm: f64, rear_nm: f64, on_s: f64, off_s: f64, n: u32 },
}

/// The plant's true parameters for the tests: the paper's vehicle with several changed.
fn truth() -> PlantParams {
    let mut p = PlantParams::default();
    p.motor.ke_vs_per_rad *= 1.06;
    p.motor.phase_resistance_ohm *= 1.5;
    p.motor.converter_resistance_ohm *= 1.25;
    p.motor.phase_inductance_h *= 0.8;
    p.motor.iron_loss_w_per_v2 = 0.4;
    p.vehicle.rolling_coefficient *= 1.2;
    p.vehicle.drag_coefficient *= 0.9;
    p.brakes.time_constant_s = 0.07;
    p.battery.capacity_scale *= 0.93;
    for row in &mut p.battery.cell.r_charge_ohm {
        for r in row.iter_mut() {
            *r *= 1.3;
        }
    }
    for row in &mut p.battery.cell.ocv_v {
        for v in row.iter_mut() {
            *v += 0.02;
        }
    }
    p.battery.initial_soc = 0.62;
    p
}

fn sequence() -> Vec<Phase> {
    let block = [
        Phase::Drive { torque_nm: 500.0, until_mps: 21.0, s: 40.0 },
        Phase::Coast { until_mps: 4.0, max_s: 90.0 },
        Phase::Drive { torque_nm: 480.0, until_mps: 18.0, s: 30.0 },
        Phase::Regen { until_mps: 3.0, each_s: 0.3 },
        Phase::Drive { torque_nm: 400.0, until_mps: 12.0, s: 20.0 },
        Phase::Friction { front_nm: 500.0, rear_nm: 300.0, on_s: 0.6, off_s: 0.8, n: 4 },
        Phase::Drive { torque_nm: 300.0, until_mps: 15.0, s: 20.0 },
        Phase::Regen { until_mps: 2.5, each_s: 0.2 },
    ];
    block.iter().chain(block.iter()).copied().collect()
}

/// Regen duty as the fraction of the EMF that D'·V_pack balances (the rest drives the current):
/// an operator's script scheduled on the prior's K_e, as a rig's test plan would be.
const EMF_SHARES: [f64; 7] = [0.9, 0.95, 0.85, 0.97, 0.92, 0.88, 0.94];

/// Noise levels (1σ) in the measured units.
#[derive(Clone, Copy)]
struct Noise {
    rpm: f64,
    current_a: f64,
    volt_v: f64,
    wheel_radps: f64,
    accel_mps2: f64,
}

const RIG_NOISE: Noise = Noise { rpm: 1.0, current_a: 0.5, volt_v: 0.05, wheel_radps: 0.01, accel_mps2: 0.02 };

/// Simulates the sequence at 1 kHz and measures it.
fn record(p: &PlantParams, phases: &[Phase], seed: u64, noise: Noise) -> Dataset {
    let mut plant = Plant::new(p.clone()).unwrap();
    let mut rng = Rng::new(seed);
    let dt = 1e-3;
    let mut cols: BTreeMap<Q, Vec<f64>> = BTreeMap::new();
    let mut t_s = Vec::new();
    let mut push = |plant: &Plant, act: &Actuation, t: f64, rng: &mut Rng| {
        let s = plant.sensors();
        let q = |x: f64, lsb: f64| (x / lsb).round() * lsb;
        let mut n = |sigma: f64| sigma * rng.normal();
        let mode = match act.mode {
            MotorMode::Off => 0.0,
            MotorMode::Drive => 1.0,
            MotorMode::Regen => 2.0,
        };
        let values = [
            (Q::MotorSpeedRpm, q(s.motor_speed_rpm + n(noise.rpm), 1.0)),
            (Q::ArmatureCurrentA, q(s.armature_current_a + n(noise.current_a), 0.5)),
            (Q::DcLinkVoltageV, q(s.dc_link_voltage_v + n(noise.volt_v), 0.1)),
            (Q::WheelSpeedFrontRadps, q(s.wheel_speed_front_radps + n(noise.wheel_radps), 0.01)),
            (Q::WheelSpeedRearRadps, q(s.wheel_speed_rear_radps + n(noise.wheel_radps), 0.01)),
            (Q::LongAccelMps2, q(s.long_accel_mps2 + n(noise.accel_mps2), 0.001)),
            (Q::PackVoltageV, q(s.pack_voltage_v + n(noise.volt_v), 0.01)),
            (Q::PackCurrentA, q(s.pack_current_a + n(noise.current_a), 0.05)),
            (Q::Soc, q(s.soc, 1e-4)),
            (Q::PackTemperatureDegc, q(s.pack_temperature_degc, 0.1)),
            (Q::InverterMode, mode),
            (Q::BoostDuty, q(act.boost_duty, 1e-4)),
            (Q::DriveTorqueCmdNm, q(act.drive_torque_nm, 0.5)),
            (Q::FrictionCmdFrontNm, q(act.friction_torque_front_nm, 0.1)),
            (Q::FrictionCmdRearNm, q(act.friction_torque_rear_nm, 0.1)),
        ];
        for (k, v) in values {
            cols.entry(k).or_default().push(v);
        }
        t_s.push(t);
    };
    let mut t = 0.0;
    let mut act = Actuation::default();
    push(&plant, &act, t, &mut rng);
    let mut duty_i = 0;
    for ph in phases {
        let mut local = 0.0;
        loop {
            let v = plant.state().speed_mps;
            act = match *ph {
                Phase::Coast { until_mps, max_s } => {
                    if v <= until_mps || local >= max_s {
                        break;
                    }
                    Actuation::default()
                }
                Phase::Regen { until_mps, each_s } => {
                    if v <= until_mps {
                        break;
                    }
                    let share = EMF_SHARES[(duty_i + (local / each_s) as usize) % EMF_SHARES.len()];
                    let s = plant.sensors();
                    let emf =
                        PlantParams::default().motor.ke_vs_per_rad * s.motor_speed_rpm * std::f64::consts::PI / 30.0;
                    let d_prime = (share * emf / s.pack_voltage_v).clamp(0.05, 1.0);
                    Actuation { mode: MotorMode::Regen, boost_duty: 1.0 - d_prime, ..Actuation::default() }
                }
                Phase::Drive { torque_nm, until_mps, s } => {
                    if local >= s || v >= until_mps {
                        break;
                    }
                    Actuation { mode: MotorMode::Drive, drive_torque_nm: torque_nm, ..Actuation::default() }
                }
                Phase::Friction { front_nm, rear_nm, on_s, off_s, n } => {
                    let period = on_s + off_s;
                    if local >= period * f64::from(n) {
                        break;
                    }
                    let on = local % period < on_s;
                    Actuation {
                        friction_torque_front_nm: if on { front_nm } else { 0.0 },
                        friction_torque_rear_nm: if on { rear_nm } else { 0.0 },
                        ..Actuation::default()
                    }
                }
            };
            plant.step(&act, dt);
            t += dt;
            local += dt;
            push(&plant, &act, t, &mut rng);
        }
        duty_i += 3;
    }
    let n = t_s.len();
    Dataset {
        origin: format!("synthetic seed {seed}"),
        time_s: t_s,
        columns: cols.into_iter().map(|(q, values)| (q, Column { values, fresh: vec![true; n] })).collect(),
    }
}

fn get<'a>(r: &'a super::FitReport, name: &str) -> &'a super::Estimate {
    r.models.iter().flat_map(|m| &m.estimates).find(|e| e.name == name).unwrap_or_else(|| panic!("no estimate {name}"))
}

fn rel(a: f64, b: f64) -> f64 {
    (a / b - 1.0).abs()
}

#[test]
fn every_model_is_fitted_back_within_its_tolerance() {
    let truth = truth();
    let ds = record(&truth, &sequence(), 7, RIG_NOISE);
    let prior = PlantParams {
        battery: plant::params::BatteryParams { initial_soc: 0.62, ..Default::default() },
        ..Default::default()
    };
    let r = fit(&ds, What::All, &prior, 0.25).unwrap();
    assert!(r.skipped.is_empty(), "{:?}", r.skipped);
    if std::env::var_os("FIT_PRINT").is_some() {
        for m in &r.models {
            for e in m.estimates.iter().filter(|e| !e.name.contains(' ')) {
                eprintln!("{} = {} ± {}", e.name, e.value, e.ci95);
            }
        }
        eprintln!(
            "{:?}",
            r.validation.as_ref().map(|v| (
                v.speed_rms_kph,
                v.speed_rms_kph_prior,
                v.pack_current_rms_a,
                v.pack_current_rms_a_prior
            ))
        );
    }
    let m = &truth.motor;
    let ke = get(&r, "motor.ke_vs_per_rad").value;
    assert!(rel(ke, m.ke_vs_per_rad) < 0.005, "K_e {ke} vs {}", m.ke_vs_per_rad);
    let r_sum = get(&r, "motor.resistance_sum_ohm").value;
    let r_true = 2.0 * m.phase_resistance_ohm + m.converter_resistance_ohm;
    assert!(rel(r_sum, r_true) < 0.05, "R {r_sum} vs {r_true}");
    let l = get(&r, "motor.phase_inductance_h").value;
    assert!(rel(l, m.phase_inductance_h) < 0.10, "L {l} vs {}", m.phase_inductance_h);
    let g = get(&r, "motor.gear_ratio").value;
    assert!(rel(g, 1.0) < 0.002, "gear {g}");

    let v = &truth.vehicle;
    let f0 = get(&r, "road_load.f0_n").value;
    let f0_true = v.rolling_coefficient * v.mass_kg * v.gravity_mps2;
    assert!(rel(f0, f0_true) < 0.03, "f0 {f0} vs {f0_true}");
    let f2 = get(&r, "road_load.f2_n_per_mps2").value;
    let f2_true = 0.5 * v.air_density_kgpm3 * v.drag_coefficient * v.frontal_area_m2;
    assert!(rel(f2, f2_true) < 0.03, "f2 {f2} vs {f2_true}");
    let f1 = get(&r, "road_load.f1_n_per_mps").value;
    let f1_true =
        (m.ke_vs_per_rad * m.gear_ratio).powi(2) * m.iron_loss_w_per_v2 / (v.wheel_radius_m * v.wheel_radius_m);
    assert!(rel(f1, f1_true) < 0.03, "f1 {f1} vs {f1_true}");

    let tau = get(&r, "brakes.time_constant_s").value;
    assert!(rel(tau, truth.brakes.time_constant_s) < 0.05, "tau {tau}");

    // OCV within 5 mV per cell, resistances within 5 %, where the log went: the fitted and the
    // true plant compared at (SOC, temperature) points of the fitted part of the log.
    let socs = &ds.columns[&Q::Soc].values;
    let temps = &ds.columns[&Q::PackTemperatureDegc].values;
    let currents = &ds.columns[&Q::PackCurrentA].values;
    let (lo, hi) = socs.iter().fold((1.0f64, 0.0f64), |(a, b), s| (a.min(*s), b.max(*s)));
    assert!(hi - lo > 0.1, "the sequence moves SOC: {lo}..{hi}");
    let at = |p: &PlantParams, k: usize| {
        let mut b = plant::battery::Battery::new(&p.battery);
        b.soc = socs[k];
        b.temperature_degc = temps[k];
        b.electrics()
    };
    let (mut charge_checked, mut discharge_checked, mut ocv_checked) = (0, 0, 0);
    for k in (0..r.fit_rows).step_by(r.fit_rows / 40) {
        let (ef, et) = (at(&r.fitted, k), at(&truth, k));
        let per_cell = (ef.ocv_v - et.ocv_v).abs() / f64::from(truth.battery.cells_series);
        let here = format!("t {:.1} s, SOC {:.3}, {:.1} °C", ds.time_s[k], socs[k], temps[k]);
        // OCV where the pack rests or carries little current: under a long constant current,
        // OCV and resistance trade (ΔOCV = I·ΔR) and only V = OCV − R·I is pinned down.
        if currents[k].abs() < 20.0 {
            assert!(per_cell < 0.005, "{here}: OCV off by {:.1} mV per cell", per_cell * 1e3);
            ocv_checked += 1;
        }
        // Resistances where the log had current of that sign nearby.
        let near = |sign: f64| {
            let (a, b) = (k.saturating_sub(2000), (k + 2000).min(r.fit_rows));
            currents[a..b].iter().any(|i| i * sign > 20.0)
        };
        if near(-1.0) {
            assert!(
                rel(ef.r_charge_ohm, et.r_charge_ohm) < 0.05,
                "{here}: R_charge {} vs {}",
                ef.r_charge_ohm,
                et.r_charge_ohm
            );
            charge_checked += 1;
        }
        if near(1.0) {
            assert!(
                rel(ef.r_discharge_ohm, et.r_discharge_ohm) < 0.05,
                "{here}: R_discharge {} vs {}",
                ef.r_discharge_ohm,
                et.r_discharge_ohm
            );
            discharge_checked += 1;
        }
    }
    assert!(
        charge_checked >= 5 && discharge_checked >= 5 && ocv_checked >= 5,
        "{charge_checked} {discharge_checked} {ocv_checked}"
    );
    let scale = get(&r, "battery.capacity_scale").value;
    assert!(
        rel(scale, truth.battery.capacity_scale) < 0.01,
        "capacity scale {scale} vs {}",
        truth.battery.capacity_scale
    );

    // Held out: the fitted plant reproduces speed and pack current, and better than the prior.
    let val = r.validation.as_ref().expect("validation");
    assert!(val.speed_rms_kph < 0.5, "{val:?}");
    assert!(val.pack_current_rms_a < 3.0, "{val:?}");
    assert!(
        val.speed_rms_kph < val.speed_rms_kph_prior && val.pack_current_rms_a < val.pack_current_rms_a_prior,
        "{val:?}"
    );
    // The written file is accepted by a scenario's [plant] as it stands.
    let text = r.plant_toml().unwrap();
    let scn = format!("[driver]\nbraking = {{ initial_speed_kph = 30, z = 0.3 }}\n{text}");
    let s = bench::scenario::Scenario::parse(&scn, "fit.toml", std::path::Path::new(".")).unwrap();
    assert_eq!(s.plant.motor.ke_vs_per_rad, r.fitted.motor.ke_vs_per_rad);
}

#[test]
fn data_without_excitation_get_errors_that_say_what_is_missing() {
    let truth = truth();
    // Gentle motoring only: no coast-down, no regen, no braking.
    let ds = record(&truth, &[Phase::Drive { torque_nm: 40.0, until_mps: 100.0, s: 20.0 }], 1, RIG_NOISE);
    let e = fit(&ds, What::Motor, &PlantParams::default(), 0.0).unwrap_err();
    assert!(matches!(e, FitError::NotExcited { .. }) && e.to_string().contains("regenerative braking"), "{e}");
    let e = fit(&ds, What::RoadLoad, &PlantParams::default(), 0.0).unwrap_err();
    assert!(e.to_string().contains("coast-down needs"), "{e}");
    let e = fit(&ds, What::Brakes, &PlantParams::default(), 0.0).unwrap_err();
    assert!(e.to_string().contains("friction-braking"), "{e}");
    let e = fit(&ds, What::All, &PlantParams::default(), 0.0).unwrap_err();
    assert!(e.to_string().contains("motor: ") && e.to_string().contains("road-load: "), "{e}");
    // A missing column names itself and the fit that needs it.
    let mut ds = record(&truth, &sequence()[..4], 1, RIG_NOISE);
    ds.columns.remove(&Q::DcLinkVoltageV);
    let e = fit(&ds, What::Motor, &PlantParams::default(), 0.0).unwrap_err();
    assert_eq!(
        e,
        FitError::Missing {
            origin: "synthetic seed 1".into(),
            quantity: "dc_link_voltage_v",
            needed_by: "the motor fit".into()
        }
    );
    // Too short to be a recorded run.
    let e = fit(&ds.slice(0, 50), What::Motor, &PlantParams::default(), 0.0).unwrap_err();
    assert!(e.to_string().contains("at least 100 rows"), "{e}");
}

#[test]
fn a_csv_and_a_column_map_read_a_rigs_own_names_and_signs() {
    let map = super::data::ColumnMap::from_toml(
        "time = \"t\"\nmotor_speed_rpm = \"n_mot\"\narmature_current_a = { source = \"i_gen\", scale = -1 }\n",
        "map.toml",
    )
    .unwrap();
    let ds = Dataset::from_csv("t,n_mot,i_gen\n0,100,5\n0.001,101,\n", "rig.csv", &map).unwrap();
    assert_eq!(ds.time_s, vec![0.0, 0.001]);
    assert_eq!(ds.columns[&Q::ArmatureCurrentA].values[0], -5.0);
    assert!(ds.columns[&Q::ArmatureCurrentA].values[1].is_nan());
    assert!(!ds.columns[&Q::ArmatureCurrentA].fresh[1]);
    let e = Dataset::from_csv("t,n_mot\n0,x\n", "rig.csv", &map).unwrap_err().to_string();
    assert_eq!(e, "rig.csv: line 2, column n_mot: \"x\" is not a number");
    let e = super::data::ColumnMap::from_toml("motor_speed = \"a.b\"\n", "map.toml").unwrap_err().to_string();
    assert!(e.starts_with("map.toml: motor_speed: not a quantity; expected one of time, motor_speed_rpm"), "{e}");
    let e = Dataset::from_csv("time,x\n0,1\n", "rig.csv", &map).unwrap_err().to_string();
    assert!(e.contains("no time column \"t\""), "{e}");
}
