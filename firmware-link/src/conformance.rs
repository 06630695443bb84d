//! One conformance test body for every transport: the virtual bus runs it in `cargo test`, vcan
//! runs it in the VM tests (`tests/vcan/run`), a real interface can run it with `link-conformance`.
//!
//! Three nodes A, B, C on one bus. What a user expects of vcan:
//! 1. a frame A sends reaches B and C, unchanged (ids 11 and 29 bit, lengths 0..8), in order;
//! 2. A does not receive its own frames;
//! 3. a flood of frames from B (bursts of 100) reaches a reading A complete and in order;
//! 4. receive timestamps never go backwards;
//! 5. a batch (`send_batch`, more frames than one system call takes) arrives whole and in order,
//!    read with `recv_batch` and, where the transport has it, `wait_batch_sync`.

use std::time::Duration;

use crate::frame::{Envelope, Frame};
use crate::transport::{CanRx, CanTx};

/// What the body checked.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Report {
    /// Frames sent in the mixed-frame part.
    pub mixed: usize,
    /// Frames in the flood.
    pub flood: usize,
}

fn mixed_frames() -> Vec<Frame> {
    let mut out = Vec::new();
    for i in 0..120u32 {
        let len = (i % 9) as usize;
        let data: Vec<u8> = (0..len).map(|k| (i as u8).wrapping_mul(31).wrapping_add(k as u8)).collect();
        let (id, ext) = if i % 5 == 4 { (0x1ABC_0000 + i, true) } else { ((i * 37) % 0x800, false) };
        out.extend(Frame::from_raw(id, ext, &data));
    }
    out
}

async fn expect<R: CanRx>(rx: &mut R, want: &Frame, who: &str, i: usize, last: &mut u64) -> Result<(), String> {
    let env: Envelope = tokio::time::timeout(Duration::from_secs(2), rx.recv())
        .await
        .map_err(|_| format!("{who}: frame {i} ({want:?}) not received within 2 s"))?
        .map_err(|e| format!("{who}: receive failed at frame {i}: {e}"))?;
    if env.frame != *want {
        return Err(format!("{who}: frame {i}: got {:?}, sent {want:?}", env.frame));
    }
    if env.time.as_micros() < *last {
        return Err(format!("{who}: timestamps went backwards at frame {i}: {} after {}", env.time.as_micros(), last));
    }
    *last = env.time.as_micros();
    Ok(())
}

/// `recv` behind a reference, so that A's and B's receivers of different types share one loop.
trait DynRecv {
    fn recv_frame(&mut self) -> std::pin::Pin<Box<dyn std::future::Future<Output = Result<Frame, String>> + '_>>;
}

impl<R: CanRx> DynRecv for R {
    fn recv_frame(&mut self) -> std::pin::Pin<Box<dyn std::future::Future<Output = Result<Frame, String>> + '_>> {
        Box::pin(async move { self.recv().await.map(|e| e.frame).map_err(|e| e.to_string()) })
    }
}

fn check_batch(who: &str, got: &[Envelope], sent: &[Frame], last: &mut u64) -> Result<(), String> {
    if got.len() != sent.len() {
        return Err(format!("{who}: {} frames of a batch of {}", got.len(), sent.len()));
    }
    for (i, (env, want)) in got.iter().zip(sent).enumerate() {
        if env.frame != *want {
            return Err(format!("{who}: batch frame {i}: got {:?}, sent {want:?}", env.frame));
        }
        if env.time.as_micros() < *last {
            return Err(format!("{who}: timestamps went backwards at batch frame {i}"));
        }
        *last = env.time.as_micros();
    }
    Ok(())
}

