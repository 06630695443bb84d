//! `hilbench fit`: the plant's parameters identified from a recorded run.
//!
//! A HIL plant is only as good as its parameters, and several of ours are estimates. A team with
//! a real motor, inverter and pack records a dyno or vehicle run (a candump log with a DBC, or a
//! CSV) and fits the plant to it before the bench's verdicts mean anything for their board.
//!
//! The fits use only what a rig measures (speeds, currents, voltages, duty, temperature, pedal
//! and brake commands), never a plant-internal quantity such as the back-EMF, and each fits the
//! very equation the plant integrates ([`models`] says which). Linear problems are solved by SVD,
//! the nonlinear brake lag by Levenberg–Marquardt ([`lsq`]), both with nalgebra.
//!
//! Validation: the last part of the log (`holdout`) is kept out of the fits, and both the prior
//! and the fitted plant are driven open-loop through it with the logged commands; the report
//! gives the speed and pack-current errors of each, so an improvement is measured, not claimed.

pub mod data;
pub mod lsq;
pub mod models;
pub mod report;

use plant::{Actuation, MotorMode, Plant, PlantParams};
use serde::Serialize;

use data::{Dataset, Quantity as Q};
pub use models::{Estimate, ModelFit};

/// Why a fit could not be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum FitError {
    /// Unreadable or malformed input.
    #[error("{file}: {message}")]
    Input {
        /// The file.
        file: String,
        /// What is wrong, with line and field where known.
        message: String,
    },
    /// A quantity a fit needs is not in the data.
    #[error("{origin}: {needed_by} needs {quantity}, which the data do not have (map it with --columns)")]
    Missing {
        /// The data's origin.
        origin: String,
        /// The quantity.
        quantity: &'static str,
        /// Which fit.
        needed_by: String,
    },
    /// The data do not excite what the fit identifies.
    #[error("{what}: cannot fit: {detail}")]
    NotExcited {
        /// Which fit.
        what: String,
        /// What is missing from the data.
        detail: String,
    },
    /// A numerical failure.
    #[error("{what}: numerical failure: {detail}")]
    Numeric {
        /// Which fit.
        what: String,
        /// What failed.
        detail: String,
    },
}

impl FitError {
    fn input(file: &str, message: impl Into<String>) -> Self {
        FitError::Input { file: file.to_string(), message: message.into() }
    }
}

/// Measured against modelled, for the report's plots.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Trace {
    /// Title.
    pub title: String,
    /// Unit of the values.
    pub unit: String,
    /// Times, s.
    pub time_s: Vec<f64>,
    /// Measured.
    pub measured: Vec<f64>,
    /// The fitted model.
    pub fitted: Vec<f64>,
    /// The prior model, where the plot shows it.
    pub prior: Option<Vec<f64>>,
}

impl Trace {
    fn new(title: &str, unit: &str, time_s: Vec<f64>, measured: Vec<f64>, fitted: Vec<f64>) -> Self {
        Self { title: title.into(), unit: unit.into(), time_s, measured, fitted, prior: None }
    }
}

/// What to fit.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "kebab-case")]
pub enum What {
    /// K_e, winding + converter resistance, inductance, gear ratio.
    Motor,
    /// The same as `motor`: the converter's parameters come out of the same equation.
    Converter,
    /// OCV and resistance at the visited table nodes, capacity.
    Battery,
    /// f0 + f1·v + f2·v² from coast-downs (rolling, drag, iron loss).
    RoadLoad,
    /// Friction-brake lag.
    Brakes,
    /// Everything the data excite (motor, road load, battery, brakes, in that order).
    All,
}

/// The held-out re-simulation.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Validation {
    /// Held-out rows start here, s.
    pub from_s: f64,
    /// … and end here.
    pub to_s: f64,
    /// RMS speed error of the fitted plant, km/h.
    pub speed_rms_kph: f64,
    /// … of the prior plant.
    pub speed_rms_kph_prior: f64,
    /// RMS pack-current error of the fitted plant, A.
    pub pack_current_rms_a: f64,
    /// … of the prior plant.
    pub pack_current_rms_a_prior: f64,
    /// Plots.
    #[serde(skip)]
    pub traces: Vec<Trace>,
}

