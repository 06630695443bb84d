//! The driver: pedals from a speed profile.
//!
//! A driver closes the loop on speed with a feed-forward of the force the profile needs and a PI
//! correction, then turns force into pedal travel through the pedal maps the controller also uses
//! (its `PedalMap`): accelerator 100 % = the motor's peak torque at the wheel, brake 100 % = a
//! deceleration demand of `brake_full_decel_mps2` (1 g by default). At a standstill the driver
//! holds the brake, as people do. Profiles: a drive cycle, a braking event to a target
//! deceleration, a fixed brake pedal from a speed (the paper's light / 50 % / full pedal), or a
//! pedal script (a rig's test plan: accelerate, coast down, brake — the pedals as written, no
//! speed loop, so a coast-down really has no pedal).

use crate::cycles::Cycle;
use crate::params::PlantParams;

/// What the driver does.
#[derive(Clone, Debug, PartialEq)]
pub enum Profile {
    /// Follow a drive cycle.
    Cycle(Cycle),
    /// Cruise at `initial_speed_mps` for `cruise_s`, then brake along a ramp of
    /// `deceleration_mps2` to a stop and hold.
    Braking {
        /// Speed at the start.
        initial_speed_mps: f64,
        /// Target deceleration, positive.
        deceleration_mps2: f64,
        /// Time before braking starts.
        cruise_s: f64,
    },
    /// Pedals as scripted: each step holds until the next; the run ends at the last step.
    Script {
        /// Speed at the start.
        initial_speed_mps: f64,
        /// The steps, sorted by time.
        steps: Vec<ScriptStep>,
    },
    /// From `initial_speed_mps`, no pedal until `at_s`, then a fixed brake pedal.
    BrakePedal {
        /// Speed at the start.
        initial_speed_mps: f64,
        /// Brake pedal travel from `at_s`, percent.
        brake_pct: f64,
        /// When the pedal is pressed.
        at_s: f64,
    },
}

/// One step of a pedal script.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ScriptStep {
    /// From this time, s.
    pub at_s: f64,
    /// Accelerator, percent.
    pub accel_pct: f64,
    /// Brake, percent.
    pub brake_pct: f64,
}

impl Profile {
    /// Speed at the start of the run.
    pub fn initial_speed_mps(&self) -> f64 {
        match self {
            Profile::Cycle(c) => c.speed_mps.first().copied().unwrap_or(0.0),
            Profile::Braking { initial_speed_mps, .. }
            | Profile::BrakePedal { initial_speed_mps, .. }
            | Profile::Script { initial_speed_mps, .. } => *initial_speed_mps,
        }
    }

    /// How long the profile lasts: the cycle, or until the braking is over plus 2 s.
    pub fn duration_s(&self) -> f64 {
        match self {
            Profile::Cycle(c) => c.duration_s(),
            Profile::Braking { initial_speed_mps, deceleration_mps2, cruise_s } => {
                cruise_s + initial_speed_mps / deceleration_mps2.max(1e-3) + 2.0
            }
            Profile::Script { steps, .. } => steps.last().map_or(0.0, |s| s.at_s),
            // A light pedal can take a long time; bounded so that a run always ends.
            Profile::BrakePedal { initial_speed_mps, brake_pct, at_s } => {
                let decel = (brake_pct / 100.0 * 9.81).max(0.1);
                (at_s + initial_speed_mps / decel * 1.5 + 2.0).min(at_s + 120.0)
            }
        }
    }
}

/// Pedal positions, percent.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Pedals {
    /// Accelerator, 0..100.
    pub accel_pct: f64,
    /// Brake, 0..100.
    pub brake_pct: f64,
}

/// Gains and pedal maps.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DriverParams {
    /// Proportional gain, (m/s²) per (m/s) of speed error.
    pub kp_per_s: f64,
    /// Integral gain, (m/s²) per (m) of accumulated error.
    pub ki_per_s2: f64,
    /// Brake pedal 100 % asks for this deceleration.
    pub brake_full_decel_mps2: f64,
    /// Accelerator 100 % asks for this wheel force.
    pub accel_full_force_n: f64,
    /// Brake pedal held at a standstill, percent.
    pub hold_brake_pct: f64,
}

impl DriverParams {
    /// Pedal maps from the plant parameters, gains of an attentive driver (0.5 s time constant).
    pub fn for_plant(p: &PlantParams) -> Self {
        Self {
            kp_per_s: 2.0,
            ki_per_s2: 0.5,
            brake_full_decel_mps2: p.vehicle.gravity_mps2,
            accel_full_force_n: p.motor.max_torque_nm * p.motor.gear_ratio / p.vehicle.wheel_radius_m,
            hold_brake_pct: 15.0,
        }
    }
}

