//! The four fits, each on the equations the plant itself integrates, written in what a rig
//! measures.
//!
//! - **Motor and converter** (rows where the machine generates: regen, or the diodes rectifying
//!   in "off"): the averaged boost equation 2L·di/dt = K_e·ω_m − R_Σ·i − D'·V_dc with
//!   R_Σ = 2R_phase + R_conv, integrated over short windows so that no derivative of a noisy
//!   current is taken: D'·V̄·T = K_e·∫ω_m − R_Σ·∫i − 2L·Δi. Linear in (K_e, R_Σ, 2L). Only the
//!   sum R_Σ is observable from terminal quantities (both resistances carry the same current);
//!   the split keeps the prior's proportion and says so.
//! - **Road load** (coast-downs: no motor current, no friction command, no pedal), SAE J2263
//!   style: m_eff·dv/dt = −(f0 + f1·v + f2·v²), again integrated over windows. In the plant f0 is
//!   rolling resistance, f2 aerodynamic drag and f1 the motor's iron loss seen at the wheel
//!   ((K_e·G)²·c/r²): the plant has no other loss linear in speed, so that is where f1 goes.
//! - **Battery** (every fresh pack sample): V = OCV(SOC, T) − R(SOC, T, sign I)·I with the
//!   plant's own bilinear interpolation on the cell table's grid, so each sample is linear in the
//!   table's nodes. Nodes the log never visits stay at the prior (a small ridge toward it keeps
//!   them there); capacity from the charge balance SOC = SOC₀ − ∫I_eff dt / Q.
//! - **Friction-brake lag** (braking rows without wheel lock): the retarding torque
//!   r·(−m_eff·a − F_road − F_regen) against the first-order lag of the commands; nonlinear in the
//!   time constant, so Levenberg–Marquardt, with a torque gain (1 = as commanded) as a diagnostic
//!   the plant has no parameter for.

use nalgebra::{DMatrix, DVector};
use plant::PlantParams;
use plant::battery::{lerp1, locate};
use serde::Serialize;

use super::data::{Dataset, Quantity as Q};
use super::lsq::{self, Z95};
use super::{FitError, Trace};

/// A generating current below this (A) is treated as none: the diodes may be clamping.
const MIN_GEN_CURRENT_A: f64 = 5.0;
/// Battery: a pack current within ± this (A) is treated as rest (OCV only) …
const REST_CURRENT_A: f64 = 1.0;
/// … and one between that and this is left out: its sign may be the sensor's noise, and a row
/// counted as charging because of noise drags the charge resistance towards zero.
const PULSE_CURRENT_A: f64 = 10.0;
/// Battery: the voltage noise assumed is at least this (V). Below it the residual is the
/// signals' quantisation (10 mV, 0.1 °C), which is not independent noise; trusting it more would
/// let it decide directions the data barely see (two nodes the log visits at one temperature).
const NOISE_FLOOR_V: f64 = 0.05;
/// Battery prior: a cell's OCV curve is known to about this (V, 1σ) before the fit …
const PRIOR_OCV_V: f64 = 0.1;
/// … and its resistance to about this share of its value.
const PRIOR_R_SHARE: f64 = 0.5;
/// An armature current within ± this (A) is none: sensor noise and offset on a real rig.
const NO_CURRENT_A: f64 = 2.0;
/// Motor speed is averaged over ± this, s.
const SPEED_SMOOTH_S: f64 = 0.01;
/// Motor windows: this many intervals (5 ms at 1 kHz).
const MOTOR_WINDOW: usize = 5;
/// Coast-down windows, s.
const COAST_WINDOW_S: f64 = 1.0;
/// Coast-down window ends: speeds are averaged over ± this, s.
const COAST_END_S: f64 = 0.25;
/// Coast-down: ignore this long after the coast starts (brake pressure and current decay).
const COAST_SETTLE_S: f64 = 0.5;
/// Coast-down and brake rows need at least this speed, m/s (below, rolling resistance fades and
/// the wheel-speed quantisation dominates).
const MIN_SPEED_MPS: f64 = 2.0;

/// One fitted parameter.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct Estimate {
    /// Dotted path in the plant's parameters (`motor.ke_vs_per_rad`), or a diagnostic's name.
    pub name: String,
    /// The estimate.
    pub value: f64,
    /// Half-width of the 95 % interval.
    pub ci95: f64,
    /// The value before the fit.
    pub prior: f64,
    /// Unit.
    pub unit: String,
    /// Written to the plant parameters (false: a diagnostic, or a combination reported for insight).
    pub written: bool,
}

/// The result of one model's fit.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct ModelFit {
    /// `motor`, `road-load`, `battery` or `brakes`.
    pub model: String,
    /// The estimates.
    pub estimates: Vec<Estimate>,
    /// Rows (or windows) the fit used.
    pub rows: usize,
    /// Residual RMS.
    pub residual_rms: f64,
    /// Its unit.
    pub residual_unit: String,
    /// Condition number of the scaled problem.
    pub condition: f64,
    /// What the fit assumed or could not do.
    pub notes: Vec<String>,
    /// Measured against modelled, for the report.
    #[serde(skip)]
    pub traces: Vec<Trace>,
}

