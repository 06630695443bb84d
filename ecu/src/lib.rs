//! The controller as a CAN node, sans-IO: frames and the host's clock in, frames out.
//!
//! This is the ECU side's adapter, the one place that maps the controller's quantities onto the
//! DBC's signals, and the template for wrapping other firmware logic: decode PLANT → ECU frames
//! through the supervisor (a failed frame never updates the inputs), run the controller, and encode
//! ECU → PLANT frames on their cycle times with counter and CRC.
//!
//! A node serves run after run without a reset: every run is a session (message set 2.0,
//! docs/board-contract.md "Sessions"; the state machine is [`session`]). Outside a session it
//! sends an `EcuInfo` heartbeat every 20 ms; a `PlantSession` Start resets every piece of run state
//! (supervision, the controller, the alive counters, the step bookkeeping) and the node answers
//! Ready; the run then goes
//! - **lockstep**: one control step per `PlantStep` tick, answered with the slow frames on their
//!   step multiples and `EcuFast` last (StepEcho = the step's low byte); a repeated or
//!   out-of-sequence tick is not run;
//! - **real time**: from the first plant measurement, a control step every step length of the
//!   host's clock, sent on the DBC's cycle times.
//!
//! A host does two things, whatever its transport: [`EcuNode::receive`] for every frame it
//! receives, and [`EcuNode::poll`] whenever [`EcuNode::next_poll_us`] has passed; both return the
//! frames to send at once. `regen-ecu`, the in-process node of the bench and the firmware all
//! do exactly that.
//!
//! `no_std` and no allocation: this crate and what it links (the codec, the controller, the link
//! crate without its `std` feature) are the whole of what a controller board runs. Arithmetic on
//! signals is single precision (the codec's `_f32` accessors): a Cortex-M4F has no double FPU.
#![no_std]
#![deny(missing_docs)]

pub mod session;

use controller::{Controller, Health, Inputs, Mode, Outputs, Params, State, Strategy};
use dbc::e2e;
use dbc::messages::{
    self, EcuBrake, EcuFast, EcuFastMode, EcuInfo, EcuInfoCanBusState, EcuInfoSessionState, EcuStatus,
    EcuStatusCanBusState, EcuStatusControllerState, EcuStatusFaultBits, EcuStatusStrategy, PlantBattery, PlantBms,
    PlantChassis, PlantDriver, PlantFast, PlantSession, PlantStatus, PlantStatusRunState, PlantStep,
};
use dbc::spec::{MessageSpec, SendType};
pub use firmware_link::frame::Frame;
use firmware_link::publish::Publisher;
use firmware_link::supervision::{ErrorCounters, SlotId, Supervisor, SupervisorConfig, Validity};
use session::{Action, Command, Refusal, Session};
pub use session::{ProtocolCounters, SessionStart, SessionState};

/// Default control period of the node, µs (the EcuFast cycle time).
pub const STEP_US: u64 = EcuFast::CYCLE_TIME_MS as u64 * 1000;

/// EcuInfo's period outside a session, µs.
pub const INFO_PERIOD_US: u64 = EcuInfo::CYCLE_TIME_MS as u64 * 1000;

/// Frames one call can produce: EcuBrake, EcuStatus and EcuFast of a step, or an EcuInfo.
pub const MAX_FRAMES: usize = 4;

/// The frames to send, in order, from one call (no allocation: a board runs this).
#[derive(Clone, Copy, Debug, Default)]
pub struct StepFrames {
    buf: [Option<Frame>; MAX_FRAMES],
    len: usize,
}

impl StepFrames {
    /// Appends a frame; `Err` with the frame when full (the node counts it, see
    /// [`EcuNode::dropped_frames`]: it never happens with the node's own schedule).
    pub fn push(&mut self, f: Frame) -> Result<(), Frame> {
        if self.len >= MAX_FRAMES {
            return Err(f);
        }
        self.buf[self.len] = Some(f);
        self.len += 1;
        Ok(())
    }

    /// The frames in send order.
    pub fn iter(&self) -> impl Iterator<Item = &Frame> {
        self.buf[..self.len].iter().flatten()
    }

    /// How many.
    pub fn len(&self) -> usize {
        self.len
    }

    /// None at all.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }
}

/// The node's own CAN controller, as its host reads it (EcuStatus.CanBusState, EcuInfo's error
/// counters). A host that cannot read them leaves the default (error-active, 0, 0).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct BusHealth {
    /// Error state.
    pub state: CanState,
    /// Transmit error counter, saturated at 255.
    pub tec: u8,
    /// Receive error counter, saturated at 255.
    pub rec: u8,
}

