//! Where the controller is: the bench's side of the link, one implementation per bus and
//! controller placement, one run loop for all of them.
//!
//! - [`BuiltinVirtual`]: the reference controller in-process on the virtual bus (the default:
//!   deterministic, no kernel CAN needed, fastest).
//! - [`ExternalPort`]: the plant on a real bus — `SocketCanPort` (Linux), a SocketCAN interface
//!   with the controller builtin (its own socket on the same interface) or external (a board, or
//!   `regen-ecu`), and [`SlcanPort`], an slcan adapter over TCP (the emulated firmware, ser2net)
//!   with an external controller — waited for by its heartbeat.

use std::time::Duration;

use controller::Strategy;
use ecu::EcuNode;
use firmware_link::frame::{Envelope, Frame};
use firmware_link::supervision::ErrorCounters;
use firmware_link::transport::{CanRx, LinkStats};
use firmware_link::vbus::{LocalBus, LocalRx, LocalTx};
use plant::PlantParams;

use crate::BenchError;

/// The bench's side of the link.
pub trait EcuPort {
    /// Puts one plant frame on the bus.
    fn send(&mut self, frame: &Frame) -> Result<(), BenchError>;
    /// Puts a step's plant frames on the bus, in order: one batch where the link can (SocketCAN:
    /// one system call, so the controller wakes once for the step, not once per frame).
    fn send_all(&mut self, frames: &[Frame]) -> Result<(), BenchError> {
        frames.iter().try_for_each(|f| self.send(f))
    }
    /// Lets the controller act for step `k` and collects what the plant received since the last
    /// call. In lockstep it returns once the answer to `k` is in (or fails on timeout).
    fn exchange(&mut self, k: u32, now_us: u64, lockstep: bool, out: &mut Vec<Envelope>) -> Result<(), BenchError>;
    /// Transmit and receive counters of the plant's node.
    fn stats(&self) -> LinkStats;
    /// The builtin controller's receive-supervision counters (`None` for an external one, whose
    /// counters the bench cannot see).
    fn controller_rx(&self) -> Option<ErrorCounters> {
        None
    }
    /// Commands the builtin controller had to saturate to fit the DBC (a controller bug if
    /// non-zero; `None` for an external one).
    fn controller_encode_errors(&self) -> Option<u64> {
        None
    }
    /// A name for reports.
    fn describe(&self) -> String;
}

/// The builtin controller's calibration for the plant it drives: the vehicle and motor the
/// scenario's `[plant]` describes, the rest (pedal map, slip, regen, PID) as tuned by default.
/// A controller calibrated for another car would make every verdict about the wrong system.
pub fn calibration(p: &PlantParams) -> controller::Params {
    let mut c = controller::Params::default();
    let v = &p.vehicle;
    c.vehicle.mass_kg = v.mass_kg as f32;
    c.vehicle.wheel_radius_m = v.wheel_radius_m as f32;
    c.vehicle.cg_height_m = v.cg_height_m as f32;
    c.vehicle.wheelbase_m = v.wheelbase_m as f32;
    c.vehicle.cg_to_rear_axle_m = v.cg_to_rear_axle_m as f32;
    c.vehicle.gravity_mps2 = v.gravity_mps2 as f32;
    c.pedal.brake_full_decel_mps2 = v.gravity_mps2 as f32;
    let m = &p.motor;
    c.motor.gear_ratio = m.gear_ratio as f32;
    c.motor.ke_vs_per_rad = m.ke_vs_per_rad as f32;
    c.motor.loop_resistance_ohm = (2.0 * m.phase_resistance_ohm + m.converter_resistance_ohm) as f32;
    c.motor.max_regen_torque_nm = m.max_regen_torque_nm as f32;
    c.motor.max_drive_torque_nm = m.max_torque_nm as f32;
    c.motor.max_power_w = m.max_power_w as f32;
    c.motor.max_current_a = m.max_current_a as f32;
    c
}

/// The CAN bus's bitrate in regen.dbc's contract (the virtual bus models it by default).
pub const DEFAULT_BITRATE_BPS: u32 = 1_000_000;