fn est(name: &str, value: f64, se: f64, prior: f64, unit: &str, written: bool) -> Estimate {
    Estimate { name: name.into(), value, ci95: Z95 * se, prior, unit: unit.into(), written }
}

fn finite(xs: &[f64]) -> bool {
    xs.iter().all(|x| x.is_finite())
}

/// Motor speed in rad/s, generating current (≥ 0 when generating), DC link, effective duty.
struct MotorRows<'a> {
    t: &'a [f64],
    w: Vec<f64>,
    i_gen: Vec<f64>,
    v_dc: &'a [f64],
    duty: Vec<f64>,
}

fn motor_rows<'a>(ds: &'a Dataset) -> Result<MotorRows<'a>, FitError> {
    const BY: &str = "the motor fit";
    let rpm = ds.need(Q::MotorSpeedRpm, BY)?;
    let ia = ds.need(Q::ArmatureCurrentA, BY)?;
    let v_dc = ds.need(Q::DcLinkVoltageV, BY)?;
    let duty = ds.need(Q::BoostDuty, BY)?;
    let mode = ds.get(Q::InverterMode).map(|c| c.values.as_slice());
    let duty = duty
        .iter()
        .enumerate()
        .map(|(k, d)| match mode {
            // In "off" the low side does not switch, whatever duty was sent.
            Some(m) if m[k] != 2.0 => 0.0,
            _ => *d,
        })
        .collect();
    // The shaft speed changes over seconds, its sensor's noise from sample to sample: a centred
    // mean over ±SPEED_SMOOTH_S removes the noise without touching the dynamics. Without it, in a
    // closed loop the controller answers the noise with duty, the current follows the duty, and
    // the noise ends up correlated with the current's change: that biased 2L by a quarter.
    let w_raw: Vec<f64> = rpm.iter().map(|r| r.abs() * std::f64::consts::PI / 30.0).collect();
    let t = &ds.time_s;
    let mut w = vec![f64::NAN; w_raw.len()];
    let (mut lo, mut hi, mut sum, mut n) = (0usize, 0usize, 0.0, 0usize);
    for k in 0..w_raw.len() {
        while hi < w_raw.len() && t[hi] <= t[k] + SPEED_SMOOTH_S {
            if w_raw[hi].is_finite() {
                sum += w_raw[hi];
                n += 1;
            }
            hi += 1;
        }
        while t[lo] < t[k] - SPEED_SMOOTH_S {
            if w_raw[lo].is_finite() {
                sum -= w_raw[lo];
                n -= 1;
            }
            lo += 1;
        }
        if n > 0 && w_raw[k].is_finite() {
            w[k] = sum / n as f64;
        }
    }
    Ok(MotorRows { t, w, i_gen: ia.iter().map(|i| -i).collect(), v_dc, duty })
}

