//! What a rig measured, as columns on one time base.
//!
//! The fits read named [`Quantity`]s, never CAN signals or CSV headers: a [`ColumnMap`] says
//! where each quantity comes from (`Message.Signal` in a candump log decoded with a DBC, or a
//! column of a CSV), with an optional scale and offset for a rig whose sign or unit differs. The
//! default map is our own message set (`regen.dbc`), or for a CSV the quantity names themselves.
//!
//! A log becomes rows at the times of the fastest mapped message; every other quantity holds its
//! latest value (zero-order hold) and is marked fresh in the rows where its message arrived, so a
//! fit of a 10 ms quantity can use only the rows that carry a new value.
//!
//! Timing convention (the bench's own, in frames.log and signals.csv): a row holds what the
//! sensors read at its time (frames stamped up to and including it) and the commands that acted
//! over the interval that ends there (frames stamped before it). In a lockstep log every frame of
//! a step carries the step's time: the plant's sensors at t_k and the controller's answer, which
//! acts from t_k to t_k+1 — so the answer belongs to the next row.

use std::collections::BTreeMap;
use std::io::BufRead;
use std::path::Path;

use dbc::runtime::Decoder;
use serde::Deserialize;

use super::FitError;

/// A measured quantity the fits understand.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Quantity {
    /// Motor shaft speed, rpm.
    MotorSpeedRpm,
    /// Front (driven) wheel speed, rad/s.
    WheelSpeedFrontRadps,
    /// Rear (free-rolling) wheel speed, rad/s.
    WheelSpeedRearRadps,
    /// Armature current, A, positive motoring (negative generating).
    ArmatureCurrentA,
    /// DC-link voltage at the inverter, V.
    DcLinkVoltageV,
    /// Inverter mode: 0 off, 1 drive, 2 regen (regen.dbc's EcuFast.Mode).
    InverterMode,
    /// Low-side PWM duty in regen, 0..1.
    BoostDuty,
    /// Drive torque request, N·m at the motor shaft.
    DriveTorqueCmdNm,
    /// Pack terminal voltage, V.
    PackVoltageV,
    /// Pack current, A, positive discharging.
    PackCurrentA,
    /// State of charge as the BMS reports it, 0..1.
    Soc,
    /// Pack temperature, °C.
    PackTemperatureDegc,
    /// Front friction-brake torque command (both wheels), N·m.
    FrictionCmdFrontNm,
    /// Rear friction-brake torque command, N·m.
    FrictionCmdRearNm,
    /// Longitudinal acceleration (accelerometer), m/s².
    LongAccelMps2,
    /// Brake pedal travel, %.
    BrakePedalPct,
    /// Accelerator pedal travel, %.
    AccelPedalPct,
}

impl Quantity {
    /// Every quantity, in a fixed order.
    pub const ALL: [Quantity; 17] = [
        Quantity::MotorSpeedRpm,
        Quantity::WheelSpeedFrontRadps,
        Quantity::WheelSpeedRearRadps,
        Quantity::ArmatureCurrentA,
        Quantity::DcLinkVoltageV,
        Quantity::InverterMode,
        Quantity::BoostDuty,
        Quantity::DriveTorqueCmdNm,
        Quantity::PackVoltageV,
        Quantity::PackCurrentA,
        Quantity::Soc,
        Quantity::PackTemperatureDegc,
        Quantity::FrictionCmdFrontNm,
        Quantity::FrictionCmdRearNm,
        Quantity::LongAccelMps2,
        Quantity::BrakePedalPct,
        Quantity::AccelPedalPct,
    ];

