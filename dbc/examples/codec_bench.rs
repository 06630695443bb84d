//! The Rust side of `tools/bench-codec`: encode, protect, check and decode every message of
//! regen.dbc with the generated codec, over inputs written by `tools/bench_codec.py`, which runs the
//! same work through the C that `cantools generate_c_source` emits and compares the two.
//!
//! `codec_bench IN OUT`: IN holds, as little-endian f64, an iteration count and then for every
//! iteration, message (DBC order) and signal other than `Crc`/`AliveCounter` (DBC order) the
//! physical value to send (a value table's or a flag's raw number). OUT receives every encoded
//! payload and then every decoded value, so the driver can compare them with C's byte for byte.
//!
//! The work sits in one `#[inline(never)]` function, `codec_workload`, so callgrind can count just
//! it (`--toggle-collect=*codec_workload*`); reading and writing files is outside.

use std::process::ExitCode;

use dbc::CodecError;
use dbc::e2e::{E2eCheck, next_counter};
use dbc::messages::*;

/// Values per iteration: every signal of every message but the two E2E ones.
fn values_per_iteration() -> usize {
    MESSAGES.iter().map(|m| m.signals.len() - 2).sum()
}

/// Payload bytes per iteration.
fn bytes_per_iteration() -> usize {
    MESSAGES.iter().map(|m| usize::from(m.dlc)).sum()
}

enum Failure {
    Codec(CodecError),
    E2e(&'static str),
    Enum(&'static str, f64),
}

impl std::fmt::Display for Failure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Codec(e) => write!(f, "{e}"),
            Self::E2e(m) => write!(f, "{m}: E2E check failed on a frame just protected"),
            Self::Enum(s, raw) => write!(f, "{s}: {raw} is not in its value table"),
        }
    }
}

impl From<CodecError> for Failure {
    fn from(e: CodecError) -> Self {
        Self::Codec(e)
    }
}

/// Writes `bytes` at the cursor of `frames`.
fn put(frames: &mut [u8], at: &mut usize, bytes: &[u8]) {
    frames[*at..*at + bytes.len()].copy_from_slice(bytes);
    *at += bytes.len();
}

fn e2e_ok(check: E2eCheck, name: &'static str) -> Result<(), Failure> {
    if matches!(check, E2eCheck::Ok { .. }) { Ok(()) } else { Err(Failure::E2e(name)) }
}

fn variant<T>(raw: f64, from_raw: fn(i64) -> Option<T>, name: &'static str) -> Result<T, Failure> {
    from_raw(raw as i64).ok_or(Failure::Enum(name, raw))
}

