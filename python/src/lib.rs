//! `regen_hil._native`: the bench's Rust core as a Python module. The Python package
//! (`regen_hil/__init__.py`) wraps it in the API users see; this module keeps to what must be
//! native: loading scenarios (the same loader and messages as the CLI), planning and running a
//! run through the one executor `hilbench run` uses, and a stepper.
//!
//! Why a thread: a [`Bench`] runs its scenario on a thread of its own, started from the plan
//! (the port, the board's session and the evidence are opened there, as `hilbench run` opens
//! them), and Python talks to it through [`Shared`]: a gate, a mailbox of commands and a copy of
//! the latest step. In lockstep the run waits at the gate between chunks (`step(n)` opens it
//! for `n` steps), so stepping from Python changes nothing in what the run computes. In real
//! time the run never waits on Python: it only ever *tries* the lock (a step that finds it taken
//! publishes nothing and leaves the mailbox for the next), never takes the GIL, and Python waits
//! on a condition variable for steps to pass.

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::Duration;

use bench::exec::{Hooks, execute};
use bench::plan::{BusChoice, Mode, RunPlan, RunRequest};
use bench::record::{Column, StepRecord};
use bench::run::{Command, Health, Observer, StopFlag};
use bench::scenario::{Injected, StrategyName, TriggerWatch};
use numpy::IntoPyArray;
use pyo3::create_exception;
use pyo3::exceptions::PyException;
use pyo3::prelude::*;
use pyo3::types::PyDict;

create_exception!(_native, Error, PyException, "Everything the bench raises.");
create_exception!(
    _native,
    ScenarioError,
    Error,
    "A scenario, an injection or a trigger that does not load: every problem with its line and field."
);
create_exception!(_native, RunError, Error, "A run that could not be planned or started (exit 2 on the command line).");

fn scenario_err(e: bench::scenario::ScenarioError) -> PyErr {
    ScenarioError::new_err(e.to_string())
}

fn run_err(e: impl std::fmt::Display) -> PyErr {
    RunError::new_err(e.to_string())
}

/// A validated scenario.
#[pyclass(frozen, module = "regen_hil._native")]
struct Scenario {
    inner: bench::scenario::Scenario,
}

#[pymethods]
impl Scenario {
    /// Reads and validates a scenario file.
    #[staticmethod]
    fn load(path: PathBuf) -> PyResult<Self> {
        bench::scenario::Scenario::load(&path).map(|inner| Self { inner }).map_err(scenario_err)
    }

    /// Validates scenario text; `file` names it in errors, `dir` resolves its relative paths.
    #[staticmethod]
    #[pyo3(signature = (text, file = "scenario.toml", dir = PathBuf::from(".")))]
    fn parse(text: &str, file: &str, dir: PathBuf) -> PyResult<Self> {
        bench::scenario::Scenario::parse(text, file, &dir).map(|inner| Self { inner }).map_err(scenario_err)
    }

    /// What `hilbench run ARG` runs: the file `arg` if it exists, else the shipped scenario of
    /// that name (`ece15`).
    #[staticmethod]
    fn resolve(arg: PathBuf) -> PyResult<Self> {
        bench::scenario::shipped::resolve(&arg).map(|inner| Self { inner }).map_err(scenario_err)
    }

    /// The scenario's name (its output folder's).
    #[getter]
    fn name(&self) -> String {
        self.inner.name.clone()
    }

    /// Its description.
    #[getter]
    fn description(&self) -> String {
        self.inner.description.clone()
    }

    /// The file it came from.
    #[getter]
    fn file(&self) -> String {
        self.inner.file.clone()
    }

    /// Its seed.
    #[getter]
    fn seed(&self) -> u64 {
        self.inner.seed
    }

    /// How long it runs, simulated s.
    #[getter]
    fn duration_s(&self) -> f64 {
        self.inner.duration_s()
    }

    /// Its loop rate, Hz.
    #[getter]
    fn rate_hz(&self) -> f64 {
        self.inner.run.rate_hz
    }

    fn __repr__(&self) -> String {
        format!("Scenario({:?}, {:.1} s, from {:?})", self.inner.name, self.inner.duration_s(), self.inner.file)
    }
}

/// The names of the shipped scenarios.
#[pyfunction]
fn shipped_scenarios() -> Vec<&'static str> {
    bench::scenario::shipped::names().collect()
}

