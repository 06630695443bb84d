//! `hilbench sweep`: one scenario over a grid of parameters, in parallel, with one results table;
//! `--shard I/N` runs only its share so a batch scheduler (a Slurm array, a CI matrix) can spread
//! the grid over machines, and `hilbench sweep merge` joins the shards (docs/sweeps.md).
//!
//! A parameter is a dotted path into the scenario file (`initial.soc`, `plant.vehicle.mass_kg`,
//! `driver.braking.z`) set to N values from FROM to TO; every grid point is the file with those
//! values, validated as any scenario is, and run and judged exactly as `hilbench run` runs and
//! judges it (the same `execute` of `cmd::run`: lockstep on the virtual bus, builtin controller).
//!
//! The command line becomes a validated [`plan::Plan`] (scenario, grid, share, bounds, output
//! folder: everything that can be refused is refused there, before a point runs) and a
//! [`runner`] runs it: points are handed out one at a time from a counter, so a grid of any size
//! is never built in memory, rows stream to disk in point order ([`table`]), and a signal stops
//! the sweep between points and inside the ones running. [`manifest`] is the folder's `grid.json`,
//! which lets [`merge`] refuse shards of different grids, missing or duplicate shares, and shares
//! that did not finish.

mod grid;
mod manifest;
mod merge;
mod plan;
mod progress;
mod runner;
mod table;

use std::path::PathBuf;
use std::process::ExitCode;

use bench::scenario::StrategyName;

/// A sweep's default bound on the grid's size (`--max-points`): at a few tenths of a second a
/// point, about a day of one core; a larger grid is refused unless asked for.
pub const DEFAULT_MAX_POINTS: u64 = 100_000;

/// Arguments.
#[derive(clap::Args)]
#[command(args_conflicts_with_subcommands = true)]
pub struct Args {
    #[command(subcommand)]
    merge: Option<MergeCmd>,
    /// Scenario file, or the name of a shipped scenario (`hilbench list`).
    scenario: Option<PathBuf>,
    /// NAME=FROM..TO:N (repeatable): N values of the dotted path NAME, FROM to TO (N ≤ 10000).
    #[arg(long = "param", value_name = "NAME=FROM..TO:N")]
    params: Vec<String>,
    /// Points run at once (default: the CPUs this process may use; more than that is clamped to it).
    #[arg(long)]
    jobs: Option<usize>,
    /// Run only share I of N (0-based): the points whose number is I modulo N.
    #[arg(long, value_name = "I/N")]
    shard: Option<String>,
    /// Refuse a grid of more points than this.
    #[arg(long, value_name = "N", default_value_t = DEFAULT_MAX_POINTS)]
    max_points: u64,
    /// Output directory (locked while the sweep runs; a previous sweep's table and point folders
    /// in it are removed first).
    #[arg(long, default_value = "out/sweep")]
    out: PathBuf,
    /// Builtin controller strategy (default: the scenario's).
    #[arg(long, value_parser = super::strategy_parser())]
    strategy: Option<StrategyName>,
    /// Fitted plant parameters (`hilbench fit --out`), merged over every point's plant.
    #[arg(long, value_name = "FIT.toml")]
    plant: Option<PathBuf>,
    /// Which points keep an evidence folder (point-N: everything `hilbench run` writes, frames.log
    /// included): `failed` (default: those that failed a verdict or did not complete, re-run with
    /// recording, which lockstep makes identical), `all`, or `none`. The table has every point.
    #[arg(long, value_enum, default_value_t = KeepPoints::Failed)]
    points: KeepPoints,
    /// Point folders without frames.log (smaller; then not a full evidence folder).
    #[arg(long)]
    no_frames: bool,
    /// Off a terminal, a progress line every S seconds (0: none); on one, a bar.
    #[arg(long, value_name = "S", default_value_t = 30.0)]
    progress_every: f64,
}

/// Which sweep points keep an evidence folder.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum KeepPoints {
    /// Points that failed or did not complete.
    Failed,
    /// Every point.
    All,
    /// None: the table only.
    None,
}

#[derive(clap::Subcommand)]
enum MergeCmd {
    /// Join the tables of a grid's shard folders: refuses folders of different grids, a share
    /// missing or given twice, and shares that did not finish, naming them.
    Merge {
        /// Shard output directories (every share of the grid, once).
        dirs: Vec<PathBuf>,
        /// Where the merged table goes.
        #[arg(long, default_value = "out/sweep")]
        out: PathBuf,
    },
}

/// Runs the sweep, or the merge: exit 0 every point passed, 1 some failed a verdict, 2 bad input,
/// a point that did not complete, a refused merge or SIGTERM, 130 SIGINT.
pub fn main(args: &Args) -> anyhow::Result<ExitCode> {
    if let Some(MergeCmd::Merge { dirs, out }) = &args.merge {
        return merge::main(dirs, out);
    }
    let plan = plan::Plan::new(args)?;
    runner::run(&plan)
}

/// `point-00042`: a point's evidence folder.
pub fn point_dir(index: u64) -> String {
    format!("point-{index:05}")
}
