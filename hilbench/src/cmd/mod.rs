//! One module per subcommand.

pub mod convert;
pub mod dbc_check;
pub mod decode;
pub mod fit;
pub mod list;
pub mod monitor;
pub mod reproduce;
pub mod run;
pub mod sweep;

use std::path::Path;

use dbc::runtime::Decoder;

pub use bench::logs::log_frames;

/// The DBC named on the command line, or the embedded `regen.dbc`.
pub fn load_dbc(path: Option<&Path>) -> Result<Decoder, dbc::model::LoadError> {
    match path {
        Some(p) => Decoder::from_file(p),
        None => Ok(Decoder::regen()),
    }
}

/// `--strategy`'s parser: the builtin controller's strategies by name, listed in `--help`.
pub fn strategy_parser() -> impl clap::builder::TypedValueParser<Value = bench::scenario::StrategyName> {
    use clap::builder::TypedValueParser as _;
    let names = bench::scenario::StrategyName::ALL.map(|s| s.name());
    // Only the listed names get through the first parser, and each parses.
    clap::builder::PossibleValuesParser::new(names).map(|s| s.parse().unwrap_or_default())
}
