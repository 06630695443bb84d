//! Plant parameters: serde structs loadable from TOML, with defaults and validation.
//!
//! Every struct is `#[serde(default)]`, so a scenario overrides only what it names
//! (`[vehicle] mass_kg = 1500`) and inherits the paper's vehicle for the rest. Unknown fields are
//! errors: a misspelt parameter must not silently fall back to its default.
//!
//! Values marked "estimate" are not given by the paper or its sources; each says why it was
//! chosen, and none was tuned to reproduce a figure.

use serde::{Deserialize, Serialize};

use crate::cell::CellTable;
use crate::tyre::Surface;

pub use crate::error::ParamError;

fn invalid(field: &str, problem: impl Into<String>) -> ParamError {
    ParamError::Invalid { field: field.to_string(), problem: problem.into() }
}

/// Body and wheels. Defaults: the paper's vehicle (Sec. V-A) and the report's I-curve geometry.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct VehicleParams {
    /// Vehicle mass including battery (paper: 1325 kg).
    pub mass_kg: f64,
    /// Frontal area (paper: 2.57 m²).
    pub frontal_area_m2: f64,
    /// Aerodynamic drag coefficient (paper: 0.30).
    pub drag_coefficient: f64,
    /// Air density (paper: 1.2 kg/m³).
    pub air_density_kgpm3: f64,
    /// Rolling resistance coefficient (paper: 0.008).
    pub rolling_coefficient: f64,
    /// Wheel rolling radius (paper: 0.3 m).
    pub wheel_radius_m: f64,
    /// Height of the centre of gravity (report appendix: 0.5 m).
    pub cg_height_m: f64,
    /// Wheelbase (report appendix: 2.6 m).
    pub wheelbase_m: f64,
    /// Distance from the centre of gravity to the rear axle, `b` (report appendix: 1.3 m).
    pub cg_to_rear_axle_m: f64,
    /// Both front wheels with tyres and brake discs. Estimate: 0.9 kg·m² per 205/60 R15 wheel.
    pub wheel_inertia_front_kgm2: f64,
    /// Both rear wheels. Estimate as for the front.
    pub wheel_inertia_rear_kgm2: f64,
    /// Gravitational acceleration.
    pub gravity_mps2: f64,
}

impl Default for VehicleParams {
    fn default() -> Self {
        Self {
            mass_kg: 1325.0,
            frontal_area_m2: 2.57,
            drag_coefficient: 0.30,
            air_density_kgpm3: 1.2,
            rolling_coefficient: 0.008,
            wheel_radius_m: 0.3,
            cg_height_m: 0.5,
            wheelbase_m: 2.6,
            cg_to_rear_axle_m: 1.3,
            wheel_inertia_front_kgm2: 1.8,
            wheel_inertia_rear_kgm2: 1.8,
            gravity_mps2: 9.81,
        }
    }
}

/// Tyre–road contact.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TyreParams {
    /// Surface at the start (the paper's simulation: dry asphalt, μ = 1).
    pub surface: Surface,
    /// Below this speed the slip denominator is held here, so slip stays finite at standstill.
    /// Estimate: 0.5 m/s, the usual order of a slip-model low-speed threshold.
    pub low_speed_mps: f64,
}

impl Default for TyreParams {
    fn default() -> Self {
        Self { surface: Surface::Dry, low_speed_mps: 0.5 }
    }
}

/// Friction brakes, one hydraulic circuit per axle.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BrakeParams {
    /// First-order lag of the hydraulic pressure. Estimate: 40 ms.
    pub time_constant_s: f64,
    /// Largest torque the front circuit can apply (both wheels). Estimate: locks the front axle
    /// at μ = 1 with margin (needs about 2.7 kN·m).
    pub max_torque_front_nm: f64,
    /// Largest torque of the rear circuit (both wheels). Estimate as for the front.
    pub max_torque_rear_nm: f64,
}

