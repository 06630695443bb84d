//! Real-time pacing: absolute deadlines on CLOCK_MONOTONIC, SCHED_FIFO and locked memory when the
//! process may have them (and a line saying so when not), latency and overrun statistics.
//!
//! Overrun policy: deadlines stay on the original grid (step k is due at start + k·dt). A step
//! that starts late runs at once; if the loop falls more than one step behind, the lost deadlines
//! are counted as overruns and the next step waits for the next grid point, so the simulated
//! time never runs ahead of the wall clock and a stall never turns into a burst of catch-up steps.

use std::time::{Duration, Instant};

/// What the process got.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct RtSetup {
    /// SCHED_FIFO granted.
    pub sched_fifo: bool,
    /// mlockall granted.
    pub memory_locked: bool,
    /// Lines for the user.
    pub notes: Vec<String>,
}

/// Asks for SCHED_FIFO (priority 50) and locked memory; reports what was granted.
pub fn setup() -> RtSetup {
    let mut s = RtSetup::default();
    #[cfg(target_os = "linux")]
    {
        // SAFETY: plain syscalls on the calling process with valid arguments.
        #[allow(unsafe_code)]
        unsafe {
            let param = libc::sched_param { sched_priority: 50 };
            s.sched_fifo = libc::sched_setscheduler(0, libc::SCHED_FIFO, &param) == 0;
            s.memory_locked = libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) == 0;
        }
    }
    if !s.sched_fifo {
        s.notes.push("SCHED_FIFO not permitted: running with normal scheduling (timer slack 50 µs)".into());
    }
    if !s.memory_locked {
        s.notes.push("mlockall not permitted: memory may page".into());
    }
    s
}

/// Paces a loop at a fixed period.
#[derive(Debug)]
pub struct Pacer {
    start: Instant,
    period: Duration,
    next: u64,
    /// Wake-up lateness per step, µs (preallocated: no allocation while pacing).
    pub lateness_us: Vec<u32>,
    /// Deadlines missed.
    pub overruns: u64,
}

impl Pacer {
    /// A pacer for `steps` steps of `period`.
    pub fn new(period: Duration, steps: usize) -> Self {
        Self { start: Instant::now(), period, next: 0, lateness_us: Vec::with_capacity(steps), overruns: 0 }
    }

    /// Waits for the next deadline and records how late the wake-up was.
    pub fn wait(&mut self) {
        let due = self.start + self.period * self.next as u32;
        let now = Instant::now();
        if now < due {
            sleep_until(due);
        }
        let woke = Instant::now();
        let late = woke.saturating_duration_since(due);
        if self.lateness_us.len() < self.lateness_us.capacity() {
            self.lateness_us.push(late.as_micros().min(u128::from(u32::MAX)) as u32);
        }
        let behind = (late.as_nanos() / self.period.as_nanos().max(1)) as u64;
        if behind >= 1 {
            self.overruns += behind;
            self.next += behind;
        }
        self.next += 1;
    }
}

#[cfg(target_os = "linux")]
fn sleep_until(due: Instant) {
    // clock_nanosleep(TIMER_ABSTIME) on CLOCK_MONOTONIC: the deadline does not drift with the
    // time spent computing. Instant is CLOCK_MONOTONIC on Linux; take its offset from now.
    let now = Instant::now();
    let mut ts = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: clock_gettime writes into a valid timespec.
    #[allow(unsafe_code)]
    unsafe {
        libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts);
    }
    let wait = due.saturating_duration_since(now);
    let total = ts.tv_nsec as u128 + wait.subsec_nanos() as u128;
    let target = libc::timespec {
        tv_sec: ts.tv_sec + wait.as_secs() as libc::time_t + (total / 1_000_000_000) as libc::time_t,
        tv_nsec: (total % 1_000_000_000) as libc::c_long,
    };
    loop {
        // SAFETY: valid timespec pointers; a null remainder is allowed with TIMER_ABSTIME.
        #[allow(unsafe_code)]
        let r =
            unsafe { libc::clock_nanosleep(libc::CLOCK_MONOTONIC, libc::TIMER_ABSTIME, &target, std::ptr::null_mut()) };
        if r != libc::EINTR {
            break;
        }
    }
}

#[cfg(not(target_os = "linux"))]
fn sleep_until(due: Instant) {
    std::thread::sleep(due.saturating_duration_since(Instant::now()));
}

/// Percentile of sorted values.
pub fn percentile(sorted: &[u32], p: f64) -> u32 {
    if sorted.is_empty() {
        return 0;
    }
    let i = ((sorted.len() - 1) as f64 * p).round() as usize;
    sorted[i.min(sorted.len() - 1)]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_stall_counts_overruns_and_does_not_burst() {
        let mut p = Pacer::new(Duration::from_millis(2), 100);
        p.wait();
        std::thread::sleep(Duration::from_millis(9));
        p.wait();
        // Only lower bounds: a slow machine can only make the stall longer.
        assert!(p.overruns >= 3, "a 9 ms stall at 2 ms misses at least 3 deadlines: {}", p.overruns);
        assert_eq!(p.lateness_us.len(), 2);
        assert_eq!(percentile(&[1, 2, 3, 4, 100], 0.5), 3);
        assert_eq!(percentile(&[1, 2, 3, 4, 100], 1.0), 100);
    }
}
