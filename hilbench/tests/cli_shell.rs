//! What users of a command line expect of it: `--version` with the versions a board must match,
//! shell completions and man pages generated from the same clap definitions as the parser (so they
//! cannot list an option the binary lacks, or miss one it has).

use std::process::{Command, Output};

fn hilbench(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_hilbench")).args(args).output().expect("hilbench runs")
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// The subcommands `hilbench --help` lists.
fn subcommands() -> Vec<String> {
    let help = stdout(&hilbench(&["--help"]));
    let list = help.split("Commands:").nth(1).expect("a Commands section").split("Options:").next().unwrap_or("");
    let names: Vec<String> = list
        .lines()
        .filter_map(|l| l.strip_prefix("  ")?.split_whitespace().next().map(str::to_string))
        .filter(|n| n != "help")
        .collect();
    assert!(names.len() >= 10, "{names:?} from\n{help}");
    names
}

#[test]
fn version_names_the_message_set_and_the_session_protocol() {
    for flag in ["--version", "-V"] {
        let o = hilbench(&[flag]);
        assert_eq!(o.status.code(), Some(0));
        let (m, n) = dbc::messages::MESSAGE_SET_VERSION;
        let (p, q) = ecu::session::PROTOCOL_VERSION;
        assert_eq!(
            stdout(&o).trim(),
            format!("hilbench {} (message set {m}.{n}, session protocol {p}.{q})", env!("CARGO_PKG_VERSION"))
        );
    }
}

#[test]
fn completions_cover_every_subcommand_in_each_shell() {
    let commands = subcommands();
    for (shell, head) in [("bash", "_hilbench()"), ("zsh", "#compdef hilbench"), ("fish", "complete -c hilbench")] {
        let o = hilbench(&["completions", shell]);
        assert_eq!(o.status.code(), Some(0), "{shell}");
        let script = stdout(&o);
        assert!(script.contains(head), "{shell}: {}", &script[..script.len().min(300)]);
        for c in &commands {
            assert!(script.contains(c.as_str()), "{shell}: no {c}");
        }
        // Options of a subcommand, not only the names: decode's --format and its values.
        assert!(script.contains("--format") && script.contains("table"), "{shell}");
    }
    let o = hilbench(&["completions", "tcsh"]);
    assert_eq!(o.status.code(), Some(2), "an unknown shell is a usage error");
}

#[test]
fn the_man_page_documents_every_subcommand_and_one_page_each_is_written_with_out() {
    let o = hilbench(&["man"]);
    assert_eq!(o.status.code(), Some(0));
    let page = stdout(&o);
    assert!(page.contains(".TH hilbench 1"), "{}", &page[..page.len().min(300)]);
    assert!(page.contains("message set"), "the version in the header");
    let commands = subcommands();
    for c in &commands {
        assert!(page.contains(&format!("hilbench\\-{}", c.replace('-', "\\-"))), "no {c} in the page");
    }
    let dir = std::env::temp_dir().join(format!("hilbench-man-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let o = hilbench(&["man", "--out", dir.to_str().expect("path")]);
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    for c in
        commands.iter().map(|c| format!("hilbench-{c}.1")).chain(["hilbench.1".into(), "hilbench-dbc-check.1".into()])
    {
        let text = std::fs::read_to_string(dir.join(&c)).unwrap_or_else(|e| panic!("{c}: {e}"));
        assert!(text.contains(".SH SYNOPSIS"), "{c}");
    }
    let fit = std::fs::read_to_string(dir.join("hilbench-fit.1")).expect("fit page");
    assert!(fit.contains("\\-\\-holdout"), "the fit page lists its options");
    let _ = std::fs::remove_dir_all(&dir);
}