    /// The name used in column maps, CSV headers and reports.
    pub fn name(self) -> &'static str {
        match self {
            Quantity::MotorSpeedRpm => "motor_speed_rpm",
            Quantity::WheelSpeedFrontRadps => "wheel_speed_front_radps",
            Quantity::WheelSpeedRearRadps => "wheel_speed_rear_radps",
            Quantity::ArmatureCurrentA => "armature_current_a",
            Quantity::DcLinkVoltageV => "dc_link_voltage_v",
            Quantity::InverterMode => "inverter_mode",
            Quantity::BoostDuty => "boost_duty",
            Quantity::DriveTorqueCmdNm => "drive_torque_cmd_nm",
            Quantity::PackVoltageV => "pack_voltage_v",
            Quantity::PackCurrentA => "pack_current_a",
            Quantity::Soc => "soc",
            Quantity::PackTemperatureDegc => "pack_temperature_degc",
            Quantity::FrictionCmdFrontNm => "friction_cmd_front_nm",
            Quantity::FrictionCmdRearNm => "friction_cmd_rear_nm",
            Quantity::LongAccelMps2 => "long_accel_mps2",
            Quantity::BrakePedalPct => "brake_pedal_pct",
            Quantity::AccelPedalPct => "accel_pedal_pct",
        }
    }

    /// Parses a quantity name.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|q| q.name() == name)
    }

    /// A controller's command (it acts over the interval after it is sent), not a measurement.
    pub fn is_command(self) -> bool {
        matches!(
            self,
            Quantity::InverterMode
                | Quantity::BoostDuty
                | Quantity::DriveTorqueCmdNm
                | Quantity::FrictionCmdFrontNm
                | Quantity::FrictionCmdRearNm
        )
    }

    /// Where regen.dbc carries it.
    fn regen_signal(self) -> &'static str {
        match self {
            Quantity::MotorSpeedRpm => "PlantFast.MotorSpeed",
            Quantity::WheelSpeedFrontRadps => "PlantChassis.WheelSpeedFront",
            Quantity::WheelSpeedRearRadps => "PlantChassis.WheelSpeedRear",
            Quantity::ArmatureCurrentA => "PlantFast.ArmatureCurrent",
            Quantity::DcLinkVoltageV => "PlantFast.DcLinkVoltage",
            Quantity::InverterMode => "EcuFast.Mode",
            Quantity::BoostDuty => "EcuFast.BoostDuty",
            Quantity::DriveTorqueCmdNm => "EcuFast.DriveTorqueReq",
            Quantity::PackVoltageV => "PlantBattery.PackVoltage",
            Quantity::PackCurrentA => "PlantBattery.PackCurrent",
            Quantity::Soc => "PlantBattery.Soc",
            Quantity::PackTemperatureDegc => "PlantBms.PackTemperature",
            Quantity::FrictionCmdFrontNm => "EcuBrake.FrictionTorqueFront",
            Quantity::FrictionCmdRearNm => "EcuBrake.FrictionTorqueRear",
            Quantity::LongAccelMps2 => "PlantChassis.LongAccel",
            Quantity::BrakePedalPct => "PlantDriver.BrakePedal",
            Quantity::AccelPedalPct => "PlantDriver.AccelPedal",
        }
    }
}

/// Where one quantity comes from.
#[derive(Clone, Debug, PartialEq)]
pub struct Source {
    /// `Message.Signal` (logs) or a column name (CSV).
    pub name: String,
    /// Multiplied first …
    pub scale: f64,
    /// … then added.
    pub offset: f64,
}

#[derive(Deserialize)]
#[serde(untagged)]
enum RawSource {
    Name(String),
    Full {
        source: String,
        #[serde(default = "one")]
        scale: f64,
        #[serde(default)]
        offset: f64,
    },
}

fn one() -> f64 {
    1.0
}

/// Quantity → source, plus the time column of a CSV.
#[derive(Clone, Debug, PartialEq)]
pub struct ColumnMap {
    /// The sources.
    pub sources: BTreeMap<Quantity, Source>,
    /// CSV only: the time column, seconds.
    pub time_column: String,
}

impl ColumnMap {
    /// Every quantity from the source `name` gives it, unscaled.
    fn every(name: fn(Quantity) -> &'static str) -> Self {
        let sources = Quantity::ALL
            .into_iter()
            .map(|q| (q, Source { name: name(q).to_string(), scale: 1.0, offset: 0.0 }))
            .collect();
        Self { sources, time_column: "time_s".into() }
    }

    /// regen.dbc's signals.
    pub fn regen() -> Self {
        Self::every(Quantity::regen_signal)
    }

    /// A CSV whose headers are the quantity names.
    pub fn csv_default() -> Self {
        Self::every(Quantity::name)
    }

