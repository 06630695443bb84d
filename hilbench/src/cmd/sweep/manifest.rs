//! `grid.json`: what a sweep folder holds, so that shards run apart can be joined safely.
//!
//! Every shard of a grid writes the same grid definition (scenario and fit file by content hash,
//! strategy, parameters, size, hilbench version) and its own share of it; `sweep merge` joins only
//! folders whose definitions agree, only when every share is there once, and only shares that
//! finished. The file is written when the sweep starts (`"state": "running"`) and again when it
//! ends (`finished` or `interrupted`), so a shard killed outright is told apart from one that ended.

use std::path::Path;

use anyhow::Context;
use serde::{Deserialize, Serialize};

use super::grid::{Grid, Shard};

/// `grid.json`'s schema.
pub const SCHEMA: &str = "hilbench.sweep-grid/1";

/// A file by name and content.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FileRef {
    /// As named on the command line (a shipped scenario: `NAME (shipped)`).
    pub file: String,
    /// FNV-1a 64 of its bytes, hex: shards that ran different files are told apart.
    pub fnv1a64: String,
}

/// A swept parameter as given.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ParamDef {
    /// Dotted path.
    pub name: String,
    /// First value.
    pub from: f64,
    /// Last value.
    pub to: f64,
    /// How many values.
    pub n: u64,
}

/// What defines a grid: two folders with equal definitions hold rows of the same grid.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GridDef {
    /// The scenario's name.
    pub scenario: String,
    /// The scenario file.
    pub scenario_file: FileRef,
    /// The fitted plant merged over every point (`--plant`), if any.
    pub plant_file: Option<FileRef>,
    /// The builtin controller's strategy if `--strategy` chose one (else each point's scenario's).
    pub strategy: Option<String>,
    /// The parameters, in the order that numbers the points.
    pub params: Vec<ParamDef>,
    /// How many points.
    pub points: u64,
    /// The hilbench that ran it.
    pub hilbench: String,
}

impl GridDef {
    /// The definition of `grid` over `scenario` (its text) and an optional fit file (its text).
    pub fn new(
        scenario: &str,
        scenario_file: (&str, &str),
        plant_file: Option<(&str, &str)>,
        strategy: Option<&str>,
        grid: &Grid,
    ) -> Self {
        let file_ref =
            |(file, text): (&str, &str)| FileRef { file: file.to_string(), fnv1a64: fnv1a64(text.as_bytes()) };
        GridDef {
            scenario: scenario.to_string(),
            scenario_file: file_ref(scenario_file),
            plant_file: plant_file.map(file_ref),
            strategy: strategy.map(str::to_string),
            params: grid
                .params()
                .iter()
                .map(|p| ParamDef { name: p.path.clone(), from: p.from, to: p.to, n: p.len() })
                .collect(),
            points: grid.size(),
            hilbench: env!("CARGO_PKG_VERSION").to_string(),
        }
    }

    /// The first field in which `other` differs, in words (None: the same grid). File names may
    /// differ (a relative and an absolute path to the same file); contents may not.
    pub fn difference(&self, other: &GridDef) -> Option<String> {
        let hash = |f: &Option<FileRef>| f.as_ref().map(|f| f.fnv1a64.clone());
        if self.scenario != other.scenario || self.scenario_file.fnv1a64 != other.scenario_file.fnv1a64 {
            Some(format!(
                "the scenario differs ({} [{}] against {} [{}])",
                self.scenario_file.file,
                self.scenario_file.fnv1a64,
                other.scenario_file.file,
                other.scenario_file.fnv1a64
            ))
        } else if hash(&self.plant_file) != hash(&other.plant_file) {
            Some("the --plant fit file differs".into())
        } else if self.strategy != other.strategy {
            Some(format!("--strategy differs ({:?} against {:?})", self.strategy, other.strategy))
        } else if self.params != other.params {
            let show = |d: &GridDef| {
                d.params
                    .iter()
                    .map(|p| format!("{}={}..{}:{}", p.name, p.from, p.to, p.n))
                    .collect::<Vec<_>>()
                    .join(" ")
            };
            Some(format!("the parameters differ ({} against {})", show(self), show(other)))
        } else if self.hilbench != other.hilbench {
            Some(format!("hilbench versions differ ({} against {})", self.hilbench, other.hilbench))
        } else {
            None
        }
    }
}

/// Where a sweep folder's run stands.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum State {
    /// Started and not ended: if no hilbench is running, it was killed.
    Running,
    /// Every point of its share is in its table.
    Finished,
    /// Stopped by a signal: the table holds the points that finished.
    Interrupted,
}

/// The share of the grid a folder holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct ShardDef {
    /// Which share, from 0.
    pub index: u64,
    /// Of how many.
    pub count: u64,
}

impl From<Shard> for ShardDef {
    fn from(s: Shard) -> Self {
        ShardDef { index: s.index, count: s.count }
    }
}

