//! `hilbench`: the bench's command line.
//!
//! A thin `main` → `run() -> Result<ExitCode>`: each subcommand lives in its own file under
//! `cmd/`, parses its arguments into a plan, and returns the exit code it means (0 success,
//! 1 problems found or expectations failed, 2 unreadable input or a run that could not complete).
//! A closed standard output (`hilbench decode LOG | head`) ends a command quietly with exit 0.

use std::process::ExitCode;
use std::sync::OnceLock;

use clap::{CommandFactory, Parser, Subcommand};

mod cmd;

/// `--version`: the program's version and the versions it speaks on the bus, the DBC's message
/// set (`dbc/regen.dbc`'s VERSION) and the session protocol (PlantSession/EcuInfo), which a
/// board must match.
fn version_text() -> &'static str {
    static TEXT: OnceLock<String> = OnceLock::new();
    TEXT.get_or_init(|| {
        let (m, n) = dbc::messages::MESSAGE_SET_VERSION;
        let (p, q) = ecu::session::PROTOCOL_VERSION;
        format!("{} (message set {m}.{n}, session protocol {p}.{q})", env!("CARGO_PKG_VERSION"))
    })
}

#[derive(Parser)]
#[command(
    name = "hilbench",
    version = version_text(),
    about = "Hardware-in-the-loop bench for regenerative-braking controllers",
    after_long_help = "Exit status: 0 success; 1 a verdict, check or expectation failed; 2 input that cannot be \
                       used (a missing or unreadable file, a file that is not a DBC, a scenario with errors) or a run \
                       that could not start or complete; 130 a run interrupted by Ctrl-C. A closed standard output \
                       (hilbench decode LOG | head) ends a command quietly with 0."
)]
struct Cli {
    /// More log output on stderr (-v info, -vv debug, -vvv trace); RUST_LOG overrides.
    #[arg(short, long, global = true, action = clap::ArgAction::Count)]
    verbose: u8,
    /// Only errors in the log (the report lines and verdicts still print).
    #[arg(short, long, global = true, conflicts_with = "verbose")]
    quiet: bool,
    #[command(subcommand)]
    command: Command,
}

/// Log events (start-up, transport states, faults injected, safe states, missed deadlines) go to
/// stderr through tracing; the level comes from RUST_LOG if set, else -v/-q (default: warnings).
fn init_logging(verbose: u8, quiet: bool) {
    let level = match (quiet, verbose) {
        (true, _) => "error",
        (false, 0) => "warn",
        (false, 1) => "info",
        (false, 2) => "debug",
        _ => "trace",
    };
    let filter = tracing_subscriber::EnvFilter::try_from_default_env()
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new(level));
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .with_ansi(std::io::IsTerminal::is_terminal(&std::io::stderr()))
        .try_init();
}

#[derive(Subcommand)]
enum Command {
    /// DBC tools.
    Dbc {
        #[command(subcommand)]
        command: DbcCommand,
    },
    /// Convert a candump -L log (frames.log) to Vector ASC or BLF.
    Convert(cmd::convert::Args),
    /// Decode a candump -L log with a DBC: one JSON object per frame, or a table (--format table).
    Decode(cmd::decode::Args),
    /// Fit the plant's parameters to a recorded run (candump log or CSV).
    Fit(cmd::fit::Args),
    /// Run a scenario against a controller and write its evidence.
    Run(cmd::run::Args),
    /// Watch a bus: per message its rate, last values and E2E status (terminal, or --live).
    Monitor(cmd::monitor::Args),
    /// List the shipped scenarios.
    List(cmd::list::Args),
    /// Bus maps: a controller's own CAN matrix (its DBC) and the plant's quantities in it.
    Map {
        #[command(subcommand)]
        command: MapCommand,
    },
    /// Run a scenario over a grid of parameters (or `sweep merge` shard tables).
    Sweep(cmd::sweep::Args),
    /// Regenerate the paper's and the report's results beside the published values.
    Reproduce(cmd::reproduce::Args),
    /// Print a shell completion script (e.g. `hilbench completions bash > ~/.local/share/bash-completion/completions/hilbench`).
    Completions {
        /// The shell.
        shell: clap_complete::Shell,
    },
    /// Print the man page (roff), or write one page per command into a folder with --out.
    Man {
        /// Write hilbench.1 and hilbench-COMMAND.1 for every command into this folder.
        #[arg(long, value_name = "DIR")]
        out: Option<std::path::PathBuf>,
    },
}

#[derive(Subcommand)]
enum MapCommand {
    /// Check a bus map against its DBC: what the bench would send and take, every problem.
    Check(cmd::map_check::Args),
}

#[derive(Subcommand)]
enum DbcCommand {
    /// Validate a DBC and print its bus load.
    Check(cmd::dbc_check::Args),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    init_logging(cli.verbose, cli.quiet);
    let result = match cli.command {
        Command::Dbc { command: DbcCommand::Check(args) } => cmd::dbc_check::main(&args),
        Command::Map { command: MapCommand::Check(args) } => cmd::map_check::main(&args),
        Command::Convert(args) => cmd::convert::main(&args),
        Command::Decode(args) => cmd::decode::main(&args),
        Command::Fit(args) => cmd::fit::main(&args),
        Command::Run(args) => cmd::run::main(&args),
        Command::List(args) => cmd::list::main(&args),
        Command::Monitor(args) => cmd::monitor::main(&args),
        Command::Reproduce(args) => cmd::reproduce::main(&args),
        Command::Completions { shell } => cmd::completions(Cli::command(), shell),
        Command::Man { out } => cmd::man(Cli::command(), out.as_deref()),
        Command::Sweep(args) => cmd::sweep::main(&args),
    };
    match result {
        Ok(code) => code,
        Err(e) if cmd::is_broken_pipe(&e) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("hilbench: error: {e:#}");
            ExitCode::from(2)
        }
    }
}
