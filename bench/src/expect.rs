//! Expectations: bounds on summary metrics, or on a signal over a time window.

use crate::scenario::ExpectSpec;

/// Metrics an expectation can bound (all are also in `summary.json`).
pub const METRICS: &[&str] = &[
    "distance_m",
    "duration_s",
    "energy.braking_j",
    "energy.regen_j",
    "energy.friction_j",
    "energy.recovery_ratio",
    "energy.ledger_residual_rel",
    "soc.start",
    "soc.end",
    "soc.delta",
    "max_front_slip",
    "max_rear_slip",
    "max_front_lock_s",
    "max_rear_lock_s",
    "stopping_distance_m",
    "max_charge_over_limit_a",
    "charge_limit_exceeded_s",
    "fault_detected_ms",
    "controller_safe_state",
    "plant_safe_state",
    "link.errors",
    "speed_end_kph",
];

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
    /// Why it failed, or what it checked.
    pub detail: String,
}

/// Tracks a signal expectation during the run: the extremes within its window.
#[derive(Clone, Debug)]
pub struct SignalWatch {
    /// The spec.
    pub spec: ExpectSpec,
    lo: f64,
    hi: f64,
    seen: bool,
}

impl SignalWatch {
    /// Watches `spec` (which has `signal`).
    pub fn new(spec: ExpectSpec) -> Self {
        Self { spec, lo: f64::INFINITY, hi: f64::NEG_INFINITY, seen: false }
    }

    /// Signal name.
    pub fn signal(&self) -> &str {
        self.spec.signal.as_deref().unwrap_or("")
    }

    /// Takes a sample at `t_s`.
    pub fn sample(&mut self, t_s: f64, value: f64) {
        if self.spec.from_s.is_some_and(|f| t_s < f) || self.spec.until_s.is_some_and(|u| t_s > u) || !value.is_finite()
        {
            return;
        }
        self.lo = self.lo.min(value);
        self.hi = self.hi.max(value);
        self.seen = true;
    }

    /// The verdict.
    pub fn outcome(&self) -> Outcome {
        let s = &self.spec;
        let window = match (s.from_s, s.until_s) {
            (None, None) => "whole run".to_string(),
            (f, u) => format!("{}..{} s", f.unwrap_or(0.0), u.map_or("end".into(), |u| u.to_string())),
        };
        let name = s
            .name
            .clone()
            .unwrap_or_else(|| format!("{} within [{}, {}] over {window}", self.signal(), fmt(s.min), fmt(s.max)));
        if !self.seen {
            return Outcome {
                name,
                pass: false,
                measured: None,
                min: s.min,
                max: s.max,
                detail: format!("no samples in {window}"),
            };
        }
        let low_ok = s.min.is_none_or(|m| self.lo >= m);
        let high_ok = s.max.is_none_or(|m| self.hi <= m);
        let measured = if !high_ok || (low_ok && s.max.is_some()) { self.hi } else { self.lo };
        let detail = format!("{} ranged {:.6}..{:.6} over {window}", self.signal(), self.lo, self.hi);
        Outcome { name, pass: low_ok && high_ok, measured: Some(measured), min: s.min, max: s.max, detail }
    }
}

fn fmt(v: Option<f64>) -> String {
    v.map_or("-".into(), |x| x.to_string())
}

/// Checks a metric expectation.
pub fn metric_outcome(spec: &ExpectSpec, value: Option<f64>) -> Outcome {
    let metric = spec.metric.as_deref().unwrap_or("");
    let name = spec.name.clone().unwrap_or_else(|| format!("{metric} within [{}, {}]", fmt(spec.min), fmt(spec.max)));
    match value.filter(|v| v.is_finite()) {
        None => Outcome {
            name,
            pass: false,
            measured: None,
            min: spec.min,
            max: spec.max,
            detail: format!("{metric} was not measured in this run"),
        },
        Some(v) => {
            let pass = spec.min.is_none_or(|m| v >= m) && spec.max.is_none_or(|m| v <= m);
            Outcome {
                name,
                pass,
                measured: Some(v),
                min: spec.min,
                max: spec.max,
                detail: format!("{metric} = {v:.6}"),
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(min: Option<f64>, max: Option<f64>) -> ExpectSpec {
        ExpectSpec {
            name: None,
            metric: Some("max_front_slip".into()),
            signal: None,
            from_s: None,
            until_s: None,
            min,
            max,
        }
    }

    #[test]
    fn metric_bounds_pass_and_fail() {
        assert!(metric_outcome(&spec(None, Some(0.2)), Some(0.1)).pass);
        assert!(!metric_outcome(&spec(None, Some(0.2)), Some(0.3)).pass);
        assert!(!metric_outcome(&spec(Some(0.5), None), Some(0.3)).pass);
        let o = metric_outcome(&spec(None, Some(0.2)), None);
        assert!(!o.pass && o.detail.contains("not measured"));
    }

    #[test]
    fn signal_windows_only_count_samples_inside() {
        let mut w = SignalWatch::new(ExpectSpec {
            metric: None,
            signal: Some("speed_kph".into()),
            from_s: Some(1.0),
            until_s: Some(2.0),
            ..spec(None, Some(50.0))
        });
        w.sample(0.5, 100.0);
        w.sample(1.5, 40.0);
        w.sample(2.5, 100.0);
        let o = w.outcome();
        assert!(o.pass, "{o:?}");
        w.sample(1.9, 60.0);
        assert!(!w.outcome().pass);
        let empty = SignalWatch::new(ExpectSpec {
            metric: None,
            signal: Some("soc".into()),
            from_s: Some(9.0),
            until_s: Some(9.5),
            ..spec(Some(0.0), None)
        });
        assert!(!empty.outcome().pass, "an empty window cannot pass");
    }
}
