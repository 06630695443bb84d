//! NUCLEO-F446RE: bxCAN1 on PB8 (CAN1_RX) / PB9 (CAN1_TX), alternate function 9 — the Arduino
//! header's D15 / D14 — to a 3.3 V transceiver (SN65HVD230 or similar), 1 Mbit/s; the report on
//! USART2 (PA2 / PA3, the ST-LINK's virtual COM port) at 115200 8N1. Registers through the stm32f4
//! crate (stm32-rs, generated from ST's SVD); bit meanings from RM0390. docs/firmware.md has the
//! board revision and solder bridges, the bit timing at both ends of the bus and the arithmetic.
//!
//! - **Clock**: the ST-LINK/V2-1's 8 MHz MCO on OSC_IN (PH0) in HSE bypass — crystal-derived,
//!   where the 16 MHz HSI is ±1 %, more than any 1 Mbit/s bit timing tolerates — through the PLL
//!   (M 4, N 168, P 2, Q 7) to 168 MHz, flash at 5 wait states with prefetch and caches, APB1 at
//!   42 MHz (÷4), APB2 at 84 MHz (÷2). Without the MCO (HSERDY does not come within 5 ms) the PLL
//!   runs from the HSI instead and the report says so: the bus then works only while the HSI
//!   stays within the timing's tolerance.
//! - **CAN**: 1 Mbit/s from the 42 MHz APB1 ([`CAN_TIMING`]): 21 quanta of 47.6 ns, TS1 15, TS2 5,
//!   SJW 4, sample point 76.2 %; automatic bus-off recovery; transmit in request order (TXFP)
//!   through `board_logic::tx`'s newest-wins queue; PlantFast, PlantStep and PlantSession
//!   (0x080–0x08F) into FIFO 0, everything else into FIFO 1, both emptied by their interrupts
//!   into one ring; overruns (FOVR) counted; the error status (ESR) read every pass.
//! - **Waits**: every wait on a flag is `board_logic::wait::wait_until`, with a deadline and a poll
//!   cap; one that times out is reported on the UART and the board carries on (without CAN if
//!   CAN could not initialise). `tools/firmware boot-check` boots this image in QEMU, whose model
//!   has none of these peripherals, and checks that each wait gives up and the loop runs.
//! - **Watchdog**: the independent watchdog (LSI, ÷32, reload 100: 100 ms nominal, 68–188 ms over
//!   the LSI's 17–47 kHz), started first thing and fed every main-loop pass; frozen while a
//!   debugger halts the core. A watchdog reset is reported at the next boot.

use core::fmt::Write as _;
use core::sync::atomic::{AtomicU32, Ordering};

use board_logic::bit_timing::BitTiming;
use board_logic::bus::{BusStats, Esr, State};
use board_logic::ring::Ring;
use board_logic::tx::{MailboxStatus, TxFrame, TxScheduler};
use board_logic::wait::{Waited, wait_until};
use cortex_m::peripheral::NVIC;
use firmware_link::Frame;
use stm32f4::stm32f446 as pac;
use stm32f4::stm32f446::interrupt;

use crate::clock;
use crate::heapless_line::Line;

/// Core clock after [`Board::init`] when the PLL locks.
const CORE_HZ: u32 = 168_000_000;
/// The HSI, the core clock before the PLL (and after, when the PLL does not lock).
const HSI_HZ: u32 = 16_000_000;
/// APB1, the CAN peripheral's and USART2's clock (AHB ÷ 4).
const APB1_HZ: u32 = CORE_HZ / 4;
/// The HSE input: the ST-LINK's MCO.
const HSE_HZ: u32 = 8_000_000;
/// What the ST-LINK's crystal-derived 8 MHz may be off by, ppm: a conservative figure for a
/// crystal over temperature and ageing (UM1724 does not print one; check the board's part).
pub const HSE_PPM: u32 = 100;
/// The UART's baud rate.
const BAUD: u32 = 115_200;

/// 1 Mbit/s from APB1's 42 MHz: prescaler 2, 21 quanta (1 + TS1 15 + TS2 5), SJW 4 — SJW = TS2
/// is not possible (the bxCAN's SJW stops at 4), so it is the largest there is. Sample point
/// 16/21 = 76.2 %: 42 MHz divides into no multiple of 4 quanta, so 75 % exactly (the bench
/// adapter's, Linux's default at 1 Mbit/s) is not possible either; 76.2 % is the nearest.
pub const CAN_TIMING: BitTiming = BitTiming { clock_hz: APB1_HZ, brp: 2, ts1: 15, ts2: 5, sjw: 4 };

