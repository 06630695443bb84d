//! The plant and its step.
//!
//! State: body speed and position, front and rear wheel speeds, brake torques (after the
//! hydraulic lag), armature current, electrical angle, battery. One call to [`Plant::step`]
//! advances `dt` in ⌈dt / h_max⌉ equal sub-steps, where h_max is `integration.max_substep_s`
//! (250 µs), or `integration.calm_substep_s` (1 ms) in a calm step: faster than 5 m/s, both tyres
//! in their linear range, no regeneration, no mode change (tools/bench-plant: ECE-15's plant cost
//! falls by 29 % and its regenerated energy moves by 2 × 10⁻⁶). Each sub-step:
//! 1. brake torques follow their commands (exact first-order lag);
//! 2. axle loads from the last acceleration (load transfer over CG height and wheelbase);
//! 3. the motor: boost converter (regen/off) or current loop (drive), giving shaft torque; its
//!    EMF is taken at the predicted mid-step speed ω₀ + ½·h·α (α from the previous sub-step),
//!    so that it matches the mean speed the torque acts over to second order;
//! 4. tyre forces from slip, slip = (ω·r − v) / max(|v|, v_low), clamped to ±1 (the magic
//!    formula through its table, [`TyreTable`]);
//! 5. wheels, linearly implicit in slip (the wheel is the stiff part: at low speed its tyre
//!    eigenvalue reaches 10⁴ s⁻¹), then the brake as a friction clamp that can stop a wheel and
//!    hold it, never reverse it;
//! 6. the body, explicit (its eigenvalues are two orders of magnitude slower);
//! 7. standstill: a stopped vehicle is held exactly (no creep, no chatter) as long as brakes,
//!    tyres and rolling resistance can resist the motor and gravity; it leaves that state when
//!    they cannot.
//!
//! Bad actuation never reaches the state: non-finite fields become 0, a duty outside 0..1 and
//! brake torques outside 0..max are clamped, a negative drive torque in drive mode is 0 (regen
//! goes through the boost converter, not a negative torque request); each case is counted in
//! [`ActuationFaults`]. `step` does not allocate.

use std::f64::consts::PI;

use crate::battery::{Battery, PackElectrics};
use crate::bldc::{self, Boost, DcLoad};
use crate::ledger::Ledger;
use crate::params::{ParamError, PlantParams};
use crate::tyre::{MagicFormula, Surface, TyreTable};

/// Speed under which rolling resistance fades linearly to zero (no force reversal at rest).
const ROLLING_FADE_MPS: f64 = 0.01;
/// A vehicle slower than this with wheels this still, that brakes and tyres can hold, is at rest.
/// Held wheels leave a slip-regularisation creep of a few mm/s on a steep grade (10 %: 2.6 mm/s),
/// which a real tyre resists by static friction; 2 cm/s covers it up to about 50 %.
const REST_SPEED_MPS: f64 = 0.02;

/// A step is calm — sub-stepped at `integration.calm_substep_s` — only above this speed: below it
/// the tyre's slip eigenvalue (∝ 1/v) makes the wheels stiff enough that their transient wants
/// the fine sub-step.
pub const CALM_SPEED_MPS: f64 = 5.0;
/// ... and with both tyres' slip under this: the linear part of the curve, well below any peak
/// (μ peaks at slip 0.1–0.2 on the shipped surfaces), where nothing is near locking.
pub const CALM_SLIP: f64 = 0.02;

/// What the inverter does.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum MotorMode {
    /// All switches off: the diodes rectify if the EMF exceeds the pack.
    #[default]
    Off,
    /// Motoring under torque control.
    Drive,
    /// Boost-mode regeneration with the commanded low-side duty.
    Regen,
}

/// Commands to the plant, in plant quantities (the adapter maps CAN signals onto these).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Actuation {
    /// Inverter mode.
    pub mode: MotorMode,
    /// Low-side PWM duty D in regen, 0..1.
    pub boost_duty: f64,
    /// Motor shaft torque request in drive mode, ≥ 0.
    pub drive_torque_nm: f64,
    /// Front friction brake torque command (both wheels), ≥ 0.
    pub friction_torque_front_nm: f64,
    /// Rear friction brake torque command (both wheels), ≥ 0.
    pub friction_torque_rear_nm: f64,
}

