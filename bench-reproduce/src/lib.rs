//! `hilbench reproduce`: every result of the paper and the report that a plant and a controller can
//! produce, beside the published value.
//!
//! Each row names the quantity, the published value as printed, ours, and whether they agree; where
//! they differ it says why (a typo, a missing parameter, a different geometry, a limit the paper
//! does not model). Every row also states a check on our own value — agreement with the paper where
//! we agree, with our independent computation where we do not — and `reproduce --quick` fails if a
//! check does not hold. Nothing is tuned to hit a number: every run uses the plant's and the
//! controller's defaults (or the paper's Table II motor, for the test-bench figures).

use controller::Strategy;
use plant::PlantParams;
use plant::bldc::{self, Boost, DcLoad};
use plant::cycles::{Cycle, ideal_split_n, required_force_n};
use plant::driver::Profile;
use serde::Serialize;

use bench::BenchError;
use bench::evidence::TableRecorder;
use bench::metrics::{Metric, Metrics};
use bench::plot::{Series, chart};
use bench::port::BuiltinVirtual;
use bench::port::calibration;
use bench::record::{Column, SignalTable};
use bench::run::{RunOptions, Status, StopFlag, run};
use bench::scenario::{RunSpec, Scenario, StrategyName};

mod braking;
mod converter;
mod cycle;
mod fuzzy;
pub mod png;
mod report;
mod vehicle;

/// One row of the reproduction.
#[derive(Clone, Debug, Serialize)]
pub struct Row {
    /// Stable id (`eq21.force`).
    pub id: String,
    /// What is compared.
    pub quantity: String,
    /// The published value, as printed (or the published statement).
    pub paper: String,
    /// Our value.
    pub ours: f64,
    /// Unit.
    pub unit: String,
    /// How ours relates to the paper's.
    pub agreement: Agreement,
    /// Why, where it differs; what was done, where it agrees.
    pub explanation: String,
    /// The check on our value and whether it holds.
    pub check: String,
    /// The check holds.
    pub holds: bool,
    /// The check would fail were our value 20 % off (or, for a trend, of the other sign): a check
    /// that survives that perturbation cannot fail and fails the reproduction.
    pub sensitive: bool,
}

/// What a row's value must satisfy. The bound comes from a source independent of the code path
/// that produced the value: a closed form, a second method, a published number with a stated
/// tolerance, or a trend's sign.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Check {
    /// |ours − target| ≤ tol.
    Near {
        /// The independent value.
        target: f64,
        /// Allowed absolute difference.
        tol: f64,
    },
    /// lo ≤ ours ≤ hi (one side may be infinite).
    Within {
        /// Lower bound.
        lo: f64,
        /// Upper bound.
        hi: f64,
    },
    /// A trend: ours > 0 (positive) or ours < 0.
    Sign {
        /// The sign the trend has.
        positive: bool,
    },
}

/// The relative error a check must catch.
pub const PERTURBATION: f64 = 0.2;

impl Check {
    /// ours ≥ lo.
    pub fn at_least(lo: f64) -> Self {
        Check::Within { lo, hi: f64::INFINITY }
    }

    /// ours ≤ hi.
    pub fn at_most(hi: f64) -> Self {
        Check::Within { lo: f64::NEG_INFINITY, hi }
    }

    /// ours is `target` to within `rel` of it.
    pub fn near_rel(target: f64, rel: f64) -> Self {
        Check::Near { target, tol: rel * target.abs() }
    }

    /// Whether `v` satisfies the check (a non-finite value or bound never does).
    pub fn holds(self, v: f64) -> bool {
        v.is_finite()
            && match self {
                Check::Near { target, tol } => target.is_finite() && (v - target).abs() <= tol,
                Check::Within { lo, hi } => !lo.is_nan() && !hi.is_nan() && lo <= v && v <= hi,
                Check::Sign { positive } => {
                    if positive {
                        v > 0.0
                    } else {
                        v < 0.0
                    }
                }
            }
    }

    /// Whether the check fails for `v` perturbed: a trend of the other sign, any other value
    /// [`PERTURBATION`] off in either direction, but by at least `quantum` (1 for a count; a
    /// zero value moves by a unit).
    pub fn sensitive(self, v: f64, quantum: f64) -> bool {
        match self {
            Check::Sign { .. } => !self.holds(-v),
            _ => {
                let d = if v == 0.0 { 1.0f64.max(quantum) } else { (PERTURBATION * v.abs()).max(quantum) };
                !self.holds(v - d) || !self.holds(v + d)
            }
        }
    }
}