/// Everything a fit produced.
#[derive(Clone, Debug, Serialize)]
pub struct FitReport {
    /// The data's origin.
    pub origin: String,
    /// What was asked for.
    pub what: What,
    /// The log's first time stamp, s; every other time in the report is from here.
    pub start_s: f64,
    /// Rows in the data.
    pub rows: usize,
    /// Rows used for fitting (the rest is held out).
    pub fit_rows: usize,
    /// The models fitted.
    pub models: Vec<ModelFit>,
    /// Models `all` skipped, with why.
    pub skipped: Vec<String>,
    /// The held-out re-simulation, if the data allow it.
    pub validation: Option<Validation>,
    /// Why there is no validation.
    pub validation_skipped: Option<String>,
    /// Fitted parameters (the prior with every written estimate applied).
    #[serde(skip)]
    pub fitted: PlantParams,
}

/// One model's fit, and for the battery its corrected parameters.
type Fitted = (ModelFit, Option<plant::params::BatteryParams>);

/// (time s, measured, simulated).
pub type Sample = [f64; 3];

/// Sets a written estimate in `p`. Only names the fits produce are known here.
fn apply(p: &mut PlantParams, e: &Estimate) {
    if !e.written {
        return;
    }
    let v = e.value;
    match e.name.as_str() {
        "motor.ke_vs_per_rad" => p.motor.ke_vs_per_rad = v,
        "motor.phase_resistance_ohm" => p.motor.phase_resistance_ohm = v,
        "motor.converter_resistance_ohm" => p.motor.converter_resistance_ohm = v,
        "motor.phase_inductance_h" => p.motor.phase_inductance_h = v,
        "motor.gear_ratio" => p.motor.gear_ratio = v,
        "motor.iron_loss_w_per_v2" => p.motor.iron_loss_w_per_v2 = v,
        "vehicle.rolling_coefficient" => p.vehicle.rolling_coefficient = v,
        "vehicle.drag_coefficient" => p.vehicle.drag_coefficient = v,
        "brakes.time_constant_s" => p.brakes.time_constant_s = v,
        // Battery estimates arrive as a whole corrected parameter set.
        _ => {}
    }
}

/// Fits `what` on the first `1 − holdout` of `ds` starting from `prior`, then re-simulates the
/// held-out rest with both plants.
pub fn fit(ds: &Dataset, what: What, prior: &PlantParams, holdout: f64) -> Result<FitReport, FitError> {
    if ds.len() < 100 {
        return Err(FitError::NotExcited {
            what: "fit".into(),
            detail: format!("{} rows in {}; a fit needs a recorded run, at least 100 rows", ds.len(), ds.origin),
        });
    }
    // Times from here on are from the log's start (a candump log's are Unix times).
    let start_s = ds.time_s[0];
    let part = |from: usize, to: usize| {
        let mut d = ds.slice(from, to);
        d.time_s.iter_mut().for_each(|t| *t -= start_s);
        d
    };
    let holdout = holdout.clamp(0.0, 0.9);
    let split = ((ds.len() as f64) * (1.0 - holdout)).round() as usize;
    let train = part(0, split);
    let mut p = prior.clone();
    let mut models = Vec::new();
    let mut skipped = Vec::new();
    let all = what == What::All;
    let mut step = |name: &str,
                    f: &mut dyn FnMut(&PlantParams) -> Result<Fitted, FitError>,
                    p: &mut PlantParams|
     -> Result<(), FitError> {
        match f(p) {
            Ok((m, battery)) => {
                for e in &m.estimates {
                    apply(p, e);
                }
                if let Some(b) = battery {
                    p.battery = b;
                }
                models.push(m);
                Ok(())
            }
            // `all` fits what the data excite and says what it skipped.
            Err(e) if all && !matches!(e, FitError::Input { .. }) => {
                skipped.push(format!("{name}: {e}"));
                Ok(())
            }
            Err(e) => Err(e),
        }
    };
    if matches!(what, What::Motor | What::Converter | What::All) {
        step("motor", &mut |p| models::motor(&train, p).map(|m| (m, None)), &mut p)?;
    }
    if matches!(what, What::RoadLoad | What::All) {
        step("road-load", &mut |p| models::road_load(&train, p).map(|m| (m, None)), &mut p)?;
    }
    if matches!(what, What::Battery | What::All) {
        step("battery", &mut |p| models::battery(&train, p).map(|(m, b)| (m, Some(b))), &mut p)?;
    }
    if matches!(what, What::Brakes | What::All) {
        step("brakes", &mut |p| models::brakes(&train, p).map(|m| (m, None)), &mut p)?;
    }
    if models.is_empty() {
        return Err(FitError::NotExcited { what: "all".into(), detail: skipped.join("; ") });
    }
    p.validate().map_err(|e| FitError::NotExcited {
        what: "fit".into(),
        detail: format!("the fitted parameters are outside the plant's valid ranges: {e}"),
    })?;
    let (validation, validation_skipped) = if split + 100 <= ds.len() {
        let held = part(split, ds.len());
        drop(train);
        match validate(&held, prior, &p) {
            Ok(v) => (Some(v), None),
            Err(e) => (None, Some(e.to_string())),
        }
    } else {
        (None, Some(format!("no held-out part (holdout {holdout}: {} rows)", ds.len() - split)))
    };
    Ok(FitReport {
        origin: ds.origin.clone(),
        what,
        start_s,
        rows: ds.len(),
        fit_rows: split,
        models,
        skipped,
        validation,
        validation_skipped,
        fitted: p,
    })
}

