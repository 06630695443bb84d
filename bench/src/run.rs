//! One run of a scenario: the loop shared by lockstep and real time, every bus and controller.
//!
//! Each step (1 ms at the default rate): scenario events due now; the driver's pedals; the
//! plant's sensors (through any sensor fault) out as PLANT → ECU frames on their cycle times, plus
//! the lockstep tick; bus faults on the way out; the controller acts (in lockstep the plant waits
//! for its answer); ECU → PLANT frames through receive-side faults into the adapter; the adapter's
//! actuation into the plant; metrics, expectations and the recording. Buffers are allocated
//! before the loop; the loop itself does not allocate (the frame log and signal table are
//! reserved for the whole run).

use std::collections::BTreeMap;
use std::time::Duration;

use firmware_link::frame::{Envelope, Frame};
use firmware_link::lockstep;
use regen_dbc::candump;
use regen_plant::Plant;
use regen_plant::driver::{Driver, DriverParams, Profile};
use regen_plant::tyre::Surface;

use crate::BenchError;
use crate::adapter::{PlantAdapter, RunState};
use crate::expect::{self, Outcome, SignalWatch};
use crate::faults::{FaultCounts, Injector, Rng};
use crate::port::EcuPort;
use crate::rt::{self, Pacer, RtSetup};
use crate::scenario::{EventSpec, Scenario, SensorFault};

/// Columns of `signals.csv`, recorded every 10 ms.
pub const COLUMNS: &[&str] = &[
    "t_s",
    "speed_kph",
    "ref_speed_kph",
    "brake_pedal_pct",
    "accel_pedal_pct",
    "front_slip",
    "rear_slip",
    "soc",
    "pack_voltage_v",
    "pack_current_a",
    "max_charge_current_a",
    "armature_current_a",
    "regen_current_cmd_a",
    "boost_duty",
    "motor_torque_nm",
    "regen_force_n",
    "friction_force_front_n",
    "friction_force_rear_n",
    "demand_force_n",
    "fuzzy_ratio",
    "surface_mu",
    "controller_state",
    "fault_bits",
    "plant_safe_state",
    "fault_active",
];

/// How to run.
#[derive(Clone, Debug)]
pub struct RunOptions {
    /// Lockstep (plant waits for the controller each step) or real time.
    pub lockstep: bool,
    /// Seed of every random choice.
    pub seed: u64,
    /// Loop rate.
    pub rate_hz: f64,
    /// Record frames.log.
    pub record_frames: bool,
    /// Interface name for the frame log.
    pub iface: String,
    /// Show progress on stderr (a terminal).
    pub progress: bool,
}

/// Real-time figures.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct Timing {
    /// Wall time of the loop, s.
    pub wall_s: f64,
    /// Simulated time, s.
    pub sim_s: f64,
    /// sim_s / wall_s.
    pub speedup: f64,
    /// Mean plant+controller step compute time, µs.
    pub step_mean_us: f64,
    /// Wake-up lateness percentiles, µs (real time only).
    pub latency_p50_us: Option<u32>,
    /// 99th percentile.
    pub latency_p99_us: Option<u32>,
    /// Maximum.
    pub latency_max_us: Option<u32>,
    /// Missed deadlines (real time only).
    pub overruns: Option<u64>,
    /// Steps in which the controller's EcuFast did not arrive (real time only).
    pub late_commands: Option<u64>,
    /// The overrun policy, stated.
    pub overrun_policy: Option<String>,
    /// What the process got (real time only).
    pub rt_setup: Option<RtSetup>,
}

/// Everything a run leaves behind, before it is written out.
#[derive(Debug)]
pub struct RunResult {
    /// Metrics by name (`None`: not measured in this run).
    pub metrics: BTreeMap<String, Option<f64>>,
    /// Expectation verdicts.
    pub outcomes: Vec<Outcome>,
    /// candump -L text.
    pub frames_log: String,
    /// Rows of [`COLUMNS`], flattened.
    pub signals: Vec<f64>,
    /// Fault windows (start, end) in s, for the report's timeline.
    pub fault_windows: Vec<(String, f64, f64)>,
    /// What the injector did.
    pub fault_counts: FaultCounts,
    /// Link error counters by class: plant side (ECU frames) and, for the builtin controller,
    /// its side (plant frames).
    pub link: BTreeMap<String, u64>,
    /// Timing.
    pub timing: Timing,
    /// Why the run stopped early, if it did.
    pub aborted: Option<String>,
    /// Port description.
    pub port: String,
}

