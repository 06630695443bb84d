//! One typed record per step, and the names that read it.
//!
//! The run loop produces a [`StepRecord`] after every plant step and hands it to its observers
//! (metrics, expectations, the recorder, the plots). A [`Signal`] is what an expectation can bound
//! over a window; a [`Column`] is what `signals.csv` carries. Both are enums parsed at the edge,
//! and both read the record in exactly one place.

use plant::driver::Pedals;
use plant::plant::State;
use plant::{Actuation, Sensors};
use serde::Deserialize;

use crate::adapter::ControllerReport;

/// Everything one step produced, after the plant stepped.
#[derive(Clone, Copy, Debug)]
pub struct StepRecord {
    /// Step index.
    pub k: u64,
    /// Simulated time at the start of the step, s.
    pub t_s: f64,
    /// Step length, s.
    pub dt_s: f64,
    /// Plant state after the step.
    pub state: State,
    /// Sensors after the step.
    pub sensors: Sensors,
    /// Pedals as the controller was told (after sensor faults).
    pub pedals_sent: Pedals,
    /// Pedals as the driver pressed them.
    pub pedals_true: Pedals,
    /// Reference speed of the driver's profile, m/s.
    pub ref_speed_mps: f64,
    /// What the plant was actuated with.
    pub actuation: Actuation,
    /// The controller's last status.
    pub controller: ControllerReport,
    /// The plant is in its safe state (controller commands stale or invalid).
    pub plant_safe: bool,
    /// Some injected fault's window is open.
    pub fault_active: bool,
    /// Front and rear wheels locked.
    pub locked: (bool, bool),
    /// Regen braking force at the wheels, N.
    pub regen_force_n: f64,
    /// Front friction braking force, N.
    pub friction_force_front_n: f64,
    /// Rear friction braking force, N.
    pub friction_force_rear_n: f64,
    /// Braking force the pedal asks for (1 g at 100 %), N.
    pub demand_force_n: f64,
}

impl StepRecord {
    /// Time at the end of the step, s.
    pub fn t_end_s(&self) -> f64 {
        self.t_s + self.dt_s
    }

    /// Charge current above the BMS limit, A (0 when within).
    pub fn charge_over_limit_a(&self) -> f64 {
        (-self.sensors.pack_current_a - self.sensors.max_charge_current_a).max(0.0)
    }
}

/// A signal an expectation can bound over a window (sampled every step).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Signal {
    /// Vehicle speed, km/h.
    SpeedKph,
    /// |front slip|.
    FrontSlip,
    /// |rear slip|.
    RearSlip,
    /// State of charge.
    Soc,
    /// Pack current, A (positive discharging).
    PackCurrentA,
    /// Charge current above the BMS limit, A.
    ChargeOverLimitA,
    /// DC-link voltage, V.
    DcLinkVoltageV,
    /// Armature current, A.
    ArmatureCurrentA,
    /// Boost duty applied.
    BoostDuty,
    /// Front friction torque, N·m.
    FrictionFrontNm,
    /// Rear friction torque, N·m.
    FrictionRearNm,
    /// Motor torque, N·m.
    MotorTorqueNm,
    /// 1 while the plant is in its safe state.
    PlantSafeState,
    /// 1 while the controller reports its safe state.
    ControllerSafeState,
}

