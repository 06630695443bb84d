//! The session protocol of message set 2.0 (docs/board-contract.md, "Sessions"), board side:
//! which state the controller is in, what a PlantSession or a PlantStep does to it, and when the
//! bench counts as lost. Sans-IO and no_std: it takes decoded facts and the host's clock, and says
//! what the node must do; the node owns the frames.

use dbc::messages::{self, PlantSession, PlantSessionCommand, PlantSessionSessionMode};

/// The session protocol this node implements (PlantSession / EcuInfo `ProtocolMajor/Minor`).
pub const PROTOCOL_VERSION: (u8, u8) = (2, 0);

/// Without a PLANT frame for this long in a lockstep session, the bench is lost (µs).
pub const BENCH_LOST_LOCKSTEP_US: u64 = 5_000_000;
/// … in a real-time session.
pub const BENCH_LOST_REALTIME_US: u64 = 1_000_000;

/// Step lengths a node of this crate runs (µs): the bench's rates 1000, 500, 250, 200, 125, 100 Hz.
pub const STEP_LENGTHS_US: [u32; 6] = [1000, 2000, 4000, 5000, 8000, 10_000];

/// Where the node is (EcuInfo.SessionState).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum SessionState {
    /// No session: power-up, and after every session.
    #[default]
    Idle,
    /// Joined a session, run state reset, waiting for its first step.
    Ready,
    /// A run is under way.
    Running,
    /// The last Start asked for something this node does not implement.
    Refused,
}

/// What a session asks of the node (a PlantSession Start, decoded).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SessionStart {
    /// Session id, 1..=255.
    pub id: u8,
    /// One control step per PlantStep (else real time on the node's own clock).
    pub lockstep: bool,
    /// The plant's step and the node's control period, µs.
    pub step_us: u32,
    /// The session protocol the plant speaks.
    pub protocol: (u8, u8),
    /// The message set the plant speaks.
    pub message_set: (u8, u8),
}

impl SessionStart {
    /// A Start for this node's own versions (the in-process builtin controller, tests).
    pub fn new(id: u8, lockstep: bool, step_us: u32) -> Self {
        Self { id, lockstep, step_us, protocol: PROTOCOL_VERSION, message_set: messages::MESSAGE_SET_VERSION }
    }

    /// Why this node cannot serve the session, if it cannot.
    pub fn refusal(&self) -> Option<Refusal> {
        if self.protocol.0 != PROTOCOL_VERSION.0 {
            Some(Refusal::Protocol)
        } else if self.message_set.0 != messages::MESSAGE_SET_VERSION.0 {
            Some(Refusal::MessageSet)
        } else if !STEP_LENGTHS_US.contains(&self.step_us) {
            Some(Refusal::StepLength)
        } else {
            None
        }
    }
}

/// Why a Start was refused.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Refusal {
    /// Another session-protocol major version.
    Protocol,
    /// Another message-set major version.
    MessageSet,
    /// A step length this node cannot run.
    StepLength,
}

/// What a PlantSession frame means, decoded.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Command {
    /// Join session.
    Start(SessionStart),
    /// The run completed.
    End(u8),
    /// The run stopped early.
    Abort(u8),
}

impl Command {
    /// From a PlantSession whose E2E check passed; `None` for a command outside the value table.
    pub fn of(m: &PlantSession) -> Option<Self> {
        let id = m.session_id_raw();
        Some(match m.command().ok()? {
            PlantSessionCommand::Start => Command::Start(SessionStart {
                id,
                lockstep: m.session_mode().ok()? == PlantSessionSessionMode::Lockstep,
                step_us: m.step_length_raw().into(),
                protocol: (m.protocol_major_raw(), m.protocol_minor_raw()),
                message_set: (m.msg_set_major_raw(), m.msg_set_minor_raw()),
            }),
            PlantSessionCommand::End => Command::End(id),
            PlantSessionCommand::Abort => Command::Abort(id),
        })
    }
}

/// What the node must do after the session machine saw something.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Action {
    /// Nothing changes.
    None,
    /// Reset every piece of run state for this session and announce Ready now.
    Join(SessionStart),
    /// Announce the refusal now.
    Refuse(Refusal),
    /// The session is over (its state stays as the run left it until the next Start).
    End,
}

