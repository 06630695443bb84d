//! An in-process CAN bus with the semantics a user expects of vcan.
//!
//! A frame one node sends is delivered to every other node, in the order sent, and not to the
//! sender. Without a bitrate, delivery is immediate and stamped
//! with the bus clock. With [`VirtualBus::with_bitrate`], frames take their worst-case stuffed
//! length on the wire (the DBC crate's formula), wait while the bus is busy, and contend by
//! arbitration: when the bus frees, the lowest id among waiting frames goes first. Time only moves
//! when the owner calls [`VirtualBus::set_time_us`] (lockstep: simulated time; real time: a
//! clock), so runs are deterministic. Receive queues are bounded like a socket buffer; overflow is
//! counted, never silent.

use std::collections::VecDeque;
use std::sync::{Arc, Mutex, MutexGuard};

use tokio::sync::Notify;

use crate::frame::{Envelope, Frame};
use crate::transport::{BusState, CanRx, CanTx, LinkError, LinkStats};

/// Frames a node's receive queue holds before it overflows.
pub const RX_QUEUE_FRAMES: usize = 4096;

#[derive(Debug)]
struct NodeState {
    queue: VecDeque<Envelope>,
    notify: Arc<Notify>,
    stats: LinkStats,
    bus_off_until_us: Option<u64>,
}

#[derive(Debug, Clone, Copy)]
struct Pending {
    ready_ns: u64,
    seq: u64,
    frame: Frame,
}

#[derive(Debug, Default)]
struct Inner {
    nodes: Vec<NodeState>,
    time_ns: u64,
    bitrate_bps: Option<u32>,
    /// Each node's transmit queue (FIFO, as a SocketCAN queue is).
    pending: Vec<VecDeque<Pending>>,
    busy_until_ns: u64,
    busy_total_ns: u64,
    seq: u64,
    max_wait_ns: u64,
}

impl Inner {
    fn deliver(&mut self, from: usize, frame: Frame, at_ns: u64) {
        let env = Envelope { frame, time_us: at_ns / 1000 };
        for (i, n) in self.nodes.iter_mut().enumerate() {
            if i == from {
                continue;
            }
            if n.queue.len() >= RX_QUEUE_FRAMES {
                n.stats.rx_overflow += 1;
                continue;
            }
            n.queue.push_back(env);
            n.stats.rx_frames += 1;
            n.notify.notify_one();
        }
    }

    fn frame_ns(&self, frame: &Frame, bps: u32) -> u64 {
        let bits = dbc::spec::worst_case_frame_bits(frame.data().len(), frame.extended);
        u64::from(bits) * 1_000_000_000 / u64::from(bps.max(1))
    }

    /// Transmits waiting frames whose transmission completes by `t_ns`.
    fn advance(&mut self, t_ns: u64) {
        let Some(bps) = self.bitrate_bps else { return };
        while let Some(earliest) = self.pending.iter().filter_map(|q| q.front()).map(|p| p.ready_ns).min() {
            let start = self.busy_until_ns.max(earliest);
            // Arbitration: only the oldest frame of each node contends; of those ready when the
            // bus frees, the lowest id wins.
            let Some((node, p)) = self
                .pending
                .iter()
                .enumerate()
                .filter_map(|(i, q)| q.front().map(|p| (i, *p)))
                .filter(|(_, p)| p.ready_ns <= start)
                .min_by_key(|(_, p)| (p.frame.id, p.frame.extended, p.seq))
            else {
                break;
            };
            let dur = self.frame_ns(&p.frame, bps);
            if start + dur > t_ns {
                break;
            }
            self.pending[node].pop_front();
            self.max_wait_ns = self.max_wait_ns.max(start - p.ready_ns);
            self.busy_until_ns = start + dur;
            self.busy_total_ns += dur;
            self.deliver(node, p.frame, start + dur);
        }
    }
}

/// The bus. Clone it to share; every clone is the same bus.
#[derive(Clone, Debug, Default)]
pub struct VirtualBus {
    inner: Arc<Mutex<Inner>>,
}

/// Load figures of a bus with a bitrate.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BusLoadStats {
    /// Share of elapsed time the bus was transmitting.
    pub load: f64,
    /// Longest a frame waited for the bus, µs.
    pub max_wait_us: f64,
    /// Frames waiting now.
    pub waiting: usize,
}

