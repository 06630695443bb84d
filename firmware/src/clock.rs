//! Time and cycle counts for the main loop and the step cost.
//!
//! - **QEMU** (`qemu`): SysTick, a 24-bit down-counter at the core clock, reloaded every 10 ms and
//!   extended to 64 bits by reading it more often than it wraps. Its wrap also pends SysTick,
//!   which wakes the core from the idle WFI (interrupts stay masked, no handler runs), so the
//!   loop reads it at least every 10 ms and runs the node's 20 ms heartbeat on time while it
//!   waits for the bench. QEMU's model has no DWT cycle counter; under `-icount shift=0` a SysTick
//!   count is 0.168 instructions at the model's 168 MHz.
//! - **NUCLEO** (`nucleo-f446re`): the DWT's 32-bit cycle counter (CYCCNT), which counts every
//!   core clock cycle, stalls included: the step cost it gives is the silicon's, not an estimate.
//!   Extended to 64 bits the same way (it wraps every 25.6 s at 168 MHz; the watchdog makes sure
//!   the loop passes far more often). Where the DWT does not count (trace disabled by a debugger;
//!   QEMU, where `tools/firmware boot-check` runs this image) SysTick stands in, and reports say
//!   which.

pub struct Clock {
    #[cfg(feature = "nucleo-f446re")]
    source: source::Source,
    last: u32,
    cycles: u64,
    hz: u32,
}

#[cfg(feature = "qemu")]
mod source {
    use cortex_m::peripheral::SYST;
    use cortex_m::peripheral::syst::SystClkSource;

    /// SysTick's reload: a wrap every 10 ms at 168 MHz.
    pub const RELOAD: u32 = 168_000_000 / 100 - 1;

    pub fn start(mut syst: SYST) -> u32 {
        syst.set_clock_source(SystClkSource::Core);
        syst.set_reload(RELOAD);
        syst.clear_current();
        syst.enable_counter();
        // Pend SysTick at every wrap: it wakes WFI (see the module docs).
        syst.enable_interrupt();
        core::mem::forget(syst);
        read()
    }

    /// The counter as an up-counter's difference needs it.
    pub fn read() -> u32 {
        SYST::get_current()
    }

    /// Cycles from `last` to `now` of a down-counter reloaded at RELOAD.
    pub fn elapsed(last: u32, now: u32) -> u32 {
        if now <= last { last - now } else { last + (RELOAD + 1) - now }
    }
}

#[cfg(feature = "nucleo-f446re")]
mod source {
    use cortex_m::peripheral::syst::SystClkSource;
    use cortex_m::peripheral::{DCB, DWT, SYST};

    /// The DWT's cycle counter, or SysTick where the DWT does not count (a debugger can turn
    /// trace off; QEMU's model has no DWT): the loop's time must run either way.
    #[derive(Clone, Copy, PartialEq, Eq)]
    pub enum Source {
        Dwt,
        SysTick,
    }

    pub fn start(mut syst: SYST, mut dcb: DCB, mut dwt: DWT) -> (Source, u32) {
        dcb.enable_trace();
        dwt.enable_cycle_counter();
        let t0 = DWT::cycle_count();
        for _ in 0..64 {
            cortex_m::asm::nop();
        }
        let source = if DWT::cycle_count() != t0 {
            Source::Dwt
        } else {
            syst.set_clock_source(SystClkSource::Core);
            syst.set_reload(0x00FF_FFFF);
            syst.clear_current();
            syst.enable_counter();
            Source::SysTick
        };
        core::mem::forget((syst, dcb, dwt));
        (source, read(source))
    }

    pub fn read(s: Source) -> u32 {
        match s {
            Source::Dwt => DWT::cycle_count(),
            Source::SysTick => SYST::get_current(),
        }
    }

    pub fn elapsed(s: Source, last: u32, now: u32) -> u32 {
        match s {
            Source::Dwt => now.wrapping_sub(last),
            // A 24-bit down-counter, read more often than it wraps (1 s at 16 MHz).
            Source::SysTick => last.wrapping_sub(now) & 0x00FF_FFFF,
        }
    }
}

/// The DWT's cycle counter, for bounded waits (whose poll cap ends them where it does not count).
#[cfg(feature = "nucleo-f446re")]
pub fn raw() -> u32 {
    cortex_m::peripheral::DWT::cycle_count()
}

impl Clock {
    /// Starts the counter; the core runs at `hz` (see [`Self::set_hz`]). Each board uses the
    /// counter it counts with and leaves the other peripherals alone.
    #[cfg(feature = "qemu")]
    pub fn start(
        syst: cortex_m::peripheral::SYST,
        _: cortex_m::peripheral::DCB,
        _: cortex_m::peripheral::DWT,
        hz: u32,
    ) -> Self {
        Self { last: source::start(syst), cycles: 0, hz }
    }

    /// What [`Self::cycles`] counts, for reports.
    #[cfg(feature = "qemu")]
    pub fn unit(&self) -> &'static str {
        "SysTick"
    }

    /// Starts the counter; the core runs at `hz` (see [`Self::set_hz`]). Each board uses the
    /// counter it counts with and leaves the other peripherals alone.
    #[cfg(feature = "nucleo-f446re")]
    pub fn start(
        syst: cortex_m::peripheral::SYST,
        dcb: cortex_m::peripheral::DCB,
        dwt: cortex_m::peripheral::DWT,
        hz: u32,
    ) -> Self {
        let (source, last) = source::start(syst, dcb, dwt);
        Self { source, last, cycles: 0, hz }
    }

    /// What [`Self::cycles`] counts, for reports.
    #[cfg(feature = "nucleo-f446re")]
    pub fn unit(&self) -> &'static str {
        match self.source {
            source::Source::Dwt => "DWT",
            source::Source::SysTick => "SysTick",
        }
    }

    /// The core clock once the board has set it up (a board left on its 16 MHz HSI counts time
    /// at 16 MHz).
    pub fn set_hz(&mut self, hz: u32) {
        self.hz = hz.max(1_000_000);
    }

    /// Core clock cycles since start.
    pub fn cycles(&mut self) -> u64 {
        #[cfg(feature = "qemu")]
        let (now, elapsed) = {
            let now = source::read();
            (now, source::elapsed(self.last, now))
        };
        #[cfg(feature = "nucleo-f446re")]
        let (now, elapsed) = {
            let now = source::read(self.source);
            (now, source::elapsed(self.source, self.last, now))
        };
        self.cycles += u64::from(elapsed);
        self.last = now;
        self.cycles
    }

    /// Microseconds since start.
    pub fn now_us(&mut self) -> u64 {
        self.cycles() / u64::from(self.hz / 1_000_000)
    }
}
