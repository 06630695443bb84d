//! Units as DBC files write them, and the linear map between a unit and the plant's own.
//!
//! A DBC's unit is free text: `km/h`, `kph`, `1/min`, `U/min`, `°C`, `degC`, `Nm`, `N.m`, `bar`.
//! The bus map checks a signal's unit against the dimension of the quantity mapped onto it and
//! derives the conversion from it, so a map never states a conversion factor the DBC already
//! implies (and cannot state one that contradicts it). A unit this table does not know is a
//! problem the map can settle with `unit = "…"` on the rule, naming one it knows.

/// What a unit measures.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Dimension {
    /// A pure number or share: `1`, `-`, `%`.
    Ratio,
    /// Linear speed (m/s).
    Speed,
    /// Angular speed (rad/s).
    AngularSpeed,
    /// Acceleration (m/s²).
    Acceleration,
    /// Current (A).
    Current,
    /// Voltage (V).
    Voltage,
    /// Temperature (°C).
    Temperature,
    /// Torque (N·m).
    Torque,
    /// Pressure (Pa).
    Pressure,
    /// Time (s).
    Time,
    /// A count or a state: a Hall sector, a mode, a flag (no unit, or any unit but a physical one).
    Count,
}

impl Dimension {
    /// The plant's unit of this dimension, as written in docs and messages.
    pub fn si(self) -> &'static str {
        match self {
            Dimension::Ratio => "1",
            Dimension::Speed => "m/s",
            Dimension::AngularSpeed => "rad/s",
            Dimension::Acceleration => "m/s²",
            Dimension::Current => "A",
            Dimension::Voltage => "V",
            Dimension::Temperature => "°C",
            Dimension::Torque => "N·m",
            Dimension::Pressure => "Pa",
            Dimension::Time => "s",
            Dimension::Count => "(none)",
        }
    }

    /// The dimension's name in messages.
    pub fn name(self) -> &'static str {
        match self {
            Dimension::Ratio => "a ratio",
            Dimension::Speed => "a speed",
            Dimension::AngularSpeed => "an angular speed",
            Dimension::Acceleration => "an acceleration",
            Dimension::Current => "a current",
            Dimension::Voltage => "a voltage",
            Dimension::Temperature => "a temperature",
            Dimension::Torque => "a torque",
            Dimension::Pressure => "a pressure",
            Dimension::Time => "a time",
            Dimension::Count => "a count or state",
        }
    }
}

/// A unit: its dimension and how a value in it becomes the plant's unit,
/// `plant = value × scale + offset`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Unit {
    /// What it measures.
    pub dimension: Dimension,
    /// Plant units per unit.
    pub scale: f64,
    /// Plant units at 0 of this unit (only temperatures have one).
    pub offset: f64,
}

const RPM: f64 = std::f64::consts::PI / 30.0;