impl RunResult {
    /// Every expectation held and the run completed.
    pub fn passed(&self) -> bool {
        self.aborted.is_none() && self.outcomes.iter().all(|o| o.pass)
    }
}

struct ActiveSensor {
    fault: SensorFault,
    until_us: u64,
    held: Option<f64>,
}

fn apply_sensor(a: &mut ActiveSensor, value: f64, rng: &mut Rng) -> f64 {
    if a.fault.stuck {
        return *a.held.get_or_insert(value);
    }
    let mut v = value + a.fault.offset.unwrap_or(0.0);
    if let Some(sd) = a.fault.noise {
        v += sd * rng.normal();
    }
    v
}

fn apply_event(plant: &mut Plant, e: &EventSpec, now_us: u64, end_us: u64, sensors: &mut Vec<ActiveSensor>) {
    if let Some(s) = e.surface {
        plant.set_surface(s);
    }
    if let Some(mu) = e.mu {
        plant.set_surface(Surface::Custom { mu });
    }
    if let Some(g) = e.grade_pct {
        plant.set_grade_pct(g);
    }
    let b = plant.battery_mut();
    if let Some(soc) = e.soc {
        b.soc = soc;
    }
    if let Some(t) = e.temperature_degc {
        b.temperature_degc = t;
    }
    if let Some(r) = e.battery_resistance_scale {
        b.resistance_scale = r;
    }
    if let Some(a) = e.max_charge_a {
        b.charge_limit_override_a = Some(a);
    }
    if let Some(a) = e.max_discharge_a {
        b.discharge_limit_override_a = Some(a);
    }
    if let Some(f) = &e.sensor {
        let until_us = f.until_s.map_or(end_us, |u| (u * 1e6) as u64).max(now_us);
        sensors.push(ActiveSensor { fault: f.clone(), until_us, held: None });
    }
}

