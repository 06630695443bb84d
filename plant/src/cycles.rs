//! Drive cycles: speed over time, piecewise linear between breakpoints.
//!
//! Built in: the ECE-15 regulation table, ADVISOR's smoothed 1 Hz ECE trace, EUDC, and NEDC
//! (4 × ECE-15 + EUDC), from the data files in `data/` (sources named there). Any other cycle
//! comes from a CSV with a `time_s` column and a `speed_kph` or `speed_mps` column.

use std::fmt;

use crate::params::VehicleParams;

/// A cycle that could not be read.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CycleError {
    /// File name.
    pub file: String,
    /// 1-based line.
    pub line: usize,
    /// What was wrong and what was expected.
    pub problem: String,
}

impl fmt::Display for CycleError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}: {}", self.file, self.line, self.problem)
    }
}

impl std::error::Error for CycleError {}

/// A speed profile.
#[derive(Clone, Debug, PartialEq)]
pub struct Cycle {
    /// Name, for reports.
    pub name: String,
    /// Breakpoint times, strictly increasing, starting at 0.
    pub time_s: Vec<f64>,
    /// Speeds at the breakpoints, ≥ 0.
    pub speed_mps: Vec<f64>,
}

/// Wheel-level energy demand of a cycle (flat road, no rotating inertia).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CycleEnergy {
    /// ∫ F·v over the time the required force is positive.
    pub traction_j: f64,
    /// ∫ −F·v over the time it is negative.
    pub braking_j: f64,
    /// Sum of the kinetic-energy drops of the decelerations.
    pub kinetic_drop_j: f64,
}

fn builtin(name: &str, text: &str) -> Cycle {
    match Cycle::from_csv(name, text, name) {
        Ok(c) => c,
        Err(e) => unreachable!("built-in cycle data is compiled in and tested: {e}"),
    }
}

impl Cycle {
    /// The ECE-15 elementary urban cycle from the regulation breakpoints (195 s).
    pub fn ece15() -> Self {
        builtin("ECE-15", include_str!("../data/ece15.csv"))
    }

    /// ADVISOR's smoothed 1 Hz ECE trace (CYC_ECE).
    pub fn advisor_ece() -> Self {
        builtin("ADVISOR CYC_ECE", include_str!("../data/advisor_ece.csv"))
    }

    /// The extra-urban driving cycle (400 s).
    pub fn eudc() -> Self {
        builtin("EUDC", include_str!("../data/eudc.csv"))
    }

    /// NEDC: four ECE-15 then EUDC (1180 s).
    pub fn nedc() -> Self {
        let ece = Self::ece15();
        let eudc = Self::eudc();
        let mut c = Cycle { name: "NEDC".into(), time_s: Vec::new(), speed_mps: Vec::new() };
        let mut offset = 0.0;
        for part in [&ece, &ece, &ece, &ece, &eudc] {
            let skip = usize::from(!c.time_s.is_empty());
            for (t, v) in part.time_s.iter().zip(&part.speed_mps).skip(skip) {
                c.time_s.push(t + offset);
                c.speed_mps.push(*v);
            }
            offset += part.duration_s();
        }
        c
    }

    /// A built-in cycle by name: `ece15`, `advisor-ece`, `eudc`, `nedc`.
    pub fn by_name(name: &str) -> Option<Self> {
        Some(match name {
            "ece15" | "ece-15" => Self::ece15(),
            "advisor-ece" => Self::advisor_ece(),
            "eudc" => Self::eudc(),
            "nedc" => Self::nedc(),
            _ => return None,
        })
    }

