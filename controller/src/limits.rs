//! The regen limits at the present operating point.

use crate::params::Params;
use crate::{Inputs, finite_or};

/// Regen force caps at the present operating point, N: (cap, whether the BMS is the binding one).
/// A powertrain component reports its limits before the request is solved within them (the
/// FASTSim pattern): the motor's regen torque, the inverter's current, what the converter can
/// deliver at this speed (and no more than its maximum-power point), and the BMS's charge current.
pub(crate) fn regen_cap_n(p: &Params, i: &Inputs) -> (f32, bool) {
    let m = &p.motor;
    let k1 = p.k1_a_per_n();
    let r = p.vehicle.wheel_radius_m;
    let motor = m.max_regen_torque_nm * m.gear_ratio / r;
    let inverter = m.max_current_a / k1;
    let omega_m = finite_or(i.motor_speed_rpm, 0.0).abs() * core::f32::consts::PI / 30.0;
    let emf = m.ke_vs_per_rad * omega_m;
    let v_dc = finite_or(i.dc_link_voltage_v, 0.0).max(1.0);
    let r_loop = m.loop_resistance_ohm;
    // Converter: at the largest duty D'·V_dc is smallest; what is left of the EMF drives i.
    // And past i = E / (2R) the pack receives less power the more current flows (E·i − R·i²
    // peaks there: the current-side view of the paper's eq. 6); more current would brake with
    // copper heat, which friction does without heating the motor.
    let dp_min = 1.0 - m.max_duty;
    let converter = ((emf - dp_min * v_dc) / r_loop).max(0.0).min(emf / (2.0 * r_loop)) / k1;
    // BMS: battery current D'·i = (E·i − R·i²) / V_dc must stay below the limit.
    let i_chg = finite_or(i.max_charge_current_a, 0.0).max(0.0) * p.regen.bms_margin;
    let disc = emf * emf - 4.0 * r_loop * v_dc * i_chg;
    let bms = if disc > 0.0 { (emf - libm::sqrtf(disc)) / (2.0 * r_loop) / k1 } else { f32::INFINITY };
    let cap = motor.min(inverter).min(converter);
    if bms < cap { (bms, true) } else { (cap, false) }
}
