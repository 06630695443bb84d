//! The BLDC machine and its inverter.
//!
//! - Waveforms: a trapezoidal back-EMF per phase, the phases 120° apart, and the three Hall
//!   signals over electrical angle, as in the paper's and the report's Fig. 4 (Hall X is high
//!   while phase X's EMF is positive). The trapezoid is the 120° one the report's text and the
//!   paper describe: flat tops 120° long, 60° of ramp centred on each zero crossing. (The
//!   report's `trap_emf` script draws 60° flat tops against its own text; both cross zero at 0°
//!   and 180°, so the Hall signals are the same.) The averaged model below needs only the
//!   conducting pair's line-to-line EMF, but the Hall sector goes on the bus and the waveforms are
//!   a reproduction figure.
//! - Regen and off: the paper's boost converter. High-side switches off, the low side of the
//!   conducting pair under PWM with duty D; averaged over a switching period (paper eq. 1 with the
//!   battery in place of R_b): 2L·di/dt = ke·ω − (2R + R_c)·i − D'·V_dc with V_dc = V_oc + R_b·D'·i
//!   and i ≥ 0 (the diodes block reverse current). "Off" is D = 0: the bridge's diodes rectify
//!   once the line-to-line EMF exceeds the pack, as a real BLDC inverter does above base speed.
//!   The paper's limits — i_a = 2V_emf / (D'²R_b + 2R), T(D') = 2/(D' + 2K/D') with its maximum
//!   1/√(2K) — come out of this equation at steady state; nothing imposes them.
//! - Drive: an ideal current loop with a first-order lag, within torque, power, current, voltage
//!   and undervoltage limits; the voltage it can put across the windings is the pack's terminal
//!   voltage, which sags with the current drawn (at full duty V_oc − R_d·i).

use std::f64::consts::PI;

/// Trapezoidal per-unit back-EMF of phase A at electrical angle `theta_rad` (paper and report
/// Fig. 4, 120° flat tops): ramps 0→1 over 0–30°, flat to 150°, down through 0 at 180° to −1 at
/// 210°, flat to 330°, back to 0 at 360°.
pub fn trapezoid(theta_rad: f64) -> f64 {
    let deg = theta_rad.to_degrees().rem_euclid(360.0);
    match deg {
        d if d < 30.0 => d / 30.0,
        d if d < 150.0 => 1.0,
        d if d < 210.0 => 1.0 - (d - 150.0) / 30.0,
        d if d < 330.0 => -1.0,
        d => -1.0 + (d - 330.0) / 30.0,
    }
}

/// Per-unit phase EMFs A, B, C (B lags A by 120°, C by 240°).
pub fn phase_emfs(theta_rad: f64) -> [f64; 3] {
    let third = 2.0 * PI / 3.0;
    [trapezoid(theta_rad), trapezoid(theta_rad - third), trapezoid(theta_rad - 2.0 * third)]
}

/// Hall signals A, B, C: each high while its phase EMF is positive.
pub fn hall_signals(theta_rad: f64) -> [bool; 3] {
    let e = phase_emfs(theta_rad);
    [e[0] > 0.0, e[1] > 0.0, e[2] > 0.0]
}

/// Hall sector 1..=6: the 60° electrical sector (0–60° is sector 1).
pub fn hall_sector(theta_rad: f64) -> u8 {
    let deg = theta_rad.to_degrees().rem_euclid(360.0);
    (deg / 60.0) as u8 % 6 + 1
}

/// The load the converter charges: an EMF source behind a resistance. A battery is its OCV and
/// charge resistance; the paper's resistive load R_b is `v_oc = 0`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DcLoad {
    /// Source voltage behind the resistance.
    pub v_oc: f64,
    /// Series resistance (R_b).
    pub r_ohm: f64,
}

