//! The grid and its shards, computed on demand.
//!
//! A grid is a list of parameters, each a dotted path with N values from FROM to TO. Its points
//! are numbered in row-major order of the parameters as given (the last one varies fastest), and a
//! point's values are worked out from its number: nothing the size of the grid is ever built, so a
//! 10⁶-point grid costs what a 10-point one does until its points run. Shard I of N owns the points
//! whose number is I modulo N, so the shards of one grid never overlap and always cover it.

use std::fmt;

/// Values a parameter may take at most (`--param NAME=FROM..TO:N`, N ≤ this).
pub const MAX_VALUES: u64 = 10_000;

/// A swept parameter: a dotted path into the scenario file and its values.
#[derive(Clone, Debug, PartialEq)]
pub struct Param {
    /// The dotted path (`initial.soc`, `plant.vehicle.mass_kg`).
    pub path: String,
    /// As written: the first value.
    pub from: f64,
    /// As written: the last value.
    pub to: f64,
    /// Its values, FROM to TO in N even steps, each to 12 significant digits.
    pub values: Vec<f64>,
}

/// What is wrong with a `--param` or `--shard` argument, or with the grid they make.
#[derive(Debug, PartialEq, Eq)]
pub struct GridError(pub String);

impl fmt::Display for GridError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for GridError {}

impl Param {
    /// Parses `NAME=FROM..TO:N`.
    pub fn parse(s: &str) -> Result<Self, GridError> {
        let err =
            |why: &str| GridError(format!("--param {s:?}: {why}expected NAME=FROM..TO:N, e.g. initial.soc=0.5..0.9:5"));
        let (name, range) = s.split_once('=').ok_or_else(|| err(""))?;
        let (span, n) = range.rsplit_once(':').ok_or_else(|| err(""))?;
        let (from, to) = span.split_once("..").ok_or_else(|| err(""))?;
        let number = |t: &str| t.trim().parse::<f64>().ok().filter(|v| v.is_finite());
        let (Some(from), Some(to)) = (number(from), number(to)) else {
            return Err(err("FROM and TO must be finite numbers; "));
        };
        let name = name.trim();
        if name.is_empty() {
            return Err(err("no NAME; "));
        }
        let n: u64 = n.trim().parse().map_err(|_| err("N must be a whole number; "))?;
        if n == 0 || n > MAX_VALUES {
            return Err(err(&format!("N = {n} is outside 1..={MAX_VALUES}; ")));
        }
        let values = (0..n)
            .map(|i| if n == 1 { from } else { round_sig(from + (to - from) * i as f64 / (n - 1) as f64) })
            .collect();
        Ok(Param { path: name.to_string(), from, to, values })
    }

    /// How many values it takes.
    pub fn len(&self) -> u64 {
        self.values.len() as u64
    }
}

/// A grid value to 12 significant digits, so 0.5..0.7:3 gives 0.6, not 0.6000000000000001 (the
/// point's scenario, its folder and the results table all show the value the user meant).
fn round_sig(v: f64) -> f64 {
    if v == 0.0 || !v.is_finite() {
        return v;
    }
    let scale = 10f64.powi(11 - v.abs().log10().floor() as i32);
    (v * scale).round() / scale
}

/// The grid: its parameters and its size (the product of their lengths, which fits in a u64).
#[derive(Clone, Debug, PartialEq)]
pub struct Grid {
    params: Vec<Param>,
    size: u64,
}

impl Grid {
    /// The grid of `params`; refuses none, a name given twice, and a size past `u64`.
    pub fn new(params: Vec<Param>) -> Result<Self, GridError> {
        if params.is_empty() {
            return Err(GridError("sweep: give at least one --param NAME=FROM..TO:N".into()));
        }
        for (i, p) in params.iter().enumerate() {
            if params[..i].iter().any(|q| q.path == p.path) {
                return Err(GridError(format!("--param {}: given twice (a parameter takes one range)", p.path)));
            }
        }
        let size = params
            .iter()
            .try_fold(1u64, |acc, p| acc.checked_mul(p.len()))
            .ok_or_else(|| GridError(format!("the grid ({}) has more than 2^64 points", Self::shape_of(&params))))?;
        Ok(Grid { params, size })
    }

    /// The parameters, in the order given.
    pub fn params(&self) -> &[Param] {
        &self.params
    }

    /// How many points.
    pub fn size(&self) -> u64 {
        self.size
    }

