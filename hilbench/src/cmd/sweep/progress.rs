//! A sweep's progress: a bar redrawn in place on a terminal, and off one (a Slurm or CI log) a
//! line every `--progress-every` seconds, so a long campaign shows where it is either way.

use std::io::Write;
use std::time::{Duration, Instant};

use super::manifest::Counts;

/// How often the bar is redrawn at most.
const BAR_EVERY: Duration = Duration::from_millis(200);

/// Shows progress on stderr.
pub struct Progress {
    tty: bool,
    every: Option<Duration>,
    total: u64,
    started: Instant,
    last: Instant,
}

impl Progress {
    /// For a share of `total` points.
    pub fn new(total: u64, tty: bool, every: Option<Duration>) -> Self {
        let now = Instant::now();
        Progress { tty, every, total, started: now, last: now }
    }

    /// How long the caller may wait before [`Progress::tick`] has something to show.
    pub fn next_in(&self) -> Duration {
        let period = if self.tty { Some(BAR_EVERY) } else { self.every };
        period.map_or(Duration::from_secs(3600), |p| p.saturating_sub(self.last.elapsed()))
    }

    /// Shows the counts if it is time to.
    pub fn tick(&mut self, c: &Counts) {
        if self.next_in().is_zero() {
            self.show(c);
        }
    }

    fn show(&mut self, c: &Counts) {
        self.last = Instant::now();
        let mut err = std::io::stderr().lock();
        if self.tty {
            let width = 30;
            let filled =
                c.rows.saturating_mul(width as u64).checked_div(self.total).map_or(width, |f| (f as usize).min(width));
            let _ = write!(err, "\r[{}{}] {}", "#".repeat(filled), " ".repeat(width - filled), self.line(c));
        } else if self.every.is_some() {
            let _ = writeln!(err, "hilbench: sweep: {}", self.line(c));
        }
    }

    fn line(&self, c: &Counts) -> String {
        let elapsed = self.started.elapsed().as_secs_f64();
        let rate = if elapsed > 0.0 { c.rows as f64 / elapsed } else { 0.0 };
        let left = if rate > 0.0 && self.total > c.rows {
            format!(", about {} left", duration((self.total - c.rows) as f64 / rate))
        } else {
            String::new()
        };
        format!(
            "{} of {} points ({:.1} %), {} failed, {} not completed, {:.2} points/s{left}",
            c.rows,
            self.total,
            if self.total == 0 { 100.0 } else { 100.0 * c.rows as f64 / self.total as f64 },
            c.failed,
            c.not_completed,
            rate
        )
    }

    /// Ends the bar's line (a terminal's last redraw shows the final counts).
    pub fn finish(&mut self, c: &Counts) {
        if self.tty {
            self.show(c);
            eprintln!();
        }
    }
}

/// `42 s`, `3 min`, `2.5 h`.
fn duration(s: f64) -> String {
    if s < 90.0 {
        format!("{s:.0} s")
    } else if s < 5400.0 {
        format!("{:.0} min", s / 60.0)
    } else {
        format!("{:.1} h", s / 3600.0)
    }
}
