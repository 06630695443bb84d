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
    /// `/dev/cpu_dma_latency` held at 0 µs for the run.
    pub cpu_dma_latency_zero: bool,
    /// Lines for the user.
    pub notes: Vec<String>,
}

/// A PM QoS request holding `/dev/cpu_dma_latency` at 0 µs while alive: the CPUs stay out of the
/// idle states whose exit latency would show up as wake-up lateness (cyclictest holds the same
/// request; issue 14 measured the bench's p50/p99 at 2.1×/3.6× cyclictest's without it, and
/// tools/bench-rt 1.17×/1.17× with it).
/// Dropping it closes the file, which withdraws the request.
#[derive(Debug)]
pub struct DmaLatency {
    _file: std::fs::File,
}

/// Opens `/dev/cpu_dma_latency` and asks for 0 µs (needs write access: root, or a udev rule).
pub fn hold_cpu_dma_latency() -> std::io::Result<DmaLatency> {
    use std::io::Write as _;
    let mut file = std::fs::OpenOptions::new().write(true).open("/dev/cpu_dma_latency")?;
    file.write_all(&0i32.to_ne_bytes())?;
    Ok(DmaLatency { _file: file })
}

/// The 0 µs request, or the line that says why there is none.
fn dma_request() -> (Option<DmaLatency>, Option<String>) {
    match hold_cpu_dma_latency() {
        Ok(d) => (Some(d), None),
        Err(e) => (
            None,
            Some(format!("/dev/cpu_dma_latency not held at 0 ({e}): deep CPU idle states may add wake-up latency")),
        ),
    }
}

/// What the process as a whole was granted, asked once: locked memory (mlockall, which also
/// locks every later allocation) and the 0 µs DMA latency request, held for the process's life.
struct ProcessRt {
    memory_locked: bool,
    dma: Option<DmaLatency>,
    dma_note: Option<String>,
}

static PROCESS_RT: std::sync::OnceLock<ProcessRt> = std::sync::OnceLock::new();

