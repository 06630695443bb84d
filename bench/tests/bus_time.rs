//! One bus model in both modes (issue 30): with the wire modelled, a lockstep step's frames take
//! their time on the bus as a real-time step's do, so a bus-load fault that starves the plant in
//! real time starves it in lockstep too — deterministically — instead of every frame of a step
//! being delivered within it whatever the load.

#![allow(clippy::unwrap_used)] // test code: a failed unwrap is a failed test

use std::path::Path;

use bench::metrics::Metric;
use bench::plan::Mode;
use bench::port::{BuiltinVirtual, calibration};
use bench::run::{Discard, RunOptions, RunResult, StopFlag, run};
use bench::scenario::Scenario;

fn babble(rate_per_ms: u32) -> Scenario {
    let text = format!(
        "[driver]\nbraking = {{ initial_speed_kph = 40, z = 0.3, cruise_s = 0.5 }}\n[run]\nduration_s = 2.5\n\
         [[fault]]\nkind = \"babble\"\nmessage = \"PlantChassis\"\nrate_per_ms = {rate_per_ms}\nfrom_s = 1.0\nuntil_s = 1.5\n"
    );
    Scenario::parse(&text, "babble.toml", Path::new(".")).unwrap()
}

fn go(scn: &Scenario, mode: Mode, bitrate: Option<u32>) -> RunResult {
    let mut port = BuiltinVirtual::new(calibration(&scn.plant), scn.run.strategy.strategy(), bitrate);
    let opts = RunOptions { mode, seed: 1, rate_hz: 1000.0, progress: false };
    run(scn, &opts, &mut port, &mut Discard, &StopFlag::default()).unwrap()
}

fn starved(r: &RunResult) -> (f64, f64) {
    (r.metrics.get(Metric::TimingLateCommands).unwrap(), r.metrics.get(Metric::PlantSafeStateS).unwrap())
}

#[test]
fn a_babble_the_wire_cannot_carry_starves_the_plant_in_lockstep_as_in_real_time() {
    // 8 frames a millisecond on PlantChassis (the most a scenario may ask): 1.08 ms of wire
    // time a 1 ms step at 1 Mbit/s before the plant's own frames and the answer.
    let scn = babble(8);
    let lockstep = go(&scn, Mode::Lockstep, Some(1_000_000));
    let realtime = go(&scn, Mode::Realtime, Some(1_000_000));
    let (late_l, safe_l) = starved(&lockstep);
    let (late_r, safe_r) = starved(&realtime);
    // Both modes see the commands arrive late and the plant fall back while the babble lasts …
    assert!(late_l > 100.0 && late_r > 100.0, "late commands: lockstep {late_l}, real time {late_r}");
    assert!(safe_l > 0.1 && safe_r > 0.1, "safe state: lockstep {safe_l} s, real time {safe_r} s");
    // … by a comparable amount. Not the same: the real-time controller steps on its own clock
    // and sends every millisecond, the lockstep one waits for its tick, which queues behind the
    // babble in the plant's transmit queue, so lockstep starves somewhat more (273 against 164
    // late commands of the 500 steps of the babble when this was written).
    assert!(late_l <= 2.0 * late_r && late_r <= 2.0 * late_l, "lockstep {late_l}, real time {late_r}");
    // Without the wire model every frame of a step arrives within it: nothing is late.
    let (late_none, _) = starved(&go(&scn, Mode::Lockstep, None));
    assert_eq!(late_none, 0.0);
    // The same babble at a rate the wire carries is tolerated in both modes.
    let light = babble(1);
    assert_eq!(starved(&go(&light, Mode::Lockstep, Some(1_000_000))).0, 0.0);
}

#[test]
fn a_lockstep_run_on_the_timed_bus_is_deterministic() {
    let scn = babble(8);
    let a = go(&scn, Mode::Lockstep, Some(1_000_000));
    let b = go(&scn, Mode::Lockstep, Some(1_000_000));
    assert_eq!(a.metrics, b.metrics);
}
