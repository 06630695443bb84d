//! What the live page shows, kept on the server's side of the queue: a bounded, decimated
//! history for the plots, the newest values, the link and timing figures so far, and the verdict.
//!
//! Memory is bounded whatever the run's length: the history holds at most [`HISTORY_CAP`]
//! points; when it fills, every other point is dropped and the sampling interval doubles, so the
//! whole run stays on screen at a coarser grain (the page is told with a new `epoch` and fetches
//! the history again). A point that is not kept still counts for the latency plot: each kept
//! point carries the worst latency since the one before, so a spike is never decimated away.
//! Latency figures come from the same histogram as the run's own timing verdict ([`Histogram`]).

use serde_json::{Value, json};

use bench::adapter::FaultBits;
use bench::record::StepRecord;
use bench::rt::Histogram;
use bench::run::{Health, RxCounters};

/// Points the history keeps at most.
pub const HISTORY_CAP: usize = 4000;
/// The history's first sampling interval, simulated s (50 points per simulated second).
pub const FIRST_INTERVAL_S: f64 = 0.02;

/// The plotted columns, in the order of a point's values.
pub const COLUMNS: &[&str] = &[
    "t_s",
    "speed_kph",
    "ref_speed_kph",
    "brake_pedal_pct",
    "accel_pedal_pct",
    "regen_current_a",
    "regen_current_cmd_a",
    "friction_front_nm",
    "friction_rear_nm",
    "soc",
    "charge_current_a",
    "max_charge_current_a",
    "slip_front",
    "slip_rear",
    "plant_safe_state",
    "controller_state",
    "fault_active",
    "latency_us",
];

/// One plotted point: [`COLUMNS`] in order.
pub type Point = [f32; COLUMNS.len()];

fn point(r: &StepRecord, h: &Health) -> Point {
    let s = &r.sensors;
    [
        r.t_end_s() as f32,
        (r.state.speed_mps * 3.6) as f32,
        (r.ref_speed_mps * 3.6) as f32,
        r.pedals_true.brake_pct as f32,
        r.pedals_true.accel_pct as f32,
        (-s.armature_current_a) as f32,
        r.controller.regen_current_cmd_a as f32,
        r.state.brake_front_nm as f32,
        r.state.brake_rear_nm as f32,
        s.soc as f32,
        (-s.pack_current_a) as f32,
        s.max_charge_current_a as f32,
        r.state.slip_front as f32,
        r.state.slip_rear as f32,
        f32::from(u8::from(r.plant_safe)),
        f32::from(r.controller.state_code()),
        f32::from(u8::from(r.fault_active)),
        h.latency_us.map_or(f32::NAN, |l| l as f32),
    ]
}

/// The decimated history.
#[derive(Debug)]
pub struct History {
    points: Vec<Point>,
    interval_s: f64,
    next_t_s: f64,
    epoch: u64,
    /// The worst latency of the points not kept since the last kept one.
    carry_latency_us: f32,
}

const LATENCY: usize = COLUMNS.len() - 1;

fn worst(a: f32, b: f32) -> f32 {
    if a.is_nan() {
        b
    } else if b.is_nan() {
        a
    } else {
        a.max(b)
    }
}

impl Default for History {
    fn default() -> Self {
        Self {
            points: Vec::with_capacity(HISTORY_CAP + 1),
            interval_s: FIRST_INTERVAL_S,
            next_t_s: 0.0,
            epoch: 0,
            carry_latency_us: f32::NAN,
        }
    }
}

