//! Generates the typed codec from `regen.dbc` (see `src/codegen.rs` for why a generator of our own).
//! The model and the layout types are the crate's own files, included here so that the build and
//! the run-time checker cannot disagree about a DBC.

#[allow(dead_code, missing_docs)]
#[path = "src/spec.rs"]
mod spec;

#[allow(dead_code, missing_docs)]
#[path = "src/model.rs"]
mod model;

#[allow(dead_code, missing_docs)]
#[path = "src/codegen.rs"]
mod codegen;

use std::path::PathBuf;

fn fnv1a64(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, &b| (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3))
}

fn main() {
    let manifest = PathBuf::from(std::env::var_os("CARGO_MANIFEST_DIR").expect("cargo sets CARGO_MANIFEST_DIR"));
    let dbc_path = manifest.join("regen.dbc");
    println!("cargo:rerun-if-changed={}", dbc_path.display());
    for f in ["src/spec.rs", "src/model.rs", "src/codegen.rs"] {
        println!("cargo:rerun-if-changed={f}");
    }
    let text = std::fs::read_to_string(&dbc_path).unwrap_or_else(|e| panic!("{}: {e}", dbc_path.display()));
    let db = model::Database::parse(&text, "dbc/regen.dbc").unwrap_or_else(|e| panic!("{e}"));
    let (messages, tests) = codegen::generate(&db).unwrap_or_else(|e| panic!("regen.dbc cannot be generated:\n{e}"));
    let out = PathBuf::from(std::env::var_os("OUT_DIR").expect("cargo sets OUT_DIR"));
    let hash = format!(
        "/// FNV-1a 64 of the regen.dbc text the codec was generated from (recorded in run summaries).\npub const DBC_FNV1A64: u64 = {:#018x};\n",
        fnv1a64(text.as_bytes())
    );
    std::fs::write(out.join("messages.rs"), messages + &hash).expect("write messages.rs");
    std::fs::write(out.join("generated_tests.rs"), tests).expect("write generated_tests.rs");
}
