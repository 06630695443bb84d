//! The reference regenerative-braking controller: the paper's fuzzy + PID strategy and three
//! baselines, as firmware would run it.
//!
//! `#![no_std]`, no alloc, no clock: [`Controller::step`] takes what the DBC's PLANT → ECU messages
//! carry ([`Inputs`], with the link's per-message health) and a time step, and returns what the
//! ECU → PLANT messages carry ([`Outputs`]). An STM32 build links it unchanged (`f32`, `libm`);
//! the bench runs it as a host build, and `regen-ecu` wraps it for a CAN bus.
//!
//! One step:
//! 1. supervision: with any input message stale or invalid, the safe state — regen off, friction
//!    from the pedal (the last valid pedal if the driver message itself is lost);
//! 2. speed estimate from the wheels (the non-driven rear first; the faster wheel while braking,
//!    falling no faster than the accelerometer allows);
//! 3. driver demand: brake pedal → braking strength z → force; accelerator → drive torque within
//!    the motor's and the BMS's limits;
//! 4. every `slow_period_s` (10 ms, as the paper runs fuzzy reasoning slower than the PID):
//!    front/rear split (z < 0.1 all front; the I-curve above, which also satisfies ECE R13) and the
//!    strategy's regen force, capped by the motor, the BMS's charge current, what the converter
//!    can deliver at this speed, and faded out at low speed;
//! 5. every step: slip protection (cut regen, modulate friction, ABS-like), the current PID on
//!    the boost duty, and blending: front friction = front demand − the regen force actually
//!    achieved (from the measured current).
//!
//! Modules: [`fuzzy`] (the Mamdani inference), [`pid`] (the current loop), [`params`]; `slip`
//! (slip protection and wheel-speed plausibility) and `limits` (the regen caps) are internal.
#![no_std]
#![deny(missing_docs)]

pub mod fuzzy;
mod limits;
pub mod params;
pub mod pid;
mod slip;

pub use params::Params;

use pid::Pid;

/// Which strategy decides the regen force. All share pedal maps, distribution, caps, PID,
/// blending, slip protection and supervision.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Strategy {
    /// The paper: fuzzy ratio × front force (the default).
    #[default]
    Paper,
    /// No regen at all.
    FrictionOnly,
    /// A fixed regen current whenever the brake is pressed (the report's "basic regenerative
    /// scheme"), limited only by the front demand and the inverter, not by the BMS.
    ConstantCurrent,
    /// As much regen on the front as motor, battery and converter allow, with a FASTSim-style
    /// low-speed fade; friction for the rest.
    LimitsOnly,
}

impl Strategy {
    /// Every strategy.
    pub const ALL: [Strategy; 4] =
        [Strategy::Paper, Strategy::FrictionOnly, Strategy::ConstantCurrent, Strategy::LimitsOnly];

    /// The command-line name.
    pub const fn name(self) -> &'static str {
        match self {
            Strategy::Paper => "paper",
            Strategy::FrictionOnly => "friction-only",
            Strategy::ConstantCurrent => "constant-current",
            Strategy::LimitsOnly => "limits-only",
        }
    }

    /// By command-line name.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|s| s.name() == name)
    }
}

/// Health of one input message, as the link's supervisor judges it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Health {
    /// Fresh and intact.
    #[default]
    Ok,
    /// Not received within its timeout.
    Stale,
    /// Received but failing CRC, counter or range checks.
    Invalid,
}

/// Health per PLANT → ECU message group.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct InputHealth {
    /// PlantFast: motor speed, current, voltages.
    pub motor: Health,
    /// PlantChassis: wheel speeds, acceleration.
    pub chassis: Health,
    /// PlantDriver: pedals.
    pub driver: Health,
    /// PlantBattery: SOC, pack voltage and current.
    pub battery: Health,
    /// PlantBms: limits, temperature.
    pub bms: Health,
}

impl InputHealth {
    fn worst(&self) -> Health {
        let all = [self.motor, self.chassis, self.driver, self.battery, self.bms];
        if all.contains(&Health::Invalid) {
            Health::Invalid
        } else if all.contains(&Health::Stale) {
            Health::Stale
        } else {
            Health::Ok
        }
    }
}