    /// Names `by_name` knows.
    pub const NAMES: &'static [&'static str] = &["ece15", "advisor-ece", "eudc", "nedc"];

    /// Parses a CSV: `#` comments, a header naming `time_s` and `speed_kph` or `speed_mps`.
    pub fn from_csv(name: &str, text: &str, file: &str) -> Result<Self, CycleError> {
        let err = |line: usize, problem: String| CycleError { file: file.to_string(), line, problem };
        let mut rows =
            text.lines().enumerate().filter(|(_, l)| !l.trim().is_empty() && !l.trim_start().starts_with('#'));
        let Some((hline, header)) = rows.next() else {
            return Err(err(1, "empty: expected a header with time_s and speed_kph or speed_mps".into()));
        };
        let cols: Vec<&str> = header.split(',').map(str::trim).collect();
        let t_col = cols
            .iter()
            .position(|c| *c == "time_s")
            .ok_or_else(|| err(hline + 1, "header has no time_s column".into()))?;
        let (v_col, scale) =
            match (cols.iter().position(|c| *c == "speed_kph"), cols.iter().position(|c| *c == "speed_mps")) {
                (Some(i), _) => (i, 1.0 / 3.6),
                (None, Some(i)) => (i, 1.0),
                _ => return Err(err(hline + 1, "header has no speed_kph or speed_mps column".into())),
            };
        let mut c = Cycle { name: name.to_string(), time_s: Vec::new(), speed_mps: Vec::new() };
        for (i, line) in rows {
            let fields: Vec<&str> = line.split(',').map(str::trim).collect();
            let num = |col: usize, what: &str| -> Result<f64, CycleError> {
                let f = fields.get(col).ok_or_else(|| err(i + 1, format!("missing {what}")))?;
                f.parse::<f64>()
                    .ok()
                    .filter(|x| x.is_finite())
                    .ok_or_else(|| err(i + 1, format!("{what}: expected a number, got {f:?}")))
            };
            let t = num(t_col, "time_s")?;
            let v = num(v_col, cols[v_col])? * scale;
            if v < 0.0 {
                return Err(err(i + 1, format!("{}: must not be negative", cols[v_col])));
            }
            if let Some(&last) = c.time_s.last() {
                if t <= last {
                    return Err(err(i + 1, format!("time_s {t} does not increase (previous {last})")));
                }
            } else if t != 0.0 {
                return Err(err(i + 1, format!("time_s must start at 0 (got {t})")));
            }
            c.time_s.push(t);
            c.speed_mps.push(v);
        }
        if c.time_s.len() < 2 {
            return Err(err(text.lines().count().max(1), "needs at least two rows".into()));
        }
        Ok(c)
    }

    /// Length in seconds.
    pub fn duration_s(&self) -> f64 {
        self.time_s.last().copied().unwrap_or(0.0)
    }

    /// Segment index containing `t`, searching from `hint` (callers stepping forward in time pass
    /// the last index and get O(1) lookups).
    pub fn segment(&self, t: f64, hint: usize) -> usize {
        let last = self.time_s.len().saturating_sub(2);
        let mut i = hint.min(last);
        while i > 0 && t < self.time_s[i] {
            i -= 1;
        }
        while i < last && t >= self.time_s[i + 1] {
            i += 1;
        }
        i
    }

    /// Speed and acceleration at `t` (0 after the end), with the segment used.
    pub fn sample(&self, t: f64, hint: usize) -> (f64, f64, usize) {
        if t >= self.duration_s() || t < 0.0 {
            return (if t < 0.0 { self.speed_mps[0] } else { *self.speed_mps.last().unwrap_or(&0.0) }, 0.0, hint);
        }
        let i = self.segment(t, hint);
        let (t0, t1) = (self.time_s[i], self.time_s[i + 1]);
        let (v0, v1) = (self.speed_mps[i], self.speed_mps[i + 1]);
        let a = (v1 - v0) / (t1 - t0);
        (v0 + a * (t - t0), a, i)
    }

    /// Distance, exact for piecewise-linear speed.
    pub fn distance_m(&self) -> f64 {
        self.time_s.windows(2).zip(self.speed_mps.windows(2)).map(|(t, v)| 0.5 * (v[0] + v[1]) * (t[1] - t[0])).sum()
    }

    /// Wheel-level traction and braking energy for a vehicle on a flat road without rotating
    /// inertia: F = m·a + ½ρC_dA·v² + C_r·m·g (rolling only while moving), integrated at `dt`.
    pub fn wheel_energy(&self, v: &VehicleParams, dt: f64) -> CycleEnergy {
        let c_aero = 0.5 * v.air_density_kgpm3 * v.drag_coefficient * v.frontal_area_m2;
        let roll = v.rolling_coefficient * v.mass_kg * v.gravity_mps2;
        let (mut traction_j, mut braking_j, mut kinetic_drop_j) = (0.0, 0.0, 0.0);
        let n = (self.duration_s() / dt).round() as u64;
        let mut hint = 0;
        for k in 0..n {
            // Midpoint rule within each interval.
            let t = (k as f64 + 0.5) * dt;
            let (speed, a, i) = self.sample(t, hint);
            hint = i;
            let f = v.mass_kg * a + c_aero * speed * speed + if speed > 0.0 { roll } else { 0.0 };
            let p = f * speed * dt;
            if p > 0.0 {
                traction_j += p;
            } else {
                braking_j -= p;
            }
            if a < 0.0 {
                kinetic_drop_j -= v.mass_kg * a * speed * dt;
            }
        }
        CycleEnergy { traction_j, braking_j, kinetic_drop_j }
    }
}

