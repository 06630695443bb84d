//! The bench behind `hilbench`: scenarios, the run loop, fault injection, evidence.
//!
//! Data flows one way: [`scenario`] → [`run`] → plant ↔ [`adapter`] ↔ dbc codec ↔ [`port`]
//! (transport) ↔ controller. [`faults`] sits on the adapter's side of the transport. Each step
//! ends in one [`record::StepRecord`]; its observers are the run's metrics ([`metrics`]) and
//! expectations ([`expect`]), and the evidence recorder ([`evidence`]). [`rt`] paces real-time
//! runs and [`timing`] judges them.
//!
//! ```
//! use hilbench::port::{BuiltinVirtual, calibration};
//! use hilbench::run::{Discard, RunOptions, Status, StopFlag, run};
//! use hilbench::scenario::Scenario;
//!
//! let text = r#"
//!     [driver]
//!     braking = { initial_speed_kph = 30, z = 0.3, cruise_s = 0.2 }
//!     [[expect]]
//!     metric = "speed_end_kph"
//!     max = 0.5
//! "#;
//! let scn = Scenario::parse(text, "doc.toml", std::path::Path::new(".")).unwrap();
//! let mut port = BuiltinVirtual::new(calibration(&scn.plant), scn.run.strategy.strategy(), None);
//! let opts = RunOptions { lockstep: true, seed: 1, rate_hz: 1000.0, progress: false };
//! let r = run(&scn, &opts, &mut port, &mut Discard, &StopFlag::default()).unwrap();
//! assert_eq!(r.status, Status::Completed);
//! assert!(r.passed(), "{:?}", r.outcomes);
//! ```

pub mod adapter;
pub mod evidence;
pub mod expect;
pub mod faults;
pub mod fuzzing;
pub mod metrics;
pub mod plot;
pub mod port;
pub mod record;
pub mod reproduce;
pub mod rt;
pub mod run;
pub mod scenario;
pub mod timing;

/// What can go wrong in the bench. The exit code follows from the kind.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum BenchError {
    /// Bad input: a parameter, a DBC, an interface that does not exist (exit 2).
    #[error("{0}")]
    Input(String),
    /// A scenario file with problems (exit 2), every one of them.
    #[error(transparent)]
    Scenario(#[from] scenario::ScenarioError),
    /// The link failed or the controller did not answer (exit 2: the run could not complete).
    #[error("{0}")]
    Link(String),
    /// Results could not be written (exit 2).
    #[error("{0}")]
    Output(String),
}