    /// `3 × 4 × 10`.
    pub fn shape(&self) -> String {
        Self::shape_of(&self.params)
    }

    fn shape_of(params: &[Param]) -> String {
        params.iter().map(|p| p.len().to_string()).collect::<Vec<_>>().join(" × ")
    }

    /// The values of point `index` (< `size`), one per parameter in order.
    pub fn values(&self, index: u64) -> Vec<f64> {
        let mut rest = index;
        let mut v = vec![0.0; self.params.len()];
        for (slot, p) in v.iter_mut().zip(&self.params).rev() {
            *slot = p.values[(rest % p.len()) as usize];
            rest /= p.len();
        }
        v
    }

    /// The number of the point at these value positions (one per parameter, each < its length).
    fn index_of(&self, positions: &[u64]) -> u64 {
        positions.iter().zip(&self.params).fold(0, |acc, (&i, p)| acc * p.len() + i)
    }

    /// The points that stand for the whole grid when it is validated before any point runs:
    /// every combination of each parameter's first and last value (its corners; the values of a
    /// parameter are a linear ramp, so any range check, and any check linear in several
    /// parameters, that some point breaks is broken at a corner), or with more than
    /// [`MAX_CORNER_PARAMS`] parameters, each parameter's ends with the others at their first value.
    pub fn corners(&self) -> Vec<u64> {
        let ends = |p: &Param| if p.len() > 1 { vec![0, p.len() - 1] } else { vec![0] };
        let mut out = Vec::new();
        if self.params.len() <= MAX_CORNER_PARAMS {
            let mut combos: Vec<Vec<u64>> = vec![Vec::new()];
            for p in &self.params {
                combos = combos
                    .into_iter()
                    .flat_map(|c| ends(p).into_iter().map(move |e| [&c[..], &[e]].concat()))
                    .collect();
            }
            out.extend(combos.iter().map(|c| self.index_of(c)));
        } else {
            for (k, p) in self.params.iter().enumerate() {
                for e in ends(p) {
                    let mut pos = vec![0; self.params.len()];
                    pos[k] = e;
                    out.push(self.index_of(&pos));
                }
            }
        }
        out.sort_unstable();
        out.dedup();
        out
    }
}

/// With at most this many parameters the grid's every corner is validated up front (2^12 = 4096
/// scenarios at most, a fraction of a second); past it, each parameter's ends.
pub const MAX_CORNER_PARAMS: usize = 12;

/// Shard `index` of `count` (0 ≤ index < count): the points whose number is `index` modulo `count`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    /// Which share, from 0.
    pub index: u64,
    /// How many shares.
    pub count: u64,
}

impl Shard {
    /// The whole grid.
    pub const WHOLE: Shard = Shard { index: 0, count: 1 };

    /// Parses `I/N`.
    pub fn parse(s: &str) -> Result<Self, GridError> {
        let err = || GridError(format!("--shard {s:?}: expected I/N with 0 ≤ I < N (e.g. 0/4 … 3/4)"));
        let (i, n) = s.split_once('/').ok_or_else(err)?;
        let (index, count): (u64, u64) = (i.trim().parse().map_err(|_| err())?, n.trim().parse().map_err(|_| err())?);
        if count == 0 || index >= count {
            return Err(err());
        }
        Ok(Shard { index, count })
    }

    /// How many points of a grid of `size` it owns.
    pub fn len(self, size: u64) -> u64 {
        if size > self.index { (size - self.index - 1) / self.count + 1 } else { 0 }
    }

    /// The number of its `pos`-th point (pos < `len`).
    pub fn point(self, pos: u64) -> u64 {
        self.index + pos * self.count
    }

    /// Whether it owns point `index`.
    pub fn owns(self, index: u64) -> bool {
        index % self.count == self.index
    }
}

impl fmt::Display for Shard {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn grid(spec: &[&str]) -> Grid {
        Grid::new(spec.iter().map(|s| Param::parse(s).unwrap()).collect()).unwrap()
    }

    #[test]
    fn grid_values_are_the_ones_written() {
        let p = Param::parse("initial.soc=0.5..0.7:3").unwrap();
        assert_eq!(p.values, vec![0.5, 0.6, 0.7]);
        assert_eq!(format!("{}", p.values[1]), "0.6");
        let p = Param::parse("plant.vehicle.mass_kg=1000..2000:3").unwrap();
        assert_eq!(p.values, vec![1000.0, 1500.0, 2000.0]);
        assert_eq!(round_sig(1e-7 * 3.0), 3e-7);
        for bad in
            ["initial.soc=0.5..0.7", "=0..1:2", "a=0..1:0", "a=0..1:10001", "a=nan..1:2", "a=0..inf:2", "a=0..1:x"]
        {
            let e = Param::parse(bad).unwrap_err().0;
            assert!(e.contains("expected NAME=FROM..TO:N"), "{bad}: {e}");
        }
    }