/// One trapezoidal step of the averaged boost converter.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BoostStep {
    /// Generating current at the end of the step, ≥ 0.
    pub current_a: f64,
    /// Mean current over the step, used for every power term of the step.
    pub mean_current_a: f64,
    /// Current into the load, D'·i.
    pub load_current_a: f64,
    /// DC-link voltage, V_oc + R_b·D'·i.
    pub dc_voltage_v: f64,
    /// The diodes blocked part of the step (current would have reversed).
    pub clamped: bool,
    /// Mean of the squared current over the step, for the resistive losses: the square of the
    /// mean, unless the current reached zero within the step and flowed only for part of it.
    pub mean_square_a2: f64,
}

/// Parameters of the averaged converter.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Boost {
    /// Inductance of the two conducting phases in series, 2L.
    pub inductance_h: f64,
    /// Resistance of the two phases, 2R.
    pub armature_ohm: f64,
    /// Lumped switch and diode resistance.
    pub converter_ohm: f64,
}

impl Boost {
    /// Advances the current by `h` seconds: `emf_v` is the line-to-line EMF ke·|ω| (2·V_emf in
    /// the paper's notation), `duty` the low-side duty D.
    pub fn step(&self, current_a: f64, emf_v: f64, duty: f64, load: DcLoad, h: f64) -> BoostStep {
        let dp = 1.0 - duty;
        let r = self.armature_ohm + self.converter_ohm + dp * dp * load.r_ohm;
        let drive = emf_v - dp * load.v_oc;
        let l_h = self.inductance_h / h;
        let next = (current_a * (l_h - 0.5 * r) + drive) / (l_h + 0.5 * r);
        let clamped = next < 0.0;
        let (next, mean, mean_square) = if clamped {
            // The current reaches zero within the step and the diodes hold it there: the same
            // trapezoid over the part τ in which it flows, L·(0 − i₀)/τ = drive − r·i₀/2, so that
            // the energy balance closes exactly.
            let (i0, tau) = zero_crossing(current_a, self.inductance_h, 0.5 * r * current_a - drive, h);
            (0.0, 0.5 * i0 * tau / h, 0.25 * i0 * i0 * tau / h)
        } else {
            let mean = 0.5 * (current_a + next);
            (next, mean, mean * mean)
        };
        BoostStep {
            current_a: next,
            mean_current_a: mean,
            load_current_a: dp * mean,
            dc_voltage_v: load.v_oc + load.r_ohm * dp * mean,
            clamped,
            mean_square_a2: mean_square,
        }
    }

    /// Steady-state current and DC voltage for a constant EMF and duty (for checks and figures):
    /// i = (emf − D'·V_oc) / (2R + R_c + D'²·R_b), zero when that is negative.
    pub fn steady_state(&self, emf_v: f64, duty: f64, load: DcLoad) -> (f64, f64) {
        let dp = 1.0 - duty;
        let r = self.armature_ohm + self.converter_ohm + dp * dp * load.r_ohm;
        let i = ((emf_v - dp * load.v_oc) / r).max(0.0);
        (i, load.v_oc + load.r_ohm * dp * i)
    }
}

/// Where a current `i0` decaying by the trapezoid's rule reaches zero: with `decay_v` the voltage
/// that drives it down (its mean over the interval), L·i₀/τ = decay_v. Returns (i₀, τ), τ ≤ `h`
/// (zero when no current flows or nothing drives it down).
pub fn zero_crossing(i0: f64, inductance_h: f64, decay_v: f64, h: f64) -> (f64, f64) {
    if i0 > 0.0 && decay_v > 0.0 { (i0, (inductance_h * i0 / decay_v).min(h)) } else { (0.0, 0.0) }
}

/// A switching-level model of one commutation state (paper Figs. 5 and 6), for a short window:
/// the low-side switch under PWM at `switching_hz`, the two conducting phases (2L, 2R) and the
/// lumped switch resistance, and the diode into a DC-link capacitor across the pack. The plant
/// integrates the averaged model ([`Boost::step`]); this one exists to show the switching
/// waveforms and to check that average against them. The averaged model's D'²·R_b term assumes
/// the pack sees the mean current D'·ī, which is what the DC-link capacitor provides: without it
/// the pack's resistance would carry the pulsed current and the mean would follow D'·R_b instead.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SwitchedBoost {
    /// The circuit's inductance and resistances.
    pub boost: Boost,
    /// DC-link capacitance across the pack.
    pub dc_link_capacitance_f: f64,
    /// PWM frequency.
    pub switching_hz: f64,
}