/// The plant's timeout on EcuFast, ms: how long after the last valid command it takes its safe
/// state (docs/board-contract.md).
#[pyfunction]
fn command_timeout_ms() -> f64 {
    bench::run::command_timeout_ms()
}

/// The signals' names, in `signals.csv`'s column order.
#[pyfunction]
fn columns() -> Vec<&'static str> {
    Column::ALL.iter().map(|c| c.name()).collect()
}

/// What a run is asked for, as `hilbench run`'s options say it.
#[derive(Clone, Debug, FromPyObject)]
struct Options {
    mode: String,
    bus: String,
    external: bool,
    strategy: Option<String>,
    rate_hz: Option<f64>,
    seed: Option<u64>,
    out: Option<PathBuf>,
    record: bool,
    frames: bool,
    bitrate_bps: Option<u32>,
    step_timeout_s: Option<f64>,
    log_epoch_s: Option<f64>,
}

/// The plan, with the defaults `hilbench run` gives: a virtual bus at its default bitrate, the
/// default step timeout, `out/NAME` when recording without `out`.
fn plan(scn: &bench::scenario::Scenario, o: &Options) -> PyResult<RunPlan> {
    let mode: Mode = o.mode.parse().map_err(|e: String| RunError::new_err(format!("mode: {e}")))?;
    let bus: BusChoice = o.bus.parse().map_err(|e: String| RunError::new_err(format!("bus: {e}")))?;
    let strategy = match &o.strategy {
        None => None,
        Some(s) => Some(s.parse::<StrategyName>().map_err(|e| RunError::new_err(format!("strategy: {e}")))?),
    };
    let virtual_bus = bus == BusChoice::Virtual;
    let req = RunRequest {
        mode: Some(mode),
        bus: Some(bus),
        external: o.external,
        strategy,
        rate_hz: o.rate_hz,
        seed: o.seed,
        out: o.out.clone().or_else(|| o.record.then(|| PathBuf::from("out").join(&scn.name))),
        record: o.record,
        no_frames: !o.frames,
        bitrate_bps: o.bitrate_bps.or(virtual_bus.then_some(bench::plan::DEFAULT_BITRATE_BPS)),
        step_timeout_s: Some(o.step_timeout_s.unwrap_or(bench::plan::DEFAULT_STEP_TIMEOUT.as_secs_f64())),
        log_epoch_s: o.log_epoch_s,
    };
    RunPlan::new(scn.clone(), &req).map_err(run_err)
}

/// `signals.csv`'s rows, kept in memory column by column.
struct Columns {
    every: u64,
    cols: Vec<Vec<f64>>,
}

impl Columns {
    fn new(rate_hz: f64, steps: u64) -> Self {
        // The evidence's own sampling (bench::exec: every 10 ms).
        let every = ((0.01 * rate_hz).round() as u64).max(1);
        let rows = usize::try_from(steps / every + 1).unwrap_or(0).min(1 << 24);
        Self { every, cols: Column::ALL.iter().map(|_| Vec::with_capacity(rows)).collect() }
    }

    fn push(&mut self, r: &StepRecord) {
        if r.k.is_multiple_of(self.every) {
            for (col, c) in self.cols.iter_mut().zip(Column::ALL) {
                col.push(c.value(r));
            }
        }
    }
}

impl Observer for Columns {
    fn on_step(&mut self, r: &StepRecord) -> Result<(), bench::BenchError> {
        self.push(r);
        Ok(())
    }
}

/// What a finished run left: the summary (as `summary.json` has it), the exit code, the
/// evidence folder and the signals.
#[pyclass(module = "regen_hil._native")]
struct Done {
    #[pyo3(get)]
    summary_json: String,
    #[pyo3(get)]
    code: u8,
    #[pyo3(get)]
    out: Option<PathBuf>,
    #[pyo3(get)]
    write_error: Option<String>,
    cols: Option<Vec<Vec<f64>>>,
    arrays: Option<Py<PyDict>>,
}

#[pymethods]
impl Done {
    /// The signals as numpy arrays by column name (each column moved into its array once, not
    /// copied row by row; later calls return the same arrays).
    fn signals(&mut self, py: Python<'_>) -> PyResult<Py<PyDict>> {
        if let Some(d) = &self.arrays {
            return Ok(d.clone_ref(py));
        }
        let d = PyDict::new(py);
        for (c, col) in Column::ALL.iter().zip(self.cols.take().unwrap_or_default()) {
            d.set_item(c.name(), col.into_pyarray(py))?;
        }
        let d = d.unbind();
        self.arrays = Some(d.clone_ref(py));
        Ok(d)
    }
}

