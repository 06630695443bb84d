//! The body of the scenario fuzz target, shared by `bench/fuzz` (libFuzzer), the mutation test
//! over the shipped scenarios, and the campaign example: whatever the bytes, loading a scenario
//! either fails with problems or yields a scenario that runs — bounded to [`RUN_S`] of simulated
//! time here — to a result, never a panic, a hang or a runaway allocation.

use std::path::Path;

use crate::port::{BuiltinVirtual, calibration};
use crate::run::{Discard, RunOptions, StopFlag, run};
use crate::scenario::Scenario;

/// Simulated time a fuzzed scenario runs for, s.
pub const RUN_S: f64 = 0.3;

/// What one case did.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Case {
    /// Not UTF-8, or more than the file limit.
    NotText,
    /// The validator refused it.
    Rejected,
    /// Accepted and run (bounded).
    Ran,
    /// Accepted, not run (`run` was false).
    Accepted,
}

/// Parses `data` as a scenario and, if `run_it`, runs it for [`RUN_S`].
pub fn scenario_case(data: &[u8], run_it: bool) -> Case {
    if data.len() as u64 > crate::scenario::MAX_FILE_BYTES {
        return Case::NotText;
    }
    let Ok(text) = std::str::from_utf8(data) else { return Case::NotText };
    let Ok(mut scn) = Scenario::parse(text, "fuzz.toml", Path::new("/nonexistent")) else { return Case::Rejected };
    if !run_it {
        return Case::Accepted;
    }
    scn.run.duration_s = Some(scn.duration_s().min(RUN_S));
    let step_us = (1e6 / scn.run.rate_hz).round() as u64;
    let mut port =
        BuiltinVirtual::with_step(calibration(&scn.plant), scn.run.strategy.strategy(), Some(1_000_000), step_us);
    let opts =
        RunOptions { mode: crate::plan::Mode::Lockstep, seed: scn.seed, rate_hz: scn.run.rate_hz, progress: false };
    // Errors are results too (a plant the validator let through but `Plant::new` refused would be
    // a validator gap, not a crash); only a panic fails the case.
    let _ = run(&scn, &opts, &mut port, &mut Discard, &StopFlag::default());
    Case::Ran
}

/// Deterministic mutations of a scenario text, as a fuzzer would make them: values replaced by
/// hostile numbers, lines dropped or doubled, bytes flipped. `i` picks the mutation.
pub fn mutate(text: &str, i: u64) -> String {
    const HOSTILE: &[&str] = &[
        "nan",
        "inf",
        "-inf",
        "0",
        "-1",
        "1e300",
        "-1e300",
        "1e-300",
        "4.3e9",
        "86401",
        "1e-12",
        "2",
        "0.5",
        "100",
        "\"\"",
        "\"x\"",
        "[]",
        "{}",
        "true",
        "18446744073709551615",
        "-9223372036854775808",
    ];
    let mut r = crate::faults::Rng::new(i ^ 0x5CE7_A210);
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    if lines.is_empty() {
        return String::new();
    }
    let n = 1 + (r.next_u64() % 3) as usize;
    for _ in 0..n {
        let k = (r.next_u64() % lines.len() as u64) as usize;
        match r.next_u64() % 5 {
            0 | 1 => {
                // Replace a value after '=' (or inside an inline table) with a hostile one.
                let line = &lines[k];
                let eqs: Vec<usize> = line.match_indices('=').map(|(p, _)| p).collect();
                if let Some(&p) = eqs.get((r.next_u64() % eqs.len().max(1) as u64) as usize) {
                    let end = line[p + 1..].find([',', '}']).map_or(line.len(), |e| p + 1 + e);
                    let v = HOSTILE[(r.next_u64() % HOSTILE.len() as u64) as usize];
                    lines[k] = format!("{} {v}{}", &line[..=p], &line[end..]);
                }
            }
            2 => {
                lines.remove(k);
                if lines.is_empty() {
                    return String::new();
                }
            }
            3 => {
                let l = lines[k].clone();
                lines.insert(k, l);
            }
            _ => {
                let mut b = lines[k].clone().into_bytes();
                if !b.is_empty() {
                    let j = (r.next_u64() % b.len() as u64) as usize;
                    b[j] = b[j].wrapping_add(1 + (r.next_u64() % 94) as u8) % 128;
                }
                lines[k] = String::from_utf8_lossy(&b).into_owned();
            }
        }
    }
    lines.join("\n") + "\n"
}