    /// Reads a map file: `quantity = "Message.Signal"` or `quantity = { source = "…", scale = -1 }`,
    /// and for a CSV `time = "column"`. Only the quantities it names are read; a quantity the
    /// map does not name is absent, and a fit that needs it says so.
    pub fn from_toml(text: &str, file: &str) -> Result<Self, FitError> {
        let table: toml::Table =
            toml::from_str(text).map_err(|e| FitError::input(file, e.message().trim().to_string()))?;
        let mut map = ColumnMap { sources: BTreeMap::new(), time_column: "time_s".into() };
        for (key, value) in table {
            if key == "time" {
                map.time_column = value
                    .as_str()
                    .ok_or_else(|| FitError::input(file, "time: expected a column name (a string)"))?
                    .to_string();
                continue;
            }
            let q = Quantity::from_name(&key).ok_or_else(|| {
                let names: Vec<&str> = Quantity::ALL.iter().map(|q| q.name()).collect();
                FitError::input(file, format!("{key}: not a quantity; expected one of time, {}", names.join(", ")))
            })?;
            let raw: RawSource = value.try_into().map_err(|e: toml::de::Error| {
                FitError::input(
                    file,
                    format!(
                        "{key}: expected \"Message.Signal\" or {{ source = \"…\", scale = …, offset = … }}: {}",
                        e.message().trim()
                    ),
                )
            })?;
            let src = match raw {
                RawSource::Name(name) => Source { name, scale: 1.0, offset: 0.0 },
                RawSource::Full { source, scale, offset } => Source { name: source, scale, offset },
            };
            if !(src.scale.is_finite() && src.offset.is_finite() && src.scale != 0.0) {
                return Err(FitError::input(file, format!("{key}: scale must be finite and non-zero, offset finite")));
            }
            map.sources.insert(q, src);
        }
        Ok(map)
    }
}

/// A signal a message carries for a quantity: (signal name, quantity, scale, offset).
type Wanted = (String, Quantity, f64, f64);

/// One measured column.
#[derive(Clone, Debug, PartialEq)]
pub struct Column {
    /// Values per row (NaN before the first value arrived).
    pub values: Vec<f64>,
    /// Whether the row carries a new value (its message arrived since the previous row).
    pub fresh: Vec<bool>,
}

/// Rows on one time base.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Dataset {
    /// Where it came from (for messages).
    pub origin: String,
    /// Row times, s, non-decreasing.
    pub time_s: Vec<f64>,
    /// The columns present.
    pub columns: BTreeMap<Quantity, Column>,
}

impl Dataset {
    /// Rows.
    pub fn len(&self) -> usize {
        self.time_s.len()
    }

    /// No rows.
    pub fn is_empty(&self) -> bool {
        self.time_s.is_empty()
    }

    /// A column's values, or an error naming it and what needs it.
    pub fn need(&self, q: Quantity, needed_by: &str) -> Result<&[f64], FitError> {
        self.columns.get(&q).map(|c| c.values.as_slice()).ok_or_else(|| FitError::Missing {
            origin: self.origin.clone(),
            quantity: q.name(),
            needed_by: needed_by.to_string(),
        })
    }

    /// A column if present.
    pub fn get(&self, q: Quantity) -> Option<&Column> {
        self.columns.get(&q)
    }

    /// Rows `from..to` as a dataset of their own.
    pub fn slice(&self, from: usize, to: usize) -> Dataset {
        let to = to.min(self.len());
        let from = from.min(to);
        Dataset {
            origin: self.origin.clone(),
            time_s: self.time_s[from..to].to_vec(),
            columns: self
                .columns
                .iter()
                .map(|(q, c)| (*q, Column { values: c.values[from..to].to_vec(), fresh: c.fresh[from..to].to_vec() }))
                .collect(),
        }
    }