impl Default for BrakeParams {
    fn default() -> Self {
        Self { time_constant_s: 0.04, max_torque_front_nm: 4000.0, max_torque_rear_nm: 2500.0 }
    }
}

/// BLDC machine on the front axle and its inverter.
///
/// Losses are resistive (copper, 2·R·i² for the two conducting phases, and a lumped converter
/// resistance) plus an iron-loss term c·E² in the back-EMF, so that motoring and the boost-mode
/// regen circuit share one set of electrical parameters. The paper's own simulation used ADVISOR's
/// MC_PM8 efficiency map instead, which gives power lost at a torque and speed but no circuit;
/// [`crate::loss_map`] holds it and says why the plant cannot step with it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MotorParams {
    /// Motor speed / wheel speed. The paper gives none; 1.0 puts the motor limits at the wheel
    /// (docs/reference/plant-data.md §7).
    pub gear_ratio: f64,
    /// Line-to-line back-EMF constant = torque constant, V·s/rad. Paper motor: 520.88 N·m at
    /// 600 A gives 0.868; its base speed (EMF = 72 V) is then 83 rad/s and 520.88 N·m × 83 rad/s
    /// ≈ 43 kW, consistent with the paper's 40 kW.
    pub ke_vs_per_rad: f64,
    /// Phase resistance R. Estimate: 8 mΩ (no datasheet; 2R·i² is 4.6 kW at 600 A).
    pub phase_resistance_ohm: f64,
    /// Phase inductance L. Estimate: 100 µH (docs/reference/plant-data.md bench motor range 60–120 µH).
    pub phase_inductance_h: f64,
    /// Switch and diode conduction, lumped as a series resistance. Estimate: 4 mΩ.
    pub converter_resistance_ohm: f64,
    /// Rotor inertia (MC_PM8: 0.014 kg·m²).
    pub rotor_inertia_kgm2: f64,
    /// Pole pairs (paper Table II: 8 poles).
    pub pole_pairs: u32,
    /// Peak motoring torque (paper: 520.88 N·m).
    pub max_torque_nm: f64,
    /// Largest regenerative torque the controller may ask for (paper: 322.7 N·m). The plant does
    /// not impose it: in regen the torque follows from duty, speed and pack.
    pub max_regen_torque_nm: f64,
    /// Peak power (paper: 40 kW).
    pub max_power_w: f64,
    /// Inverter current limit (paper: 600 A); above it in regen an overcurrent is counted.
    pub max_current_a: f64,
    /// Undervoltage lockout of the inverter in drive mode (paper: 60 V).
    pub min_voltage_v: f64,
    /// Iron loss P = c·E², E = K_e·ω_motor the back-EMF. Eddy and hysteresis losses follow the
    /// flux and its frequency, so a given machine's grow with its speed squared; written against
    /// the EMF, a gear sweep that rescales K_e by 1/G (the same machine as seen from the wheel)
    /// keeps the same loss at a given road speed, and one that keeps K_e (the same motor geared
    /// faster) raises it with G², as it should. A coefficient on ω² alone would raise it with G²
    /// in both. Estimate: 0.0664 W/V², 344 W at a 72 V EMF (about 1 % of peak power at base speed).
    pub iron_loss_w_per_v2: f64,
    /// Lag of the inverter's current loop in drive mode. Estimate: 1 ms.
    pub drive_current_time_constant_s: f64,
}

impl Default for MotorParams {
    fn default() -> Self {
        Self {
            gear_ratio: 1.0,
            ke_vs_per_rad: 520.88 / 600.0,
            phase_resistance_ohm: 0.008,
            phase_inductance_h: 100e-6,
            converter_resistance_ohm: 0.004,
            rotor_inertia_kgm2: 0.014,
            pole_pairs: 4,
            max_torque_nm: 520.88,
            max_regen_torque_nm: 322.7,
            max_power_w: 40_000.0,
            max_current_a: 600.0,
            min_voltage_v: 60.0,
            iron_loss_w_per_v2: 0.0664,
            drive_current_time_constant_s: 0.001,
        }
    }
}

