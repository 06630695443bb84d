//! NUCLEO-F446RE: bxCAN1 on PB8 (CAN1_RX) / PB9 (CAN1_TX), alternate function 9 — the Arduino
//! header's D15 / D14 — to a 3.3 V transceiver (SN65HVD230 or similar), 1 Mbit/s; the report on
//! USART2 (PA2 / PA3, the ST-LINK's virtual COM port) at 115200 8N1.
//!
//! Clock: the 16 MHz HSI through the PLL to 168 MHz (M 16, N 336, P 2; Q 7, R 2), flash at 5 wait
//! states with prefetch and caches, APB1 at 42 MHz (÷4), APB2 at 84 MHz (÷2). 1 Mbit/s from the
//! 42 MHz APB1: prescaler 3 gives 14 time quanta per bit, TS1 11 + TS2 2 (sample point 85.7 %),
//! SJW 1. Register addresses and bits from ST's RM0390. Written from the manual and built in CI;
//! not yet run on a board (see docs/firmware.md).

use firmware_link::Frame;

use super::Reg;

/// Core clock after [`Board::init`].
pub const CORE_HZ: u32 = 168_000_000;

const RCC: usize = 0x4002_3800;
const RCC_CR: usize = RCC;
const RCC_PLLCFGR: usize = RCC + 0x04;
const RCC_CFGR: usize = RCC + 0x08;
const RCC_AHB1ENR: usize = RCC + 0x30;
const RCC_APB1ENR: usize = RCC + 0x40;
const FLASH_ACR: usize = 0x4002_3C00;
const GPIOA: usize = 0x4002_0000;
const GPIOB: usize = 0x4002_0400;
const MODER: usize = 0x00;
const AFRL: usize = 0x20;
const AFRH: usize = 0x24;
const USART2: usize = 0x4000_4400;
const CAN1: usize = 0x4000_6400;
const MCR: usize = 0x00;
const MSR: usize = 0x04;
const TSR: usize = 0x08;
const RF0R: usize = 0x0C;
const BTR: usize = 0x1C;
const TI0R: usize = 0x180;
const RI0R: usize = 0x1B0;
const FMR: usize = 0x200;
const FA1R: usize = 0x21C;
const FS1R: usize = 0x20C;
const F0R1: usize = 0x240;
const F0R2: usize = 0x244;

fn wait(reg: usize, mask: u32, set: bool) {
    while (Reg(reg).read() & mask != 0) != set {}
}

/// Sets pin `pin` of `port` to alternate function `af`.
fn alternate(port: usize, pin: usize, af: u32) {
    Reg(port + MODER).modify(|v| (v & !(0b11 << (2 * pin))) | (0b10 << (2 * pin)));
    let (reg, shift) = if pin < 8 { (AFRL, 4 * pin) } else { (AFRH, 4 * (pin - 8)) };
    Reg(port + reg).modify(|v| (v & !(0xF << shift)) | (af << shift));
}

fn clocks() {
    // PLL from HSI: 16 MHz / M 16 × N 336 / P 2 = 168 MHz.
    Reg(RCC_PLLCFGR).write(16 | (336 << 6) | (7 << 24) | (2 << 28));
    Reg(RCC_CR).modify(|v| v | (1 << 24));
    wait(RCC_CR, 1 << 25, true);
    Reg(FLASH_ACR).write(5 | (1 << 8) | (1 << 9) | (1 << 10));
    // APB1 ÷4, APB2 ÷2, then switch to the PLL.
    Reg(RCC_CFGR).modify(|v| (v & !0xFCF3) | (0b101 << 10) | (0b100 << 13) | 0b10);
    // SWS reads 0b10 once the PLL drives the system clock.
    while Reg(RCC_CFGR).read() & 0b1100 != 0b1000 {}
}

/// The board.
pub struct Board;

