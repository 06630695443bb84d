//! Links the codec, the controller and the ECU node (with the link crate's no_std part) into a
//! `no_std`, no-alloc artefact, as STM32 firmware would.
#![no_std]

use dbc::messages::{EcuFast, EcuFastMode, Message};

/// Encodes a regen command the way firmware does; returns the CRC byte (keeps the code alive).
#[unsafe(no_mangle)]
pub extern "C" fn nostd_check_encode(duty: f64) -> u8 {
    let mut m = EcuFast::new();
    m.set_mode(EcuFastMode::Regen);
    if m.set_boost_duty(duty).is_err() {
        return 0;
    }
    m.protect(1);
    match Message::decode(EcuFast::ID, m.bytes()) {
        Ok(msg) => msg.bytes()[0],
        Err(_) => 0,
    }
}

/// Runs one controller step the way firmware does; returns the duty (keeps the code alive).
#[unsafe(no_mangle)]
pub extern "C" fn nostd_check_control(brake_pct: f32) -> f32 {
    let mut c = controller::Controller::new(controller::Params::default(), controller::Strategy::Paper);
    let inputs = controller::Inputs { brake_pedal_pct: brake_pct, soc: 0.5, ..Default::default() };
    c.step(&inputs, 1e-3).boost_duty
}

/// Runs the ECU node on one lockstep tick the way firmware does; returns how many frames it
/// answers with (keeps the code alive).
#[unsafe(no_mangle)]
pub extern "C" fn nostd_check_node(step: u32) -> u32 {
    let mut node = ecu::EcuNode::new(controller::Strategy::Paper);
    node.start_session(ecu::SessionStart::new(1, true, 1000));
    let tick = firmware_link::lockstep::tick_frame(step, false, 0);
    node.receive(0, &tick).len() as u32 + node.poll(20_000).len() as u32
}

#[panic_handler]
fn panic(_: &core::panic::PanicInfo) -> ! {
    loop {}
}