/// A figure.
pub struct Figure {
    /// File stem.
    pub name: String,
    /// SVG text.
    pub svg: String,
}

struct Out {
    rows: Vec<Row>,
    figures: Vec<Figure>,
}

/// How our value relates to the paper's.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum Agreement {
    /// The same value, within the row's tolerance.
    #[serde(rename = "agrees")]
    Agrees,
    /// A different value, for the reason the row gives.
    #[serde(rename = "differs")]
    Differs,
    /// The paper states a trend (or a shape), and ours follows it.
    #[serde(rename = "trend agrees")]
    TrendAgrees,
    /// The paper states a trend, and ours does not follow it.
    #[serde(rename = "trend differs")]
    TrendDiffers,
}

impl Agreement {
    /// As printed in reproduction.md.
    pub fn as_str(self) -> &'static str {
        match self {
            Agreement::Agrees => "agrees",
            Agreement::Differs => "differs",
            Agreement::TrendAgrees => "trend agrees",
            Agreement::TrendDiffers => "trend differs",
        }
    }

    /// Agrees, in value or trend.
    pub fn agrees(self) -> bool {
        matches!(self, Agreement::Agrees | Agreement::TrendAgrees)
    }
}

/// A row being built: `out.row(id, quantity).paper(..).ours(v, unit).agreement(..).why(..)
/// .check(text, holds)`, which adds it.
struct RowBuilder<'o> {
    out: &'o mut Out,
    row: Row,
}

impl Out {
    fn row(&mut self, id: impl Into<String>, quantity: impl Into<String>) -> RowBuilder<'_> {
        RowBuilder {
            out: self,
            row: Row {
                id: id.into(),
                quantity: quantity.into(),
                paper: String::new(),
                ours: f64::NAN,
                unit: String::new(),
                agreement: Agreement::Differs,
                explanation: String::new(),
                check: String::new(),
                holds: false,
                sensitive: false,
            },
        }
    }
}

impl RowBuilder<'_> {
    fn paper(mut self, p: impl Into<String>) -> Self {
        self.row.paper = p.into();
        self
    }

    fn ours(mut self, v: f64, unit: impl Into<String>) -> Self {
        self.row.ours = v;
        self.row.unit = unit.into();
        self
    }

    fn agreement(mut self, a: Agreement) -> Self {
        self.row.agreement = a;
        self
    }

    fn why(mut self, e: impl Into<String>) -> Self {
        self.row.explanation = e.into();
        self
    }

    /// The check on our value; adds the row (a non-finite value never holds).
    fn check(mut self, text: impl Into<String>, check: Check) {
        self.row.check = text.into();
        self.row.holds = check.holds(self.row.ours);
        let quantum = if self.row.unit == "count" { 1.0 } else { 0.0 };
        self.row.sensitive = check.sensitive(self.row.ours, quantum);
        self.out.rows.push(self.row);
    }
}

fn close(a: f64, b: f64, rel: f64) -> bool {
    (a - b).abs() <= rel * b.abs().max(1e-12)
}

fn scenario(name: &str, plant: PlantParams, profile: Profile, duration_s: Option<f64>, strategy: Strategy) -> Scenario {
    Scenario {
        file: "<reproduce>".into(),
        name: name.into(),
        description: String::new(),
        seed: 1,
        plant,
        plant_file: None,
        profile,
        run: RunSpec { duration_s, strategy: StrategyName::of(strategy), ..RunSpec::default() },
        events: Vec::new(),
        faults: Vec::new(),
        expects: Vec::new(),
    }
}

/// A reproduction run: its metrics and every 10 ms row of its signals.
struct Sim {
    metrics: Metrics,
    table: SignalTable,
}

fn simulate(scn: &Scenario, strategy: Strategy, setup: impl FnOnce(&mut Scenario)) -> Result<Sim, BenchError> {
    simulate_with(scn, strategy, setup, |_| {})
}

