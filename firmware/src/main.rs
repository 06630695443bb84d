//! The reference controller as STM32F4 firmware: the `ecu` crate's node — the same code as
//! `regen-ecu` and the bench's builtin controller — on a board's CAN port.
//!
//! The loop polls the port: every received frame goes to the node; in lockstep (feature
//! `lockstep`) a valid PlantStep runs one control step and its frames go out, EcuFast last, and
//! until the first PlantStep the node sends its heartbeat (EcuStatus) every 20 ms; free-running,
//! the node steps every 1 ms on the SysTick clock. Nothing allocates; a malformed frame is counted
//! by the node's supervisor and changes nothing.
//!
//! Resource figures go to the board's report channel when a PlantStep marked LastStep arrives:
//! each control step's cost in CPU cycles (SysTick at the core clock; under QEMU's `-icount`
//! that is a count of instructions), in lockstep counted over decoding and supervising the
//! step's input frames, the controller and encoding its frames; and the stack's high-water mark
//! (the stack is painted at boot).
#![no_std]
#![no_main]

mod board;
mod clock;
#[cfg(feature = "profile")]
mod profile;
mod stack;

use core::fmt::Write as _;

use cortex_m_rt::entry;
use ecu::EcuNode;

use board::Board;

/// Cost of the control steps, in core clock cycles.
#[derive(Default)]
struct StepCost {
    steps: u64,
    total: u64,
    max: u32,
}

impl StepCost {
    fn add(&mut self, cycles: u32) {
        self.steps += 1;
        self.total += u64::from(cycles);
        self.max = self.max.max(cycles);
    }
}

#[entry]
fn main() -> ! {
    stack::paint();
    let mut board = Board::init();
    let mut clock = clock::Clock::start(board::CORE_HZ);
    #[cfg(feature = "qemu")]
    clock.wake_on_wrap();
    #[cfg(feature = "profile")]
    profile::run(&mut board, &mut clock);
    let mut node = EcuNode::new(controller::Strategy::Paper);
    let mut cost = StepCost::default();
    let mut started = false;
    let mut next_beat_us = 0u64;
    let mut next_tick_us = 0u64;
    let mut inputs_cycles = 0u64;
    loop {
        let now_us = clock.now_us();
        while let Some(frame) = board.receive() {
            if cfg!(feature = "lockstep") {
                let t0 = clock.cycles();
                let last = is_last_step(&frame);
                let answer = node.receive(&frame);
                // A step's cost includes decoding and supervising the frames that are its inputs.
                inputs_cycles += clock.cycles().wrapping_sub(t0);
                if let Some(out) = answer {
                    cost.add(inputs_cycles as u32);
                    inputs_cycles = 0;
                    started = true;
                    for f in out.iter() {
                        board.send(f);
                    }
                    if last {
                        report(&mut board, &cost);
                    }
                }
            } else {
                node.on_frame(now_us, &frame);
            }
        }
        if cfg!(feature = "lockstep") {
            if !started && now_us >= next_beat_us {
                let beat = node.heartbeat();
                board.send(&beat);
                next_beat_us = now_us + u64::from(dbc::messages::EcuStatus::CYCLE_TIME_MS) * 1000;
            }
            // Lockstep has nothing to do until the next frame: sleep (an emulator then idles).
            board.idle();
        } else if now_us >= next_tick_us {
            let t0 = clock.cycles();
            let out = node.tick(now_us);
            cost.add(clock.cycles().wrapping_sub(t0) as u32);
            for f in out.iter() {
                board.send(f);
            }
            next_tick_us += node.step_us();
        }
    }
}

fn is_last_step(frame: &firmware_link::Frame) -> bool {
    use dbc::messages::PlantStep;
    frame.id() == PlantStep::ID && PlantStep::from_bytes(frame.data()).is_ok_and(|m| m.last_step())
}

fn report(board: &mut Board, cost: &StepCost) {
    let mut line: heapless_line::Line = heapless_line::Line::default();
    let mean = cost.total.checked_div(cost.steps).unwrap_or(0);
    let (used, size) = stack::high_water();
    let _ = writeln!(
        line,
        "regen-firmware: steps {} step cycles max {} mean {} stack used {} of {} bytes",
        cost.steps, cost.max, mean, used, size
    );
    board.report(line.as_bytes());
}

/// A fixed buffer that `write!` can fill.
pub(crate) mod heapless_line {
    /// Up to 160 bytes of text; what does not fit is cut.
    pub struct Line {
        buf: [u8; 160],
        len: usize,
    }

    impl Default for Line {
        fn default() -> Self {
            Self { buf: [0; 160], len: 0 }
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
    loop {
        cortex_m::asm::bkpt();
    }
}