/// One sample of [`SwitchedBoost::simulate`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SwitchedSample {
    /// Time since the start.
    pub t_s: f64,
    /// Generating current through the windings, ≥ 0.
    pub current_a: f64,
    /// DC-link (capacitor) voltage.
    pub dc_link_v: f64,
    /// The low-side switch conducts.
    pub switch_on: bool,
}

impl SwitchedBoost {
    /// Integrates `periods` PWM periods from rest (current zero, the link at the pack's V_oc),
    /// `steps_per_period` fourth-order Runge–Kutta steps each, the switch on for the first
    /// round(D · steps) of every period; one sample per step.
    pub fn simulate(
        &self,
        emf_v: f64,
        duty: f64,
        load: DcLoad,
        periods: u32,
        steps_per_period: u32,
    ) -> Vec<SwitchedSample> {
        let h = 1.0 / self.switching_hz / f64::from(steps_per_period);
        let on_steps = (duty.clamp(0.0, 1.0) * f64::from(steps_per_period)).round() as u32;
        let r = self.boost.armature_ohm + self.boost.converter_ohm;
        let (l, c) = (self.boost.inductance_h, self.dc_link_capacitance_f);
        let deriv = |on: bool, i: f64, v: f64| {
            let i = i.max(0.0);
            let di = (emf_v - r * i - if on { 0.0 } else { v }) / l;
            let dv = ((if on { 0.0 } else { i }) - (v - load.v_oc) / load.r_ohm) / c;
            (di, dv)
        };
        let (mut i, mut v) = (0.0f64, load.v_oc);
        let mut out = Vec::with_capacity((periods * steps_per_period) as usize);
        for n in 0..periods * steps_per_period {
            let on = n % steps_per_period < on_steps;
            let (a1, b1) = deriv(on, i, v);
            let (a2, b2) = deriv(on, i + 0.5 * h * a1, v + 0.5 * h * b1);
            let (a3, b3) = deriv(on, i + 0.5 * h * a2, v + 0.5 * h * b2);
            let (a4, b4) = deriv(on, i + h * a3, v + h * b3);
            // The diode blocks reverse current.
            i = (i + h / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4)).max(0.0);
            v += h / 6.0 * (b1 + 2.0 * b2 + 2.0 * b3 + b4);
            out.push(SwitchedSample { t_s: f64::from(n + 1) * h, current_a: i, dc_link_v: v, switch_on: on });
        }
        out
    }
}

/// The paper's maximum conversion ratio T_max = 1/√(2K) and the D' where it occurs, √(2K).
pub fn max_conversion_ratio(k: f64) -> (f64, f64) {
    ((2.0 * k).sqrt(), 1.0 / (2.0 * k).sqrt())
}

