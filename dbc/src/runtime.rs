//! Decoding any frame of any DBC at run time, for logs and monitoring.
//!
//! The generated codec knows only `regen.dbc`; this decoder reads a DBC given at run time (a
//! user's own, or `regen.dbc` embedded in the binary) and decodes frames by id with the same
//! [`crate::bits`] and [`crate::spec::Layout`] code the generated codec uses.

use std::collections::HashMap;
use std::path::Path;

use crate::bits;
use crate::model::Mux;
use crate::model::{Database, LoadError, Message};

/// The text of `regen.dbc` this crate was built from.
pub const REGEN_DBC: &str = include_str!("../regen.dbc");

/// Why a frame could not be decoded.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum DecodeError {
    /// No message has this id.
    #[error("unknown id {id:#x}{}", if *.extended { " (extended)" } else { "" })]
    UnknownId {
        /// Frame id's raw number.
        id: u32,
        /// Whether it is a 29-bit id.
        extended: bool,
    },
    /// Payload length differs from the DLC in the DBC.
    #[error("{message}: expected {expected} data bytes, got {actual}")]
    WrongLength {
        /// Message name.
        message: String,
        /// DLC from the DBC.
        expected: usize,
        /// Bytes in the frame.
        actual: usize,
    },
}

/// One decoded signal.
#[derive(Debug, Clone, PartialEq)]
pub struct DecodedSignal<'a> {
    /// Signal name.
    pub name: &'a str,
    /// Raw integer.
    pub raw: i64,
    /// Physical value.
    pub value: f64,
    /// Value-table label for the raw value, if any.
    pub label: Option<&'a str>,
}

/// One decoded frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Decoded<'a> {
    /// The message definition.
    pub message: &'a Message,
    /// Signals in DBC order.
    pub signals: Vec<DecodedSignal<'a>>,
}

fn raw(id: embedded_can::Id) -> u32 {
    match id {
        embedded_can::Id::Standard(s) => u32::from(s.as_raw()),
        embedded_can::Id::Extended(e) => e.as_raw(),
    }
}

fn is_ext(id: embedded_can::Id) -> bool {
    matches!(id, embedded_can::Id::Extended(_))
}

/// A DBC indexed by id.
#[derive(Debug, Clone)]
pub struct Decoder {
    db: Database,
    index: HashMap<embedded_can::Id, usize>,
}

impl Decoder {
    /// Indexes a parsed database (the first message wins where ids repeat; `problems` reports it).
    pub fn new(db: Database) -> Self {
        let mut index = HashMap::new();
        for (i, m) in db.messages.iter().enumerate() {
            // An id the DBC writes out of its format's range names no frame that can exist.
            if let Some(id) = m.can_id() {
                index.entry(id).or_insert(i);
            }
        }
        Self { db, index }
    }

    /// The embedded `regen.dbc`.
    pub fn regen() -> Self {
        // The build script has already parsed and validated this exact text.
        match Database::parse(REGEN_DBC, "dbc/regen.dbc") {
            Ok(db) => Self::new(db),
            Err(e) => unreachable!("regen.dbc was validated at build time: {e}"),
        }
    }

    /// The embedded `regen.dbc`, parsed once per process and shared.
    pub fn regen_shared() -> &'static Self {
        static REGEN: std::sync::OnceLock<Decoder> = std::sync::OnceLock::new();
        REGEN.get_or_init(Self::regen)
    }

    /// Reads and parses a DBC file, UTF-8 or Windows-1252 ([`crate::model::dbc_text`]).
    pub fn from_file(path: &Path) -> Result<Self, LoadError> {
        let name = path.display().to_string();
        let error = |detail: String| LoadError { file: name.clone(), line: None, detail };
        let bytes = std::fs::read(path).map_err(|e| error(format!("cannot read: {e}")))?;
        let (text, encoding) = crate::model::dbc_text(&bytes).map_err(|why| error(format!("not a DBC file: {why}")))?;
        let mut db = Database::parse(&text, &name)?;
        db.encoding = encoding;
        Ok(Self::new(db))
    }

    /// The database.
    pub fn database(&self) -> &Database {
        &self.db
    }

    /// The message for an id.
    pub fn message(&self, id: embedded_can::Id) -> Option<&Message> {
        self.index.get(&id).map(|&i| &self.db.messages[i])
    }

    /// [`Self::decode`] for an id read from a log as a number and a format; an id that does not fit
    /// its format is an unknown id.
    pub fn decode_raw(&self, raw_id: u32, extended: bool, data: &[u8]) -> Result<Decoded<'_>, DecodeError> {
        let id = if extended {
            embedded_can::ExtendedId::new(raw_id).map(embedded_can::Id::Extended)
        } else {
            u16::try_from(raw_id).ok().and_then(embedded_can::StandardId::new).map(embedded_can::Id::Standard)
        };
        match id {
            Some(id) => self.decode(id, data),
            None => Err(DecodeError::UnknownId { id: raw_id, extended }),
        }
    }

    /// Decodes a frame. Payload length must equal the DLC.
    pub fn decode(&self, id: embedded_can::Id, data: &[u8]) -> Result<Decoded<'_>, DecodeError> {
        let message = self.message(id).ok_or(DecodeError::UnknownId { id: raw(id), extended: is_ext(id) })?;
        if data.len() != message.size {
            return Err(DecodeError::WrongLength {
                message: message.name.clone(),
                expected: message.size,
                actual: data.len(),
            });
        }
        // The switch's raw value picks the multiplexed signals present (the first switch: simple
        // multiplexing, and the top level of extended multiplexing).
        let switch = message
            .signals
            .iter()
            .find(|s| matches!(s.mux, Mux::Switch))
            .map(|s| bits::extract(data, &s.layout) as u64 & bits_mask(u32::from(s.layout.len)));
        let signals = message
            .signals
            .iter()
            .filter(|s| match s.mux {
                Mux::Plain | Mux::Switch => true,
                Mux::When(v) | Mux::SwitchWhen(v) => switch == Some(v),
            })
            .map(|s| {
                let raw = bits::extract(data, &s.layout);
                // An unsigned 64-bit signal's raw value does not fit i64: read it as u64.
                let unsigned = !s.layout.signed && raw < 0;
                let value = if unsigned {
                    raw as u64 as f64 * s.layout.factor + s.layout.offset
                } else {
                    s.layout.to_physical(raw)
                };
                DecodedSignal {
                    name: &s.name,
                    raw,
                    value,
                    label: s.values.iter().find(|(r, _)| *r == raw).map(|(_, l)| l.as_str()),
                }
            })
            .collect();
        Ok(Decoded { message, signals })
    }
}