// The timing is checked where it is made: exactly 1 Mbit/s, within the register's ranges, SJW as
// wide as the hardware allows, the sample point within 75–80 %, and a tolerance ten times what
// the crystal may be off by (it is 0.93 %: 9,328 ppm, against 100).
const _: () = {
    let t = CAN_TIMING;
    assert!(t.fits_bxcan() && t.is_exact() && t.bitrate() == 1_000_000);
    assert!(t.sjw == if t.ts2 < 4 { t.ts2 } else { 4 });
    assert!(t.sample_point_permille() >= 750 && t.sample_point_permille() <= 800);
    assert!(t.tolerance_ppm(t.prop_budget()) >= 10 * HSE_PPM);
};

/// 1 Mbit/s from the HSI's 16 MHz, for a board whose PLL did not lock (APB1 then runs at the
/// core's 16 MHz): prescaler 1, 16 quanta, TS1 11, TS2 4, SJW 4, sample point 75 %. It tolerates
/// 0.98 %, the HSI is ±1 % at 25 °C: a degraded mode that may work on a bench, reported as such.
pub const CAN_TIMING_HSI: BitTiming = BitTiming { clock_hz: HSI_HZ, brp: 1, ts1: 11, ts2: 4, sjw: 4 };

const _: () = {
    let t = CAN_TIMING_HSI;
    assert!(t.fits_bxcan() && t.is_exact() && t.bitrate() == 1_000_000 && t.sample_point_permille() == 750);
};

/// Wait budgets, µs. Each is generous against the datasheet's figure (HSE bypass: at once; PLL
/// lock about 100 µs; a clock switch a few cycles; bxCAN initialisation request a few CAN
/// clocks; leaving initialisation 11 recessive bits, 11 µs at 1 Mbit/s on an idle bus).
const HSE_WAIT_US: u32 = 5_000;
const PLL_WAIT_US: u32 = 2_000;
const SWITCH_WAIT_US: u32 = 1_000;
const VOS_WAIT_US: u32 = 1_000;
const CAN_INIT_WAIT_US: u32 = 1_000;
const CAN_JOIN_WAIT_US: u32 = 10_000;
/// The watchdog's shortest period (the LSI at its fastest, 47 kHz: 100 × 32 / 47 kHz), µs.
const WATCHDOG_MIN_US: u32 = 68_000;
// Boot, every wait timing out, must end well within the watchdog's shortest period.
const _: () = assert!(
    2 * (HSE_WAIT_US + PLL_WAIT_US + SWITCH_WAIT_US + VOS_WAIT_US + CAN_INIT_WAIT_US + CAN_JOIN_WAIT_US)
        < WATCHDOG_MIN_US
);

/// A wait's budget in cycles at `hz`, and its poll cap: one poll takes more than one cycle, so the
/// cap (one poll per cycle of the budget at the fastest clock) never ends a wait early.
fn budget(us: u32, hz: u32) -> (u32, u32) {
    let cycles = (u64::from(us) * u64::from(hz) / 1_000_000) as u32;
    let cap = (u64::from(us) * u64::from(CORE_HZ) / 1_000_000) as u32;
    (cycles, cap)
}

/// Waits for `ready` at most `us` at core clock `hz`.
fn wait_us(us: u32, hz: u32, ready: impl FnMut() -> bool) -> Waited {
    let (cycles, cap) = budget(us, hz);
    wait_until(cycles, cap, clock::raw, ready)
}

/// A received mailbox as the FIFO holds it.
#[derive(Clone, Copy)]
struct RxMailbox {
    rir: u32,
    rdtr: u32,
    rdlr: u32,
    rdhr: u32,
}

/// Frames between the receive interrupts and the main loop (63 usable: at 1 Mbit/s about 8 ms of
/// a saturated bus of 8-byte frames; the node's plant sends 5–7 a millisecond).
static RX: Ring<RxMailbox, 64> = Ring::new();
/// FIFO overruns (FOVR0, FOVR1): frames the hardware lost because its 3-deep FIFO was full.
static FOVR: [AtomicU32; 2] = [AtomicU32::new(0), AtomicU32::new(0)];
/// Frames the interrupts took from the FIFOs.
static RX_FRAMES: AtomicU32 = AtomicU32::new(0);
/// Text for USART2, drained a byte per main-loop pass (a static: the board lives on the stack).
static UART: Ring<u8, 1024> = Ring::new();