/// Drives a plant with `p` open-loop through `ds`'s logged commands; returns, at each row
/// with a fresh rear wheel speed, (t, measured km/h, simulated km/h) and at each fresh pack
/// current (t, measured A, simulated A).
pub fn resimulate(ds: &Dataset, p: &PlantParams) -> Result<(Vec<Sample>, Vec<Sample>), FitError> {
    const BY: &str = "the held-out re-simulation";
    let mode = ds.need(Q::InverterMode, BY)?;
    let duty = ds.need(Q::BoostDuty, BY)?;
    let torque = ds.need(Q::DriveTorqueCmdNm, BY)?;
    let ff = ds.need(Q::FrictionCmdFrontNm, BY)?;
    let fr = ds.need(Q::FrictionCmdRearNm, BY)?;
    let wr = ds.need(Q::WheelSpeedRearRadps, BY)?;
    let pack_i = ds.need(Q::PackCurrentA, BY)?;
    let soc = ds.need(Q::Soc, BY)?;
    let r = p.vehicle.wheel_radius_m;
    let first = |xs: &[f64]| xs.iter().copied().find(|x| x.is_finite());
    let mut params = p.clone();
    if let Some(s) = first(soc) {
        params.battery.initial_soc = s.clamp(0.0, 1.0);
    }
    if let Some(t) = ds.get(Q::PackTemperatureDegc).and_then(|c| first(&c.values)) {
        params.battery.initial_temperature_degc = t.clamp(-60.0, 100.0);
    }
    let mut plant =
        Plant::new(params).map_err(|e| FitError::Numeric { what: "re-simulation".into(), detail: e.to_string() })?;
    plant.set_initial_speed(first(wr).unwrap_or(0.0) * r);
    let wr_fresh = &ds.columns[&Q::WheelSpeedRearRadps].fresh;
    let i_fresh = &ds.columns[&Q::PackCurrentA].fresh;
    let (mut speed, mut current) = (Vec::new(), Vec::new());
    let z = |x: f64| if x.is_finite() { x } else { 0.0 };
    for k in 1..ds.len() {
        let h = ds.time_s[k] - ds.time_s[k - 1];
        if h > 0.0 {
            let act = Actuation {
                mode: match mode[k] as i64 {
                    1 => MotorMode::Drive,
                    2 => MotorMode::Regen,
                    _ => MotorMode::Off,
                },
                boost_duty: z(duty[k]),
                drive_torque_nm: z(torque[k]).max(0.0),
                friction_torque_front_nm: z(ff[k]).max(0.0),
                friction_torque_rear_nm: z(fr[k]).max(0.0),
            };
            plant.step(&act, h.min(0.1));
        }
        let s = plant.state();
        if wr_fresh[k] && wr[k].is_finite() {
            speed.push([ds.time_s[k], wr[k] * r * 3.6, s.wheel_rear_radps * r * 3.6]);
        }
        if i_fresh[k] && pack_i[k].is_finite() {
            current.push([ds.time_s[k], pack_i[k], s.pack_current_a]);
        }
    }
    Ok((speed, current))
}

