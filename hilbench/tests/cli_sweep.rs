//! `hilbench sweep` and `sweep merge` as a batch scheduler runs them: shards as separate
//! processes joined into the table one process writes, a merge that refuses what it cannot join,
//! rows judged as `hilbench run` judges, a grid that is bounded, streamed and stopped promptly,
//! and progress on and off a terminal (docs/sweeps.md).

#![allow(clippy::unwrap_used)] // test code: a failed unwrap is a failed test

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn hilbench(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_hilbench")).args(args).current_dir(root()).output().unwrap()
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("hilbench-sweep-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

fn json(p: &Path) -> serde_json::Value {
    serde_json::from_str(&read(p)).unwrap()
}

/// A short braking scenario whose 30 km/h points brake over more than 12 m and fail, while its
/// 20 and 25 km/h points pass.
fn braking(dir: &Path) -> String {
    let p = dir.join("braking.toml");
    std::fs::write(
        &p,
        "[driver]\nbraking = { initial_speed_kph = 30, z = 0.3, cruise_s = 0.2 }\n\
         [[expect]]\nname = \"short stop\"\nmetric = \"distance_m\"\nmax = 12\n",
    )
    .unwrap();
    p.display().to_string()
}

/// A scenario whose points take a few milliseconds: for grids of many points.
fn tiny(dir: &Path) -> String {
    let p = dir.join("tiny.toml");
    std::fs::write(
        &p,
        "[driver]\nbraking = { initial_speed_kph = 20, z = 0.3, cruise_s = 0.02 }\n[run]\nduration_s = 0.05\n",
    )
    .unwrap();
    p.display().to_string()
}

const GRID: [&str; 4] = ["--param", "driver.braking.initial_speed_kph=20..30:3", "--param", "initial.soc=0.5..0.7:2"];

fn sweep_args<'a>(scenario: &'a str, out: &'a Path, extra: &[&'a str]) -> Vec<&'a str> {
    let mut a = vec!["sweep", scenario, "--out", out.to_str().unwrap()];
    a.extend(GRID);
    a.extend(extra);
    a
}

/// A running hilbench whose stderr lines arrive on a channel.
struct Running {
    child: Child,
    lines: mpsc::Receiver<String>,
    seen: Vec<String>,
}

impl Running {
    fn start(args: &[&str]) -> Self {
        let mut child = Command::new(env!("CARGO_BIN_EXE_hilbench"))
            .args(args)
            .current_dir(root())
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let (tx, lines) = mpsc::channel();
        let err = child.stderr.take().unwrap();
        std::thread::spawn(move || {
            for l in BufReader::new(err).lines().map_while(Result::ok) {
                let _ = tx.send(l);
            }
        });
        Running { child, lines, seen: Vec::new() }
    }

    /// Waits for a stderr line with `what` (an event, with a deadline no loaded machine misses).
    fn wait_for(&mut self, what: &str) -> String {
        let deadline = Instant::now() + Duration::from_secs(120);
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            match self.lines.recv_timeout(left) {
                Ok(l) => {
                    self.seen.push(l.clone());
                    if l.contains(what) {
                        return l;
                    }
                }
                Err(e) => panic!("no line with {what:?} ({e}); stderr so far:\n{}", self.seen.join("\n")),
            }
        }
    }

    fn signal(&self, sig: &str) {
        let ok = Command::new("kill").args([sig, &self.child.id().to_string()]).status().unwrap().success();
        assert!(ok, "kill {sig}");
    }

    /// Waits for the exit (deadline as above) and returns its code and the stderr lines after.
    fn wait(self) -> (Option<i32>, Vec<String>) {
        self.wait_at_most(Duration::from_secs(120))
    }

    fn wait_at_most(mut self, limit: Duration) -> (Option<i32>, Vec<String>) {
        let deadline = Instant::now() + limit;
        let mut after = Vec::new();
        loop {
            match self.lines.recv_timeout(deadline.saturating_duration_since(Instant::now())) {
                Ok(l) => after.push(l),
                Err(mpsc::RecvTimeoutError::Disconnected) => break,
                Err(mpsc::RecvTimeoutError::Timeout) => {
                    panic!("did not exit within {limit:?}; stderr after the wait:\n{}", after.join("\n"))
                }
            }
        }
        (self.child.wait().unwrap().code(), after)
    }
}