/// One pass over every message per iteration: set every signal from its physical value
/// (range-checked), protect (counter and CRC), then from the payload bytes: check the CRC and
/// decode every signal to its physical value.
#[inline(never)]
fn codec_workload(inputs: &[f64], frames: &mut [u8], decoded: &mut [f64]) -> Result<(), Failure> {
    let per = values_per_iteration();
    let mut at = 0;
    let mut out = 0;
    let mut counter = 0u8;
    let mut push = |v: f64| {
        decoded[out] = v;
        out += 1;
    };
    for v in inputs.chunks_exact(per) {
        let start = at;
        let mut m = PlantFast::new();
        m.set_hall_sector(v[0])?.set_motor_speed_rpm(v[1])?.set_armature_current_a(v[2])?;
        m.set_dc_link_voltage_v(v[3])?.set_back_emf_v(v[4])?;
        put(frames, &mut at, m.protect(counter).bytes());
        let mut m = PlantStep::new();
        m.set_last_step(v[5] != 0.0).set_step(v[6])?;
        put(frames, &mut at, m.protect(counter).bytes());
        let mut m = PlantSession::new();
        m.set_command(variant(v[7], PlantSessionCommand::from_raw, "Command")?);
        m.set_session_mode(variant(v[8], PlantSessionSessionMode::from_raw, "SessionMode")?);
        m.set_session_id(v[9])?.set_step_length_us(v[10])?.set_protocol_major(v[11])?;
        m.set_protocol_minor(v[12])?.set_msg_set_major(v[13])?.set_msg_set_minor(v[14])?;
        put(frames, &mut at, m.protect(counter).bytes());
        let v = &v[8..]; // the indices below are message set 1.x's, shifted past PlantSession's 8
        let mut m = PlantChassis::new();
        m.set_wheel_speed_front_radps(v[7])?.set_wheel_speed_rear_radps(v[8])?.set_long_accel_mps2(v[9])?;
        put(frames, &mut at, m.protect(counter).bytes());
        let mut m = PlantDriver::new();
        m.set_brake_pedal_pct(v[10])?.set_accel_pedal_pct(v[11])?;
        put(frames, &mut at, m.protect(counter).bytes());
        let mut m = PlantBattery::new();
        m.set_soc(v[12])?.set_pack_voltage_v(v[13])?.set_pack_current_a(v[14])?;
        put(frames, &mut at, m.protect(counter).bytes());
        let mut m = PlantBms::new();
        m.set_max_charge_current_a(v[15])?.set_max_discharge_current_a(v[16])?.set_pack_temperature_degc(v[17])?;
        put(frames, &mut at, m.protect(counter).bytes());
        let mut m = PlantStatus::new();
        m.set_plant_mode(variant(v[18], PlantStatusPlantMode::from_raw, "PlantMode")?);
        m.set_plant_safe_state(v[19] != 0.0);
        m.set_run_state(variant(v[20], PlantStatusRunState::from_raw, "RunState")?);
        m.set_msg_set_major(v[21])?.set_msg_set_minor(v[22])?.set_sim_time_s(v[23])?;
        put(frames, &mut at, m.protect(counter).bytes());
        let mut m = EcuFast::new();
        m.set_mode(variant(v[24], EcuFastMode::from_raw, "Mode")?);
        m.set_boost_duty(v[25])?.set_regen_current_cmd_a(v[26])?.set_drive_torque_req_nm(v[27])?;
        m.set_step_echo(v[28])?;
        put(frames, &mut at, m.protect(counter).bytes());
        let mut m = EcuBrake::new();
        m.set_slip_ctrl_front(v[29] != 0.0).set_slip_ctrl_rear(v[30] != 0.0);
        m.set_friction_torque_front_nm(v[31])?.set_friction_torque_rear_nm(v[32])?;
        put(frames, &mut at, m.protect(counter).bytes());
        let mut m = EcuStatus::new();
        m.set_controller_state(variant(v[33], EcuStatusControllerState::from_raw, "ControllerState")?);
        m.set_fault_bits(v[34])?;
        m.set_strategy(variant(v[35], EcuStatusStrategy::from_raw, "Strategy")?);
        m.set_can_bus_state(variant(v[36], EcuStatusCanBusState::from_raw, "CanBusState")?);
        m.set_fuzzy_ratio(v[37])?.set_regen_force_n(v[38])?.set_msg_set_major(v[39])?;
        put(frames, &mut at, m.protect(counter).bytes());
        let mut m = EcuInfo::new();
        m.set_session_state(variant(v[40], EcuInfoSessionState::from_raw, "SessionState")?);
        m.set_can_bus_state(variant(v[41], EcuInfoCanBusState::from_raw, "CanBusState")?);
        m.set_session_echo(v[42])?.set_protocol_major(v[43])?.set_protocol_minor(v[44])?;
        m.set_msg_set_major(v[45])?.set_msg_set_minor(v[46])?;
        m.set_tx_error_count(v[47])?.set_rx_error_count(v[48])?;
        put(frames, &mut at, m.protect(counter).bytes());
        counter = next_counter(counter);

        // Decode what was just written, from the payload bytes.
        let mut b = start;
        let mut take = |n: usize| {
            let s = &frames[b..b + n];
            b += n;
            s
        };
        let d = PlantFast::from_bytes(take(PlantFast::DLC))?;
        e2e_ok(d.check_e2e(), "PlantFast")?;
        push(d.hall_sector());
        push(d.motor_speed_rpm());
        push(d.armature_current_a());
        push(d.dc_link_voltage_v());
        push(d.back_emf_v());
        let d = PlantStep::from_bytes(take(PlantStep::DLC))?;
        e2e_ok(d.check_e2e(), "PlantStep")?;
        push(f64::from(u8::from(d.last_step())));
        push(d.step());
        let d = PlantSession::from_bytes(take(PlantSession::DLC))?;
        e2e_ok(d.check_e2e(), "PlantSession")?;
        push(f64::from(d.command()? as u8));
        push(f64::from(d.session_mode()? as u8));
        push(d.session_id());
        push(d.step_length_us());
        push(d.protocol_major());
        push(d.protocol_minor());
        push(d.msg_set_major());
        push(d.msg_set_minor());
        let d = PlantChassis::from_bytes(take(PlantChassis::DLC))?;
        e2e_ok(d.check_e2e(), "PlantChassis")?;
        push(d.wheel_speed_front_radps());
        push(d.wheel_speed_rear_radps());
        push(d.long_accel_mps2());
        let d = PlantDriver::from_bytes(take(PlantDriver::DLC))?;
        e2e_ok(d.check_e2e(), "PlantDriver")?;
        push(d.brake_pedal_pct());
        push(d.accel_pedal_pct());
        let d = PlantBattery::from_bytes(take(PlantBattery::DLC))?;
        e2e_ok(d.check_e2e(), "PlantBattery")?;
        push(d.soc());
        push(d.pack_voltage_v());
        push(d.pack_current_a());
        let d = PlantBms::from_bytes(take(PlantBms::DLC))?;
        e2e_ok(d.check_e2e(), "PlantBms")?;
        push(d.max_charge_current_a());
        push(d.max_discharge_current_a());
        push(d.pack_temperature_degc());
        let d = PlantStatus::from_bytes(take(PlantStatus::DLC))?;
        e2e_ok(d.check_e2e(), "PlantStatus")?;
        push(f64::from(d.plant_mode()? as u8));
        push(f64::from(u8::from(d.plant_safe_state())));
        push(f64::from(d.run_state()? as u8));
        push(d.msg_set_major());
        push(d.msg_set_minor());
        push(d.sim_time_s());
        let d = EcuFast::from_bytes(take(EcuFast::DLC))?;
        e2e_ok(d.check_e2e(), "EcuFast")?;
        push(f64::from(d.mode()? as u8));
        push(d.boost_duty());
        push(d.regen_current_cmd_a());
        push(d.drive_torque_req_nm());
        push(d.step_echo());
        let d = EcuBrake::from_bytes(take(EcuBrake::DLC))?;
        e2e_ok(d.check_e2e(), "EcuBrake")?;
        push(f64::from(u8::from(d.slip_ctrl_front())));
        push(f64::from(u8::from(d.slip_ctrl_rear())));
        push(d.friction_torque_front_nm());
        push(d.friction_torque_rear_nm());
        let d = EcuStatus::from_bytes(take(EcuStatus::DLC))?;
        e2e_ok(d.check_e2e(), "EcuStatus")?;
        push(f64::from(d.controller_state()? as u8));
        push(d.fault_bits());
        push(f64::from(d.strategy()? as u8));
        push(f64::from(d.can_bus_state()? as u8));
        push(d.fuzzy_ratio());
        push(d.regen_force_n());
        push(d.msg_set_major());
        let d = EcuInfo::from_bytes(take(EcuInfo::DLC))?;
        e2e_ok(d.check_e2e(), "EcuInfo")?;
        push(f64::from(d.session_state()? as u8));
        push(f64::from(d.can_bus_state()? as u8));
        push(d.session_echo());
        push(d.protocol_major());
        push(d.protocol_minor());
        push(d.msg_set_major());
        push(d.msg_set_minor());
        push(d.tx_error_count());
        push(d.rx_error_count());
    }
    Ok(())
}