/// Counts of actuation fields the plant refused or clamped.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct ActuationFaults {
    /// NaN or infinite fields (replaced by 0).
    pub non_finite: u64,
    /// Duty outside 0..1 (clamped).
    pub duty_out_of_range: u64,
    /// Negative brake torques (set to 0).
    pub negative_brake: u64,
    /// Brake torques above the circuit's maximum (clamped).
    pub brake_above_max: u64,
    /// Negative drive torque in drive mode (set to 0).
    pub negative_drive_torque: u64,
    /// Non-positive or non-finite `dt` (the step was not taken).
    pub bad_dt: u64,
}

impl ActuationFaults {
    /// All counts.
    pub fn total(&self) -> u64 {
        self.non_finite
            + self.duty_out_of_range
            + self.negative_brake
            + self.brake_above_max
            + self.negative_drive_torque
            + self.bad_dt
    }
}

/// Conditions the plant counts but does not prevent: the controller's job is to avoid them.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Violations {
    /// Time with armature current above the inverter limit, s.
    pub overcurrent_s: f64,
    /// Time with the terminal voltage above the pack's maximum, s.
    pub overvoltage_s: f64,
    /// Time charging above the BMS's maximum charge current, s.
    pub charge_limit_s: f64,
    /// Time discharging above the BMS's maximum discharge current, s.
    pub discharge_limit_s: f64,
    /// Time the pack could not deliver the power the motor asked for, s.
    pub power_unavailable_s: f64,
}

/// A stretch of road from a position on: its surface and grade.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RoadSegment {
    /// Where the segment starts, m from the start position.
    pub from_m: f64,
    /// Surface from here (unchanged if `None`).
    pub surface: Option<Surface>,
    /// Grade from here, percent (positive uphill; unchanged if `None`).
    pub grade_pct: Option<f64>,
}

/// What sensors report, in plant quantities.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Sensors {
    /// Motor shaft speed, positive forward.
    pub motor_speed_rpm: f64,
    /// Armature current, positive motoring, negative generating.
    pub armature_current_a: f64,
    /// DC-link (pack terminal) voltage.
    pub dc_link_voltage_v: f64,
    /// Line-to-line back-EMF magnitude of the conducting pair.
    pub back_emf_v: f64,
    /// Hall sector 1..=6.
    pub hall_sector: u8,
    /// Front wheel speed.
    pub wheel_speed_front_radps: f64,
    /// Rear wheel speed.
    pub wheel_speed_rear_radps: f64,
    /// Longitudinal acceleration of the body over the last step.
    pub long_accel_mps2: f64,
    /// State of charge 0..1.
    pub soc: f64,
    /// Pack terminal voltage.
    pub pack_voltage_v: f64,
    /// Pack current, positive discharging.
    pub pack_current_a: f64,
    /// BMS largest charge current.
    pub max_charge_current_a: f64,
    /// BMS largest discharge current.
    pub max_discharge_current_a: f64,
    /// Pack temperature.
    pub pack_temperature_degc: f64,
}

/// The plant's state (read-only to users; change it through events).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct State {
    /// Simulated time since start.
    pub time_s: f64,
    /// Distance travelled.
    pub position_m: f64,
    /// Body speed.
    pub speed_mps: f64,
    /// Body acceleration over the last step.
    pub accel_mps2: f64,
    /// Front wheel speed.
    pub wheel_front_radps: f64,
    /// Rear wheel speed.
    pub wheel_rear_radps: f64,
    /// Front slip (negative braking).
    pub slip_front: f64,
    /// Rear slip.
    pub slip_rear: f64,
    /// Front friction torque acting now (after the lag).
    pub brake_front_nm: f64,
    /// Rear friction torque acting now.
    pub brake_rear_nm: f64,
    /// Front axle normal load.
    pub load_front_n: f64,
    /// Rear axle normal load.
    pub load_rear_n: f64,
    /// Front tyre longitudinal force (negative braking).
    pub force_front_n: f64,
    /// Rear tyre longitudinal force.
    pub force_rear_n: f64,
    /// Motor shaft torque (negative braking).
    pub motor_torque_nm: f64,
    /// Armature current, positive motoring.
    pub armature_current_a: f64,
    /// Electrical angle, rad in 0..2π.
    pub electrical_angle_rad: f64,
    /// DC-link voltage.
    pub dc_link_voltage_v: f64,
    /// Pack current, positive discharging.
    pub pack_current_a: f64,
    /// Held at rest.
    pub stopped: bool,
    /// Road grade now, rad.
    pub grade_rad: f64,
    /// Peak adhesion of the surface now.
    pub surface_mu: f64,
}