/// Motor and converter: K_e, R_Σ, 2L (and the gear ratio when the front wheel speed is logged).
pub fn motor(ds: &Dataset, prior: &PlantParams) -> Result<ModelFit, FitError> {
    let m = motor_rows(ds)?;
    let mut rows = Vec::new();
    let mut b = Vec::new();
    let mut times = Vec::new();
    let mut run: Vec<usize> = Vec::new();
    let flush = |run: &mut Vec<usize>, rows: &mut Vec<Vec<f64>>, b: &mut Vec<f64>, times: &mut Vec<f64>| {
        // Window over intervals run[0]..=run[last], each interval k covering rows k-1 → k.
        for chunk in run.chunks_exact(MOTOR_WINDOW) {
            let (k0, k1) = (chunk[0] - 1, chunk[chunk.len() - 1]);
            let span = m.t[k1] - m.t[k0];
            let (mut w_int, mut i_int, mut dv_int) = (0.0, 0.0, 0.0);
            for &k in chunk {
                let h = m.t[k] - m.t[k - 1];
                w_int += 0.5 * (m.w[k] + m.w[k - 1]) * h;
                i_int += 0.5 * (m.i_gen[k] + m.i_gen[k - 1]) * h;
                dv_int += (1.0 - m.duty[k]) * 0.5 * (m.v_dc[k] + m.v_dc[k - 1]) * h;
            }
            rows.push(vec![w_int / span, -i_int / span, -(m.i_gen[k1] - m.i_gen[k0]) / span]);
            b.push(dv_int / span);
            times.push(m.t[k1]);
        }
        run.clear();
    };
    for k in 1..ds.len() {
        let h = m.t[k] - m.t[k - 1];
        let ok = h > 0.0
            && h <= 0.1
            && m.i_gen[k] > MIN_GEN_CURRENT_A
            && m.i_gen[k - 1] > MIN_GEN_CURRENT_A
            && finite(&[m.w[k], m.w[k - 1], m.v_dc[k], m.v_dc[k - 1], m.duty[k]]);
        if ok {
            run.push(k);
        } else {
            flush(&mut run, &mut rows, &mut b, &mut times);
        }
    }
    flush(&mut run, &mut rows, &mut b, &mut times);
    if rows.len() < 20 {
        return Err(FitError::NotExcited {
            what: "motor".into(),
            detail: format!(
                "{} windows with a generating current above {MIN_GEN_CURRENT_A} A; the log needs regenerative braking \
                 (armature current below −{MIN_GEN_CURRENT_A} A for at least {} ms at a time)",
                rows.len(),
                MOTOR_WINDOW
            ),
        });
    }
    let a = lsq::design(&rows);
    let bv = DVector::from_vec(b.clone());
    let s = lsq::linear(&a, &bv, &["K_e", "R_phase + R_conv", "L"], "motor")?;
    let mp = &prior.motor;
    let r_sum_prior = 2.0 * mp.phase_resistance_ohm + mp.converter_resistance_ohm;
    let (ke, r_sum, l2) = (s.params[0], s.params[1], s.params[2]);
    let share_phase = 2.0 * mp.phase_resistance_ohm / r_sum_prior;
    let mut estimates = vec![
        est("motor.ke_vs_per_rad", ke, s.std_err[0], mp.ke_vs_per_rad, "V·s/rad", true),
        est("motor.resistance_sum_ohm", r_sum, s.std_err[1], r_sum_prior, "Ω (2·R_phase + R_conv)", false),
        est(
            "motor.phase_resistance_ohm",
            r_sum * share_phase / 2.0,
            s.std_err[1] * share_phase / 2.0,
            mp.phase_resistance_ohm,
            "Ω",
            true,
        ),
        est(
            "motor.converter_resistance_ohm",
            r_sum * (1.0 - share_phase),
            s.std_err[1] * (1.0 - share_phase),
            mp.converter_resistance_ohm,
            "Ω",
            true,
        ),
        est("motor.phase_inductance_h", l2 / 2.0, s.std_err[2] / 2.0, mp.phase_inductance_h, "H", true),
    ];
    let mut notes = vec![
        format!(
            "Only 2·R_phase + R_conv is observable from terminal quantities; it is split in the prior's proportion \
             ({:.0} % phase).",
            share_phase * 100.0
        ),
        "No field-weakening region: the plant has no field weakening to give its parameters to.".into(),
    ];
    if ke <= 0.0 || r_sum <= 0.0 || l2 <= 0.0 {
        return Err(FitError::NotExcited {
            what: "motor".into(),
            detail: format!(
                "the estimates are not physical (K_e {ke:.4}, R {r_sum:.5}, 2L {l2:.3e}): the log's regen rows do not \
                 excite the model"
            ),
        });
    }
    if let Some(g) = gear_ratio(ds) {
        estimates.push(est("motor.gear_ratio", g.0, g.1, mp.gear_ratio, "-", true));
    } else {
        notes.push("Gear ratio kept: no front wheel speed above 5 rad/s in the log.".into());
    }
    let fitted: Vec<f64> = rows.iter().map(|r| r[0] * ke + r[1] * r_sum + r[2] * l2).collect();
    Ok(ModelFit {
        model: "motor".into(),
        estimates,
        rows: s.rows,
        residual_rms: s.residual_rms,
        residual_unit: "V".into(),
        condition: s.condition,
        notes,
        traces: vec![Trace::new("D'·V_dc over regen windows", "V", times, b, fitted)],
    })
}

/// Motor speed over front wheel speed, by least squares through the origin.
fn gear_ratio(ds: &Dataset) -> Option<(f64, f64)> {
    let rpm = ds.get(Q::MotorSpeedRpm)?;
    let wf = ds.get(Q::WheelSpeedFrontRadps)?;
    let pairs: Vec<(f64, f64)> = (0..ds.len())
        .filter(|&k| wf.fresh[k] && wf.values[k].abs() > 5.0 && rpm.values[k].is_finite())
        .map(|k| (wf.values[k], rpm.values[k] * std::f64::consts::PI / 30.0))
        .collect();
    if pairs.len() < 20 {
        return None;
    }
    let sxx: f64 = pairs.iter().map(|(x, _)| x * x).sum();
    let g = pairs.iter().map(|(x, y)| x * y).sum::<f64>() / sxx;
    let res: f64 = pairs.iter().map(|(x, y)| (y - g * x).powi(2)).sum();
    let se = (res / (pairs.len() - 1) as f64 / sxx).sqrt();
    Some((g, se))
}

/// The vehicle's effective mass for longitudinal motion, kg (body plus wheel and rotor inertia).
pub fn effective_mass_kg(p: &PlantParams) -> f64 {
    let v = &p.vehicle;
    let r = v.wheel_radius_m;
    v.mass_kg
        + (v.wheel_inertia_front_kgm2
            + v.wheel_inertia_rear_kgm2
            + p.motor.rotor_inertia_kgm2 * p.motor.gear_ratio.powi(2))
            / (r * r)
}

