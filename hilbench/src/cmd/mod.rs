//! One module per subcommand, each with its clap `Args` and one entry point,
//! `main(&Args) -> anyhow::Result<ExitCode>`. An `Err` is the command's fatal error: the binary
//! prints it once, as `hilbench: error: …` with its causes, and exits 2 (input it cannot use, a run
//! that could not complete). Every other status, a failed verdict's 1 among them, is the command's
//! own `ExitCode`.

pub mod convert;
pub mod dbc_check;
pub mod decode;
pub mod fit;
pub mod list;
pub mod map_check;
pub mod monitor;
pub mod reproduce;
pub mod run;
pub mod sweep;

use std::path::Path;

use dbc::candump;
use dbc::runtime::Decoder;

/// The frames of a candump `-L` log with their 1-based line numbers, for `decode`, `convert` and
/// `monitor --replay`, read in bounded memory ([`candump::LogReader`]). A line that is not a frame
/// (not UTF-8, malformed, longer than any candump line) is reported on stderr as
/// `NAME:LINE: skipped: why` and skipped, so one bad line never loses the rest; only a read error
/// ends the iteration (as an `Err` naming the file and the line).
pub fn log_frames<'a>(
    reader: impl std::io::BufRead + 'a,
    name: &'a str,
) -> impl Iterator<Item = std::io::Result<(usize, candump::LogFrame)>> + 'a {
    candump::LogReader::new(reader).filter_map(move |item| match item {
        Ok((line, Ok(frame))) => Some(Ok((line, frame))),
        Ok((line, Err(skip))) => {
            eprintln!("{name}:{line}: skipped: {skip}");
            None
        }
        Err(e) => Some(Err(std::io::Error::new(e.kind(), format!("{name}: {e}")))),
    })
}

/// The DBC named on the command line, or the embedded `regen.dbc`. A file that cannot be read
/// as a DBC is unreadable input (exit 2 in every command); the error says what it is instead.
pub fn load_dbc(path: Option<&Path>) -> Result<Decoder, dbc::model::LoadError> {
    match path {
        Some(p) => Decoder::from_file(p).map_err(explain_load_error),
        None => Ok(Decoder::regen()),
    }
}

/// The DBC parser's statements by their grammar names (can-dbc's `dbc.pest`), as the keywords a
/// DBC's author writes.
const DBC_KEYWORDS: [(&str, &str); 22] = [
    ("version", "VERSION"),
    ("new_symbols", "NS_"),
    ("bit_timing", "BS_"),
    ("nodes", "BU_"),
    ("message", "BO_"),
    ("msg_var", "BO_"),
    ("signal", "SG_"),
    ("comment", "CM_"),
    ("attr_def", "BA_DEF_"),
    ("attr_value", "BA_"),
    ("value_table_def", "VAL_"),
    ("value_table", "VAL_TABLE_"),
    ("signal_group", "SIG_GROUP_"),
    ("signal_value_type", "SIG_VALTYPE_"),
    ("message_transmitter", "BO_TX_BU_"),
    ("ba_def_rel", "BA_DEF_REL_"),
    ("ba_rel", "BA_REL_"),
    ("ba_def_def_rel", "BA_DEF_DEF_REL_"),
    ("ba_def_def", "BA_DEF_DEF_"),
    ("sg_mul_val", "SG_MUL_VAL_"),
    ("env_var", "EV_"),
    ("env_var_data", "ENVVAR_DATA_"),
];