/// As [`simulate`], with the controller's calibration (derived from the plant) then changed by
/// `tune`: the attribution experiments force one of its choices.
fn simulate_with(
    scn: &Scenario,
    strategy: Strategy,
    setup: impl FnOnce(&mut Scenario),
    tune: impl FnOnce(&mut controller::Params),
) -> Result<Sim, BenchError> {
    let mut scn = scn.clone();
    setup(&mut scn);
    let mut cal = calibration(&scn.plant);
    tune(&mut cal);
    let mut port = BuiltinVirtual::new(cal, strategy, None);
    let opts = RunOptions { lockstep: true, seed: 1, rate_hz: 1000.0, progress: false };
    let mut rec = TableRecorder::new(10);
    let r = run(&scn, &opts, &mut port, &mut rec, &StopFlag::default())?;
    if let Some(a) = r.status.reason().filter(|_| r.status != Status::Completed) {
        return Err(BenchError::Controller(format!("reproduce: {}: {a}", scn.name)));
    }
    Ok(Sim { metrics: r.metrics, table: rec.table })
}

fn metric(r: &Sim, m: Metric) -> f64 {
    r.metrics.or_nan(m)
}

fn col_i(r: &Sim, c: Column, i: usize) -> f64 {
    r.table.at(c, i)
}

fn col(r: &Sim, c: Column) -> Vec<f64> {
    r.table.col(c)
}

/// Column `c` where the car moves (above 0.5 km/h), a gap elsewhere: at standstill the brake
/// hold, not braking, sets the forces.
fn col_moving(r: &Sim, c: Column) -> Vec<f64> {
    col(r, c).into_iter().zip(col(r, Column::SpeedKph)).map(|(f, v)| if v > 0.5 { f } else { f64::NAN }).collect()
}

/// Runs the whole reproduction; `progress` hears the name of each section as it starts (the full
/// run takes a while, and a silent one looks hung).
pub fn reproduce(quick: bool, progress: &mut dyn FnMut(&str)) -> Result<(Vec<Row>, Vec<Figure>), BenchError> {
    let mut out = Out { rows: Vec::new(), figures: Vec::new() };
    let p = PlantParams::paper_vehicle();
    progress("boost converter (eqs. 1–6, Fig. 7) and its switching level (Fig. 5)");
    converter::converter(&mut out);
    converter::switching(&mut out);
    progress("vehicle force equations and braking distribution (eqs. 20–22, Figs. 9–11)");
    vehicle::force_equations(&mut out, &p);
    vehicle::distribution(&mut out, &p);
    progress("fuzzy controller (Table I, Fig. 10)");
    fuzzy::fuzzy(&mut out);
    progress("fixed-pedal brakings (Figs. 12–14)");
    braking::pedal_runs(&mut out)?;
    progress(if quick {
        "urban cycle and the strategies on ECE-15 (Figs. 15–19)"
    } else {
        "urban cycle and the strategies on ECE-15 and NEDC (Figs. 15–19)"
    });
    cycle::urban_cycle(&mut out, quick)?;
    progress("test-bench motor (Figs. 21–23) and the motor's waveforms (report Figs. 3–4)");
    converter::bench_motor(&mut out);
    converter::fig23(&mut out)?;
    converter::waveforms(&mut out);
    progress("the report's outcomes");
    report::outcomes(&mut out, quick)?;
    Ok((out.rows, out.figures))
}

/// The rows as a Markdown table.
pub fn markdown(rows: &[Row], quick: bool) -> String {
    let mut s = String::from("# Reproduction of the paper and the report\n\n");
    s.push_str(if quick {
        "Quick run (`hilbench reproduce --quick`): shorter grids, ECE-15 only.\n\n"
    } else {
        "Full run (`hilbench reproduce`).\n\n"
    });
    s.push_str("Each row: the published value as printed, ours, and why they differ where they do; the check column is what our own value must satisfy for this reproduction to pass — a bound from a closed form, a second method, a published number or a trend's sign, never from the code path that produced the value. A check must also fail were our value 20 % off (a trend: of the other sign); one that would not is marked as unable to fail and fails the reproduction.\n\n");
    s.push_str("| id | quantity | paper | ours | unit | agreement | explanation | check |\n|---|---|---|---|---|---|---|---|\n");
    for r in rows {
        s.push_str(&format!(
            "| {} | {} | {} | {:.4} | {} | {} | {} | {} {} |\n",
            r.id,
            r.quantity,
            r.paper,
            r.ours,
            r.unit,
            r.agreement.as_str(),
            r.explanation.replace('|', "/"),
            r.check,
            match (r.holds, r.sensitive) {
                (true, true) => "✓",
                (false, _) => "✗ FAILS",
                (true, false) => "✗ CANNOT FAIL",
            }
        ));
    }
    s.push_str(&fuzzy::table1_markdown());
    s
}

#[cfg(test)]
mod tests;
