//! Waiting for a hardware flag without the possibility of waiting for ever.
//!
//! A register poll that never ends is how a board with a missing crystal or transceiver hangs at
//! boot with nothing on its UART. [`wait_until`] polls with two bounds: a deadline on a free
//! running cycle counter, and a cap on the number of polls — the cap alone makes it terminate even
//! when the counter does not run (an emulator without a DWT, a clock tree gone wrong).

/// How a wait ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Waited {
    /// The flag came, after this many counter cycles.
    Ready(u32),
    /// It did not: this many cycles and `polls` polls passed.
    TimedOut {
        /// Counter cycles waited.
        cycles: u32,
        /// Polls made.
        polls: u32,
    },
}

impl Waited {
    /// Whether the flag came.
    pub fn is_ready(&self) -> bool {
        matches!(self, Waited::Ready(_))
    }
}

/// Polls `ready` until it holds, `budget` cycles of `now` (a wrapping 32-bit counter) have
/// passed, or `max_polls` polls were made.
pub fn wait_until(
    budget: u32,
    max_polls: u32,
    mut now: impl FnMut() -> u32,
    mut ready: impl FnMut() -> bool,
) -> Waited {
    let t0 = now();
    let mut elapsed = 0;
    for polls in 0..max_polls {
        if ready() {
            return Waited::Ready(elapsed);
        }
        elapsed = now().wrapping_sub(t0);
        if elapsed > budget {
            return Waited::TimedOut { cycles: elapsed, polls: polls + 1 };
        }
    }
    if ready() { Waited::Ready(elapsed) } else { Waited::TimedOut { cycles: elapsed, polls: max_polls } }
}

#[cfg(test)]
mod tests {
    use core::cell::Cell;

    use super::*;

    #[test]
    fn returns_when_the_flag_comes() {
        let polls = Cell::new(0u32);
        let w = wait_until(
            1000,
            u32::MAX,
            || polls.get() * 10,
            || {
                polls.set(polls.get() + 1);
                polls.get() > 5
            },
        );
        assert_eq!(w, Waited::Ready(50));
    }

    #[test]
    fn gives_up_at_the_deadline_across_a_counter_wrap() {
        let t = Cell::new(u32::MAX - 100);
        let w = wait_until(
            1000,
            u32::MAX,
            || {
                t.set(t.get().wrapping_add(7));
                t.get()
            },
            || false,
        );
        assert!(matches!(w, Waited::TimedOut { cycles, .. } if cycles > 1000 && cycles < 1010), "{w:?}");
    }

    #[test]
    fn gives_up_after_the_poll_cap_when_the_counter_is_stopped() {
        let w = wait_until(1000, 500, || 42, || false);
        assert_eq!(w, Waited::TimedOut { cycles: 0, polls: 500 });
        assert!(!w.is_ready());
    }
}
