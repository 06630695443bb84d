//! The generated codec against its reviewed snapshot: a change to the generator or to regen.dbc
//! shows as a diff of `dbc/tests/golden/messages.rs.txt` in review, not only as behaviour.
//! After a deliberate change: `HILBENCH_BLESS=1 cargo test -p dbc --test generated_snapshot`, then
//! read the diff.

#![allow(clippy::unwrap_used)] // test code: a failed unwrap is a failed test

const GENERATED: &str = include_str!(concat!(env!("OUT_DIR"), "/messages.rs"));
const GOLDEN: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/golden/messages.rs.txt");

#[test]
fn the_generated_code_is_its_reviewed_snapshot() {
    if std::env::var_os("HILBENCH_BLESS").is_some() {
        std::fs::write(GOLDEN, GENERATED).unwrap();
        return;
    }
    let golden = std::fs::read_to_string(GOLDEN).unwrap();
    if let Some((i, (g, s))) = GENERATED.lines().zip(golden.lines()).enumerate().find(|(_, (g, s))| g != s) {
        panic!(
            "generated messages.rs differs from {GOLDEN} at line {}:\n  generated: {g}\n  snapshot:  {s}\nrerun with HILBENCH_BLESS=1 and review the diff",
            i + 1
        );
    }
    assert_eq!(
        GENERATED.lines().count(),
        golden.lines().count(),
        "generated messages.rs and {GOLDEN} differ in length; rerun with HILBENCH_BLESS=1 and review the diff"
    );
}
