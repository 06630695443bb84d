//! The plant's one error type, in a module of its own so that every module can use it without
//! depending on the parameter set.

/// A parameter that is not physically meaningful, or a file that is not valid TOML.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ParamError {
    /// A field with an invalid value.
    #[error("{field}: {problem}")]
    Invalid {
        /// Dotted path, e.g. `vehicle.mass_kg`.
        field: String,
        /// What is wrong and what was expected.
        problem: String,
    },
    /// TOML syntax, a wrong type or an unknown field.
    #[error("{file}: {message}")]
    Toml {
        /// File name.
        file: String,
        /// Message from the TOML parser, with line and column.
        message: String,
    },
}