/// Empties receive FIFO `n` into [`RX`] (at most its three mailboxes), counting an overrun.
fn drain_fifo(n: usize) {
    // SAFETY: CAN1's receive FIFO registers; only this interrupt and its twin (same priority, so
    // never at once) touch RFxR and the FIFO mailboxes after init.
    let can = unsafe { &*pac::CAN1::ptr() };
    let rfr = can.rfr(n);
    if rfr.read().fovr().bit_is_set() {
        FOVR[n].fetch_add(1, Ordering::Relaxed);
        rfr.write(|w| w.fovr().set_bit());
    }
    for _ in 0..3 {
        if rfr.read().fmp().bits() == 0 {
            break;
        }
        let mb = can.rx(n);
        let m = RxMailbox {
            rir: mb.rir().read().bits(),
            rdtr: mb.rdtr().read().bits(),
            rdlr: mb.rdlr().read().bits(),
            rdhr: mb.rdhr().read().bits(),
        };
        rfr.write(|w| w.rfom().set_bit());
        RX_FRAMES.fetch_add(1, Ordering::Relaxed);
        // A full ring drops the newest frame (counted by the ring).
        let _ = RX.push(m);
    }
}

#[interrupt]
fn CAN1_RX0() {
    drain_fifo(0);
}

#[interrupt]
fn CAN1_RX1() {
    drain_fifo(1);
}

/// What init found, for the status report.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
enum ClockSource {
    #[default]
    Hsi,
    HsiPll,
    HsePll,
}

/// The board.
pub struct Board {
    p: pac::Peripherals,
    core_hz: u32,
    clock: ClockSource,
    /// CAN1 initialised (its INAK came): the mailboxes and ESR mean something.
    can_ready: bool,
    /// CAN1 is on the bus (INAK went low after the initialisation request was cleared).
    can_joined: bool,
    tx: TxScheduler,
    esr: Esr,
    bus: BusStats,
    rx_remote: u32,
    uart_dropped: u32,
}

impl Board {
    pub fn init(mut nvic: NVIC) -> Self {
        // SAFETY: main calls init once, before anything else touches the device peripherals
        // (the interrupts it enables later reach CAN1 through its pointer, see `drain_fifo`).
        let p = unsafe { pac::Peripherals::steal() };
        let mut b = Board {
            p,
            core_hz: HSI_HZ,
            clock: ClockSource::Hsi,
            can_ready: false,
            can_joined: false,
            tx: TxScheduler::new(),
            esr: Esr::from_bits(0),
            bus: BusStats::default(),
            rx_remote: 0,
            uart_dropped: 0,
        };
        b.watchdog();
        b.reset_cause();
        b.clocks();
        b.pins();
        b.uart_start();
        b.can(&mut nvic);
        b
    }

    /// The independent watchdog: started first, so that nothing after it can hang the board.
    fn watchdog(&mut self) {
        let p = &self.p;
        p.DBGMCU.apb1_fz().modify(|_, w| w.dbg_iwdg_stop().set_bit());
        p.IWDG.kr().write(|w| w.key().unlock());
        p.IWDG.pr().write(|w| w.pr().divide_by32());
        p.IWDG.rlr().write(|w| w.rl().set(100));
        p.IWDG.kr().write(|w| w.key().start());
        p.IWDG.kr().write(|w| w.key().feed());
    }

    fn reset_cause(&mut self) {
        let csr = self.p.RCC.csr().read();
        if csr.wdgrstf().bit_is_set() {
            self.say("boot: the last reset was the independent watchdog's (a main-loop pass took more than 68 ms)\r\n");
        }
        self.p.RCC.csr().modify(|_, w| w.rmvf().set_bit());
    }

