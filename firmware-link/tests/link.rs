//! firmware-link as its users see it: transports that behave like vcan, and a lockstep wait that
//! ends with a clear message. The ECU node over these transports is tested in `ecu/tests`.

#![allow(clippy::unwrap_used)] // test code: a failed unwrap is a failed test

use std::time::Duration;

use firmware_link::transport::CanRx;
use firmware_link::vbus::{LocalBus, VirtualBus};
use firmware_link::{conformance, lockstep};

#[tokio::test]
async fn virtual_bus_passes_the_conformance_body() {
    let bus = VirtualBus::new();
    let r = conformance::run(bus.node().split(), bus.node().split(), bus.node().split(), || {}).await.unwrap();
    assert_eq!((r.mixed, r.flood), (120, 2000));
}

#[tokio::test]
async fn virtual_bus_with_a_bitrate_passes_the_conformance_body() {
    let bus = VirtualBus::with_bitrate(1_000_000);
    let clock = bus.clone();
    // Every call moves the bus clock a second on, enough for any queue here to drain.
    let tick = move || clock.set_time_us(clock.time_us() + 1_000_000);
    conformance::run(bus.node().split(), bus.node().split(), bus.node().split(), tick).await.unwrap();
}

#[tokio::test]
async fn local_bus_passes_the_conformance_body() {
    let bus = LocalBus::new();
    let r = conformance::run(bus.node(), bus.node(), bus.node(), || {}).await.unwrap();
    assert_eq!((r.mixed, r.flood), (120, 2000));
}

#[tokio::test]
async fn local_bus_with_a_bitrate_passes_the_conformance_body() {
    let bus = LocalBus::with_bitrate(1_000_000);
    let clock = bus.clone();
    let tick = move || clock.set_time_us(clock.time_us() + 1_000_000);
    conformance::run(bus.node(), bus.node(), bus.node(), tick).await.unwrap();
}

/// A receiver parked in `recv` on the local bus is woken by the frame that arrives (the only
/// wake-up the local bus ever makes).
#[tokio::test]
async fn a_parked_local_receiver_wakes_when_a_frame_arrives() {
    let bus = LocalBus::new();
    let (a_tx, _a_rx) = bus.node();
    let (_b_tx, mut b_rx) = bus.node();
    let frame = firmware_link::frame::Frame::new(0x42, false, &[7]).unwrap();
    let local = tokio::task::LocalSet::new();
    local
        .run_until(async move {
            // A task of its own, polled again only if the delivery wakes it.
            let receiver = tokio::task::spawn_local(async move { b_rx.recv().await });
            tokio::task::yield_now().await; // the receiver runs, finds nothing and parks
            a_tx.send_now(&frame).unwrap();
            let got = tokio::time::timeout(std::time::Duration::from_secs(10), receiver)
                .await
                .expect("the parked receiver was never woken");
            assert_eq!(got.unwrap().unwrap().frame, frame);
        })
        .await;
}

#[tokio::test]
async fn a_missing_answer_fails_the_step_with_a_clear_message() {
    let bus = VirtualBus::new();
    let (_plant_tx, mut plant_rx) = bus.node().split();
    let err = lockstep::wait_answer(&mut plant_rx, 7, Duration::from_millis(50), |_| {}).await.unwrap_err();
    assert!(err.to_string().contains("no EcuFast answering step 7 within 50 ms"), "{err}");
}
