//! QEMU's netduinoplus2 (an STM32F405): its model has USARTs but no bxCAN, so CAN frames travel
//! over USART1 as slcan lines — the protocol of USB serial CAN adapters, which Linux's `slcand`
//! turns into a SocketCAN interface and the bench's `--bus slcan:tcp:HOST:PORT` speaks directly.
//! USART2 carries the resource report. QEMU's model has no clock tree to set up and no baud rate
//! to honour: bytes move as fast as the host reads them, and a transmit register is always free
//! (the bounded wait for it never waits; a stall would be counted, not hung on). Between frames
//! the core sleeps (WFI), woken by USART1's receive interrupt or the SysTick wrap (10 ms).

use board_logic::wait::{Waited, wait_until};
use firmware_link::Frame;
use firmware_link::slcan::{self, Fed, Line, LineBuffer};

use super::Reg;

/// The core clock QEMU gives the netduinoplus2 (its SoC's sysclk).
const CORE_HZ: u32 = 168_000_000;

const USART1: usize = 0x4001_1000;
const USART2: usize = 0x4000_4400;
const SR: usize = 0x00;
const DR: usize = 0x04;
const CR1: usize = 0x0C;
const SR_RXNE: u32 = 1 << 5;
const SR_TXE: u32 = 1 << 7;
const CR1_UE: u32 = 1 << 13;
const CR1_RXNEIE: u32 = 1 << 5;
const CR1_TE: u32 = 1 << 3;
const CR1_RE: u32 = 1 << 2;

/// Polls of TXE before a byte is given up (counted): far more than the model ever needs (none).
const TXE_POLLS: u32 = 10_000;
/// Bytes [`Board::receive`] reads in one call at most: a line is at most 27 bytes (an extended
/// frame with 8 data bytes), so a frame is never cut by the cap, and commands cannot keep it.
const RX_BYTES_PER_CALL: usize = 64;

struct Usart(usize);

/// USART1's interrupt (STM32F405: position 37): NVIC set-enable and clear-pending, word 1, bit 5.
const NVIC_ISER1: usize = 0xE000_E104;
const NVIC_ICPR1: usize = 0xE000_E284;
const USART1_IRQ_BIT: u32 = 1 << (37 - 32);
/// SCB ICSR: PENDSTCLR clears a pending SysTick.
const SCB_ICSR: usize = 0xE000_ED04;
const ICSR_PENDSTCLR: u32 = 1 << 25;

impl Usart {
    fn enable(&self, rx_interrupt: bool) {
        Reg(self.0 + CR1).write(CR1_UE | CR1_TE | CR1_RE | if rx_interrupt { CR1_RXNEIE } else { 0 });
    }

    fn has_byte(&self) -> bool {
        Reg(self.0 + SR).read() & SR_RXNE != 0
    }

    fn read(&self) -> Option<u8> {
        self.has_byte().then(|| Reg(self.0 + DR).read() as u8)
    }

    /// Writes `bytes`; returns how many had to be given up (TXE never came).
    fn write(&self, bytes: &[u8]) -> u32 {
        let mut lost = 0;
        for &b in bytes {
            let ready = wait_until(u32::MAX, TXE_POLLS, || 0, || Reg(self.0 + SR).read() & SR_TXE != 0);
            if let Waited::Ready(_) = ready {
                Reg(self.0 + DR).write(u32::from(b));
            } else {
                lost += 1;
            }
        }
        lost
    }
}

/// The emulated board.
pub struct Board {
    can: Usart,
    report: Usart,
    lines: LineBuffer,
    /// Lines that were not slcan (counted; the node never sees them).
    bad_lines: u32,
    /// Bytes given up because a transmit register never freed (never, on the model).
    tx_lost: u32,
    frames_in: u32,
    frames_out: u32,
}

impl Board {
    pub fn init(_: cortex_m::peripheral::NVIC) -> Self {
        let (can, report) = (Usart(USART1), Usart(USART2));
        // A received byte raises USART1's interrupt, which only wakes the core from `idle`'s WFI:
        // interrupts stay masked (PRIMASK), so no handler runs and the loop reads the byte.
        cortex_m::interrupt::disable();
        can.enable(true);
        report.enable(false);
        Reg(NVIC_ISER1).write(USART1_IRQ_BIT);
        Self { can, report, lines: LineBuffer::default(), bad_lines: 0, tx_lost: 0, frames_in: 0, frames_out: 0 }
    }

    pub fn core_hz(&self) -> u32 {
        CORE_HZ
    }

    /// The next received frame, answering slcan commands on the way.
    pub fn receive(&mut self) -> Option<Frame> {
        for _ in 0..RX_BYTES_PER_CALL {
            let b = self.can.read()?;
            let parsed = match self.lines.feed(b) {
                Fed::More => continue,
                Fed::TooLong => Err(slcan::LineError::Length),
                Fed::Line(l) => slcan::parse(l),
            };
            match parsed {
                Ok(Line::Frame(f)) => {
                    self.frames_in = self.frames_in.wrapping_add(1);
                    return Some(f);
                }
                // Open, close, bit rate: nothing to set up on a model; acknowledged.
                Ok(Line::Open | Line::Close | Line::Bitrate(_)) => self.tx_lost += self.can.write(b"\r"),
                Ok(Line::Version) => self.tx_lost += self.can.write(b"V1013\r"),
                Ok(Line::Ack | Line::Refused) => {}
                Err(_) => {
                    self.bad_lines = self.bad_lines.saturating_add(1);
                    self.tx_lost += self.can.write(b"\x07");
                }
            }
        }
        None
    }

    /// Nothing to service: the UARTs are written at once.
    pub fn service(&mut self) {}

    /// slcan carries no error counters: the link is a serial line, error-active as far as the
    /// node can tell.
    pub fn bus_health(&self) -> ecu::BusHealth {
        ecu::BusHealth::default()
    }

    /// Sleeps until a byte arrives or SysTick wraps (the clock's 10 ms), so that an emulator
    /// waiting for the bench does not spin a host core. Pending flags are cleared first and
    /// the receiver checked after: a byte arriving in between pends the interrupt again, and
    /// WFI returns at once.
    pub fn idle(&mut self) {
        Reg(NVIC_ICPR1).write(USART1_IRQ_BIT);
        Reg(SCB_ICSR).write(ICSR_PENDSTCLR);
        if !self.can.has_byte() {
            cortex_m::asm::wfi();
        }
    }

    pub fn send(&mut self, f: &Frame) {
        let (line, n) = slcan::encode(f);
        self.tx_lost += self.can.write(&line[..n]);
        self.frames_out = self.frames_out.wrapping_add(1);
    }

    pub fn report(&mut self, text: &[u8]) {
        self.tx_lost += self.report.write(text);
    }

    pub fn write_status(&self, w: &mut impl core::fmt::Write) {
        let _ = write!(
            w,
            " | slcan frames in {} out {} bad lines {} bytes lost {}",
            self.frames_in, self.frames_out, self.bad_lines, self.tx_lost
        );
    }
}
