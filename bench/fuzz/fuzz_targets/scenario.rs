//! libFuzzer over the scenario loader and a bounded run: `cd bench && RUSTC_BOOTSTRAP=1 cargo fuzz
//! run scenario -s none` (seed corpus: the shipped scenarios, `-- ../scenarios`).
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    // Every tenth input that parses is also run, so most of the budget goes to the parser.
    let run_it = data.first().is_some_and(|b| b % 10 == 0);
    bench::fuzzing::scenario_case(data, run_it);
});
