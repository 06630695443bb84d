//! Where the controller is: the bench's side of the link, one implementation per bus and
//! controller placement, one run loop for all of them.
//!
//! - [`BuiltinVirtual`]: the reference controller in-process on the virtual bus (the default:
//!   deterministic, no kernel CAN needed, fastest).
//! - `SocketCanPort` (Linux): the plant on a SocketCAN interface, the controller either builtin
//!   (its own socket on the same interface) or external (a board, or `regen-ecu`), waited for by
//!   its heartbeat.

use std::time::Duration;

use firmware_link::ecu::EcuNode;
use firmware_link::frame::{Envelope, Frame};
use firmware_link::transport::{CanRx, LinkStats};
use firmware_link::vbus::{VirtualBus, VirtualRx, VirtualTx};
use regen_controller::Strategy;

use crate::BenchError;

/// The bench's side of the link.
pub trait EcuPort {
    /// Puts one plant frame on the bus.
    fn send(&mut self, frame: &Frame) -> Result<(), BenchError>;
    /// Lets the controller act for step `k` and collects what the plant received since the last
    /// call. In lockstep it returns once the answer to `k` is in (or fails on timeout).
    fn exchange(&mut self, k: u32, now_us: u64, lockstep: bool, out: &mut Vec<Envelope>) -> Result<(), BenchError>;
    /// Transmit and receive counters of the plant's node.
    fn stats(&self) -> LinkStats;
    /// A name for reports.
    fn describe(&self) -> String;
}

/// The builtin controller on the in-process bus.
pub struct BuiltinVirtual {
    plant_tx: VirtualTx,
    plant_rx: VirtualRx,
    ecu_tx: VirtualTx,
    ecu_rx: VirtualRx,
    bus: VirtualBus,
    node: EcuNode,
    strategy: Strategy,
}

impl BuiltinVirtual {
    /// A fresh bus with the plant and the builtin controller on it.
    pub fn new(strategy: Strategy) -> Self {
        Self::with_params(regen_controller::Params::default(), strategy)
    }

    /// As [`Self::new`] with a controller calibration (e.g. for the test-bench motor).
    pub fn with_params(params: regen_controller::Params, strategy: Strategy) -> Self {
        let bus = VirtualBus::new();
        let (plant_tx, plant_rx) = bus.node().split();
        let (ecu_tx, ecu_rx) = bus.node().split();
        let node = EcuNode::with_params(params, strategy, firmware_link::supervision::SupervisorConfig::default());
        Self { plant_tx, plant_rx, ecu_tx, ecu_rx, bus, node, strategy }
    }

    /// The controller node (for its link counters).
    pub fn node(&self) -> &EcuNode {
        &self.node
    }
}

impl EcuPort for BuiltinVirtual {
    fn send(&mut self, frame: &Frame) -> Result<(), BenchError> {
        self.plant_tx.send_now(frame).map_err(|e| BenchError::Link(e.to_string()))
    }

    fn exchange(&mut self, k: u32, now_us: u64, lockstep: bool, out: &mut Vec<Envelope>) -> Result<(), BenchError> {
        self.bus.set_time_us(now_us);
        let mut ticked = None;
        while let Some(env) = self.ecu_rx.try_recv().map_err(|e| BenchError::Link(e.to_string()))? {
            if let Some(step) = self.node.on_frame(now_us, env.frame.id, env.frame.extended, env.frame.data()) {
                ticked = Some(step);
            }
        }
        let frames = match (lockstep, ticked) {
            (true, Some(step)) => self.node.lockstep_step(step),
            (true, None) => {
                return Err(BenchError::Link(format!(
                    "lockstep: the builtin controller saw no PlantStep for step {k}"
                )));
            }
            (false, _) => self.node.tick(now_us),
        };
        for f in frames.iter() {
            self.ecu_tx.send_now(f).map_err(|e| BenchError::Link(e.to_string()))?;
        }
        while let Some(env) = self.plant_rx.try_recv().map_err(|e| BenchError::Link(e.to_string()))? {
            out.push(env);
        }
        Ok(())
    }

    fn stats(&self) -> LinkStats {
        firmware_link::transport::CanTx::stats(&self.plant_tx)
    }

    fn describe(&self) -> String {
        format!("virtual bus, builtin {} controller", self.strategy.name())
    }
}

/// How long to wait for an external controller to show itself.
pub const HEARTBEAT_TIMEOUT: Duration = Duration::from_secs(10);
/// How long a lockstep step may wait for its answer once the controller is running.
pub const STEP_TIMEOUT: Duration = Duration::from_secs(2);

