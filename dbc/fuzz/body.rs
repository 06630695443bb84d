// The fuzz target's body, shared by the libFuzzer target (fuzz/fuzz_targets/decode.rs) and the
// stable-toolchain run in tests/fuzz_body.rs, so the same invariants are checked both ways.
//
// Input layout: byte 0 picks the id (an id of regen.dbc, or any 11/29-bit id), byte 1 the payload
// length, the rest is the payload; the whole input is also fed to the candump line parser as text.

/// Returns whether the input decoded as a message.
fn fuzz_one(decoder: &dbc::runtime::Decoder, input: &[u8]) -> bool {
    use dbc::messages::Message;
    let Some((&sel, rest)) = input.split_first() else { return false };
    let Some((&len, payload)) = rest.split_first() else { return false };
    let len = usize::from(len % 10).min(payload.len());
    let data = &payload[..len];
    let messages = &decoder.database().messages;
    let id = if usize::from(sel) < messages.len() * 20 {
        let m = &messages[usize::from(sel) % messages.len()];
        m.can_id().expect("regen.dbc's ids fit their format")
    } else {
        let raw = u32::from_le_bytes([sel, *payload.first().unwrap_or(&0), *payload.get(1).unwrap_or(&0), 0]);
        if sel & 1 == 1 {
            embedded_can::Id::Extended(embedded_can::ExtendedId::new(raw & 0x7FF).expect("11 bits fit 29"))
        } else {
            embedded_can::Id::Standard(embedded_can::StandardId::new((raw & 0x7FF) as u16).expect("11 bits"))
        }
    };
    let ok = match decoder.decode(id, data) {
        Ok(decoded) => {
            assert_eq!(data.len(), decoded.message.size, "decoded a frame of the wrong length");
            // Writing every decoded raw value back reproduces the payload bit for bit where
            // signals are, and leaves the rest alone: extraction and insertion are inverses.
            let mut again = data.to_vec();
            for (sig, d) in decoded.message.signals.iter().zip(&decoded.signals) {
                dbc::bits::insert(&mut again, &sig.layout, d.raw);
                assert_eq!(dbc::bits::extract(&again, &sig.layout), d.raw);
                assert!(d.value.is_finite());
            }
            assert_eq!(again, data);
            // The generated codec agrees with the run-time decoder on every signal.
            let typed = Message::decode(id, data).expect("generated codec decodes what the runtime decodes");
            for d in &decoded.signals {
                assert_eq!(typed.signal(d.name), Some(d.value));
            }
            true
        }
        Err(_) => {
            assert!(Message::decode(id, data).is_err(), "runtime rejected what the codec accepts");
            false
        }
    };
    if let Ok(text) = core::str::from_utf8(input)
        && let Ok(frame) = dbc::candump::parse_line(text)
    {
        assert!(frame.data.len() <= 8);
        // An error frame's id holds its class bits (CAN_ERR_MASK, 29 bits), not an 11-bit id.
        assert!(frame.id <= if frame.extended || frame.error { 0x1FFF_FFFF } else { 0x7FF });
        assert!(!(frame.error && (frame.extended || frame.remote)));
    }
    ok
}