    #[test]
    fn points_are_numbered_row_major_with_the_last_parameter_fastest() {
        let g = grid(&["a=1..2:2", "b=10..30:3"]);
        assert_eq!(g.size(), 6);
        let all: Vec<Vec<f64>> = (0..6).map(|i| g.values(i)).collect();
        assert_eq!(all[0], [1.0, 10.0]);
        assert_eq!(all[1], [1.0, 20.0]);
        assert_eq!(all[3], [2.0, 10.0]);
        assert_eq!(all[5], [2.0, 30.0]);
        assert_eq!(g.shape(), "2 × 3");
    }

    #[test]
    fn a_grid_past_u64_and_a_parameter_given_twice_are_refused() {
        let p = |s| Param::parse(s).unwrap();
        let huge = vec![p("a=0..1:10000"); 5].into_iter().enumerate().map(|(i, mut q)| {
            q.path = format!("p{i}");
            q
        });
        let e = Grid::new(huge.collect()).unwrap_err().0;
        assert!(e.contains("more than 2^64 points"), "{e}");
        assert!(Grid::new(vec![p("a=0..1:2"), p("a=0..1:3")]).unwrap_err().0.contains("given twice"));
        assert!(Grid::new(vec![]).is_err());
        // 10¹² points is a number, not an allocation.
        let g = grid(&["a=0..1:10000", "b=0..1:10000", "c=0..1:10000"]);
        assert_eq!(g.size(), 1_000_000_000_000);
        assert_eq!(g.values(g.size() - 1), [1.0, 1.0, 1.0]);
    }

    #[test]
    fn corners_are_every_combination_of_the_ends() {
        let g = grid(&["a=1..2:5", "b=0..1:1", "c=10..30:3"]);
        let corners: Vec<Vec<f64>> = g.corners().into_iter().map(|i| g.values(i)).collect();
        assert_eq!(corners, [[1.0, 0.0, 10.0], [1.0, 0.0, 30.0], [2.0, 0.0, 10.0], [2.0, 0.0, 30.0]]);
        let many: Vec<String> = (0..13).map(|i| format!("p{i}=0..1:2")).collect();
        let g = grid(&many.iter().map(String::as_str).collect::<Vec<_>>());
        assert_eq!(g.corners().len(), 14, "past 12 parameters: each one's ends, the others at their first");
    }

    #[test]
    fn shards_parse_and_refuse_what_is_not_a_share() {
        assert_eq!(Shard::parse("2/4"), Ok(Shard { index: 2, count: 4 }));
        for bad in ["4/4", "0/0", "1", "-1/4", "a/b"] {
            assert!(Shard::parse(bad).is_err(), "{bad}");
        }
    }

    proptest! {
        /// The shards of a grid cover it exactly once, each in increasing order.
        #[test]
        fn shards_partition_the_grid(size in 0u64..200, count in 1u64..12) {
            let mut seen = vec![0u32; size as usize];
            for index in 0..count {
                let s = Shard { index, count };
                let mut last = None;
                for pos in 0..s.len(size) {
                    let i = s.point(pos);
                    prop_assert!(i < size && s.owns(i));
                    prop_assert!(last.is_none_or(|l| l < i));
                    last = Some(i);
                    seen[i as usize] += 1;
                }
            }
            prop_assert!(seen.iter().all(|&n| n == 1));
        }

        /// A point's values are its digits in the grid's mixed radix: distinct points, distinct values.
        #[test]
        fn points_have_distinct_values(a in 1u64..6, b in 1u64..6, c in 1u64..6) {
            let g = grid(&[&format!("a=0..1:{a}"), &format!("b=0..1:{b}"), &format!("c=0..1:{c}")]);
            let mut all: Vec<Vec<u64>> = (0..g.size()).map(|i| g.values(i).iter().map(|v| v.to_bits()).collect()).collect();
            let n = all.len();
            all.sort();
            all.dedup();
            prop_assert_eq!(all.len(), n);
        }
    }
}
