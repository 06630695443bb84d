//! The timing verdict of a real-time run: what was measured, the budget it is judged against,
//! and the outcomes that fail a run whose timing broke it.
//!
//! A real-time HIL run is only evidence if the plant kept its period: a PASS over a run that
//! stalled for half a second says nothing about the controller. So every real-time run is judged
//! on three figures unless its scenario sets its own budget (`[run.timing]`):
//! - no step woke later than one period after its deadline (`max_latency_us`);
//! - at most 0.1 % of deadlines were missed (`max_overrun_ratio`);
//! - at no judged step was the newest controller command older than its DBC timeout
//!   (`max_command_age_ms`; EcuFast: 10 cycles of 1 ms).
//!
//! Steps inside an injected fault's window are not judged on command age (the scenario's own
//! expectations judge what the fault does), nor steps before the first command arrived. Lockstep
//! runs have no timing verdict: their time is simulated.

use crate::expect::{Outcome, Source};
use crate::rt::{Histogram, RtSetup};
use crate::scenario::TimingBudget;

/// Timing figures of a run.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct Timing {
    /// Wall time of the loop, s.
    pub wall_s: f64,
    /// Simulated time, s.
    pub sim_s: f64,
    /// sim_s / wall_s.
    pub speedup: f64,
    /// Mean step time, µs: in real time a step's compute (plant, link, controller; not the wait
    /// for its deadline), in lockstep the loop's wall over its steps (a lockstep step reads no
    /// clock).
    pub step_mean_us: f64,
    /// Steps run.
    pub steps: u64,
    /// Wake-up lateness percentiles, µs (real time only).
    pub latency_p50_us: Option<u32>,
    /// 99th percentile.
    pub latency_p99_us: Option<u32>,
    /// Maximum.
    pub latency_max_us: Option<u32>,
    /// Missed deadlines: steps that woke a period or more late (real time only; at most `steps`).
    pub overruns: Option<u64>,
    /// Periods skipped by those late steps (real time only; may exceed `steps`).
    pub missed_periods: Option<u64>,
    /// Judged steps in which no new EcuFast arrived (every bus, both modes).
    pub late_commands: u64,
    /// Steps judged on command age.
    pub judged_steps: u64,
    /// Oldest the newest EcuFast was at a judged step, ms.
    pub max_command_age_ms: Option<f64>,
    /// The overrun policy, stated.
    pub overrun_policy: Option<String>,
    /// What the process got (real time only).
    pub rt_setup: Option<RtSetup>,
    /// The budget a real-time run was judged against, resolved (real time only).
    pub budget: Option<ResolvedBudget>,
}

/// The budget with its defaults filled in.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct ResolvedBudget {
    /// Latest wake-up, µs.
    pub max_latency_us: f64,
    /// Largest share of missed deadlines.
    pub max_overrun_ratio: f64,
    /// Oldest command, ms.
    pub max_command_age_ms: f64,
}

impl ResolvedBudget {
    /// Fills in the defaults: one period, 0.1 %, the EcuFast timeout.
    pub fn resolve(b: &TimingBudget, period_us: u64, command_timeout_ms: f64) -> Self {
        Self {
            max_latency_us: b.max_latency_us.unwrap_or(period_us as f64),
            max_overrun_ratio: b.max_overrun_ratio,
            max_command_age_ms: b.max_command_age_ms.unwrap_or(command_timeout_ms),
        }
    }
}

/// Fills the latency figures from a pacer's histogram.
pub fn latency(t: &mut Timing, h: &Histogram, overruns: u64, missed_periods: u64) {
    t.latency_p50_us = h.quantile(0.5);
    t.latency_p99_us = h.quantile(0.99);
    t.latency_max_us = h.max_us();
    t.overruns = Some(overruns);
    t.missed_periods = Some(missed_periods);
}