impl Board {
    pub fn init() -> Self {
        clocks();
        Reg(RCC_AHB1ENR).modify(|v| v | 0b11); // GPIOA, GPIOB
        Reg(RCC_APB1ENR).modify(|v| v | (1 << 25) | (1 << 17)); // CAN1, USART2
        alternate(GPIOB, 8, 9);
        alternate(GPIOB, 9, 9);
        alternate(GPIOA, 2, 7);
        alternate(GPIOA, 3, 7);
        // USART2: 115200 baud from 42 MHz, transmit only.
        Reg(USART2 + 0x08).write(365);
        Reg(USART2 + 0x0C).write((1 << 13) | (1 << 3));
        // bxCAN: leave sleep, enter initialisation, automatic bus-off recovery, FIFO order.
        Reg(CAN1 + MCR).write((1 << 0) | (1 << 6) | (1 << 2));
        wait(CAN1 + MSR, 1, true);
        Reg(CAN1 + BTR).write((1 << 20) | (10 << 16) | 2);
        // Filter 0: 32-bit mask of zeros, every frame into FIFO 0.
        Reg(CAN1 + FMR).modify(|v| v | 1);
        Reg(CAN1 + FS1R).modify(|v| v | 1);
        Reg(CAN1 + F0R1).write(0);
        Reg(CAN1 + F0R2).write(0);
        Reg(CAN1 + FA1R).modify(|v| v | 1);
        Reg(CAN1 + FMR).modify(|v| v & !1);
        // Normal mode.
        Reg(CAN1 + MCR).modify(|v| v & !1);
        wait(CAN1 + MSR, 1, false);
        Board
    }

    /// The next frame in receive FIFO 0.
    pub fn receive(&mut self) -> Option<Frame> {
        if Reg(CAN1 + RF0R).read() & 0b11 == 0 {
            return None;
        }
        let ri = Reg(CAN1 + RI0R).read();
        let dlc = (Reg(CAN1 + RI0R + 4).read() & 0xF).min(8) as usize;
        let lo = Reg(CAN1 + RI0R + 8).read().to_le_bytes();
        let hi = Reg(CAN1 + RI0R + 12).read().to_le_bytes();
        Reg(CAN1 + RF0R).write(1 << 5); // release the slot
        let mut data = [0u8; 8];
        data[..4].copy_from_slice(&lo);
        data[4..].copy_from_slice(&hi);
        let extended = ri & (1 << 2) != 0;
        let id = if extended { ri >> 3 } else { ri >> 21 };
        // A remote frame carries no data: not one of ours.
        if ri & (1 << 1) != 0 {
            return None;
        }
        Frame::from_raw(id, extended, &data[..dlc])
    }

    /// Nothing: the free-running image has work every 1 ms and polls the mailboxes.
    #[allow(dead_code)]
    pub fn idle(&mut self) {}

    /// Queues a frame in the first empty mailbox (waits while all three are full).
    pub fn send(&mut self, f: &Frame) {
        let mailbox = loop {
            let tsr = Reg(CAN1 + TSR).read();
            if let Some(m) = (0..3).find(|m| tsr & (1 << (26 + m)) != 0) {
                break m;
            }
        };
        let base = CAN1 + TI0R + 0x10 * mailbox;
        let mut d = [0u8; 8];
        d[..f.data().len()].copy_from_slice(f.data());
        Reg(base + 4).write(f.data().len() as u32);
        Reg(base + 8).write(u32::from_le_bytes([d[0], d[1], d[2], d[3]]));
        Reg(base + 12).write(u32::from_le_bytes([d[4], d[5], d[6], d[7]]));
        let id = if f.is_extended() { (f.raw_id() << 3) | (1 << 2) } else { f.raw_id() << 21 };
        Reg(base).write(id | 1);
    }

    pub fn report(&mut self, text: &[u8]) {
        for &b in text {
            while Reg(USART2).read() & (1 << 7) == 0 {}
            Reg(USART2 + 0x04).write(u32::from(b));
        }
    }
}
