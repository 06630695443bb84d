//! `hilbench sweep`: one scenario over a grid of parameters, in parallel, with one results table;
//! `--shard I/N` runs only its share so a batch scheduler (Slurm array, Kubernetes indexed job, CI
//! matrix) can spread the grid over machines, and `hilbench sweep merge` joins the shards.
//!
//! A parameter is a dotted path into the scenario file (`initial.soc`, `plant.vehicle.mass_kg`,
//! `driver.braking.z`, `driver.braking.initial_speed_kph`) set to N values from FROM to TO; every
//! grid point is the file with those values, validated as any scenario is. Points are numbered in
//! row-major order of the parameters as given; shard I of N (0 ≤ I < N) runs the points whose index
//! is I modulo N, so shards of one grid never overlap and always cover it.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

use anyhow::{Context, anyhow, bail};
use bench::metrics::Metric;
use bench::scenario::{Scenario, StrategyName};
use serde_json::{Value, json};

use super::run as run_cmd;

/// Arguments.
#[derive(clap::Args)]
#[command(args_conflicts_with_subcommands = true)]
pub struct Args {
    #[command(subcommand)]
    merge: Option<MergeCmd>,
    /// Scenario file.
    scenario: Option<PathBuf>,
    /// NAME=FROM..TO:N (repeatable).
    #[arg(long = "param")]
    params: Vec<String>,
    /// Parallel runs (default: the machine's cores).
    #[arg(long)]
    jobs: Option<usize>,
    /// Run only share I of N (0-based).
    #[arg(long)]
    shard: Option<String>,
    /// Output directory.
    #[arg(long, default_value = "out/sweep")]
    out: PathBuf,
    /// Builtin controller strategy (default: the scenario's).
    #[arg(long, value_parser = super::strategy_parser())]
    strategy: Option<StrategyName>,
    /// Fitted plant parameters (`hilbench fit --out`), merged over every point's plant.
    #[arg(long, value_name = "FIT.toml")]
    plant: Option<PathBuf>,
    /// Which points keep a full evidence folder (point-NNNNN: summary, signals, report, plots):
    /// `failed` (default: those that failed an expectation or did not complete, re-run with
    /// recording, which lockstep makes identical), `all`, or `none`. The table has every point.
    #[arg(long, value_enum, default_value_t = KeepPoints::Failed)]
    points: KeepPoints,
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

/// Dotted paths of every value under `plant` in a fit file (`plant.motor.ke_vs_per_rad`).
fn plant_paths(prefix: &str, v: &toml::Value, out: &mut Vec<String>) {
    match v {
        toml::Value::Table(t) => {
            for (k, v) in t {
                plant_paths(&format!("{prefix}.{k}"), v, out);
            }
        }
        _ => out.push(prefix.to_string()),
    }
}

#[derive(clap::Subcommand)]
enum MergeCmd {
    /// Join the results tables of shard directories.
    Merge {
        /// Shard output directories.
        dirs: Vec<PathBuf>,
        /// Where the merged table goes.
        #[arg(long, default_value = "out/sweep")]
        out: PathBuf,
    },
}

struct Param {
    path: String,
    values: Vec<f64>,
}

fn parse_param(s: &str) -> anyhow::Result<Param> {
    let err = || anyhow!("--param {s:?}: expected NAME=FROM..TO:N, e.g. initial.soc=0.5..0.9:5");
    let (name, range) = s.split_once('=').ok_or_else(err)?;
    let (span, n) = range.rsplit_once(':').ok_or_else(err)?;
    let (from, to) = span.split_once("..").ok_or_else(err)?;
    let (from, to): (f64, f64) = (from.trim().parse().map_err(|_| err())?, to.trim().parse().map_err(|_| err())?);
    let n: usize = n.trim().parse().map_err(|_| err())?;
    if n == 0 || n > 10_000 || !from.is_finite() || !to.is_finite() || name.is_empty() {
        return Err(err());
    }
    let values =
        (0..n).map(|i| if n == 1 { from } else { round_sig(from + (to - from) * i as f64 / (n - 1) as f64) }).collect();
    Ok(Param { path: name.to_string(), values })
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

fn parse_shard(s: &str) -> anyhow::Result<(usize, usize)> {
    let err = || anyhow!("--shard {s:?}: expected I/N with 0 ≤ I < N");
    let (i, n) = s.split_once('/').ok_or_else(err)?;
    let (i, n): (usize, usize) = (i.parse().map_err(|_| err())?, n.parse().map_err(|_| err())?);
    if n == 0 || i >= n {
        return Err(err());
    }
    Ok((i, n))
}

const COLUMNS: &[Metric] = &[
    Metric::DistanceM,
    Metric::EnergyBrakingJ,
    Metric::EnergyRegenJ,
    Metric::EnergyFrictionJ,
    Metric::EnergyRecoveryRatio,
    Metric::SocEnd,
    Metric::MaxFrontSlip,
    Metric::MaxFrontLockS,
    Metric::ChargeLimitExceededS,
    Metric::StoppingDistanceM,
];

fn write_table(out: &Path, names: &[String], rows: &[Value]) -> anyhow::Result<()> {
    std::fs::create_dir_all(out).with_context(|| format!("{}", out.display()))?;
    std::fs::write(
        out.join("results.json"),
        serde_json::to_string_pretty(&json!({"params": names, "rows": rows}))? + "\n",
    )?;
    let mut csv = String::from("index,");
    csv.push_str(&names.join(","));
    csv.push_str(",passed,");
    csv.push_str(&COLUMNS.iter().map(|m| m.name()).collect::<Vec<_>>().join(","));
    csv.push('\n');
    for r in rows {
        let mut cells = vec![r["index"].to_string()];
        cells.extend(names.iter().map(|n| r["params"][n].to_string()));
        cells.push(r["passed"].to_string());
        cells.extend(COLUMNS.iter().map(|c| match &r["metrics"][c.name()] {
            Value::Null => String::new(),
            v => v.to_string(),
        }));
        csv.push_str(&cells.join(","));
        csv.push('\n');
    }
    std::fs::write(out.join("results.csv"), csv)?;
    Ok(())
}

fn merge(dirs: &[PathBuf], out: &Path) -> anyhow::Result<ExitCode> {
    if dirs.is_empty() {
        bail!("sweep merge: name the shard directories to join");
    }
    let mut names: Option<Vec<String>> = None;
    let mut rows: Vec<Value> = Vec::new();
    let mut total = None;
    for d in dirs {
        let p = d.join("results.json");
        let v: Value = serde_json::from_str(&std::fs::read_to_string(&p).with_context(|| format!("{}", p.display()))?)
            .with_context(|| format!("{}: not a results table", p.display()))?;
        let n: Vec<String> =
            serde_json::from_value(v["params"].clone()).with_context(|| format!("{}: no params", p.display()))?;
        if names.as_ref().is_some_and(|m| *m != n) {
            bail!("{}: parameters {n:?} differ from the other shards'", p.display());
        }
        names = Some(n);
        for r in v["rows"].as_array().cloned().unwrap_or_default() {
            total = total.or(r["grid_size"].as_u64());
            rows.push(r);
        }
    }
    rows.sort_by_key(|r| r["index"].as_u64().unwrap_or(u64::MAX));
    let before = rows.len();
    rows.dedup_by_key(|r| r["index"].as_u64());
    if rows.len() != before {
        bail!("sweep merge: {} grid points appear in more than one shard", before - rows.len());
    }
    if let Some(t) = total
        && rows.len() as u64 != t
    {
        eprintln!("hilbench: sweep merge: {} of {t} grid points present (shards missing?)", rows.len());
    }
    write_table(out, names.as_deref().unwrap_or(&[]), &rows)?;
    println!("merged {} points from {} shards into {}", rows.len(), dirs.len(), out.join("results.csv").display());
    Ok(ExitCode::SUCCESS)
}

fn fmt_point(overrides: &[(String, f64)]) -> String {
    overrides.iter().map(|(p, v)| format!("{p} = {v}")).collect::<Vec<_>>().join(", ")
}

/// Runs the sweep: exit 0 all points passed, 1 some failed, 2 bad input.
pub fn main(args: &Args) -> anyhow::Result<ExitCode> {
    if let Some(MergeCmd::Merge { dirs, out }) = &args.merge {
        return merge(dirs, out);
    }
    let Some(file) = &args.scenario else { bail!("sweep: name a scenario file (or `sweep merge DIR...`)") };
    let params: Vec<Param> = args.params.iter().map(|p| parse_param(p)).collect::<anyhow::Result<_>>()?;
    if params.is_empty() {
        bail!("sweep: give at least one --param NAME=FROM..TO:N");
    }
    // A grid value and a fitted value for the same parameter: which one is meant is not clear.
    if let Some(fit) = &args.plant {
        let text = std::fs::read_to_string(fit).with_context(|| format!("{}: cannot read", fit.display()))?;
        let table: toml::Table = toml::from_str(&text).with_context(|| format!("{}", fit.display()))?;
        let mut fitted = Vec::new();
        if let Some(v) = table.get("plant") {
            plant_paths("plant", v, &mut fitted);
        }
        if let Some(p) =
            params.iter().find(|p| fitted.iter().any(|f| f == &p.path || f.starts_with(&format!("{}.", p.path))))
        {
            bail!(
                "--param {} conflicts with --plant {}, which sets it: sweep it in a scenario without the fit, or edit the fit file",
                p.path,
                fit.display()
            );
        }
    }
    let (shard, shards) = args.shard.as_deref().map(parse_shard).transpose()?.unwrap_or((0, 1));
    // A file, or a shipped scenario by name.
    let in_scenarios = file.parent().is_some_and(|p| p.as_os_str().is_empty() || p.ends_with("scenarios"));
    let shipped_text = (!file.exists() && in_scenarios)
        .then(|| {
            let name = file.file_name().map(|f| f.to_string_lossy().into_owned()).unwrap_or_default();
            bench::scenario::shipped::file(&format!("{}.toml", name.strip_suffix(".toml").unwrap_or(&name)))
        })
        .flatten();
    let (text, file_name, dir) = match shipped_text {
        Some(t) => {
            (t.to_string(), format!("{} (shipped)", file.display()), PathBuf::from(bench::scenario::shipped::DIR))
        }
        None => (
            std::fs::read_to_string(file).with_context(|| format!("{}", file.display()))?,
            file.display().to_string(),
            file.parent().unwrap_or(Path::new(".")).to_path_buf(),
        ),
    };
    // The file itself must be valid before any grid point is built from it.
    Scenario::parse(&text, &file_name, &dir)?;
    let grid: usize = params.iter().map(|p| p.values.len()).product();
    let names: Vec<String> = params.iter().map(|p| p.path.clone()).collect();
    // Build and validate every point of this shard before running any.
    let mut points = Vec::new();
    for index in (shard..grid).step_by(shards) {
        let mut rest = index;
        let mut values = serde_json::Map::new();
        let mut overrides = Vec::new();
        for p in params.iter().rev() {
            let v = p.values[rest % p.values.len()];
            rest /= p.values.len();
            overrides.push((p.path.clone(), v));
            values.insert(p.path.clone(), json!(v));
        }
        let scn = Scenario::parse_with(&text, &file_name, &dir, &overrides)
            .and_then(|s| match &args.plant {
                Some(p) => s.with_plant_file(p),
                None => Ok(s),
            })
            .map_err(|e| anyhow!("grid point {index} ({}):\n{e}", fmt_point(&overrides)))?;
        points.push((index, values, scn));
    }
    let jobs = args.jobs.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get())).max(1);
    eprintln!(
        "hilbench: sweep of {} over {grid} points, shard {shard}/{shards}: {} points on {jobs} threads",
        file.display(),
        points.len()
    );
    let next = AtomicUsize::new(0);
    let done = AtomicUsize::new(0);
    let rows: Mutex<Vec<Value>> = Mutex::new(Vec::new());
    let failed = AtomicUsize::new(0);
    let errors: Mutex<Vec<String>> = Mutex::new(Vec::new());
    let points = Arc::new(points);
    let tty = std::io::stderr().is_terminal();
    let stop = run_cmd::stop_on_signals();
    std::thread::scope(|s| {
        for _ in 0..jobs.min(points.len().max(1)) {
            s.spawn(|| {
                loop {
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    let Some((index, values, scn)) = points.get(i) else { break };
                    let run_args = run_cmd::Args {
                        scenario: PathBuf::from(&scn.file),
                        bus: run_cmd::Bus::Virtual,
                        mode: run_cmd::Mode::Lockstep,
                        ecu: run_cmd::Ecu::Builtin,
                        strategy: args.strategy,
                        plant: None,
                        rate: None,
                        seed: None,
                        out: Some(args.out.join(format!("point-{index:05}"))),
                        no_frames: true,
                        bitrate: bench::port::DEFAULT_BITRATE_BPS,
                        step_timeout: bench::port::STEP_TIMEOUT.as_secs_f64(),
                        log_epoch: None,
                        live: None,
                        live_pace: 0.0,
                    };
                    let outcome = if args.points == KeepPoints::All {
                        run_cmd::execute(&run_args, scn, true, &stop)
                    } else {
                        run_cmd::execute_unrecorded(&run_args, scn, &stop).and_then(|d| {
                            if args.points == KeepPoints::Failed && !d.passed() && stop.requested().is_none() {
                                keep_evidence(&run_args, scn, &stop, &d)
                            } else {
                                Ok(d)
                            }
                        })
                    };
                    match outcome {
                        Ok(d) if d.code <= 1 => {
                            if !d.passed() {
                                failed.fetch_add(1, Ordering::Relaxed);
                            }
                            let metrics: serde_json::Map<String, Value> = COLUMNS.iter().map(|c| (c.name().to_string(), json!(d.metrics.get(*c)))).collect();
                            let row = json!({"index": index, "grid_size": grid, "params": values, "passed": d.passed(), "metrics": metrics});
                            rows.lock().unwrap_or_else(std::sync::PoisonError::into_inner).push(row);
                        }
                        Ok(d) => errors.lock().unwrap_or_else(std::sync::PoisonError::into_inner).push(format!("point {index}: did not complete: {}", d.summary.reason.unwrap_or_default())),
                        Err(e) => errors.lock().unwrap_or_else(std::sync::PoisonError::into_inner).push(format!("point {index}: {e}")),
                    }
                    let n = done.fetch_add(1, Ordering::Relaxed) + 1;
                    if tty {
                        let width = 40;
                        let filled = n * width / points.len();
                        eprint!("\r[{}{}] {n}/{}", "#".repeat(filled), " ".repeat(width - filled), points.len());
                    }
                }
            });
        }
    });
    if tty {
        eprintln!();
    }
    let mut rows = rows.into_inner().unwrap_or_else(std::sync::PoisonError::into_inner);
    rows.sort_by_key(|r| r["index"].as_u64());
    write_table(&args.out, &names, &rows)?;
    let errors = errors.into_inner().unwrap_or_else(std::sync::PoisonError::into_inner);
    for e in &errors {
        eprintln!("hilbench: {e}");
    }
    let failed = failed.load(Ordering::Relaxed);
    println!(
        "{} points run, {} passed, {failed} failed expectations, {} could not complete; table: {}",
        rows.len() + errors.len(),
        rows.len() - failed,
        errors.len(),
        args.out.join("results.csv").display()
    );
    Ok(if !errors.is_empty() {
        ExitCode::from(2)
    } else if failed > 0 {
        ExitCode::from(1)
    } else {
        ExitCode::SUCCESS
    })
}

