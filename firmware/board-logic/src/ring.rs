//! A single-producer, single-consumer ring of `Copy` items, lock-free: the CAN receive interrupts
//! push, the main loop pops, and neither waits for the other.
//!
//! The producer owns `head`, the consumer `tail`; each publishes its index with Release after
//! touching the slot and reads the other's with Acquire, so a slot is never read while written.
//! One slot stays empty to tell full from empty. A push into a full ring is refused and counted
//! (`overflows`): the newest frame is the one lost, which the node's supervision then sees as a
//! lost frame (its alive counter skips).
//!
//! Contract: at most one context pushes at a time and at most one pops at a time. On the board
//! the two receive-FIFO interrupts share one priority, so neither preempts the other: together
//! they are one producer.
#![allow(unsafe_code)]

use core::cell::UnsafeCell;
use core::mem::MaybeUninit;
use core::sync::atomic::{AtomicU32, AtomicUsize, Ordering};

/// A ring of `N − 1` usable slots.
pub struct Ring<T: Copy, const N: usize> {
    slots: [UnsafeCell<MaybeUninit<T>>; N],
    head: AtomicUsize,
    tail: AtomicUsize,
    overflows: AtomicU32,
}

// SAFETY: a slot is written only by the producer while it is outside [tail, head) and read only by
// the consumer while inside it; the indices are published with Release and read with Acquire, so
// the two never touch one slot at once (the single-producer, single-consumer contract above).
unsafe impl<T: Copy + Send, const N: usize> Sync for Ring<T, N> {}

impl<T: Copy, const N: usize> Ring<T, N> {
    /// An empty ring (usable in a `static`).
    pub const fn new() -> Self {
        assert!(N >= 2, "a ring needs two slots: one stays empty");
        Self {
            slots: [const { UnsafeCell::new(MaybeUninit::uninit()) }; N],
            head: AtomicUsize::new(0),
            tail: AtomicUsize::new(0),
            overflows: AtomicU32::new(0),
        }
    }

    /// Producer: appends `item`, or gives it back when the ring is full (counted).
    pub fn push(&self, item: T) -> Result<(), T> {
        let head = self.head.load(Ordering::Relaxed);
        let next = (head + 1) % N;
        if next == self.tail.load(Ordering::Acquire) {
            self.overflows.fetch_add(1, Ordering::Relaxed);
            return Err(item);
        }
        // SAFETY: `head` is outside [tail, head): the consumer does not read it until the store
        // below publishes it.
        unsafe { (*self.slots[head].get()).write(item) };
        self.head.store(next, Ordering::Release);
        Ok(())
    }

    /// Consumer: the oldest item.
    pub fn pop(&self) -> Option<T> {
        let tail = self.tail.load(Ordering::Relaxed);
        if tail == self.head.load(Ordering::Acquire) {
            return None;
        }
        // SAFETY: `tail` is inside [tail, head), written and published by the producer, which
        // does not write it again until the store below hands it back.
        let item = unsafe { (*self.slots[tail].get()).assume_init() };
        self.tail.store((tail + 1) % N, Ordering::Release);
        Some(item)
    }

    /// Items waiting.
    pub fn len(&self) -> usize {
        let (h, t) = (self.head.load(Ordering::Acquire), self.tail.load(Ordering::Acquire));
        (h + N - t) % N
    }

    /// Nothing waiting.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Pushes refused because the ring was full.
    pub fn overflows(&self) -> u32 {
        self.overflows.load(Ordering::Relaxed)
    }
}

impl<T: Copy, const N: usize> Default for Ring<T, N> {
    fn default() -> Self {
        Self::new()
    }
}

#[cfg(test)]
mod tests {
    extern crate std;
    use std::sync::Arc;
    use std::vec::Vec;

    use super::*;

    #[test]
    fn fifo_order_and_a_full_ring_refuses_the_newest() {
        let r: Ring<u32, 4> = Ring::new();
        assert_eq!(r.pop(), None);
        for i in 0..3 {
            assert_eq!(r.push(i), Ok(()));
        }
        assert_eq!(r.push(9), Err(9));
        assert_eq!((r.len(), r.overflows()), (3, 1));
        assert_eq!((r.pop(), r.pop()), (Some(0), Some(1)));
        r.push(3).expect("room");
        r.push(4).expect("room");
        let rest: Vec<u32> = core::iter::from_fn(|| r.pop()).collect();
        assert_eq!(rest, [2, 3, 4]);
        assert!(r.is_empty());
    }

    #[test]
    fn a_producer_thread_and_a_consumer_thread_lose_and_reorder_nothing() {
        // The board's contract with real concurrency: every item pushed is popped once, in order.
        let r: Arc<Ring<u64, 16>> = Arc::new(Ring::new());
        let p = Arc::clone(&r);
        let n = 200_000u64;
        let producer = std::thread::spawn(move || {
            let mut i = 0;
            // bounded: n pushes succeed, the consumer empties the ring.
            while i < n {
                if p.push(i).is_ok() {
                    i += 1;
                } else {
                    std::thread::yield_now();
                }
            }
        });
        let mut next = 0;
        // bounded: n items come, the producer pushes them.
        while next < n {
            match r.pop() {
                Some(v) => {
                    assert_eq!(v, next);
                    next += 1;
                }
                None => std::thread::yield_now(),
            }
        }
        producer.join().expect("producer");
        assert!(r.is_empty());
    }
}
