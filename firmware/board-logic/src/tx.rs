//! Non-blocking transmission through a bxCAN's three mailboxes.
//!
//! The node hands over a step's frames at once and must never wait for the bus: with nobody to
//! acknowledge, a bxCAN mailbox retries for ever and all three fill within one step. The policy:
//!
//! - **Newest wins per identifier.** Every frame the node sends is cyclic, so a newer frame of an
//!   id supersedes an older one: a frame pushed while one of its id is still queued replaces it
//!   (counted `replaced`), and a mailbox still holding an older frame of an id the queue has a
//!   newer one of is asked to abort it (ABRQ; counted `aborted` once the mailbox confirms the
//!   abort, or `sent` if the frame made it out first).
//! - **Order.** The queue is first in, first out, a replaced frame taking the back, and the
//!   mailboxes are loaded in queue order with the bxCAN in FIFO transmit order (MCR.TXFP), so the
//!   frames go out in the order the node made them: EcuFast last in lockstep.
//! - **Full queue.** A frame that finds the queue full of other ids is dropped (counted
//!   `dropped`). With the node's four ids and [`QUEUE`] slots it cannot happen; the counter says
//!   if a change made it.
//!
//! The board calls [`TxScheduler::push`] from the main loop and [`TxScheduler::service`] every
//! pass with what the mailboxes report, and carries out the returned [`Plan`].

/// Frames the software queue holds.
pub const QUEUE: usize = 8;

/// A frame as a bxCAN mailbox holds it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TxFrame {
    /// CAN_TIxR without TXRQ: standard id << 21, or extended id << 3 | IDE (bit 2); RTR bit 1.
    pub id_reg: u32,
    /// Data length, 0..=8.
    pub dlc: u8,
    /// Payload (bytes past `dlc` are zero).
    pub data: [u8; 8],
}

impl TxFrame {
    /// A data frame with an 11-bit id.
    pub fn standard(id: u16, data: &[u8]) -> Self {
        Self::with_id_reg(u32::from(id & 0x7FF) << 21, data)
    }

    /// A data frame with a 29-bit id.
    pub fn extended(id: u32, data: &[u8]) -> Self {
        Self::with_id_reg(((id & 0x1FFF_FFFF) << 3) | 0b100, data)
    }

    fn with_id_reg(id_reg: u32, data: &[u8]) -> Self {
        let n = data.len().min(8);
        let mut d = [0u8; 8];
        d[..n].copy_from_slice(&data[..n]);
        Self { id_reg, dlc: n as u8, data: d }
    }

    /// CAN_TDLxR (bytes 0–3) and CAN_TDHxR (bytes 4–7).
    pub fn data_words(&self) -> (u32, u32) {
        let d = self.data;
        (u32::from_le_bytes([d[0], d[1], d[2], d[3]]), u32::from_le_bytes([d[4], d[5], d[6], d[7]]))
    }
}

/// What one push did.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Queued {
    /// Added at the back.
    Added,
    /// A queued frame of the same id was removed; this one is at the back.
    Replaced,
    /// The queue was full of other ids: this frame was not queued.
    Dropped,
}

/// What a mailbox reports (CAN_TSR).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct MailboxStatus {
    /// TMEx: the mailbox is empty (its frame went out, or was aborted, or there was none).
    pub empty: bool,
    /// TXOKx: the last request completed with a successful transmission.
    pub tx_ok: bool,
}

/// Transmission counters since power-up.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct TxCounters {
    /// Frames the node handed over.
    pub pushed: u32,
    /// Queued frames superseded by a newer frame of their id before reaching a mailbox.
    pub replaced: u32,
    /// Frames refused because the queue was full.
    pub dropped: u32,
    /// Frames transmitted (TXOK).
    pub sent: u32,
    /// Mailbox frames aborted for a newer frame of their id.
    pub aborted: u32,
    /// Mailbox requests that ended without TXOK and without our abort (the bxCAN only gives up
    /// with automatic retransmission off, or when its initialisation is re-entered).
    pub failed: u32,
    /// Abort requests made.
    pub abort_requests: u32,
}

#[derive(Clone, Copy, Debug, Default)]
struct Slot {
    /// The id of the frame loaded into the mailbox, until the mailbox reports it done.
    id_reg: Option<u32>,
    abort_requested: bool,
}

/// What the board must do to the mailboxes after [`TxScheduler::service`], in this order:
/// acknowledge the completed requests (write RQCPx), request the aborts (ABRQx), then load the
/// frames and set TXRQ in the order given.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Plan {
    /// Mailboxes whose completed request is to be acknowledged.
    pub ack: [bool; 3],
    /// Mailboxes to ask to abort.
    pub abort: [bool; 3],
    /// Frames to load, in send order: (mailbox, frame).
    pub load: [Option<(usize, TxFrame)>; 3],
}

/// The queue and the three mailboxes' bookkeeping.
#[derive(Clone, Debug, Default)]
pub struct TxScheduler {
    queue: [Option<TxFrame>; QUEUE],
    len: usize,
    slots: [Slot; 3],
    counters: TxCounters,
}

