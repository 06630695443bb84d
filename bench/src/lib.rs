//! The bench behind `hilbench`: scenarios, the run loop, fault injection, evidence.
//!
//! Data flows one way: [`scenario`] → [`run`] → plant ↔ [`adapter`] ↔ dbc codec ↔ [`port`]
//! (transport) ↔ controller. [`faults`] sits on the adapter's side of the transport, [`expect`]
//! judges the run, [`evidence`] writes it down, [`rt`] paces real-time runs.

pub mod adapter;
pub mod evidence;
pub mod expect;
pub mod faults;
pub mod plot;
pub mod port;
pub mod reproduce;
pub mod rt;
pub mod run;
pub mod scenario;

/// What can go wrong in the bench. The exit code follows from the kind.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum BenchError {
    /// Bad input: a scenario, a parameter, a DBC, an interface that does not exist (exit 2).
    #[error("{0}")]
    Input(String),
    /// The link failed or the controller did not answer (exit 2: the run could not complete).
    #[error("{0}")]
    Link(String),
    /// Results could not be written (exit 2).
    #[error("{0}")]
    Output(String),
}