impl MotorParams {
    /// The paper's test-bench motor (Table II: 72 V, 200 A, 2800 rpm, 7 kW, 8 poles), with the
    /// estimates of docs/reference/plant-data.md §5 (K_e 0.22 V·s/rad line-line, R 12 mΩ, L 90 µH, J 0.015).
    /// Gear ratio 5.28 puts the rated 2800 rpm at 60 km/h, the bench's top test speed.
    pub fn bench_motor() -> Self {
        Self {
            gear_ratio: 5.28,
            ke_vs_per_rad: 0.22,
            phase_resistance_ohm: 0.012,
            phase_inductance_h: 90e-6,
            converter_resistance_ohm: 0.004,
            rotor_inertia_kgm2: 0.015,
            pole_pairs: 4,
            max_torque_nm: 44.0,
            max_regen_torque_nm: 44.0,
            max_power_w: 7_000.0,
            max_current_a: 200.0,
            min_voltage_v: 50.0,
            iron_loss_w_per_v2: 0.0413,
            drive_current_time_constant_s: 0.001,
        }
    }
}

/// Li-ion pack from ADVISOR ESS_LI7 cells.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BatteryParams {
    /// Cells in series (paper: 72 V nominal → 20 ESS_LI7 cells).
    pub cells_series: u32,
    /// Capacity and parallel scale on the cell (1.2 kWh / 72 V = 16.67 Ah = 7.035 Ah × 2.369).
    pub capacity_scale: f64,
    /// Cell tables (default: `data/ess_li7.toml`).
    pub cell: CellTable,
    /// Initial state of charge 0..1 (paper: 0.9).
    pub initial_soc: f64,
    /// Initial pack temperature.
    pub initial_temperature_degc: f64,
    /// Ambient temperature for the thermal model.
    pub ambient_temperature_degc: f64,
    /// Heat capacity of the pack. Estimate: 20 kg × 1 kJ/(kg·K).
    pub heat_capacity_j_per_k: f64,
    /// Heat transfer to ambient. Estimate: 5 W/K (natural convection).
    pub heat_transfer_w_per_k: f64,
    /// Cell voltage limits (ESS_LI7: 2.0–3.9 V).
    pub cell_voltage_min_v: f64,
    /// Upper cell voltage limit.
    pub cell_voltage_max_v: f64,
    /// BMS charge current limit in C at full temperature rating. Estimate: 10 C (HEV power cells).
    pub max_charge_c_rate: f64,
    /// BMS discharge current limit in C. Estimate: 20 C.
    pub max_discharge_c_rate: f64,
    /// Charging is derated linearly from 0 at this temperature … Estimate: −10 °C.
    pub charge_derate_zero_degc: f64,
    /// … to full at this one. Estimate: 15 °C.
    pub charge_derate_full_degc: f64,
    /// Discharge derating floor (fraction of the limit) at and below `discharge_derate_cold_degc`.
    pub discharge_derate_floor: f64,
    /// Estimate: −20 °C.
    pub discharge_derate_cold_degc: f64,
    /// Full discharge rating from here. Estimate: 10 °C.
    pub discharge_derate_full_degc: f64,
}

impl Default for BatteryParams {
    fn default() -> Self {
        Self {
            cells_series: 20,
            capacity_scale: 2.369,
            cell: CellTable::ess_li7(),
            initial_soc: 0.9,
            initial_temperature_degc: 25.0,
            ambient_temperature_degc: 25.0,
            heat_capacity_j_per_k: 20_000.0,
            heat_transfer_w_per_k: 5.0,
            cell_voltage_min_v: 2.0,
            cell_voltage_max_v: 3.9,
            max_charge_c_rate: 10.0,
            max_discharge_c_rate: 20.0,
            charge_derate_zero_degc: -10.0,
            charge_derate_full_degc: 15.0,
            discharge_derate_floor: 0.3,
            discharge_derate_cold_degc: -20.0,
            discharge_derate_full_degc: 10.0,
        }
    }
}

