//! The controller's calibration: what it believes about the vehicle, motor and driver interface.
//!
//! These are the controller's own numbers, as a firmware calibration would be, not a view of the
//! plant: a test can give the plant a heavier car or a weaker pack and see how the controller
//! copes. The defaults are the paper's vehicle and motor, matching the plant's defaults (a
//! workspace test checks that they agree).

use crate::pid::PidGains;

/// Vehicle geometry for the brake distribution.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VehicleCal {
    /// Mass (paper: 1325 kg).
    pub mass_kg: f32,
    /// Wheel radius (paper: 0.3 m).
    pub wheel_radius_m: f32,
    /// CG height (report appendix: 0.5 m).
    pub cg_height_m: f32,
    /// Wheelbase (2.6 m).
    pub wheelbase_m: f32,
    /// CG to rear axle, b (1.3 m).
    pub cg_to_rear_axle_m: f32,
    /// Gravity.
    pub gravity_mps2: f32,
}

/// Motor and inverter as the controller knows them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MotorCal {
    /// Motor speed / wheel speed.
    pub gear_ratio: f32,
    /// Line-to-line EMF constant = torque constant, V·s/rad.
    pub ke_vs_per_rad: f32,
    /// Resistance of the conducting pair plus converter, Ω (for the duty feed-forward).
    pub loop_resistance_ohm: f32,
    /// Largest regenerative torque to ask for (paper: 322.7 N·m).
    pub max_regen_torque_nm: f32,
    /// Largest drive torque (paper: 520.88 N·m).
    pub max_drive_torque_nm: f32,
    /// Peak power (paper: 40 kW).
    pub max_power_w: f32,
    /// Inverter current limit (paper: 600 A).
    pub max_current_a: f32,
    /// Largest boost duty; D = 1 would short the pair with nothing delivered.
    pub max_duty: f32,
}

/// Pedal maps shared with the driver model: brake 100 % = `brake_full_decel_mps2` demanded,
/// accelerator 100 % = peak motor torque.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PedalCal {
    /// Deceleration demanded at full brake pedal.
    pub brake_full_decel_mps2: f32,
    /// Pedal travel below which the brake counts as released, percent.
    pub brake_deadband_pct: f32,
}

/// Slip protection.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SlipCal {
    /// Braking slip above which a wheel counts as slipping.
    pub slip_on: f32,
    /// Braking slip below which it has recovered.
    pub slip_off: f32,
    /// Wheel deceleration beyond the body's by more than this counts as slipping, m/s².
    pub excess_decel_mps2: f32,
    /// Friction torque release rate while slipping, fraction of demand per second.
    pub release_per_s: f32,
    /// Re-apply rate after recovery, fraction per second.
    pub reapply_per_s: f32,
    /// Regen stays off this long after a front slip event, s.
    pub regen_holdoff_s: f32,
    /// Below this speed slip is not judged (the estimate is poor), m/s. Production ABS stays
    /// active down to a few km/h; 1 m/s (3.6 km/h).
    pub min_speed_mps: f32,
}

/// Regen limits and fades.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RegenCal {
    /// Regen fades out linearly below this speed… (km/h)
    pub fade_full_kph: f32,
    /// … and is zero below this one (km/h). The paper: "the EV will switch to mechanical
    /// braking if the speed is too low".
    pub fade_zero_kph: f32,
    /// Share of the BMS's charge limit the controller plans to use: the limit arrives every
    /// 10 ms and moves with SOC and temperature, so planning exactly on it overshoots.
    pub bms_margin: f32,
    /// Rise rate of the regen current command, A/s.
    pub current_slew_a_per_s: f32,
    /// Smallest regen current worth asking for, A: below it regen is off. Five steps of
    /// RegenCurrentCmd's 0.2 A resolution; a smaller request cannot be regulated (a frozen pack's
    /// 0.14 A limit was overshot by the PID's first steps) and recovers nothing measurable.
    pub min_current_a: f32,
    /// The `constant-current` baseline's regen current, A.
    pub constant_current_a: f32,
    /// The `limits-only` baseline's FASTSim-style fade: max_regen / (1 + 500·exp(−0.99·(mph + 1))).
    pub fastsim_max_regen: f32,
    /// How far the fuzzy and distribution layer's period is (the paper runs it slower than the
    /// PID), s.
    pub slow_period_s: f32,
    /// For attribution experiments only (`hilbench reproduce`'s decomposition rows): the paper
    /// strategy's regen ratio is this instead of the fuzzy inference's. `None` in every real
    /// calibration.
    pub ratio_override: Option<f32>,
}

/// Everything.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Params {
    /// Vehicle.
    pub vehicle: VehicleCal,
    /// Motor.
    pub motor: MotorCal,
    /// Pedals.
    pub pedal: PedalCal,
    /// Slip protection.
    pub slip: SlipCal,
    /// Regen.
    pub regen: RegenCal,
    /// Current loop.
    pub pid: PidGains,
}

impl Default for Params {
    fn default() -> Self {
        Self {
            vehicle: VehicleCal {
                mass_kg: 1325.0,
                wheel_radius_m: 0.3,
                cg_height_m: 0.5,
                wheelbase_m: 2.6,
                cg_to_rear_axle_m: 1.3,
                gravity_mps2: 9.81,
            },
            motor: MotorCal {
                gear_ratio: 1.0,
                // Rounded once from the plant default (f64), as `calibration()` derives it from the plant.
                ke_vs_per_rad: (520.88f64 / 600.0) as f32,
                loop_resistance_ohm: 0.02,
                max_regen_torque_nm: 322.7,
                max_drive_torque_nm: 520.88,
                max_power_w: 40_000.0,
                max_current_a: 600.0,
                max_duty: 0.95,
            },
            pedal: PedalCal { brake_full_decel_mps2: 9.81, brake_deadband_pct: 0.5 },
            slip: SlipCal {
                slip_on: 0.15,
                slip_off: 0.06,
                excess_decel_mps2: 6.0,
                release_per_s: 8.0,
                reapply_per_s: 2.0,
                regen_holdoff_s: 1.0,
                min_speed_mps: 1.0,
            },
            regen: RegenCal {
                fade_full_kph: 10.0,
                fade_zero_kph: 5.0,
                current_slew_a_per_s: 3000.0,
                min_current_a: 1.0,
                bms_margin: 0.95,
                constant_current_a: 100.0,
                fastsim_max_regen: 0.98,
                slow_period_s: 0.01,
                ratio_override: None,
            },
            // Tuned on the boost stage's first-order behaviour (1000 A per unit duty, 3 ms), not
            // on any paper figure: the zero cancels the pole, 100 rad/s crossover, no overshoot.
            pid: PidGains { kp: 3e-4, ki: 0.1, kd: 0.0, out_min: 0.0, out_max: 0.95 },
        }
    }
}

impl Params {
    /// k1 of the paper's eq. (11), I_com = k1·F_reg: the armature current that produces one
    /// newton at the wheel, r / (ke·G).
    pub fn k1_a_per_n(&self) -> f32 {
        self.vehicle.wheel_radius_m / (self.motor.ke_vs_per_rad * self.motor.gear_ratio)
    }
}
