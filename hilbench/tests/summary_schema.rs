//! The shape of `summary.json` (docs/summary.md) is pinned: its key paths are compared with
//! `summary_keys.txt`. A change to the schema must change that file (and the doc) on purpose;
//! `HILBENCH_BLESS=1` rewrites it.

#![allow(clippy::unwrap_used)] // test code: a failed unwrap is a failed test

use std::path::PathBuf;
use std::process::Command;

fn paths(prefix: &str, v: &serde_json::Value, out: &mut Vec<String>) {
    match v {
        serde_json::Value::Object(m) => {
            for (k, v) in m {
                let p = if prefix.is_empty() { k.clone() } else { format!("{prefix}.{k}") };
                // Metric names are data, not schema: one level only.
                if prefix == "metrics" {
                    out.push(p);
                } else {
                    paths(&p, v, out);
                }
            }
        }
        serde_json::Value::Array(a) => {
            if let Some(first) = a.first() {
                paths(&format!("{prefix}[]"), first, out);
            } else {
                out.push(format!("{prefix}[]"));
            }
        }
        _ => out.push(prefix.to_string()),
    }
}

#[test]
fn the_summary_schema_is_the_documented_one() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..");
    let out = std::env::temp_dir().join(format!("hilbench-schema-{}", std::process::id()));
    let o = Command::new(env!("CARGO_BIN_EXE_hilbench"))
        .args(["run", "scenarios/brake_30kph_z03.toml", "--no-frames", "--out", out.to_str().unwrap()])
        .current_dir(&root)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let mut keys = Vec::new();
    paths("", &s, &mut keys);
    keys.sort();
    let got = keys.join("\n") + "\n";
    let snapshot = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/summary_keys.txt");
    if std::env::var_os("HILBENCH_BLESS").is_some() {
        std::fs::write(&snapshot, &got).unwrap();
    }
    assert_eq!(
        got,
        std::fs::read_to_string(&snapshot).unwrap(),
        "summary.json's schema changed: update docs/summary.md and rerun with HILBENCH_BLESS=1"
    );
    let _ = std::fs::remove_dir_all(&out);
}
