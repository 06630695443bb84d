//! The command lines the documentation shows are ones the binary takes (issue 38): every
//! `hilbench SUBCOMMAND … --option` written in README.md or docs/*.md, in a code span or a code
//! block, names a subcommand that exists and options that its `--help` lists. A renamed or
//! removed option fails here, with the file and line that still uses it.

#![allow(clippy::unwrap_used)] // test code: a failed unwrap is a failed test

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap().to_path_buf()
}

/// Subcommand paths that take their own options (`sweep merge` is `sweep`'s).
const NESTED: [(&str, &str); 3] = [("dbc", "check"), ("map", "check"), ("sweep", "merge")];

/// Every `hilbench …` command line of a Markdown text: (line number, words after `hilbench`).
/// A command ends at a closing backtick, a comment, a pipe or the end of its line.
fn command_lines(text: &str) -> Vec<(usize, Vec<String>)> {
    let mut found = Vec::new();
    let mut in_block = false;
    for (i, line) in text.lines().enumerate() {
        if line.trim_start().starts_with("```") {
            in_block = !in_block;
            continue;
        }
        let mut rest = line;
        while let Some(at) = rest.find("hilbench ") {
            let before = &rest[..at];
            let after = &rest[at + "hilbench ".len()..];
            rest = after;
            // A command, not a path (`target/release/hilbench` is one too) or a word in prose:
            // in a block, or right after an opening backtick.
            let starts = before.is_empty() || before.ends_with('`') || before.ends_with('/') || before.ends_with(' ');
            let in_span = before.matches('`').count() % 2 == 1;
            if !starts || !(in_block || in_span) {
                continue;
            }
            let end = after.find(['`', '#', '|', '&', ';']).unwrap_or(after.len());
            let words: Vec<String> = after[..end].split_whitespace().map(str::to_string).collect();
            if words.first().is_some_and(|w| w.chars().all(|c| c.is_ascii_lowercase())) {
                found.push((i + 1, words));
            }
        }
    }
    found
}

fn help(path: &[&str]) -> Option<String> {
    let o = Command::new(env!("CARGO_BIN_EXE_hilbench")).args(path).arg("--help").output().unwrap();
    o.status.success().then(|| String::from_utf8_lossy(&o.stdout).into_owned())
}

#[test]
fn every_documented_command_line_names_a_subcommand_and_options_the_binary_takes() {
    let mut files = vec![root().join("README.md")];
    let mut docs: Vec<PathBuf> = std::fs::read_dir(root().join("docs"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "md"))
        .collect();
    docs.sort();
    files.extend(docs);

    let mut helps: BTreeMap<Vec<String>, Option<String>> = BTreeMap::new();
    let mut problems = Vec::new();
    let mut checked = 0;
    for file in &files {
        let text = std::fs::read_to_string(file).unwrap();
        let name = file.strip_prefix(root()).unwrap().display().to_string();
        for (line, words) in command_lines(&text) {
            let mut path = vec![words[0].clone()];
            if let Some(second) = words.get(1)
                && NESTED.iter().any(|(a, b)| *a == words[0] && b == second)
            {
                path.push(second.clone());
            }
            let h =
                helps.entry(path.clone()).or_insert_with(|| help(&path.iter().map(String::as_str).collect::<Vec<_>>()));
            let Some(h) = h else {
                problems.push(format!("{name}:{line}: `hilbench {}` is no subcommand", path.join(" ")));
                continue;
            };
            // `[--out DIR]`, `--bus=…`, `(--quick)`: the option's own name.
            for w in words.iter().map(|w| w.trim_start_matches(['[', '('])).filter(|w| w.starts_with("--")) {
                let opt = w.split(['=', '[', ']', ',', '.', ')', ':']).next().unwrap();
                if opt.len() > 2 && !h.contains(&format!("{opt} ")) && !h.contains(&format!("{opt}\n")) {
                    problems.push(format!("{name}:{line}: `hilbench {}` has no option {opt}", path.join(" ")));
                }
            }
            checked += 1;
        }
    }
    // The documentation shows dozens of command lines; a parser that finds none checks nothing.
    assert!(checked >= 30, "only {checked} command lines found");
    assert!(problems.is_empty(), "{} problems:\n{}", problems.len(), problems.join("\n"));
}

#[test]
fn the_parser_finds_commands_in_spans_and_blocks_but_not_in_prose_or_output() {
    let text = "Run `hilbench run ece15 --live` or\n```\nhilbench list --dir x   # comment --nope\n```\n\
                the hilbench binary, hilbench: error: x, `target/release/hilbench decode LOG | head`";
    let found = command_lines(text);
    let words: Vec<String> = found.iter().map(|(l, w)| format!("{l}:{}", w.join(" "))).collect();
    assert_eq!(words, ["1:run ece15 --live", "3:list --dir x", "5:decode LOG"]);
}
