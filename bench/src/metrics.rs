//! What a run measured: one name per metric, one struct that holds them, one observer that fills
//! it from the step records.
//!
//! A metric's name is what a scenario's `[[expect]]` writes and what `summary.json` carries, so it
//! is parsed once into [`Metric`] (an unknown name is an error at load time, never a silent
//! fallback) and read back through [`Metrics::get`]. Every value is `None` when the run could not
//! measure it (a stopping distance without a stop, a timing figure in lockstep), and an
//! expectation on an unmeasured value fails.

use serde::{Deserialize, Serialize};

macro_rules! metrics {
    ($($variant:ident => $name:literal, $unit:literal, $doc:literal;)*) => {
        /// A metric a scenario can bound and `summary.json` reports.
        #[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
        pub enum Metric {
            $(#[doc = $doc] #[serde(rename = $name)] $variant,)*
        }

        impl Metric {
            /// Every metric, in report order.
            pub const ALL: &'static [Metric] = &[$(Metric::$variant,)*];

            /// The name in scenarios and reports.
            pub const fn name(self) -> &'static str {
                match self { $(Metric::$variant => $name,)* }
            }

            /// The unit (`-` for a ratio or a count).
            pub const fn unit(self) -> &'static str {
                match self { $(Metric::$variant => $unit,)* }
            }

            /// What it measures.
            pub const fn doc(self) -> &'static str {
                match self { $(Metric::$variant => $doc,)* }
            }
        }
    };
}

metrics! {
    DistanceM => "distance_m", "m", "Distance travelled.";
    DurationS => "duration_s", "s", "Simulated time reached.";
    EnergyBrakingJ => "energy.braking_j", "J", "Wheel braking energy: friction heat and what the motor absorbed.";
    EnergyRegenJ => "energy.regen_j", "J", "Chemical energy into the pack while regenerating.";
    EnergyFrictionJ => "energy.friction_j", "J", "Friction brake heat.";
    EnergyRecoveryRatio => "energy.recovery_ratio", "-", "energy.regen_j / energy.braking_j (paper eq. 16).";
    EnergyKineticDropJ => "energy.kinetic_drop_j", "J", "Kinetic energy lost over the run.";
    EnergyLedgerResidualRel => "energy.ledger_residual_rel", "-", "What the plant's energy ledger does not account for, relative to the energy moved.";
    SocStart => "soc.start", "-", "SOC at the start.";
    SocEnd => "soc.end", "-", "SOC at the end.";
    SocDelta => "soc.delta", "-", "soc.end − soc.start.";
    MaxFrontSlip => "max_front_slip", "-", "Largest |front slip| above 2 m/s.";
    MaxRearSlip => "max_rear_slip", "-", "Largest |rear slip| above 2 m/s.";
    MaxFrontLockS => "max_front_lock_s", "s", "Longest front wheel lock.";
    MaxRearLockS => "max_rear_lock_s", "s", "Longest rear wheel lock.";
    StoppingDistanceM => "stopping_distance_m", "m", "From the first brake pedal to standstill (braking profiles).";
    MaxChargeOverLimitA => "max_charge_over_limit_a", "A", "Largest charge current above the BMS limit.";
    ChargeLimitExceededS => "charge_limit_exceeded_s", "s", "Time charging above the BMS limit (hardware limit).";
    DischargeLimitExceededS => "discharge_limit_exceeded_s", "s", "Time discharging above the BMS limit (hardware limit).";
    OvercurrentS => "overcurrent_s", "s", "Time with the armature current above the inverter limit (hardware limit).";
    MaxArmatureCurrentA => "max_armature_current_a", "A", "Largest |armature current|.";
    OvervoltageS => "overvoltage_s", "s", "Time with the DC link above the pack's maximum voltage, cells × cell_voltage_max_v (hardware limit).";
    FaultDetectedMs => "fault_detected_ms", "ms", "First injected fault to its first sign: a supervision error on either side, a controller fault bit, or a safe state.";
    ControllerSafeState => "controller_safe_state", "-", "1 if the controller reported its safe state after it had once reported another (its start-up, before its inputs were first valid, does not count).";
    PlantSafeState => "plant_safe_state", "-", "1 if the plant ran in its safe state: after having been controlled, or for the whole run because no valid command ever arrived.";
    PlantSafeStateS => "plant_safe_state_s", "s", "Time the plant spent in its safe state after its commands were first valid (or the whole run if they never were).";
    CommandsFirstValidS => "commands_first_valid_s", "s", "When EcuFast, EcuBrake and EcuStatus were first all valid (not measured: never).";
    CommandsValidS => "commands_valid_s", "s", "Time the plant obeyed the controller (its commands all valid).";
    ControllerStrategy => "controller_strategy", "-", "EcuStatus.Strategy the controller last reported: 0 paper, 1 friction-only, 2 constant-current, 3 limits-only, 4 external (a law of its own).";
    LinkErrors => "link.errors", "-", "Errors the plant's receive supervision counted on controller frames.";
    ControllerLinkErrors => "controller_link.errors", "-", "Errors the builtin controller's supervision counted on plant frames.";
    SpeedEndKph => "speed_end_kph", "km/h", "Speed at the end.";
    TimingLatencyP50Us => "timing.latency_p50_us", "µs", "Median wake-up lateness (real time).";
    TimingLatencyP99Us => "timing.latency_p99_us", "µs", "99th percentile wake-up lateness (real time).";
    TimingLatencyMaxUs => "timing.latency_max_us", "µs", "Largest wake-up lateness (real time).";
    TimingOverruns => "timing.overruns", "-", "Deadlines missed: steps that woke a period or more late (real time; at most the steps).";
    TimingMissedPeriods => "timing.missed_periods", "-", "Periods those late steps skipped (real time).";
    TimingOverrunRatio => "timing.overrun_ratio", "-", "timing.overruns / steps, 0..1 (real time).";
    BusOffEvents => "bus.bus_off", "-", "Bus-off error frames the plant's interface received (SocketCAN).";
    BusErrorFrames => "bus.error_frames", "-", "Error frames the plant's interface received, every class (SocketCAN).";
    TimingLateCommands => "timing.late_commands", "-", "Judged steps in which no new EcuFast arrived.";
    TimingMaxCommandAgeMs => "timing.max_command_age_ms", "ms", "Oldest the newest EcuFast was at a judged step.";
}