fn summary_json(s: &bench::evidence::Summary) -> String {
    serde_json::to_string(s).unwrap_or_else(|e| format!("{{\"error\": \"summary not serialisable: {e}\"}}"))
}

fn done_of(d: bench::exec::Done, cols: Vec<Vec<f64>>) -> Done {
    Done {
        summary_json: summary_json(&d.summary),
        code: d.code,
        out: d.out,
        write_error: d.write_error.map(|e| e.to_string()),
        cols: Some(cols),
        arrays: None,
    }
}

/// Runs a scenario to its end, as `hilbench run` does (the same plan, executor and evidence),
/// without holding the GIL.
#[pyfunction]
fn run(py: Python<'_>, scenario: &Scenario, options: Options) -> PyResult<Done> {
    let plan = plan(&scenario.inner, &options)?;
    let steps = (plan.scenario.duration_s() * plan.rate_hz).round() as u64;
    py.detach(move || {
        let mut cols = Columns::new(plan.rate_hz, steps);
        let hooks = Hooks { observer: Some(&mut cols), ..Hooks::default() };
        let done = execute(&plan, hooks, &StopFlag::default());
        done.map(|d| done_of(d, cols.cols))
    })
    .map_err(run_err)
}

/// What Python and the run's thread share.
struct Shared {
    gate: Mutex<Gate>,
    cv: Condvar,
    /// Steps completed.
    steps_done: AtomicU64,
    /// Lockstep: steps the run may take before it waits again. Python sets it (holding the
    /// gate's lock) only while it is 0; the run counts it down, or sets it to 0 when a trigger
    /// fires.
    budget: AtomicU64,
    /// Lockstep: chunks the run has ended (Python waits for this to move).
    chunks: AtomicU64,
    /// Lockstep: the gate holds something for the run (commands, a trigger, a release): the run
    /// looks at it before its next step. Set and cleared holding the lock.
    attention: AtomicBool,
    lockstep: bool,
    steps_total: u64,
    stop: StopFlag,
}

/// The latest step and the link's counters, as the run last published them.
#[derive(Clone, Copy)]
struct Latest {
    row: [f64; Column::COUNT],
    health: Option<Health>,
}

#[derive(Default)]
struct Gate {
    /// Lockstep: the run waits no more (finish).
    released: bool,
    /// The run reached its first step (or ended before it).
    started: bool,
    commands: Vec<Command>,
    latest: Option<Latest>,
    /// `run_until`'s trigger, and whether it fired.
    until: Option<TriggerWatch>,
    until_fired: bool,
    finished: Option<Result<Done, String>>,
    /// The run has ended (`finished` may have been taken since).
    ended: bool,
}

impl Shared {
    fn lock(&self) -> MutexGuard<'_, Gate> {
        // A panic on the run's thread with the lock held leaves the data as it was: still usable.
        self.gate.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
    }

    fn wait<'a>(&self, g: MutexGuard<'a, Gate>, timeout: Duration) -> MutexGuard<'a, Gate> {
        match self.cv.wait_timeout(g, timeout) {
            Ok((g, _)) => g,
            Err(p) => p.into_inner().0,
        }
    }
}

/// How long a waiting side yields its core before it sleeps on the condition variable: a chunk
/// of 100 lockstep steps takes about 0.1 ms, and a sleep and wake-up costs tens of µs each way
/// (BENCHMARKS.md, "Python package").
const SPIN: Duration = Duration::from_micros(500);

/// Yields until `ready` or `SPIN` has passed; whether it became ready.
fn spin(ready: impl Fn() -> bool) -> bool {
    let t0 = std::time::Instant::now();
    while t0.elapsed() < SPIN {
        if ready() {
            return true;
        }
        std::thread::yield_now();
    }
    ready()
}

/// The run thread's side: an observer that waits at the gate (lockstep), takes commands and
/// publishes steps.
struct Link {
    shared: Arc<Shared>,
    cols: Columns,
    dt_us: u64,
    health: Option<Health>,
    started: bool,
    /// Lockstep: a `run_until` trigger is being watched.
    watching: bool,
    /// Lockstep: finish() opened the gate for the rest of the run.
    released: bool,
}