/// A test that fails leaves no sweep running.
impl Drop for Running {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// Runs hilbench to its exit, which must come within `limit` (a sweep that should have been
/// refused at once would otherwise run on).
fn hilbench_within(args: &[&str], limit: Duration) -> (Option<i32>, String) {
    let (code, lines) = Running::start(args).wait_at_most(limit);
    (code, lines.join("\n"))
}

#[test]
fn shards_run_as_separate_processes_merge_into_the_table_one_process_writes() {
    let d = tmp("shards");
    let s = braking(&d);
    let one = d.join("one");
    let o = hilbench(&sweep_args(&s, &one, &["--jobs", "2"]));
    assert_eq!(o.status.code(), Some(1), "the 30 km/h points fail: {}", stderr(&o));
    // Three shards at once, each its own process, as three array tasks or matrix jobs would run.
    let dirs: Vec<PathBuf> = (0..3).map(|i| d.join(format!("shard-{i}"))).collect();
    let shards: Vec<String> = (0..3).map(|i| format!("{i}/3")).collect();
    let running: Vec<Child> = (0..3)
        .map(|i| {
            Command::new(env!("CARGO_BIN_EXE_hilbench"))
                .args(sweep_args(&s, &dirs[i], &["--shard", &shards[i], "--jobs", "1"]))
                .current_dir(root())
                .stderr(Stdio::null())
                .stdout(Stdio::null())
                .spawn()
                .unwrap()
        })
        .collect();
    for mut c in running {
        assert!(matches!(c.wait().unwrap().code(), Some(0 | 1)));
    }
    let merged = d.join("merged");
    let mut merge = vec!["sweep", "merge"];
    merge.extend(dirs.iter().map(|p| p.to_str().unwrap()));
    merge.extend(["--out", merged.to_str().unwrap()]);
    let o = hilbench(&merge);
    assert_eq!(o.status.code(), Some(1), "the merge exits as the sweep did: {}", stderr(&o));
    for f in ["results.csv", "results.json"] {
        assert_eq!(read(&one.join(f)), read(&merged.join(f)), "{f} differs");
    }
    let csv = read(&one.join("results.csv"));
    assert_eq!(csv.lines().count(), 7, "a header and six points:\n{csv}");
    let g = json(&merged.join("grid.json"));
    assert_eq!(
        (g["state"].as_str(), g["shard"].is_null(), g["counts"]["rows"].as_u64()),
        (Some("finished"), true, Some(6))
    );
    // A shard run again gives the same files (outputs are idempotent), and merges the same.
    let before = read(&dirs[1].join("results.json"));
    let o = hilbench(&sweep_args(&s, &dirs[1], &["--shard", "1/3"]));
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("removed the previous sweep's"), "{}", stderr(&o));
    assert_eq!(before, read(&dirs[1].join("results.json")));
    assert_eq!(hilbench(&merge).status.code(), Some(1));
    assert_eq!(read(&one.join("results.csv")), read(&merged.join("results.csv")));
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn merge_refuses_a_missing_a_repeated_a_foreign_and_a_cut_shard_and_names_them() {
    let d = tmp("merge-refuses");
    let s = braking(&d);
    let dirs: Vec<PathBuf> = (0..3).map(|i| d.join(format!("shard-{i}"))).collect();
    for (i, dir) in dirs.iter().enumerate() {
        let shard = format!("{i}/3");
        assert!(matches!(hilbench(&sweep_args(&s, dir, &["--shard", &shard])).status.code(), Some(0 | 1)));
    }
    let out = d.join("merged");
    let merge = |ds: &[&Path]| {
        let mut a = vec!["sweep", "merge"];
        a.extend(ds.iter().map(|p| p.to_str().unwrap()));
        a.extend(["--out", out.to_str().unwrap()]);
        let o = hilbench(&a);
        assert!(!out.join("results.csv").exists(), "a refused merge writes no table");
        o
    };
    let (s0, s1, s2) = (dirs[0].as_path(), dirs[1].as_path(), dirs[2].as_path());
    let o = merge(&[s0, s2]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("shard 1/3 is missing (no folder given holds it): points 1, 4 (2 points)"),
        "{}",
        stderr(&o)
    );
    let o = merge(&[s0, s1, s1, s2]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("shard 1/3 is given 2 times"), "{}", stderr(&o));
    // A shard of another grid (another range) is not joined.
    let other = d.join("other");
    let mut a = vec!["sweep", &s, "--out", other.to_str().unwrap(), "--shard", "1/3"];
    a.extend(["--param", "driver.braking.initial_speed_kph=20..31:3", "--param", "initial.soc=0.5..0.7:2"]);
    assert!(matches!(hilbench(&a).status.code(), Some(0 | 1)));
    let o = merge(&[s0, &other, s2]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("not a shard of the grid of") && stderr(&o).contains("parameters differ"),
        "{}",
        stderr(&o)
    );
    // A table with a row cut out (a shard that lost a row) is named, with its point.
    let cut = d.join("cut");
    std::fs::create_dir_all(&cut).unwrap();
    for f in ["grid.json", "results.csv", "results.json"] {
        let text = read(&s1.join(f));
        let kept: Vec<&str> = match f {
            "results.csv" => text.lines().filter(|l| !l.starts_with("4,")).collect(),
            "results.json" => text.lines().filter(|l| !l.contains("{\"index\":4,")).collect(),
            _ => text.lines().collect(),
        };
        // The row before the cut one loses its separating comma as the file would have it.
        let mut t = kept.join("\n").replace("},\n  ]", "}\n  ]");
        t.push('\n');
        std::fs::write(cut.join(f), t).unwrap();
    }
    let o = merge(&[s0, &cut, s2]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("shard 1/3: 1 point missing from its table: 4"), "{}", stderr(&o));
    // Merging into one of its shards would overwrite it.
    let mut a = vec!["sweep", "merge", s0.to_str().unwrap(), s1.to_str().unwrap(), s2.to_str().unwrap()];
    a.extend(["--out", s0.to_str().unwrap()]);
    assert!(stderr(&hilbench(&a)).contains("is one of the shards it joins"));
    a[6] = out.to_str().unwrap();
    assert_eq!(hilbench(&a).status.code(), Some(1), "with every shard once, it merges");
    assert!(out.join("results.csv").exists());
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_killed_or_interrupted_shard_is_not_merged_and_a_busy_folder_is_refused() {
    let d = tmp("killed");
    let s = tiny(&d);
    let big = ["--param", "initial.soc=0.5..0.9:1000", "--param", "driver.braking.z=0.1..0.5:1000"];
    let dirs: Vec<PathBuf> = (0..2).map(|i| d.join(format!("shard-{i}"))).collect();
    let start = |dir: &Path, shard: &str| {
        let mut a = vec!["sweep", &s, "--out", dir.to_str().unwrap(), "--shard", shard, "--max-points", "1000000"];
        a.extend(big);
        a.extend(["--jobs", "1", "--points", "none"]);
        let a: Vec<String> = a.iter().map(|s| s.to_string()).collect();
        Running::start(&a.iter().map(String::as_str).collect::<Vec<_>>())
    };
    let mut r0 = start(&dirs[0], "0/2");
    r0.wait_for("hilbench: sweep of");
    // A second sweep into the same folder is refused while the first holds it.
    let mut a = vec!["sweep", &s, "--param", "initial.soc=0.5..0.9:2", "--out", dirs[0].to_str().unwrap()];
    a.extend(["--points", "none"]);
    let o = hilbench(&a);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("another hilbench sweep is using this folder"), "{}", stderr(&o));
    let mut r1 = start(&dirs[1], "1/2");
    r1.wait_for("hilbench: sweep of");
    r0.signal("-KILL");
    let _ = r0.wait();
    let merged = d.join("m");
    let merge = || {
        let mut a = vec!["sweep", "merge", dirs[0].to_str().unwrap(), dirs[1].to_str().unwrap()];
        a.extend(["--out", merged.to_str().unwrap()]);
        hilbench(&a)
    };
    let o = merge();
    assert_eq!(o.status.code(), Some(2));
    let e = stderr(&o);
    assert!(e.contains("shard 0/2 did not finish (its grid.json says running and no sweep holds its folder"), "{e}");
    assert!(e.contains("shard 1/2 is still running"), "{e}");
    r1.signal("-TERM");
    assert_eq!(r1.wait().0, Some(2));
    let e = stderr(&merge());
    assert!(e.contains("shard 1/2 was stopped by signal 15 after"), "{e}");
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn each_row_is_judged_as_hilbench_run_judges_its_point() {
    let d = tmp("judged");
    let s = braking(&d);
    // One-point grids at the scenario's own speed (30 km/h: fails) and at 20 km/h (passes), each
    // against `hilbench run` of a file that says the same.
    for (speed, code) in [(30, 1), (20, 0)] {
        let file = d.join(format!("at{speed}.toml"));
        std::fs::write(
            &file,
            read(Path::new(&s)).replace("initial_speed_kph = 30", &format!("initial_speed_kph = {speed}")),
        )
        .unwrap();
        let run = d.join(format!("run{speed}"));
        let o = hilbench(&["run", file.to_str().unwrap(), "--out", run.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(code), "{}", stderr(&o));
        let out = d.join(format!("sweep{speed}"));
        let param = format!("driver.braking.initial_speed_kph={speed}..{speed}:1");
        let o = hilbench(&["sweep", &s, "--param", &param, "--out", out.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(code), "{}", stderr(&o));
        let summary = json(&run.join("summary.json"));
        let row = &json(&out.join("results.json"))["rows"][0];
        assert_eq!(row["passed"], summary["passed"]);
        assert_eq!(row["status"], summary["status"]);
        let failed: Vec<&serde_json::Value> = summary["expectations"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|e| e["pass"] == false)
            .map(|e| &e["name"])
            .collect();
        assert_eq!(row["failed_expectations"].as_array().unwrap().iter().collect::<Vec<_>>(), failed);
        assert_eq!(failed.is_empty(), code == 0);
        for (k, v) in row["metrics"].as_object().unwrap() {
            assert_eq!(v, &summary["metrics"][k], "{k}");
        }
        let csv = read(&out.join("results.csv"));
        let line = csv.lines().nth(1).unwrap();
        let expect = if code == 0 { "true,completed,," } else { "false,completed,short stop," };
        assert!(line.contains(&format!(",{speed}.0,{expect}")), "{csv}");
        assert!(
            csv.starts_with("index,driver.braking.initial_speed_kph,passed,status,failed_expectations,distance_m,")
        );
        // The failed point keeps the evidence `hilbench run` writes, frames.log included.
        if code == 1 {
            let point = out.join("point-00000");
            let kept = json(&point.join("summary.json"));
            assert_eq!((&kept["metrics"], &kept["expectations"]), (&summary["metrics"], &summary["expectations"]));
            let files: Vec<&str> = summary["files"].as_array().unwrap().iter().map(|f| f.as_str().unwrap()).collect();
            assert!(files.contains(&"frames.log"));
            for f in files {
                assert!(point.join(f).is_file(), "point folder lacks {f}");
            }
            assert_eq!(read(&point.join("frames.log")), read(&run.join("frames.log")), "the same run, the same frames");
        }
    }
    // --no-frames: the kept folder has no frames.log (and docs/sweeps.md says it is then partial).
    let out = d.join("noframes");
    let o =
        hilbench(&["sweep", &s, "--param", "initial.soc=0.5..0.5:1", "--no-frames", "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    assert!(out.join("point-00000/summary.json").exists() && !out.join("point-00000/frames.log").exists());
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_point_that_does_not_validate_gets_its_row_and_a_bad_corner_stops_the_sweep_before_it_runs() {
    let d = tmp("invalid");
    let s = braking(&d);
    // 400 and 700 Hz are not whole-millisecond steps; the corners (100, 1000 Hz) are.
    let out = d.join("rates");
    let o = hilbench(&[
        "sweep",
        &s,
        "--param",
        "run.rate_hz=100..1000:4",
        "--points",
        "none",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let rows = json(&out.join("results.json"))["rows"].clone();
    let status: Vec<&str> = rows.as_array().unwrap().iter().map(|r| r["status"].as_str().unwrap()).collect();
    assert_eq!(status, ["completed", "invalid", "invalid", "completed"]);
    assert!(rows[1]["reason"].as_str().unwrap().contains("run.rate_hz: expected 1000, 500"), "{rows}");
    assert!(stderr(&o).contains("point 1: invalid: grid point 1 (run.rate_hz = 400)"), "{}", stderr(&o));
    // A corner out of range: refused with the point, nothing run.
    let out = d.join("soc");
    let o = hilbench(&["sweep", &s, "--param", "initial.soc=0.5..1.5:3", "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("grid point 2 (initial.soc = 1.5)") && stderr(&o).contains("nothing was run"),
        "{}",
        stderr(&o)
    );
    assert!(!out.join("results.csv").exists());
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_grid_past_max_points_is_refused_at_once_unless_asked_for() {
    let d = tmp("bound");
    let s = tiny(&d);
    let out = d.join("o");
    let huge = ["--param", "initial.soc=0.5..0.9:10000", "--param", "driver.braking.z=0.1..0.5:10000"];
    let mut a = vec!["sweep", &s, "--out", out.to_str().unwrap()];
    a.extend(huge);
    a.extend(["--param", "driver.braking.initial_speed_kph=10..30:10000"]);
    let (code, e) = hilbench_within(&a, Duration::from_secs(60));
    assert_eq!(code, Some(2));
    assert!(
        e.contains("the grid has 1000000000000 points (10000 × 10000 × 10000), more than --max-points 100000"),
        "{e}"
    );
    let grid = ["--param", "initial.soc=0.5..0.9:3", "--param", "driver.braking.z=0.1..0.3:3"];
    let mut a = vec!["sweep", &s, "--out", out.to_str().unwrap(), "--points", "none", "--max-points", "8"];
    a.extend(grid);
    let (code, e) = hilbench_within(&a, Duration::from_secs(60));
    assert_eq!(code, Some(2));
    assert!(e.contains("pass --max-points 9 to run it"), "{e}");
    a[7] = "9";
    let o = hilbench(&a);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(stderr(&o).contains("over 9 points (3 × 3): 9 points on"), "{}", stderr(&o));
    let _ = std::fs::remove_dir_all(&d);
}

/// The VmHWM (peak resident set) of a running process, kB.
fn peak_rss_kb(pid: u32) -> u64 {
    let status = read(Path::new(&format!("/proc/{pid}/status")));
    let line = status.lines().find(|l| l.starts_with("VmHWM:")).unwrap();
    line.split_whitespace().nth(1).unwrap().parse().unwrap()
}

#[test]
fn a_million_point_grid_starts_at_once_in_bounded_memory_and_stops_promptly_on_sigterm() {
    let d = tmp("million");
    let s = tiny(&d);
    let out = d.join("o");
    let mut a = vec!["sweep", &s, "--out", out.to_str().unwrap(), "--max-points", "1000000", "--points", "none"];
    a.extend(["--param", "initial.soc=0.5..0.9:100", "--param", "driver.braking.z=0.1..0.5:100"]);
    a.extend(["--param", "driver.braking.initial_speed_kph=10..30:100", "--progress-every", "0.2"]);
    let mut r = Running::start(&a);
    r.wait_for("over 1000000 points (100 × 100 × 100): 1000000 points on");
    // Off a terminal, the periodic progress line.
    let line = r.wait_for("hilbench: sweep: ");
    assert!(line.contains(" of 1000000 points (") && line.contains("points/s"), "{line}");
    // The old sweep built every point first: 3.7 GB before the first ran.
    let peak_kb = peak_rss_kb(r.child.id());
    assert!(peak_kb < 200_000, "peak RSS {peak_kb} kB with points running");
    let t = Instant::now();
    r.signal("-TERM");
    let (code, after) = r.wait();
    let took = t.elapsed();
    assert_eq!(code, Some(2), "SIGTERM: the sweep did not complete");
    // One stop, not a line per point left (the old sweep printed 10⁶ of them over 57 s).
    assert!(after.len() < 10, "{} lines after SIGTERM:\n{}", after.len(), after.join("\n"));
    assert!(after.iter().any(|l| l.contains("stopped by signal 15 after")), "{}", after.join("\n"));
    assert!(took < Duration::from_secs(20), "took {took:?} to stop");
    eprintln!("stopped {took:?} after SIGTERM with a peak RSS of {peak_kb} kB");
    let g = json(&out.join("grid.json"));
    assert_eq!(g["state"], "interrupted");
    let rows = g["counts"]["rows"].as_u64().unwrap();
    assert!(rows > 0 && rows < 1_000_000);
    assert_eq!(
        read(&out.join("results.csv")).lines().count() as u64,
        rows + 1,
        "the table holds the points that finished"
    );
    let table = json(&out.join("results.json"));
    assert!(
        table["rows"].as_array().unwrap().iter().all(|r| r["status"] == "completed"),
        "an interrupted point has no row"
    );
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn jobs_past_the_cpus_are_clamped_and_do_not_abort_with_little_memory() {
    let d = tmp("jobs");
    let s = tiny(&d);
    let out = d.join("o");
    // 400 MB of address space: 1000 threads' stacks alone would need 2 GB (the old sweep started
    // one thread per job up to the points, and aborted).
    let cmd = format!(
        "ulimit -v 400000 && exec {} sweep {s} --param initial.soc=0.5..0.9:300 --jobs 1000 --points none --out {}",
        env!("CARGO_BIN_EXE_hilbench"),
        out.display()
    );
    let o = Command::new("sh").args(["-c", &cmd]).current_dir(root()).output().unwrap();
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(0), "{e}");
    assert!(e.contains("--jobs 1000: this process may use"), "{e}");
    assert!(!e.contains("could start only") && !e.contains("panicked"), "{e}");
    let cpus = std::thread::available_parallelism().unwrap().get();
    let threads = if cpus == 1 { "1 thread;".to_string() } else { format!("{cpus} threads;") };
    assert!(e.contains(&format!("300 points on {threads}")), "{e}");
    assert_eq!(read(&out.join("results.csv")).lines().count(), 301);
    let o =
        hilbench(&["sweep", &s, "--param", "initial.soc=0.5..0.9:2", "--jobs", "0", "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--jobs 0: expected at least 1"));
    let o = hilbench(&[
        "sweep",
        &s,
        "--param",
        "initial.soc=0.5..0.5:1",
        "--points",
        "none",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(stderr(&o).contains("over 1 point: 1 point on 1 thread;"), "{}", stderr(&o));
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn progress_shows_as_a_bar_on_a_terminal() {
    let d = tmp("tty");
    let s = tiny(&d);
    let out = d.join("o");
    // script(1) gives the sweep a pseudo-terminal for stderr.
    let cmd = format!(
        "{} sweep {s} --param initial.soc=0.5..0.9:40 --points none --out {}",
        env!("CARGO_BIN_EXE_hilbench"),
        out.display()
    );
    let o = Command::new("script").args(["-qec", &cmd, "/dev/null"]).current_dir(root()).output().unwrap();
    let text = String::from_utf8_lossy(&o.stdout);
    assert_eq!(o.status.code(), Some(0), "{text}");
    assert!(text.contains("\r[##############################] 40 of 40 points (100.0 %)"), "{text}");
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_previous_sweeps_table_and_point_folders_are_removed_first() {
    let d = tmp("previous");
    let s = braking(&d);
    let out = d.join("o");
    let o = hilbench(&[
        "sweep",
        &s,
        "--param",
        "initial.soc=0.5..0.7:2",
        "--points",
        "all",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(out.join("point-00001/frames.log").exists());
    std::fs::write(out.join("notes.txt"), "mine").unwrap();
    let o = hilbench(&[
        "sweep",
        &s,
        "--param",
        "driver.braking.z=0.2..0.2:1",
        "--points",
        "none",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(
        stderr(&o).contains("removed the previous sweep's results.csv, results.json, grid.json, 2 point folders from"),
        "{}",
        stderr(&o)
    );
    let mut left: Vec<String> =
        std::fs::read_dir(&out).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    left.sort();
    assert_eq!(left, [".sweep.lock", "grid.json", "notes.txt", "results.csv", "results.json"]);
    let _ = std::fs::remove_dir_all(&d);
}

/// The `run: |` script of the step named `name` in a workflow file, dedented.
fn workflow_step(yml: &str, name: &str) -> String {
    let lines: Vec<&str> = yml.lines().collect();
    let step = lines.iter().position(|l| l.trim_start().starts_with(&format!("- name: {name}"))).unwrap();
    let run = step + lines[step..].iter().position(|l| l.trim_start() == "run: |").unwrap();
    let indent = lines[run].len() - lines[run].trim_start().len();
    let body: Vec<&str> = lines[run + 1..]
        .iter()
        .take_while(|l| l.trim().is_empty() || l.len() - l.trim_start().len() > indent)
        .map(|l| l.trim_start())
        .collect();
    body.join("\n")
}

#[test]
fn the_ci_matrix_example_runs_its_shards_and_merges_them_into_the_one_process_table() {
    // examples/ci/github-sweep.yml's own shard and merge scripts, run here as the matrix would
    // (one process per matrix entry, the artifacts copied where download-artifact puts them).
    let d = tmp("ci-matrix");
    let yml = read(&root().join("examples/ci/github-sweep.yml"));
    let shards: u64 = yml.lines().find_map(|l| l.trim().strip_prefix("SHARDS: ")).unwrap().parse().unwrap();
    let matrix = yml.lines().find_map(|l| l.trim().strip_prefix("shard: [")).unwrap();
    let entries: Vec<u64> = matrix.split(']').next().unwrap().split(',').map(|s| s.trim().parse().unwrap()).collect();
    assert_eq!(entries, (0..shards).collect::<Vec<_>>(), "the matrix lists every shard of SHARDS once");
    let s = braking(&d);
    let sweep = format!("{s} {}", GRID.join(" "));
    std::fs::copy(env!("CARGO_BIN_EXE_hilbench"), d.join("hilbench")).unwrap();
    let bash = |script: &str, dir: &Path| {
        let o = Command::new("bash")
            .args(["-eo", "pipefail", "-c", script])
            .env("SHARDS", shards.to_string())
            .env("SWEEP", &sweep)
            .current_dir(dir)
            .output()
            .unwrap();
        assert!(o.status.success(), "{script}\n{}", stderr(&o));
    };
    let shard_script = workflow_step(&yml, "shard");
    assert!(shard_script.contains("--shard ${{ matrix.shard }}/$SHARDS"), "{shard_script}");
    std::fs::create_dir_all(d.join("merge/shards")).unwrap();
    for i in 0..shards {
        let job = d.join(format!("job-{i}"));
        std::fs::create_dir_all(&job).unwrap();
        std::fs::copy(d.join("hilbench"), job.join("hilbench")).unwrap();
        bash(&shard_script.replace("${{ matrix.shard }}", &i.to_string()), &job);
        let artifact = d.join(format!("merge/shards/shard-{i}"));
        assert!(
            Command::new("cp").arg("-r").arg(job.join(format!("shard-{i}"))).arg(&artifact).status().unwrap().success()
        );
    }
    std::fs::copy(d.join("hilbench"), d.join("merge/hilbench")).unwrap();
    // The merge exits 1 (some points failed a verdict) like the sweep: the step's last command.
    let merge_script = workflow_step(&yml, "merge");
    let o = Command::new("bash").args(["-c", &merge_script]).current_dir(d.join("merge")).output().unwrap();
    assert_eq!(o.status.code(), Some(1), "{merge_script}\n{}", stderr(&o));
    let one = d.join("one");
    assert_eq!(hilbench(&sweep_args(&s, &one, &[])).status.code(), Some(1));
    for f in ["results.csv", "results.json"] {
        assert_eq!(read(&one.join(f)), read(&d.join("merge/merged").join(f)), "{f}");
    }
    let _ = std::fs::remove_dir_all(&d);
}