fn lock(m: &Mutex<Inner>) -> MutexGuard<'_, Inner> {
    // A panic while holding the lock cannot leave the queues half-updated in a way that matters
    // more than losing the bus; keep going with the data as it is.
    m.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
}

impl VirtualBus {
    /// A bus with immediate delivery.
    pub fn new() -> Self {
        Self::default()
    }

    /// A bus on which frames take their time on the wire at `bitrate_bps`.
    pub fn with_bitrate(bitrate_bps: u32) -> Self {
        let bus = Self::default();
        lock(&bus.inner).bitrate_bps = Some(bitrate_bps.max(1));
        bus
    }

    /// Attaches a node (it does not see its own frames, as a SocketCAN socket by default).
    pub fn node(&self) -> VirtualNode {
        let mut g = lock(&self.inner);
        g.nodes.push(NodeState {
            queue: VecDeque::new(),
            notify: Arc::new(Notify::new()),
            stats: LinkStats::default(),
            bus_off_until_us: None,
        });
        g.pending.push(VecDeque::new());
        VirtualNode { bus: self.clone(), index: g.nodes.len() - 1 }
    }

    /// Moves the bus clock to `t_us` (never backwards) and transmits what fits until then.
    pub fn set_time_us(&self, t_us: u64) {
        let mut g = lock(&self.inner);
        let t_ns = t_us.saturating_mul(1000).max(g.time_ns);
        g.time_ns = t_ns;
        g.advance(t_ns);
    }

    /// Transmits every waiting frame now, in arbitration order, whatever the clock says: a
    /// lockstep step is one logical instant, and everything sent in it is delivered within it.
    /// The wire time is still accounted ([`Self::load`], the frames' receive stamps), so a step
    /// whose frames need more than the period shows as a wait, not as a lost frame.
    pub fn flush(&self) {
        lock(&self.inner).advance(u64::MAX);
    }

    /// The bus clock, µs.
    pub fn time_us(&self) -> u64 {
        lock(&self.inner).time_ns / 1000
    }

    /// Load so far (meaningful with a bitrate).
    pub fn load(&self) -> BusLoadStats {
        let g = lock(&self.inner);
        BusLoadStats {
            load: if g.time_ns > 0 { g.busy_total_ns as f64 / g.time_ns as f64 } else { 0.0 },
            max_wait_us: g.max_wait_ns as f64 / 1000.0,
            waiting: g.pending.iter().map(VecDeque::len).sum(),
        }
    }
}

/// One node's attachment.
#[derive(Clone, Debug)]
pub struct VirtualNode {
    bus: VirtualBus,
    index: usize,
}

impl VirtualNode {
    /// Transmit and receive halves.
    pub fn split(self) -> (VirtualTx, VirtualRx) {
        let notify = Arc::clone(&lock(&self.bus.inner).nodes[self.index].notify);
        (VirtualTx { node: self.clone() }, VirtualRx { node: self, notify })
    }

    /// Sends without awaiting (the virtual bus never blocks).
    pub fn send_now(&self, frame: &Frame) -> Result<(), LinkError> {
        let mut g = lock(&self.bus.inner);
        let now_us = g.time_ns / 1000;
        let node = &mut g.nodes[self.index];
        if node.bus_off_until_us.is_some_and(|until| now_us < until) {
            node.stats.tx_dropped += 1;
            return Err(LinkError::BusOff);
        }
        node.bus_off_until_us = None;
        node.stats.tx_frames += 1;
        if g.bitrate_bps.is_some() {
            let (ready_ns, seq) = (g.time_ns, g.seq);
            g.seq += 1;
            g.pending[self.index].push_back(Pending { ready_ns, seq, frame: *frame });
            let t = g.time_ns;
            g.advance(t);
        } else {
            let t = g.time_ns;
            g.deliver(self.index, *frame, t);
        }
        Ok(())
    }

    /// Takes the node off the bus until `until_us` (fault injection: bus-off for a duration).
    pub fn set_bus_off_until_us(&self, until_us: u64) {
        lock(&self.bus.inner).nodes[self.index].bus_off_until_us = Some(until_us);
    }

    fn pop(&self) -> Option<Envelope> {
        lock(&self.bus.inner).nodes[self.index].queue.pop_front()
    }

    fn stats(&self) -> LinkStats {
        lock(&self.bus.inner).nodes[self.index].stats
    }

