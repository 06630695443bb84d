//! The reference controller as STM32F4 firmware: the `ecu` crate's node — the same code as
//! `regen-ecu` and the bench's builtin controller — on a board's CAN port.
//!
//! The loop does what every host of the node does (ecu's crate docs): every received frame goes
//! to [`EcuNode::receive`], and [`EcuNode::poll`] runs whenever [`EcuNode::next_poll_us`] has
//! passed; both return frames to send at once. The node decides the rest from the session the
//! bench starts: EcuInfo every 20 ms while idle, one control step per PlantStep in a lockstep
//! session (EcuFast last), a step every step length of the board's clock in a real-time one.
//! Nothing allocates and nothing waits: a frame the bus does not take is queued or replaced
//! (`board_logic::tx`), a malformed frame is counted by the node's supervisor and changes nothing.
//!
//! Resource figures go to the board's report channel when a session ends (and, on the NUCLEO,
//! every second): the session's control steps, the largest and mean cost of one in the board
//! clock's cycles (`Clock::unit`: SysTick under QEMU's `-icount`, a count of instructions × 0.168;
//! the DWT cycle counter on the NUCLEO, the silicon's cycles), and the stack's high-water mark
//! (the stack is painted at boot). A step's cost covers decoding and supervising the frames that
//! are its inputs, the controller, and encoding its frames.
#![no_std]
#![no_main]

mod board;
mod clock;
#[cfg(feature = "profile")]
mod profile;
mod stack;

use core::fmt::Write as _;

use cortex_m_rt::entry;
use ecu::{EcuNode, SessionState, StepFrames};

use board::Board;
use heapless_line::Line;

/// The status report's period (µs), 0 for none: the NUCLEO prints its step cost every second; the
/// emulated board reports per session only (its report is a file the PIL check reads).
#[cfg(feature = "nucleo-f446re")]
const STATUS_PERIOD_US: u64 = 1_000_000;
#[cfg(feature = "qemu")]
const STATUS_PERIOD_US: u64 = 0;

/// Cost of the control steps of one session, in the clock's cycles.
#[derive(Clone, Copy, Default)]
struct StepCost {
    steps: u64,
    total: u64,
    max: u64,
    /// Cycles spent on frames since the last step: the next step's inputs.
    pending: u64,
}

impl StepCost {
    /// One call into the node took `cycles`; `stepped` when it ran a control step.
    fn account(&mut self, cycles: u64, stepped: bool) {
        self.pending += cycles;
        if stepped {
            self.steps += 1;
            self.total += self.pending;
            self.max = self.max.max(self.pending);
            self.pending = 0;
        }
    }

    fn mean(&self) -> u64 {
        self.total.checked_div(self.steps).unwrap_or(0)
    }
}

/// The loop's state beside the node.
struct Host {
    cost: StepCost,
    state: SessionState,
    unit: &'static str,
}

impl Host {
    /// After every call into the node: a session that ended is reported; one that begins starts
    /// its figures afresh (the handshake's frames are no step's inputs).
    fn observe(&mut self, node: &EcuNode, board: &mut Board) {
        let state = node.session_state();
        if state == self.state {
            return;
        }
        if self.state == SessionState::Running {
            let mut line = Line::default();
            let _ = write!(
                line,
                "regen-firmware: session {} step {} us steps {} step cycles ({}) max {} mean {}",
                node.session_echo(),
                node.step_us(),
                self.cost.steps,
                self.unit,
                self.cost.max,
                self.cost.mean()
            );
            stack_and_board(&mut line, board);
            let _ = line.write_str("\r\n");
            board.report(line.as_bytes());
        }
        if state == SessionState::Ready {
            self.cost = StepCost::default();
        }
        self.state = state;
    }
}

fn stack_and_board(line: &mut Line, board: &Board) {
    let (used, size) = stack::high_water();
    let _ = write!(line, " stack used {used} of {size} bytes");
    board.write_status(line);
}

