//! Expectations: bounds on summary metrics, or on a signal over a time window, and the default
//! expectations every run carries (the hardware limits, see [`crate::metrics::HARDWARE_LIMITS`]).

use crate::metrics::{CONTRACT_LIMITS, HARDWARE_LIMITS, Metric, Metrics};
use crate::record::{Signal, StepRecord};
use crate::scenario::{Expect, ExpectTarget};

/// One expectation's result.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Outcome {
    /// Name.
    pub name: String,
    /// Held.
    pub pass: bool,
    /// What was measured (`None` if it never could be: an empty window, no fault injected).
    pub measured: Option<f64>,
    /// Lower bound.
    pub min: Option<f64>,
    /// Upper bound.
    pub max: Option<f64>,
    /// The bound in words: `energy.recovery_ratio = 0.000 (min 0.05)`.
    pub detail: String,
    /// Where it came from: the scenario, the bench's hardware limits, or the timing budget.
    pub source: Source,
}

/// Who asked for an expectation.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Source {
    /// The scenario's `[[expect]]`.
    Scenario,
    /// A hardware limit every run is judged on.
    HardwareLimit,
    /// The real-time budget.
    Timing,
    /// The board contract: the plant received valid commands.
    Contract,
    /// The bus itself: no bus-off the scenario did not inject.
    Bus,
}

impl Source {
    /// The name in junit.xml's failure type and the report.
    pub fn name(self) -> &'static str {
        match self {
            Source::Scenario => "expectation",
            Source::HardwareLimit => "hardware_limit",
            Source::Timing => "timing",
            Source::Contract => "contract",
            Source::Bus => "bus",
        }
    }
}

fn fmt_bound(v: Option<f64>) -> String {
    v.map_or("-".into(), |x| x.to_string())
}

/// "(min 0.05)", "(max 2)", "(within [0, 1])".
pub fn bounds_text(min: Option<f64>, max: Option<f64>) -> String {
    match (min, max) {
        (Some(a), None) => format!("(min {a})"),
        (None, Some(b)) => format!("(max {b})"),
        (a, b) => format!("(within [{}, {}])", fmt_bound(a), fmt_bound(b)),
    }
}

/// Tracks a signal expectation during the run: the extremes within its window.
#[derive(Clone, Debug)]
pub struct SignalWatch {
    spec: Expect,
    signal: Signal,
    from_s: Option<f64>,
    until_s: Option<f64>,
    lo: f64,
    hi: f64,
    seen: bool,
}

impl SignalWatch {
    /// Watches `spec` if it bounds a signal.
    pub fn new(spec: &Expect) -> Option<Self> {
        match spec.target {
            ExpectTarget::Signal { signal, from_s, until_s } => Some(Self {
                spec: spec.clone(),
                signal,
                from_s,
                until_s,
                lo: f64::INFINITY,
                hi: f64::NEG_INFINITY,
                seen: false,
            }),
            ExpectTarget::Metric(_) => None,
        }
    }

    /// Takes a step (sampled at the step's end).
    pub fn observe(&mut self, r: &StepRecord) {
        self.sample(r.t_end_s(), self.signal.value(r));
    }

    /// Takes a sample at `t_s`.
    pub fn sample(&mut self, t_s: f64, value: f64) {
        if self.from_s.is_some_and(|f| t_s < f) || self.until_s.is_some_and(|u| t_s > u) || !value.is_finite() {
            return;
        }
        self.lo = self.lo.min(value);
        self.hi = self.hi.max(value);
        self.seen = true;
    }