    /// A candump `-L` log decoded with `decoder`; `map` names the signals.
    pub fn from_log(reader: impl BufRead, name: &str, decoder: &Decoder, map: &ColumnMap) -> Result<Self, FitError> {
        // Which (message, signal) feeds which quantity; unknown names are errors before any row.
        let mut wanted: BTreeMap<(u32, bool), Vec<Wanted>> = BTreeMap::new();
        for (q, src) in &map.sources {
            let Some((msg, sig)) = src.name.split_once('.') else {
                return Err(FitError::input(name, format!("{}: {:?} is not Message.Signal", q.name(), src.name)));
            };
            let m = decoder
                .database()
                .messages
                .iter()
                .find(|m| m.name == msg)
                .ok_or_else(|| FitError::input(name, format!("{}: no message {msg:?} in the DBC", q.name())))?;
            if !m.signals.iter().any(|s| s.name == sig) {
                return Err(FitError::input(name, format!("{}: message {msg} has no signal {sig:?}", q.name())));
            }
            wanted.entry((m.id, m.extended)).or_default().push((sig.to_string(), *q, src.scale, src.offset));
        }
        // One pass, decoding as it reads: per frame its time, message and a range of the flat
        // `values` (no frame is kept, so a long log costs tens of bytes per frame).
        let mut counts: BTreeMap<(u32, bool), usize> = BTreeMap::new();
        let mut rejected = 0usize;
        let mut frames: Vec<(f64, (u32, bool), u32, u32)> = Vec::new();
        let mut flat: Vec<(Quantity, f64)> = Vec::new();
        for item in bench::logs::log_frames(reader, name) {
            let (line, f) = item.map_err(|e| FitError::input(name, e.to_string()))?;
            let key = (f.id, f.extended);
            let Some(signals) = wanted.get(&key) else { continue };
            if f.error || f.remote {
                continue;
            }
            if frames.last().is_some_and(|(t, ..)| f.time_s < *t) {
                return Err(FitError::input(name, format!("line {line}: time goes backwards ({} s)", f.time_s)));
            }
            let Some(can_id) = f.can_id() else { continue };
            let decoded = match decoder.decode(can_id, &f.data) {
                Ok(d) => d,
                Err(e) => {
                    rejected += 1;
                    if rejected <= 5 {
                        eprintln!("{name}:{line}: skipped: {e}");
                    }
                    continue;
                }
            };
            *counts.entry(key).or_default() += 1;
            let start = flat.len() as u32;
            // A multiplexed signal absent from this frame keeps its last value.
            flat.extend(signals.iter().filter_map(|(sig, q, scale, offset)| {
                decoded.signals.iter().find(|s| s.name == *sig).map(|s| (*q, s.value * scale + offset))
            }));
            frames.push((f.time_s, key, start, flat.len() as u32));
        }
        let Some((&clock, _)) = counts.iter().max_by_key(|(k, n)| (**n, std::cmp::Reverse(**k))) else {
            return Err(FitError::input(name, "no frame of a mapped message in the log"));
        };
        let mut row_times: Vec<f64> = Vec::new();
        for &(t, key, ..) in &frames {
            if key == clock && row_times.last() != Some(&t) {
                row_times.push(t);
            }
        }
        let events: Vec<(f64, &[(Quantity, f64)])> =
            frames.iter().map(|&(t, _, a, b)| (t, &flat[a as usize..b as usize])).collect();
        // A row at time t: sensors as read at t (frames stamped up to and including t), commands
        // as they acted over the interval that ends at t (frames stamped before t).
        let mut latest: BTreeMap<Quantity, f64> = BTreeMap::new();
        let mut arrived: BTreeMap<Quantity, bool> = BTreeMap::new();
        let mut ds = Dataset { origin: name.to_string(), ..Dataset::default() };
        for q in map.sources.keys() {
            ds.columns.insert(*q, Column { values: Vec::new(), fresh: Vec::new() });
        }
        let (mut sensors_at, mut commands_at) = (0, 0);
        for &t in &row_times {
            while sensors_at < events.len() && events[sensors_at].0 <= t {
                for &(q, v) in events[sensors_at].1.iter().filter(|(q, _)| !q.is_command()) {
                    latest.insert(q, v);
                    arrived.insert(q, true);
                }
                sensors_at += 1;
            }
            while commands_at < events.len() && events[commands_at].0 < t {
                for &(q, v) in events[commands_at].1.iter().filter(|(q, _)| q.is_command()) {
                    latest.insert(q, v);
                    arrived.insert(q, true);
                }
                commands_at += 1;
            }
            ds.time_s.push(t);
            for (q, col) in ds.columns.iter_mut() {
                col.values.push(latest.get(q).copied().unwrap_or(f64::NAN));
                col.fresh.push(arrived.insert(*q, false).unwrap_or(false));
            }
        }
        if rejected > 5 {
            eprintln!("{name}: {rejected} frames could not be decoded in all");
        }
        // Columns that never received a value are absent, so a fit that needs one says so.
        ds.columns.retain(|_, c| c.values.iter().any(|v| v.is_finite()));
        Ok(ds)
    }