/// Numerical integration.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct IntegrationParams {
    /// Longest internal sub-step; a step of `dt` runs ⌈dt / max_substep_s⌉ sub-steps.
    pub max_substep_s: f64,
    /// Longest sub-step in a calm step (see [`crate::Plant::step`]: moving faster than
    /// [`crate::plant::CALM_SPEED_MPS`], both tyres in their linear range, no mode change); the
    /// default 1 ms runs such a step in one sub-step. Set it to `max_substep_s` to sub-step every
    /// step the same.
    pub calm_substep_s: f64,
}

impl Default for IntegrationParams {
    fn default() -> Self {
        Self { max_substep_s: 250e-6, calm_substep_s: 1e-3 }
    }
}

/// Everything the plant needs.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, Default)]
#[serde(default, deny_unknown_fields)]
pub struct PlantParams {
    /// Body and wheels.
    pub vehicle: VehicleParams,
    /// Tyre–road contact.
    pub tyre: TyreParams,
    /// Friction brakes.
    pub brakes: BrakeParams,
    /// BLDC machine and inverter.
    pub motor: MotorParams,
    /// Battery pack.
    pub battery: BatteryParams,
    /// Integration.
    pub integration: IntegrationParams,
}

impl PlantParams {
    /// The paper's vehicle (the default).
    pub fn paper_vehicle() -> Self {
        Self::default()
    }

    /// The paper's vehicle with the Table II test-bench motor.
    pub fn bench_motor() -> Self {
        Self { motor: MotorParams::bench_motor(), ..Self::default() }
    }

    /// Parses TOML (fields not named keep their defaults) and validates.
    pub fn from_toml_str(text: &str, file: &str) -> Result<Self, ParamError> {
        let params: Self =
            toml::from_str(text).map_err(|e| ParamError::Toml { file: file.to_string(), message: e.to_string() })?;
        params.validate()?;
        Ok(params)
    }

    /// These parameters with the `[plant]` tables of a TOML text (a `hilbench fit` file, or any
    /// scenario-style file) merged over them: keys the text names replace these, the rest stay.
    /// The result is validated; a problem names `file`, and the field as `plant.…`.
    pub fn merged_with_toml(&self, text: &str, file: &str) -> Result<Self, ParamError> {
        let toml_err = |message: String| ParamError::Toml { file: file.to_string(), message };
        let over: toml::Table = toml::from_str(text).map_err(|e| toml_err(e.message().trim().to_string()))?;
        let Some(toml::Value::Table(over)) = over.get("plant") else {
            return Err(toml_err("no [plant] tables (expected the output of `hilbench fit`)".into()));
        };
        fn merge(into: &mut toml::Table, from: &toml::Table) {
            for (k, v) in from {
                match (into.get_mut(k), v) {
                    (Some(toml::Value::Table(a)), toml::Value::Table(b)) => merge(a, b),
                    _ => {
                        into.insert(k.clone(), v.clone());
                    }
                }
            }
        }
        let mut table = match toml::Value::try_from(self) {
            Ok(toml::Value::Table(t)) => t,
            Ok(_) => return Err(toml_err("the plant parameters are not a table".into())),
            Err(e) => return Err(toml_err(format!("the plant parameters do not serialise: {e}"))),
        };
        merge(&mut table, over);
        let p: Self = toml::Value::Table(table)
            .try_into()
            .map_err(|e: toml::de::Error| toml_err(format!("[plant]: {}", e.message().trim())))?;
        p.validate().map_err(|e| toml_err(format!("plant.{e}")))?;
        Ok(p)
    }