#[cfg(target_os = "linux")]
pub use socketcan_port::SocketCanPort;

#[cfg(target_os = "linux")]
mod socketcan_port {
    use super::*;
    use firmware_link::socketcan::{self, SocketCanRx, SocketCanTx};
    use firmware_link::transport::CanTx;
    use regen_dbc::messages::EcuStatus;

    /// The plant on a SocketCAN interface.
    pub struct SocketCanPort {
        rt: tokio::runtime::Runtime,
        iface: String,
        tx: SocketCanTx,
        rx: SocketCanRx,
        builtin: Option<(SocketCanTx, SocketCanRx, EcuNode, Strategy)>,
        steps_answered: u64,
    }

    fn link(e: firmware_link::LinkError) -> BenchError {
        BenchError::Link(e.to_string())
    }

    impl SocketCanPort {
        /// Opens `iface`; with `builtin`, the reference controller gets its own socket on it.
        pub fn open(iface: &str, builtin: Option<Strategy>) -> Result<Self, BenchError> {
            let rt = tokio::runtime::Builder::new_current_thread()
                .enable_all()
                .build()
                .map_err(|e| BenchError::Link(format!("runtime: {e}")))?;
            let (tx, rx) =
                rt.block_on(async { socketcan::open(iface, &[]) }).map_err(|e| BenchError::Input(e.to_string()))?;
            let builtin = match builtin {
                Some(s) => {
                    let (etx, erx) = rt
                        .block_on(async { socketcan::open(iface, &[]) })
                        .map_err(|e| BenchError::Input(e.to_string()))?;
                    Some((etx, erx, EcuNode::new(s), s))
                }
                None => None,
            };
            Ok(Self { rt, iface: iface.to_string(), tx, rx, builtin, steps_answered: 0 })
        }

        /// Waits for an external controller's heartbeat (EcuStatus) in free-running mode.
        pub fn wait_heartbeat(&mut self, timeout: Duration) -> Result<(), BenchError> {
            let iface = self.iface.clone();
            let rx = &mut self.rx;
            self.rt.block_on(async move {
                let deadline = tokio::time::Instant::now() + timeout;
                loop {
                    match tokio::time::timeout_at(deadline, rx.recv()).await {
                        Err(_) => {
                            return Err(BenchError::Link(format!(
                                "{iface}: no controller heartbeat (EcuStatus {:#x}) within {} s: is the board or regen-ecu running on this interface?",
                                EcuStatus::ID,
                                timeout.as_secs()
                            )));
                        }
                        Ok(Err(e)) => return Err(link(e)),
                        Ok(Ok(env)) if env.frame.id == EcuStatus::ID => return Ok(()),
                        Ok(Ok(_)) => {}
                    }
                }
            })
        }
    }

    impl EcuPort for SocketCanPort {
        fn send(&mut self, frame: &Frame) -> Result<(), BenchError> {
            let tx = &mut self.tx;
            self.rt.block_on(tx.send(frame)).map_err(link)
        }

        fn exchange(&mut self, k: u32, now_us: u64, lockstep: bool, out: &mut Vec<Envelope>) -> Result<(), BenchError> {
            if let Some((etx, erx, node, _)) = &mut self.builtin {
                let mut frames = None;
                // The builtin node reads its socket until it has this step's input (lockstep) or
                // whatever has arrived (free-running).
                self.rt.block_on(async {
                    loop {
                        let env = if lockstep {
                            match tokio::time::timeout(STEP_TIMEOUT, erx.recv()).await {
                                Ok(r) => r.map_err(link)?,
                                Err(_) => {
                                    return Err(BenchError::Link(format!(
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
                        if let Some(step) = node.on_frame(now_us, env.frame.id, env.frame.extended, env.frame.data()) {
                            frames = Some(node.lockstep_step(step));
                            break;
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
            let rx = &mut self.rx;
            if lockstep {
                let timeout =
                    if self.steps_answered == 0 && self.builtin.is_none() { HEARTBEAT_TIMEOUT } else { STEP_TIMEOUT };
                self.rt
                    .block_on(firmware_link::lockstep::wait_answer(rx, k, timeout, |env| out.push(*env)))
                    .map_err(|e| BenchError::Link(e.to_string()))?;
                self.steps_answered += 1;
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

        fn describe(&self) -> String {
            match &self.builtin {
                Some((_, _, _, s)) => format!("SocketCAN {}, builtin {} controller", self.iface, s.name()),
                None => format!("SocketCAN {}, external controller", self.iface),
            }
        }
    }
}
