//! `hilbench reproduce`: every result of the paper and the report that a plant and a controller can
//! produce, beside the published value.
//!
//! Each row names the quantity, the published value as printed, ours, and how they relate, in one
//! of four words that claim only what the sources print: agrees with a printed value, agrees with
//! a stated trend, a self-consistency check (the sources print no value for it), or differs (with
//! the reason computed, where we can: a typo, a missing parameter, a different geometry, a limit
//! the paper does not model). Every row also states a check on our own value — a closed form, a
//! second method, a published number or a trend's sign, never the code path that produced the
//! value — and `reproduce --quick` fails if a check does not hold or could not fail.
//!
//! Every run is judged as `hilbench run` judges it: the same run loop, the same builtin
//! controller on the same virtual bus at the default bitrate, and the verdicts it returns (the
//! hardware limits of [`bench::metrics::HARDWARE_LIMITS`]). A row built on a run that broke one
//! says so in its agreement column. Nothing is tuned to hit a number: every run uses the plant's
//! and the controller's defaults (or the paper's Table II motor, for the test-bench figures), and
//! what a row changes (a forced ratio, a lifted limit) it names.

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
use bench::port::{BuiltinVirtual, DEFAULT_BITRATE_BPS, calibration};
use bench::record::{Column, SignalTable};
use bench::run::{RunOptions, StopFlag, run};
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
    /// The verdicts `hilbench run` would have failed on the runs this row is built on (empty when
    /// every one passed, or the row needs no run).
    pub broken_limits: Vec<String>,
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

/// How our value relates to the paper's (or the report's): the four words of issue 34, each
/// claiming only what the sources print.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum Agreement {
    /// The sources print a value (a number, or an equation evaluated), and ours is it within the
    /// row's tolerance.
    #[serde(rename = "agrees with a printed value")]
    PrintedValue,
    /// The sources state a trend, a sign or a shape, and ours follows it.
    #[serde(rename = "agrees with a stated trend")]
    StatedTrend,
    /// The sources print nothing to compare with: the row checks our model against itself (a
    /// second method, a closed form) or measures something the paper does not (a baseline
    /// strategy, an attribution experiment).
    #[serde(rename = "self-consistency check (no paper value)")]
    SelfCheck,
    /// The sources print a value or a trend and ours is not it; the explanation gives the reason
    /// we computed.
    #[serde(rename = "differs")]
    Differs,
}

impl Agreement {
    /// As printed in reproduction.md.
    pub fn as_str(self) -> &'static str {
        match self {
            Agreement::PrintedValue => "agrees with a printed value",
            Agreement::StatedTrend => "agrees with a stated trend",
            Agreement::SelfCheck => "self-consistency check (no paper value)",
            Agreement::Differs => "differs",
        }
    }

    /// Agrees with something the sources print, a value or a trend.
    pub fn agrees(self) -> bool {
        matches!(self, Agreement::PrintedValue | Agreement::StatedTrend)
    }

    /// `StatedTrend` if `holds`, else `Differs`.
    fn trend(holds: bool) -> Self {
        if holds { Agreement::StatedTrend } else { Agreement::Differs }
    }

    /// `PrintedValue` if `holds`, else `Differs`.
    fn value(holds: bool) -> Self {
        if holds { Agreement::PrintedValue } else { Agreement::Differs }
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
                broken_limits: Vec::new(),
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

    /// The runs the row is built on: any verdict one of them failed goes into the agreement
    /// column (each named once, with the run's name).
    fn on(mut self, runs: &[&Sim]) -> Self {
        for r in runs {
            for b in &r.broken {
                let b = format!("{}: {b}", r.name);
                if !self.row.broken_limits.contains(&b) {
                    self.row.broken_limits.push(b);
                }
            }
        }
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

/// A reproduction run: its metrics, every 10 ms row of its signals, and the verdicts it failed.
struct Sim {
    /// What the run was (for the agreement column).
    name: String,
    metrics: Metrics,
    table: SignalTable,
    /// Every verdict the run failed, as `hilbench run` prints it ("name: detail"): the hardware
    /// limits, since a reproduction scenario has no expectations of its own and lockstep has no
    /// timing budget. Empty when `hilbench run` would have said PASS.
    broken: Vec<String>,
}

impl Sim {
    /// The run passed every verdict.
    fn passed(&self) -> bool {
        self.broken.is_empty()
    }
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
    // As `hilbench run` runs a scenario by default: lockstep, the builtin controller on the
    // virtual bus at the contract's bitrate, the scenario's seed and rate.
    let mut port = BuiltinVirtual::new(cal, strategy, Some(DEFAULT_BITRATE_BPS));
    let opts =
        RunOptions { mode: bench::plan::Mode::Lockstep, seed: scn.seed, rate_hz: scn.run.rate_hz, progress: false };
    let mut rec = TableRecorder::new(10);
    let r = run(&scn, &opts, &mut port, &mut rec, &StopFlag::default())?;
    if let Some(a) = r.status.reason().filter(|_| !r.status.is_completed()) {
        return Err(BenchError::Controller(format!("reproduce: {}: {a}", scn.name)));
    }
    let broken = r.outcomes.iter().filter(|o| !o.pass).map(|o| format!("{}: {}", o.name, o.detail)).collect();
    Ok(Sim { name: scn.name.clone(), metrics: r.metrics, table: rec.table, broken })
}

/// Paper eq. 16: energy into the pack (eq. 18, chemical at OCV while charging) over the kinetic
/// energy the body lost (eq. 17, every decrease of ½mv² summed), per cent.
fn eq16_pct(r: &Sim) -> f64 {
    100.0 * metric(r, Metric::EnergyRegenJ) / metric(r, Metric::EnergyKineticDropJ)
}

/// Our own measure: energy into the pack over the wheel braking energy (friction plus motor),
/// per cent.
fn wheel_pct(r: &Sim) -> f64 {
    100.0 * metric(r, Metric::EnergyRecoveryRatio)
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
    progress("fixed-pedal brakings (Figs. 12–14) and the current loop's constant torque (Secs. III-C3, V-E)");
    braking::pedal_runs(&mut out)?;
    braking::pid_claim(&mut out)?;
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
    s.push_str("Agreement: *agrees with a printed value* (the paper or the report prints the number, or the equation it comes from), *agrees with a stated trend* (they state a sign, an inequality or a shape), *self-consistency check (no paper value)* (they print nothing to compare with: the row checks our model against itself or measures what the paper does not), *differs* (with the reason we computed). Every run is judged as `hilbench run` judges it; a row built on a run that failed a verdict says so in its agreement column.\n\n");
    s.push_str("| id | quantity | paper | ours | unit | agreement | explanation | check |\n|---|---|---|---|---|---|---|---|\n");
    for r in rows {
        let agreement = if r.broken_limits.is_empty() {
            r.agreement.as_str().to_string()
        } else {
            format!(
                "{} — **built on a run that broke a hardware limit** ({})",
                r.agreement.as_str(),
                r.broken_limits.join("; ")
            )
        };
        s.push_str(&format!(
            "| {} | {} | {} | {:.4} | {} | {} | {} | {} {} |\n",
            r.id,
            r.quantity,
            r.paper,
            r.ours,
            r.unit,
            agreement.replace('|', "/"),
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
