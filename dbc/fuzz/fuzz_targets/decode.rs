#![no_main]
//! libFuzzer target for the run-time decoder: `cargo fuzz run decode` from dbc/ (see fuzz/body.rs).

use std::sync::OnceLock;

include!("../body.rs");

libfuzzer_sys::fuzz_target!(|input: &[u8]| {
    static DECODER: OnceLock<dbc::runtime::Decoder> = OnceLock::new();
    fuzz_one(DECODER.get_or_init(dbc::runtime::Decoder::regen), input);
});