/// The builtin controller on the in-process bus.
pub struct BuiltinVirtual {
    plant_tx: LocalTx,
    plant_rx: LocalRx,
    ecu_tx: LocalTx,
    ecu_rx: LocalRx,
    bus: LocalBus,
    node: EcuNode,
    strategy: Strategy,
    bitrate_bps: Option<u32>,
}

impl BuiltinVirtual {
    /// A fresh bus with the plant and the builtin controller on it, calibrated with `params`;
    /// `bitrate_bps` models the wire (arbitration, frame times), `None` delivers at once.
    pub fn new(params: controller::Params, strategy: Strategy, bitrate_bps: Option<u32>) -> Self {
        Self::with_step(params, strategy, bitrate_bps, ecu::STEP_US)
    }

    /// As [`Self::new`] for a plant stepping every `step_us`.
    pub fn with_step(params: controller::Params, strategy: Strategy, bitrate_bps: Option<u32>, step_us: u64) -> Self {
        // One thread drives both nodes, so the bus needs no lock and wakes nobody.
        let bus = bitrate_bps.map_or_else(LocalBus::new, LocalBus::with_bitrate);
        let (plant_tx, plant_rx) = bus.node();
        let (ecu_tx, ecu_rx) = bus.node();
        let node = EcuNode::with_params(params, strategy, firmware_link::supervision::SupervisorConfig::default())
            .with_step_us(step_us);
        Self { plant_tx, plant_rx, ecu_tx, ecu_rx, bus, node, strategy, bitrate_bps }
    }
}

impl EcuPort for BuiltinVirtual {
    fn send(&mut self, frame: &Frame) -> Result<(), BenchError> {
        self.plant_tx.send_now(frame).map_err(|e| BenchError::link("plant send", e))
    }

    fn exchange(&mut self, k: u32, now_us: u64, lockstep: bool, out: &mut Vec<Envelope>) -> Result<(), BenchError> {
        self.bus.set_time_us(now_us);
        if lockstep {
            self.bus.flush();
        }
        let frames = if lockstep {
            let mut frames = None;
            while let Some(env) = self.ecu_rx.try_recv().map_err(|e| BenchError::link("controller receive", e))? {
                frames = self.node.receive(&env.frame);
                if frames.is_some() {
                    break;
                }
            }
            frames.ok_or_else(|| {
                BenchError::Controller(format!("lockstep: the builtin controller saw no PlantStep for step {k}"))
            })?
        } else {
            while let Some(env) = self.ecu_rx.try_recv().map_err(|e| BenchError::link("controller receive", e))? {
                self.node.on_frame(now_us, &env.frame);
            }
            self.node.tick(now_us)
        };
        for f in frames.iter() {
            self.ecu_tx.send_now(f).map_err(|e| BenchError::link("controller send", e))?;
        }
        if lockstep {
            self.bus.flush();
        }
        self.plant_rx.drain_into(out);
        Ok(())
    }

    fn stats(&self) -> LinkStats {
        firmware_link::transport::CanTx::stats(&self.plant_tx)
    }

    fn controller_rx(&self) -> Option<ErrorCounters> {
        Some(self.node.link_counters())
    }

    fn controller_encode_errors(&self) -> Option<u64> {
        Some(self.node.encode_errors())
    }

    fn describe(&self) -> String {
        let wire = self.bitrate_bps.map_or_else(|| "no bitrate model".to_string(), |b| format!("{} kbit/s", b / 1000));
        format!("virtual bus ({wire}), builtin {} controller", self.strategy.name())
    }
}

/// How long to wait for an external controller to show itself (its first EcuStatus), in both
/// modes: in lockstep the heartbeat is the start-up handshake before step 0.
pub const HEARTBEAT_TIMEOUT: Duration = Duration::from_secs(10);
/// How long a lockstep step may wait for its answer by default (`--step-timeout`): generous,
/// because a loaded host or an emulator can take seconds (2.58 s was seen under TCG), and a slow
/// answer is not a broken controller.
pub const STEP_TIMEOUT: Duration = Duration::from_secs(10);

pub use external::ExternalPort;

/// The plant on a SocketCAN interface.
#[cfg(target_os = "linux")]
pub type SocketCanPort = ExternalPort<firmware_link::socketcan::SocketCanTx, firmware_link::socketcan::SocketCanRx>;