impl History {
    /// Keeps `p` if it is due; compacts when full.
    pub fn push(&mut self, mut p: Point) {
        let t = f64::from(p[0]);
        if t + 1e-9 < self.next_t_s {
            self.carry_latency_us = worst(self.carry_latency_us, p[LATENCY]);
            return;
        }
        p[LATENCY] = worst(p[LATENCY], self.carry_latency_us);
        self.carry_latency_us = f32::NAN;
        self.points.push(p);
        self.next_t_s = t + self.interval_s;
        if self.points.len() > HISTORY_CAP {
            // Keep the even-indexed points; each takes the worst latency of the odd one after it.
            for i in (0..self.points.len() - 1).step_by(2) {
                self.points[i][LATENCY] = worst(self.points[i][LATENCY], self.points[i + 1][LATENCY]);
            }
            let mut i = 0;
            self.points.retain(|_| {
                i += 1;
                i % 2 == 1
            });
            self.interval_s *= 2.0;
            self.epoch += 1;
            if let Some(last) = self.points.last() {
                self.next_t_s = f64::from(last[0]) + self.interval_s;
            }
        }
    }

    /// Points kept.
    pub fn points(&self) -> &[Point] {
        &self.points
    }

    /// Changes whenever earlier points were dropped (a page must fetch the history again).
    pub fn epoch(&self) -> u64 {
        self.epoch
    }

    /// The sampling interval now, simulated s.
    pub fn interval_s(&self) -> f64 {
        self.interval_s
    }
}

/// Everything the page shows.
#[derive(Debug, Default)]
pub struct View {
    /// What is being run (scenario, mode, bus, fault windows), set once.
    pub meta: Value,
    /// The plots' history.
    pub history: History,
    latency: Histogram,
    steps: u64,
    dropped: u64,
    latest: Option<(StepRecord, Health)>,
    /// The bus monitor's table (monitor pages only).
    pub monitor: Option<Value>,
    /// The verdict once the run has ended.
    pub verdict: Option<Value>,
}

fn counters(c: &RxCounters) -> Value {
    serde_json::to_value(c).unwrap_or(Value::Null)
}

impl View {
    /// A view of `meta`.
    pub fn new(meta: Value) -> Self {
        Self { meta, ..Self::default() }
    }

    /// One step, with the number of steps the queue had to drop so far (it never waits; in an
    /// unpaced lockstep run it drops most of them, which subsamples the view).
    pub fn ingest(&mut self, r: &StepRecord, h: &Health, dropped: u64) {
        self.history.push(point(r, h));
        if let Some(l) = h.latency_us {
            self.latency.add(l);
        }
        self.steps = r.k + 1;
        self.dropped = dropped;
        self.latest = Some((*r, *h));
    }

    /// Steps seen, and steps the queue dropped.
    pub fn steps(&self) -> (u64, u64) {
        (self.steps, self.dropped)
    }

    /// The newest values, counters and timing so far.
    pub fn status(&self) -> Value {
        let timing = json!({
            "latency_p50_us": self.latency.quantile(0.50),
            "latency_p99_us": self.latency.quantile(0.99),
            "latency_max_us": self.latency.max_us(),
            "latency_samples": self.latency.count(),
            "overruns": self.latest.and_then(|(_, h)| h.latency_us.map(|_| h.overruns)),
            "late_commands": self.latest.map(|(_, h)| h.late_commands),
        });
        let Some((r, h)) = &self.latest else {
            return json!({"steps": 0, "dropped": self.dropped, "timing": timing});
        };
        let s = &r.sensors;
        let c = &r.controller;
        json!({
            "steps": self.steps,
            "dropped": self.dropped,
            "t_s": r.t_end_s(),
            "speed_kph": r.state.speed_mps * 3.6,
            "ref_speed_kph": r.ref_speed_mps * 3.6,
            "position_m": r.state.position_m,
            "brake_pedal_pct": r.pedals_true.brake_pct,
            "accel_pedal_pct": r.pedals_true.accel_pct,
            "armature_current_a": s.armature_current_a,
            "regen_current_cmd_a": c.regen_current_cmd_a,
            "boost_duty": r.actuation.boost_duty,
            "dc_link_voltage_v": s.dc_link_voltage_v,
            "friction_front_nm": r.state.brake_front_nm,
            "friction_rear_nm": r.state.brake_rear_nm,
            "soc": s.soc,
            "pack_current_a": s.pack_current_a,
            "pack_voltage_v": s.pack_voltage_v,
            "max_charge_current_a": s.max_charge_current_a,
            "pack_temperature_degc": s.pack_temperature_degc,
            "slip_front": r.state.slip_front,
            "slip_rear": r.state.slip_rear,
            "plant_safe_state": r.plant_safe,
            "fault_active": r.fault_active,
            "controller": {
                "heard": c.heard,
                "state": format!("{:?}", c.state),
                "fuzzy_ratio": c.fuzzy_ratio,
                "faults": FaultBits::NAMES
                    .iter()
                    .enumerate()
                    .map(|(i, n)| (n.to_string(), Value::Bool(c.faults.0 & (1 << i) != 0)))
                    .collect::<serde_json::Map<_, _>>(),
            },
            "link": {
                "plant_rx": counters(&h.plant_rx.into()),
                "controller_rx": h.controller_rx.map(|c| counters(&c.into())),
            },
            "injected": serde_json::to_value(h.injected).unwrap_or(Value::Null),
            "timing": timing,
        })
    }