/// Unit strings and their meaning. Spelling variants seen in vehicle DBC files (CANdb++ exports,
/// opendbc) are listed one by one rather than guessed at.
const UNITS: &[(&str, Dimension, f64, f64)] = &[
    ("", Dimension::Ratio, 1.0, 0.0),
    ("1", Dimension::Ratio, 1.0, 0.0),
    ("-", Dimension::Ratio, 1.0, 0.0),
    ("%", Dimension::Ratio, 0.01, 0.0),
    ("m/s", Dimension::Speed, 1.0, 0.0),
    ("km/h", Dimension::Speed, 1.0 / 3.6, 0.0),
    ("kph", Dimension::Speed, 1.0 / 3.6, 0.0),
    ("kmh", Dimension::Speed, 1.0 / 3.6, 0.0),
    ("mph", Dimension::Speed, 0.44704, 0.0),
    ("rad/s", Dimension::AngularSpeed, 1.0, 0.0),
    ("rpm", Dimension::AngularSpeed, RPM, 0.0),
    ("RPM", Dimension::AngularSpeed, RPM, 0.0),
    ("1/min", Dimension::AngularSpeed, RPM, 0.0),
    ("U/min", Dimension::AngularSpeed, RPM, 0.0),
    ("min-1", Dimension::AngularSpeed, RPM, 0.0),
    ("deg/s", Dimension::AngularSpeed, std::f64::consts::PI / 180.0, 0.0),
    ("m/s2", Dimension::Acceleration, 1.0, 0.0),
    ("m/s^2", Dimension::Acceleration, 1.0, 0.0),
    ("m/s²", Dimension::Acceleration, 1.0, 0.0),
    ("m/s/s", Dimension::Acceleration, 1.0, 0.0),
    ("g", Dimension::Acceleration, 9.806_65, 0.0),
    ("A", Dimension::Current, 1.0, 0.0),
    ("mA", Dimension::Current, 1e-3, 0.0),
    ("kA", Dimension::Current, 1e3, 0.0),
    ("V", Dimension::Voltage, 1.0, 0.0),
    ("mV", Dimension::Voltage, 1e-3, 0.0),
    ("kV", Dimension::Voltage, 1e3, 0.0),
    ("degC", Dimension::Temperature, 1.0, 0.0),
    ("°C", Dimension::Temperature, 1.0, 0.0),
    ("deg C", Dimension::Temperature, 1.0, 0.0),
    ("C", Dimension::Temperature, 1.0, 0.0),
    ("K", Dimension::Temperature, 1.0, -273.15),
    ("Nm", Dimension::Torque, 1.0, 0.0),
    ("N.m", Dimension::Torque, 1.0, 0.0),
    ("N·m", Dimension::Torque, 1.0, 0.0),
    ("N*m", Dimension::Torque, 1.0, 0.0),
    ("kNm", Dimension::Torque, 1e3, 0.0),
    ("Pa", Dimension::Pressure, 1.0, 0.0),
    ("kPa", Dimension::Pressure, 1e3, 0.0),
    ("MPa", Dimension::Pressure, 1e6, 0.0),
    ("bar", Dimension::Pressure, 1e5, 0.0),
    ("mbar", Dimension::Pressure, 100.0, 0.0),
    ("psi", Dimension::Pressure, 6_894.757_293_168, 0.0),
    ("s", Dimension::Time, 1.0, 0.0),
    ("ms", Dimension::Time, 1e-3, 0.0),
    ("us", Dimension::Time, 1e-6, 0.0),
    ("µs", Dimension::Time, 1e-6, 0.0),
];

/// The unit a DBC string names, `None` if the table does not know it.
pub fn parse(unit: &str) -> Option<Unit> {
    let u = unit.trim();
    UNITS.iter().find(|(name, ..)| *name == u).map(|&(_, dimension, scale, offset)| Unit { dimension, scale, offset })
}

/// Every unit string known for `d`, for messages that say what was expected.
pub fn known(d: Dimension) -> Vec<&'static str> {
    UNITS.iter().filter(|(name, dim, ..)| *dim == d && !name.is_empty()).map(|(name, ..)| *name).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn units_convert_into_the_plants_own() {
        let kmh = parse("km/h").unwrap();
        assert_eq!(kmh.dimension, Dimension::Speed);
        assert!((36.0 * kmh.scale - 10.0).abs() < 1e-12);
        let rpm = parse(" 1/min ").unwrap();
        assert!((rpm.scale * 60.0 - 2.0 * std::f64::consts::PI).abs() < 1e-12);
        let k = parse("K").unwrap();
        assert!((300.0 * k.scale + k.offset - 26.85).abs() < 1e-9);
        assert_eq!(parse("bar").unwrap().scale, 1e5);
        assert_eq!(parse("%").unwrap().scale, 0.01);
        assert_eq!(parse("furlongs/fortnight"), None);
        assert!(known(Dimension::Pressure).contains(&"bar"));
    }
}