    /// Checks every parameter; the first problem found is returned with its field path.
    pub fn validate(&self) -> Result<(), ParamError> {
        match self.problems().into_iter().next() {
            Some(e) => Err(e),
            None => Ok(()),
        }
    }

    /// Every problem of the parameter set, each with its field path, in declaration order.
    ///
    /// Besides sign and finiteness, every quantity has an upper bound well beyond any road
    /// vehicle (a 100 t truck, a 10 V·s/rad machine, a 1000-cell pack): a value past it is a typo
    /// or a unit mistake, and a plant built from it would either overflow its floating point or
    /// need more sub-steps than any run can afford. The bounds are documented in
    /// `docs/parameters.md`.
    pub fn problems(&self) -> Vec<ParamError> {
        let mut c = Checker::default();
        let v = &self.vehicle;
        c.range("vehicle.mass_kg", v.mass_kg, Open(0.0), 100_000.0);
        c.range("vehicle.frontal_area_m2", v.frontal_area_m2, Closed(0.0), 50.0);
        c.range("vehicle.drag_coefficient", v.drag_coefficient, Closed(0.0), 5.0);
        c.range("vehicle.air_density_kgpm3", v.air_density_kgpm3, Closed(0.0), 5.0);
        c.range("vehicle.rolling_coefficient", v.rolling_coefficient, Closed(0.0), 0.5);
        c.range("vehicle.wheel_radius_m", v.wheel_radius_m, Open(0.0), 2.0);
        c.range("vehicle.cg_height_m", v.cg_height_m, Open(0.0), 5.0);
        c.range("vehicle.wheelbase_m", v.wheelbase_m, Open(0.0), 20.0);
        c.range("vehicle.cg_to_rear_axle_m", v.cg_to_rear_axle_m, Open(0.0), 20.0);
        if v.cg_to_rear_axle_m >= v.wheelbase_m {
            c.push("vehicle.cg_to_rear_axle_m", "must be less than vehicle.wheelbase_m");
        }
        c.range("vehicle.wheel_inertia_front_kgm2", v.wheel_inertia_front_kgm2, Open(0.0), 1000.0);
        c.range("vehicle.wheel_inertia_rear_kgm2", v.wheel_inertia_rear_kgm2, Open(0.0), 1000.0);
        c.range("vehicle.gravity_mps2", v.gravity_mps2, Open(0.0), 30.0);
        if let Err(e) = self.tyre.surface.validate("tyre.surface") {
            c.errors.push(e);
        }
        c.range("tyre.low_speed_mps", self.tyre.low_speed_mps, Open(0.0), 10.0);
        c.range("brakes.time_constant_s", self.brakes.time_constant_s, Open(0.0), 10.0);
        c.range("brakes.max_torque_front_nm", self.brakes.max_torque_front_nm, Closed(0.0), 1e6);
        c.range("brakes.max_torque_rear_nm", self.brakes.max_torque_rear_nm, Closed(0.0), 1e6);
        let m = &self.motor;
        c.range("motor.gear_ratio", m.gear_ratio, Open(0.0), 50.0);
        c.range("motor.ke_vs_per_rad", m.ke_vs_per_rad, Open(0.0), 10.0);
        c.range("motor.phase_resistance_ohm", m.phase_resistance_ohm, Open(0.0), 10.0);
        c.range("motor.phase_inductance_h", m.phase_inductance_h, Open(0.0), 1.0);
        c.range("motor.converter_resistance_ohm", m.converter_resistance_ohm, Closed(0.0), 10.0);
        c.range("motor.rotor_inertia_kgm2", m.rotor_inertia_kgm2, Closed(0.0), 100.0);
        if !(1..=64).contains(&m.pole_pairs) {
            c.push("motor.pole_pairs", format!("must be within 1..64 (got {})", m.pole_pairs));
        }
        c.range("motor.max_torque_nm", m.max_torque_nm, Open(0.0), 1e5);
        c.range("motor.max_regen_torque_nm", m.max_regen_torque_nm, Closed(0.0), 1e5);
        c.range("motor.max_power_w", m.max_power_w, Open(0.0), 1e7);
        c.range("motor.max_current_a", m.max_current_a, Open(0.0), 1e5);
        c.range("motor.min_voltage_v", m.min_voltage_v, Closed(0.0), 1e4);
        c.range("motor.iron_loss_w_per_v2", m.iron_loss_w_per_v2, Closed(0.0), 1e3);
        c.range("motor.drive_current_time_constant_s", m.drive_current_time_constant_s, Open(0.0), 10.0);
        let b = &self.battery;
        if !(1..=1000).contains(&b.cells_series) {
            c.push("battery.cells_series", format!("must be within 1..1000 (got {})", b.cells_series));
        }
        c.range("battery.capacity_scale", b.capacity_scale, Open(0.0), 1e4);
        if let Err(e) = b.cell.validate("battery.cell") {
            c.errors.push(e);
        }
        c.range("battery.initial_soc", b.initial_soc, Closed(0.0), 1.0);
        c.range("battery.initial_temperature_degc", b.initial_temperature_degc, Closed(-60.0), 100.0);
        c.range("battery.ambient_temperature_degc", b.ambient_temperature_degc, Closed(-60.0), 100.0);
        c.range("battery.heat_capacity_j_per_k", b.heat_capacity_j_per_k, Open(0.0), 1e9);
        c.range("battery.heat_transfer_w_per_k", b.heat_transfer_w_per_k, Closed(0.0), 1e6);
        c.range("battery.cell_voltage_min_v", b.cell_voltage_min_v, Open(0.0), 10.0);
        c.range("battery.cell_voltage_max_v", b.cell_voltage_max_v, Open(0.0), 10.0);
        if b.cell_voltage_max_v <= b.cell_voltage_min_v {
            c.push("battery.cell_voltage_max_v", "must be above battery.cell_voltage_min_v");
        }
        c.range("battery.max_charge_c_rate", b.max_charge_c_rate, Closed(0.0), 1000.0);
        c.range("battery.max_discharge_c_rate", b.max_discharge_c_rate, Closed(0.0), 1000.0);
        for (f, t) in [
            ("battery.charge_derate_zero_degc", b.charge_derate_zero_degc),
            ("battery.charge_derate_full_degc", b.charge_derate_full_degc),
            ("battery.discharge_derate_cold_degc", b.discharge_derate_cold_degc),
            ("battery.discharge_derate_full_degc", b.discharge_derate_full_degc),
        ] {
            c.range(f, t, Closed(-100.0), 150.0);
        }
        if b.charge_derate_full_degc <= b.charge_derate_zero_degc {
            c.push("battery.charge_derate_full_degc", "must be above battery.charge_derate_zero_degc");
        }
        if b.discharge_derate_full_degc <= b.discharge_derate_cold_degc {
            c.push("battery.discharge_derate_full_degc", "must be above battery.discharge_derate_cold_degc");
        }
        c.range("battery.discharge_derate_floor", b.discharge_derate_floor, Closed(0.0), 1.0);
        // Below 10 µs a 1 ms step needs more than 100 sub-steps: a day-long run would take hours.
        c.range("integration.max_substep_s", self.integration.max_substep_s, Closed(1e-5), 0.01);
        c.range("integration.calm_substep_s", self.integration.calm_substep_s, Closed(1e-5), 0.01);
        if self.integration.calm_substep_s < self.integration.max_substep_s {
            c.push("integration.calm_substep_s", "must be at least integration.max_substep_s");
        }
        c.errors
    }
}