    fn clocks(&mut self) {
        let hz = HSI_HZ;
        let p = &self.p;
        // The regulator at scale 1 (168 MHz needs it; it takes effect with the PLL on).
        p.RCC.apb1enr().modify(|_, w| w.pwren().set_bit());
        p.PWR.cr().modify(|_, w| w.vos().scale1());
        // HSE in bypass: the ST-LINK's 8 MHz square wave on OSC_IN. HSEBYP is set with HSE off.
        p.RCC.cr().modify(|_, w| w.hseon().off());
        p.RCC.cr().modify(|_, w| w.hsebyp().bypassed());
        p.RCC.cr().modify(|_, w| w.hseon().on());
        let hse = wait_us(HSE_WAIT_US, hz, || p.RCC.cr().read().hserdy().bit_is_set());
        let from_hse = hse.is_ready();
        if !from_hse {
            p.RCC.cr().modify(|_, w| w.hseon().off());
        }
        // VCO input 2 MHz (RM0390 recommends it, for the least jitter), VCO 336 MHz, 168 MHz
        // system clock, 48 MHz for USB (unused), R 2.
        let m = if from_hse { HSE_HZ / 2_000_000 } else { HSI_HZ / 2_000_000 };
        // SAFETY: M 2..=63, N 50..=432, Q 2..=15, R 2..=7 (RM0390 RCC_PLLCFGR).
        p.RCC.pllcfgr().write(|w| unsafe {
            w.pllsrc().bit(from_hse);
            w.pllm().bits(m as u8);
            w.plln().bits(168);
            w.pllp().div2();
            w.pllq().bits(7);
            w.pllr().bits(2)
        });
        p.RCC.cr().modify(|_, w| w.pllon().on());
        let pll = wait_us(PLL_WAIT_US, hz, || p.RCC.cr().read().pllrdy().bit_is_set());
        if !from_hse {
            self.say_wait("clock: no 8 MHz on OSC_IN (ST-LINK MCO, HSE bypass)", hse, HSE_WAIT_US);
            self.say("clock: the PLL runs from the 16 MHz HSI (+-1 %): outside the CAN bit timing's 0.93 % at the worst; check SB50/SB16 (docs/firmware.md)\r\n");
        }
        if !pll.is_ready() {
            self.say_wait("clock: the PLL did not lock; staying on the 16 MHz HSI, without CAN", pll, PLL_WAIT_US);
            return;
        }
        let vos = wait_us(VOS_WAIT_US, hz, || self.p.PWR.csr().read().vosrdy().bit_is_set());
        if !vos.is_ready() {
            self.say_wait("clock: the regulator did not report scale 1 (VOSRDY)", vos, VOS_WAIT_US);
        }
        let p = &self.p;
        // 5 wait states at 168 MHz and 2.7-3.6 V (RM0390 table 5), prefetch and both caches; the
        // new latency must read back before the clock goes up.
        p.FLASH.acr().write(|w| {
            w.latency().ws5();
            w.prften().set_bit();
            w.icen().set_bit();
            w.dcen().set_bit()
        });
        if p.FLASH.acr().read().latency().bits() != 5 {
            self.say("clock: flash latency did not read back as 5 wait states; staying on the HSI, without CAN\r\n");
            return;
        }
        let p = &self.p;
        p.RCC.cfgr().modify(|_, w| {
            w.hpre().div1();
            w.ppre1().div4();
            w.ppre2().div2()
        });
        p.RCC.cfgr().modify(|_, w| w.sw().pll());
        let switched = wait_us(SWITCH_WAIT_US, hz, || p.RCC.cfgr().read().sws().is_pll());
        if !switched.is_ready() {
            self.say_wait("clock: the system clock did not switch to the PLL (SWS)", switched, SWITCH_WAIT_US);
            return;
        }
        self.core_hz = CORE_HZ;
        self.clock = if from_hse { ClockSource::HsePll } else { ClockSource::HsiPll };
    }

    fn pins(&mut self) {
        let p = &self.p;
        p.RCC.ahb1enr().modify(|_, w| w.gpioaen().set_bit().gpioben().set_bit());
        // PB8 CAN1_RX, PB9 CAN1_TX: AF9; a pull-up on RX so that a missing transceiver reads
        // recessive (the bxCAN then joins and its error counters tell, instead of never joining).
        p.GPIOB.afrh().modify(|_, w| w.afrh8().af9().afrh9().af9());
        p.GPIOB.pupdr().modify(|_, w| w.pupdr8().pull_up());
        p.GPIOB.ospeedr().modify(|_, w| w.ospeedr9().high_speed());
        p.GPIOB.moder().modify(|_, w| w.moder8().alternate().moder9().alternate());
        // PA2 USART2_TX, PA3 USART2_RX: AF7.
        p.GPIOA.afrl().modify(|_, w| w.afrl2().af7().afrl3().af7());
        p.GPIOA.moder().modify(|_, w| w.moder2().alternate().moder3().alternate());
    }

