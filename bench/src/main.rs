//! `hilbench`: the bench's command line.
//!
//! A thin `main` → `run() -> Result<ExitCode>`: each subcommand lives in its own file under
//! `cmd/`, parses its arguments into a plan, and returns the exit code it means (0 success,
//! 1 problems found or expectations failed, 2 unreadable input or a run that could not complete).

use std::process::ExitCode;

use clap::{Parser, Subcommand};

mod cmd;

#[derive(Parser)]
#[command(name = "hilbench", version, about = "Hardware-in-the-loop bench for regenerative-braking controllers")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// DBC tools.
    Dbc {
        #[command(subcommand)]
        command: DbcCommand,
    },
    /// Decode a candump -L log into one JSON object per frame.
    Decode(cmd::decode::Args),
    /// Run a scenario against a controller and write its evidence.
    Run(cmd::run::Args),
    /// Watch a bus: per message its rate, last values and E2E status (terminal, or --live).
    Monitor(cmd::monitor::Args),
    /// List the shipped scenarios.
    List(cmd::list::Args),
    /// Run a scenario over a grid of parameters (or `sweep merge` shard tables).
    Sweep(cmd::sweep::Args),
    /// Regenerate the paper's and the report's results beside the published values.
    Reproduce(cmd::reproduce::Args),
}

#[derive(Subcommand)]
enum DbcCommand {
    /// Validate a DBC and print its bus load.
    Check(cmd::dbc_check::Args),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Dbc { command: DbcCommand::Check(args) } => cmd::dbc_check::run(&args),
        Command::Decode(args) => cmd::decode::run(&args),
        Command::Run(args) => cmd::run::main(&args),
        Command::List(args) => cmd::list::main(&args),
        Command::Monitor(args) => cmd::monitor::main(&args),
        Command::Reproduce(args) => cmd::reproduce::main(&args),
        Command::Sweep(args) => match cmd::sweep::main(&args) {
            Ok(code) => Ok(code),
            Err(e) => {
                eprintln!("hilbench: {e:#}");
                return ExitCode::from(2);
            }
        },
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("hilbench: error: {e:#}");
            ExitCode::from(2)
        }
    }
}
