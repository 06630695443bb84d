//! Runs a [`Plan`]: worker threads take the share's points one at a time, run each as `hilbench
//! run` would, and hand back its row; this thread writes the rows in point order, shows progress
//! and watches for a signal.
//!
//! Memory is bounded whatever the grid: a point exists only while it runs, and a worker may not
//! take a point more than [`WINDOW`] ahead of the last row written, so the rows waiting for a slow
//! point to finish are at most that many. SIGINT or SIGTERM stops the sweep promptly: no new point
//! is taken, the points running end at their next step (the run loop watches the same flag), and
//! the table is closed with the rows that finished; `grid.json` then says `interrupted`.

use std::collections::BTreeMap;
use std::fs::{File, TryLockError};
use std::io::IsTerminal;
use std::path::Path;
use std::process::ExitCode;
use std::sync::mpsc::{self, RecvTimeoutError};
use std::sync::{Condvar, Mutex, PoisonError};
use std::time::{Duration, Instant};

use anyhow::{Context, bail};
use bench::plan::RunRequest;
use bench::run::StopFlag;
use bench::scenario::Scenario;

use super::KeepPoints;
use super::manifest::{Counts, Manifest, State};
use super::plan::{Plan, plural};
use super::progress::Progress;
use super::table::{COLUMNS, Row, TableWriter};
use crate::cmd::run as run_cmd;

/// How far ahead of the last row written a point may be taken.
const WINDOW: u64 = 256;

/// How often the writer looks at the stop flag while no row arrives.
const POLL: Duration = Duration::from_millis(50);

/// Problems (points that did not complete) printed at the end; the table has every one.
const SHOWN_PROBLEMS: usize = 10;

/// A point's row, rendered for the table.
struct Rendered {
    json: String,
    csv: String,
    status: String,
    passed: bool,
    /// Why it did not complete, for the console.
    problem: Option<String>,
}

/// Which points may be taken next.
struct Dispatch {
    next: u64,
    written: u64,
    stopped: bool,
}

/// Hands out the share's points in order, never more than [`WINDOW`] ahead of the table.
struct Dispatcher {
    state: Mutex<Dispatch>,
    moved: Condvar,
    points: u64,
}

impl Dispatcher {
    fn take(&self) -> Option<u64> {
        let mut d = self.state.lock().unwrap_or_else(PoisonError::into_inner);
        loop {
            if d.stopped || d.next >= self.points {
                return None;
            }
            if d.next < d.written + WINDOW {
                d.next += 1;
                return Some(d.next - 1);
            }
            d = self.moved.wait(d).unwrap_or_else(PoisonError::into_inner);
        }
    }

    fn update(&self, f: impl FnOnce(&mut Dispatch)) {
        f(&mut self.state.lock().unwrap_or_else(PoisonError::into_inner));
        self.moved.notify_all();
    }
}

/// Runs the sweep: exit 0 every point passed, 1 some failed a verdict, 2 some did not complete
/// (or SIGTERM), 130 SIGINT.
pub fn run(plan: &Plan) -> anyhow::Result<ExitCode> {
    let _lock = prepare_folder(&plan.out)?;
    let mut manifest = Manifest::new(plan.def.clone(), Some(plan.shard.into()), plan.shard_points);
    manifest.write(&plan.out)?;
    let share = if plan.shard.count > 1 { format!(", shard {}", plan.shard) } else { String::new() };
    let shape = if plan.names.len() > 1 { format!(" ({})", plan.grid.shape()) } else { String::new() };
    eprintln!(
        "hilbench: sweep of {} over {} {}{shape}{share}: {} {} on {} {}; table: {}",
        plan.shown,
        plan.grid.size(),
        plural(plan.grid.size(), "point", "points"),
        plan.shard_points,
        plural(plan.shard_points, "point", "points"),
        plan.jobs,
        plural(plan.jobs as u64, "thread", "threads"),
        plan.out.join("results.csv").display()
    );
    if let Some(n) = &plan.jobs_note {
        eprintln!("hilbench: {n}");
    }
    let stop = run_cmd::stop_on_signals();
    let started = Instant::now();
    let mut table = TableWriter::create(&plan.out, &plan.def)?;
    let (counts, problems) = schedule(plan, &stop, &mut table)?;
    let complete = counts.rows == plan.shard_points;
    table.finish()?;
    manifest.counts = counts;
    manifest.wall_s = started.elapsed().as_secs_f64();
    manifest.state = if complete { State::Finished } else { State::Interrupted };
    manifest.signal = stop.requested().filter(|_| !complete);
    manifest.write(&plan.out)?;
    for p in problems.iter().take(SHOWN_PROBLEMS) {
        eprintln!("hilbench: {p}");
    }
    if problems.len() > SHOWN_PROBLEMS {
        eprintln!("hilbench: … and {} more (the table's reason column has them all)", problems.len() - SHOWN_PROBLEMS);
    }
    println!(
        "{} {} run, {} passed, {} failed a verdict, {} could not complete; table: {}",
        counts.rows,
        plural(counts.rows, "point", "points"),
        counts.passed,
        counts.failed,
        counts.not_completed,
        plan.out.join("results.csv").display()
    );
    if let Some(sig) = manifest.signal {
        eprintln!(
            "hilbench: stopped by signal {sig} after {} of {} points: the table holds those that finished and grid.json says \"interrupted\"; run the same command again to complete it",
            counts.rows, plan.shard_points
        );
        return Ok(ExitCode::from(if sig == run_cmd::SIGINT { 130 } else { 2 }));
    }
    Ok(ExitCode::from(if counts.not_completed > 0 {
        2
    } else if counts.failed > 0 {
        1
    } else {
        0
    }))
}