impl Signal {
    /// Every signal.
    pub const ALL: &'static [Signal] = &[
        Signal::SpeedKph,
        Signal::FrontSlip,
        Signal::RearSlip,
        Signal::Soc,
        Signal::PackCurrentA,
        Signal::ChargeOverLimitA,
        Signal::DcLinkVoltageV,
        Signal::ArmatureCurrentA,
        Signal::BoostDuty,
        Signal::FrictionFrontNm,
        Signal::FrictionRearNm,
        Signal::MotorTorqueNm,
        Signal::PlantSafeState,
        Signal::ControllerSafeState,
    ];

    /// Its name in scenarios.
    pub fn name(self) -> &'static str {
        match self {
            Signal::SpeedKph => "speed_kph",
            Signal::FrontSlip => "front_slip",
            Signal::RearSlip => "rear_slip",
            Signal::Soc => "soc",
            Signal::PackCurrentA => "pack_current_a",
            Signal::ChargeOverLimitA => "charge_over_limit_a",
            Signal::DcLinkVoltageV => "dc_link_voltage_v",
            Signal::ArmatureCurrentA => "armature_current_a",
            Signal::BoostDuty => "boost_duty",
            Signal::FrictionFrontNm => "friction_front_nm",
            Signal::FrictionRearNm => "friction_rear_nm",
            Signal::MotorTorqueNm => "motor_torque_nm",
            Signal::PlantSafeState => "plant_safe_state",
            Signal::ControllerSafeState => "controller_safe_state",
        }
    }

    /// Its value in a step.
    pub fn value(self, r: &StepRecord) -> f64 {
        let s = &r.sensors;
        match self {
            Signal::SpeedKph => r.state.speed_mps * 3.6,
            Signal::FrontSlip => r.state.slip_front.abs(),
            Signal::RearSlip => r.state.slip_rear.abs(),
            Signal::Soc => s.soc,
            Signal::PackCurrentA => s.pack_current_a,
            Signal::ChargeOverLimitA => r.charge_over_limit_a(),
            Signal::DcLinkVoltageV => s.dc_link_voltage_v,
            Signal::ArmatureCurrentA => s.armature_current_a,
            Signal::BoostDuty => r.actuation.boost_duty,
            Signal::FrictionFrontNm => r.state.brake_front_nm,
            Signal::FrictionRearNm => r.state.brake_rear_nm,
            Signal::MotorTorqueNm => r.state.motor_torque_nm,
            Signal::PlantSafeState => f64::from(u8::from(r.plant_safe)),
            Signal::ControllerSafeState => f64::from(u8::from(r.controller.safe_state())),
        }
    }
}

macro_rules! columns {
    ($($variant:ident => $name:literal, |$r:ident| $e:expr;)*) => {
        /// A column of `signals.csv` (recorded every 10 ms).
        #[derive(Clone, Copy, Debug, PartialEq, Eq)]
        pub enum Column {
            $(#[doc = $name] $variant,)*
        }

        impl Column {
            /// Every column, in file order.
            pub const ALL: &'static [Column] = &[$(Column::$variant,)*];

            /// How many columns there are.
            pub const COUNT: usize = Self::ALL.len();

            /// The header name.
            pub const fn name(self) -> &'static str {
                match self { $(Column::$variant => $name,)* }
            }

            /// The value in a step.
            pub fn value(self, r: &StepRecord) -> f64 {
                match self { $(Column::$variant => { let $r = r; $e })* }
            }

            /// The column of a header name.
            pub fn from_name(name: &str) -> Option<Self> {
                Self::ALL.iter().copied().find(|c| c.name() == name)
            }
        }
    };
}