/// A lower bound, open or closed.
#[derive(Clone, Copy)]
enum Lower {
    Open(f64),
    Closed(f64),
}
use Lower::{Closed, Open};

#[derive(Default)]
struct Checker {
    errors: Vec<ParamError>,
}

impl Checker {
    fn push(&mut self, field: &str, problem: impl Into<String>) {
        self.errors.push(invalid(field, problem));
    }

    /// `v` within (lo, hi] or [lo, hi], finite.
    fn range(&mut self, field: &str, v: f64, lo: Lower, hi: f64) {
        let (ok_lo, shown) = match lo {
            Open(l) => (v > l, format!("({l}, {hi}]")),
            Closed(l) => (v >= l, format!("[{l}, {hi}]")),
        };
        if !(v.is_finite() && ok_lo && v <= hi) {
            self.push(field, format!("must be within {shown} (got {v})"));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_and_presets_are_valid() {
        PlantParams::paper_vehicle().validate().unwrap();
        PlantParams::bench_motor().validate().unwrap();
    }

    #[test]
    fn toml_overrides_only_what_it_names() {
        let p =
            PlantParams::from_toml_str("[vehicle]\nmass_kg = 1500.0\n[tyre]\nsurface = \"ice\"\n", "t.toml").unwrap();
        assert_eq!(p.vehicle.mass_kg, 1500.0);
        assert_eq!(p.vehicle.wheel_radius_m, 0.3);
        assert_eq!(p.tyre.surface, Surface::Ice);
        let p = PlantParams::from_toml_str("[tyre]\nsurface = { mu = 0.45 }\n", "t.toml").unwrap();
        assert_eq!(p.tyre.surface, Surface::Custom { mu: 0.45 });
    }

    #[test]
    fn bad_values_name_their_field() {
        let e = PlantParams::from_toml_str("[vehicle]\nmass_kg = -3.0\n", "t.toml").unwrap_err();
        assert_eq!(e.to_string(), "vehicle.mass_kg: must be within (0, 100000] (got -3)");
        let e = PlantParams::from_toml_str("[vehicle]\nwheel_radius_m = 0.0\n", "t.toml").unwrap_err();
        assert!(e.to_string().starts_with("vehicle.wheel_radius_m"), "{e}");
        let mut p = PlantParams::default();
        p.battery.cell.soc[3] = 0.1;
        assert!(p.validate().unwrap_err().to_string().contains("battery.cell.soc: must increase strictly"));
    }

    #[test]
    fn every_problem_is_reported_and_absurd_magnitudes_are_rejected() {
        let mut p = PlantParams::default();
        p.vehicle.mass_kg = 1e300;
        p.motor.ke_vs_per_rad = 60.0;
        p.battery.cells_series = 0;
        p.integration.max_substep_s = 1e-12;
        let fields: Vec<String> = p
            .problems()
            .into_iter()
            .map(|e| match e {
                ParamError::Invalid { field, .. } => field,
                other => panic!("{other}"),
            })
            .collect();
        assert_eq!(
            fields,
            ["vehicle.mass_kg", "motor.ke_vs_per_rad", "battery.cells_series", "integration.max_substep_s"]
        );
        p = PlantParams::default();
        p.integration.calm_substep_s = 1e-4;
        assert!(p.validate().unwrap_err().to_string().contains("integration.calm_substep_s: must be at least"));
        p = PlantParams::default();
        p.battery.max_charge_c_rate = f64::NAN;
        assert!(p.validate().unwrap_err().to_string().contains("battery.max_charge_c_rate"));
    }

    #[test]
    fn unknown_fields_and_syntax_errors_give_file_and_line() {
        let e = PlantParams::from_toml_str("[vehicle]\nmass = 3.0\n", "car.toml").unwrap_err();
        let s = e.to_string();
        assert!(s.starts_with("car.toml:") && s.contains("line 2") && s.contains("unknown field `mass`"), "{s}");
        let e = PlantParams::from_toml_str("[vehicle\n", "car.toml").unwrap_err();
        assert!(e.to_string().contains("line 1"), "{e}");
    }
}