/// The plant.
#[derive(Clone, Debug)]
pub struct Plant {
    p: PlantParams,
    mf: MagicFormula,
    /// The μ(κ) table of the current surface's shape.
    tyre: &'static TyreTable,
    boost: Boost,
    j_front: f64,
    state: State,
    battery: Battery,
    pack: PackElectrics,
    ledger: Ledger,
    faults: ActuationFaults,
    violations: Violations,
    road: Vec<RoadSegment>,
    road_next: usize,
    cmd: Actuation,
    /// cos and sin of the grade, cached: the grade changes on events, not every sub-step.
    grade_cos_sin: (f64, f64),
    /// The front wheel's angular acceleration over the last sub-step, rad/s²: the motor's EMF is
    /// taken at the sub-step's predicted mid speed, ω₀ + ½·h·α, so that it matches the mean speed
    /// the torque acts over to second order (the ledger's motor coupling then closes to O(h²)).
    front_accel_radps2: f64,
}

fn sanitize(x: f64, faults: &mut u64) -> f64 {
    if x.is_finite() {
        x
    } else {
        *faults += 1;
        0.0
    }
}

impl Plant {
    /// A plant at rest with the given parameters (validated).
    pub fn new(params: PlantParams) -> Result<Self, ParamError> {
        params.validate()?;
        let m = &params.motor;
        let boost = Boost {
            inductance_h: 2.0 * m.phase_inductance_h,
            armature_ohm: 2.0 * m.phase_resistance_ohm,
            converter_ohm: m.converter_resistance_ohm,
        };
        let j_front = params.vehicle.wheel_inertia_front_kgm2 + m.rotor_inertia_kgm2 * m.gear_ratio * m.gear_ratio;
        let battery = Battery::new(&params.battery);
        let pack = battery.electrics();
        let surface = params.tyre.surface;
        let g = params.vehicle.gravity_mps2;
        let mass = params.vehicle.mass_kg;
        let state = State {
            load_front_n: mass * g * params.vehicle.cg_to_rear_axle_m / params.vehicle.wheelbase_m,
            load_rear_n: mass * g * (1.0 - params.vehicle.cg_to_rear_axle_m / params.vehicle.wheelbase_m),
            dc_link_voltage_v: pack.ocv_v,
            stopped: true,
            surface_mu: surface.coefficients().d,
            ..State::default()
        };
        Ok(Self {
            mf: surface.coefficients(),
            tyre: TyreTable::of(surface),
            boost,
            j_front,
            state,
            battery,
            pack,
            ledger: Ledger::default(),
            faults: ActuationFaults::default(),
            violations: Violations::default(),
            road: Vec::new(),
            road_next: 0,
            cmd: Actuation::default(),
            grade_cos_sin: (1.0, 0.0),
            front_accel_radps2: 0.0,
            p: params,
        })
    }

    /// Sets the body and wheel speeds (rolling without slip), e.g. a braking event's initial
    /// speed. The kinetic energy this adds is booked as initial energy, so the ledger stays closed.
    pub fn set_initial_speed(&mut self, speed_mps: f64) {
        let v = if speed_mps.is_finite() { speed_mps } else { 0.0 };
        let r = self.p.vehicle.wheel_radius_m;
        let before = self.kinetic_energy();
        self.state.speed_mps = v;
        self.state.wheel_front_radps = v / r;
        self.state.wheel_rear_radps = v / r;
        self.state.stopped = v == 0.0;
        self.front_accel_radps2 = 0.0;
        let after = self.kinetic_energy();
        self.ledger.initial_kinetic_j += after - before;
        self.ledger.kinetic_j = after;
    }

    /// The parameters.
    pub fn params(&self) -> &PlantParams {
        &self.p
    }

    /// The state.
    pub fn state(&self) -> &State {
        &self.state
    }

    /// The battery (SOC, temperature, overrides).
    pub fn battery(&self) -> &Battery {
        &self.battery
    }

    /// The battery, for fault scripts (SOC, temperature, resistance and BMS overrides).
    pub fn battery_mut(&mut self) -> &mut Battery {
        &mut self.battery
    }

    /// The energy ledger.
    pub fn ledger(&self) -> &Ledger {
        &self.ledger
    }

    /// Actuation the plant refused or clamped.
    pub fn faults(&self) -> &ActuationFaults {
        &self.faults
    }

    /// Limits the plant saw exceeded.
    pub fn violations(&self) -> &Violations {
        &self.violations
    }

