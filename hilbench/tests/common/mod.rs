//! Helpers shared by the CLI tests.

use std::process::{Child, Output};
use std::sync::mpsc;
use std::time::Duration;

/// The child's output once it exits, waited for on a thread (its exit is the event, not a poll);
/// if it has not exited within `limit`, it is killed and the test fails naming `what`.
pub fn exits_within(child: Child, limit: Duration, what: &str) -> Output {
    let pid = child.id();
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        let _ = tx.send(child.wait_with_output());
    });
    match rx.recv_timeout(limit) {
        Ok(out) => out.expect("waiting for the child"),
        Err(_) => {
            let _ = std::process::Command::new("kill").args(["-9", &pid.to_string()]).status();
            panic!("{what}: still running after {limit:?}");
        }
    }
}