/// The plant's road load as f0 + f1·v + f2·v², N, N·s/m, N·s²/m²: rolling resistance, the
/// motor's iron loss seen at the wheel ((K_e·G)²·c/r²), aerodynamic drag; level road.
pub fn road_load_coefficients(p: &PlantParams) -> (f64, f64, f64) {
    let v = &p.vehicle;
    let (kg, r) = (p.motor.ke_vs_per_rad * p.motor.gear_ratio, v.wheel_radius_m);
    (
        v.rolling_coefficient * v.mass_kg * v.gravity_mps2,
        kg * kg * p.motor.iron_loss_w_per_v2 / (r * r),
        0.5 * v.air_density_kgpm3 * v.drag_coefficient * v.frontal_area_m2,
    )
}

/// Road load f0 + f1·v + f2·v² from coast-downs. `prior` gives the mass, inertias, wheel radius
/// and gear ratio (use the motor fit's gear ratio in it when there is one).
pub fn road_load(ds: &Dataset, prior: &PlantParams) -> Result<ModelFit, FitError> {
    const BY: &str = "the road-load fit";
    let wr = ds.need(Q::WheelSpeedRearRadps, BY)?;
    let ia = ds.need(Q::ArmatureCurrentA, BY)?;
    let ff = ds.need(Q::FrictionCmdFrontNm, BY)?;
    let fr = ds.need(Q::FrictionCmdRearNm, BY)?;
    let fresh = &ds.columns[&Q::WheelSpeedRearRadps].fresh;
    let pedal = |q: Q, k: usize| ds.get(q).is_none_or(|c| c.values[k].abs() <= 0.05 || c.values[k].is_nan());
    let r = prior.vehicle.wheel_radius_m;
    let t = &ds.time_s;
    let coasting = |k: usize| {
        ia[k].abs() < NO_CURRENT_A
            && ff[k].abs() < 0.5
            && fr[k].abs() < 0.5
            && pedal(Q::BrakePedalPct, k)
            && pedal(Q::AccelPedalPct, k)
            && ds.get(Q::InverterMode).is_none_or(|c| c.values[k] != 1.0)
    };
    // Samples of (t, v) during coasting, split into runs, each run's first COAST_SETTLE_S dropped.
    let mut runs: Vec<Vec<(f64, f64)>> = Vec::new();
    let mut since: Option<f64> = None;
    let mut cur: Vec<(f64, f64)> = Vec::new();
    for k in 0..ds.len() {
        if coasting(k) && wr[k].is_finite() && wr[k] * r > MIN_SPEED_MPS {
            let start = *since.get_or_insert(t[k]);
            if fresh[k] && t[k] - start >= COAST_SETTLE_S {
                cur.push((t[k], wr[k] * r));
            }
        } else {
            since = None;
            if cur.len() > 1 {
                runs.push(std::mem::take(&mut cur));
            }
            cur.clear();
        }
    }
    if cur.len() > 1 {
        runs.push(cur);
    }
    let m_eff = effective_mass_kg(prior);
    let (mut rows, mut b, mut times) = (Vec::new(), Vec::new(), Vec::new());
    for run in &runs {
        // Each window's end speeds are local means over ±COAST_END_S: over so short a time the
        // speed is a straight line, so the mean is the speed at the centre with the sensor noise
        // averaged down.
        let mean_at = |c: usize| {
            let tc = run[c].0;
            let (mut sum, mut n) = (0.0, 0.0);
            for (t, v) in run.iter().filter(|(t, _)| (t - tc).abs() <= COAST_END_S) {
                let _ = t;
                sum += v;
                n += 1.0;
            }
            sum / n
        };
        let first = run.iter().position(|(t, _)| t - run[0].0 >= COAST_END_S);
        let last = run.iter().rposition(|(t, _)| run[run.len() - 1].0 - t >= COAST_END_S);
        let (Some(mut a), Some(last)) = (first, last) else { continue };
        while a < last {
            let Some(e) = (a + 1..=last).find(|&e| run[e].0 - run[a].0 >= COAST_WINDOW_S) else { break };
            let span = run[e].0 - run[a].0;
            let (mut v1, mut v2) = (0.0, 0.0);
            for j in a + 1..=e {
                let h = run[j].0 - run[j - 1].0;
                let (va, vb) = (run[j - 1].1, run[j].1);
                v1 += 0.5 * (va + vb) * h;
                v2 += (va * va + va * vb + vb * vb) / 3.0 * h;
            }
            rows.push(vec![1.0, v1 / span, v2 / span]);
            b.push(-m_eff * (mean_at(e) - mean_at(a)) / span);
            times.push(run[e].0);
            a = e;
        }
    }
    let covered: f64 = runs.iter().map(|r| r[r.len() - 1].0 - r[0].0).sum::<f64>().max(0.0);
    let (vmin, vmax) =
        runs.iter().flatten().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), (_, v)| (lo.min(*v), hi.max(*v)));
    if rows.len() < 10 || vmax - vmin < 5.0 {
        return Err(FitError::NotExcited {
            what: "road-load".into(),
            detail: format!(
                "{covered:.1} s of coasting above {MIN_SPEED_MPS} m/s ({} windows, speeds {:.1}–{:.1} m/s); a coast-down \
                 needs at least 10 s with no motor current, no friction command and no pedal, over a speed range of 5 m/s or more",
                rows.len(),
                if vmin.is_finite() { vmin } else { 0.0 },
                if vmax.is_finite() { vmax } else { 0.0 }
            ),
        });
    }
    let s = lsq::linear(&lsq::design(&rows), &DVector::from_vec(b.clone()), &["f0", "f1", "f2"], "road-load")?;
    let v = &prior.vehicle;
    let g = prior.motor.gear_ratio;
    let weight = v.mass_kg * v.gravity_mps2;
    let aero = 0.5 * v.air_density_kgpm3 * v.frontal_area_m2;
    let (f0_prior, f1_prior, f2_prior) = road_load_coefficients(prior);
    let (f0, f1, f2) = (s.params[0], s.params[1], s.params[2]);
    let mut notes = vec![
        format!(
            "Effective mass {m_eff:.1} kg from the prior (mass {} kg plus wheel and rotor inertia); the road is taken as level.",
            v.mass_kg
        ),
        "f1 is the motor's iron loss seen at the wheel ((K_e·G)²·c/r², with the prior's K_e): the plant has no other loss linear in speed.".into(),
    ];
    let kg2 = (prior.motor.ke_vs_per_rad * g).powi(2);
    let iron = (f1 * r * r / kg2).max(0.0);
    if f1 < 0.0 {
        notes.push(format!("f1 came out negative ({f1:.4} N·s/m); the iron-loss coefficient is written as 0."));
    }
    let estimates = vec![
        est("road_load.f0_n", f0, s.std_err[0], f0_prior, "N", false),
        est("road_load.f1_n_per_mps", f1, s.std_err[1], f1_prior, "N·s/m", false),
        est("road_load.f2_n_per_mps2", f2, s.std_err[2], f2_prior, "N·s²/m²", false),
        est("vehicle.rolling_coefficient", f0 / weight, s.std_err[0] / weight, v.rolling_coefficient, "-", true),
        est("vehicle.drag_coefficient", f2 / aero, s.std_err[2] / aero, v.drag_coefficient, "-", true),
        est("motor.iron_loss_w_per_v2", iron, s.std_err[1] * r * r / kg2, prior.motor.iron_loss_w_per_v2, "W/V²", true),
    ];
    let fitted = rows.iter().map(|x| f0 + f1 * x[1] + f2 * x[2]).collect();
    Ok(ModelFit {
        model: "road-load".into(),
        estimates,
        rows: s.rows,
        residual_rms: s.residual_rms,
        residual_unit: "N".into(),
        condition: s.condition,
        notes,
        traces: vec![Trace::new("road load over coast-down windows", "N", times, b, fitted)],
    })
}