fn rms(pairs: &[[f64; 3]]) -> f64 {
    (pairs.iter().map(|p| (p[1] - p[2]).powi(2)).sum::<f64>() / pairs.len().max(1) as f64).sqrt()
}

fn validate(held: &Dataset, prior: &PlantParams, fitted: &PlantParams) -> Result<Validation, FitError> {
    let (sf, cf) = resimulate(held, fitted)?;
    let (sp, cp) = resimulate(held, prior)?;
    let col = |v: &[[f64; 3]], i: usize| v.iter().map(|p| p[i]).collect::<Vec<_>>();
    let traces = vec![
        Trace {
            prior: Some(col(&sp, 2)),
            ..Trace::new("held-out speed (rear wheel)", "km/h", col(&sf, 0), col(&sf, 1), col(&sf, 2))
        },
        Trace {
            prior: Some(col(&cp, 2)),
            ..Trace::new("held-out pack current", "A", col(&cf, 0), col(&cf, 1), col(&cf, 2))
        },
    ];
    Ok(Validation {
        from_s: held.time_s[0],
        to_s: held.time_s[held.len() - 1],
        speed_rms_kph: rms(&sf),
        speed_rms_kph_prior: rms(&sp),
        pack_current_rms_a: rms(&cf),
        pack_current_rms_a_prior: rms(&cp),
        traces,
    })
}

impl FitReport {
    /// The fitted parameters, and only those, as a scenario's `[plant.*]` tables: paste them into
    /// a scenario that has no such tables, or give the file to `hilbench run --plant`, which
    /// merges them over the scenario's own. A header lists each with its interval and prior.
    pub fn plant_toml(&self) -> Result<String, FitError> {
        let err = |e: String| FitError::Numeric { what: "writing".into(), detail: e };
        let mut plant = toml::Table::new();
        let mut head = format!("# Plant parameters fitted by `hilbench fit` from {}.\n", self.origin);
        head.push_str("# Only the fitted parameters are here; everything else is the scenario's (or the default).\n");
        for m in &self.models {
            for e in m.estimates.iter().filter(|e| e.written) {
                head.push_str(&format!(
                    "#   {} = {:.6e} ± {:.2e} (95 %; prior {:.6e})\n",
                    e.name, e.value, e.ci95, e.prior
                ));
                if let Some((table, key)) = e.name.split_once('.')
                    && !key.contains('.')
                    && !key.contains(' ')
                {
                    let t = plant.entry(table).or_insert_with(|| toml::Value::Table(toml::Table::new()));
                    if let toml::Value::Table(t) = t {
                        t.insert(key.to_string(), toml::Value::Float(e.value));
                    }
                }
            }
            if m.model == "battery" {
                let cell = toml::Value::try_from(&self.fitted.battery.cell).map_err(|e| err(e.to_string()))?;
                let t = plant.entry("battery").or_insert_with(|| toml::Value::Table(toml::Table::new()));
                if let toml::Value::Table(t) = t {
                    t.insert("cell".into(), cell);
                }
            }
        }
        head.push('\n');
        let mut root = toml::Table::new();
        root.insert("plant".into(), toml::Value::Table(plant));
        Ok(head + &toml::to_string(&root).map_err(|e| err(e.to_string()))?)
    }
}

/// Merges the `[plant]` tables of a TOML text over `base` ([`PlantParams::merged_with_toml`],
/// where the merge lives beside the parameters it merges).
pub fn merge_plant(base: &PlantParams, text: &str, file: &str) -> Result<PlantParams, FitError> {
    base.merged_with_toml(text, file).map_err(|e| match e {
        plant::ParamError::Toml { file, message } => FitError::Input { file, message },
        e => FitError::input(file, e.to_string()),
    })
}

#[cfg(test)]
mod tests;