fn run(input: &str, output: &str) -> Result<(), String> {
    // Twelve messages with the signals named above; a change to regen.dbc must change this file too.
    if MESSAGES.len() != 12 || values_per_iteration() != 57 {
        return Err(format!(
            "regen.dbc has {} messages and {} data signals; codec_bench covers 12 and 57: update it",
            MESSAGES.len(),
            values_per_iteration()
        ));
    }
    let bytes = std::fs::read(input).map_err(|e| format!("{input}: {e}"))?;
    let words: Vec<f64> = bytes.chunks_exact(8).map(|c| f64::from_le_bytes(c.try_into().unwrap_or([0; 8]))).collect();
    let Some((&n, values)) = words.split_first() else { return Err(format!("{input}: empty")) };
    let iterations = n as usize;
    if values.len() != iterations * values_per_iteration() {
        return Err(format!("{input}: {} values for {iterations} iterations", values.len()));
    }
    let mut frames = vec![0u8; iterations * bytes_per_iteration()];
    let mut decoded = vec![0f64; values.len()];
    codec_workload(values, &mut frames, &mut decoded).map_err(|e| format!("codec: {e}"))?;
    let mut out = frames;
    out.extend(decoded.iter().flat_map(|v| v.to_le_bytes()));
    std::fs::write(output, out).map_err(|e| format!("{output}: {e}"))
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [input, output] = args.as_slice() else {
        eprintln!("usage: codec_bench IN OUT");
        return ExitCode::from(2);
    };
    match run(input, output) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("codec_bench: {e}");
            ExitCode::FAILURE
        }
    }
}
