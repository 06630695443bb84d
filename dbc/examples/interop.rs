//! Test-vector tool for the cantools and C interop checks (`dbc/interop/interop.py` drives it).
//!
//! - `interop check FILE`: every vector (message, id, physical signals, payload hex) must decode to
//!   its physical values with the generated codec, and encoding those values must give its bytes.
//! - `interop generate SEED COUNT`: COUNT seeded random vectors per message, encoded in Rust.

use std::process::ExitCode;

use dbc::messages::{MESSAGES, Message};
use serde_json::{Value, json};

/// splitmix64: a seeded generator with no dependency, enough to pick raw values.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    fn range(&mut self, lo: i64, hi: i64) -> i64 {
        let span = (hi as i128 - lo as i128 + 1) as u128;
        (lo as i128 + (u128::from(self.next()) % span) as i128) as i64
    }
}

fn hex(data: &[u8]) -> String {
    data.iter().map(|b| format!("{b:02X}")).collect()
}

fn unhex(s: &str) -> Option<Vec<u8>> {
    (0..s.len()).step_by(2).map(|i| u8::from_str_radix(s.get(i..i + 2)?, 16).ok()).collect()
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-9 * b.abs().max(1.0)
}

fn check(path: &str) -> Result<usize, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{path}: {e}"))?;
    let vectors: Vec<Value> = serde_json::from_str(&text).map_err(|e| format!("{path}: {e}"))?;
    let mut failures = 0;
    for (i, v) in vectors.iter().enumerate() {
        let id = v["id"].as_u64().ok_or(format!("vector {i}: no id"))? as u32;
        let data = v["data"].as_str().and_then(unhex).ok_or(format!("vector {i}: bad data"))?;
        let signals = v["signals"].as_object().ok_or(format!("vector {i}: no signals"))?;
        let decoded = Message::decode(sid(id)?, &data).map_err(|e| format!("vector {i}: {e}"))?;
        let mut encoded = Message::decode(sid(id)?, &vec![0u8; data.len()]).map_err(|e| format!("vector {i}: {e}"))?;
        for (name, want) in signals {
            let want = want.as_f64().ok_or(format!("vector {i}: {name} not a number"))?;
            match decoded.signal(name) {
                Some(got) if close(got, want) => {}
                got => {
                    failures += 1;
                    eprintln!("vector {i} {}: {name}: decoded {got:?}, cantools says {want}", v["message"]);
                }
            }
            if let Err(e) = encoded.set_signal(name, want) {
                failures += 1;
                eprintln!("vector {i} {}: {name}: encode {want}: {e}", v["message"]);
            }
        }
        if encoded.bytes() != data.as_slice() {
            failures += 1;
            eprintln!(
                "vector {i} {}: encoded {} but cantools encoded {}",
                v["message"],
                hex(encoded.bytes()),
                hex(&data)
            );
        }
    }
    if failures > 0 {
        return Err(format!("{failures} mismatches in {} vectors", vectors.len()));
    }
    Ok(vectors.len())
}

fn generate(seed: u64, count: usize) -> Value {
    let mut rng = Rng(seed);
    let mut out = Vec::new();
    for spec in MESSAGES {
        for _ in 0..count {
            let Ok(mut msg) = Message::decode(spec.id, &vec![0u8; usize::from(spec.dlc)]) else { continue };
            let mut signals = serde_json::Map::new();
            for s in spec.signals {
                let lo = s.layout.raw_of(s.min).round().max(s.layout.raw_min() as f64) as i64;
                let hi = s.layout.raw_of(s.max).round().min(s.layout.raw_max() as f64) as i64;
                let value = s.layout.to_physical(rng.range(lo, hi));
                if msg.set_signal(s.name, value).is_ok() {
                    signals.insert(s.name.into(), json!(value));
                }
            }
            out.push(json!({"message": spec.name, "id": spec.raw_id(), "signals": signals, "data": hex(msg.bytes())}));
        }
    }
    Value::Array(out)
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    match args.iter().map(String::as_str).collect::<Vec<_>>().as_slice() {
        ["check", path] => match check(path) {
            Ok(n) => {
                println!("rust: {n} cantools vectors decode and encode identically");
                ExitCode::SUCCESS
            }
            Err(e) => {
                eprintln!("rust: {e}");
                ExitCode::FAILURE
            }
        },
        ["generate", seed, count] => match (seed.parse(), count.parse()) {
            (Ok(seed), Ok(count)) => {
                println!("{}", generate(seed, count));
                ExitCode::SUCCESS
            }
            _ => {
                eprintln!("usage: interop generate SEED COUNT");
                ExitCode::from(2)
            }
        },
        _ => {
            eprintln!("usage: interop check FILE | interop generate SEED COUNT");
            ExitCode::from(2)
        }
    }
}

/// A standard id from a test vector's number.
fn sid(raw: u32) -> Result<embedded_can::Id, String> {
    u16::try_from(raw)
        .ok()
        .and_then(embedded_can::StandardId::new)
        .map(embedded_can::Id::Standard)
        .ok_or_else(|| format!("id {raw:#x} is not a standard CAN id"))
}