    fn uart_start(&mut self) {
        let p = &self.p;
        p.RCC.apb1enr().modify(|_, w| w.usart2en().set_bit());
        // APB1 is 42 MHz on the PLL, 16 MHz on the HSI; 16× oversampling: BRR = f / baud.
        let pclk = if self.core_hz == CORE_HZ { APB1_HZ } else { HSI_HZ };
        let brr = (pclk + BAUD / 2) / BAUD;
        let t = if self.core_hz == CORE_HZ { CAN_TIMING } else { CAN_TIMING_HSI };
        p.USART2.brr().write(|w| w.div_mantissa().set((brr >> 4) as u16).div_fraction().set((brr & 0xF) as u8));
        p.USART2.cr1().write(|w| w.ue().set_bit().te().set_bit());
        self.say_fmt(format_args!(
            "regen-firmware nucleo-f446re: core {} MHz from {}, CAN {} bit/s, {} quanta, sample point {}.{:02} %, SJW {}, tolerance {} ppm\r\n",
            self.core_hz / 1_000_000,
            match self.clock {
                ClockSource::HsePll => "the ST-LINK's 8 MHz through the PLL",
                ClockSource::HsiPll => "the HSI through the PLL",
                ClockSource::Hsi => "the HSI",
            },
            t.bitrate(),
            t.quanta(),
            10_000 * (1 + t.ts1) / t.quanta() / 100,
            10_000 * (1 + t.ts1) / t.quanta() % 100,
            t.sjw,
            t.tolerance_ppm(t.prop_budget()),
        ));
    }

    fn can(&mut self, nvic: &mut NVIC) {
        let timing = if self.core_hz == CORE_HZ { CAN_TIMING } else { CAN_TIMING_HSI };
        if timing.clock_hz != CAN_TIMING.clock_hz {
            self.say_fmt(format_args!(
                "can: on the HSI's 16 MHz: 16 quanta, sample point 75 %, tolerance {} ppm against the HSI's +-10000: expect errors\r\n",
                timing.tolerance_ppm(timing.prop_budget())
            ));
        }
        let hz = self.core_hz;
        let p = &self.p;
        p.RCC.apb1enr().modify(|_, w| w.can1en().set_bit());
        let can = &p.CAN1;
        // Out of sleep, into initialisation.
        can.mcr().modify(|_, w| w.sleep().clear_bit().inrq().set_bit());
        let init = wait_us(CAN_INIT_WAIT_US, hz, || {
            let msr = can.msr().read();
            msr.inak().bit_is_set() && msr.slak().bit_is_clear()
        });
        if !init.is_ready() {
            self.say_wait(
                "can: CAN1 did not acknowledge initialisation (INAK); running without CAN",
                init,
                CAN_INIT_WAIT_US,
            );
            return;
        }
        // Automatic bus-off recovery, transmit in request order, retransmit until acknowledged,
        // a full FIFO keeps its frames (the newest is lost and FOVR says so).
        can.mcr().modify(|_, w| {
            w.abom().set_bit();
            w.txfp().set_bit();
            w.nart().clear_bit();
            w.rflm().set_bit();
            w.awum().clear_bit();
            w.ttcm().clear_bit()
        });
        // SAFETY: BTR's fields are within their ranges (both timings are checked at compile time).
        can.btr().write(|w| unsafe { w.bits(timing.btr()) });
        // Filters: bank 0, 32-bit mask, standard data frames 0x080-0x08F to FIFO 0; bank 1,
        // everything else to FIFO 1 (a lower bank number wins, RM0390 "filter match index").
        can.fmr().modify(|_, w| w.finit().set_bit());
        can.fm1r().modify(|_, w| w.fbm0().clear_bit().fbm1().clear_bit());
        can.fs1r().modify(|_, w| w.fsc0().set_bit().fsc1().set_bit());
        can.ffa1r().modify(|_, w| w.ffa0().clear_bit().ffa1().set_bit());
        // SAFETY: filter registers take any value.
        unsafe {
            can.fb(0).fr1().write(|w| w.bits(0x080 << 21));
            can.fb(0).fr2().write(|w| w.bits((0x7F0 << 21) | 0b110));
            can.fb(1).fr1().write(|w| w.bits(0));
            can.fb(1).fr2().write(|w| w.bits(0));
        }
        can.fa1r().modify(|_, w| w.fact0().set_bit().fact1().set_bit());
        can.fmr().modify(|_, w| w.finit().clear_bit());
        can.ier().write(|w| w.fmpie0().set_bit().fovie0().set_bit().fmpie1().set_bit().fovie1().set_bit());
        self.can_ready = true;
        // Leave initialisation: the bxCAN joins after 11 recessive bits on CAN_RX.
        can.mcr().modify(|_, w| w.inrq().clear_bit());
        let joined = wait_us(CAN_JOIN_WAIT_US, hz, || can.msr().read().inak().bit_is_clear());
        self.can_joined = joined.is_ready();
        if !self.can_joined {
            self.say_wait(
                "can: not on the bus yet (no 11 recessive bits on PB8: transceiver missing or the bus held dominant); it joins when the bus frees, the status says when",
                joined,
                CAN_JOIN_WAIT_US,
            );
        }
        // Both receive interrupts at one priority: neither preempts the other, so the ring has one
        // producer at a time.
        // SAFETY: the handlers above are ready; the priorities are set before unmasking.
        unsafe {
            nvic.set_priority(pac::Interrupt::CAN1_RX0, 0x80);
            nvic.set_priority(pac::Interrupt::CAN1_RX1, 0x80);
            NVIC::unmask(pac::Interrupt::CAN1_RX0);
            NVIC::unmask(pac::Interrupt::CAN1_RX1);
        }
    }