/// Counts of a table's rows.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Counts {
    /// Rows in the table.
    pub rows: u64,
    /// Completed with every verdict held.
    pub passed: u64,
    /// Completed with a verdict failed.
    pub failed: u64,
    /// Did not complete (aborted, could not start, an invalid point).
    pub not_completed: u64,
}

impl Counts {
    /// Counts one row.
    pub fn add(&mut self, status: &str, passed: bool) {
        self.rows += 1;
        match (status, passed) {
            (_, true) => self.passed += 1,
            ("completed", false) => self.failed += 1,
            _ => self.not_completed += 1,
        }
    }
}

/// `grid.json`.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Manifest {
    /// [`SCHEMA`].
    pub schema: String,
    /// FNV-1a 64 of the definition without file names: equal ids, equal grids.
    pub grid_id: String,
    /// The grid.
    pub grid: GridDef,
    /// The share this folder holds (the whole grid: 0 of 1; a merged folder: null).
    pub shard: Option<ShardDef>,
    /// The points of its share.
    pub shard_points: u64,
    /// Where its run stands.
    pub state: State,
    /// Its table.
    pub counts: Counts,
    /// Wall time of its run so far, s.
    pub wall_s: f64,
    /// The signal that stopped it, if one did.
    pub signal: Option<i32>,
    /// For a merged folder: the folders it joined.
    pub merged_from: Vec<String>,
}

impl Manifest {
    /// A folder's manifest at the start.
    pub fn new(grid: GridDef, shard: Option<ShardDef>, shard_points: u64) -> Self {
        Manifest {
            schema: SCHEMA.to_string(),
            grid_id: grid_id(&grid),
            grid,
            shard,
            shard_points,
            state: State::Running,
            counts: Counts::default(),
            wall_s: 0.0,
            signal: None,
            merged_from: Vec::new(),
        }
    }

    /// Reads `dir/grid.json`.
    pub fn read(dir: &Path) -> anyhow::Result<Self> {
        let p = dir.join("grid.json");
        let text = std::fs::read_to_string(&p).with_context(|| {
            format!("{}: cannot read (not a sweep folder, or its sweep never started)", p.display())
        })?;
        let m: Manifest =
            serde_json::from_str(&text).with_context(|| format!("{}: not a sweep's grid.json", p.display()))?;
        if m.schema != SCHEMA {
            anyhow::bail!("{}: schema {:?}, expected {SCHEMA:?}", p.display(), m.schema);
        }
        if m.grid_id != grid_id(&m.grid) {
            anyhow::bail!("{}: grid_id does not match its grid (was the file edited?)", p.display());
        }
        Ok(m)
    }

    /// Writes `dir/grid.json` atomically (a temporary file renamed over it).
    pub fn write(&self, dir: &Path) -> anyhow::Result<()> {
        let text = serde_json::to_string_pretty(self)? + "\n";
        bench::evidence::write_atomic(dir, "grid.json", text.as_bytes())
            .with_context(|| format!("{}", dir.join("grid.json").display()))
    }
}

/// The id of a definition: its hash without the file names.
fn grid_id(g: &GridDef) -> String {
    let mut g = g.clone();
    g.scenario_file.file.clear();
    if let Some(p) = g.plant_file.as_mut() {
        p.file.clear();
    }
    fnv1a64(serde_json::to_string(&g).unwrap_or_default().as_bytes())
}

/// FNV-1a, 64 bits, as 16 hex digits: enough to tell files apart that were not made to collide.
pub fn fnv1a64(bytes: &[u8]) -> String {
    let h = bytes.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, &b| (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3));
    format!("{h:016x}")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cmd::sweep::grid::Param;

    #[test]
    fn fnv1a64_matches_its_published_vectors() {
        // From the FNV reference (Fowler, Noll, Vo): "" and "a".
        assert_eq!(fnv1a64(b""), "cbf29ce484222325");
        assert_eq!(fnv1a64(b"a"), "af63dc4c8601ec8c");
    }

    #[test]
    fn definitions_differ_by_content_not_by_file_name() {
        let g = Grid::new(vec![Param::parse("initial.soc=0.5..0.7:3").unwrap()]).unwrap();
        let a = GridDef::new("s", ("scenarios/s.toml", "x = 1"), None, None, &g);
        let b = GridDef::new("s", ("/abs/scenarios/s.toml", "x = 1"), None, None, &g);
        assert_eq!(a.difference(&b), None);
        assert_eq!(grid_id(&a), grid_id(&b));
        let c = GridDef::new("s", ("scenarios/s.toml", "x = 2"), None, None, &g);
        assert!(a.difference(&c).unwrap().contains("scenario differs"));
        assert_ne!(grid_id(&a), grid_id(&c));
        let g2 = Grid::new(vec![Param::parse("initial.soc=0.5..0.7:4").unwrap()]).unwrap();
        let d = GridDef::new("s", ("scenarios/s.toml", "x = 1"), None, None, &g2);
        assert!(a.difference(&d).unwrap().contains("initial.soc=0.5..0.7:3 against initial.soc=0.5..0.7:4"));
    }
}