/// What the PLANT → ECU messages carry.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Inputs {
    /// Motor speed, rpm.
    pub motor_speed_rpm: f32,
    /// Armature current, A, positive motoring, negative generating.
    pub armature_current_a: f32,
    /// DC-link voltage, V.
    pub dc_link_voltage_v: f32,
    /// Back-EMF (line to line), V.
    pub back_emf_v: f32,
    /// Front wheel speed, rad/s.
    pub wheel_speed_front_radps: f32,
    /// Rear wheel speed, rad/s.
    pub wheel_speed_rear_radps: f32,
    /// Longitudinal acceleration, m/s².
    pub long_accel_mps2: f32,
    /// Brake pedal, percent.
    pub brake_pedal_pct: f32,
    /// Accelerator pedal, percent.
    pub accel_pedal_pct: f32,
    /// State of charge 0..1.
    pub soc: f32,
    /// Pack voltage, V.
    pub pack_voltage_v: f32,
    /// Pack current, A, positive discharging.
    pub pack_current_a: f32,
    /// BMS largest charge current, A.
    pub max_charge_current_a: f32,
    /// BMS largest discharge current, A.
    pub max_discharge_current_a: f32,
    /// Pack temperature, °C.
    pub pack_temperature_degc: f32,
    /// Link health per message.
    pub health: InputHealth,
}

/// Inverter mode.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Mode {
    /// Switches off.
    #[default]
    Off,
    /// Motoring.
    Drive,
    /// Boost-mode regen.
    Regen,
}

/// Controller state for the status message.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum State {
    /// Before the first step.
    #[default]
    Init,
    /// Neither braking nor driving.
    Standby,
    /// Motoring.
    Drive,
    /// Braking on regen alone (front friction zero).
    Regen,
    /// Braking on regen and friction.
    Blended,
    /// Inputs stale or invalid: regen off, friction from the pedal.
    SafeState,
    /// Reserved for faults that stop the controller.
    Fault,
}

/// What the controller found wrong or is doing about it this step. The wire layout of these
/// flags (EcuStatus.FaultBits) is the message set's, not the law's: the node maps them onto the
/// DBC's named bits (`dbc::messages::EcuStatusFaultBits`), so no bit position is written here.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Faults {
    /// An input message is stale.
    pub inputs_stale: bool,
    /// An input message is invalid.
    pub inputs_invalid: bool,
    /// Front slip control active.
    pub slip_front: bool,
    /// Rear slip control active.
    pub slip_rear: bool,
    /// The BMS's charge limit is what caps regen.
    pub bms_limit: bool,
    /// The measured current does not follow the command with the duty at its limit.
    pub current_tracking: bool,
    /// A wheel speed failed its plausibility check (faster than any drive could spin the wheel
    /// up, or backwards): it was not used, and the step ran in the safe state.
    pub implausible_input: bool,
}

/// What the ECU → PLANT messages carry.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Outputs {
    /// Inverter mode.
    pub mode: Mode,
    /// Boost duty D, 0..max_duty.
    pub boost_duty: f32,
    /// Regen current the PID regulates to, A.
    pub regen_current_cmd_a: f32,
    /// Motor torque request in drive mode, N·m.
    pub drive_torque_nm: f32,
    /// Front friction torque, N·m (both wheels).
    pub friction_torque_front_nm: f32,
    /// Rear friction torque, N·m.
    pub friction_torque_rear_nm: f32,
    /// Front slip control active.
    pub slip_control_front: bool,
    /// Rear slip control active.
    pub slip_control_rear: bool,
    /// State.
    pub state: State,
    /// What is wrong, and what the law does about it.
    pub faults: Faults,
    /// Regen ratio the strategy chose (the fuzzy output for `paper`).
    pub fuzzy_ratio: f32,
    /// Regen force asked for, N.
    pub regen_force_n: f32,
    /// Strategy running.
    pub strategy: Strategy,
}

fn finite_or(x: f32, fallback: f32) -> f32 {
    if x.is_finite() { x } else { fallback }
}

fn ramp(x: f32, x0: f32, x1: f32) -> f32 {
    ((x - x0) / (x1 - x0)).clamp(0.0, 1.0)
}

