#![allow(clippy::unwrap_used)] // test code: a failed unwrap is a failed test

use std::io::Write;
use std::path::Path;

use super::*;
use crate::port::{BuiltinVirtual, calibration};
use crate::run::{RunOptions, StopFlag, run};

/// A writer that fails once `room` bytes are written, like a disk filling up.
struct FullDisk {
    room: usize,
}

impl Write for FullDisk {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        if buf.len() > self.room {
            self.room = 0;
            return Err(std::io::Error::new(std::io::ErrorKind::StorageFull, "no space left on device"));
        }
        self.room -= buf.len();
        Ok(buf.len())
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

fn scenario() -> Scenario {
    Scenario::parse("[driver]\ncycle = \"ece15\"\n", "disk.toml", Path::new(".")).unwrap()
}

#[test]
fn a_full_disk_ends_the_run_as_output_failed_not_as_a_verdict() {
    let scn = scenario();
    let mut port = BuiltinVirtual::new(calibration(&scn.plant), scn.run.strategy.strategy(), None);
    let frames: Box<dyn Write + Send> = Box::new(FullDisk { room: 200_000 });
    let mut ev =
        Evidence::with_writers(Path::new("/nonexistent"), Some(frames), Box::new(std::io::sink()), "vbus0", 10);
    let opts = RunOptions { mode: crate::plan::Mode::Lockstep, seed: 1, rate_hz: 1000.0, progress: false };
    let r = run(&scn, &opts, &mut port, &mut ev, &StopFlag::default()).unwrap();
    match &r.status {
        Status::OutputFailed(e) => {
            let why = e.to_string();
            assert!(matches!(*e.source, BenchError::Output { .. }), "{e:?}");
            assert!(why.contains("frames.log") && why.contains("no space"), "{why}");
        }
        other => panic!("{other:?}"),
    }
    assert!(!r.passed());
    assert!(r.timing.sim_s > 0.0 && r.timing.sim_s < 195.0, "stopped where the disk filled: {}", r.timing.sim_s);
}

#[test]
fn the_plot_buffer_stays_bounded_and_spans_the_run() {
    let scn = scenario();
    let mut port = BuiltinVirtual::new(calibration(&scn.plant), scn.run.strategy.strategy(), None);
    let mut ev = Evidence::with_writers(Path::new("."), None, Box::new(std::io::sink()), "vbus0", 1);
    let opts = RunOptions { mode: crate::plan::Mode::Lockstep, seed: 1, rate_hz: 1000.0, progress: false };
    run(&scn, &opts, &mut port, &mut ev, &StopFlag::default()).unwrap();
    let t = ev.plot_table();
    assert!(t.len() <= PLOT_ROWS && t.len() > PLOT_ROWS / 4, "{} rows", t.len());
    let times = t.col(Column::TS);
    assert_eq!(times[0], 0.0);
    assert!(*times.last().unwrap() > 190.0, "the last rows are near the end: {}", times.last().unwrap());
    assert!(times.windows(2).all(|w| w[1] > w[0]));
}