    pub fn core_hz(&self) -> u32 {
        self.core_hz
    }

    /// The next received data frame (remote frames are counted and skipped).
    pub fn receive(&mut self) -> Option<Frame> {
        for _ in 0..RX_BATCH_SKIP {
            let m = RX.pop()?;
            let extended = m.rir & 0b100 != 0;
            if m.rir & 0b10 != 0 {
                self.rx_remote = self.rx_remote.wrapping_add(1);
                continue;
            }
            let id = if extended { m.rir >> 3 } else { m.rir >> 21 };
            let dlc = ((m.rdtr & 0xF) as usize).min(8);
            let mut data = [0u8; 8];
            data[..4].copy_from_slice(&m.rdlr.to_le_bytes());
            data[4..].copy_from_slice(&m.rdhr.to_le_bytes());
            if let Some(f) = Frame::from_raw(id, extended, &data[..dlc]) {
                return Some(f);
            }
        }
        None
    }

    /// Queues a frame; it reaches a mailbox now if one is free (see `board_logic::tx`).
    pub fn send(&mut self, f: &Frame) {
        let t = if f.is_extended() {
            TxFrame::extended(f.raw_id(), f.data())
        } else {
            TxFrame::standard(f.raw_id() as u16, f.data())
        };
        self.tx.push(t);
        self.service_tx();
    }

    fn service_tx(&mut self) {
        if !self.can_ready {
            return;
        }
        let can = &self.p.CAN1;
        let tsr = can.tsr().read();
        let status = [
            MailboxStatus { empty: tsr.tme0().bit_is_set(), tx_ok: tsr.txok0().bit_is_set() },
            MailboxStatus { empty: tsr.tme1().bit_is_set(), tx_ok: tsr.txok1().bit_is_set() },
            MailboxStatus { empty: tsr.tme2().bit_is_set(), tx_ok: tsr.txok2().bit_is_set() },
        ];
        let plan = self.tx.service(status);
        if plan.ack.iter().any(|&a| a) || plan.abort.iter().any(|&a| a) {
            // RQCPx is write-1-to-clear (it clears TXOKx, ALSTx and TERRx with it); ABRQx is set
            // by writing 1; the other bits ignore a 0.
            can.tsr().write(|w| {
                w.rqcp0().bit(plan.ack[0]);
                w.rqcp1().bit(plan.ack[1]);
                w.rqcp2().bit(plan.ack[2]);
                w.abrq0().bit(plan.abort[0]);
                w.abrq1().bit(plan.abort[1]);
                w.abrq2().bit(plan.abort[2])
            });
        }
        for (m, f) in plan.load.into_iter().flatten() {
            let mb = can.tx(m);
            let (lo, hi) = f.data_words();
            // SAFETY: DLC 0..=8, the data words take any value, the id is in TIR's layout.
            unsafe {
                mb.tdtr().write(|w| w.dlc().bits(f.dlc));
                mb.tdlr().write(|w| w.bits(lo));
                mb.tdhr().write(|w| w.bits(hi));
                mb.tir().write(|w| w.bits(f.id_reg | 1));
            }
        }
    }

