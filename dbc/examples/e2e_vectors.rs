//! E2E vectors for the interop check against the `autosar-e2e` package (dbc/interop/e2e_interop.py):
//! `e2e_vectors emit N SEED` prints N frames protected by the bench's profiles as JSON lines;
//! `e2e_vectors check` reads frames protected by the reference from stdin and prints, per line,
//! whether the bench's check accepts them with the same counter.

use std::io::BufRead;

use dbc::e2e::{DataIdMode, E2eCheck, Profile};

fn profile(name: &str, data_id: u16, offset_bytes: u16) -> Option<Profile> {
    let p1 = |mode| Profile::P1 {
        data_id,
        mode,
        crc_offset: offset_bytes * 8,
        counter_offset: offset_bytes * 8 + 8,
        nibble_offset: offset_bytes * 8 + 12,
    };
    Some(match name {
        "p01_both" => p1(DataIdMode::Both),
        "p01_alt" => p1(DataIdMode::Alt),
        "p01_low" => p1(DataIdMode::Low),
        "p01_nibble" => p1(DataIdMode::Nibble),
        "p02" => Profile::P2 { data_ids: core::array::from_fn(|i| (data_id as u8).wrapping_add(i as u8 * 17)) },
        "p05" => Profile::P5 { data_id, offset: offset_bytes * 8 },
        _ => return None,
    })
}

const NAMES: [&str; 6] = ["p01_both", "p01_alt", "p01_low", "p01_nibble", "p02", "p05"];

fn hex(b: &[u8]) -> String {
    b.iter().map(|x| format!("{x:02x}")).collect()
}

fn unhex(s: &str) -> Option<Vec<u8>> {
    (0..s.len()).step_by(2).map(|i| u8::from_str_radix(s.get(i..i + 2)?, 16).ok()).collect()
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    match args.get(1).map(String::as_str) {
        Some("emit") => {
            let n: u64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(1000);
            let mut x: u64 = args.get(3).and_then(|s| s.parse().ok()).unwrap_or(1) | 1;
            let mut next = || {
                x ^= x << 13;
                x ^= x >> 7;
                x ^= x << 17;
                x
            };
            for k in 0..n {
                let name = NAMES[(k % NAMES.len() as u64) as usize];
                let len = 3 + (next() % 6) as usize; // 3..=8 bytes
                // Profile 1's nibble mode needs a 0 high byte's high nibble; Low mode a 0 high byte.
                let mut data_id = (next() & 0xFFFF) as u16;
                if name == "p01_low" {
                    data_id &= 0x00FF;
                }
                if name == "p01_nibble" {
                    data_id &= 0x0FFF;
                }
                let offset = if name == "p02" { 0 } else { (next() % (len as u64 - 2).max(1)) as u16 };
                let offset = if name == "p05" { offset.min(len as u16 - 3) } else { offset.min(len as u16 - 2) };
                let Some(p) = profile(name, data_id, offset) else { continue };
                let mut d: Vec<u8> = (0..len).map(|_| next() as u8).collect();
                let counter = (next() % u64::from(p.counter_modulus())) as u8;
                p.protect(&mut d, counter);
                println!(
                    "{{\"profile\":\"{name}\",\"data_id\":{data_id},\"offset\":{offset},\"counter\":{counter},\"data\":\"{}\"}}",
                    hex(&d)
                );
            }
        }
        Some("check") => {
            // Lines: PROFILE DATA_ID OFFSET COUNTER HEX
            for line in std::io::stdin().lock().lines().map_while(Result::ok) {
                let f: Vec<&str> = line.split_whitespace().collect();
                let (Some(p), Some(c), Some(d)) = (
                    f.first()
                        .zip(f.get(1))
                        .zip(f.get(2))
                        .and_then(|((n, id), off)| profile(n, id.parse().ok()?, off.parse().ok()?)),
                    f.get(3).and_then(|c| c.parse::<u8>().ok()),
                    f.get(4).and_then(|h| unhex(h)),
                ) else {
                    println!("bad line");
                    continue;
                };
                println!("{}", if p.check(&d) == (E2eCheck::Ok { counter: c }) { "ok" } else { "FAIL" });
            }
        }
        _ => eprintln!("usage: e2e_vectors emit N SEED | check"),
    }
}
