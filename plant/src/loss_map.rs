//! ADVISOR's MC_PM8 efficiency map: the motor the paper's simulation used ("EM is modeled as a
//! look-up table with motor-generator characteristics (efficiency curve) of a BLDC motor MC_PM8 of
//! 8 kW from ADVISOR", paper Sec. III-B), as losses at a torque and speed.
//!
//! From the data file (`data/mc_pm8.toml`) as ADVISOR uses it: losses L = (1/η − 1)·T·ω from the
//! motoring efficiencies, the same loss at the same |T| when generating (ADVISOR's "losses are
//! symmetric about zero torque", so generating efficiency is 2 − 1/η), the 500 rpm losses below
//! 500 rpm, bilinear between grid points, and scaled as ADVISOR scales a motor: torque by
//! `torque_scale`, speed by `speed_scale`, loss by both (efficiency unchanged). Ours, where
//! ADVISOR's assumptions do not fit: below the first torque column (2.26 N·m unscaled) the loss
//! falls as T² to zero with the torque (ADVISOR holds it at the first column's value); above the
//! last column (20.34 N·m) it grows as T² (ADVISOR clips the torque at its limit instead); above
//! 5000 rpm it holds the last row.
//!
//! The plant does not step with it: `hilbench reproduce` reads it quasi-statically, as ADVISOR
//! and the paper's Simulink model do, at the torque and speed a run went through (rows
//! `mc_pm8.*`). A map gives power lost at an operating point but no circuit, and the plant's
//! converter, its duty control and the controller's current loop need one. Put into the circuit
//! as the two phases' resistance at the operating point, R = L·K_e²/T², MC_PM8 is unstable: at
//! light load its efficiency rises with torque (0.2 → 0.52 across the first six columns at
//! 500 rpm), so the voltage the loss drops, L/i, falls as the current grows — a negative
//! resistance — and over ECE-15 the regen current ran to 2–3 times its command, holding the pack
//! over its maximum voltage for 1.9 s (issue 34, measured with that option, then removed). Taken
//! instead as a drag at no current, its zero-torque loss (ADVISOR's assumption: the first
//! column's, 470 W at 500 rpm unscaled, 1.6 kW scaled onto the paper's motor) would brake the car
//! by some 600 N at 10 km/h whenever it coasts, which nothing in the paper shows.

use serde::{Deserialize, Serialize};

/// ADVISOR's torque unit conversion in MC_PM8.m: lbf·in → N·m (4.448 N/lbf, 3.281 ft/m, 12 in/ft).
const LBF_IN_TO_NM: f64 = 4.448 / 3.281 / 12.0;

/// How the map is scaled onto a machine (ADVISOR's `mc_trq_scale`, `mc_spd_scale`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MapScaling {
    /// Torque scale: the machine's torque over the map's (its shaft torque, before the gear).
    pub torque_scale: f64,
    /// Speed scale: the machine's shaft speed over the map's.
    pub speed_scale: f64,
}

impl MapScaling {
    /// MC_PM8 scaled onto the paper's vehicle motor as the plant models it (at the wheel, gear 1):
    /// torque so that MC_PM8's peak, 18.36 N·m continuous × 225/163 overtorque = 25.34 N·m,
    /// becomes the paper's 520.88 N·m (× 20.55); speed so that the end of MC_PM8's flat torque
    /// curve, 4500 rpm (where its 17.17 N·m continuous is the paper's "8 kW"), becomes the paper
    /// motor's corner, 40 kW / 520.88 N·m = 76.8 rad/s (× 0.163). Both are our choices: the paper
    /// says only that it downsized MC_PM8 "by reducing the torque" by the ratio 8 kW : 7 kW, which
    /// can give neither its 40 kW nor its 520.88 N·m.
    pub fn paper_vehicle() -> Self {
        let table = EfficiencyTable::mc_pm8();
        let peak_nm = table.max_torque_nm[0] * table.overtorque_factor;
        let corner_radps = 40_000.0 / 520.88;
        Self { torque_scale: 520.88 / peak_nm, speed_scale: corner_radps / (4500.0 * std::f64::consts::PI / 30.0) }
    }
}

/// The map as the data file holds it.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EfficiencyTable {
    /// Speed rows, rpm.
    pub speed_rpm: Vec<f64>,
    /// Torque columns, lbf·in (ADVISOR's unit).
    pub torque_lbf_in: Vec<f64>,
    /// Motoring efficiency, one row per speed.
    pub efficiency: Vec<Vec<f64>>,
    /// Continuous torque limit at 0, 500, …, 5000 rpm, N·m.
    pub max_torque_nm: Vec<f64>,
    /// Intermittent over continuous torque.
    pub overtorque_factor: f64,
}

impl EfficiencyTable {
    /// ADVISOR's MC_PM8 (data/mc_pm8.toml, compiled in).
    pub fn mc_pm8() -> Self {
        match toml::from_str(include_str!("../data/mc_pm8.toml")) {
            Ok(t) => t,
            Err(e) => unreachable!("data/mc_pm8.toml is compiled in and parsed by a unit test: {e}"),
        }
    }
}

/// MC_PM8's losses, scaled: W at a torque (N·m) and speed (rad/s) of the machine.
#[derive(Clone, Debug, PartialEq)]
pub struct LossMap {
    speeds_radps: Vec<f64>,
    torques_nm: Vec<f64>,
    /// Loss, W, `[speed][torque]`.
    loss_w: Vec<Vec<f64>>,
}

