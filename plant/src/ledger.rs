//! The energy ledger: where every joule went.
//!
//! Each term is booked from exactly the forces, torques and currents the integrator used, times
//! the step's mean velocity or current (F·v̄·h). For a step v₁ = v₀ + h·ΣF/m the kinetic-energy
//! change is exactly h·v̄·ΣF, so the mechanical side closes to rounding error by construction.
//! What remains is the motor's coupling: the EMF of a sub-step is taken at its predicted mid-step
//! speed while the torque acts over the actual mean speed, an O(h²) mismatch (it was O(h), and
//! 800 times larger over ECE-15, when the EMF was taken at the initial speed). A sub-step in
//! which the diodes stop the current books the trapezoid over the part in which it flowed
//! ([`crate::bldc::zero_crossing`]), so it closes like any other. [`Ledger::residual_j`] reports
//! the remainder so tests can bound it.

/// Cumulative energy terms since the plant was created, joules.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Ledger {
    /// Kinetic energy at the start (translation, wheels, rotor).
    pub initial_kinetic_j: f64,
    /// Kinetic energy now.
    pub kinetic_j: f64,
    /// Magnetic energy in the armature inductance at the start.
    pub initial_magnetic_j: f64,
    /// Magnetic energy now.
    pub magnetic_j: f64,
    /// Aerodynamic drag.
    pub aero_j: f64,
    /// Rolling resistance.
    pub rolling_j: f64,
    /// Work against gravity (negative downhill).
    pub grade_j: f64,
    /// Friction-brake heat, front axle.
    pub friction_front_j: f64,
    /// Friction-brake heat, rear axle.
    pub friction_rear_j: f64,
    /// Tyre slip loss, both axles.
    pub tyre_slip_j: f64,
    /// Motor copper loss (2·R·i²).
    pub copper_j: f64,
    /// Motor iron loss.
    pub iron_j: f64,
    /// Converter (switch and diode) loss.
    pub converter_j: f64,
    /// Battery internal (resistive) loss.
    pub battery_loss_j: f64,
    /// Net chemical energy into the battery at OCV (negative when the pack has delivered more).
    pub battery_net_j: f64,
    /// Chemical energy into the battery while charging (the regenerated energy, paper eq. 18).
    pub regen_j: f64,
    /// Mechanical work absorbed at the front wheel by the motor while braking.
    pub motor_braking_j: f64,
    /// Kinetic energy taken out when the vehicle is snapped to rest (micro-joules in practice).
    pub standstill_j: f64,
    /// Sum of kinetic-energy decreases of the vehicle body (paper eq. 17).
    pub kinetic_drop_j: f64,
}

impl Ledger {
    /// Friction-brake heat on both axles.
    pub fn friction_j(&self) -> f64 {
        self.friction_front_j + self.friction_rear_j
    }

    /// Wheel braking energy: what the friction brakes and the motor absorbed while braking.
    pub fn braking_j(&self) -> f64 {
        self.friction_j() + self.motor_braking_j
    }

    /// Regenerated share of the wheel braking energy (paper eq. 16 with wheel braking energy as
    /// the denominator; [`Self::kinetic_drop_j`] gives the paper's kinetic-energy form).
    pub fn recovery_ratio(&self) -> f64 {
        let b = self.braking_j();
        if b > 0.0 { self.regen_j / b } else { 0.0 }
    }

    /// Every dissipated or stored term (excluding the energy states).
    pub fn terms_j(&self) -> f64 {
        self.aero_j
            + self.rolling_j
            + self.grade_j
            + self.friction_j()
            + self.tyre_slip_j
            + self.copper_j
            + self.iron_j
            + self.converter_j
            + self.battery_loss_j
            + self.battery_net_j
            + self.standstill_j
    }

    /// Energy not accounted for: (initial − final stored energy) − all terms. Zero for a perfect
    /// integrator; small (relative to [`Self::scale_j`]) for this one.
    pub fn residual_j(&self) -> f64 {
        (self.initial_kinetic_j + self.initial_magnetic_j) - (self.kinetic_j + self.magnetic_j) - self.terms_j()
    }

    /// A scale to judge the residual by: the sum of the magnitudes of all terms.
    pub fn scale_j(&self) -> f64 {
        [
            self.aero_j,
            self.rolling_j,
            self.grade_j,
            self.friction_j(),
            self.tyre_slip_j,
            self.copper_j,
            self.iron_j,
            self.converter_j,
            self.battery_loss_j,
            self.battery_net_j,
        ]
        .iter()
        .map(|x| x.abs())
        .sum::<f64>()
            + self.initial_kinetic_j
    }
}