/// The controller.
#[derive(Clone, Debug)]
pub struct Controller {
    p: Params,
    strategy: Strategy,
    pid: Pid,
    started: bool,
    slow_timer_s: f32,
    front_n: f32,
    rear_n: f32,
    regen_target_n: f32,
    ratio: f32,
    bms_binding: bool,
    speed_mps: f32,
    front: slip::Axle,
    rear: slip::Axle,
    holdoff_s: f32,
    pedal_brake: f32,
    pedal_accel: f32,
    tracking_s: f32,
    i_cmd_a: f32,
    /// Time since the wheel speeds were last plausible.
    implausible_s: f32,
    /// How long both axles have had their brakes released by slip control while their wheels
    /// did not spin back up: the speed estimate, not the wheels, is wrong then.
    plateau_s: f32,
}

impl Controller {
    /// A controller with a calibration and a strategy.
    pub fn new(params: Params, strategy: Strategy) -> Self {
        Self {
            p: params,
            strategy,
            pid: Pid::default(),
            started: false,
            slow_timer_s: 0.0,
            front_n: 0.0,
            rear_n: 0.0,
            regen_target_n: 0.0,
            ratio: 0.0,
            bms_binding: false,
            speed_mps: 0.0,
            front: slip::Axle::new(),
            rear: slip::Axle::new(),
            holdoff_s: 0.0,
            pedal_brake: 0.0,
            pedal_accel: 0.0,
            tracking_s: 0.0,
            i_cmd_a: 0.0,
            implausible_s: 0.0,
            plateau_s: 0.0,
        }
    }

    /// Whether a wheel speed (m/s) can be a measurement given the speed estimate: not backwards
    /// beyond the margin, and not further ahead than the wheel could have been spun up since the
    /// last plausible reading.
    fn plausible_wheel(&self, v_mps: f32) -> bool {
        let ceiling = if self.started {
            self.speed_mps
                + slip::PLAUSIBLE_WHEEL_ACCEL_MPS2 * (self.implausible_s + 0.01)
                + slip::PLAUSIBLE_WHEEL_MARGIN_MPS
        } else {
            f32::INFINITY
        };
        v_mps.is_finite() && v_mps >= -slip::PLAUSIBLE_WHEEL_MARGIN_MPS && v_mps <= ceiling
    }

    /// The calibration.
    pub fn params(&self) -> &Params {
        &self.p
    }

    /// The strategy.
    pub fn strategy(&self) -> Strategy {
        self.strategy
    }

    /// Estimated vehicle speed, m/s.
    pub fn speed_estimate_mps(&self) -> f32 {
        self.speed_mps
    }

    /// Front/rear split of a braking strength z, N.
    pub fn distribution_n(&self, z: f32) -> (f32, f32) {
        let v = &self.p.vehicle;
        let weight = v.mass_kg * v.gravity_mps2;
        let total = z * weight;
        let b = v.cg_to_rear_axle_m;
        let a = v.wheelbase_m - b;
        if z < 0.1 && self.strategy != Strategy::FrictionOnly {
            // Light braking all on the driven axle, where regen is.
            return (total, 0.0);
        }
        let front = z * weight * (b + z * v.cg_height_m) / v.wheelbase_m;
        let rear = (z * weight * (a - z * v.cg_height_m) / v.wheelbase_m).max(0.0);
        (front.min(total), rear)
    }