/// Re-runs a point that failed, this time recording its evidence; lockstep runs are deterministic,
/// so the recorded run must reach the same outcome (if it does not, that is a bench bug, said so).
fn keep_evidence(
    run_args: &run_cmd::Args,
    scn: &bench::scenario::Scenario,
    stop: &bench::run::StopFlag,
    first: &run_cmd::Done,
) -> Result<run_cmd::Done, bench::BenchError> {
    let d = run_cmd::execute(run_args, scn, true, stop)?;
    // Metrics compare as their JSON (an unmeasured NaN-free `None` is `null` either way).
    let same = |a: &run_cmd::Done| serde_json::to_string(&a.summary.metrics).unwrap_or_default();
    if stop.requested().is_none() && (d.code != first.code || same(&d) != same(first)) {
        return Err(bench::BenchError::Input(format!(
            "the recorded re-run of a failed point differs from its first run (exit {} vs {}): lockstep should be deterministic",
            d.code, first.code
        )));
    }
    Ok(d)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grid_values_are_the_ones_written() {
        let p = parse_param("initial.soc=0.5..0.7:3").unwrap();
        assert_eq!(p.values, vec![0.5, 0.6, 0.7]);
        assert_eq!(format!("{}", p.values[1]), "0.6");
        let p = parse_param("plant.vehicle.mass_kg=1000..2000:3").unwrap();
        assert_eq!(p.values, vec![1000.0, 1500.0, 2000.0]);
        assert_eq!(round_sig(1e-7 * 3.0), 3e-7);
        assert!(parse_param("initial.soc=0.5..0.7").is_err());
    }
}