    /// A CSV with a header row; `map` names the columns (absent columns are absent quantities).
    pub fn from_csv(text: &str, name: &str, map: &ColumnMap) -> Result<Self, FitError> {
        Self::from_csv_reader(text.as_bytes(), name, map)
    }

    /// [`Dataset::from_csv`] read line by line: only the parsed columns are kept, so a file
    /// costs its numbers (8 bytes a value and a flag), not its text as well.
    pub fn from_csv_reader(mut reader: impl BufRead, name: &str, map: &ColumnMap) -> Result<Self, FitError> {
        let mut buf = String::new();
        let mut line_no = 0usize;
        // The next line that is neither blank nor a comment, with its 1-based number.
        let mut next = |buf: &mut String| -> Result<Option<usize>, FitError> {
            loop {
                buf.clear();
                let n = reader
                    .read_line(buf)
                    .map_err(|e| FitError::input(name, format!("line {}: cannot read: {e}", line_no + 1)))?;
                if n == 0 {
                    return Ok(None);
                }
                line_no += 1;
                let l = buf.trim_end_matches(['\n', '\r']);
                if !l.trim().is_empty() && !l.starts_with('#') {
                    return Ok(Some(line_no));
                }
            }
        };
        if next(&mut buf)?.is_none() {
            return Err(FitError::input(name, "empty file: expected a header row"));
        }
        let headers: Vec<String> =
            buf.trim_end_matches(['\n', '\r']).split(',').map(|h| h.trim().to_string()).collect();
        let find = |col: &str| headers.iter().position(|h| *h == col);
        let t_idx = find(&map.time_column).ok_or_else(|| {
            FitError::input(
                name,
                format!("line 1: no time column {:?} (set `time = \"…\"` in the column map)", map.time_column),
            )
        })?;
        let picked: Vec<(Quantity, usize, f64, f64)> =
            map.sources.iter().filter_map(|(q, s)| find(&s.name).map(|i| (*q, i, s.scale, s.offset))).collect();
        let mut ds = Dataset { origin: name.to_string(), ..Dataset::default() };
        for (q, ..) in &picked {
            ds.columns.insert(*q, Column { values: Vec::new(), fresh: Vec::new() });
        }
        while let Some(i) = next(&mut buf)? {
            let line = buf.trim_end_matches(['\n', '\r']);
            let cells: Vec<&str> = line.split(',').map(str::trim).collect();
            if cells.len() != headers.len() {
                return Err(FitError::input(
                    name,
                    format!("line {i}: {} fields, expected {} as in the header", cells.len(), headers.len()),
                ));
            }
            let parse = |j: usize| -> Result<f64, FitError> {
                let cell = cells[j];
                if cell.is_empty() {
                    return Ok(f64::NAN);
                }
                cell.parse::<f64>().map_err(|_| {
                    FitError::input(name, format!("line {i}, column {}: {cell:?} is not a number", headers[j]))
                })
            };
            let t = parse(t_idx)?;
            if !t.is_finite() || ds.time_s.last().is_some_and(|p| t < *p) {
                return Err(FitError::input(name, format!("line {i}: time must be finite and non-decreasing")));
            }
            ds.time_s.push(t);
            for &(q, j, scale, offset) in &picked {
                let v = parse(j)?;
                let col = ds.columns.get_mut(&q).expect("inserted above");
                col.values.push(v * scale + offset);
                col.fresh.push(v.is_finite());
            }
        }
        ds.columns.retain(|_, c| c.values.iter().any(|v| v.is_finite()));
        Ok(ds)
    }

    /// Reads `path` as a CSV (`.csv`) or a candump log (anything else).
    pub fn read(path: &Path, decoder: &Decoder, map: Option<&ColumnMap>) -> Result<Self, FitError> {
        let name = path.display().to_string();
        let is_csv = path.extension().is_some_and(|e| e.eq_ignore_ascii_case("csv"));
        if is_csv {
            let file = std::fs::File::open(path).map_err(|e| FitError::input(&name, format!("cannot read: {e}")))?;
            Self::from_csv_reader(std::io::BufReader::new(file), &name, map.unwrap_or(&ColumnMap::csv_default()))
        } else {
            let file = std::fs::File::open(path).map_err(|e| FitError::input(&name, format!("cannot read: {e}")))?;
            Self::from_log(std::io::BufReader::new(file), &name, decoder, map.unwrap_or(&ColumnMap::regen()))
        }
    }
}
