//! The transport conformance body on a SocketCAN interface: three sockets on IFACE as nodes A, B
//! and C. `link-conformance --iface vcan0` (run by tests/vcan/suite.sh in the VM tests).

use std::process::ExitCode;

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().collect();
    let iface = match args.iter().position(|a| a == "--iface").and_then(|i| args.get(i + 1)) {
        Some(i) => i.clone(),
        None => {
            eprintln!("usage: link_conformance --iface IFACE");
            return ExitCode::from(2);
        }
    };
    run(&iface)
}

#[cfg(target_os = "linux")]
fn run(iface: &str) -> ExitCode {
    let rt = match tokio::runtime::Builder::new_current_thread().enable_all().build() {
        Ok(rt) => rt,
        Err(e) => {
            eprintln!("link_conformance: {e}");
            return ExitCode::from(2);
        }
    };
    let _in_runtime = rt.enter();
    let open = || firmware_link::socketcan::open(iface, &[]);
    let (a, b, c) = match (open(), open(), open()) {
        (Ok(a), Ok(b), Ok(c)) => (a, b, c),
        (Err(e), _, _) | (_, Err(e), _) | (_, _, Err(e)) => {
            eprintln!("link_conformance: {e}");
            return ExitCode::from(2);
        }
    };
    match rt.block_on(firmware_link::conformance::run(a, b, c, || {})) {
        Ok(r) => {
            println!(
                "link_conformance: {iface}: {} mixed frames to two receivers and a {}-frame flood, in order, unchanged, not echoed",
                r.mixed, r.flood
            );
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("link_conformance: {iface}: {e}");
            ExitCode::FAILURE
        }
    }
}

#[cfg(not(target_os = "linux"))]
fn run(_: &str) -> ExitCode {
    eprintln!("link_conformance: SocketCAN needs Linux");
    ExitCode::from(2)
}
