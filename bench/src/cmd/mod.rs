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