    fn slow_layer(&mut self, i: &Inputs, z: f32, braking: bool) {
        let (front, rear) = self.distribution_n(z);
        self.front_n = front;
        self.rear_n = rear;
        let kph = self.speed_mps * 3.6;
        let (cap, bms_binding) = limits::regen_cap_n(&self.p, i);
        let fade = ramp(kph, self.p.regen.fade_zero_kph, self.p.regen.fade_full_kph);
        let (request, ratio, capped) = if !braking {
            (0.0, 0.0, false)
        } else {
            match self.strategy {
                Strategy::FrictionOnly => (0.0, 0.0, false),
                Strategy::Paper => {
                    let ratio = match self.p.regen.ratio_override {
                        Some(r) => r.clamp(0.0, 1.0),
                        None => fuzzy::infer(front, finite_or(i.soc, 0.0), kph).ratio,
                    };
                    (ratio * front * fade, ratio, true)
                }
                Strategy::ConstantCurrent => {
                    let f = self.p.regen.constant_current_a / self.p.k1_a_per_n();
                    (f.min(front).min(self.p.motor.max_current_a / self.p.k1_a_per_n()), 0.0, false)
                }
                Strategy::LimitsOnly => {
                    let mph = kph / 1.609_344;
                    let fastsim = self.p.regen.fastsim_max_regen / (1.0 + 500.0 * libm::expf(-0.99 * (mph + 1.0)));
                    (front * fastsim, fastsim, true)
                }
            }
        };
        let target = if capped { request.min(cap) } else { request };
        self.bms_binding = capped && bms_binding && request > cap;
        self.regen_target_n = target.max(0.0);
        self.ratio = if self.strategy == Strategy::Paper {
            ratio
        } else if front > 0.0 {
            self.regen_target_n / front
        } else {
            0.0
        };
    }

    /// One control step of `dt_s` seconds: supervision, pedals, speed, demand (the slow layer
    /// every `slow_period_s`), slip protection, the regen current loop, drive, and blending.
    // Out of line (one call a step) so that a profile of the bench separates the model from the
    // bench around it (BENCHMARKS.md's overhead split), link-time optimisation or not.
    #[inline(never)]
    pub fn step(&mut self, i: &Inputs, dt_s: f32) -> Outputs {
        let dt = if dt_s.is_finite() && dt_s > 0.0 { dt_s } else { 0.0 };
        let p = self.p;
        let (health, mut faults) = self.supervise(i, dt);
        let safe = health.worst() != Health::Ok;

        // Pedals: the last valid values when the driver message is lost.
        if health.driver == Health::Ok {
            self.pedal_brake = finite_or(i.brake_pedal_pct, 0.0).clamp(0.0, 100.0);
            self.pedal_accel = finite_or(i.accel_pedal_pct, 0.0).clamp(0.0, 100.0);
        }
        let braking = self.pedal_brake > p.pedal.brake_deadband_pct;
        let (v_front, v_rear, accel) = self.estimate_speed(i, &health, braking, dt);

        // Demand.
        let z = self.pedal_brake / 100.0 * p.pedal.brake_full_decel_mps2 / p.vehicle.gravity_mps2;
        self.slow_timer_s += dt;
        if !self.started || self.slow_timer_s >= p.regen.slow_period_s - 1e-6 {
            self.slow_timer_s = 0.0;
            self.slow_layer(i, z, braking);
        }
        self.started = true;

        // Slip protection, only on inputs it can trust: in the safe state the friction brakes
        // follow the pedal on the I-curve split, as a hydraulic backup does. Modulating them on
        // wheel speeds that are stale, invalid or forged could release them (regression: random
        // frames on PlantChassis read as wheel slip, and friction went to 0 with the pedal at
        // 100 %).
        let body_decel = -accel;
        let slip_ok = braking && !safe;
        let slip_f = slip::Axle::update(&mut self.front, &p.slip, v_front, self.speed_mps, body_decel, slip_ok, dt);
        slip::Axle::update(&mut self.rear, &p.slip, v_rear, self.speed_mps, body_decel, slip_ok, dt);
        self.correct_estimate(v_front, v_rear, dt);
        if slip_f {
            self.holdoff_s = p.slip.regen_holdoff_s;
        } else {
            self.holdoff_s = (self.holdoff_s - dt).max(0.0);
        }
        faults.slip_front = self.front.active;
        faults.slip_rear = self.rear.active;

        let regen_n = if safe || self.holdoff_s > 0.0 || !braking { 0.0 } else { self.regen_target_n };
        let mut out =
            Outputs { strategy: self.strategy, fuzzy_ratio: self.ratio, regen_force_n: regen_n, ..Outputs::default() };
        let i_meas = (-finite_or(i.armature_current_a, 0.0)).max(0.0);
        self.regen_current(i, regen_n, i_meas, dt, &mut out, &mut faults);
        if !braking && !safe && self.pedal_accel > 0.0 {
            self.drive(i, &mut out);
        }
        self.blend(i_meas, braking, &mut out);
        out.faults = faults;
        out.state = if safe {
            State::SafeState
        } else if out.mode == Mode::Drive {
            State::Drive
        } else if braking
            && out.mode == Mode::Regen
            && out.friction_torque_front_nm <= 0.0
            && out.friction_torque_rear_nm <= 0.0
        {
            State::Regen
        } else if braking
            && (out.mode == Mode::Regen || out.friction_torque_front_nm > 0.0 || out.friction_torque_rear_nm > 0.0)
        {
            State::Blended
        } else {
            State::Standby
        };
        out
    }

