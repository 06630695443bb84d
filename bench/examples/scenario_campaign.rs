//! A fuzz campaign of the shipped scenarios without libFuzzer: `cargo run --release -p bench
//! --example scenario_campaign -- CASES RUNS` mutates every file of scenarios/ CASES times in
//! all (parse and validate) and runs RUNS of the accepted mutations for 0.3 s simulated each;
//! a panic aborts with the case's index. Prints the counts (BENCHMARKS.md).
#![allow(clippy::unwrap_used)] // a campaign tool: a bad argument or folder is a crash to see

use std::time::Instant;

use bench::fuzzing::{Case, mutate, scenario_case};

fn main() {
    let mut args = std::env::args().skip(1);
    let cases: u64 = args.next().map_or(100_000, |a| a.parse().unwrap());
    let runs: u64 = args.next().map_or(1_000, |a| a.parse().unwrap());
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios");
    let mut files: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .map(|p| std::fs::read_to_string(p).unwrap())
        .collect();
    files.sort();
    let t0 = Instant::now();
    let (mut rejected, mut accepted, mut ran, mut not_text) = (0u64, 0u64, 0u64, 0u64);
    for i in 0..cases {
        let text = mutate(&files[(i % files.len() as u64) as usize], i);
        let run_it = ran < runs;
        match scenario_case(text.as_bytes(), run_it) {
            Case::Rejected => rejected += 1,
            Case::Accepted => accepted += 1,
            Case::Ran => ran += 1,
            Case::NotText => not_text += 1,
        }
    }
    println!(
        "{cases} cases over {} scenarios in {:.1} s: {rejected} rejected, {accepted} accepted, {ran} run ({} s simulated each), {not_text} not text; 0 panics",
        files.len(),
        t0.elapsed().as_secs_f64(),
        bench::fuzzing::RUN_S
    );
}