fn bits_mask(len: u32) -> u64 {
    if len >= 64 { u64::MAX } else { (1u64 << len) - 1 }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::messages::{EcuFast, EcuFastMode, PlantFast};

    fn sid(raw: u16) -> embedded_can::Id {
        embedded_can::Id::Standard(embedded_can::StandardId::new(raw).unwrap())
    }

    const MUX_DBC: &str = r#"VERSION ""
NS_ :
BS_:
BU_: A
BO_ 256 Muxed: 8 A
 SG_ Switch M : 0|8@1+ (1,0) [0|255] "-" A
 SG_ Speed m1 : 8|16@1+ (0.1,0) [0|6553.5] "km/h" A
 SG_ Temp m2 : 8|8@1- (1,0) [-128|127] "degC" A
 SG_ Always : 24|8@1+ (1,0) [0|255] "-" A
BO_ 512 Wide: 8 A
 SG_ Big : 0|64@1+ (1,0) [0|18446744073709551615] "-" A
"#;

    fn mux_decoder() -> Decoder {
        let dir = std::env::temp_dir().join(format!("dbc-mux-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("mux.dbc");
        std::fs::write(&p, MUX_DBC).unwrap();
        Decoder::from_file(&p).unwrap()
    }

    #[test]
    fn only_the_active_multiplexed_branch_is_decoded() {
        let d = mux_decoder();
        let names = |data: &[u8]| -> Vec<String> {
            d.decode(sid(256), data).unwrap().signals.iter().map(|s| s.name.to_string()).collect()
        };
        assert_eq!(names(&[1, 0x10, 0, 7, 0, 0, 0, 0]), ["Switch", "Speed", "Always"]);
        assert_eq!(names(&[2, 0xFE, 0, 7, 0, 0, 0, 0]), ["Switch", "Temp", "Always"]);
        assert_eq!(names(&[9, 0, 0, 7, 0, 0, 0, 0]), ["Switch", "Always"]);
        let temp = d.decode(sid(256), &[2, 0xFE, 0, 7, 0, 0, 0, 0]).unwrap();
        assert_eq!(temp.signals[1].value, -2.0);
    }

    #[test]
    fn unsigned_64_bit_signals_read_as_unsigned() {
        let d = mux_decoder();
        let v = d.decode(sid(512), &[0xFF; 8]).unwrap().signals[0].value;
        assert_eq!(v, u64::MAX as f64);
    }

    #[test]
    fn runtime_decoder_reads_what_the_generated_codec_wrote() {
        let mut f = PlantFast::new();
        f.set_motor_speed_rpm(-1234.0).unwrap().set_armature_current_a(-250.5).unwrap().set_hall_sector_raw(5).unwrap();
        f.protect(9);
        let d = Decoder::regen();
        let decoded = d.decode(PlantFast::ID, f.bytes()).unwrap();
        let get = |n: &str| decoded.signals.iter().find(|s| s.name == n).unwrap().value;
        assert_eq!(get("MotorSpeed"), -1234.0);
        assert_eq!(get("ArmatureCurrent"), -250.5);
        assert_eq!(get("HallSector"), 5.0);
        assert_eq!(get("AliveCounter"), 9.0);
    }

    #[test]
    fn labels_come_from_the_value_table() {
        let mut f = EcuFast::new();
        f.set_mode(EcuFastMode::Regen);
        let d = Decoder::regen();
        let decoded = d.decode(EcuFast::ID, f.bytes()).unwrap();
        assert_eq!(decoded.signals.iter().find(|s| s.name == "Mode").unwrap().label, Some("Regen"));
    }

    #[test]
    fn unknown_ids_and_wrong_lengths_are_errors() {
        let d = Decoder::regen();
        assert_eq!(d.decode(sid(0x7FF), &[0; 8]).unwrap_err(), DecodeError::UnknownId { id: 0x7FF, extended: false });
        assert!(matches!(
            d.decode(PlantFast::ID, &[0; 7]),
            Err(DecodeError::WrongLength { expected: 8, actual: 7, .. })
        ));
        assert!(
            d.decode(embedded_can::Id::Extended(embedded_can::ExtendedId::new(PlantFast::RAW_ID).unwrap()), &[0; 8])
                .is_err(),
            "an extended id is another frame"
        );
    }
}