impl Link {
    fn publish(&self, g: &mut Gate, r: &StepRecord) {
        let mut row = [0.0; Column::COUNT];
        for (v, c) in row.iter_mut().zip(Column::ALL) {
            *v = c.value(r);
        }
        g.latest = Some(Latest { row, health: self.health });
    }

    /// Judges the `run_until` trigger on `r`; true when it fired.
    fn until(&self, g: &mut Gate, r: &StepRecord) -> bool {
        let fired = g.until.as_mut().is_some_and(|w| w.fires(r, (r.k + 1) * self.dt_us));
        if fired {
            g.until = None;
            g.until_fired = true;
        }
        fired
    }

    fn look(&mut self, out: &mut Vec<Command>) {
        let sh = &self.shared;
        let mut g = sh.lock();
        if !self.started {
            self.started = true;
            g.started = true;
            sh.cv.notify_all();
        }
        out.append(&mut g.commands);
        self.watching = g.until.is_some();
        self.released = g.released;
        sh.attention.store(false, Ordering::Release);
    }
}

impl Observer for Link {
    fn wants_commands(&self) -> bool {
        true
    }

    fn commands(&mut self, _k: u64, out: &mut Vec<Command>) {
        let sh = self.shared.clone();
        if !sh.lockstep {
            // Real time: never wait; a mailbox found locked is read at the next step.
            if let Ok(mut g) = sh.gate.try_lock() {
                if !g.started {
                    g.started = true;
                    sh.cv.notify_all();
                }
                out.append(&mut g.commands);
            }
            return;
        }
        if !self.started || sh.attention.load(Ordering::Acquire) {
            self.look(out);
        }
        loop {
            if self.released || sh.stop.requested().is_some() {
                return;
            }
            let b = sh.budget.load(Ordering::Acquire);
            if b > 0 {
                sh.budget.store(b - 1, Ordering::Release);
                return;
            }
            // The chunk is over: wait for the next, yielding first, then asleep.
            let ready = || sh.budget.load(Ordering::Acquire) > 0 || sh.attention.load(Ordering::Acquire);
            if !spin(ready) {
                let mut g = sh.lock();
                while !ready() && !g.released && sh.stop.requested().is_none() {
                    g = sh.wait(g, Duration::from_millis(50));
                }
            }
            if sh.attention.load(Ordering::Acquire) {
                self.look(out);
            }
        }
    }

    fn on_step(&mut self, r: &StepRecord) -> Result<(), bench::BenchError> {
        self.cols.push(r);
        let sh = &self.shared;
        let done = r.k + 1;
        if sh.lockstep {
            let mut end_of_chunk = done == sh.steps_total || (!self.released && sh.budget.load(Ordering::Acquire) == 0);
            if self.watching || end_of_chunk {
                let mut g = sh.lock();
                if self.watching && self.until(&mut g, r) {
                    self.watching = false;
                    sh.budget.store(0, Ordering::Release);
                    end_of_chunk = true;
                }
                if end_of_chunk {
                    self.publish(&mut g, r);
                }
            }
            sh.steps_done.store(done, Ordering::Release);
            if end_of_chunk {
                sh.chunks.fetch_add(1, Ordering::AcqRel);
                sh.cv.notify_all();
            }
        } else {
            if let Ok(mut g) = sh.gate.try_lock() {
                self.publish(&mut g, r);
                self.until(&mut g, r);
            }
            sh.steps_done.store(done, Ordering::Release);
            sh.cv.notify_all();
        }
        Ok(())
    }

    fn wants_health(&self) -> bool {
        true
    }

    fn on_health(&mut self, h: &Health) -> Result<(), bench::BenchError> {
        // Published with the next step's record (on_health follows on_step).
        self.health = Some(*h);
        Ok(())
    }
}

/// A run under way, driven from Python.
#[pyclass(module = "regen_hil._native")]
struct Bench {
    shared: Arc<Shared>,
    thread: Option<JoinHandle<()>>,
    #[pyo3(get)]
    steps_total: u64,
    #[pyo3(get)]
    dt_s: f64,
    #[pyo3(get)]
    lockstep: bool,
}