/// Required wheel force F_x = m·a + c_aero·v² + C_r·m·g (paper eq. 19); `c_aero` is ½ρC_dA, or the
/// paper's printed 0.4009 to reproduce eq. (20).
pub fn required_force_n(v: &VehicleParams, c_aero: f64, speed_mps: f64, accel_mps2: f64) -> f64 {
    v.mass_kg * accel_mps2 + c_aero * speed_mps * speed_mps + v.rolling_coefficient * v.mass_kg * v.gravity_mps2
}

/// Ideal (I-curve) braking force split for braking strength z: front zG(b + z·h_g)/L, rear
/// zG(a − z·h_g)/L (paper eq. 12 in explicit form).
pub fn ideal_split_n(v: &VehicleParams, z: f64) -> (f64, f64) {
    let weight = v.mass_kg * v.gravity_mps2;
    let b = v.cg_to_rear_axle_m;
    let a = v.wheelbase_m - b;
    (z * weight * (b + z * v.cg_height_m) / v.wheelbase_m, z * weight * (a - z * v.cg_height_m) / v.wheelbase_m)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn built_in_cycles_have_their_regulation_duration_and_distance() {
        let ece = Cycle::ece15();
        assert_eq!(ece.duration_s(), 195.0);
        assert!((ece.distance_m() - 1018.33).abs() < 0.01, "{}", ece.distance_m());
        let adv = Cycle::advisor_ece();
        assert!((adv.distance_m() - 994.11).abs() < 0.05, "{}", adv.distance_m());
        let eudc = Cycle::eudc();
        assert_eq!(eudc.duration_s(), 400.0);
        assert!((eudc.distance_m() - 6954.9).abs() < 0.1, "{}", eudc.distance_m());
        let nedc = Cycle::nedc();
        assert_eq!(nedc.duration_s(), 1180.0);
        assert!((nedc.distance_m() - 11028.2).abs() < 0.1, "{}", nedc.distance_m());
        assert!(nedc.speed_mps.iter().cloned().fold(0.0, f64::max) * 3.6 - 120.0 < 1e-9);
    }

    #[test]
    fn sampling_interpolates_and_hints_do_not_change_results() {
        let ece = Cycle::ece15();
        let (v, a, _) = ece.sample(13.0, 0);
        assert!((v * 3.6 - 7.5).abs() < 1e-9 && (a * 3.6 - 3.75).abs() < 1e-9);
        for t in [0.0, 12.3, 50.0, 150.0, 194.9] {
            assert_eq!(ece.sample(t, 0).0, ece.sample(t, 20).0);
        }
        assert_eq!(ece.sample(300.0, 0).0, 0.0);
    }

    #[test]
    fn csv_errors_name_the_line_and_what_was_expected() {
        let e = Cycle::from_csv("x", "time_s,speed_kph\n0,0\n1,abc\n", "c.csv").unwrap_err();
        assert_eq!(e.to_string(), "c.csv:3: speed_kph: expected a number, got \"abc\"");
        let e = Cycle::from_csv("x", "# c\ntime_s,speed_kph\n0,0\n2,5\n1,5\n", "c.csv").unwrap_err();
        assert_eq!(e.to_string(), "c.csv:5: time_s 1 does not increase (previous 2)");
        let e = Cycle::from_csv("x", "t,v\n0,0\n", "c.csv").unwrap_err();
        assert_eq!(e.to_string(), "c.csv:1: header has no time_s column");
        let c = Cycle::from_csv("x", "time_s,speed_mps\n0,0\n10,10\n", "c.csv").unwrap();
        assert_eq!(c.distance_m(), 50.0);
    }
}
