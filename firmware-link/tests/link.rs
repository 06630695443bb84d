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
    let frame = firmware_link::frame::Frame::from_raw(0x42, false, &[7]).unwrap();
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

/// The slcan transport against an adapter on a TCP socket: it opens the channel as slcand does,
/// frames go both ways whole even when a line arrives in pieces, the adapter's acknowledgements
/// are skipped, a line that is not slcan is counted and dropped, and a closed connection is an
/// error, not a hang.
#[tokio::test]
async fn slcan_over_tcp_carries_frames_counts_bad_lines_and_reports_a_closed_adapter() {
    use firmware_link::frame::Frame;
    use firmware_link::slcan_tcp;
    use firmware_link::transport::CanTx;
    use tokio::io::{AsyncReadExt, AsyncWriteExt};

    let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
    let addr = listener.local_addr().unwrap().to_string();
    let adapter = tokio::spawn(async move {
        let (mut s, _) = listener.accept().await.unwrap();
        let mut got = Vec::new();
        let mut buf = [0u8; 64];
        // The open sequence, then one frame line.
        while got.iter().filter(|&&b| b == b'\r').count() < 4 {
            let n = s.read(&mut buf).await.unwrap();
            got.extend_from_slice(&buf[..n]);
        }
        let text = String::from_utf8(got).unwrap();
        // An acknowledgement, a line that is not slcan, then the frame back in two pieces.
        s.write_all(b"\rq123\r").await.unwrap();
        s.write_all(b"t1232AB").await.unwrap();
        s.flush().await.unwrap();
        s.write_all(b"CD\r").await.unwrap();
        text
    });
    let (mut tx, mut rx) = slcan_tcp::connect(&addr).await.unwrap();
    let frame = Frame::from_raw(0x123, false, &[0xAB, 0xCD]).unwrap();
    tx.send(&frame).await.unwrap();
    let env = tokio::time::timeout(Duration::from_secs(10), rx.recv()).await.unwrap().unwrap();
    assert_eq!(env.frame, frame);
    assert_eq!(rx.stats().rx_error_frames, 1, "the line q123");
    assert_eq!(rx.stats().rx_frames, 1);
    let sent = adapter.await.unwrap();
    assert_eq!(sent, "C\rS8\rO\rt1232ABCD\r");
    let end = tokio::time::timeout(Duration::from_secs(10), rx.recv()).await.unwrap();
    assert!(end.unwrap_err().to_string().contains("closed the connection"));
}