    /// Every main-loop pass: the watchdog, the mailboxes, the error status, the UART.
    pub fn service(&mut self) {
        self.p.IWDG.kr().write(|w| w.key().feed());
        if self.can_ready {
            self.service_tx();
            let can = &self.p.CAN1;
            self.esr = Esr::from_bits(can.esr().read().bits());
            if self.bus.observe(&self.esr) {
                // LEC to 7, a value the hardware never sets: the next error shows as a change.
                can.esr().write(|w| w.lec().custom());
            }
            if !self.can_joined && can.msr().read().inak().bit_is_clear() {
                self.can_joined = true;
                self.say("can: on the bus now\r\n");
            }
        }
        if self.p.USART2.sr().read().txe().bit_is_set()
            && let Some(b) = UART.pop()
        {
            self.p.USART2.dr().write(|w| w.dr().set(u16::from(b)));
        }
    }

    pub fn bus_health(&self) -> ecu::BusHealth {
        let state = if !self.can_joined {
            // Not on the bus at all: the nearest of the four states.
            ecu::CanState::BusOff
        } else {
            match self.esr.state() {
                State::Active => ecu::CanState::ErrorActive,
                State::Warning => ecu::CanState::ErrorWarning,
                State::Passive => ecu::CanState::ErrorPassive,
                State::BusOff => ecu::CanState::BusOff,
            }
        };
        ecu::BusHealth { state, tec: self.esr.tec, rec: self.esr.rec }
    }

    /// Nothing: the free-running node has work every 1 ms and the loop polls for it.
    pub fn idle(&mut self) {}

    /// Queues text for USART2 (drained a byte per main-loop pass: 115200 baud is 87 µs a byte,
    /// and no pass may wait for it). What does not fit is dropped and counted.
    pub fn report(&mut self, text: &[u8]) {
        for &b in text {
            if UART.push(b).is_err() {
                self.uart_dropped = self.uart_dropped.wrapping_add(1);
            }
        }
    }

    fn say(&mut self, text: &str) {
        self.report(text.as_bytes());
    }

    fn say_wait(&mut self, what: &str, w: Waited, budget_us: u32) {
        let (cycles, polls) = match w {
            Waited::Ready(c) => (c, 0),
            Waited::TimedOut { cycles, polls } => (cycles, polls),
        };
        self.say_fmt(format_args!("{what} (gave up after {budget_us} us: {cycles} cycles, {polls} polls)\r\n"));
    }

    fn say_fmt(&mut self, args: core::fmt::Arguments) {
        let mut line = Line::default();
        let _ = line.write_fmt(args);
        self.report(line.as_bytes());
    }

    pub fn write_status(&self, w: &mut impl core::fmt::Write) {
        let (t, b) = (self.tx.counters(), self.bus);
        let _ = write!(
            w,
            " | can {} tec {} rec {} errors ack {} stuff {} form {} bit {} crc {} bus-off {} | tx sent {} replaced {} aborted {} dropped {} failed {} | rx {} ring-full {} fovr {}/{} remote {} | uart dropped {}",
            match (self.can_ready, self.can_joined, self.esr.state()) {
                (false, _, _) => "off",
                (true, false, _) => "waiting",
                (true, true, State::Active) => "active",
                (true, true, State::Warning) => "warning",
                (true, true, State::Passive) => "passive",
                (true, true, State::BusOff) => "bus-off",
            },
            self.esr.tec,
            self.esr.rec,
            b.ack,
            b.stuff,
            b.form,
            b.bit_recessive.wrapping_add(b.bit_dominant),
            b.crc,
            b.bus_off_events,
            t.sent,
            t.replaced,
            t.aborted,
            t.dropped,
            t.failed,
            RX_FRAMES.load(Ordering::Relaxed),
            RX.overflows(),
            FOVR[0].load(Ordering::Relaxed),
            FOVR[1].load(Ordering::Relaxed),
            self.rx_remote,
            self.uart_dropped,
        );
    }
}

/// Ring entries one [`Board::receive`] call looks at (it skips remote frames).
const RX_BATCH_SKIP: usize = 8;