/// Counters of the protocol's odd events, for the host's summary.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ProtocolCounters {
    /// Sessions joined.
    pub sessions: u64,
    /// Starts refused.
    pub refused: u64,
    /// Sessions ended because the bench went silent.
    pub bench_lost: u64,
    /// PlantStep ticks not run because their counter repeated (double reception).
    pub repeated_steps: u64,
    /// PlantStep ticks not run because their step was not the next one.
    pub out_of_sequence_steps: u64,
    /// PlantStep ticks outside a lockstep session (ignored).
    pub steps_outside_session: u64,
}

/// The session machine.
#[derive(Clone, Copy, Debug, Default)]
pub struct Session {
    state: SessionState,
    /// The session joined, refused or last run; 0 before the first.
    echo: u8,
    current: Option<SessionStart>,
    /// The step the next PlantStep must carry.
    next_step: u32,
    /// The last PlantStep's alive counter (a repeat is a double reception).
    last_tick_counter: Option<u8>,
    /// Host time of the last PLANT frame while in a session.
    last_plant_us: u64,
    counters: ProtocolCounters,
}

impl Session {
    /// The state.
    pub fn state(&self) -> SessionState {
        self.state
    }

    /// EcuInfo.SessionEcho.
    pub fn echo(&self) -> u8 {
        self.echo
    }

    /// The session under way or waiting for its first step.
    pub fn current(&self) -> Option<SessionStart> {
        self.current.filter(|_| matches!(self.state, SessionState::Ready | SessionState::Running))
    }

    /// Counters.
    pub fn counters(&self) -> ProtocolCounters {
        self.counters
    }

    /// A PlantSession command at host time `now_us`.
    pub fn on_command(&mut self, now_us: u64, c: Command) -> Action {
        match c {
            Command::Start(s) => {
                let same = self.current().is_some_and(|cur| cur.id == s.id);
                if same {
                    // The bench repeats its Start until it hears Ready: a repeat is not a new
                    // session, but it is the bench, alive.
                    self.last_plant_us = now_us;
                    return Action::None;
                }
                self.echo = s.id;
                if let Some(why) = s.refusal() {
                    self.state = SessionState::Refused;
                    self.current = None;
                    self.counters.refused += 1;
                    return Action::Refuse(why);
                }
                self.state = SessionState::Ready;
                self.current = Some(s);
                self.next_step = 0;
                self.last_tick_counter = None;
                self.last_plant_us = now_us;
                self.counters.sessions += 1;
                Action::Join(s)
            }
            Command::End(id) | Command::Abort(id) => {
                if self.current().is_some_and(|cur| cur.id == id) {
                    self.finish()
                } else {
                    Action::None
                }
            }
        }
    }

    fn finish(&mut self) -> Action {
        self.state = SessionState::Idle;
        self.current = None;
        Action::End
    }

    /// Any other PLANT frame at host time `now_us` (it keeps the bench alive). In a real-time
    /// session the first one starts the run; returns whether it did.
    pub fn on_plant_frame(&mut self, now_us: u64) -> bool {
        if self.current().is_none() {
            return false;
        }
        self.last_plant_us = now_us;
        if self.state == SessionState::Ready && self.current.is_some_and(|c| !c.lockstep) {
            self.state = SessionState::Running;
            return true;
        }
        false
    }

    /// A PlantStep with `step`, its alive `counter` and `last` flag, whose E2E check passed:
    /// whether to run that step.
    pub fn on_tick(&mut self, step: u32, counter: u8) -> bool {
        let Some(cur) = self.current() else {
            self.counters.steps_outside_session += 1;
            return false;
        };
        if !cur.lockstep {
            self.counters.steps_outside_session += 1;
            return false;
        }
        if self.last_tick_counter == Some(counter) {
            self.counters.repeated_steps += 1;
            return false;
        }
        self.last_tick_counter = Some(counter);
        if step != self.next_step {
            self.counters.out_of_sequence_steps += 1;
            return false;
        }
        self.state = SessionState::Running;
        self.next_step = step.wrapping_add(1);
        true
    }

    /// The step that carried LastStep was answered, or the plant reports its run Finished or
    /// Aborted.
    pub fn on_run_over(&mut self) -> Action {
        if self.current().is_some() { self.finish() } else { Action::None }
    }