    /// The actuation of the last step, after sanitizing.
    pub fn last_actuation(&self) -> &Actuation {
        &self.cmd
    }

    /// Changes the road surface now.
    pub fn set_surface(&mut self, surface: Surface) {
        self.mf = surface.coefficients();
        self.state.surface_mu = self.mf.d;
        self.tyre = TyreTable::of(surface);
    }

    /// Changes the grade now (percent, positive uphill).
    pub fn set_grade_pct(&mut self, grade_pct: f64) {
        if grade_pct.is_finite() {
            self.state.grade_rad = (grade_pct / 100.0).atan();
            self.grade_cos_sin = (self.state.grade_rad.cos(), self.state.grade_rad.sin());
        }
    }

    /// Surface and grade by position; segments are sorted by `from_m`. Call before the run.
    pub fn set_road(&mut self, mut road: Vec<RoadSegment>) {
        road.retain(|s| s.from_m.is_finite());
        road.sort_by(|a, b| a.from_m.total_cmp(&b.from_m));
        self.road = road;
        self.road_next = 0;
        self.apply_road();
    }

    fn apply_road(&mut self) {
        while let Some(seg) = self.road.get(self.road_next).copied() {
            if seg.from_m > self.state.position_m {
                break;
            }
            if let Some(s) = seg.surface {
                self.set_surface(s);
            }
            if let Some(g) = seg.grade_pct {
                self.set_grade_pct(g);
            }
            self.road_next += 1;
        }
    }

    fn kinetic_energy(&self) -> f64 {
        let s = &self.state;
        0.5 * self.p.vehicle.mass_kg * s.speed_mps * s.speed_mps
            + 0.5 * self.j_front * s.wheel_front_radps * s.wheel_front_radps
            + 0.5 * self.p.vehicle.wheel_inertia_rear_kgm2 * s.wheel_rear_radps * s.wheel_rear_radps
    }

    fn magnetic_energy(&self) -> f64 {
        0.5 * self.boost.inductance_h * self.state.armature_current_a * self.state.armature_current_a
    }

    /// Sensor values now.
    pub fn sensors(&self) -> Sensors {
        let s = &self.state;
        let g = self.p.motor.gear_ratio;
        Sensors {
            motor_speed_rpm: s.wheel_front_radps * g * 60.0 / (2.0 * PI),
            armature_current_a: s.armature_current_a,
            dc_link_voltage_v: s.dc_link_voltage_v,
            back_emf_v: self.p.motor.ke_vs_per_rad * (s.wheel_front_radps * g).abs(),
            hall_sector: bldc::hall_sector(s.electrical_angle_rad),
            wheel_speed_front_radps: s.wheel_front_radps,
            wheel_speed_rear_radps: s.wheel_rear_radps,
            long_accel_mps2: s.accel_mps2,
            soc: self.battery.soc,
            pack_voltage_v: s.dc_link_voltage_v,
            pack_current_a: s.pack_current_a,
            max_charge_current_a: self.pack.max_charge_a,
            max_discharge_current_a: self.pack.max_discharge_a,
            pack_temperature_degc: self.battery.temperature_degc,
        }
    }

    /// Whether a wheel is locked: turning at under 10 % of the rolling speed while the body moves.
    pub fn wheel_locked(&self) -> (bool, bool) {
        let s = &self.state;
        let r = self.p.vehicle.wheel_radius_m;
        let moving = s.speed_mps.abs() > 1.0;
        (
            moving && (s.wheel_front_radps * r).abs() < 0.1 * s.speed_mps.abs(),
            moving && (s.wheel_rear_radps * r).abs() < 0.1 * s.speed_mps.abs(),
        )
    }

    fn sanitize(&mut self, a: &Actuation) -> Actuation {
        let f = &mut self.faults;
        let mut out = Actuation {
            mode: a.mode,
            boost_duty: sanitize(a.boost_duty, &mut f.non_finite),
            drive_torque_nm: sanitize(a.drive_torque_nm, &mut f.non_finite),
            friction_torque_front_nm: sanitize(a.friction_torque_front_nm, &mut f.non_finite),
            friction_torque_rear_nm: sanitize(a.friction_torque_rear_nm, &mut f.non_finite),
        };
        if !(0.0..=1.0).contains(&out.boost_duty) {
            f.duty_out_of_range += 1;
            out.boost_duty = out.boost_duty.clamp(0.0, 1.0);
        }
        let b = &self.p.brakes;
        for (t, max) in [
            (&mut out.friction_torque_front_nm, b.max_torque_front_nm),
            (&mut out.friction_torque_rear_nm, b.max_torque_rear_nm),
        ] {
            if *t < 0.0 {
                f.negative_brake += 1;
                *t = 0.0;
            } else if *t > max {
                f.brake_above_max += 1;
                *t = max;
            }
        }
        if out.mode == MotorMode::Drive && out.drive_torque_nm < 0.0 {
            f.negative_drive_torque += 1;
            out.drive_torque_nm = 0.0;
        }
        out
    }

