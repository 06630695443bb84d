//! QEMU's netduinoplus2 (an STM32F405): its model has USARTs but no bxCAN, so CAN frames travel
//! over USART1 as slcan lines — the protocol of USB serial CAN adapters, which Linux's `slcand`
//! turns into a SocketCAN interface and the bench's `--bus slcan:tcp:HOST:PORT` speaks directly.
//! USART2 carries the resource report. QEMU's model has no clock tree to set up and no baud rate
//! to honour: bytes move as fast as the host reads them.

use firmware_link::Frame;
use firmware_link::slcan::{self, Fed, Line, LineBuffer};

use super::Reg;

/// The core clock QEMU gives the netduinoplus2 (its SoC's sysclk).
pub const CORE_HZ: u32 = 168_000_000;

const USART1: usize = 0x4001_1000;
const USART2: usize = 0x4000_4400;
const SR: usize = 0x00;
const DR: usize = 0x04;
const CR1: usize = 0x0C;
const SR_RXNE: u32 = 1 << 5;
const SR_TXE: u32 = 1 << 7;
const CR1_UE: u32 = 1 << 13;
const CR1_TE: u32 = 1 << 3;
const CR1_RE: u32 = 1 << 2;

struct Usart(usize);

impl Usart {
    fn enable(&self) {
        Reg(self.0 + CR1).write(CR1_UE | CR1_TE | CR1_RE);
    }

    fn read(&self) -> Option<u8> {
        (Reg(self.0 + SR).read() & SR_RXNE != 0).then(|| Reg(self.0 + DR).read() as u8)
    }

    fn write(&self, bytes: &[u8]) {
        for &b in bytes {
            while Reg(self.0 + SR).read() & SR_TXE == 0 {}
            Reg(self.0 + DR).write(u32::from(b));
        }
    }
}

/// The emulated board.
pub struct Board {
    can: Usart,
    report: Usart,
    lines: LineBuffer,
    /// Lines that were not slcan (counted; the node never sees them).
    pub bad_lines: u32,
}

impl Board {
    pub fn init() -> Self {
        let (can, report) = (Usart(USART1), Usart(USART2));
        can.enable();
        report.enable();
        Self { can, report, lines: LineBuffer::default(), bad_lines: 0 }
    }

    /// The next received frame, answering slcan commands on the way.
    pub fn receive(&mut self) -> Option<Frame> {
        while let Some(b) = self.can.read() {
            let parsed = match self.lines.feed(b) {
                Fed::More => continue,
                Fed::TooLong => Err(slcan::LineError::Length),
                Fed::Line(l) => slcan::parse(l),
            };
            match parsed {
                Ok(Line::Frame(f)) => return Some(f),
                // Open, close, bit rate: nothing to set up on a model; acknowledged.
                Ok(Line::Open | Line::Close | Line::Bitrate(_)) => self.can.write(b"\r"),
                Ok(Line::Version) => self.can.write(b"V1013\r"),
                Ok(Line::Ack | Line::Refused) => {}
                Err(_) => {
                    self.bad_lines = self.bad_lines.saturating_add(1);
                    self.can.write(b"\x07");
                }
            }
        }
        None
    }

    pub fn send(&mut self, f: &Frame) {
        let (line, n) = slcan::encode(f);
        self.can.write(&line[..n]);
    }

    pub fn report(&mut self, text: &[u8]) {
        self.report.write(text);
    }
}