    /// The link's health per input, with the wheel speeds' plausibility folded in; the fault
    /// bits that say so.
    fn supervise(&mut self, i: &Inputs, dt: f32) -> (InputHealth, Faults) {
        let r = self.p.vehicle.wheel_radius_m;
        let mut health = i.health;
        // Plausibility: a frame that passed its CRC by chance (or a sensor gone wild) must not
        // become a wheel speed.
        let plausible = health.chassis != Health::Ok
            || (self.plausible_wheel(i.wheel_speed_front_radps * r)
                && self.plausible_wheel(i.wheel_speed_rear_radps * r));
        if plausible {
            self.implausible_s = 0.0;
        } else {
            self.implausible_s += dt;
            health.chassis = Health::Invalid;
        }
        let worst = health.worst();
        let faults = Faults {
            inputs_stale: worst == Health::Stale,
            inputs_invalid: worst == Health::Invalid,
            implausible_input: !plausible,
            ..Faults::default()
        };
        (health, faults)
    }

    /// Wheel speeds (from the chassis message, or the motor's when it cannot be trusted), the
    /// body's acceleration, and the vehicle speed estimate: the faster wheel while braking,
    /// falling no faster than the accelerometer allows.
    fn estimate_speed(&mut self, i: &Inputs, health: &InputHealth, braking: bool, dt: f32) -> (f32, f32, f32) {
        let p = &self.p;
        let r = p.vehicle.wheel_radius_m;
        let (v_front, v_rear) = if health.chassis == Health::Ok {
            (finite_or(i.wheel_speed_front_radps, 0.0) * r, finite_or(i.wheel_speed_rear_radps, 0.0) * r)
        } else {
            let v = finite_or(i.motor_speed_rpm, 0.0) * core::f32::consts::PI / 30.0 / p.motor.gear_ratio * r;
            (v, v)
        };
        let accel = if health.chassis == Health::Ok { finite_or(i.long_accel_mps2, 0.0) } else { 0.0 };
        let measured = if braking { v_front.max(v_rear) } else { v_rear };
        let floor = self.speed_mps - (accel.abs() + 2.0) * dt;
        self.speed_mps = if self.started { measured.max(floor) } else { measured }.max(0.0);
        (v_front, v_rear, accel)
    }

    /// The reference-speed correction of an ABS: with both axles' brakes released by slip
    /// control, a wheel that slips spins back up towards the vehicle's speed within tens of
    /// milliseconds (faster than [`slip::PLATEAU_SPIN_UP_MPS2`]). Wheels that stay where they are
    /// for [`slip::PLATEAU_S`] are running at the vehicle's speed, and the estimate above them is
    /// what is wrong: it takes the faster wheel, and slip control lets go. Without this, an estimate pulled up by forged
    /// wheel speeds (a masquerade on PlantChassis) fell only as fast as the body decelerates
    /// — which is slowly, with the brakes released — and slip control kept them released for
    /// seconds after the forgery ended (issue 30: no braking for up to 5.5 s at full pedal).
    fn correct_estimate(&mut self, v_front: f32, v_rear: f32, dt: f32) {
        let released = |a: &slip::Axle| a.active && a.scale <= slip::PLATEAU_RELEASED_SCALE;
        let not_spinning_up = |a: &slip::Axle| -a.decel_mps2() < slip::PLATEAU_SPIN_UP_MPS2;
        if released(&self.front) && released(&self.rear) && not_spinning_up(&self.front) && not_spinning_up(&self.rear)
        {
            self.plateau_s += dt;
        } else {
            self.plateau_s = 0.0;
        }
        if self.plateau_s >= slip::PLATEAU_S {
            self.speed_mps = v_front.max(v_rear).max(0.0);
            self.plateau_s = 0.0;
            // The release answered an estimate error, not a slip: the brakes go back on at
            // once instead of ramping up as after a real slip.
            self.front.restore();
            self.rear.restore();
        }
    }