columns! {
    TS => "t_s", |r| r.t_s;
    SpeedKph => "speed_kph", |r| r.state.speed_mps * 3.6;
    RefSpeedKph => "ref_speed_kph", |r| r.ref_speed_mps * 3.6;
    BrakePedalPct => "brake_pedal_pct", |r| r.pedals_sent.brake_pct;
    AccelPedalPct => "accel_pedal_pct", |r| r.pedals_sent.accel_pct;
    FrontSlip => "front_slip", |r| r.state.slip_front;
    RearSlip => "rear_slip", |r| r.state.slip_rear;
    Soc => "soc", |r| r.sensors.soc;
    PackVoltageV => "pack_voltage_v", |r| r.sensors.pack_voltage_v;
    PackCurrentA => "pack_current_a", |r| r.sensors.pack_current_a;
    MaxChargeCurrentA => "max_charge_current_a", |r| r.sensors.max_charge_current_a;
    ArmatureCurrentA => "armature_current_a", |r| r.sensors.armature_current_a;
    RegenCurrentCmdA => "regen_current_cmd_a", |r| r.controller.regen_current_cmd_a;
    BoostDuty => "boost_duty", |r| r.actuation.boost_duty;
    MotorTorqueNm => "motor_torque_nm", |r| r.state.motor_torque_nm;
    RegenForceN => "regen_force_n", |r| r.regen_force_n;
    FrictionForceFrontN => "friction_force_front_n", |r| r.friction_force_front_n;
    FrictionForceRearN => "friction_force_rear_n", |r| r.friction_force_rear_n;
    DemandForceN => "demand_force_n", |r| r.demand_force_n;
    FuzzyRatio => "fuzzy_ratio", |r| r.controller.fuzzy_ratio;
    SurfaceMu => "surface_mu", |r| r.state.surface_mu;
    ControllerState => "controller_state", |r| f64::from(r.controller.state_code());
    FaultBits => "fault_bits", |r| f64::from(r.controller.fault_code());
    PlantSafeState => "plant_safe_state", |r| f64::from(u8::from(r.plant_safe));
    FaultActive => "fault_active", |r| f64::from(u8::from(r.fault_active));
    ControllerSafeState => "controller_safe_state", |r| f64::from(u8::from(r.controller.safe_state()));
}

/// Rows of [`Column`]s kept in memory (for `reproduce` and tests; runs of any length stream
/// theirs to `signals.csv` instead).
#[derive(Clone, Debug, Default)]
pub struct SignalTable {
    values: Vec<f64>,
}

impl SignalTable {
    /// Appends a step's row.
    pub fn push(&mut self, r: &StepRecord) {
        self.values.extend(Column::ALL.iter().map(|c| c.value(r)));
    }

    /// Appends a row of values in [`Column::ALL`] order (tests build tables this way).
    #[cfg(test)]
    fn push_row(&mut self, row: &[f64]) {
        debug_assert_eq!(row.len(), Column::ALL.len());
        self.values.extend_from_slice(row);
    }

    /// Rows.
    pub fn len(&self) -> usize {
        self.values.len() / Column::ALL.len()
    }

    /// No rows.
    pub fn is_empty(&self) -> bool {
        self.values.is_empty()
    }

    /// One column.
    pub fn col(&self, c: Column) -> Vec<f64> {
        self.values.chunks_exact(Column::ALL.len()).map(|row| row[c as usize]).collect()
    }

    /// One value, or NaN past the end.
    pub fn at(&self, c: Column, row: usize) -> f64 {
        self.values.get(row * Column::ALL.len() + c as usize).copied().unwrap_or(f64::NAN)
    }

    /// Keeps every other row (for a bounded plot buffer).
    pub fn halve(&mut self) {
        let n = Column::ALL.len();
        let rows = self.len();
        let mut w = 0;
        for i in (0..rows).step_by(2) {
            self.values.copy_within(i * n..(i + 1) * n, w * n);
            w += 1;
        }
        self.values.truncate(w * n);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn column_indices_follow_declaration_order() {
        for (i, c) in Column::ALL.iter().enumerate() {
            assert_eq!(*c as usize, i);
        }
        assert_eq!(Column::ALL.len(), 26);
        assert_eq!(Column::TS.name(), "t_s");
    }

    #[test]
    fn signals_parse_by_name_and_nothing_else() {
        for s in Signal::ALL {
            let parsed: Signal = serde_json::from_str(&format!("\"{}\"", s.name())).unwrap();
            assert_eq!(parsed, *s);
        }
        assert!(serde_json::from_str::<Signal>("\"speed\"").is_err());
    }

    #[test]
    fn halving_keeps_the_even_rows() {
        let mut t = SignalTable::default();
        for i in 0..5 {
            let row: Vec<f64> = (0..Column::ALL.len()).map(|c| (i * 100 + c) as f64).collect();
            t.push_row(&row);
        }
        t.halve();
        assert_eq!(t.col(Column::TS), vec![0.0, 200.0, 400.0]);
        assert_eq!(t.at(Column::SpeedKph, 1), 201.0);
    }
}
