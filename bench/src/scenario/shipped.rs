//! The shipped scenarios, compiled into the binary (`build.rs`): `hilbench run ece15` and
//! `hilbench list` work from any folder, and a CSV cycle a shipped scenario names comes along.

use std::path::Path;

use super::{Scenario, ScenarioError};

include!(concat!(env!("OUT_DIR"), "/shipped.rs"));

/// The folder name a shipped scenario's relative paths resolve against.
pub const DIR: &str = "<shipped>";

/// A shipped file's contents.
pub fn file(name: &str) -> Option<&'static str> {
    FILES.iter().find(|(n, _)| *n == name).map(|(_, t)| *t)
}

/// The shipped scenarios' names (file stems), sorted.
pub fn names() -> impl Iterator<Item = &'static str> {
    FILES.iter().filter_map(|(n, _)| n.strip_suffix(".toml"))
}

/// The shipped scenario `name` (with or without `.toml`), if there is one.
pub fn load(name: &str) -> Option<Result<Scenario, ScenarioError>> {
    let stem = name.strip_suffix(".toml").unwrap_or(name);
    let text = file(&format!("{stem}.toml"))?;
    Some(Scenario::parse(text, &format!("{stem} (shipped)"), Path::new(DIR)))
}

/// What `hilbench run ARG` runs: the file ARG if it exists, else the shipped scenario of that
/// name, else an error naming both.
pub fn resolve(arg: &Path) -> Result<Scenario, ScenarioError> {
    if arg.exists() {
        return Scenario::load(arg);
    }
    let name = arg.to_string_lossy();
    // `ece15`, `ece15.toml`, or the README's `scenarios/ece15.toml` typed in another folder.
    let in_scenarios = arg.parent().is_some_and(|p| p.as_os_str().is_empty() || p.ends_with("scenarios"));
    if in_scenarios
        && let Some(stem) = arg.file_name().map(|f| f.to_string_lossy())
        && let Some(s) = load(&stem)
    {
        return s;
    }
    Err(ScenarioError::whole(
        &name,
        format!(
            "no such file, and no shipped scenario of that name (`hilbench list` shows them: {})",
            names().collect::<Vec<_>>().join(", ")
        ),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_file_of_the_scenarios_folder_is_shipped_and_loads() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios");
        let mut on_disk: Vec<String> = std::fs::read_dir(&dir)
            .expect("scenarios/")
            .filter_map(|e| e.ok()?.file_name().into_string().ok())
            .filter(|n| n.ends_with(".toml") || n.ends_with(".csv"))
            .collect();
        on_disk.sort();
        let shipped: Vec<String> = FILES.iter().map(|(n, _)| n.to_string()).collect();
        assert_eq!(shipped, on_disk);
        for n in names() {
            let s = load(n).expect("shipped").unwrap_or_else(|e| panic!("{n}: {e}"));
            assert_eq!(s.name, n, "a shipped scenario's name is its file's");
        }
        assert!(load("ece15.toml").is_some() && load("no_such").is_none());
    }
}