impl LossMap {
    /// MC_PM8 with the given scaling.
    pub fn mc_pm8(scaling: MapScaling) -> Self {
        let t = EfficiencyTable::mc_pm8();
        let speeds_radps: Vec<f64> =
            t.speed_rpm.iter().map(|n| n * std::f64::consts::PI / 30.0 * scaling.speed_scale).collect();
        let torques_nm: Vec<f64> = t.torque_lbf_in.iter().map(|x| x * LBF_IN_TO_NM * scaling.torque_scale).collect();
        let loss_w = t
            .efficiency
            .iter()
            .zip(&speeds_radps)
            .map(|(row, w)| row.iter().zip(&torques_nm).map(|(eta, tq)| (1.0 / eta - 1.0) * tq * w).collect())
            .collect();
        Self { speeds_radps, torques_nm, loss_w }
    }

    /// Loss at `torque_nm` (either sign: losses are symmetric) and `speed_radps` (either sign).
    pub fn loss_w(&self, torque_nm: f64, speed_radps: f64) -> f64 {
        let t = torque_nm.abs();
        let (t_lo, t_hi) = (self.torques_nm[0], self.torques_nm[self.torques_nm.len() - 1]);
        let tc = t.clamp(t_lo, t_hi);
        let row = crate::battery::locate(&self.speeds_radps, speed_radps.abs());
        let col = crate::battery::locate(&self.torques_nm, tc);
        let at = |r: usize| crate::battery::lerp1(&self.loss_w[r], col);
        let l = at(row.0) + (at(row.0 + 1) - at(row.0)) * row.1;
        // Below the first column and above the last, as T² (see the module doc).
        l * (t / tc).powi(2)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const UNIT: MapScaling = MapScaling { torque_scale: 1.0, speed_scale: 1.0 };

    #[test]
    fn the_data_file_is_the_positive_half_of_advisors_map() {
        let t = EfficiencyTable::mc_pm8();
        assert_eq!((t.speed_rpm.len(), t.torque_lbf_in.len()), (10, 9));
        assert!(t.efficiency.iter().all(|r| r.len() == 9 && r.iter().all(|e| (0.0..1.0).contains(e))));
        assert_eq!(t.max_torque_nm.len(), 11);
        // The first column, 20 lbf·in, is 2.26 N·m (docs/reference/plant-data.md §5).
        assert!((t.torque_lbf_in[0] * LBF_IN_TO_NM - 2.26).abs() < 0.005);
        // MC_PM8's continuous torque at 4500 rpm is the paper's "8 kW".
        let kw = t.max_torque_nm[9] * 4500.0 * std::f64::consts::PI / 30.0 / 1e3;
        assert!((kw - 8.09).abs() < 0.01, "{kw} kW");
    }

    #[test]
    fn losses_at_grid_points_follow_the_efficiencies_and_scale_with_power() {
        let m = LossMap::mc_pm8(UNIT);
        // 2000 rpm, 60 lbf·in: η 0.865 (plant-data.md §5's 2000 rpm row, third column).
        let (w, t) = (2000.0 * std::f64::consts::PI / 30.0, 60.0 * LBF_IN_TO_NM);
        let want = (1.0 / 0.865 - 1.0) * t * w;
        assert!((m.loss_w(t, w) - want).abs() < 1e-9 * want, "{} vs {want}", m.loss_w(t, w));
        // Generating at the same torque loses the same: efficiency 2 − 1/η.
        assert_eq!(m.loss_w(-t, w), m.loss_w(t, w));
        assert!(((t * w - m.loss_w(-t, w)) / (t * w) - (2.0 - 1.0 / 0.865)).abs() < 1e-12);
        // Below 500 rpm, the 500 rpm losses (ADVISOR's zero-speed row).
        let w500 = 500.0 * std::f64::consts::PI / 30.0;
        assert_eq!(m.loss_w(t, 10.0), m.loss_w(t, w500));
        // Scaled by torque 20 and speed 0.2: the loss scales by 4, the efficiency does not move.
        let s = LossMap::mc_pm8(MapScaling { torque_scale: 20.0, speed_scale: 0.2 });
        assert!((s.loss_w(20.0 * t, 0.2 * w) - 4.0 * m.loss_w(t, w)).abs() < 1e-9 * want);
        // Between grid points, bilinear: midway in speed between 2000 and 2500 rpm.
        let mid = m.loss_w(t, 2250.0 * std::f64::consts::PI / 30.0);
        let w2500 = 2500.0 * std::f64::consts::PI / 30.0;
        let want_mid = 0.5 * ((1.0 / 0.865 - 1.0) * t * w + (1.0 / 0.875 - 1.0) * t * w2500);
        assert!((mid - want_mid).abs() < 1e-9 * want_mid);
    }

    #[test]
    fn the_paper_vehicle_scaling_puts_mc_pm8s_peak_at_520_nm_and_its_corner_at_40_kw() {
        let s = MapScaling::paper_vehicle();
        assert!((s.torque_scale - 20.552).abs() < 1e-3 && (s.speed_scale - 0.16299).abs() < 1e-4, "{s:?}");
        let m = LossMap::mc_pm8(s);
        // Below the first column the loss falls with the square of the torque, to zero.
        let (t1, w) = (20.0 * LBF_IN_TO_NM * s.torque_scale, 30.0);
        assert!((m.loss_w(0.5 * t1, w) - 0.25 * m.loss_w(t1, w)).abs() < 1e-9 * m.loss_w(t1, w));
        assert_eq!(m.loss_w(0.0, w), 0.0);
    }
}
