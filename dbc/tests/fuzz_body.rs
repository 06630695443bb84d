//! The fuzz target's body on the stable toolchain: a seeded stream of random and structured
//! inputs, so CI checks the decoder's invariants even where libFuzzer cannot run.

include!("../fuzz/body.rs");

#[test]
fn fuzz_body_holds_on_seeded_random_inputs() {
    let decoder = dbc::runtime::Decoder::regen();
    let mut state = 0x5EED_2026_1213_u64;
    let mut next = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        state
    };
    let mut decoded = 0u32;
    for i in 0..200_000u32 {
        let len = (next() % 16) as usize;
        let mut input: Vec<u8> = (0..len).map(|_| next() as u8).collect();
        if i % 7 == 0 && input.len() > 2 {
            // Steer some inputs to the right length for a regen.dbc message.
            input[1] = decoder.database().messages[usize::from(input[0]) % 10].size as u8;
        }
        decoded += u32::from(fuzz_one(&decoder, &input));
    }
    assert!(decoded > 5_000, "only {decoded} inputs reached the decode path");
    // The last two: libFuzzer's finds after error frames were parsed (an error class above 0x7FF;
    // an error frame written as a remote request).
    for line in [
        "(1.0) vcan0 080#0011223344556677",
        "(1.0) vcan0 1FFFFFFF#",
        "(1e308) x 7FF#R",
        "  (4)\x0b[\n25550554#",
        "(2)\n'\n340eee17#R",
    ] {
        let _ = fuzz_one(&decoder, line.as_bytes());
    }
}