/// Asks for SCHED_FIFO (priority 50) for the calling thread, and once per process for locked
/// memory and a 0 µs DMA latency; reports what was granted. Calling it again is cheap: the
/// process-wide part is done the first time (the bench does it before a real-time board joins
/// its session, the run loop again when it starts), the scheduler call is per thread.
pub fn setup() -> RtSetup {
    let p = PROCESS_RT.get_or_init(|| {
        let (dma, dma_note) = dma_request();
        #[cfg(target_os = "linux")]
        // SAFETY: a plain syscall on the calling process with valid flags.
        #[allow(unsafe_code)]
        let memory_locked = unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) == 0 };
        #[cfg(not(target_os = "linux"))]
        let memory_locked = false;
        ProcessRt { memory_locked, dma, dma_note }
    });
    let mut s = RtSetup { memory_locked: p.memory_locked, cpu_dma_latency_zero: p.dma.is_some(), ..RtSetup::default() };
    s.notes.extend(p.dma_note.clone());
    #[cfg(target_os = "linux")]
    {
        // SAFETY: a plain syscall on the calling thread with a valid parameter.
        #[allow(unsafe_code)]
        unsafe {
            let param = libc::sched_param { sched_priority: 50 };
            s.sched_fifo = libc::sched_setscheduler(0, libc::SCHED_FIFO, &param) == 0;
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

/// Wake-up lateness, µs: a histogram with 1 µs bins up to 100 ms and the exact maximum, so its
/// memory is fixed (400 KB) however long the run, and percentiles are exact below 100 ms.
#[derive(Clone, Debug)]
pub struct Histogram {
    bins: Vec<u32>,
    count: u64,
    max_us: u32,
}

/// Bins of [`Histogram`] (1 µs each).
pub const HISTOGRAM_BINS: usize = 100_000;

impl Default for Histogram {
    fn default() -> Self {
        Self { bins: vec![0; HISTOGRAM_BINS], count: 0, max_us: 0 }
    }
}

impl Histogram {
    /// Adds a sample.
    pub fn add(&mut self, us: u32) {
        let i = (us as usize).min(HISTOGRAM_BINS - 1);
        self.bins[i] = self.bins[i].saturating_add(1);
        self.count += 1;
        self.max_us = self.max_us.max(us);
    }

    /// Samples taken.
    pub fn count(&self) -> u64 {
        self.count
    }

    /// The largest sample.
    pub fn max_us(&self) -> Option<u32> {
        (self.count > 0).then_some(self.max_us)
    }

    /// The `p`-quantile (nearest rank), or `None` with no samples; a quantile in the last bin
    /// is the maximum.
    pub fn quantile(&self, p: f64) -> Option<u32> {
        if self.count == 0 {
            return None;
        }
        let rank = ((self.count - 1) as f64 * p.clamp(0.0, 1.0)).round() as u64;
        let mut seen = 0u64;
        for (i, &n) in self.bins.iter().enumerate() {
            seen += u64::from(n);
            if seen > rank {
                return Some(if i == HISTOGRAM_BINS - 1 { self.max_us } else { i as u32 });
            }
        }
        Some(self.max_us)
    }
}

/// Paces a loop at a fixed period.
#[derive(Debug)]
pub struct Pacer {
    start: Instant,
    period: Duration,
    next: u64,
    /// Wake-up lateness (fixed memory: no allocation while pacing).
    pub lateness: Histogram,
    /// Deadlines missed: steps that woke a period or more after their deadline (at most one a
    /// step, so never more than the steps run).
    pub overruns: u64,
    /// Periods skipped because a step woke that late (a step one and a half periods late skips
    /// one): what the plant did not step through in real time.
    pub missed_periods: u64,
    /// The last wake-up's lateness, µs.
    pub last_late_us: u32,
}

impl Pacer {
    /// A pacer of `period`, starting now.
    pub fn new(period: Duration) -> Self {
        Self {
            start: Instant::now(),
            period,
            next: 0,
            lateness: Histogram::default(),
            overruns: 0,
            missed_periods: 0,
            last_late_us: 0,
        }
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
        self.last_late_us = late.as_micros().min(u128::from(u32::MAX)) as u32;
        self.lateness.add(self.last_late_us);
        let behind = (late.as_nanos() / self.period.as_nanos().max(1)) as u64;
        if behind >= 1 {
            self.overruns += 1;
            self.missed_periods += behind;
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

#[cfg(test)]
mod tests {
    use super::*;

    /// The kernel's current PM QoS DMA latency target, µs (reading the file returns it).
    fn dma_latency_now() -> Option<i32> {
        let mut b = [0u8; 4];
        std::io::Read::read_exact(&mut std::fs::File::open("/dev/cpu_dma_latency").ok()?, &mut b).ok()?;
        Some(i32::from_ne_bytes(b))
    }

    #[test]
    fn the_dma_latency_request_holds_while_alive_and_is_reported_when_refused() {
        // Not setup() itself: it would make this test thread SCHED_FIFO and lock the harness's memory.
        match dma_request() {
            (Some(guard), note) => {
                assert_eq!(note, None);
                assert_eq!(dma_latency_now(), Some(0), "held at 0 while the guard lives");
                drop(guard);
                // Released: back to whatever other processes ask for (not 0 unless one holds it).
                eprintln!("after release: {:?} µs", dma_latency_now());
            }
            (None, note) => {
                let note = note.unwrap_or_default();
                assert!(note.starts_with("/dev/cpu_dma_latency not held at 0 ("), "{note}");
                eprintln!("not permitted here: {note}");
            }
        }
    }

    #[test]
    fn a_stall_counts_overruns_and_does_not_burst() {
        let mut p = Pacer::new(Duration::from_millis(2));
        p.wait();
        std::thread::sleep(Duration::from_millis(9));
        p.wait();
        // Only lower bounds: a slow machine can only make the stall longer.
        let missed = p.missed_periods;
        assert!(missed >= 3, "a 9 ms stall at 2 ms skips at least 3 periods: {missed}");
        assert!(p.overruns >= 1 && p.overruns <= 2, "one late step (two on a very slow machine): {}", p.overruns);
        assert!(p.lateness.max_us().unwrap() >= 7_000, "the stall is in the lateness");
        // No burst: the next wait sleeps to the next grid point instead of returning at once.
        let before = Instant::now();
        p.wait();
        p.wait();
        assert!(before.elapsed() >= Duration::from_millis(2), "two waits after a stall span a period");
        assert_eq!(p.lateness.count(), 4);
    }

    #[test]
    fn histogram_quantiles_are_nearest_rank() {
        let mut h = Histogram::default();
        assert_eq!(h.quantile(0.5), None);
        for v in [1, 2, 3, 4, 100] {
            h.add(v);
        }
        assert_eq!(h.quantile(0.5), Some(3));
        assert_eq!(h.quantile(1.0), Some(100));
        assert_eq!(h.quantile(0.0), Some(1));
        h.add(5_000_000);
        assert_eq!(h.max_us(), Some(5_000_000));
        assert_eq!(h.quantile(1.0), Some(5_000_000), "past the last bin: the exact maximum");
    }
}