impl TxScheduler {
    /// Empty.
    pub fn new() -> Self {
        Self::default()
    }

    /// Counters so far.
    pub fn counters(&self) -> TxCounters {
        self.counters
    }

    /// Frames waiting for a mailbox.
    pub fn queued(&self) -> usize {
        self.len
    }

    /// Mailboxes holding a frame the scheduler loaded and has not seen completed.
    pub fn in_flight(&self) -> usize {
        self.slots.iter().filter(|s| s.id_reg.is_some()).count()
    }

    /// Queues a frame (never waits).
    pub fn push(&mut self, f: TxFrame) -> Queued {
        self.counters.pushed = self.counters.pushed.wrapping_add(1);
        let same = self.queue[..self.len].iter().position(|q| q.is_some_and(|q| q.id_reg == f.id_reg));
        let result = match same {
            Some(i) => {
                self.queue.copy_within(i + 1..self.len, i);
                self.len -= 1;
                self.counters.replaced = self.counters.replaced.wrapping_add(1);
                Queued::Replaced
            }
            None if self.len == QUEUE => {
                self.counters.dropped = self.counters.dropped.wrapping_add(1);
                return Queued::Dropped;
            }
            None => Queued::Added,
        };
        self.queue[self.len] = Some(f);
        self.len += 1;
        result
    }

    fn pop_front(&mut self) -> Option<TxFrame> {
        if self.len == 0 {
            return None;
        }
        let f = self.queue[0];
        self.queue.copy_within(1..self.len, 0);
        self.len -= 1;
        self.queue[self.len] = None;
        f
    }

    fn queue_has(&self, id_reg: u32) -> bool {
        self.queue[..self.len].iter().any(|q| q.is_some_and(|q| q.id_reg == id_reg))
    }

    /// One pass over the mailboxes as `status` reports them now.
    pub fn service(&mut self, status: [MailboxStatus; 3]) -> Plan {
        let mut plan = Plan::default();
        let c = &mut self.counters;
        for (m, (slot, st)) in self.slots.iter_mut().zip(status).enumerate() {
            if slot.id_reg.is_some() && st.empty {
                if st.tx_ok {
                    c.sent = c.sent.wrapping_add(1);
                } else if slot.abort_requested {
                    c.aborted = c.aborted.wrapping_add(1);
                } else {
                    c.failed = c.failed.wrapping_add(1);
                }
                plan.ack[m] = true;
                *slot = Slot::default();
            }
        }
        for m in 0..3 {
            let slot = self.slots[m];
            if let Some(id) = slot.id_reg
                && !slot.abort_requested
                && self.queue_has(id)
            {
                plan.abort[m] = true;
                self.slots[m].abort_requested = true;
                self.counters.abort_requests = self.counters.abort_requests.wrapping_add(1);
            }
        }
        let mut n = 0;
        for (m, st) in status.iter().enumerate() {
            if self.slots[m].id_reg.is_none() && st.empty {
                let Some(f) = self.pop_front() else { break };
                self.slots[m] = Slot { id_reg: Some(f.id_reg), abort_requested: false };
                plan.load[n] = Some((m, f));
                n += 1;
            }
        }
        plan
    }
}

#[cfg(test)]
mod tests {
    extern crate std;
    use std::vec::Vec;

    use super::*;

    /// Three mailboxes as the bxCAN keeps them, in FIFO transmit order (TXFP): a request is a
    /// sequence number; the bus takes the oldest pending one when it is up; an abort empties a
    /// mailbox at once (the frame was not being transmitted).
    #[derive(Default)]
    struct Mailboxes {
        held: [Option<(u64, TxFrame)>; 3],
        ok: [bool; 3],
        seq: u64,
        wire: Vec<TxFrame>,
    }

    impl Mailboxes {
        fn status(&self) -> [MailboxStatus; 3] {
            core::array::from_fn(|m| MailboxStatus { empty: self.held[m].is_none(), tx_ok: self.ok[m] })
        }

        fn apply(&mut self, p: Plan) {
            for m in 0..3 {
                if p.ack[m] {
                    self.ok[m] = false;
                }
                if p.abort[m] && self.held[m].is_some() {
                    self.held[m] = None;
                    self.ok[m] = false;
                }
            }
            for (m, f) in p.load.into_iter().flatten() {
                assert!(self.held[m].is_none(), "loaded a full mailbox");
                self.seq += 1;
                self.held[m] = Some((self.seq, f));
            }
        }

        /// Services and transmits until nothing is queued or pending (at most 100 rounds).
        fn drain(&mut self, s: &mut TxScheduler) {
            for _ in 0..100 {
                self.apply(s.service(self.status()));
                if !self.transmit_one() && s.queued() == 0 && s.in_flight() == 0 {
                    return;
                }
            }
            panic!("did not drain");
        }