/// Runs a scenario against a controller behind `port`.
pub fn run(scn: &Scenario, opts: &RunOptions, port: &mut dyn EcuPort) -> Result<RunResult, BenchError> {
    let dt = 1.0 / opts.rate_hz;
    let dt_us = (dt * 1e6).round() as u64;
    let duration = scn.duration_s();
    let steps = (duration / dt).round() as u64;
    let end_us = steps * dt_us;
    let mut plant = Plant::new(scn.plant.clone()).map_err(|e| BenchError::Input(format!("{}: {e}", scn.file)))?;
    plant.set_initial_speed(scn.profile.initial_speed_mps());
    let mut driver = Driver::new(scn.profile.clone(), DriverParams::for_plant(&scn.plant), &scn.plant);
    let mut adapter = PlantAdapter::new(opts.lockstep);
    let mut injector = Injector::new(&scn.faults, opts.seed, end_us);
    let mut rng = Rng::new(opts.seed);
    let mut events: Vec<&EventSpec> = scn.events.iter().collect();
    let mut fired = vec![false; events.len()];
    events.sort_by(|a, b| a.at_s.unwrap_or(f64::MAX).total_cmp(&b.at_s.unwrap_or(f64::MAX)));
    let mut sensors: Vec<ActiveSensor> = Vec::with_capacity(scn.events.len());
    let mut watches: Vec<SignalWatch> =
        scn.expects.iter().filter(|x| x.signal.is_some()).cloned().map(SignalWatch::new).collect();
    let record_every = ((0.01 / dt).round() as u64).max(1);
    let mut signals = Vec::with_capacity((steps / record_every + 2) as usize * COLUMNS.len());
    let mut log = String::with_capacity(if opts.record_frames { (steps as usize) * 5 * 36 } else { 0 });
    let mut out_frames: Vec<Frame> = Vec::with_capacity(64);
    let mut bus_frames: Vec<Frame> = Vec::with_capacity(64);
    let mut received: Vec<Envelope> = Vec::with_capacity(64);
    let mut ecu_frames: Vec<Frame> = Vec::with_capacity(64);
    let mut adapter_frames: Vec<Frame> = Vec::with_capacity(64);
    let soc_start = plant.battery().soc;

    let realtime = !opts.lockstep;
    let rt_setup = realtime.then(rt::setup);
    if let Some(s) = &rt_setup {
        for n in &s.notes {
            eprintln!("hilbench: {n}");
        }
    }
    let mut pacer = realtime.then(|| Pacer::new(Duration::from_micros(dt_us), steps as usize));
    let wall = std::time::Instant::now();
    let mut compute_ns: u128 = 0;
    let mut late_commands = 0u64;

    // Metrics tracked during the run.
    let (mut max_front_slip, mut max_rear_slip) = (0.0f64, 0.0f64);
    let (mut lock_f, mut lock_r, mut max_lock_f, mut max_lock_r) = (0u64, 0u64, 0u64, 0u64);
    let mut brake_start_m: Option<f64> = None;
    let mut stop_m: Option<f64> = None;
    let mut max_over_limit = 0.0f64;
    let mut controller_safe = false;
    let mut detected_us: Option<u64> = None;
    let first_fault_us = injector.first_fault_us().or_else(|| {
        scn.events.iter().filter(|e| e.sensor.is_some()).filter_map(|e| e.at_s).map(|t| (t * 1e6) as u64).min()
    });
    let mut aborted = None;
    let mut tick_counter = 0u8;
    let mut progress_next = 0.0;

    for k in 0..steps {
        if let Some(p) = pacer.as_mut() {
            p.wait();
        }
        let t0 = std::time::Instant::now();
        let now_us = k * dt_us;
        let t = now_us as f64 * 1e-6;
        // Events by time or position.
        let pos = plant.state().position_m;
        for (i, e) in events.iter().enumerate() {
            let due = e.at_s.is_some_and(|at| t + 1e-9 >= at) || e.at_m.is_some_and(|at| pos >= at);
            if due && !fired[i] {
                fired[i] = true;
                apply_event(&mut plant, e, now_us, end_us, &mut sensors);
            }
        }
        let pedals_true = driver.step(t, plant.state().speed_mps, dt);
        let mut s = plant.sensors();
        let mut pedals = pedals_true;
        for a in sensors.iter_mut().filter(|a| now_us < a.until_us) {
            let slot = match a.fault.signal.as_str() {
                "wheel_speed_front" => &mut s.wheel_speed_front_radps,
                "wheel_speed_rear" => &mut s.wheel_speed_rear_radps,
                "motor_speed" => &mut s.motor_speed_rpm,
                "soc" => &mut s.soc,
                "brake_pedal" => &mut pedals.brake_pct,
                _ => &mut pedals.accel_pct,
            };
            *slot = apply_sensor(a, *slot, &mut rng);
        }
        pedals.brake_pct = pedals.brake_pct.clamp(0.0, 100.0);
        pedals.accel_pct = pedals.accel_pct.clamp(0.0, 100.0);

        // Out: plant frames, the tick, faults, the bus.
        out_frames.clear();
        let run_state = if k + 1 == steps { RunState::Finished } else { RunState::Running };
        adapter.outbound(now_us, &s, &pedals, run_state, &mut out_frames);
        if opts.lockstep {
            out_frames.push(lockstep::tick_frame(k as u32, k + 1 == steps, tick_counter));
            tick_counter = regen_dbc::e2e::next_counter(tick_counter);
        }
        bus_frames.clear();
        injector.outbound(now_us, &out_frames, &mut bus_frames);
        let plant_off_bus = injector.bus_off(now_us);
        for f in &bus_frames {
            port.send(f)?;
            if opts.record_frames {
                candump::write_line(&mut log, now_us, &opts.iface, f.id, f.extended, f.data());
            }
        }
        // The controller acts; what it sent comes back.
        received.clear();
        if let Err(e) = port.exchange(k as u32, now_us, opts.lockstep, &mut received) {
            aborted = Some(format!("step {k} (t = {t:.3} s): {e}"));
            break;
        }
        ecu_frames.clear();
        let mut got_fast = false;
        for env in &received {
            if opts.record_frames {
                candump::write_line(&mut log, now_us, &opts.iface, env.frame.id, env.frame.extended, env.frame.data());
            }
            got_fast |= env.frame.id == regen_dbc::messages::EcuFast::ID;
            ecu_frames.push(env.frame);
        }
        if realtime && !got_fast {
            late_commands += 1;
        }
        adapter_frames.clear();
        injector.inbound(now_us, &ecu_frames, &mut adapter_frames);
        if plant_off_bus {
            adapter_frames.clear();
        }
        for f in &adapter_frames {
            adapter.inbound(now_us, f);
        }
        let act = adapter.actuation(now_us, &pedals_true, &scn.plant);
        plant.step(&act, dt);
        compute_ns += t0.elapsed().as_nanos();

        // Metrics.
        let st = *plant.state();
        let speed_kph = st.speed_mps * 3.6;
        if st.speed_mps > 2.0 {
            max_front_slip = max_front_slip.max(st.slip_front.abs());
            max_rear_slip = max_rear_slip.max(st.slip_rear.abs());
        }
        let (lf, lr) = plant.wheel_locked();
        lock_f = if lf { lock_f + 1 } else { 0 };
        lock_r = if lr { lock_r + 1 } else { 0 };
        max_lock_f = max_lock_f.max(lock_f);
        max_lock_r = max_lock_r.max(lock_r);
        if pedals_true.brake_pct > 0.0 && brake_start_m.is_none() && !matches!(scn.profile, Profile::Cycle(_)) {
            brake_start_m = Some(st.position_m);
        }
        if brake_start_m.is_some() && stop_m.is_none() && st.stopped {
            stop_m = Some(st.position_m);
        }
        let sens = plant.sensors();
        let over = (-sens.pack_current_a - sens.max_charge_current_a).max(0.0);
        max_over_limit = max_over_limit.max(over);
        let rep = *adapter.report();
        let ctl_safe = rep.heard && rep.state == 5;
        controller_safe |= ctl_safe;
        if let Some(f0) = first_fault_us
            && detected_us.is_none()
            && now_us >= f0
            && (rep.fault_bits & 0b11 != 0 || ctl_safe || adapter.safe_state())
        {
            detected_us = Some(now_us - f0);
        }
        for w in &mut watches {
            let v = match w.signal() {
                "speed_kph" => speed_kph,
                "front_slip" => st.slip_front.abs(),
                "rear_slip" => st.slip_rear.abs(),
                "soc" => sens.soc,
                "pack_current_a" => sens.pack_current_a,
                "charge_over_limit_a" => over,
                "dc_link_voltage_v" => sens.dc_link_voltage_v,
                "armature_current_a" => sens.armature_current_a,
                "boost_duty" => act.boost_duty,
                "friction_front_nm" => st.brake_front_nm,
                "friction_rear_nm" => st.brake_rear_nm,
                "motor_torque_nm" => st.motor_torque_nm,
                "plant_safe_state" => f64::from(u8::from(adapter.safe_state())),
                _ => f64::from(u8::from(ctl_safe)),
            };
            w.sample(t + dt, v);
        }
        if k % record_every == 0 {
            let r = scn.plant.vehicle.wheel_radius_m;
            let (v_ref, _) = driver.reference(t);
            let motor_force = -st.motor_torque_nm * scn.plant.motor.gear_ratio / r;
            let row = [
                t,
                speed_kph,
                v_ref * 3.6,
                pedals.brake_pct,
                pedals.accel_pct,
                st.slip_front,
                st.slip_rear,
                sens.soc,
                sens.pack_voltage_v,
                sens.pack_current_a,
                sens.max_charge_current_a,
                sens.armature_current_a,
                rep.regen_current_cmd_a,
                act.boost_duty,
                st.motor_torque_nm,
                motor_force.max(0.0),
                st.brake_front_nm / r,
                st.brake_rear_nm / r,
                pedals_true.brake_pct / 100.0 * scn.plant.vehicle.mass_kg * scn.plant.vehicle.gravity_mps2,
                rep.fuzzy_ratio,
                st.surface_mu,
                f64::from(rep.state),
                f64::from(rep.fault_bits),
                f64::from(u8::from(adapter.safe_state())),
                f64::from(u8::from(injector.any_active(now_us))),
            ];
            signals.extend_from_slice(&row);
        }
        if opts.progress && t >= progress_next {
            eprint!("\rhilbench: {:5.1} / {:.1} s", t, duration);
            progress_next = t + duration / 50.0;
        }
    }
    if opts.progress {
        eprintln!("\rhilbench: {duration:5.1} / {duration:.1} s");
    }
    let wall_s = wall.elapsed().as_secs_f64();
    let done_steps = (signals.len() / COLUMNS.len()) as u64 * record_every;
    let sim_s = plant.state().time_s;

    let l = *plant.ledger();
    let st = *plant.state();
    let mut metrics: BTreeMap<String, Option<f64>> = BTreeMap::new();
    let mut put = |k: &str, v: Option<f64>| {
        metrics.insert(k.to_string(), v.filter(|x| x.is_finite()));
    };
    put("distance_m", Some(st.position_m));
    put("duration_s", Some(sim_s));
    put("energy.braking_j", Some(l.braking_j()));
    put("energy.regen_j", Some(l.regen_j));
    put("energy.friction_j", Some(l.friction_j()));
    put("energy.recovery_ratio", Some(l.recovery_ratio()));
    put("energy.kinetic_drop_j", Some(l.kinetic_drop_j));
    put("energy.ledger_residual_rel", Some(l.residual_j() / l.scale_j().max(1.0)));
    put("soc.start", Some(soc_start));
    put("soc.end", Some(plant.battery().soc));
    put("soc.delta", Some(plant.battery().soc - soc_start));
    put("max_front_slip", Some(max_front_slip));
    put("max_rear_slip", Some(max_rear_slip));
    put("max_front_lock_s", Some(max_lock_f as f64 * dt));
    put("max_rear_lock_s", Some(max_lock_r as f64 * dt));
    put("stopping_distance_m", brake_start_m.zip(stop_m).map(|(a, b)| b - a));
    put("max_charge_over_limit_a", Some(max_over_limit));
    put("charge_limit_exceeded_s", Some(plant.violations().charge_limit_s));
    put("fault_detected_ms", detected_us.map(|u| u as f64 / 1000.0));
    put("controller_safe_state", Some(f64::from(u8::from(controller_safe))));
    put("plant_safe_state", Some(f64::from(u8::from(adapter.safe_since_us().is_some()))));
    put("speed_end_kph", Some(st.speed_mps * 3.6));
    let c = adapter.link_counters();
    let mut link = BTreeMap::new();
    for (k, v) in [
        ("ok", c.ok),
        ("ok_some_lost", c.ok_some_lost),
        ("lost_frames", c.lost_frames),
        ("repeated", c.repeated),
        ("wrong_sequence", c.wrong_sequence),
        ("wrong_crc", c.wrong_crc),
        ("invalid_counter", c.invalid_counter),
        ("wrong_length", c.wrong_length),
        ("unknown_id", c.unknown_id),
        ("timeouts", c.timeouts),
    ] {
        link.insert(format!("plant_rx.{k}"), v);
    }
    let ps = port.stats();
    link.insert("plant_tx.frames".into(), ps.tx_frames);
    link.insert("plant_tx.retries".into(), ps.tx_retries);
    link.insert("plant_tx.dropped".into(), ps.tx_dropped);
    link.insert("plant.encode_saturated".into(), adapter.encode_saturated());
    link.insert("plant.actuation_faults".into(), plant.faults().total());
    metrics.insert("link.errors".into(), Some(c.errors() as f64));

    let mut outcomes: Vec<Outcome> = Vec::new();
    let mut w = watches.iter();
    for x in &scn.expects {
        if x.signal.is_some() {
            if let Some(watch) = w.next() {
                outcomes.push(watch.outcome());
            }
        } else {
            let m = x.metric.as_deref().unwrap_or("");
            outcomes.push(expect::metric_outcome(x, metrics.get(m).copied().flatten()));
        }
    }
    let fault_windows = scn
        .faults
        .iter()
        .map(|f| (format!("{} {}", f.kind, f.message), f.from_s, f.until_s.unwrap_or(sim_s)))
        .collect();
    let steps_done = done_steps.max(1);
    let mut timing = Timing {
        wall_s,
        sim_s,
        speedup: if wall_s > 0.0 { sim_s / wall_s } else { 0.0 },
        step_mean_us: compute_ns as f64 / 1000.0 / steps_done as f64,
        latency_p50_us: None,
        latency_p99_us: None,
        latency_max_us: None,
        overruns: None,
        late_commands: realtime.then_some(late_commands),
        overrun_policy: realtime.then(|| {
            "deadlines on the original grid; a late step runs at once; missed deadlines are counted and skipped, never caught up in a burst".to_string()
        }),
        rt_setup,
    };
    if let Some(p) = pacer {
        let mut v = p.lateness_us.clone();
        v.sort_unstable();
        timing.latency_p50_us = Some(rt::percentile(&v, 0.5));
        timing.latency_p99_us = Some(rt::percentile(&v, 0.99));
        timing.latency_max_us = v.last().copied();
        timing.overruns = Some(p.overruns);
    }
    Ok(RunResult {
        metrics,
        outcomes,
        frames_log: log,
        signals,
        fault_windows,
        fault_counts: injector.counts(),
        link,
        timing,
        aborted,
        port: port.describe(),
    })
}