/// What every run is judged on about the link and the board contract, unless its scenario bounds
/// the metric itself (a scenario about a silent controller expects exactly the opposite): the
/// plant received valid commands, within the heartbeat's timeout of the start (200 ms: the
/// 10-cycle timeout of EcuStatus). A run in which the plant never obeyed a command says nothing
/// about a controller, so it cannot pass by default (docs/verdicts.md, "Observations").
pub const CONTRACT_LIMITS: &[(Metric, f64, &[Metric])] =
    &[(Metric::CommandsFirstValidS, 0.2, &[Metric::CommandsValidS, Metric::PlantSafeStateS, Metric::PlantSafeState])];

/// The hardware limits every run is judged on unless its scenario bounds the metric itself.
///
/// A controller that breaks one of them would damage a real rig, so a run that breaks one fails
/// even when the scenario forgot to say so. The tolerances are what the link makes unavoidable,
/// not a licence: 2 ms (two 1 ms control periods: a crossing is seen in the next PlantFast and
/// answered in the one after) for inverter overcurrent; 20 ms (two PlantBms cycles: a BMS limit
/// that drops is published at most 10 ms later and acted on within the next cycle) for the BMS
/// current limits and the pack's maximum voltage, which the BMS enforces through its published
/// charge limit. docs/verdicts.md states the same.
pub const HARDWARE_LIMITS: &[(Metric, f64)] = &[
    (Metric::OvercurrentS, 0.002),
    (Metric::OvervoltageS, 0.02),
    (Metric::ChargeLimitExceededS, 0.02),
    (Metric::DischargeLimitExceededS, 0.02),
];

/// Every metric of a run, `None` where not measured.
#[derive(Clone, Debug, PartialEq)]
pub struct Metrics {
    values: [Option<f64>; Metric::ALL.len()],
}

impl Default for Metrics {
    fn default() -> Self {
        Self { values: [None; Metric::ALL.len()] }
    }
}

impl Metrics {
    /// A metric's value (finite), or `None`.
    pub fn get(&self, m: Metric) -> Option<f64> {
        self.values[m as usize]
    }

    /// Sets a metric; a non-finite value is recorded as not measured.
    pub fn set(&mut self, m: Metric, v: Option<f64>) {
        self.values[m as usize] = v.filter(|x| x.is_finite());
    }

    /// A metric or NaN, for arithmetic in reports.
    pub fn or_nan(&self, m: Metric) -> f64 {
        self.get(m).unwrap_or(f64::NAN)
    }

    /// (name, value) pairs in report order.
    pub fn iter(&self) -> impl Iterator<Item = (Metric, Option<f64>)> + '_ {
        Metric::ALL.iter().map(|&m| (m, self.get(m)))
    }
}

impl Serialize for Metrics {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeMap;
        let mut map = s.serialize_map(Some(Metric::ALL.len()))?;
        for (m, v) in self.iter() {
            map.serialize_entry(m.name(), &v)?;
        }
        map.end()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_unique_and_round_trip_through_serde() {
        let mut names: Vec<&str> = Metric::ALL.iter().map(|m| m.name()).collect();
        names.sort_unstable();
        names.dedup();
        assert_eq!(names.len(), Metric::ALL.len());
        for (i, m) in Metric::ALL.iter().enumerate() {
            assert_eq!(*m as usize, i, "ALL is in declaration order, so `as usize` indexes it");
            let json = serde_json::to_string(m).unwrap();
            assert_eq!(json, format!("\"{}\"", m.name()));
            assert_eq!(serde_json::from_str::<Metric>(&json).unwrap(), *m);
        }
        assert!(serde_json::from_str::<Metric>("\"energy.regen\"").is_err());
    }

    #[test]
    fn non_finite_values_are_not_measured() {
        let mut m = Metrics::default();
        m.set(Metric::DistanceM, Some(f64::NAN));
        assert_eq!(m.get(Metric::DistanceM), None);
        m.set(Metric::DistanceM, Some(3.0));
        assert_eq!(m.get(Metric::DistanceM), Some(3.0));
        let v = serde_json::to_value(&m).unwrap();
        assert_eq!(v["distance_m"], 3.0);
        assert!(v["energy.regen_j"].is_null());
    }
}