    /// The verdict.
    pub fn outcome(&self) -> Outcome {
        let s = &self.spec;
        let window = match (self.from_s, self.until_s) {
            (None, None) => "whole run".to_string(),
            (f, u) => format!("{}..{} s", f.unwrap_or(0.0), u.map_or("end".into(), |u| u.to_string())),
        };
        let name = s.name.clone().unwrap_or_else(|| {
            format!("{} within [{}, {}] over {window}", self.signal.name(), fmt_bound(s.min), fmt_bound(s.max))
        });
        let bounds = bounds_text(s.min, s.max);
        if !self.seen {
            return Outcome {
                name,
                pass: false,
                measured: None,
                min: s.min,
                max: s.max,
                detail: format!("{} had no samples in {window} {bounds}", self.signal.name()),
                source: Source::Scenario,
            };
        }
        let low_ok = s.min.is_none_or(|m| self.lo >= m);
        let high_ok = s.max.is_none_or(|m| self.hi <= m);
        let measured = if !high_ok || (low_ok && s.max.is_some()) { self.hi } else { self.lo };
        let detail = format!("{} ranged {:.6}..{:.6} over {window} {bounds}", self.signal.name(), self.lo, self.hi);
        Outcome {
            name,
            pass: low_ok && high_ok,
            measured: Some(measured),
            min: s.min,
            max: s.max,
            detail,
            source: Source::Scenario,
        }
    }
}

/// Checks a bound on a metric.
pub fn metric_outcome(
    name: Option<&str>,
    metric: Metric,
    min: Option<f64>,
    max: Option<f64>,
    value: Option<f64>,
    source: Source,
) -> Outcome {
    let name = name
        .map_or_else(|| format!("{} within [{}, {}]", metric.name(), fmt_bound(min), fmt_bound(max)), str::to_string);
    let bounds = bounds_text(min, max);
    match value.filter(|v| v.is_finite()) {
        None => Outcome {
            name,
            pass: false,
            measured: None,
            min,
            max,
            detail: format!("{} was not measured in this run {bounds}", metric.name()),
            source,
        },
        Some(v) => Outcome {
            name,
            pass: min.is_none_or(|m| v >= m) && max.is_none_or(|m| v <= m),
            measured: Some(v),
            min,
            max,
            detail: format!("{} = {} {bounds}", metric.name(), fmt_value(v)),
            source,
        },
    }
}

/// A value as people read it: integers as integers, else six significant digits.
pub fn fmt_value(v: f64) -> String {
    if v.fract() == 0.0 && v.abs() < 1e15 {
        format!("{v:.0}")
    } else {
        let digits = (6 - v.abs().log10().floor() as i32 - 1).clamp(0, 12) as usize;
        format!("{v:.digits$}")
    }
}

/// The scenario's expectations in file order: signal ones from their watches (made by
/// [`SignalWatch::new`] in the same order), metric ones from the metrics.
pub fn scenario_outcomes(expects: &[Expect], watches: &[SignalWatch], metrics: &Metrics) -> Vec<Outcome> {
    let mut w = watches.iter();
    let mut out = Vec::new();
    for x in expects {
        match x.target {
            ExpectTarget::Metric(m) => {
                out.push(metric_outcome(x.name.as_deref(), m, x.min, x.max, metrics.get(m), Source::Scenario));
            }
            ExpectTarget::Signal { .. } => out.extend(w.next().map(SignalWatch::outcome)),
        }
    }
    out
}

/// The contract's checks the scenario did not take over (by bounding the metric, or a metric that
/// says the same thing the other way round, e.g. `commands_valid_s` for a silent controller).
pub fn contract_outcomes(expects: &[Expect], metrics: &Metrics) -> Vec<Outcome> {
    let mut out = Vec::new();
    for &(m, limit, related) in CONTRACT_LIMITS {
        let taken = expects.iter().any(|x| {
            x.target == ExpectTarget::Metric(m) || related.iter().any(|r| x.target == ExpectTarget::Metric(*r))
        });
        if taken {
            continue;
        }
        let name = format!("contract: the plant obeyed valid commands within {limit} {}", m.unit());
        let mut o = metric_outcome(Some(&name), m, None, Some(limit), metrics.get(m), Source::Contract);
        if o.measured.is_none() {
            o.detail = format!(
                "EcuFast, EcuBrake and EcuStatus were never all valid: the plant ran in its safe state the whole run, so nothing about the controller was judged ({}: not measured)",
                m.name()
            );
        }
        out.push(o);
    }
    out
}