/// A CAN controller's error state.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum CanState {
    /// Both counters below 96.
    #[default]
    ErrorActive,
    /// A counter at 96 or more.
    ErrorWarning,
    /// A counter at 128 or more.
    ErrorPassive,
    /// Off the bus (recovering).
    BusOff,
}

impl CanState {
    /// From the error counters, as ISO 11898 and Linux classify them.
    pub fn of_counters(tec: u16, rec: u16) -> Self {
        let worst = tec.max(rec);
        if tec > 255 {
            CanState::BusOff
        } else if worst >= 128 {
            CanState::ErrorPassive
        } else if worst >= 96 {
            CanState::ErrorWarning
        } else {
            CanState::ErrorActive
        }
    }
}

fn health(v: Validity) -> Health {
    match v {
        Validity::Valid => Health::Ok,
        Validity::Invalid => Health::Invalid,
        Validity::NeverReceived | Validity::Timeout => Health::Stale,
    }
}

/// Run state: everything a session start resets.
#[derive(Clone, Debug)]
struct Run {
    controller: Controller,
    supervisor: Supervisor,
    inputs: Inputs,
    fast: Publisher,
    brake: Publisher,
    status: Publisher,
    steps: u64,
    version_mismatch: bool,
    last_outputs: Outputs,
    step_us: u64,
    /// Lockstep: the simulated time frames received now belong to (step k's inputs arrive
    /// after tick k − 1 and are stamped k × step). Real time: the host time of the next step.
    next_step_us: u64,
    /// Real time: the host time the run started at (the supervisor's clock counts from it).
    t0_us: u64,
}

/// The ECU node.
#[derive(Clone, Debug)]
pub struct EcuNode {
    params: Params,
    strategy: Strategy,
    cfg: SupervisorConfig,
    /// PlantFast, PlantChassis, PlantDriver, PlantBattery, PlantBms in the supervisor, looked up
    /// once: their validity is the controller's input health every step.
    health_slots: [Option<SlotId>; 5],
    run: Run,
    session: Session,
    info: Publisher,
    next_info_us: u64,
    bus: BusHealth,
    encode_errors: u64,
    dropped_frames: u64,
}