    /// Advances the plant by `dt` seconds under `actuation`.
    ///
    /// ```
    /// use plant::{Actuation, MotorMode, Plant, PlantParams};
    ///
    /// let mut plant = Plant::new(PlantParams::paper_vehicle()).unwrap();
    /// plant.set_initial_speed(50.0 / 3.6);
    /// // Friction on both axles for one second at 1 ms steps.
    /// let brake = Actuation {
    ///     mode: MotorMode::Off,
    ///     friction_torque_front_nm: 600.0,
    ///     friction_torque_rear_nm: 400.0,
    ///     ..Actuation::default()
    /// };
    /// for _ in 0..1000 {
    ///     plant.step(&brake, 1e-3);
    /// }
    /// let v = plant.state().speed_mps;
    /// assert!(v < 50.0 / 3.6 - 2.0, "1 kN·m of friction slows the car: {v} m/s");
    /// // The energy ledger closes: what the wheels lost is accounted for.
    /// assert!(plant.ledger().residual_j().abs() < 1e-3 * plant.ledger().scale_j());
    /// ```
    // Out of line (one call a step) so that a profile of the bench separates the model from the
    // bench around it (BENCHMARKS.md's overhead split), link-time optimisation or not.
    #[inline(never)]
    pub fn step(&mut self, actuation: &Actuation, dt: f64) {
        if !(dt.is_finite() && dt > 0.0) {
            self.faults.bad_dt += 1;
            return;
        }
        let last_mode = self.cmd.mode;
        self.cmd = self.sanitize(actuation);
        self.apply_road();
        self.pack = self.battery.electrics();
        let n = (dt / self.substep_limit_s(last_mode)).ceil().max(1.0);
        let h = dt / n;
        let brake_alpha = 1.0 - (-h / self.p.brakes.time_constant_s).exp();
        let drive_alpha = 1.0 - (-h / self.p.motor.drive_current_time_constant_s).exp();
        let v0 = self.state.speed_mps;
        for _ in 0..n as u32 {
            self.substep(h, brake_alpha, drive_alpha);
        }
        self.state.accel_mps2 = (self.state.speed_mps - v0) / dt;
        self.state.time_s += dt;
        self.ledger.kinetic_j = self.kinetic_energy();
        self.ledger.magnetic_j = self.magnetic_energy();
    }

    /// The longest sub-step this step may take: the calm one when the state is far from anything
    /// stiff or switching (fast, tyres linear, not at rest, the inverter staying in its mode and
    /// not regenerating: the boost current's transients and diode cut-offs want the fine step, and
    /// regen energy is what the bench measures), the fine one otherwise. Decided from the state at
    /// the step's start, so a run stays deterministic. tools/bench-plant measures what it buys.
    fn substep_limit_s(&self, last_mode: MotorMode) -> f64 {
        let s = &self.state;
        let calm = !s.stopped
            && s.speed_mps.abs() > CALM_SPEED_MPS
            && s.slip_front.abs() < CALM_SLIP
            && s.slip_rear.abs() < CALM_SLIP
            && self.cmd.mode == last_mode
            && self.cmd.mode != MotorMode::Regen;
        if calm { self.p.integration.calm_substep_s } else { self.p.integration.max_substep_s }
    }