    /// Everything at once: what `/api/snapshot` serves and what a page gets first.
    pub fn snapshot(&self) -> String {
        let v = json!({
            "meta": self.meta,
            "columns": COLUMNS,
            "epoch": self.history.epoch(),
            "status": self.status(),
            "monitor": self.monitor,
            "verdict": self.verdict,
        });
        with_points(&v, self.history.points())
    }
}

/// `v` (an object) with `"points"` added, written by serde_json's f32 formatter: `0.001`, not the
/// `0.0010000000474974513` a detour through `Value`'s f64 would print.
pub fn with_points(v: &Value, points: &[Point]) -> String {
    let rest = v.to_string();
    let points = serde_json::to_string(points).unwrap_or_else(|_| "[]".into());
    match rest.strip_prefix('{') {
        Some("}") => format!("{{\"points\":{points}}}"),
        Some(tail) => format!("{{\"points\":{points},{tail}"),
        None => rest,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(t: f32) -> Point {
        let mut p = [0.0; COLUMNS.len()];
        p[0] = t;
        p
    }

    #[test]
    fn the_history_stays_bounded_and_covers_the_whole_run() {
        let mut h = History::default();
        // A day at 1 kHz would be 86.4 M steps; an hour shows the mechanism.
        for k in 0..3_600_000u32 {
            h.push(at(k as f32 * 1e-3));
        }
        assert!(h.points().len() <= HISTORY_CAP, "{} points", h.points().len());
        assert!(h.points().len() > HISTORY_CAP / 4);
        assert_eq!(h.points()[0][0], 0.0);
        let last = h.points().last().map_or(0.0, |p| p[0]);
        assert!(last > 3590.0 * (1.0 - 1e-6) - h.interval_s() as f32, "last point at {last} s");
        assert!(h.epoch() > 0);
        // Evenly spaced after compaction (within 10 %: each compaction keeps every other point).
        let gaps: Vec<f32> = h.points().windows(2).map(|w| w[1][0] - w[0][0]).collect();
        let (lo, hi) = gaps.iter().fold((f32::MAX, 0f32), |(a, b), &g| (a.min(g), b.max(g)));
        assert!(hi / lo < 1.1, "gaps {lo}..{hi}");
    }

    #[test]
    fn points_print_as_f32() {
        let v = json!({"a": 1});
        let s = with_points(&v, &[at(0.001)]);
        let back: Value = serde_json::from_str(&s).expect("json");
        assert_eq!(back["a"], 1);
        assert!(s.contains("[[0.001,0.0,"), "{s}");
        assert_eq!(with_points(&json!({}), &[]), r#"{"points":[]}"#);
    }

    #[test]
    fn a_latency_spike_survives_decimation() {
        let mut h = History::default();
        for k in 0..200_000u32 {
            let mut p = at(k as f32 * 1e-3);
            p[LATENCY] = if k == 123_457 { 5777.0 } else { 30.0 };
            h.push(p);
        }
        let peak = h.points().iter().map(|p| p[LATENCY]).fold(0.0, f32::max);
        assert_eq!(peak, 5777.0, "{} points, interval {} s", h.points().len(), h.interval_s());
    }
}
