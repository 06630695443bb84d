//! Links the codec into a `no_std`, no-alloc artefact, as STM32 firmware would.
#![no_std]

use regen_dbc::messages::{EcuFast, EcuFastMode, Message};

/// Encodes a regen command the way firmware does; returns the CRC byte (keeps the code alive).
#[unsafe(no_mangle)]
pub extern "C" fn nostd_check_encode(duty: f64) -> u8 {
    let mut m = EcuFast::new();
    m.set_mode(EcuFastMode::Regen);
    if m.set_boost_duty(duty).is_err() {
        return 0;
    }
    m.protect(1);
    match Message::decode(EcuFast::ID, false, m.bytes()) {
        Ok(msg) => msg.bytes()[0],
        Err(_) => 0,
    }
}

#[panic_handler]
fn panic(_: &core::panic::PanicInfo) -> ! {
    loop {}
}
