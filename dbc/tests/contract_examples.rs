//! The worked examples of docs/board-contract.md ("E2E protection"), checked against the codec, so
//! a board author who reproduces them byte for byte has the CRC, the counter and the layout right.

use dbc::messages::{EcuFast, EcuFastMode, PlantSession, PlantSessionCommand, PlantSessionSessionMode};

fn hex(b: &[u8]) -> String {
    b.iter().map(|x| format!("{x:02X}")).collect::<Vec<_>>().join(" ")
}

#[test]
fn the_ecu_fast_example_encodes_as_the_contract_prints_it() {
    let mut m = EcuFast::new();
    m.set_mode(EcuFastMode::Regen)
        .set_boost_duty(0.42)
        .unwrap()
        .set_regen_current_cmd_a(120.0)
        .unwrap()
        .set_drive_torque_req_nm(0.0)
        .unwrap()
        .set_step_echo_raw(7)
        .unwrap();
    m.protect(3);
    assert_eq!(hex(m.bytes()), "36 23 68 10 58 02 00 07");
    assert_eq!(m.check_e2e(), dbc::e2e::E2eCheck::Ok { counter: 3 });
}

#[test]
fn the_plant_session_example_encodes_as_the_contract_prints_it() {
    let mut m = PlantSession::new();
    m.set_command(PlantSessionCommand::Start)
        .set_session_mode(PlantSessionSessionMode::Lockstep)
        .set_session_id_raw(1)
        .unwrap()
        .set_step_length_us(1000.0)
        .unwrap()
        .set_protocol_major_raw(2)
        .unwrap()
        .set_protocol_minor_raw(0)
        .unwrap()
        .set_msg_set_major_raw(2)
        .unwrap()
        .set_msg_set_minor_raw(0)
        .unwrap();
    m.protect(0);
    assert_eq!(hex(m.bytes()), "89 40 01 E8 03 02 02 00");
}

#[test]
fn the_check_value_is_the_published_one() {
    assert_eq!(dbc::e2e::crc8_sae_j1850(b"123456789"), 0x4B);
}