/// The plant on an slcan adapter reached over TCP (the emulated firmware's UART, ser2net).
pub type SlcanPort = ExternalPort<firmware_link::slcan_tcp::SlcanTx, firmware_link::slcan_tcp::SlcanRx>;

mod external {
    use super::*;
    use dbc::messages::EcuStatus;
    use firmware_link::transport::CanTx;

    /// The plant on a real bus: a SocketCAN interface, or an slcan adapter. The controller is
    /// external (a board, `regen-ecu`, the emulated firmware), waited for by its heartbeat, or,
    /// on SocketCAN, builtin with its own socket on the same interface.
    pub struct ExternalPort<T: CanTx, R: CanRx> {
        rt: tokio::runtime::Runtime,
        /// `SocketCAN vcan0`, `slcan tcp:127.0.0.1:5555`: for errors and reports.
        name: String,
        tx: T,
        rx: R,
        builtin: Option<(T, R, EcuNode, Strategy)>,
        step_timeout: Duration,
        /// Frames received while waiting for the heartbeat, handed over with step 0's so that
        /// frames.log holds every frame the plant's socket received.
        early: Vec<Envelope>,
    }

    fn runtime() -> Result<tokio::runtime::Runtime, BenchError> {
        tokio::runtime::Builder::new_current_thread()
            .enable_all()
            .build()
            .map_err(|e| BenchError::Input(format!("cannot start the I/O runtime: {e}")))
    }

    #[cfg(target_os = "linux")]
    impl ExternalPort<firmware_link::socketcan::SocketCanTx, firmware_link::socketcan::SocketCanRx> {
        /// Opens `iface`; with `builtin`, the reference controller gets its own socket on it.
        pub fn open(
            iface: &str,
            builtin: Option<(controller::Params, Strategy)>,
            step_us: u64,
        ) -> Result<Self, BenchError> {
            use firmware_link::socketcan;
            let rt = runtime()?;
            let (tx, rx) =
                rt.block_on(async { socketcan::open(iface, &[]) }).map_err(|e| BenchError::Input(e.to_string()))?;
            let builtin = match builtin {
                Some((params, s)) => {
                    let (etx, erx) = rt
                        .block_on(async { socketcan::open(iface, &[]) })
                        .map_err(|e| BenchError::Input(e.to_string()))?;
                    let node = EcuNode::with_params(params, s, firmware_link::supervision::SupervisorConfig::default())
                        .with_step_us(step_us);
                    Some((etx, erx, node, s))
                }
                None => None,
            };
            tracing::info!(iface, builtin = builtin.is_some(), "SocketCAN interface open");
            Ok(Self::with(rt, format!("SocketCAN {iface}"), tx, rx, builtin))
        }
    }

    impl ExternalPort<firmware_link::slcan_tcp::SlcanTx, firmware_link::slcan_tcp::SlcanRx> {
        /// Connects to the slcan adapter at `peer` (`host:port`); its controller is external.
        pub fn connect(peer: &str) -> Result<Self, BenchError> {
            let rt = runtime()?;
            let (tx, rx) =
                rt.block_on(firmware_link::slcan_tcp::connect(peer)).map_err(|e| BenchError::Input(e.to_string()))?;
            tracing::info!(peer, "slcan adapter connected");
            Ok(Self::with(rt, format!("slcan tcp:{peer}"), tx, rx, None))
        }
    }

    impl<T: CanTx, R: CanRx> ExternalPort<T, R> {
        fn with(
            rt: tokio::runtime::Runtime,
            name: String,
            tx: T,
            rx: R,
            builtin: Option<(T, R, EcuNode, Strategy)>,
        ) -> Self {
            Self { rt, name, tx, rx, builtin, step_timeout: STEP_TIMEOUT, early: Vec::new() }
        }

        fn link(&self, e: firmware_link::LinkError) -> BenchError {
            BenchError::link(&self.name, e)
        }

        /// How long a lockstep step may wait for its answer.
        pub fn set_step_timeout(&mut self, t: Duration) {
            self.step_timeout = t;
        }