/// The bus's own check, where the interface reports error frames: no bus-off unless the scenario
/// injects one (a `bus_off` fault) or bounds `bus.bus_off` itself.
pub fn bus_outcomes(expects: &[Expect], metrics: &Metrics, injects_bus_off: bool) -> Vec<Outcome> {
    let m = Metric::BusOffEvents;
    if injects_bus_off || expects.iter().any(|x| x.target == ExpectTarget::Metric(m)) || metrics.get(m).is_none() {
        return Vec::new();
    }
    vec![metric_outcome(
        Some("bus: no bus-off on the plant's interface"),
        m,
        None,
        Some(0.0),
        metrics.get(m),
        Source::Bus,
    )]
}

/// The hardware limits the scenario did not bound itself.
pub fn hardware_outcomes(expects: &[Expect], metrics: &Metrics) -> Vec<Outcome> {
    let mut out = Vec::new();
    for &(m, limit) in HARDWARE_LIMITS {
        let overridden = expects.iter().any(|x| x.target == ExpectTarget::Metric(m));
        if !overridden {
            let name = format!("hardware limit: {} ≤ {limit} {}", m.name(), m.unit());
            out.push(metric_outcome(Some(&name), m, None, Some(limit), metrics.get(m), Source::HardwareLimit));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn metric(min: Option<f64>, max: Option<f64>, v: Option<f64>) -> Outcome {
        metric_outcome(None, Metric::MaxFrontSlip, min, max, v, Source::Scenario)
    }

    #[test]
    fn metric_bounds_pass_and_fail_and_say_their_bound() {
        assert!(metric(None, Some(0.2), Some(0.1)).pass);
        let o = metric(None, Some(0.2), Some(0.3));
        assert!(!o.pass);
        assert_eq!(o.detail, "max_front_slip = 0.300000 (max 0.2)");
        assert!(!metric(Some(0.5), None, Some(0.3)).pass);
        let o = metric(None, Some(0.2), None);
        assert!(!o.pass && o.detail.contains("not measured"));
        assert_eq!(fmt_value(3.0), "3");
        assert_eq!(fmt_value(0.0501234567), "0.0501235");
    }

    #[test]
    fn hardware_limits_apply_unless_the_scenario_bounds_the_metric() {
        let mut m = Metrics::default();
        m.set(Metric::OvercurrentS, Some(0.2));
        m.set(Metric::OvervoltageS, Some(0.0));
        m.set(Metric::ChargeLimitExceededS, Some(0.0));
        m.set(Metric::DischargeLimitExceededS, Some(0.0));
        let o = hardware_outcomes(&[], &m);
        assert_eq!(o.len(), HARDWARE_LIMITS.len());
        let failed: Vec<&str> = o.iter().filter(|o| !o.pass).map(|o| o.name.as_str()).collect();
        assert_eq!(failed, ["hardware limit: overcurrent_s ≤ 0.002 s"]);
        let own = Expect { name: None, target: ExpectTarget::Metric(Metric::OvercurrentS), min: None, max: Some(1.0) };
        let o = hardware_outcomes(std::slice::from_ref(&own), &m);
        assert!(o.iter().all(|o| o.pass), "{o:?}");
        assert_eq!(o.len(), HARDWARE_LIMITS.len() - 1);
        let o = scenario_outcomes(&[own], &[], &m);
        assert!(o[0].pass && o[0].source == Source::Scenario);
    }

    #[test]
    fn signal_windows_only_count_samples_inside() {
        let spec = |from_s, until_s, min, max| Expect {
            name: None,
            target: ExpectTarget::Signal { signal: Signal::SpeedKph, from_s, until_s },
            min,
            max,
        };
        let mut w = SignalWatch::new(&spec(Some(1.0), Some(2.0), None, Some(50.0))).unwrap();
        w.sample(0.5, 100.0);
        w.sample(1.5, 40.0);
        w.sample(2.5, 100.0);
        let o = w.outcome();
        assert!(o.pass, "{o:?}");
        w.sample(1.9, 60.0);
        assert!(!w.outcome().pass);
        let empty = SignalWatch::new(&spec(Some(9.0), Some(9.5), Some(0.0), None)).unwrap();
        assert!(!empty.outcome().pass, "an empty window cannot pass");
    }
}