    /// Motor: returns shaft torque; books electrical terms.
    fn motor(&mut self, h: f64, drive_alpha: f64) -> f64 {
        let mp = &self.p.motor;
        let ke = mp.ke_vs_per_rad;
        let omega_m = mp.gear_ratio * (self.state.wheel_front_radps + 0.5 * h * self.front_accel_radps2);
        let emf = ke * omega_m.abs();
        let pack = self.pack;
        let l = self.boost.inductance_h;
        let r_tot = self.boost.armature_ohm + self.boost.converter_ohm;
        let led = &mut self.ledger;
        let s = &mut self.state;
        let torque;
        let (i_mid, pack_current) = match self.cmd.mode {
            MotorMode::Regen | MotorMode::Off => {
                if s.armature_current_a > 0.0 {
                    // Leaving drive: the switches open and the motoring current freewheels out
                    // within microseconds; its magnetic energy ends in the converter.
                    led.converter_j += 0.5 * l * s.armature_current_a * s.armature_current_a;
                    s.armature_current_a = 0.0;
                }
                let duty = if self.cmd.mode == MotorMode::Regen { self.cmd.boost_duty } else { 0.0 };
                let load = DcLoad { v_oc: pack.ocv_v, r_ohm: pack.r_charge_ohm };
                let st = self.boost.step(-s.armature_current_a, emf, duty, load, h);
                s.armature_current_a = -st.current_a;
                s.dc_link_voltage_v = st.dc_voltage_v;
                let i = st.mean_current_a;
                let ms = st.mean_square_a2;
                torque = -ke * i * omega_m.signum();
                led.copper_j += self.boost.armature_ohm * ms * h;
                led.converter_j += self.boost.converter_ohm * ms * h;
                let dp = 1.0 - duty;
                led.battery_loss_j += pack.r_charge_ohm * dp * dp * ms * h;
                let chem = pack.ocv_v * st.load_current_a * h;
                led.battery_net_j += chem;
                led.regen_j += chem;
                (i, -st.load_current_a)
            }
            MotorMode::Drive => {
                if s.armature_current_a < 0.0 {
                    led.converter_j += 0.5 * l * s.armature_current_a * s.armature_current_a;
                    s.armature_current_a = 0.0;
                }
                let mut limit = mp.max_torque_nm.min(ke * mp.max_current_a);
                if omega_m.abs() > 1e-6 {
                    limit = limit.min(mp.max_power_w / omega_m.abs());
                }
                let i_cmd = self.cmd.drive_torque_nm.min(limit) / ke;
                // The pack delivers at most what keeps its terminal at the inverter's undervoltage
                // floor (or at the maximum-power point, V_oc / 2, if that is higher).
                let v_floor = mp.min_voltage_v.max(0.5 * pack.ocv_v);
                let p_avail = (v_floor * (pack.ocv_v - v_floor) / pack.r_discharge_ohm).max(0.0);
                // Voltage-limited current loop: 2L·di/dt = u − E − R·i with 0 ≤ u ≤ V_t, the
                // loop asking for a first-order approach to the command. Trapezoidal in i:
                // i₁ = a·u + c, mean ī = ½(i₀ + i₁).
                let e_signed = ke * omega_m;
                let i0 = s.armature_current_a;
                let lh = l / h;
                let a = 1.0 / (lh + 0.5 * r_tot);
                let c = (lh * i0 - 0.5 * r_tot * i0 - e_signed) * a;
                let i_want = i0 + (i_cmd - i0) * drive_alpha;
                // The bridge can put at most the pack's terminal voltage across the windings,
                // and the terminal sags under the current it draws: at full duty the pack current
                // is the winding current, so V_t = V_oc − R_d·ī, i.e. u ≤ (V_oc − ½R_d(i₀ + c)) /
                // (1 + ½R_d·a). (It was capped at V_oc, which let the car drive 6 km/h faster than
                // its pack can push it: issue 34.) When the current falls anyway the pack is not
                // loaded and V_oc is the cap.
                let r_d = pack.r_discharge_ohm;
                let u_max = ((pack.ocv_v - 0.5 * r_d * (i0 + c)) / (1.0 + 0.5 * r_d * a)).clamp(0.0, pack.ocv_v);
                let mut u = ((i_want - c) / a).clamp(0.0, u_max);
                let power = |u: f64| u * 0.5 * (i0 + a * u + c);
                if power(u) > p_avail {
                    // u·ī(u) = p_avail: a quadratic in u.
                    let (qa, qb) = (0.5 * a, 0.5 * (i0 + c));
                    u = ((-qb + (qb * qb + 4.0 * qa * p_avail).sqrt()) / (2.0 * qa)).clamp(0.0, u);
                    self.violations.power_unavailable_s += h;
                }
                let i1 = a * u + c;
                let (i1, i, ms) = if i1 < 0.0 {
                    // The diodes keep the current from reversing: the trapezoid over the part of
                    // the step in which it still flows, L·(0 − i₀)/τ = u − E − R·i₀/2.
                    let (i0c, tau) = bldc::zero_crossing(i0, l, e_signed + 0.5 * r_tot * i0 - u, h);
                    (0.0, 0.5 * i0c * tau / h, 0.25 * i0c * i0c * tau / h)
                } else {
                    let i = 0.5 * (i0 + i1);
                    (i1, i, i * i)
                };
                s.armature_current_a = i1;
                torque = ke * i;
                let p_dc = u * i;
                let r_b = if p_dc >= 0.0 { pack.r_discharge_ohm } else { pack.r_charge_ohm };
                let disc = (pack.ocv_v * pack.ocv_v - 4.0 * r_b * p_dc).max(0.0);
                let i_b = (pack.ocv_v - disc.sqrt()) / (2.0 * r_b);
                s.dc_link_voltage_v = pack.ocv_v - r_b * i_b;
                led.copper_j += self.boost.armature_ohm * ms * h;
                led.converter_j += self.boost.converter_ohm * ms * h;
                led.battery_loss_j += r_b * i_b * i_b * h;
                let chem = -pack.ocv_v * i_b * h;
                led.battery_net_j += chem;
                if chem > 0.0 {
                    led.regen_j += chem;
                }
                (i, i_b)
            }
        };
        s.pack_current_a = pack_current;
        s.motor_torque_nm = torque;
        let v = &mut self.violations;
        if i_mid.abs() > mp.max_current_a {
            v.overcurrent_s += h;
        }
        if s.dc_link_voltage_v > pack.max_voltage_v {
            v.overvoltage_s += h;
        }
        if -pack_current > pack.max_charge_a + 1e-9 {
            v.charge_limit_s += h;
        }
        if pack_current > pack.max_discharge_a + 1e-9 {
            v.discharge_limit_s += h;
        }
        // Heat from the resistance of the direction the current flows (positive: discharging).
        let r_heat = if pack_current > 0.0 { pack.r_discharge_ohm } else { pack.r_charge_ohm };
        let loss = r_heat * pack_current * pack_current;
        self.battery.integrate(&pack, pack_current, loss, h);
        torque
    }