    /// When the bench will count as lost if nothing arrives before (host µs), in a session.
    pub fn lost_at_us(&self) -> Option<u64> {
        let cur = self.current()?;
        let limit = if cur.lockstep { BENCH_LOST_LOCKSTEP_US } else { BENCH_LOST_REALTIME_US };
        Some(self.last_plant_us.saturating_add(limit).saturating_add(1))
    }

    /// Host time `now_us` passes: the bench is lost after a silence longer than the mode allows.
    pub fn poll(&mut self, now_us: u64) -> Action {
        let Some(cur) = self.current() else { return Action::None };
        let limit = if cur.lockstep { BENCH_LOST_LOCKSTEP_US } else { BENCH_LOST_REALTIME_US };
        if now_us.saturating_sub(self.last_plant_us) > limit {
            self.counters.bench_lost += 1;
            return self.finish();
        }
        Action::None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn start(id: u8, lockstep: bool) -> Command {
        Command::Start(SessionStart::new(id, lockstep, 1000))
    }

    #[test]
    fn a_session_runs_from_start_through_its_steps_to_idle() {
        let mut s = Session::default();
        assert_eq!(s.state(), SessionState::Idle);
        assert!(matches!(s.on_command(0, start(1, true)), Action::Join(_)));
        assert_eq!((s.state(), s.echo()), (SessionState::Ready, 1));
        assert_eq!(s.on_command(10, start(1, true)), Action::None, "a repeated Start is ignored");
        assert!(!s.on_tick(1, 0), "the first step is 0");
        assert!(s.on_tick(0, 1));
        assert_eq!(s.state(), SessionState::Running);
        assert!(!s.on_tick(0, 1), "a double reception is not run again");
        assert!(s.on_tick(1, 2));
        assert!(!s.on_tick(5, 3), "a gap is not run");
        assert_eq!(s.on_run_over(), Action::End);
        assert_eq!((s.state(), s.echo()), (SessionState::Idle, 1));
        let c = s.counters();
        assert_eq!((c.sessions, c.repeated_steps, c.out_of_sequence_steps), (1, 1, 2));
    }

    #[test]
    fn a_start_it_cannot_serve_is_refused_and_says_why() {
        let mut s = Session::default();
        let mut old = SessionStart::new(3, true, 1000);
        old.protocol = (1, 0);
        assert_eq!(s.on_command(0, Command::Start(old)), Action::Refuse(Refusal::Protocol));
        assert_eq!((s.state(), s.echo()), (SessionState::Refused, 3));
        let odd = SessionStart::new(4, true, 3000);
        assert_eq!(s.on_command(0, Command::Start(odd)), Action::Refuse(Refusal::StepLength));
        assert!(matches!(s.on_command(0, start(5, true)), Action::Join(_)), "the next Start is tried again");
    }

    #[test]
    fn a_silent_bench_ends_the_session_after_the_modes_limit() {
        let mut s = Session::default();
        s.on_command(0, start(1, false));
        assert!(s.on_plant_frame(100), "the first measurement starts a real-time run");
        assert_eq!(s.poll(100 + BENCH_LOST_REALTIME_US), Action::None, "exactly the limit is not yet lost");
        assert_eq!(s.poll(101 + BENCH_LOST_REALTIME_US), Action::End);
        assert_eq!(s.counters().bench_lost, 1);
        s.on_command(0, start(2, true));
        s.on_tick(0, 0);
        assert_eq!(s.poll(BENCH_LOST_REALTIME_US * 2), Action::None, "lockstep waits longer");
        assert_eq!(s.poll(BENCH_LOST_LOCKSTEP_US + 1), Action::End);
    }

    #[test]
    fn end_and_abort_of_another_session_are_ignored_and_a_new_start_replaces_the_old() {
        let mut s = Session::default();
        s.on_command(0, start(1, true));
        assert_eq!(s.on_command(0, Command::End(9)), Action::None);
        assert!(matches!(s.on_command(0, start(2, true)), Action::Join(_)), "the bench restarted");
        assert_eq!(s.on_command(0, Command::Abort(2)), Action::End);
        assert!(!s.on_tick(0, 0), "no session, no step");
        assert_eq!(s.counters().steps_outside_session, 1);
    }
}
