//! Time from SysTick: a 24-bit down-counter at the core clock, extended to 64 bits by reading it
//! more often than it wraps (at 168 MHz it wraps every 100 ms; the loop reads it every pass).

use cortex_m::peripheral::SYST;
use cortex_m::peripheral::syst::SystClkSource;

pub struct Clock {
    syst: SYST,
    last: u32,
    cycles: u64,
    hz: u32,
}

const MASK: u32 = 0x00FF_FFFF;

impl Clock {
    pub fn start(hz: u32) -> Self {
        let mut syst = cortex_m::Peripherals::take().map(|p| p.SYST).unwrap_or_else(|| {
            loop {
                cortex_m::asm::bkpt();
            }
        });
        syst.set_clock_source(SystClkSource::Core);
        syst.set_reload(MASK);
        syst.clear_current();
        syst.enable_counter();
        Self { syst, last: SYST::get_current(), cycles: 0, hz }
    }

    /// Pends the SysTick exception at every wrap (100 ms at 168 MHz), which wakes a core sleeping
    /// in WFI, so the clock is read often enough to extend it. Only with interrupts masked
    /// (PRIMASK), as the QEMU board sets them: no handler runs.
    #[cfg_attr(not(feature = "qemu"), allow(dead_code))]
    pub fn wake_on_wrap(&mut self) {
        self.syst.enable_interrupt();
    }

    /// Core clock cycles since start.
    pub fn cycles(&mut self) -> u64 {
        let now = SYST::get_current();
        self.cycles += u64::from(self.last.wrapping_sub(now) & MASK);
        self.last = now;
        let _ = &self.syst;
        self.cycles
    }

    /// Microseconds since start.
    pub fn now_us(&mut self) -> u64 {
        self.cycles() / u64::from(self.hz / 1_000_000)
    }
}
