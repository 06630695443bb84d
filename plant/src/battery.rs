//! The Li-ion pack: ADVISOR ESS_LI7 cells (OCV, charge and discharge resistance over SOC and
//! temperature), SOC by coulomb counting as in the paper's eqs. (14)–(15), a lumped thermal model,
//! and the BMS's current limits.
//!
//! BMS limits are the lesser of a C-rate rating (derated when cold) and what keeps the cell
//! voltage within its limits at the present OCV and resistance. The voltage term is what tapers
//! charging towards full: at SOC 0.9 and 25 °C the 20-cell pack sits 1.5 V under its 78 V limit,
//! which with 49 mΩ allows about 30 A — a limit the paper's SOC-0.9 simulations do not show.

pub use crate::cell::CellTable;
use crate::params::BatteryParams;

/// Index and weight for linear interpolation on a strictly increasing grid, clamped at the ends.
/// Public so that a fit of the cell tables (`bench::fit`) weights their nodes exactly as the plant
/// interpolates them.
pub fn locate(grid: &[f64], x: f64) -> (usize, f64) {
    let last = grid.len() - 1;
    if x <= grid[0] {
        return (0, 0.0);
    }
    if x >= grid[last] {
        return (last - 1, 1.0);
    }
    let mut i = 0;
    while i + 1 < last && grid[i + 1] <= x {
        i += 1;
    }
    (i, (x - grid[i]) / (grid[i + 1] - grid[i]))
}

/// Linear interpolation at a [`locate`] result.
pub fn lerp1(v: &[f64], (i, w): (usize, f64)) -> f64 {
    v[i] + (v[i + 1] - v[i]) * w
}

fn lerp2(t: &[Vec<f64>], row: (usize, f64), col: (usize, f64)) -> f64 {
    let a = lerp1(&t[row.0], col);
    let b = lerp1(&t[row.0 + 1], col);
    a + (b - a) * row.1
}

/// The pack's electrical characteristics at one SOC and temperature.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct PackElectrics {
    /// Open-circuit voltage.
    pub ocv_v: f64,
    /// Internal resistance when charging.
    pub r_charge_ohm: f64,
    /// Internal resistance when discharging.
    pub r_discharge_ohm: f64,
    /// Capacity at this temperature.
    pub capacity_ah: f64,
    /// Coulombic efficiency at this temperature.
    pub coulombic_efficiency: f64,
    /// BMS: largest charging current.
    pub max_charge_a: f64,
    /// BMS: largest discharging current.
    pub max_discharge_a: f64,
    /// Highest allowed terminal voltage.
    pub max_voltage_v: f64,
    /// Lowest allowed terminal voltage.
    pub min_voltage_v: f64,
}

/// Battery state.
#[derive(Clone, Debug, PartialEq)]
pub struct Battery {
    params: BatteryParams,
    /// State of charge 0..1.
    pub soc: f64,
    /// Pack temperature, °C.
    pub temperature_degc: f64,
    /// Multiplier on both internal resistances (fault scripts: an aged or damaged pack).
    pub resistance_scale: f64,
    /// BMS limit overrides (fault scripts), A; `None` = computed.
    pub charge_limit_override_a: Option<f64>,
    /// See `charge_limit_override_a`.
    pub discharge_limit_override_a: Option<f64>,
}

fn ramp(x: f64, x0: f64, x1: f64) -> f64 {
    ((x - x0) / (x1 - x0)).clamp(0.0, 1.0)
}

impl Battery {
    /// A pack at its initial SOC and temperature.
    pub fn new(params: &BatteryParams) -> Self {
        Self {
            params: params.clone(),
            soc: params.initial_soc,
            temperature_degc: params.initial_temperature_degc,
            resistance_scale: 1.0,
            charge_limit_override_a: None,
            discharge_limit_override_a: None,
        }
    }

