//! The plant of the regen HIL bench: what the controller under test brakes.
//!
//! Pure and deterministic: [`Plant::step`] takes an [`Actuation`] and a time step and advances
//! the state; there is no clock, no I/O, no CAN and no printing here, so the same code runs in
//! lockstep, in real time and in unit tests, and two runs with the same inputs agree bit for bit.
//!
//! Layout:
//! - [`params`]: every parameter as a serde struct (TOML), the paper's vehicle as default, the
//!   paper's Table II test-bench motor as a preset, and validation with field names.
//! - [`tyre`]: the simplified magic formula and road surfaces.
//! - [`battery`]: the ESS_LI7-based pack, its BMS limits and a lumped thermal model.
//! - [`bldc`]: back-EMF and Hall waveforms, the averaged boost-mode converter, motoring limits.
//! - [`loss_map`]: the optional motor losses of ADVISOR's MC_PM8 efficiency map.
//! - [`plant`]: vehicle longitudinal dynamics with load transfer, wheels, brakes and the step.
//! - [`ledger`]: the energy ledger that must close.
//! - [`cycles`], [`driver`]: drive cycles (built in and CSV) and the driver that follows them.
//!
//! Physics and data sources: Nian, Peng, Zhang, IEEE TIE 2014 ("the paper"), ADVISOR 2003
//! (ESS_LI7, MC_PM8, CYC_ECE), JRC CO2MPAS (NEDC tables), the MathWorks magic-formula block
//! coefficients; see docs/reference/plant-data.md (the tables themselves are in `data/`).

pub mod battery;
pub mod bldc;
pub mod cell;
pub mod cycles;
pub mod driver;
pub mod error;
pub mod ledger;
pub mod loss_map;
pub mod params;
pub mod plant;
pub mod tyre;

pub use ledger::Ledger;
pub use params::{ParamError, PlantParams};
pub use plant::{Actuation, ActuationFaults, MotorMode, Plant, Sensors};