#[pymethods]
impl Bench {
    /// Opens the run: the port, the session with an external controller, the evidence folder.
    /// Returns once the run has reached its first step; raises if it could not start.
    #[new]
    fn new(py: Python<'_>, scenario: &Scenario, options: Options) -> PyResult<Self> {
        let plan = plan(&scenario.inner, &options)?;
        let steps_total = (plan.scenario.duration_s() * plan.rate_hz).round() as u64;
        let lockstep = plan.mode.is_lockstep();
        let shared = Arc::new(Shared {
            gate: Mutex::new(Gate::default()),
            cv: Condvar::new(),
            steps_done: AtomicU64::new(0),
            budget: AtomicU64::new(0),
            chunks: AtomicU64::new(0),
            attention: AtomicBool::new(false),
            lockstep,
            steps_total,
            stop: StopFlag::default(),
        });
        let sh = shared.clone();
        let thread = std::thread::Builder::new()
            .name("regen-hil-run".into())
            .spawn(move || {
                let dt_us = plan.step_us;
                let mut link = Link {
                    shared: sh.clone(),
                    cols: Columns::new(plan.rate_hz, steps_total),
                    dt_us,
                    health: None,
                    started: false,
                    watching: false,
                    released: false,
                };
                let hooks = Hooks { observer: Some(&mut link), ..Hooks::default() };
                let done = execute(&plan, hooks, &sh.stop);
                let cols = std::mem::take(&mut link.cols.cols);
                let mut g = sh.lock();
                g.finished = Some(done.map(|d| done_of(d, cols)).map_err(|e| e.to_string()));
                g.ended = true;
                g.started = true;
                sh.cv.notify_all();
            })
            .map_err(|e| RunError::new_err(format!("cannot start the run's thread: {e}")))?;
        let me = Self {
            shared,
            thread: Some(thread),
            steps_total,
            dt_s: 1.0 / options.rate_hz.unwrap_or(scenario.inner.run.rate_hz),
            lockstep,
        };
        let sh = me.shared.clone();
        let failed = py.detach(move || {
            let mut g = sh.lock();
            while !g.started {
                g = sh.wait(g, Duration::from_millis(100));
            }
            match &g.finished {
                Some(Err(e)) => Some(e.clone()),
                _ => None,
            }
        });
        match failed {
            Some(e) => Err(RunError::new_err(e)),
            None => Ok(me),
        }
    }

    /// Steps completed.
    #[getter]
    fn steps_done(&self) -> u64 {
        self.shared.steps_done.load(Ordering::Acquire)
    }

    /// Whether the run has ended (its last step, a stop, or a failure).
    #[getter]
    fn finished(&self) -> bool {
        self.shared.lock().ended
    }

    /// Runs `n` more steps (lockstep) or waits for `n` more to pass (real time); returns the
    /// steps completed, fewer than asked when the run ends first.
    fn step(&self, py: Python<'_>, n: u64) -> u64 {
        let sh = self.shared.clone();
        py.detach(move || advance(&sh, n, None).0)
    }

    /// Runs until `trigger` (a trigger's TOML fields, checked like a scenario's `when`) fires, at
    /// most `max_steps` more; returns (steps completed, fired).
    fn run_until_trigger(&self, py: Python<'_>, trigger: &str, max_steps: u64) -> PyResult<(u64, bool)> {
        let t = bench::scenario::Scenario::parse_trigger(trigger, "run_until").map_err(scenario_err)?;
        let sh = self.shared.clone();
        Ok(py.detach(move || advance(&sh, max_steps, Some(TriggerWatch::new(t)))))
    }

    /// The latest step's signals in `columns()` order, with the link's counters as JSON, or
    /// `None` before the first step.
    fn latest(&self) -> Option<(Vec<f64>, String)> {
        let g = self.shared.lock();
        g.latest.map(|l| (l.row.to_vec(), health_json(l.health.as_ref())))
    }

    /// Injects `[[event]]` and `[[fault]]` tables (TOML), checked by the scenario's rules; they
    /// act at the next step (or when their `when` fires).
    fn inject(&self, toml: &str) -> PyResult<usize> {
        let items = bench::scenario::Scenario::parse_injection(toml, "inject").map_err(scenario_err)?;
        let n = items.len();
        let mut g = self.shared.lock();
        if g.ended {
            return Err(RunError::new_err("the run has ended: nothing more can be injected"));
        }
        g.commands.extend(items.into_iter().map(|i| match i {
            Injected::Event(e) => Command::Event(e),
            Injected::Fault(f) => Command::Fault(f),
        }));
        self.shared.attention.store(true, Ordering::Release);
        Ok(n)
    }