/// The driver's state.
#[derive(Clone, Debug)]
pub struct Driver {
    profile: Profile,
    params: DriverParams,
    mass_kg: f64,
    c_aero: f64,
    roll_n: f64,
    integral_m: f64,
    hint: usize,
    /// The last cycle sample, `(t, v, a)`: the bench asks for the reference of the step the
    /// driver has just stepped, and a sample is a search and an interpolation.
    last_sample: Option<(f64, f64, f64)>,
}

impl Driver {
    /// A driver for a profile and a vehicle.
    pub fn new(profile: Profile, params: DriverParams, plant: &PlantParams) -> Self {
        let v = &plant.vehicle;
        Self {
            profile,
            params,
            mass_kg: v.mass_kg,
            c_aero: 0.5 * v.air_density_kgpm3 * v.drag_coefficient * v.frontal_area_m2,
            roll_n: v.rolling_coefficient * v.mass_kg * v.gravity_mps2,
            integral_m: 0.0,
            hint: 0,
            last_sample: None,
        }
    }

    /// The profile.
    pub fn profile(&self) -> &Profile {
        &self.profile
    }

    /// Reference speed and acceleration at `t`.
    pub fn reference(&mut self, t: f64) -> (f64, f64) {
        match &self.profile {
            Profile::Cycle(c) => {
                if let Some((t0, v, a)) = self.last_sample
                    && t0.to_bits() == t.to_bits()
                {
                    return (v, a);
                }
                let (v, a, i) = c.sample(t, self.hint);
                self.hint = i;
                self.last_sample = Some((t, v, a));
                (v, a)
            }
            Profile::Braking { initial_speed_mps, deceleration_mps2, cruise_s } => {
                if t < *cruise_s {
                    (*initial_speed_mps, 0.0)
                } else {
                    let v = initial_speed_mps - deceleration_mps2 * (t - cruise_s);
                    if v > 0.0 { (v, -deceleration_mps2) } else { (0.0, 0.0) }
                }
            }
            Profile::BrakePedal { initial_speed_mps, .. } => (*initial_speed_mps, 0.0),
            // A script has no reference speed: the reference is the speed at the start.
            Profile::Script { initial_speed_mps, .. } => (*initial_speed_mps, 0.0),
        }
    }

    /// Pedals for time `t` at measured speed `speed_mps`, after `dt` since the last call.
    // Out of line (one call a step) so that a profile of the bench separates the model from the
    // bench around it (BENCHMARKS.md's overhead split), link-time optimisation or not.
    #[inline(never)]
    pub fn step(&mut self, t: f64, speed_mps: f64, dt: f64) -> Pedals {
        let speed = if speed_mps.is_finite() { speed_mps } else { 0.0 };
        if let Profile::BrakePedal { brake_pct, at_s, .. } = self.profile {
            return if t >= at_s {
                Pedals { accel_pct: 0.0, brake_pct: brake_pct.clamp(0.0, 100.0) }
            } else {
                Pedals::default()
            };
        }
        if let Profile::Script { steps, .. } = &self.profile {
            // Steps are few and sorted; `hint` remembers where the last call was.
            while self.hint + 1 < steps.len() && steps[self.hint + 1].at_s <= t {
                self.hint += 1;
            }
            return match steps.get(self.hint) {
                Some(s) if s.at_s <= t => {
                    Pedals { accel_pct: s.accel_pct.clamp(0.0, 100.0), brake_pct: s.brake_pct.clamp(0.0, 100.0) }
                }
                _ => Pedals::default(),
            };
        }
        let (v_ref, a_ref) = self.reference(t);
        if v_ref <= 0.0 && a_ref <= 0.0 && speed < 0.5 {
            self.integral_m = 0.0;
            return Pedals { accel_pct: 0.0, brake_pct: self.params.hold_brake_pct };
        }
        let err = v_ref - speed;
        let p = &self.params;
        let unclamped = self.integral_m + err * dt;
        let mut force = self.mass_kg * (a_ref + p.kp_per_s * err + p.ki_per_s2 * unclamped)
            + self.c_aero * v_ref * v_ref
            + if v_ref > 0.0 { self.roll_n } else { 0.0 };
        let brake_full = self.mass_kg * p.brake_full_decel_mps2;
        // Anti-windup: integrate only while the pedals are not at their stops.
        if force < p.accel_full_force_n && force > -brake_full {
            self.integral_m = unclamped;
        } else {
            force = force.clamp(-brake_full, p.accel_full_force_n);
        }
        if force >= 0.0 {
            Pedals { accel_pct: (force / p.accel_full_force_n * 100.0).clamp(0.0, 100.0), brake_pct: 0.0 }
        } else {
            // Resistances already decelerate the car: brake only for the rest.
            Pedals { accel_pct: 0.0, brake_pct: (-force / brake_full * 100.0).clamp(0.0, 100.0) }
        }
    }
}