    /// Characteristics at the present state.
    pub fn electrics(&self) -> PackElectrics {
        let p = &self.params;
        let cell = &p.cell;
        let n = f64::from(p.cells_series);
        let row = locate(&cell.temperature_degc, self.temperature_degc);
        let col = locate(&cell.soc, self.soc);
        let r_scale = n / p.capacity_scale * self.resistance_scale;
        let ocv_v = n * lerp2(&cell.ocv_v, row, col);
        let r_charge_ohm = lerp2(&cell.r_charge_ohm, row, col) * r_scale;
        let r_discharge_ohm = lerp2(&cell.r_discharge_ohm, row, col) * r_scale;
        let capacity_ah = lerp1(&cell.capacity_ah, row) * p.capacity_scale;
        let max_voltage_v = n * p.cell_voltage_max_v;
        let min_voltage_v = n * p.cell_voltage_min_v;
        let t = self.temperature_degc;
        let charge_rating =
            p.max_charge_c_rate * capacity_ah * ramp(t, p.charge_derate_zero_degc, p.charge_derate_full_degc);
        let cold = ramp(t, p.discharge_derate_cold_degc, p.discharge_derate_full_degc);
        let discharge_rating =
            p.max_discharge_c_rate * capacity_ah * (p.discharge_derate_floor + (1.0 - p.discharge_derate_floor) * cold);
        let headroom_charge = ((max_voltage_v - ocv_v) / r_charge_ohm).max(0.0);
        let headroom_discharge = ((ocv_v - min_voltage_v) / r_discharge_ohm).max(0.0);
        PackElectrics {
            ocv_v,
            r_charge_ohm,
            r_discharge_ohm,
            capacity_ah,
            coulombic_efficiency: lerp1(&cell.coulombic_efficiency, row),
            max_charge_a: self.charge_limit_override_a.unwrap_or(charge_rating.min(headroom_charge)),
            max_discharge_a: self.discharge_limit_override_a.unwrap_or(discharge_rating.min(headroom_discharge)),
            max_voltage_v,
            min_voltage_v,
        }
    }

    /// Coulomb counting over `h` seconds at pack current `current_a` (positive discharging):
    /// discharge removes i/η from the charge (paper eq. 14), charge adds i (eq. 15). Heat
    /// `loss_w` warms the pack, which loses heat to ambient.
    pub fn integrate(&mut self, e: &PackElectrics, current_a: f64, loss_w: f64, h: f64) {
        let q_as = e.capacity_ah * 3600.0;
        let dq = if current_a > 0.0 { current_a / e.coulombic_efficiency } else { current_a };
        self.soc = (self.soc - dq * h / q_as).clamp(0.0, 1.0);
        let p = &self.params;
        let cooling = p.heat_transfer_w_per_k * (self.temperature_degc - p.ambient_temperature_degc);
        self.temperature_degc += (loss_w - cooling) * h / p.heat_capacity_j_per_k;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pack_at(soc: f64, t: f64) -> PackElectrics {
        let mut b = Battery::new(&BatteryParams::default());
        b.soc = soc;
        b.temperature_degc = t;
        b.electrics()
    }

    #[test]
    fn compiled_in_table_is_valid() {
        CellTable::ess_li7().validate("cell").unwrap();
    }

    #[test]
    fn pack_matches_the_reference_figures() {
        // docs/reference/plant-data.md §4: 20s OCV at 25 °C 62.48…77.96 V; charge R 37–49 mΩ over 40–100 % SOC.
        assert!((pack_at(0.0, 25.0).ocv_v - 62.48).abs() < 1e-9);
        assert!((pack_at(1.0, 25.0).ocv_v - 77.96).abs() < 1e-9);
        for soc in [0.4, 0.6, 0.8, 1.0] {
            let r = pack_at(soc, 25.0).r_charge_ohm;
            assert!((0.037..=0.0495).contains(&r), "soc {soc}: {r}");
        }
        assert!((pack_at(0.5, 25.0).capacity_ah - 16.666).abs() < 0.01);
    }

    #[test]
    fn charge_limit_tapers_to_zero_towards_full_and_when_cold() {
        let at = |soc, t| pack_at(soc, t).max_charge_a;
        assert!(at(0.5, 25.0) > at(0.9, 25.0));
        assert!(at(0.9, 25.0) > at(0.99, 25.0));
        assert!(at(1.0, 25.0) < 1.0);
        assert!(at(0.5, 0.0) < at(0.5, 25.0));
        assert_eq!(at(0.5, -10.0), 0.0);
        // Headroom at SOC 0.9, 25 °C: (78 − 76.5 V) / 49.2 mΩ ≈ 30.5 A.
        assert!((at(0.9, 25.0) - 30.5).abs() < 0.5, "{}", at(0.9, 25.0));
    }

    #[test]
    fn coulomb_counting_follows_eqs_14_and_15() {
        let mut b = Battery::new(&BatteryParams { heat_transfer_w_per_k: 0.0, ..BatteryParams::default() });
        b.soc = 0.5;
        let e = b.electrics();
        b.integrate(&e, -e.capacity_ah, 0.0, 360.0); // charge at 1 C for 0.1 h
        assert!((b.soc - 0.6).abs() < 1e-12);
        b.integrate(&e, e.capacity_ah, 0.0, 360.0); // discharge at 1 C: i/η is removed
        assert!((b.soc - (0.6 - 0.1 / e.coulombic_efficiency)).abs() < 1e-12);
    }
}