/// The paper's conversion ratio T(D') = 2 / (D' + 2K/D') (eq. 4).
pub fn conversion_ratio(d_prime: f64, k: f64) -> f64 {
    2.0 / (d_prime + 2.0 * k / d_prime)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hall_sectors_and_signals_follow_the_emf_waveforms() {
        // Six distinct Hall codes, one per 60° sector, in the order of the report's Fig. 4.
        let mut codes = Vec::new();
        for s in 0..6 {
            let theta = (f64::from(s) * 60.0 + 30.0).to_radians();
            assert_eq!(hall_sector(theta), s as u8 + 1);
            let h = hall_signals(theta);
            codes.push(u8::from(h[0]) << 2 | u8::from(h[1]) << 1 | u8::from(h[2]));
        }
        assert_eq!(codes, vec![0b101, 0b100, 0b110, 0b010, 0b011, 0b001]);
        // Per-unit EMFs stay within ±1.
        for deg in [10.0, 75.0, 200.0, 333.0] {
            let e = phase_emfs(f64::to_radians(deg));
            assert!(e.iter().all(|x| x.abs() <= 1.0));
        }
        assert_eq!(trapezoid(90f64.to_radians()), 1.0);
        assert_eq!(trapezoid(270f64.to_radians()), -1.0);
        // 120° flat tops (the report's script drew 60°, against its text and the paper).
        let flat = (0..3600).filter(|&k| trapezoid((f64::from(k) / 10.0).to_radians()) == 1.0).count();
        assert_eq!(flat, 1200, "{flat} tenths of a degree at +1");
        assert_eq!(trapezoid(180f64.to_radians()), 0.0);
    }

    /// The paper's check with the pack replaced by a resistor: V_dc / V_emf = T(D') and its
    /// maximum 1/√(2K) at D' = √(2K). Here V_emf is the phase EMF, half the line-to-line EMF.
    #[test]
    fn resistive_load_reproduces_the_papers_conversion_ratio() {
        let r_phase = 0.01;
        for k in [0.005, 0.01, 0.05, 0.2] {
            let boost = Boost { inductance_h: 200e-6, armature_ohm: 2.0 * r_phase, converter_ohm: 0.0 };
            let load = DcLoad { v_oc: 0.0, r_ohm: r_phase / k };
            let v_emf = 10.0;
            for dp in [0.05, 0.1, 0.1414, 0.3, 0.6, 1.0] {
                // Integrate the ODE to steady state rather than use the closed form.
                let mut i = 0.0;
                let mut last = None;
                for _ in 0..100_000 {
                    let s = boost.step(i, 2.0 * v_emf, 1.0 - dp, load, 1e-5);
                    i = s.current_a;
                    last = Some(s);
                }
                let v_dc = last.map_or(0.0, |s| s.dc_voltage_v);
                let t = conversion_ratio(dp, k);
                assert!((v_dc / v_emf - t).abs() < 1e-6 * t.max(1.0), "K {k} D' {dp}: {} vs {t}", v_dc / v_emf);
            }
            let (dp_max, t_max) = max_conversion_ratio(k);
            let (_, v) = boost.steady_state(2.0 * v_emf, 1.0 - dp_max, load);
            assert!((v / v_emf - t_max).abs() < 1e-9);
            for dp in [dp_max * 0.9, dp_max * 1.1] {
                let (_, v2) = boost.steady_state(2.0 * v_emf, 1.0 - dp, load);
                assert!(v2 < v, "T is maximal at D' = sqrt(2K)");
            }
        }
        // docs/reference/plant-data.md §2 checks.
        let (dp, t) = max_conversion_ratio(0.01);
        assert!((dp - 0.1414).abs() < 1e-4 && (t - 7.071).abs() < 1e-3);
        let (dp, t) = max_conversion_ratio(0.005);
        assert!((dp - 0.1).abs() < 1e-12 && (t - 10.0).abs() < 1e-9);
        assert!(max_conversion_ratio(0.6).1 < 1.0, "no regeneration for K > 0.5");
    }

    #[test]
    fn diodes_block_reverse_current() {
        let boost = Boost { inductance_h: 200e-6, armature_ohm: 0.016, converter_ohm: 0.004 };
        let pack = DcLoad { v_oc: 72.0, r_ohm: 0.045 };
        // EMF below the pack with D = 0: no current can flow.
        let s = boost.step(0.0, 40.0, 0.0, pack, 1e-4);
        assert_eq!(s.current_a, 0.0);
        // A decaying current stops at zero instead of reversing.
        let s = boost.step(5.0, 0.0, 0.0, pack, 1e-3);
        assert!(s.clamped && s.current_a == 0.0);
        // With duty, the same EMF drives current into the pack (boost).
        let (i, v) = boost.steady_state(40.0, 0.6, pack);
        assert!(i > 0.0 && v > 72.0);
    }
}