        /// Waits for an external controller's heartbeat (EcuStatus), in either mode.
        pub fn wait_heartbeat(&mut self, timeout: Duration) -> Result<(), BenchError> {
            let name = self.name.clone();
            let rx = &mut self.rx;
            let early = &mut self.early;
            let r = self.rt.block_on(async move {
                let deadline = tokio::time::Instant::now() + timeout;
                loop {
                    match tokio::time::timeout_at(deadline, rx.recv()).await {
                        Err(_) => {
                            return Err(Ok(BenchError::Controller(format!(
                                "{name}: no controller heartbeat (EcuStatus {:#x}) within {} s: is the board, the emulator or regen-ecu running on it?",
                                EcuStatus::RAW_ID,
                                timeout.as_secs()
                            ))));
                        }
                        Ok(Err(e)) => return Err(Err(e)),
                        Ok(Ok(env)) => {
                            early.push(env);
                            if env.frame.id() == EcuStatus::ID {
                                tracing::info!(port = %name, "controller heartbeat seen: the run can start");
                                return Ok(());
                            }
                        }
                    }
                }
            });
            r.map_err(|e| e.unwrap_or_else(|l| self.link(l)))
        }
    }

    impl<T: CanTx, R: CanRx> EcuPort for ExternalPort<T, R> {
        fn send(&mut self, frame: &Frame) -> Result<(), BenchError> {
            let tx = &mut self.tx;
            let r = self.rt.block_on(tx.send(frame));
            r.map_err(|e| self.link(e))
        }

        fn send_all(&mut self, frames: &[Frame]) -> Result<(), BenchError> {
            let tx = &mut self.tx;
            let r = self.rt.block_on(tx.send_batch(frames));
            r.map_err(|e| self.link(e))
        }

        fn exchange(&mut self, k: u32, now_us: u64, lockstep: bool, out: &mut Vec<Envelope>) -> Result<(), BenchError> {
            let name = self.name.clone();
            let link = |e| BenchError::link(&name, e);
            if let Some((etx, erx, node, _)) = &mut self.builtin {
                let mut frames = None;
                // The builtin node reads its socket until it has this step's input (lockstep) or
                // whatever has arrived (free-running).
                self.rt.block_on(async {
                    loop {
                        let env = if lockstep {
                            match tokio::time::timeout(self.step_timeout, erx.recv()).await {
                                Ok(r) => r.map_err(link)?,
                                Err(_) => {
                                    return Err(BenchError::Controller(format!(
                                        "lockstep: builtin controller got no PlantStep {k}"
                                    )));
                                }
                            }
                        } else {
                            match erx.try_recv().map_err(link)? {
                                Some(e) => e,
                                None => break,
                            }
                        };
                        if lockstep {
                            frames = node.receive(&env.frame);
                            if frames.is_some() {
                                break;
                            }
                        } else {
                            node.on_frame(now_us, &env.frame);
                        }
                    }
                    let frames = match frames {
                        Some(f) => f,
                        None => node.tick(now_us),
                    };
                    for f in frames.iter() {
                        etx.send(f).await.map_err(link)?;
                    }
                    Ok::<(), BenchError>(())
                })?;
            }
            out.append(&mut self.early);
            let rx = &mut self.rx;
            if lockstep {
                // In the kernel where the link can (SocketCAN: poll and recvmmsg, no runtime, one
                // clock read a step), else in the runtime.
                let t = self.step_timeout;
                match firmware_link::lockstep::wait_answer_sync(rx, k, t, |env| out.push(*env)) {
                    Some(r) => r?,
                    None => self.rt.block_on(firmware_link::lockstep::wait_answer(rx, k, t, |env| out.push(*env)))?,
                }
            } else {
                while let Some(env) = rx.try_recv().map_err(link)? {
                    out.push(env);
                }
            }
            Ok(())
        }

        fn stats(&self) -> LinkStats {
            self.tx.stats()
        }

        fn controller_rx(&self) -> Option<ErrorCounters> {
            self.builtin.as_ref().map(|(_, _, n, _)| n.link_counters())
        }

        fn controller_encode_errors(&self) -> Option<u64> {
            self.builtin.as_ref().map(|(_, _, n, _)| n.encode_errors())
        }

        fn describe(&self) -> String {
            match &self.builtin {
                Some((_, _, _, s)) => format!("{}, builtin {} controller", self.name, s.name()),
                None => format!("{}, external controller", self.name),
            }
        }
    }
}