fn send(board: &mut Board, out: &StepFrames) {
    for f in out.iter() {
        board.send(f);
    }
}

#[entry]
fn main() -> ! {
    stack::paint();
    let Some(cp) = cortex_m::Peripherals::take() else { halt() };
    let mut clock = clock::Clock::start(cp.SYST, cp.DCB, cp.DWT, board::BOOT_HZ);
    let mut board = Board::init(cp.NVIC);
    clock.set_hz(board.core_hz());
    #[cfg(feature = "profile")]
    profile::run(&mut board, &mut clock);
    let mut node = EcuNode::new(controller::Strategy::Paper);
    let mut host = Host { cost: StepCost::default(), state: node.session_state(), unit: clock.unit() };
    let mut next_status_us = STATUS_PERIOD_US;
    // forever: the main loop. Every pass is short (a batch of frames, at most one step) and feeds
    // the watchdog in `service`.
    loop {
        board.service();
        node.set_bus_health(board.bus_health());
        let now_us = clock.now_us();
        for _ in 0..board::RX_BATCH {
            let Some(frame) = board.receive() else { break };
            let (t0, before) = (clock.cycles(), node.steps());
            let out = node.receive(now_us, &frame);
            host.cost.account(clock.cycles() - t0, node.steps() > before);
            send(&mut board, &out);
            host.observe(&node, &mut board);
        }
        if now_us >= node.next_poll_us() {
            let (t0, before) = (clock.cycles(), node.steps());
            let out = node.poll(now_us);
            host.cost.account(clock.cycles() - t0, node.steps() > before);
            send(&mut board, &out);
            host.observe(&node, &mut board);
        }
        if STATUS_PERIOD_US > 0 && now_us >= next_status_us {
            status(&node, &host, &mut board, now_us);
            next_status_us += STATUS_PERIOD_US;
        }
        board.idle();
    }
}

/// The periodic status line: the session's step cost so far, as a share of the step.
fn status(node: &EcuNode, host: &Host, board: &mut Board, now_us: u64) {
    let c = host.cost;
    let mut line = Line::default();
    let cycles_per_step = u64::from(board.core_hz() / 1_000_000) * node.step_us();
    let permille = (c.max * 1000).checked_div(cycles_per_step).unwrap_or(0);
    let _ = write!(
        line,
        "regen-firmware: up {} s {:?} session {} step {} us steps {} step cycles ({}) max {} mean {} worst {}.{} % of the step",
        now_us / 1_000_000,
        node.session_state(),
        node.session_echo(),
        node.step_us(),
        c.steps,
        host.unit,
        c.max,
        c.mean(),
        permille / 10,
        permille % 10
    );
    stack_and_board(&mut line, board);
    let _ = line.write_str("\r\n");
    board.report(line.as_bytes());
}

fn halt() -> ! {
    // forever: nothing can run (the core peripherals were taken twice, or a panic); the NUCLEO's
    // watchdog resets the chip.
    loop {
        cortex_m::asm::bkpt();
    }
}

/// A fixed buffer that `write!` can fill.
pub(crate) mod heapless_line {
    /// Up to 400 bytes of text; what does not fit is cut.
    pub struct Line {
        buf: [u8; 400],
        len: usize,
    }

    impl Default for Line {
        fn default() -> Self {
            Self { buf: [0; 400], len: 0 }
        }
    }

    impl Line {
        pub fn as_bytes(&self) -> &[u8] {
            &self.buf[..self.len]
        }
    }

    impl core::fmt::Write for Line {
        fn write_str(&mut self, s: &str) -> core::fmt::Result {
            let n = s.len().min(self.buf.len() - self.len);
            self.buf[self.len..self.len + n].copy_from_slice(&s.as_bytes()[..n]);
            self.len += n;
            Ok(())
        }
    }
}

#[panic_handler]
fn panic(_: &core::panic::PanicInfo) -> ! {
    halt()
}