/// The loader's error in the words of a DBC's author: the parser reports the grammar rules it
/// expected (`expected EOI, env_var, version, …`, or `expected file` for text with no DBC in it
/// at all).
fn explain_load_error(mut e: dbc::model::LoadError) -> dbc::model::LoadError {
    if let Some(expected) = e.detail.strip_prefix("not valid DBC syntax: expected ") {
        if expected.trim() == "file" {
            e.detail = "not a DBC file: nothing in it is DBC syntax (a DBC is text of VERSION, NS_, BU_, BO_ and SG_ \
                        statements)"
                .into();
            return e;
        }
        // pest lists them as `a, b, or c`.
        let rules = expected.split(',').map(|r| r.trim()).map(|r| r.strip_prefix("or ").unwrap_or(r).trim());
        let mut names: Vec<String> = Vec::new();
        let mut or_the_end = false;
        for rule in rules.filter(|r| !r.is_empty()) {
            let name = match DBC_KEYWORDS.iter().find(|(r, _)| *r == rule) {
                Some((_, keyword)) => (*keyword).to_string(),
                None if rule == "EOI" => {
                    or_the_end = true;
                    continue;
                }
                None => format!("a {}", rule.replace('_', " ")),
            };
            if !names.contains(&name) {
                names.push(name);
            }
        }
        if or_the_end {
            names.push("the end of the file".into());
        }
        let list = match names.split_last() {
            Some((last, rest)) if !rest.is_empty() => format!("{} or {last}", rest.join(", ")),
            _ => names.join(""),
        };
        e.detail = format!(
            "not valid DBC syntax: this line starts no DBC statement, or breaks the syntax of one; expected {list}"
        );
    }
    e
}

/// `--strategy`'s parser: the builtin controller's strategies by name, listed in `--help`.
pub fn strategy_parser() -> impl clap::builder::TypedValueParser<Value = bench::scenario::StrategyName> {
    use clap::builder::TypedValueParser as _;
    let names = bench::scenario::StrategyName::ALL.map(|s| s.name());
    // Only the listed names get through the first parser, and each parses.
    clap::builder::PossibleValuesParser::new(names).map(|s| s.parse().unwrap_or_default())
}

/// Whether an error is a write to a closed pipe (`hilbench … | head`): the reader has what it
/// wanted, so the command ends quietly with exit 0, as other Unix tools do.
pub fn is_broken_pipe(e: &anyhow::Error) -> bool {
    e.chain().any(|c| c.downcast_ref::<std::io::Error>().is_some_and(|e| e.kind() == std::io::ErrorKind::BrokenPipe))
}

/// `hilbench completions SHELL`: the completion script clap_complete generates from the command
/// line's own definitions, so it can never list an option the binary does not have.
pub fn completions(mut cli: clap::Command, shell: clap_complete::Shell) -> anyhow::Result<std::process::ExitCode> {
    let mut out = Vec::new();
    clap_complete::generate(shell, &mut cli, "hilbench", &mut out);
    write_stdout(&out)?;
    Ok(std::process::ExitCode::SUCCESS)
}

/// `hilbench man [--out DIR]`: the man page clap_mangen renders from the same definitions; to
/// stdout (`hilbench man | man -l -`), or with `--out` one page per command and subcommand
/// (`hilbench.1`, `hilbench-run.1`, `hilbench-dbc-check.1`, …) for `MANPATH`.
pub fn man(cli: clap::Command, out: Option<&Path>) -> anyhow::Result<std::process::ExitCode> {
    match out {
        None => {
            let mut page = Vec::new();
            clap_mangen::Man::new(cli).render(&mut page)?;
            write_stdout(&page)?;
        }
        Some(dir) => {
            std::fs::create_dir_all(dir).map_err(|e| anyhow::anyhow!("{}: cannot create: {e}", dir.display()))?;
            clap_mangen::generate_to(cli, dir).map_err(|e| anyhow::anyhow!("{}: cannot write: {e}", dir.display()))?;
            let mut pages: Vec<String> = std::fs::read_dir(dir)?
                .filter_map(|e| e.ok()?.file_name().into_string().ok())
                .filter(|n| n.ends_with(".1"))
                .collect();
            pages.sort();
            eprintln!("hilbench: wrote {} man pages into {}: {}", pages.len(), dir.display(), pages.join(" "));
        }
    }
    Ok(std::process::ExitCode::SUCCESS)
}

fn write_stdout(bytes: &[u8]) -> std::io::Result<()> {
    use std::io::Write as _;
    let mut out = std::io::stdout().lock();
    out.write_all(bytes)?;
    out.flush()
}