/// The timing outcomes of a real-time run (empty for lockstep: no budget).
pub fn judge(t: &Timing) -> Vec<Outcome> {
    let Some(b) = &t.budget else { return Vec::new() };
    let mut out = Vec::new();
    let max_lat = t.latency_max_us.map(f64::from);
    out.push(outcome(
        format!("timing: no step woke more than {} µs late", b.max_latency_us),
        max_lat,
        b.max_latency_us,
        |v| {
            format!(
                "latency max {v:.0} µs (p50 {} µs, p99 {} µs) (max {} µs)",
                opt(t.latency_p50_us),
                opt(t.latency_p99_us),
                b.max_latency_us
            )
        },
    ));
    // Missed deadlines over deadlines (steps run), never above 1: the periods a late step
    // skipped are reported beside, not divided by the steps.
    let ratio = t.overruns.map(|o| (o as f64 / t.steps.max(1) as f64).min(1.0));
    out.push(outcome(
        format!("timing: at most {} % of deadlines missed", b.max_overrun_ratio * 100.0),
        ratio,
        b.max_overrun_ratio,
        |v| {
            format!(
                "{} of {} deadlines missed ({:.3} %), {} periods skipped (max {} %)",
                t.overruns.unwrap_or(0),
                t.steps,
                v * 100.0,
                t.missed_periods.unwrap_or(0),
                b.max_overrun_ratio * 100.0
            )
        },
    ));
    // Over zero judged steps this is no verdict (a controller never heard, or heard only
    // inside fault windows): it fails and says so, it does not pass on an empty set.
    let name = format!("timing: no command older than {} ms", b.max_command_age_ms);
    if t.judged_steps == 0 {
        out.push(Outcome {
            name,
            pass: false,
            measured: None,
            min: None,
            max: Some(b.max_command_age_ms),
            detail: format!(
                "not judged: 0 of {} steps had a command to judge (none received outside fault windows) (max {} ms)",
                t.steps, b.max_command_age_ms
            ),
            source: Source::Timing,
        });
    } else {
        out.push(outcome(name, t.max_command_age_ms, b.max_command_age_ms, |v| {
            format!(
                "oldest command {v:.1} ms, {} late of {} judged steps (max {} ms)",
                t.late_commands, t.judged_steps, b.max_command_age_ms
            )
        }));
    }
    out
}

fn opt(v: Option<u32>) -> String {
    v.map_or("-".into(), |x| x.to_string())
}

fn outcome(name: String, value: Option<f64>, max: f64, detail: impl Fn(f64) -> String) -> Outcome {
    match value {
        Some(v) => Outcome {
            name,
            pass: v <= max,
            measured: Some(v),
            min: None,
            max: Some(max),
            detail: detail(v),
            source: Source::Timing,
        },
        None => Outcome {
            name,
            pass: false,
            measured: None,
            min: None,
            max: Some(max),
            detail: "not measured".into(),
            source: Source::Timing,
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rt(max_us: u32, overruns: u64, age_ms: f64) -> Timing {
        let mut h = Histogram::default();
        for _ in 0..999 {
            h.add(40);
        }
        h.add(max_us);
        let mut t = Timing { steps: 1000, judged_steps: 1000, max_command_age_ms: Some(age_ms), ..Timing::default() };
        latency(&mut t, &h, overruns, overruns);
        t.budget = Some(ResolvedBudget::resolve(&TimingBudget::default(), 1000, 10.0));
        t
    }

    #[test]
    fn a_run_within_budget_passes_and_each_breach_fails_alone() {
        assert!(judge(&rt(900, 1, 1.0)).iter().all(|o| o.pass));
        let failed = |t: &Timing| judge(t).iter().filter(|o| !o.pass).map(|o| o.name.clone()).collect::<Vec<_>>();
        assert_eq!(failed(&rt(571_000, 1, 1.0)), ["timing: no step woke more than 1000 µs late"]);
        assert_eq!(failed(&rt(900, 2, 1.0)), ["timing: at most 0.1 % of deadlines missed"]);
        assert_eq!(failed(&rt(900, 0, 10.5)), ["timing: no command older than 10 ms"]);
        let d = &judge(&rt(571_000, 3_314, 1.0))[0].detail;
        assert!(d.contains("571000 µs") && d.contains("p99 40"), "{d}");
    }

    #[test]
    fn the_overrun_share_never_exceeds_all_deadlines_and_skipped_periods_are_counted_apart() {
        // Regression (issue 36): 6232 missed periods over 5832 steps read "106.859 % of deadlines
        // missed" and failed a check meant to be unreachable.
        let mut t = rt(900, 5832, 1.0);
        t.steps = 5832;
        t.missed_periods = Some(6232);
        let o = &judge(&t)[1];
        assert_eq!(o.measured, Some(1.0));
        assert!(o.detail.contains("5832 of 5832 deadlines missed (100.000 %), 6232 periods skipped"), "{}", o.detail);
    }

    #[test]
    fn command_age_over_zero_judged_steps_is_no_verdict() {
        // Regression (issue 30): a controller never heard passed "no command older than 10 ms"
        // over 0 judged steps.
        let mut t = rt(900, 0, 0.0);
        t.judged_steps = 0;
        t.max_command_age_ms = None;
        let o = &judge(&t)[2];
        assert!(!o.pass && o.detail.starts_with("not judged: 0 of 1000 steps"), "{o:?}");
    }

    #[test]
    fn lockstep_has_no_timing_verdict_and_unmeasured_latency_fails() {
        assert!(judge(&Timing::default()).is_empty());
        let t =
            Timing { budget: Some(ResolvedBudget::resolve(&TimingBudget::default(), 1000, 10.0)), ..Timing::default() };
        assert!(!judge(&t)[0].pass, "a real-time run without latency figures cannot pass");
    }
}