    fn substep(&mut self, h: f64, brake_alpha: f64, drive_alpha: f64) {
        let vp = &self.p.vehicle;
        let (m, r, g) = (vp.mass_kg, vp.wheel_radius_m, vp.gravity_mps2);
        let (cos, sin) = self.grade_cos_sin;

        // 1. Brakes.
        let s = &mut self.state;
        s.brake_front_nm += (self.cmd.friction_torque_front_nm - s.brake_front_nm) * brake_alpha;
        s.brake_rear_nm += (self.cmd.friction_torque_rear_nm - s.brake_rear_nm) * brake_alpha;

        // 2. Axle loads with load transfer.
        let weight_n = m * g * cos;
        let fz_f = ((m * g * cos * vp.cg_to_rear_axle_m - m * (s.accel_mps2 + g * sin) * vp.cg_height_m)
            / vp.wheelbase_m)
            .clamp(0.0, weight_n);
        let fz_r = weight_n - fz_f;
        s.load_front_n = fz_f;
        s.load_rear_n = fz_r;

        // 3. Motor.
        let t_shaft = self.motor(h, drive_alpha);
        let gear = self.p.motor.gear_ratio;
        let t_motor = gear * t_shaft;
        let vp = &self.p.vehicle;
        let s = &mut self.state;
        // P = c·E² with E = K_e·G·ω: a drag torque at the wheel of c·(K_e·G)²·ω.
        let ke_g = self.p.motor.ke_vs_per_rad * gear;
        let t_iron = -ke_g * ke_g * self.p.motor.iron_loss_w_per_v2 * s.wheel_front_radps;

        // 7a. At rest: stay there while everything that holds can hold.
        let hold_f = (s.brake_front_nm / r).min(self.mf.d * fz_f);
        let hold_r = (s.brake_rear_nm / r).min(self.mf.d * fz_r);
        let push = t_motor / r - m * g * sin;
        let can_hold = push.abs() <= hold_f + hold_r + vp.rolling_coefficient * weight_n;
        if s.stopped {
            if can_hold {
                s.force_front_n = 0.0;
                s.force_rear_n = 0.0;
                s.slip_front = 0.0;
                s.slip_rear = 0.0;
                return;
            }
            s.stopped = false;
        }

        // 4. Tyres.
        let v = s.speed_mps;
        let vden = v.abs().max(self.p.tyre.low_speed_mps);
        let (table, d) = (self.tyre, self.mf.d);
        let tyre = |omega: f64, fz: f64| {
            let k = (omega * r - v) / vden;
            let kc = k.clamp(-1.0, 1.0);
            let (mu, dmu) = table.mu_and_slope(d, kc);
            let slope = if k.abs() > 1.0 { 0.0 } else { dmu };
            (kc, mu * fz, slope * fz * r / vden)
        };
        let (k_f, f_f, df_f) = tyre(s.wheel_front_radps, fz_f);
        let (k_r, f_r, df_r) = tyre(s.wheel_rear_radps, fz_r);
        s.slip_front = k_f;
        s.slip_rear = k_r;

        // 5. Wheels: implicit in slip, then the brake clamp.
        let wheel = |omega: f64, j: f64, t_ext: f64, f: f64, df: f64, t_brake: f64| {
            let denom = j + h * r * df;
            let free = omega + h * (t_ext - r * f) / denom;
            let stop = h * t_brake / denom;
            let next = if free.abs() <= stop { 0.0 } else { free - stop * free.signum() };
            let f_used = f + df * (next - omega);
            let t_brake_eff = j * (next - omega) / h - (t_ext - r * f_used);
            (next, f_used, t_brake_eff)
        };
        let w_f0 = s.wheel_front_radps;
        let w_r0 = s.wheel_rear_radps;
        let (w_f1, f_f_used, tb_f) = wheel(w_f0, self.j_front, t_motor + t_iron, f_f, df_f, s.brake_front_nm);
        let (w_r1, f_r_used, tb_r) = wheel(w_r0, vp.wheel_inertia_rear_kgm2, 0.0, f_r, df_r, s.brake_rear_nm);
        let wm_f = 0.5 * (w_f0 + w_f1);
        let wm_r = 0.5 * (w_r0 + w_r1);

        // 6. Body.
        let f_aero = 0.5 * vp.air_density_kgpm3 * vp.drag_coefficient * vp.frontal_area_m2 * v * v.abs();
        let f_roll = vp.rolling_coefficient * weight_n * (v / ROLLING_FADE_MPS).clamp(-1.0, 1.0);
        let f_grade = m * g * sin;
        let v1 = v + h * (f_f_used + f_r_used - f_aero - f_roll - f_grade) / m;
        let vm = 0.5 * (v + v1);

        let led = &mut self.ledger;
        led.aero_j += f_aero * vm * h;
        led.rolling_j += f_roll * vm * h;
        led.grade_j += f_grade * vm * h;
        led.friction_front_j -= tb_f * wm_f * h;
        led.friction_rear_j -= tb_r * wm_r * h;
        led.iron_j -= t_iron * wm_f * h;
        led.tyre_slip_j += (f_f_used * (r * wm_f - vm) + f_r_used * (r * wm_r - vm)) * h;
        let motor_work = t_motor * wm_f * h;
        if motor_work < 0.0 {
            led.motor_braking_j -= motor_work;
        }
        if v1.abs() < v.abs() {
            led.kinetic_drop_j += 0.5 * m * (v * v - v1 * v1);
        }

        s.speed_mps = v1;
        self.front_accel_radps2 = (w_f1 - w_f0) / h;
        s.wheel_front_radps = w_f1;
        s.wheel_rear_radps = w_r1;
        s.force_front_n = f_f_used;
        s.force_rear_n = f_r_used;
        s.position_m += vm * h;
        let pp = f64::from(self.p.motor.pole_pairs);
        s.electrical_angle_rad = (s.electrical_angle_rad + pp * gear * wm_f * h).rem_euclid(2.0 * PI);

        // 7b. Coming to rest: snap to exactly zero once everything is this slow.
        let crossed = v > 0.0 && v1 <= 0.0 && w_f1 == 0.0 && w_r1 == 0.0;
        let slow = v1.abs() < REST_SPEED_MPS && (w_f1 * r).abs() < REST_SPEED_MPS && (w_r1 * r).abs() < REST_SPEED_MPS;
        if (crossed || slow) && can_hold {
            let e = 0.5 * m * v1 * v1
                + 0.5 * self.j_front * w_f1 * w_f1
                + 0.5 * self.p.vehicle.wheel_inertia_rear_kgm2 * w_r1 * w_r1;
            led.standstill_j += e;
            s.speed_mps = 0.0;
            s.wheel_front_radps = 0.0;
            s.wheel_rear_radps = 0.0;
            s.stopped = true;
            self.front_accel_radps2 = 0.0;
        }
    }
}