    /// Closes every open fault window at the next step.
    fn clear_faults(&self) -> PyResult<()> {
        let mut g = self.shared.lock();
        if g.ended {
            return Err(RunError::new_err("the run has ended"));
        }
        g.commands.push(Command::ClearFaults);
        self.shared.attention.store(true, Ordering::Release);
        Ok(())
    }

    /// Runs to the end (or, with `stop`, ends the run now as SIGTERM would: not completed, exit
    /// 2) and returns what it left; the evidence is written by then.
    #[pyo3(signature = (stop = false))]
    fn finish(&mut self, py: Python<'_>, stop: bool) -> PyResult<Done> {
        let sh = self.shared.clone();
        let thread = self.thread.take();
        let done = py.detach(move || {
            {
                let mut g = sh.lock();
                if stop {
                    sh.stop.0.store(15, Ordering::Relaxed);
                }
                g.released = true;
                sh.attention.store(true, Ordering::Release);
                sh.cv.notify_all();
            }
            if let Some(t) = thread {
                let _ = t.join();
            }
            sh.lock().finished.take()
        });
        match done {
            Some(Ok(d)) => Ok(d),
            Some(Err(e)) => Err(RunError::new_err(e)),
            None => Err(RunError::new_err("finish() was already called")),
        }
    }
}

impl Drop for Bench {
    fn drop(&mut self) {
        // A bench dropped unfinished ends its run (not completed) rather than leave a thread
        // waiting at the gate for ever.
        if let Some(t) = self.thread.take() {
            self.shared.stop.0.store(15, Ordering::Relaxed);
            {
                let mut g = self.shared.lock();
                g.released = true;
                self.shared.attention.store(true, Ordering::Release);
            }
            self.shared.cv.notify_all();
            let _ = t.join();
        }
    }
}

fn health_json(h: Option<&Health>) -> String {
    let Some(h) = h else { return "null".into() };
    let v = serde_json::json!({
        "latency_us": h.latency_us,
        "overruns": h.overruns,
        "late_commands": h.late_commands,
        "plant_rx": h.plant_rx,
        "controller_rx": h.controller_rx,
        "injected": h.injected,
    });
    v.to_string()
}

/// Lets the run take `n` steps (lockstep) or waits for them (real time), optionally until a
/// trigger fires; (steps completed, fired).
fn advance(sh: &Shared, n: u64, until: Option<TriggerWatch>) -> (u64, bool) {
    let target = sh.steps_done.load(Ordering::Acquire).saturating_add(n);
    let watching = until.is_some();
    let chunks = sh.chunks.load(Ordering::Acquire);
    {
        let mut g = sh.lock();
        if g.ended || n == 0 {
            return (sh.steps_done.load(Ordering::Acquire), false);
        }
        g.until = until;
        g.until_fired = false;
        if sh.lockstep {
            if watching {
                sh.attention.store(true, Ordering::Release);
            }
            sh.budget.store(n, Ordering::Release);
        }
    }
    sh.cv.notify_all();
    let chunk_over = || sh.chunks.load(Ordering::Acquire) != chunks;
    if sh.lockstep {
        spin(chunk_over);
    }
    let mut g = sh.lock();
    loop {
        let done = sh.steps_done.load(Ordering::Acquire);
        let over = if sh.lockstep { chunk_over() } else { done >= target || (watching && g.until_fired) };
        if over || g.ended {
            let fired = watching && g.until_fired;
            g.until = None;
            return (done, fired);
        }
        g = sh.wait(g, Duration::from_millis(20));
    }
}

/// The bench's Rust core.
#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Scenario>()?;
    m.add_class::<Done>()?;
    m.add_class::<Bench>()?;
    m.add_function(wrap_pyfunction!(run, m)?)?;
    m.add_function(wrap_pyfunction!(shipped_scenarios, m)?)?;
    m.add_function(wrap_pyfunction!(columns, m)?)?;
    m.add_function(wrap_pyfunction!(command_timeout_ms, m)?)?;
    m.add("Error", m.py().get_type::<Error>())?;
    m.add("ScenarioError", m.py().get_type::<ScenarioError>())?;
    m.add("RunError", m.py().get_type::<RunError>())?;
    m.add("VERSION", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