/// What the plant sends cyclically, in a fixed table: the messages a node supervises (PlantStep
/// and PlantSession are events, checked frame by frame).
fn supervised() -> ([&'static MessageSpec; messages::MESSAGE_COUNT], usize) {
    let mut table: [&'static MessageSpec; messages::MESSAGE_COUNT] = [&PlantFast::SPEC; messages::MESSAGE_COUNT];
    let mut n = 0;
    for (slot, m) in
        table.iter_mut().zip(messages::Node::Plant.transmits().iter().filter(|m| m.send_type == SendType::Cyclic))
    {
        *slot = m;
        n += 1;
    }
    (table, n)
}

impl EcuNode {
    /// A node running `strategy` with the default calibration.
    pub fn new(strategy: Strategy) -> Self {
        Self::with_params(Params::default(), strategy, SupervisorConfig::default())
    }

    /// A node with a calibration and a supervisor configuration.
    pub fn with_params(params: Params, strategy: Strategy, cfg: SupervisorConfig) -> Self {
        let (table, n) = supervised();
        let supervisor = Supervisor::new(&table[..n], cfg);
        let health_slots = [PlantFast::ID, PlantChassis::ID, PlantDriver::ID, PlantBattery::ID, PlantBms::ID]
            .map(|id| supervisor.slot_id(id));
        Self {
            params,
            strategy,
            cfg,
            health_slots,
            run: Run {
                controller: Controller::new(params, strategy),
                supervisor,
                inputs: Inputs::default(),
                fast: Publisher::of(&EcuFast::SPEC),
                brake: Publisher::of(&EcuBrake::SPEC),
                status: Publisher::of(&EcuStatus::SPEC),
                steps: 0,
                version_mismatch: false,
                last_outputs: Outputs::default(),
                step_us: STEP_US,
                next_step_us: 0,
                t0_us: 0,
            },
            session: Session::default(),
            info: Publisher::of(&EcuInfo::SPEC),
            next_info_us: 0,
            bus: BusHealth::default(),
            encode_errors: 0,
            dropped_frames: 0,
        }
    }

    /// Every piece of run state as at power-up, for session `s`.
    fn reset(&mut self, s: &SessionStart) {
        let (table, n) = supervised();
        self.run = Run {
            controller: Controller::new(self.params, self.strategy),
            supervisor: Supervisor::new(&table[..n], self.cfg),
            inputs: Inputs::default(),
            fast: Publisher::of(&EcuFast::SPEC),
            brake: Publisher::of(&EcuBrake::SPEC),
            status: Publisher::of(&EcuStatus::SPEC),
            steps: 0,
            version_mismatch: false,
            last_outputs: Outputs::default(),
            step_us: u64::from(s.step_us).max(1),
            next_step_us: 0,
            t0_us: 0,
        };
    }

    /// The control period of the current (or last) session, µs.
    pub fn step_us(&self) -> u64 {
        self.run.step_us
    }

    /// The session state.
    pub fn session_state(&self) -> SessionState {
        self.session.state()
    }

    /// The session joined, refused or last run (EcuInfo.SessionEcho); 0 before the first.
    pub fn session_echo(&self) -> u8 {
        self.session.echo()
    }

    /// The protocol's odd events so far (every session).
    pub fn protocol_counters(&self) -> ProtocolCounters {
        self.session.counters()
    }

    /// Receive-supervision counters of the current (or last) session.
    pub fn link_counters(&self) -> ErrorCounters {
        self.run.supervisor.totals()
    }

    /// Outputs of the last step.
    pub fn last_outputs(&self) -> &Outputs {
        &self.run.last_outputs
    }

    /// Control steps run in the current (or last) session.
    pub fn steps(&self) -> u64 {
        self.run.steps
    }

    /// Commands that did not fit the DBC ranges and were saturated (a controller bug if non-zero).
    pub fn encode_errors(&self) -> u64 {
        self.encode_errors
    }

    /// Frames that did not fit one call's list (never with the node's own schedule; counted so a
    /// change that broke that could not hide).
    pub fn dropped_frames(&self) -> u64 {
        self.dropped_frames
    }

    /// The host's reading of its CAN controller, reported in EcuStatus and EcuInfo.
    pub fn set_bus_health(&mut self, h: BusHealth) {
        self.bus = h;
    }

    /// When [`Self::poll`] next has work (host µs): a heartbeat outside a session, a real-time
    /// step, or the bench-lost check.
    pub fn next_poll_us(&self) -> u64 {
        let lost = self.session.lost_at_us().unwrap_or(u64::MAX);
        match (self.session.state(), self.session.current()) {
            (SessionState::Running, Some(s)) if !s.lockstep => self.run.next_step_us.min(lost),
            (SessionState::Running, _) => lost,
            (SessionState::Ready, _) => self.next_info_us.min(lost),
            _ => self.next_info_us,
        }
    }

    /// Joins session `s` directly, without a PlantSession frame (the bench's in-process node):
    /// the same reset as a Start received on the bus. Returns the EcuInfo a board would send.
    pub fn start_session(&mut self, s: SessionStart) -> StepFrames {
        let mut out = StepFrames::default();
        let a = self.session_command(0, Command::Start(s));
        self.act(0, a, &mut out);
        out
    }

    fn session_command(&mut self, now_us: u64, c: Command) -> Action {
        self.session.on_command(now_us, c)
    }

    fn push(&mut self, out: &mut StepFrames, f: Frame) {
        if out.push(f).is_err() {
            self.dropped_frames += 1;
        }
    }

    /// Carries out what the session machine decided.
    fn act(&mut self, now_us: u64, a: Action, out: &mut StepFrames) {
        match a {
            Action::None => {}
            Action::Join(s) => {
                self.reset(&s);
                let f = self.info_frame(None);
                self.push(out, f);
                self.next_info_us = now_us + INFO_PERIOD_US;
            }
            Action::Refuse(why) => {
                let f = self.info_frame(Some(why));
                self.push(out, f);
                self.next_info_us = now_us + INFO_PERIOD_US;
            }
            Action::End => {
                // Back to Idle: the first heartbeat goes now.
                let f = self.info_frame(None);
                self.push(out, f);
                self.next_info_us = now_us + INFO_PERIOD_US;
            }
        }
    }

    /// Takes one received frame at host time `now_us` (the host's monotonic clock, µs; any
    /// epoch). Returns the frames to send now: a lockstep step's answer, or the EcuInfo that
    /// answers a PlantSession.
    pub fn receive(&mut self, now_us: u64, frame: &Frame) -> StepFrames {
        let mut out = StepFrames::default();
        let (id, data) = (frame.id(), frame.data());
        if id == PlantSession::ID {
            if let Ok(m) = PlantSession::from_bytes(data)
                && matches!(m.check_e2e(), e2e::E2eCheck::Ok { .. })
                && let Some(c) = Command::of(&m)
            {
                let a = self.session_command(now_us, c);
                self.act(now_us, a, &mut out);
            }
            return out;
        }
        if id == PlantStep::ID {
            let Ok(m) = PlantStep::from_bytes(data) else { return out };
            let e2e::E2eCheck::Ok { counter } = m.check_e2e() else { return out };
            self.session.on_plant_frame(now_us);
            let k = m.step_raw();
            if self.session.on_tick(k, counter) {
                self.lockstep_step(k, &mut out);
                if m.last_step() {
                    let a = self.session.on_run_over();
                    // The answer is out; the Idle heartbeat follows on the next poll.
                    if a == Action::End {
                        self.next_info_us = now_us + INFO_PERIOD_US;
                    }
                }
            }
            return out;
        }
        if self.session.current().is_none() {
            return out; // outside a session the plant's frames update nothing
        }
        if messages::Node::Plant.transmits().iter().any(|m| m.id == id) && self.session.on_plant_frame(now_us) {
            // A real-time run starts with the first measurement: its clock counts from here.
            self.run.t0_us = now_us;
            self.run.next_step_us = now_us;
        }
        let stamp = match self.session.current() {
            Some(s) if s.lockstep => self.run.next_step_us,
            _ => now_us.saturating_sub(self.run.t0_us),
        };
        if !self.run.supervisor.on_frame(stamp, id, data).usable() {
            return out;
        }
        self.decode(id, data, now_us, &mut out);
        out
    }

    fn decode(&mut self, id: firmware_link::frame::Id, data: &[u8], now_us: u64, out: &mut StepFrames) {
        let i = &mut self.run.inputs;
        match id {
            PlantFast::ID => {
                if let Ok(m) = PlantFast::from_bytes(data) {
                    i.motor_speed_rpm = m.motor_speed_rpm_f32();
                    i.armature_current_a = m.armature_current_a_f32();
                    i.dc_link_voltage_v = m.dc_link_voltage_v_f32();
                    i.back_emf_v = m.back_emf_v_f32();
                }
            }
            PlantChassis::ID => {
                if let Ok(m) = PlantChassis::from_bytes(data) {
                    i.wheel_speed_front_radps = m.wheel_speed_front_radps_f32();
                    i.wheel_speed_rear_radps = m.wheel_speed_rear_radps_f32();
                    i.long_accel_mps2 = m.long_accel_mps2_f32();
                }
            }
            PlantDriver::ID => {
                if let Ok(m) = PlantDriver::from_bytes(data) {
                    i.brake_pedal_pct = m.brake_pedal_pct_f32();
                    i.accel_pedal_pct = m.accel_pedal_pct_f32();
                }
            }
            PlantBattery::ID => {
                if let Ok(m) = PlantBattery::from_bytes(data) {
                    i.soc = m.soc_f32();
                    i.pack_voltage_v = m.pack_voltage_v_f32();
                    i.pack_current_a = m.pack_current_a_f32();
                }
            }
            PlantBms::ID => {
                if let Ok(m) = PlantBms::from_bytes(data) {
                    i.max_charge_current_a = m.max_charge_current_a_f32();
                    i.max_discharge_current_a = m.max_discharge_current_a_f32();
                    i.pack_temperature_degc = m.pack_temperature_degc_f32();
                }
            }
            PlantStatus::ID => {
                if let Ok(m) = PlantStatus::from_bytes(data) {
                    // A minor version only adds signals in bits every older reader ignores
                    // (docs/board-contract.md), so only the major version must match.
                    self.run.version_mismatch = m.msg_set_major_raw() != messages::MESSAGE_SET_VERSION.0;
                    let lockstep = self.session.current().is_some_and(|s| s.lockstep);
                    // In lockstep the tick carrying LastStep ends the run (its answer is still
                    // due); in real time the plant's Finished does. Aborted ends either.
                    let over = match m.run_state() {
                        Ok(PlantStatusRunState::Aborted) => true,
                        Ok(PlantStatusRunState::Finished) => !lockstep,
                        _ => false,
                    };
                    if over {
                        let a = self.session.on_run_over();
                        self.act(now_us, a, out);
                    }
                }
            }
            _ => {}
        }
    }

    /// Whatever is due at host time `now_us`: outside a session the EcuInfo heartbeat; in a
    /// real-time session the control step; in any session the bench-lost check. Call it at least
    /// as often as [`Self::next_poll_us`] asks.
    pub fn poll(&mut self, now_us: u64) -> StepFrames {
        let mut out = StepFrames::default();
        let a = self.session.poll(now_us);
        self.act(now_us, a, &mut out);
        match self.session.current() {
            Some(s) if self.session.state() == SessionState::Running && !s.lockstep => {
                if now_us >= self.run.next_step_us {
                    // One step per period on the original grid; missed periods are skipped, not
                    // caught up in a burst.
                    let step = self.run.steps;
                    let t = now_us.saturating_sub(self.run.t0_us);
                    let o = self.control(t);
                    self.emit(&o, step, 0, &mut out);
                    let period = self.run.step_us;
                    let mut next = self.run.next_step_us + period;
                    if next <= now_us {
                        next += (now_us - next) / period * period + period;
                    }
                    self.run.next_step_us = next;
                }
            }
            Some(_) if self.session.state() == SessionState::Running => {}
            _ => {
                if now_us >= self.next_info_us && out.is_empty() {
                    let f = self.info_frame(None);
                    self.push(&mut out, f);
                    let mut next = self.next_info_us + INFO_PERIOD_US;
                    if next <= now_us {
                        next = now_us + INFO_PERIOD_US;
                    }
                    self.next_info_us = next;
                }
            }
        }
        out
    }

    /// One control step at run time `t_us` (simulated in lockstep, since the run's start in real
    /// time).
    fn control(&mut self, t_us: u64) -> Outputs {
        let r = &mut self.run;
        r.supervisor.poll(t_us);
        let [motor, chassis, driver, battery, bms] = self.health_slots.map(|i| health(r.supervisor.validity_at(i)));
        r.inputs.health = controller::InputHealth { motor, chassis, driver, battery, bms };
        let out = r.controller.step(&r.inputs, r.step_us as f32 * 1e-6);
        r.steps += 1;
        r.last_outputs = out;
        out
    }

    /// Lockstep: the controller's step `k` (simulated time k × the step), with EcuFast last.
    fn lockstep_step(&mut self, k: u32, out: &mut StepFrames) {
        self.run.next_step_us = (u64::from(k) + 1) * self.run.step_us;
        let o = self.control(u64::from(k) * self.run.step_us);
        self.emit(&o, u64::from(k), (k & 0xFF) as u8, out);
    }

    /// The step's frames: EcuBrake every ⌊10 ms / step⌋ steps, EcuStatus every ⌊20 ms / step⌋
    /// (at least every step), EcuFast always and last.
    fn emit(&mut self, o: &Outputs, step: u64, echo: u8, out: &mut StepFrames) {
        let brake_every = (u64::from(EcuBrake::CYCLE_TIME_MS) * 1000 / self.run.step_us).max(1);
        let status_every = (u64::from(EcuStatus::CYCLE_TIME_MS) * 1000 / self.run.step_us).max(1);
        if step.is_multiple_of(brake_every) {
            let f = self.brake_frame(o);
            self.push(out, f);
        }
        if step.is_multiple_of(status_every) {
            let f = self.status_frame(o);
            self.push(out, f);
        }
        let f = self.fast_frame(o, echo);
        self.push(out, f);
    }

    fn fast_frame(&mut self, o: &Outputs, echo: u8) -> Frame {
        let mut m = EcuFast::new();
        m.set_mode(match o.mode {
            Mode::Off => EcuFastMode::Off,
            Mode::Drive => EcuFastMode::Drive,
            Mode::Regen => EcuFastMode::Regen,
        });
        let mut bad = 0;
        bad += u64::from(m.set_boost_duty_f32_saturating(o.boost_duty).is_err());
        bad += u64::from(m.set_regen_current_cmd_a_f32_saturating(o.regen_current_cmd_a).is_err());
        bad += u64::from(m.set_drive_torque_req_nm_f32_saturating(o.drive_torque_nm).is_err());
        let _ = m.set_step_echo_raw(echo);
        self.encode_errors += bad;
        self.run.fast.frame(m)
    }

    fn brake_frame(&mut self, o: &Outputs) -> Frame {
        let mut m = EcuBrake::new();
        m.set_slip_ctrl_front(o.slip_control_front).set_slip_ctrl_rear(o.slip_control_rear);
        let mut bad = 0;
        bad += u64::from(m.set_friction_torque_front_nm_f32_saturating(o.friction_torque_front_nm).is_err());
        bad += u64::from(m.set_friction_torque_rear_nm_f32_saturating(o.friction_torque_rear_nm).is_err());
        self.encode_errors += bad;
        self.run.brake.frame(m)
    }

    fn status_frame(&mut self, o: &Outputs) -> Frame {
        let mut m = EcuStatus::new();
        m.set_controller_state(match o.state {
            State::Init => EcuStatusControllerState::Init,
            State::Standby => EcuStatusControllerState::Standby,
            State::Drive => EcuStatusControllerState::Drive,
            State::Regen => EcuStatusControllerState::Regen,
            State::Blended => EcuStatusControllerState::Blended,
            State::SafeState => EcuStatusControllerState::SafeState,
            State::Fault => EcuStatusControllerState::Fault,
        });
        m.set_strategy(match o.strategy {
            Strategy::Paper => EcuStatusStrategy::Paper,
            Strategy::FrictionOnly => EcuStatusStrategy::FrictionOnly,
            Strategy::ConstantCurrent => EcuStatusStrategy::ConstantCurrent,
            Strategy::LimitsOnly => EcuStatusStrategy::LimitsOnly,
        });
        let f = o.faults;
        type B = EcuStatusFaultBits;
        let bits = B::EMPTY
            .with(B::INPUTS_STALE, f.inputs_stale)
            .with(B::INPUTS_INVALID, f.inputs_invalid)
            .with(B::SLIP_FRONT, f.slip_front)
            .with(B::SLIP_REAR, f.slip_rear)
            .with(B::BMS_LIMIT, f.bms_limit)
            .with(B::CURRENT_TRACKING, f.current_tracking)
            .with(B::VERSION_MISMATCH, self.run.version_mismatch)
            .with(B::IMPLAUSIBLE_INPUT, f.implausible_input);
        m.set_fault_bits_named(bits);
        m.set_can_bus_state(match self.bus.state {
            CanState::ErrorActive => EcuStatusCanBusState::ErrorActive,
            CanState::ErrorWarning => EcuStatusCanBusState::ErrorWarning,
            CanState::ErrorPassive => EcuStatusCanBusState::ErrorPassive,
            CanState::BusOff => EcuStatusCanBusState::BusOff,
        });
        let _ = m.set_msg_set_major_raw(messages::MESSAGE_SET_VERSION.0);
        let mut bad = 0;
        bad += u64::from(m.set_fuzzy_ratio_f32_saturating(o.fuzzy_ratio).is_err());
        bad += u64::from(m.set_regen_force_n_f32_saturating(o.regen_force_n).is_err());
        self.encode_errors += bad;
        self.run.status.frame(m)
    }

    /// EcuInfo as the node is now (`refused`: the reason of a refusal just made; EcuInfo says
    /// only that it refused, with its versions, which is what the bench reports).
    fn info_frame(&mut self, refused: Option<Refusal>) -> Frame {
        let mut m = EcuInfo::new();
        let state = match (refused, self.session.state()) {
            (Some(_), _) | (None, SessionState::Refused) => EcuInfoSessionState::Refused,
            (None, SessionState::Ready) => EcuInfoSessionState::Ready,
            (None, SessionState::Running) => EcuInfoSessionState::Running,
            (None, SessionState::Idle) => EcuInfoSessionState::Idle,
        };
        m.set_session_state(state);
        m.set_can_bus_state(match self.bus.state {
            CanState::ErrorActive => EcuInfoCanBusState::ErrorActive,
            CanState::ErrorWarning => EcuInfoCanBusState::ErrorWarning,
            CanState::ErrorPassive => EcuInfoCanBusState::ErrorPassive,
            CanState::BusOff => EcuInfoCanBusState::BusOff,
        });
        let _ = m.set_session_echo_raw(self.session.echo());
        let _ = m.set_protocol_major_raw(session::PROTOCOL_VERSION.0);
        let _ = m.set_protocol_minor_raw(session::PROTOCOL_VERSION.1);
        let _ = m.set_msg_set_major_raw(messages::MESSAGE_SET_VERSION.0);
        let _ = m.set_msg_set_minor_raw(messages::MESSAGE_SET_VERSION.1);
        let _ = m.set_tx_error_count_raw(self.bus.tec);
        let _ = m.set_rx_error_count_raw(self.bus.rec);
        self.info.frame(m)
    }
}