    fn bus_state(&self) -> BusState {
        let g = lock(&self.bus.inner);
        let now_us = g.time_ns / 1000;
        match g.nodes[self.index].bus_off_until_us {
            Some(until) if now_us < until => BusState::BusOff,
            _ => BusState::ErrorActive,
        }
    }
}

/// Transmit half of a virtual node.
#[derive(Debug)]
pub struct VirtualTx {
    node: VirtualNode,
}

impl VirtualTx {
    /// Sends without awaiting.
    pub fn send_now(&self, frame: &Frame) -> Result<(), LinkError> {
        self.node.send_now(frame)
    }
}

impl CanTx for VirtualTx {
    async fn send(&mut self, frame: &Frame) -> Result<(), LinkError> {
        self.node.send_now(frame)
    }

    fn stats(&self) -> LinkStats {
        self.node.stats()
    }
}

/// Receive half of a virtual node.
#[derive(Debug)]
pub struct VirtualRx {
    node: VirtualNode,
    notify: Arc<Notify>,
}

impl CanRx for VirtualRx {
    async fn recv(&mut self) -> Result<Envelope, LinkError> {
        loop {
            if let Some(e) = self.node.pop() {
                return Ok(e);
            }
            // notify_one stores a permit when nobody waits, so a frame delivered between the
            // check and this await still wakes us.
            self.notify.notified().await;
        }
    }

    fn try_recv(&mut self) -> Result<Option<Envelope>, LinkError> {
        Ok(self.node.pop())
    }

    fn bus_state(&self) -> BusState {
        self.node.bus_state()
    }

    fn stats(&self) -> LinkStats {
        self.node.stats()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame(id: u32, n: u8) -> Frame {
        Frame::new(id, false, &[n; 8]).expect("valid frame")
    }

    #[test]
    fn bitrate_model_serialises_frames_and_arbitrates_by_id() {
        let bus = VirtualBus::with_bitrate(1_000_000);
        let (a, b, c) = (bus.node(), bus.node(), bus.node());
        let (_, mut rx) = c.split();
        // Three 8-byte frames queued at t = 0: 135 µs each on the wire at 1 Mbit/s.
        a.send_now(&frame(0x300, 1)).unwrap();
        b.send_now(&frame(0x100, 2)).unwrap();
        a.send_now(&frame(0x200, 3)).unwrap();
        bus.set_time_us(134);
        assert!(rx.try_recv().unwrap().is_none(), "nothing completes before 135 µs");
        bus.set_time_us(1000);
        // Queued at the same instant: A's head (0x300) contends with B's 0x100; B wins. Then A's
        // 0x300 goes before A's 0x200: a node's own frames keep their order.
        let order: Vec<(u32, u64)> =
            std::iter::from_fn(|| rx.try_recv().unwrap()).map(|e| (e.frame.id, e.time_us)).collect();
        assert_eq!(order, vec![(0x100, 135), (0x300, 270), (0x200, 405)]);
        let load = bus.load();
        assert!((load.load - 0.405).abs() < 1e-9, "{load:?}");
        assert_eq!(load.max_wait_us, 270.0);
    }

    #[test]
    fn a_bus_off_node_cannot_send_until_its_time_is_up() {
        let bus = VirtualBus::new();
        let (a, b) = (bus.node(), bus.node());
        let (_, mut rx) = b.split();
        a.set_bus_off_until_us(500);
        assert!(matches!(a.send_now(&frame(1, 0)), Err(LinkError::BusOff)));
        assert_eq!(a.bus_state(), BusState::BusOff);
        bus.set_time_us(500);
        a.send_now(&frame(1, 0)).unwrap();
        assert_eq!(rx.try_recv().unwrap().map(|e| e.frame.id), Some(1));
        assert_eq!(a.stats().tx_dropped, 1);
    }

    #[test]
    fn a_full_receive_queue_counts_what_it_drops() {
        let bus = VirtualBus::new();
        let (a, b) = (bus.node(), bus.node());
        for i in 0..RX_QUEUE_FRAMES + 10 {
            a.send_now(&frame((i % 0x7FF) as u32, 0)).unwrap();
        }
        assert_eq!(b.stats().rx_overflow, 10);
        assert_eq!(b.stats().rx_frames, RX_QUEUE_FRAMES as u64);
    }
}