        /// The bus transmits the oldest pending frame.
        fn transmit_one(&mut self) -> bool {
            let oldest = (0..3).filter(|&m| self.held[m].is_some()).min_by_key(|&m| self.held[m].map(|h| h.0));
            let Some(m) = oldest else { return false };
            let (_, f) = self.held[m].take().expect("pending");
            self.ok[m] = true;
            self.wire.push(f);
            true
        }
    }

    fn frame(id: u16, tag: u8) -> TxFrame {
        TxFrame::standard(id, &[tag])
    }

    const FAST: u16 = 0x100;
    const BRAKE: u16 = 0x110;
    const STATUS: u16 = 0x120;
    const INFO: u16 = 0x121;

    #[test]
    fn a_step_goes_out_in_the_order_it_was_made() {
        let (mut s, mut mb) = (TxScheduler::new(), Mailboxes::default());
        for step in 0..50u8 {
            for id in [BRAKE, STATUS, FAST] {
                assert_eq!(s.push(frame(id, step)), Queued::Added);
            }
            mb.drain(&mut s);
        }
        let ids: Vec<u32> = mb.wire.iter().map(|f| f.id_reg >> 21).collect();
        assert_eq!(ids.len(), 150);
        assert!(ids.chunks(3).all(|c| c == [0x110, 0x120, 0x100]), "{ids:x?}");
        let c = s.counters();
        assert_eq!((c.sent, c.replaced, c.aborted, c.dropped, c.failed), (150, 0, 0, 0, 0));
    }

    #[test]
    fn with_nobody_acknowledging_nothing_blocks_and_the_newest_of_each_id_waits() {
        let (mut s, mut mb) = (TxScheduler::new(), Mailboxes::default());
        // A bus without ACK: the mailboxes never complete. 1000 steps of three frames and a heartbeat.
        for step in 0..1000u32 {
            for id in [BRAKE, STATUS, FAST, INFO] {
                s.push(frame(id, step as u8));
            }
            mb.apply(s.service(mb.status()));
        }
        // Three mailboxes hold the first three frames' successors after aborts; the queue holds at
        // most one frame per id, the newest.
        assert!(s.queued() <= 4);
        let c = s.counters();
        assert_eq!(c.dropped, 0);
        assert_eq!(c.pushed, 4000);
        assert!(c.aborted > 0 && c.replaced > 0, "{c:?}");
        // The bus comes back: what goes out is the newest of each id, each once.
        mb.drain(&mut s);
        let mut ids: Vec<u32> = mb.wire.iter().map(|f| f.id_reg >> 21).collect();
        assert!(mb.wire.iter().all(|f| f.data[0] == (999u32 as u8)), "{:?}", mb.wire);
        ids.sort();
        assert_eq!(ids, [0x100, 0x110, 0x120, 0x121]);
        let c = s.counters();
        // Every frame handed over is accounted for exactly once.
        assert_eq!(c.sent + c.replaced + c.aborted + c.dropped, c.pushed, "{c:?}");
    }

    #[test]
    fn a_full_queue_of_other_ids_drops_the_new_frame_and_counts_it() {
        let mut s = TxScheduler::new();
        for id in 0..QUEUE as u16 {
            assert_eq!(s.push(frame(0x200 + id, 0)), Queued::Added);
        }
        assert_eq!(s.push(frame(0x300, 0)), Queued::Dropped);
        assert_eq!(s.push(frame(0x200, 1)), Queued::Replaced);
        assert_eq!(s.counters().dropped, 1);
        // The replaced frame went to the back.
        let mut mb = Mailboxes::default();
        mb.apply(s.service(mb.status()));
        let loaded: Vec<u32> = mb.held.iter().flatten().map(|h| h.1.id_reg >> 21).collect();
        assert_eq!(loaded, [0x201, 0x202, 0x203]);
    }

    #[test]
    fn a_frame_that_went_out_before_its_abort_counts_as_sent() {
        let (mut s, mut mb) = (TxScheduler::new(), Mailboxes::default());
        s.push(frame(FAST, 1));
        mb.apply(s.service(mb.status()));
        s.push(frame(FAST, 2));
        let p = s.service(mb.status());
        assert!(p.abort[0]);
        // The frame is on the wire: the abort has no effect, the mailbox reports TXOK.
        mb.transmit_one();
        mb.apply(Plan { abort: [false; 3], ..p });
        mb.drain(&mut s);
        let c = s.counters();
        assert_eq!((c.sent, c.aborted, c.abort_requests), (2, 0, 1), "{c:?}");
    }

    #[test]
    fn mailbox_words_are_little_endian_and_ids_in_tir_layout() {
        let f = TxFrame::standard(0x7FF, &[1, 2, 3, 4, 5]);
        assert_eq!(f.id_reg, 0x7FF << 21);
        assert_eq!(f.dlc, 5);
        assert_eq!(f.data_words(), (0x0403_0201, 0x05));
        assert_eq!(TxFrame::extended(0x1ABC_DEF0, &[]).id_reg, (0x1ABC_DEF0 << 3) | 4);
    }
}