    /// The regen current command (slew-limited up, cut at once down) and the PID on the boost
    /// duty; raises the faults it finds (current tracking, BMS limit).
    fn regen_current(
        &mut self,
        i: &Inputs,
        regen_n: f32,
        i_meas: f32,
        dt: f32,
        out: &mut Outputs,
        faults: &mut Faults,
    ) {
        let p = self.p;
        let i_target = (regen_n * p.k1_a_per_n()).min(p.motor.max_current_a);
        let i_target = if i_target < p.regen.min_current_a { 0.0 } else { i_target };
        // Slew-limited on the way up (comfort, and no torque step for the slip detector to
        // mistake for low adhesion); cut at once on the way down (slip, safe state, release).
        let i_cmd = if i_target > self.i_cmd_a {
            i_target.min(self.i_cmd_a + p.regen.current_slew_a_per_s * dt)
        } else {
            i_target
        };
        self.i_cmd_a = i_cmd;
        if i_cmd > 0.0 {
            let omega_m = finite_or(i.motor_speed_rpm, 0.0).abs() * core::f32::consts::PI / 30.0;
            let emf = p.motor.ke_vs_per_rad * omega_m;
            let v_dc = finite_or(i.dc_link_voltage_v, 0.0).max(1.0);
            let dp = ((emf - p.motor.loop_resistance_ohm * i_cmd) / v_dc).clamp(1.0 - p.motor.max_duty, 1.0);
            let gains = pid::PidGains { out_max: p.motor.max_duty.min(p.pid.out_max), ..p.pid };
            let duty = self.pid.update(&gains, i_cmd, i_meas, 1.0 - dp, dt);
            out.mode = Mode::Regen;
            out.boost_duty = duty;
            out.regen_current_cmd_a = i_cmd;
            if duty >= gains.out_max && i_meas < 0.8 * i_cmd {
                self.tracking_s += dt;
            } else {
                self.tracking_s = 0.0;
            }
            faults.current_tracking = self.tracking_s > 0.2;
            faults.bms_limit = self.bms_binding;
        } else {
            self.pid.reset();
            self.tracking_s = 0.0;
        }
    }

    /// Drive torque from the accelerator, within the motor's power and the BMS's discharge power.
    fn drive(&self, i: &Inputs, out: &mut Outputs) {
        let m = &self.p.motor;
        let omega_m = finite_or(i.motor_speed_rpm, 0.0).abs() * core::f32::consts::PI / 30.0;
        let mut t = self.pedal_accel / 100.0 * m.max_drive_torque_nm;
        if omega_m > 1.0 {
            let p_bms = finite_or(i.pack_voltage_v, 0.0).max(0.0) * finite_or(i.max_discharge_current_a, 0.0).max(0.0);
            t = t.min(m.max_power_w / omega_m).min(p_bms / omega_m);
        }
        out.mode = Mode::Drive;
        out.drive_torque_nm = t.max(0.0);
    }

    /// Blending: friction makes up what regen actually delivers (from the measured current),
    /// scaled by each axle's slip protection.
    fn blend(&self, i_meas: f32, braking: bool, out: &mut Outputs) {
        let r = self.p.vehicle.wheel_radius_m;
        let achieved_n = if out.mode == Mode::Regen { i_meas / self.p.k1_a_per_n() } else { 0.0 };
        let (front_n, rear_n) = if braking { (self.front_n, self.rear_n) } else { (0.0, 0.0) };
        out.friction_torque_front_nm = (front_n - achieved_n).max(0.0) * self.front.scale * r;
        out.friction_torque_rear_nm = rear_n * self.rear.scale * r;
        out.slip_control_front = self.front.active;
        out.slip_control_rear = self.rear.active;
    }
}

#[cfg(test)]
mod tests;
