//! Per-cell data of the pack: ADVISOR's ESS_LI7 tables (docs/reference/plant-data.md §4), their
//! validation, and nothing that depends on the rest of the plant — the parameter set and the
//! battery model both use it.

use serde::{Deserialize, Serialize};

use crate::error::ParamError;

/// Per-cell tables over SOC (columns) and temperature (rows).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CellTable {
    /// SOC grid 0..1, strictly increasing.
    pub soc: Vec<f64>,
    /// Temperature grid, °C, strictly increasing.
    pub temperature_degc: Vec<f64>,
    /// Capacity per temperature row, Ah.
    pub capacity_ah: Vec<f64>,
    /// Coulombic efficiency per temperature row.
    pub coulombic_efficiency: Vec<f64>,
    /// Open-circuit voltage, V: one row per temperature.
    pub ocv_v: Vec<Vec<f64>>,
    /// Discharge resistance, Ω.
    pub r_discharge_ohm: Vec<Vec<f64>>,
    /// Charge resistance, Ω.
    pub r_charge_ohm: Vec<Vec<f64>>,
}

impl Default for CellTable {
    fn default() -> Self {
        Self::ess_li7()
    }
}

impl CellTable {
    /// ADVISOR's ESS_LI7 (data/ess_li7.toml, compiled in).
    pub fn ess_li7() -> Self {
        match toml::from_str(include_str!("../data/ess_li7.toml")) {
            Ok(t) => t,
            Err(e) => unreachable!("data/ess_li7.toml is compiled in and parsed by a unit test: {e}"),
        }
    }

    /// Checks grid monotonicity, table shapes and physical ranges.
    pub fn validate(&self, field: &str) -> Result<(), ParamError> {
        let err = |sub: &str, problem: String| ParamError::Invalid { field: format!("{field}.{sub}"), problem };
        let increasing =
            |v: &[f64]| v.len() >= 2 && v.windows(2).all(|w| w[0] < w[1]) && v.iter().all(|x| x.is_finite());
        if !increasing(&self.soc) {
            return Err(err("soc", "must increase strictly, with at least two finite points".into()));
        }
        if !increasing(&self.temperature_degc) {
            return Err(err("temperature_degc", "must increase strictly, with at least two finite points".into()));
        }
        let (rows, cols) = (self.temperature_degc.len(), self.soc.len());
        for (name, v) in [("capacity_ah", &self.capacity_ah), ("coulombic_efficiency", &self.coulombic_efficiency)] {
            if v.len() != rows {
                return Err(err(name, format!("needs {rows} values, one per temperature (got {})", v.len())));
            }
        }
        if self.capacity_ah.iter().any(|c| !(c.is_finite() && *c > 0.0)) {
            return Err(err("capacity_ah", "values must be positive".into()));
        }
        if self.coulombic_efficiency.iter().any(|c| !(c.is_finite() && *c > 0.0 && *c <= 1.0)) {
            return Err(err("coulombic_efficiency", "values must be within (0, 1]".into()));
        }
        for (name, t) in
            [("ocv_v", &self.ocv_v), ("r_discharge_ohm", &self.r_discharge_ohm), ("r_charge_ohm", &self.r_charge_ohm)]
        {
            if t.len() != rows || t.iter().any(|r| r.len() != cols) {
                return Err(err(name, format!("needs {rows} rows of {cols} values")));
            }
            if t.iter().flatten().any(|x| !(x.is_finite() && *x > 0.0)) {
                return Err(err(name, "values must be positive".into()));
            }
        }
        if self.ocv_v.iter().any(|r| r.windows(2).any(|w| w[1] < w[0])) {
            return Err(err("ocv_v", "must not decrease with SOC".into()));
        }
        Ok(())
    }
}