/// Bilinear weights of the cell table at (soc, t): ((row, col), weight) for up to four nodes.
fn node_weights(grid_t: &[f64], grid_soc: &[f64], t: f64, soc: f64) -> [((usize, usize), f64); 4] {
    let (r, wr) = locate(grid_t, t);
    let (c, wc) = locate(grid_soc, soc);
    [
        ((r, c), (1.0 - wr) * (1.0 - wc)),
        ((r, c + 1), (1.0 - wr) * wc),
        ((r + 1, c), wr * (1.0 - wc)),
        ((r + 1, c + 1), wr * wc),
    ]
}

/// A per-temperature-row value at `t`, interpolated as the plant does (clamped at the ends).
fn row_lerp(grid: &[f64], values: &[f64], t: f64) -> f64 {
    lerp1(values, locate(grid, t))
}

/// Battery: OCV and charge/discharge resistance at the table's nodes the log visits, and the
/// capacity. Returns the fit and the corrected battery parameters.
pub fn battery(ds: &Dataset, prior: &PlantParams) -> Result<(ModelFit, plant::params::BatteryParams), FitError> {
    const BY: &str = "the battery fit";
    let v = ds.need(Q::PackVoltageV, BY)?;
    let i = ds.need(Q::PackCurrentA, BY)?;
    let soc = ds.need(Q::Soc, BY)?;
    let fresh = &ds.columns[&Q::PackVoltageV].fresh;
    let temp = ds.get(Q::PackTemperatureDegc).map(|c| c.values.as_slice());
    let bp = &prior.battery;
    let cell = &bp.cell;
    let n_cells = f64::from(bp.cells_series);
    let (rows_t, cols_soc) = (cell.temperature_degc.len(), cell.soc.len());
    let nodes = rows_t * cols_soc;
    let temp_at = |k: usize| temp.map_or(bp.initial_temperature_degc, |t| t[k]);
    let samples: Vec<usize> = (0..ds.len())
        .filter(|&k| {
            fresh[k]
                && finite(&[v[k], i[k], soc[k], temp_at(k)])
                && (0.0..=1.0).contains(&soc[k])
                && !(REST_CURRENT_A..PULSE_CURRENT_A).contains(&i[k].abs())
        })
        .collect();
    if samples.len() < 50 {
        return Err(FitError::NotExcited {
            what: "battery".into(),
            detail: format!("{} pack samples with voltage, current and SOC; at least 50 are needed", samples.len()),
        });
    }
    let max_abs_i = samples.iter().map(|&k| i[k].abs()).fold(0.0, f64::max);
    if max_abs_i < 2.0 {
        return Err(FitError::NotExcited {
            what: "battery".into(),
            detail: format!(
                "the pack current never exceeds {max_abs_i:.2} A: resistance needs current pulses (charge and discharge)"
            ),
        });
    }
    // Unknowns at pack level: OCV, R_charge, R_discharge per node (row-major).
    let r_scale = n_cells / bp.capacity_scale;
    let mut x0 = vec![0.0; 3 * nodes];
    for rr in 0..rows_t {
        for cc in 0..cols_soc {
            let j = rr * cols_soc + cc;
            x0[j] = cell.ocv_v[rr][cc] * n_cells;
            x0[nodes + j] = cell.r_charge_ohm[rr][cc] * r_scale;
            x0[2 * nodes + j] = cell.r_discharge_ohm[rr][cc] * r_scale;
        }
    }
    let mut a = DMatrix::<f64>::zeros(samples.len(), 3 * nodes);
    let mut y = DVector::<f64>::zeros(samples.len());
    for (row, &k) in samples.iter().enumerate() {
        for ((rr, cc), w) in node_weights(&cell.temperature_degc, &cell.soc, temp_at(k), soc[k]) {
            let j = rr * cols_soc + cc;
            a[(row, j)] += w;
            // Near zero the sign of a noisy current is noise: such rows inform the OCV only
            // (their R·I, under REST_CURRENT_A · R, is left in the residual).
            if i[k] < -REST_CURRENT_A {
                a[(row, nodes + j)] += -w * i[k];
            } else if i[k] > REST_CURRENT_A {
                a[(row, 2 * nodes + j)] += -w * i[k];
            }
        }
        y[row] = v[k];
    }
    // Ridge toward the prior on the column-scaled problem: directions the data do not see keep
    // the prior; the rest follow the data.
    let excitation: Vec<f64> = (0..3 * nodes).map(|j| a.column(j).norm()).collect();
    // Every node the data touch is an unknown (fixing a lightly touched node at a wrong prior
    // would bias its neighbours); the ridge keeps what the data cannot resolve at the prior, and
    // only nodes with a real share of the data are reported.
    let active: Vec<usize> = (0..3 * nodes).filter(|&j| excitation[j] > 0.0).collect();
    let reported = |j: usize| {
        let kind = j / nodes;
        let best = excitation[kind * nodes..(kind + 1) * nodes].iter().fold(0.0, |m: f64, x| m.max(*x));
        excitation[j] > 0.05 * best
    };
    let y0 = &y - &a * DVector::from_vec(x0.clone());
    // Maximum a posteriori: the prior table as a Gaussian prior on each node (OCV ± PRIOR_OCV_V
    // per cell, resistance ± PRIOR_R_SHARE of its value), the data with the residual noise of a
    // first pass. A node the data pin down follows the data; one they barely touch stays near
    // the prior instead of swinging to whatever fits the noise.
    let sub = DMatrix::from_fn(samples.len(), active.len(), |r, c| a[(r, active[c])]);
    let prior_sd: Vec<f64> =
        active.iter().map(|&j| if j < nodes { PRIOR_OCV_V * n_cells } else { PRIOR_R_SHARE * x0[j] }).collect();
    let ata = sub.transpose() * &sub;
    let aty = sub.transpose() * &y0;
    let solve = |noise_v: f64| -> Result<(DVector<f64>, DMatrix<f64>), FitError> {
        let mut normal = &ata / (noise_v * noise_v);
        for (d, sd) in prior_sd.iter().enumerate() {
            normal[(d, d)] += 1.0 / (sd * sd);
        }
        let cov = normal
            .try_inverse()
            .ok_or_else(|| FitError::Numeric { what: "battery".into(), detail: "singular normal equations".into() })?;
        let delta = &cov * &aty / (noise_v * noise_v);
        Ok((delta, cov))
    };
    let (first, _) = solve(0.1)?;
    let noise_v = ((&y0 - &sub * &first).norm_squared() / samples.len() as f64).sqrt().max(NOISE_FLOOR_V);
    let (delta, cov) = solve(noise_v)?;
    let mut x = x0.clone();
    let mut se = vec![0.0; 3 * nodes];
    for (c, &j) in active.iter().enumerate() {
        x[j] += delta[c];
        se[j] = cov[(c, c)].sqrt();
    }
    // Capacity: SOC_k = SOC₀ − q_k / Q with q the effective charge out (discharge counts 1/η).
    let eta_at = |t: f64| row_lerp(&cell.temperature_degc, &cell.coulombic_efficiency, t);
    let mut q_ah = 0.0;
    let mut cap_rows = Vec::new();
    let mut cap_b = Vec::new();
    let soc_col = &ds.columns[&Q::Soc];
    let cur_col = &ds.columns[&Q::PackCurrentA];
    let mut last: Option<(f64, f64)> = None;
    for k in 0..ds.len() {
        if !(cur_col.fresh[k] && i[k].is_finite()) {
            continue;
        }
        if let Some((t_prev, i_prev)) = last {
            let h = ds.time_s[k] - t_prev;
            // In cell-capacity units: the plant's capacity follows temperature, the scale does not.
            let t_k = temp_at(k);
            let eff = if i_prev > 0.0 { i_prev / eta_at(t_k) } else { i_prev };
            q_ah += eff * h / 3600.0 / row_lerp(&cell.temperature_degc, &cell.capacity_ah, t_k);
        }
        last = Some((ds.time_s[k], i[k]));
        if soc_col.fresh[k] && soc[k].is_finite() {
            cap_rows.push(vec![1.0, -q_ah]);
            cap_b.push(soc[k]);
        }
    }
    let span = cap_b.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), s| (lo.min(*s), hi.max(*s)));
    let mut notes = vec![
        format!(
            "Every cell-table node the log touches is fitted, with the prior table as a Gaussian prior (OCV ± {PRIOR_OCV_V} V \
             per cell, resistance ± {:.0} %) and a voltage noise of at least {NOISE_FLOOR_V} V; nodes the log never touches \
             keep the prior. Listed are the nodes with at least 5 % of the best-excited node's weight. Nodes the log sees \
             only in combination (two temperature rows visited at one temperature) trade against each other: compare \
             plants at the log's operating points (the held-out run), not node by node.",
            PRIOR_R_SHARE * 100.0
        ),
        "Pack values are converted to the cell table with the pack's cells in series and the fitted capacity scale."
            .into(),
    ];
    let t_mean = samples.iter().map(|&k| temp_at(k)).sum::<f64>() / samples.len() as f64;
    let cap_prior_ah = row_lerp(&cell.temperature_degc, &cell.capacity_ah, t_mean);
    let mut scale = bp.capacity_scale;
    let mut estimates = Vec::new();
    if span.1 - span.0 >= 0.005 {
        let s = lsq::linear(&lsq::design(&cap_rows), &DVector::from_vec(cap_b), &["SOC0", "1/Q"], "capacity")?;
        scale = 1.0 / s.params[1];
        let scale_se = s.std_err[1] * scale * scale;
        estimates.push(est(
            "battery.capacity_ah",
            scale * cap_prior_ah,
            scale_se * cap_prior_ah,
            bp.capacity_scale * cap_prior_ah,
            &format!("Ah at {t_mean:.1} °C"),
            false,
        ));
        estimates.push(est("battery.capacity_scale", scale, scale_se, bp.capacity_scale, "-", true));
        notes.push(
            "Capacity is the charge balance against the logged SOC: if the BMS computes SOC from a nominal capacity, this \
             returns that nominal; log an SOC from rest OCV to measure the real one."
                .into(),
        );
    } else {
        notes.push(format!(
            "Capacity kept: SOC moved by only {:.4} in the log (a charge balance needs at least 0.005).",
            (span.1 - span.0).max(0.0)
        ));
    }
    let mut out = bp.clone();
    out.capacity_scale = scale;
    let r_to_cell = scale / n_cells;
    for rr in 0..rows_t {
        for cc in 0..cols_soc {
            let j = rr * cols_soc + cc;
            out.cell.ocv_v[rr][cc] = x[j] / n_cells;
            out.cell.r_charge_ohm[rr][cc] = x[nodes + j] * r_to_cell;
            out.cell.r_discharge_ohm[rr][cc] = x[2 * nodes + j] * r_to_cell;
        }
    }
    for &j in active.iter().filter(|&&j| reported(j)) {
        let kind = j / nodes;
        let node = j % nodes;
        let (rr, cc) = (node / cols_soc, node % cols_soc);
        let at = format!("[{:.0} °C, SOC {:.1}]", cell.temperature_degc[rr], cell.soc[cc]);
        let (name, value, sev, prior_v, unit) = match kind {
            0 => ("ocv_cell_v", x[j] / n_cells, se[j] / n_cells, x0[j] / n_cells, "V per cell"),
            1 => ("r_charge_pack_ohm", x[j], se[j], x0[j], "Ω (pack)"),
            _ => ("r_discharge_pack_ohm", x[j], se[j], x0[j], "Ω (pack)"),
        };
        estimates.push(est(&format!("battery.cell.{name} {at}"), value, sev, prior_v, unit, true));
        if kind > 0 && value <= 0.0 {
            return Err(FitError::NotExcited {
                what: "battery".into(),
                detail: format!("{name} {at} came out {value:.5} Ω: the log's current pulses there are too small"),
            });
        }
    }
    // OCV must not decrease with SOC in the plant's table; a fit that breaks it is reported.
    if out.cell.validate("battery.cell").is_err() {
        return Err(FitError::NotExcited {
            what: "battery".into(),
            detail: "the corrected OCV table is not monotonic in SOC: the log does not pin the visited nodes down"
                .into(),
        });
    }
    let fitted: Vec<f64> = (&a * DVector::from_vec(x.clone())).iter().copied().collect();
    let times: Vec<f64> = samples.iter().map(|&k| ds.time_s[k]).collect();
    let measured: Vec<f64> = samples.iter().map(|&k| v[k]).collect();
    let rms = (measured.iter().zip(&fitted).map(|(m, f)| (m - f).powi(2)).sum::<f64>() / measured.len() as f64).sqrt();
    let cond = {
        let sv = cov.svd(false, false).singular_values;
        sv.max() / sv.min().max(1e-300)
    };
    Ok((
        ModelFit {
            model: "battery".into(),
            estimates,
            rows: samples.len(),
            residual_rms: rms,
            residual_unit: "V".into(),
            condition: cond,
            notes,
            traces: vec![Trace::new("pack voltage", "V", times, measured, fitted)],
        },
        out,
    ))
}