/// Runs the share's points on the plan's threads and writes their rows in order.
fn schedule(plan: &Plan, stop: &StopFlag, table: &mut TableWriter) -> anyhow::Result<(Counts, Vec<String>)> {
    let dispatcher = Dispatcher {
        state: Mutex::new(Dispatch { next: 0, written: 0, stopped: false }),
        moved: Condvar::new(),
        points: plan.shard_points,
    };
    let tty = std::io::stderr().is_terminal();
    let mut progress = Progress::new(plan.shard_points, tty, plan.progress_every);
    let mut counts = Counts::default();
    let mut problems = Vec::new();
    let mut write_error = None;
    std::thread::scope(|s| {
        let (tx, rx) = mpsc::channel::<(u64, Option<Rendered>)>();
        let mut spawned = 0;
        for i in 0..plan.jobs {
            let tx = tx.clone();
            let dispatcher = &dispatcher;
            let worker = move || {
                while let Some(pos) = dispatcher.take() {
                    let index = plan.shard.point(pos);
                    let row = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| run_point(plan, index, stop)))
                        .unwrap_or_else(|_| {
                            Some(failed_to_run(plan, index, "error", "the bench panicked on this point"))
                        });
                    if tx.send((pos, row)).is_err() {
                        break;
                    }
                }
            };
            match std::thread::Builder::new().name(format!("sweep-{i}")).spawn_scoped(s, worker) {
                Ok(_) => spawned += 1,
                Err(e) => {
                    eprintln!("hilbench: could start only {spawned} of {} threads ({e}); running on those", plan.jobs);
                    break;
                }
            }
        }
        drop(tx);
        if spawned == 0 {
            dispatcher.update(|d| d.stopped = true);
            write_error = Some(anyhow::anyhow!("could not start a thread to run the points on"));
            return;
        }
        let mut pending: BTreeMap<u64, Option<Rendered>> = BTreeMap::new();
        let mut next_write = 0;
        loop {
            match rx.recv_timeout(progress.next_in().min(POLL)) {
                Ok((pos, row)) => {
                    pending.insert(pos, row);
                    while let Some(row) = pending.remove(&next_write) {
                        next_write += 1;
                        let Some(r) = row else { continue };
                        if write_error.is_none() {
                            match table.push(&r.json, &r.csv) {
                                Ok(()) => {
                                    counts.add(&r.status, r.passed);
                                    problems.extend(r.problem);
                                }
                                Err(e) => write_error = Some(e),
                            }
                        }
                    }
                    dispatcher.update(|d| {
                        d.written = next_write;
                        d.stopped |= write_error.is_some();
                    });
                }
                Err(RecvTimeoutError::Timeout) => {}
                Err(RecvTimeoutError::Disconnected) => break,
            }
            if stop.requested().is_some() {
                dispatcher.update(|d| d.stopped = true);
            }
            progress.tick(&counts);
        }
    });
    progress.finish(&counts);
    match write_error {
        Some(e) => Err(e),
        None => Ok((counts, problems)),
    }
}