/// Runs the body. `tick` is called after sends for transports whose time must be moved (the
/// virtual bus with a bitrate); pass a no-op otherwise.
pub async fn run<TA, RA, TB, RB, TC, RC>(
    (mut a_tx, mut a_rx): (TA, RA),
    (mut b_tx, mut b_rx): (TB, RB),
    (mut c_tx, mut c_rx): (TC, RC),
    tick: impl Fn(),
) -> Result<Report, String>
where
    TA: CanTx,
    RA: CanRx,
    TB: CanTx,
    RB: CanRx,
    TC: CanTx,
    RC: CanRx,
{
    let frames = mixed_frames();
    for f in &frames {
        a_tx.send(f).await.map_err(|e| format!("A: send {f:?}: {e}"))?;
    }
    tick();
    let (mut tb, mut tc) = (0, 0);
    for (i, f) in frames.iter().enumerate() {
        expect(&mut b_rx, f, "B", i, &mut tb).await?;
        expect(&mut c_rx, f, "C", i, &mut tc).await?;
    }
    // The flood goes out in bursts of 100 with the receiver reading between them: a SocketCAN
    // receive buffer holds a few hundred frames (default rmem), and a receiver that does not read
    // loses the rest in the kernel, as a real one would.
    let flood: Vec<Frame> = (0..2000u32).filter_map(|i| Frame::from_raw(0x123, false, &i.to_le_bytes())).collect();
    let mut ta = 0;
    for (c, chunk) in flood.chunks(100).enumerate() {
        for f in chunk {
            b_tx.send(f).await.map_err(|e| format!("B: flood send: {e}"))?;
        }
        tick();
        for (i, f) in chunk.iter().enumerate() {
            expect(&mut a_rx, f, "A", c * 100 + i, &mut ta).await?;
        }
    }
    // A batch of 45 (SocketCAN: two sendmmsg calls), taken by B in runtime batches and by C
    // with the blocking wait where it has one.
    // C never read the flood: what of it its receive buffer kept goes first.
    while c_rx.try_recv().map_err(|e| format!("C: draining the flood: {e}"))?.is_some() {}
    let batch: Vec<Frame> = mixed_frames().into_iter().take(45).collect();
    a_tx.send_batch(&batch).await.map_err(|e| format!("A: send_batch: {e}"))?;
    tick();
    let mut got = Vec::new();
    while got.len() < batch.len() {
        tokio::time::timeout(Duration::from_secs(2), b_rx.recv_batch(&mut got))
            .await
            .map_err(|_| format!("B: {} of the batch's {} frames received within 2 s", got.len(), batch.len()))?
            .map_err(|e| format!("B: recv_batch: {e}"))?;
    }
    check_batch("B (recv_batch)", &got, &batch, &mut tb)?;
    got.clear();
    let mut sync = true;
    while got.len() < batch.len() {
        let before = got.len();
        match c_rx.wait_batch_sync(2000, true, &mut got) {
            Some(r) => {
                r.map_err(|e| format!("C: wait_batch_sync: {e}"))?;
            }
            None => {
                sync = false;
                tokio::time::timeout(Duration::from_secs(2), c_rx.recv_batch(&mut got))
                    .await
                    .map_err(|_| format!("C: batch not received within 2 s ({} of {})", got.len(), batch.len()))?
                    .map_err(|e| format!("C: recv_batch: {e}"))?;
            }
        }
        if got.len() == before {
            return Err(format!("C: {} of the batch's {} frames received within 2 s", got.len(), batch.len()));
        }
    }
    check_batch(if sync { "C (wait_batch_sync)" } else { "C (recv_batch)" }, &got, &batch, &mut tc)?;
    // Absence decided by an event, not a wait: C sends a marker after everything else, and a bus
    // delivers in order, so a stray own frame would reach A or B before the marker does.
    let marker = Frame::from_raw(0x7AB, false, b"MARK").ok_or("the marker frame")?;
    c_tx.send(&marker).await.map_err(|e| format!("C: send the marker: {e}"))?;
    tick();
    for (who, rx) in [("A", &mut a_rx as &mut dyn DynRecv), ("B", &mut b_rx as &mut dyn DynRecv)] {
        let got = tokio::time::timeout(Duration::from_secs(2), rx.recv_frame())
            .await
            .map_err(|_| format!("{who}: C's marker not received within 2 s"))??;
        if got != marker {
            return Err(format!("{who} received {got:?} before C's marker: a node must not see its own frames"));
        }
    }
    Ok(Report { mixed: frames.len(), flood: flood.len() })
}