/// Friction-brake time constant (and a torque-gain diagnostic) by Levenberg–Marquardt. `p` holds
/// the road load, K_e and gear ratio to use (the other fits' results when there are some).
pub fn brakes(ds: &Dataset, p: &PlantParams) -> Result<ModelFit, FitError> {
    const BY: &str = "the brake-lag fit";
    let ff = ds.need(Q::FrictionCmdFrontNm, BY)?;
    let fr = ds.need(Q::FrictionCmdRearNm, BY)?;
    let accel = ds.need(Q::LongAccelMps2, BY)?;
    let wr = ds.need(Q::WheelSpeedRearRadps, BY)?;
    let wf = ds.need(Q::WheelSpeedFrontRadps, BY)?;
    let ia = ds.need(Q::ArmatureCurrentA, BY)?;
    let fresh = &ds.columns[&Q::LongAccelMps2].fresh;
    let v = &p.vehicle;
    let r = v.wheel_radius_m;
    let m_eff = effective_mass_kg(p);
    let (f0, f1, f2) = road_load_coefficients(p);
    let road = |speed: f64| f0 + f1 * speed + f2 * speed * speed;
    let g_ke = p.motor.gear_ratio * p.motor.ke_vs_per_rad;
    let t = &ds.time_s;
    // Rows: accelerometer fresh, moving, no wheel locked or spinning, no drive torque, braking.
    let mut rows = Vec::new();
    for k in 1..ds.len() {
        let speed = wr[k] * r;
        let braking = ff[k] + fr[k] > 20.0;
        let ok = fresh[k]
            && finite(&[accel[k], wr[k], wf[k], ia[k], ff[k], fr[k]])
            && speed > MIN_SPEED_MPS
            && (wf[k] - wr[k]).abs() * r < 0.1 * speed
            && ia[k] < NO_CURRENT_A
            && ds.get(Q::AccelPedalPct).is_none_or(|c| c.values[k] <= 0.05 || c.values[k].is_nan());
        if ok && braking {
            rows.push(k);
        }
    }
    if rows.len() < 30 {
        return Err(FitError::NotExcited {
            what: "brakes".into(),
            detail: format!(
                "{} accelerometer samples while friction-braking above {MIN_SPEED_MPS} m/s without wheel lock; at least 30 \
                 are needed",
                rows.len()
            ),
        });
    }
    // Measured retarding friction torque at each row.
    let measured: Vec<f64> = rows
        .iter()
        .map(|&k| {
            let speed = wr[k] * r;
            let i_mean = 0.5 * (ia[k] + ia[k - 1]);
            let regen_n = g_ke * (-i_mean).max(0.0) / r;
            r * (-m_eff * accel[k] - road(speed) - regen_n)
        })
        .collect();
    let model = |x: &[f64]| -> Vec<f64> {
        let (tau, gain) = (x[0], x[1]);
        let mut out = Vec::with_capacity(rows.len());
        let (mut bf, mut br) = (0.0, 0.0);
        let mut next = 0;
        for k in 1..ds.len() {
            let h = t[k] - t[k - 1];
            let before = bf + br;
            if h > 0.0 && ff[k].is_finite() && fr[k].is_finite() {
                let alpha = 1.0 - (-h / tau).exp();
                bf += (ff[k] - bf) * alpha;
                br += (fr[k] - br) * alpha;
            }
            if next < rows.len() && rows[next] == k {
                // The accelerometer reads the mean over the step: so does the model.
                out.push(gain * 0.5 * (before + bf + br));
                next += 1;
            }
        }
        out
    };
    let s = lsq::levenberg_marquardt(
        |x| model(x).iter().zip(&measured).map(|(m, y)| m - y).collect(),
        &[0.1, 1.0],
        &[(1e-3, 5.0), (0.2, 5.0)],
        "brakes",
    )?;
    let fitted = model(&s.params);
    let times = rows.iter().map(|&k| t[k]).collect();
    Ok(ModelFit {
        model: "brakes".into(),
        estimates: vec![
            est("brakes.time_constant_s", s.params[0], s.std_err[0], p.brakes.time_constant_s, "s", true),
            est("brakes.torque_gain", s.params[1], s.std_err[1], 1.0, "- (1 = as commanded)", false),
        ],
        rows: s.rows,
        residual_rms: s.residual_rms,
        residual_unit: "N·m".into(),
        condition: s.condition,
        notes: vec![
            "The retarding torque is r·(−m_eff·a − road load − regen force), with the road load and K_e of this fit's \
             plant; a gain other than 1 means the brakes deliver more or less than commanded (the plant has no parameter \
             for it)."
                .into(),
        ],
        traces: vec![Trace::new("friction torque, both axles", "N·m", times, measured, fitted)],
    })
}