/// Runs one point as `hilbench run` would and renders its row; None if a signal stopped it (it is
/// then not in the table, and running the sweep again runs it).
fn run_point(plan: &Plan, index: u64, stop: &StopFlag) -> Option<Rendered> {
    let scn = match plan.scenario(index) {
        Ok((_, scn)) => scn,
        Err(e) => return Some(failed_to_run(plan, index, "invalid", &e)),
    };
    let outcome = match plan.keep {
        KeepPoints::All => run_cmd::execute_request(&plan.request(index, true), &scn, None, true, stop),
        keep => run_cmd::execute_request(&plan.request(index, false), &scn, None, true, stop).and_then(|d| {
            if keep == KeepPoints::Failed && !d.passed() && stop.requested().is_none() {
                keep_evidence(&plan.request(index, true), &scn, stop, &d)
            } else {
                Ok(d)
            }
        }),
    };
    let d = match outcome {
        Ok(d) if d.summary.status == "interrupted" => return None,
        Err(_) if stop.requested().is_some() => return None,
        Err(e) => return Some(failed_to_run(plan, index, "error", &e.to_string())),
        Ok(d) => d,
    };
    let completed = d.summary.status == "completed";
    let failed: Vec<String> = if completed {
        d.summary.expectations.iter().filter(|o| !o.pass).map(|o| o.name.clone()).collect()
    } else {
        Vec::new() // not judged
    };
    let values = plan.grid.values(index);
    let row = Row {
        index,
        params: (&plan.names, &values),
        status: &d.summary.status,
        passed: d.passed(),
        failed_expectations: failed,
        metrics: COLUMNS.map(|c| d.metrics.get(c)),
        reason: d.summary.reason.clone().filter(|_| !completed),
    };
    let problem = (!completed).then(|| {
        format!("point {index}: did not complete ({}): {}", d.summary.status, d.summary.reason.as_deref().unwrap_or(""))
    });
    Some(Rendered {
        json: row.json_line(),
        csv: row.csv_line(),
        status: d.summary.status.clone(),
        passed: d.passed(),
        problem,
    })
}

/// The row of a point that did not run: `invalid` (its scenario) or `error` (it could not start).
fn failed_to_run(plan: &Plan, index: u64, status: &str, why: &str) -> Rendered {
    let values = plan.grid.values(index);
    let row = Row {
        index,
        params: (&plan.names, &values),
        status,
        passed: false,
        failed_expectations: Vec::new(),
        metrics: [None; COLUMNS.len()],
        reason: Some(why.to_string()),
    };
    Rendered {
        json: row.json_line(),
        csv: row.csv_line(),
        status: status.to_string(),
        passed: false,
        problem: Some(format!("point {index}: {status}: {why}")),
    }
}

/// Re-runs a point that failed, this time recording its evidence; lockstep runs are deterministic,
/// so the recorded run must reach the same outcome (if it does not, that is a bench bug, said so).
fn keep_evidence(
    request: &RunRequest,
    scn: &Scenario,
    stop: &StopFlag,
    first: &run_cmd::Done,
) -> Result<run_cmd::Done, bench::BenchError> {
    let d = run_cmd::execute_request(request, scn, None, true, stop)?;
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

/// Files a sweep leaves in its folder (a new sweep removes them first).
const OURS: &[&str] = &["results.csv", "results.json", "grid.json", "results.csv.partial", "results.json.partial"];

/// Creates and locks the output folder, and removes what a previous sweep left in it (its table,
/// `grid.json` and `point-N` folders), saying so: one folder holds one sweep.
pub fn prepare_folder(out: &Path) -> anyhow::Result<File> {
    std::fs::create_dir_all(out).with_context(|| format!("{}: cannot create the output folder", out.display()))?;
    let lock = lock_folder(out)?;
    let mut removed = Vec::new();
    for name in OURS {
        let p = out.join(name);
        if p.exists() {
            std::fs::remove_file(&p).with_context(|| format!("{}: cannot remove the previous sweep's", p.display()))?;
            removed.push(name.to_string());
        }
    }
    let mut points = 0;
    for e in std::fs::read_dir(out).with_context(|| format!("{}", out.display()))? {
        let e = e?;
        let name = e.file_name().to_string_lossy().into_owned();
        if e.file_type()?.is_dir()
            && name.strip_prefix("point-").is_some_and(|n| !n.is_empty() && n.bytes().all(|b| b.is_ascii_digit()))
        {
            std::fs::remove_dir_all(e.path()).with_context(|| format!("{}: cannot remove", e.path().display()))?;
            points += 1;
        }
    }
    if points > 0 {
        removed.push(format!("{points} point {}", plural(points, "folder", "folders")));
    }
    if !removed.is_empty() {
        eprintln!("hilbench: removed the previous sweep's {} from {}", removed.join(", "), out.display());
    }
    Ok(lock)
}

/// Takes `DIR/.sweep.lock`, or says who holds it.
pub fn lock_folder(dir: &Path) -> anyhow::Result<File> {
    let p = dir.join(".sweep.lock");
    let f = File::options()
        .create(true)
        .truncate(false)
        .write(true)
        .open(&p)
        .with_context(|| format!("{}", p.display()))?;
    match f.try_lock() {
        Ok(()) => Ok(f),
        Err(TryLockError::WouldBlock) => bail!(
            "{}: another hilbench sweep is using this folder (it holds {}); wait for it, or choose another --out",
            dir.display(),
            p.display()
        ),
        Err(TryLockError::Error(e)) => Err(e).with_context(|| format!("{}: cannot lock", p.display())),
    }
}
