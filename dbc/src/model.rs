//! A DBC file as this project uses it: parsed with `can-dbc`, flattened into owned types, checked
//! for the problems that break a codec (overlaps, bits outside the frame, ranges the bits cannot
//! hold, missing cycle times), and costed in bus load.
//!
//! The build script includes this file to generate the typed codec, and `hilbench dbc check` and
//! the run-time decoder use it through [`crate::runtime`], so a DBC the generator accepts is
//! exactly a DBC the checker passes.

use std::collections::BTreeMap;
use std::fmt;

use crate::spec::{ByteOrder, Layout, SendType, worst_case_frame_bits};

/// A DBC that could not be read at all.
#[derive(Debug, Clone, PartialEq)]
pub struct LoadError {
    /// File name as given by the caller.
    pub file: String,
    /// 1-based line, when known.
    pub line: Option<usize>,
    /// What went wrong and what was expected.
    pub detail: String,
}

impl fmt::Display for LoadError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.line {
            Some(line) => write!(f, "{}:{}: {}", self.file, line, self.detail),
            None => write!(f, "{}: {}", self.file, self.detail),
        }
    }
}

impl std::error::Error for LoadError {}

/// A signal's role in a multiplexed message (`M`, `m3`, `m3M` in the DBC).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mux {
    /// Always present.
    Plain,
    /// The multiplexer switch.
    Switch,
    /// Present when the switch's raw value is this.
    When(u64),
    /// Present when the switch is this, and itself a switch (extended multiplexing).
    SwitchWhen(u64),
}

/// One signal of a message.
#[derive(Debug, Clone, PartialEq)]
pub struct Signal {
    /// Name in the DBC.
    pub name: String,
    /// Position and scaling.
    pub layout: Layout,
    /// DBC minimum (physical).
    pub min: f64,
    /// DBC maximum (physical).
    pub max: f64,
    /// Unit string.
    pub unit: String,
    /// Receiving nodes.
    pub receivers: Vec<String>,
    /// Value table (`VAL_`), raw value → label, sorted by raw value.
    pub values: Vec<(i64, String)>,
    /// `CM_ SG_` comment.
    pub comment: Option<String>,
    /// Names of the bits of a bit-field signal, bit 0 first (the `BitNames` signal attribute, a
    /// comma-separated list); empty for other signals.
    pub bit_names: Vec<String>,
    /// `GenSigStartValue` (or that attribute's default), a raw value as CANdb++ defines it: what
    /// the sender puts in the signal before it has a value of its own. A restbus sends it.
    pub start_raw: Option<f64>,
    /// Part of a multiplexed group (not supported by the generated codec).
    pub multiplexed: bool,
    /// Its role in multiplexing: plain, the switch, or present when the switch has a value.
    pub mux: Mux,
    /// 1-based line of its `SG_` in the file.
    pub line: usize,
}

/// One message.
#[derive(Debug, Clone, PartialEq)]
pub struct Message {
    /// CAN id without flags.
    pub id: u32,
    /// 29-bit id.
    pub extended: bool,
    /// Name in the DBC.
    pub name: String,
    /// DLC in bytes.
    pub size: usize,
    /// Transmitting node.
    pub sender: String,
    /// `GenMsgCycleTime` in ms, if set and non-zero.
    pub cycle_time_ms: Option<u32>,
    /// `E2EProtected` is "Yes".
    pub e2e: bool,
    /// `GenMsgSendType` (default `Cyclic`).
    pub send_type: SendType,
    /// `GenMsgStartDelayTime` in ms (default 0): the phase of a cyclic message within its cycle.
    pub start_delay_ms: u32,
    /// `CM_ BO_` comment.
    pub comment: Option<String>,
    /// Signals in file order.
    pub signals: Vec<Signal>,
    /// 1-based line of its `BO_` in the file.
    pub line: usize,
}

impl Message {
    /// The identifier, `None` if the DBC writes one that does not fit its format (a problem
    /// [`Database::problems`] reports).
    pub fn can_id(&self) -> Option<embedded_can::Id> {
        if self.extended {
            embedded_can::ExtendedId::new(self.id).map(embedded_can::Id::Extended)
        } else {
            u16::try_from(self.id).ok().and_then(embedded_can::StandardId::new).map(embedded_can::Id::Standard)
        }
    }

    /// A signal by name.
    pub fn signal(&self, name: &str) -> Option<&Signal> {
        self.signals.iter().find(|s| s.name == name)
    }
}

/// A parsed DBC.
#[derive(Debug, Clone, PartialEq)]
pub struct Database {
    /// File name as given.
    pub file: String,
    /// `VERSION` string.
    pub version: String,
    /// `BU_` nodes.
    pub nodes: Vec<String>,
    /// Messages in file order.
    pub messages: Vec<Message>,
    /// Database comment.
    pub comment: Option<String>,
    /// What loading found that the model does not keep (VAL_ tables of no signal).
    pub load_problems: Vec<Problem>,
    /// How the file's bytes were read as text.
    pub encoding: TextEncoding,
}

/// How a DBC file's bytes became text.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum TextEncoding {
    /// UTF-8 (or plain ASCII), a byte-order mark skipped.
    #[default]
    Utf8,
    /// Windows-1252, the code page CANdb++ and other Windows tools write (`°C`, `Kühlmittel`).
    Windows1252,
}

impl TextEncoding {
    /// The name users know it by.
    pub fn name(self) -> &'static str {
        match self {
            TextEncoding::Utf8 => "UTF-8",
            TextEncoding::Windows1252 => "Windows-1252",
        }
    }
}

/// Windows-1252's 0x80..=0x9F; the five bytes it leaves undefined map to the C1 control of the same
/// number, as the WHATWG Encoding Standard (and so every browser) decodes them.
const CP1252_80_9F: [char; 32] = [
    '\u{20AC}', '\u{0081}', '\u{201A}', '\u{0192}', '\u{201E}', '\u{2026}', '\u{2020}', '\u{2021}', '\u{02C6}',
    '\u{2030}', '\u{0160}', '\u{2039}', '\u{0152}', '\u{008D}', '\u{017D}', '\u{008F}', '\u{0090}', '\u{2018}',
    '\u{2019}', '\u{201C}', '\u{201D}', '\u{2022}', '\u{2013}', '\u{2014}', '\u{02DC}', '\u{2122}', '\u{0161}',
    '\u{203A}', '\u{0153}', '\u{009D}', '\u{017E}', '\u{0178}',
];

/// A DBC file's bytes as text, read as the tools that write DBC files do: UTF-8 when the bytes are
/// UTF-8 (a byte-order mark skipped), otherwise Windows-1252, in which every byte is a character.
/// `Err` for a file that is not text at all (a NUL byte: no DBC writer emits one).
pub fn dbc_text(bytes: &[u8]) -> Result<(std::borrow::Cow<'_, str>, TextEncoding), &'static str> {
    if bytes.starts_with(b"\xFF\xFE") || bytes.starts_with(b"\xFE\xFF") {
        return Err("UTF-16 text: save it as UTF-8 or Windows-1252");
    }
    if bytes.contains(&0) {
        return Err("binary data (NUL bytes), not text");
    }
    let body = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes);
    if let Ok(text) = std::str::from_utf8(body) {
        return Ok((std::borrow::Cow::Borrowed(text), TextEncoding::Utf8));
    }
    let text = body
        .iter()
        .map(|&b| match b {
            0x80..=0x9F => CP1252_80_9F[usize::from(b - 0x80)],
            _ => char::from(b),
        })
        .collect();
    Ok((std::borrow::Cow::Owned(text), TextEncoding::Windows1252))
}

/// How bad a [`Problem`] is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Severity {
    /// The DBC is broken: frames would decode wrong or ambiguously (duplicate ids, overlapping
    /// or out-of-frame signals, a zero factor, no messages at all).
    Error,
    /// The DBC is valid but breaks this project's contract: every signal has a unit, every
    /// message a cycle time, ranges fit their raw bits, no multiplexing, the E2E layout. The
    /// generated codec and `hilbench dbc check --strict` require these; other DBCs need not.
    Lint,
}

/// Something wrong with a DBC that still parsed.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Problem {
    /// 1-based line.
    pub line: usize,
    /// Message, and signal where it applies.
    pub place: String,
    /// What is wrong and what was expected.
    pub text: String,
    /// Error or lint.
    pub severity: Severity,
}

impl fmt::Display for Problem {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}: {}", self.line, self.place, self.text)
    }
}

/// Bus load of one message.
#[derive(Debug, Clone, PartialEq)]
pub struct MessageLoad {
    /// Message name.
    pub name: String,
    /// CAN id.
    pub id: u32,
    /// Worst-case stuffed frame length in bits.
    pub frame_bits: u32,
    /// Cycle time, ms.
    pub cycle_time_ms: u32,
    /// Share of the bus, 0..1.
    pub load: f64,
}

/// Bus load of a schedule.
#[derive(Debug, Clone, PartialEq)]
pub struct BusLoad {
    /// Bitrate it was computed for.
    pub bitrate_bps: u32,
    /// Per cyclic message.
    pub messages: Vec<MessageLoad>,
    /// Sum over messages, 0..1.
    pub total: f64,
}

fn numeric(v: &can_dbc::NumericValue) -> f64 {
    match *v {
        can_dbc::NumericValue::Uint(u) => u as f64,
        can_dbc::NumericValue::Int(i) => i as f64,
        can_dbc::NumericValue::Double(d) => d,
    }
}

fn attribute_number(v: &can_dbc::AttributeValue) -> Option<f64> {
    match v {
        can_dbc::AttributeValue::Uint(u) => Some(*u as f64),
        can_dbc::AttributeValue::Int(i) => Some(*i as f64),
        can_dbc::AttributeValue::Double(d) => Some(*d),
        can_dbc::AttributeValue::String(_) => None,
    }
}

/// The label of an ENUM attribute's value, which a DBC may write as the label or as its index.
fn enum_label(dbc: &can_dbc::Dbc, name: &str, v: Option<&can_dbc::AttributeValue>) -> Option<String> {
    let labels = dbc.attribute_definitions.iter().find_map(|d| match d {
        can_dbc::AttributeDefinition::Message(n, can_dbc::AttributeValueType::Enum(values)) if n == name => {
            Some(values)
        }
        _ => None,
    });
    match v? {
        can_dbc::AttributeValue::String(s) => Some(s.clone()),
        v => {
            let i = attribute_number(v)?;
            labels.and_then(|l| l.get(i as usize)).cloned()
        }
    }
}

/// 1-based line of the first line that starts (after blanks) with `prefix`, searching from line
/// `from` (1-based); `from` itself when nothing matches.
/// The id a `BO_ ID NAME:` line writes for message `name` (without bit 31, the extended flag).
fn written_id(lines: &[&str], name: &str) -> Option<u32> {
    lines.iter().find_map(|l| {
        let mut t = l.trim_start().strip_prefix("BO_ ")?.split_whitespace();
        let id: u64 = t.next()?.parse().ok()?;
        let n = t.next()?.trim_end_matches(':');
        (n == name).then_some((id & 0x7FFF_FFFF) as u32)
    })
}

fn find_line(lines: &[&str], from: usize, prefix: &str) -> usize {
    lines
        .iter()
        .enumerate()
        .skip(from.saturating_sub(1))
        .find(|(_, l)| l.trim_start().starts_with(prefix))
        .map_or(from, |(i, _)| i + 1)
}

/// Line and message from a can-dbc error; pest errors render as ` --> line:col` plus context.
fn describe_parse_error(err: &can_dbc::DbcError) -> (Option<usize>, String) {
    let text = err.to_string();
    let line = text.lines().find_map(|l| {
        let rest = l.trim_start().strip_prefix("-->")?;
        rest.trim().split(':').next()?.parse::<usize>().ok()
    });
    let summary = text
        .lines()
        .rev()
        .find(|l| l.contains('=') && l.contains("expected"))
        .map(|l| l.trim().trim_start_matches('=').trim().to_string())
        .unwrap_or_else(|| text.lines().last().unwrap_or("").trim().to_string());
    (line, format!("not valid DBC syntax: {summary}"))
}

impl Database {
    /// Parses DBC text. `file` names it in errors.
    pub fn parse(text: &str, file: &str) -> Result<Database, LoadError> {
        let dbc = can_dbc::Dbc::try_from(text).map_err(|e| {
            let (line, detail) = describe_parse_error(&e);
            LoadError { file: file.to_string(), line, detail }
        })?;
        let lines: Vec<&str> = text.lines().collect();
        let cycle_default = dbc.attribute_default("GenMsgCycleTime").and_then(attribute_number);
        let mut messages = Vec::with_capacity(dbc.messages.len());
        for m in &dbc.messages {
            // Vector's tools park signals that belong to no message in this pseudo-message (id
            // 0xC0000000, DLC 0); it is not a frame, and cantools drops it too.
            if m.name == "VECTOR__INDEPENDENT_SIG_MSG" {
                continue;
            }
            let (mut id, extended) = match m.id {
                can_dbc::MessageId::Standard(id) => (u32::from(id), false),
                can_dbc::MessageId::Extended(id) => (id, true),
            };
            // can-dbc keeps a standard id in 16 bits: a DBC that writes an over-long standard id
            // (no bit 31) would silently decode under a truncated one. Take the id from the text.
            let written = written_id(&lines, &m.name);
            if let Some(w) = written
                && !extended
            {
                id = w;
            }
            let msg_line = written.map_or_else(
                || find_line(&lines, 1, &format!("BO_ {} {}", m.id.raw(), m.name)),
                |_| find_line(&lines, 1, &format!("BO_ {} {}", if extended { id | 0x8000_0000 } else { id }, m.name)),
            );
            let cycle = dbc
                .message_attribute(m.id, "GenMsgCycleTime")
                .and_then(attribute_number)
                .or(cycle_default)
                .filter(|c| *c > 0.0 && *c <= f64::from(u32::MAX))
                .map(|c| c as u32);
            let start_delay_ms = dbc
                .message_attribute(m.id, "GenMsgStartDelayTime")
                .and_then(attribute_number)
                .or_else(|| dbc.attribute_default("GenMsgStartDelayTime").and_then(attribute_number))
                .filter(|d| *d >= 0.0 && *d <= f64::from(u32::MAX))
                .map_or(0, |d| d as u32);
            let send_label = enum_label(&dbc, "GenMsgSendType", dbc.message_attribute(m.id, "GenMsgSendType"))
                .or_else(|| enum_label(&dbc, "GenMsgSendType", dbc.attribute_default("GenMsgSendType")));
            let send_type = match send_label.as_deref() {
                None => SendType::Cyclic,
                Some(l) => SendType::from_label(l).ok_or_else(|| LoadError {
                    file: file.to_string(),
                    line: Some(msg_line),
                    detail: format!(
                        "{}: GenMsgSendType {l:?} is not a send type this bench knows (Cyclic, Spontaneous, CyclicIfActive, NoMsgSendType and their Vector spellings)",
                        m.name
                    ),
                })?,
            };
            let e2e = match dbc.message_attribute(m.id, "E2EProtected") {
                // ENUM attributes are stored by index ("No","Yes") or by label.
                Some(can_dbc::AttributeValue::String(s)) => s == "Yes",
                Some(v) => attribute_number(v) == Some(1.0),
                None => false,
            };
            let mut signals = Vec::with_capacity(m.signals.len());
            for s in &m.signals {
                let line = find_line(&lines, msg_line, &format!("SG_ {} ", s.name));
                let start_bit = u16::try_from(s.start_bit).map_err(|_| LoadError {
                    file: file.to_string(),
                    line: Some(line),
                    detail: format!("{}.{}: start bit {} is not below 65536", m.name, s.name, s.start_bit),
                })?;
                let len = u8::try_from(s.size).ok().filter(|l| (1..=64).contains(l)).ok_or_else(|| LoadError {
                    file: file.to_string(),
                    line: Some(line),
                    detail: format!("{}.{}: length {} is not 1..=64 bits", m.name, s.name, s.size),
                })?;
                let mut values: Vec<(i64, String)> = dbc
                    .value_descriptions_for_signal(m.id, &s.name)
                    .map(|v| v.iter().map(|d| (d.id, d.description.clone())).collect())
                    .unwrap_or_default();
                values.sort_by_key(|(raw, _)| *raw);
                signals.push(Signal {
                    name: s.name.clone(),
                    layout: Layout {
                        start_bit,
                        len,
                        byte_order: match s.byte_order {
                            can_dbc::ByteOrder::LittleEndian => ByteOrder::LittleEndian,
                            can_dbc::ByteOrder::BigEndian => ByteOrder::BigEndian,
                        },
                        signed: matches!(s.value_type, can_dbc::ValueType::Signed),
                        factor: s.factor,
                        offset: s.offset,
                    },
                    min: numeric(&s.min),
                    max: numeric(&s.max),
                    unit: s.unit.clone(),
                    receivers: s.receivers.clone(),
                    values,
                    comment: dbc.signal_comment(m.id, &s.name).map(str::to_string),
                    bit_names: match dbc.signal_attribute(m.id, &s.name, "BitNames") {
                        Some(can_dbc::AttributeValue::String(names)) => {
                            names.split(',').map(|n| n.trim().to_string()).filter(|n| !n.is_empty()).collect()
                        }
                        _ => Vec::new(),
                    },
                    start_raw: dbc
                        .signal_attribute(m.id, &s.name, "GenSigStartValue")
                        .and_then(attribute_number)
                        .or_else(|| dbc.attribute_default("GenSigStartValue").and_then(attribute_number)),
                    multiplexed: !matches!(s.multiplexer_indicator, can_dbc::MultiplexIndicator::Plain),
                    mux: match s.multiplexer_indicator {
                        can_dbc::MultiplexIndicator::Plain => Mux::Plain,
                        can_dbc::MultiplexIndicator::Multiplexor => Mux::Switch,
                        can_dbc::MultiplexIndicator::MultiplexedSignal(v) => Mux::When(v),
                        can_dbc::MultiplexIndicator::MultiplexorAndMultiplexedSignal(v) => Mux::SwitchWhen(v),
                    },
                    line,
                });
            }
            messages.push(Message {
                id,
                extended,
                name: m.name.clone(),
                size: usize::try_from(m.size).unwrap_or(usize::MAX),
                sender: m.transmitter.clone().unwrap_or_default(),
                cycle_time_ms: cycle,
                e2e,
                send_type,
                start_delay_ms,
                comment: dbc.message_comment(m.id).map(str::to_string),
                signals,
                line: msg_line,
            });
        }
        let comment = dbc.comments.iter().find_map(|c| match c {
            can_dbc::Comment::Plain { comment } => Some(comment.clone()),
            _ => None,
        });
        let mut load_problems = Vec::new();
        for vd in &dbc.value_descriptions {
            if let can_dbc::ValueDescription::Signal { message_id, name, .. } = vd {
                let known =
                    dbc.messages.iter().any(|m| m.id == *message_id && m.signals.iter().any(|s| s.name == *name));
                if !known {
                    load_problems.push(Problem {
                        line: find_line(&lines, 1, &format!("VAL_ {} {name}", message_id.raw())),
                        place: format!("VAL_ {} {name}", message_id.raw()),
                        text: "a value table for a signal this message does not have (cantools refuses the file)"
                            .into(),
                        severity: Severity::Lint,
                    });
                }
            }
        }
        Ok(Database {
            file: file.to_string(),
            version: dbc.version.0.clone(),
            nodes: dbc.nodes.iter().map(|n| n.0.clone()).collect(),
            messages,
            comment,
            load_problems,
            encoding: TextEncoding::Utf8,
        })
    }

    /// A message by id.
    pub fn message(&self, id: embedded_can::Id) -> Option<&Message> {
        self.messages.iter().find(|m| m.can_id() == Some(id))
    }

    /// A message by name.
    pub fn message_by_name(&self, name: &str) -> Option<&Message> {
        self.messages.iter().find(|m| m.name == name)
    }

    /// Everything that would make the codec wrong or the schedule unknowable.
    pub fn problems(&self) -> Vec<Problem> {
        let mut out = self.load_problems.clone();
        // An empty VERSION is what most tools write (and the generator refuses it); a written one
        // that is not MAJOR.MINOR is a mistake worth a lint.
        if !self.version.trim().is_empty() && crate::spec::parse_version(&self.version).is_none() {
            out.push(Problem {
                line: 1,
                place: "VERSION".into(),
                text: format!(
                    "{:?} is not MAJOR.MINOR (each 0..=255): boards compare the message set's version, so it must be one",
                    self.version
                ),
                severity: Severity::Lint,
            });
        }
        let mut by_id: BTreeMap<(u32, bool), &Message> = BTreeMap::new();
        let mut by_name: BTreeMap<&str, &Message> = BTreeMap::new();
        for m in &self.messages {
            let place = m.name.clone();
            let mut problem = |severity: Severity, line: usize, place: String, text: String| {
                out.push(Problem { line, place, text, severity })
            };
            if let Some(first) = by_id.insert((m.id, m.extended), m) {
                problem(
                    Severity::Error,
                    m.line,
                    place.clone(),
                    format!("id {:#x} is also used by {} (line {})", m.id, first.name, first.line),
                );
            }
            if let Some(first) = by_name.insert(&m.name, m) {
                problem(
                    Severity::Error,
                    m.line,
                    place.clone(),
                    format!("name is also used by the message on line {}", first.line),
                );
            }
            let id_limit = if m.extended { 0x1FFF_FFFF } else { 0x7FF };
            if m.id > id_limit {
                problem(
                    Severity::Error,
                    m.line,
                    place.clone(),
                    format!("id {:#x} does not fit an {} id", m.id, if m.extended { "29-bit" } else { "11-bit" }),
                );
            }
            if m.size > 8 {
                problem(
                    Severity::Error,
                    m.line,
                    place.clone(),
                    format!("DLC {} exceeds classical CAN's 8 bytes", m.size),
                );
            }
            if m.cycle_time_ms.is_none() {
                problem(
                    Severity::Lint,
                    m.line,
                    place.clone(),
                    "no GenMsgCycleTime: expected a cycle time in ms".into(),
                );
            }
            let mut used = 0u64;
            let mut owner: Vec<(u64, &str)> = Vec::new();
            let mut names: BTreeMap<&str, usize> = BTreeMap::new();
            for s in &m.signals {
                let place = format!("{}.{}", m.name, s.name);
                if let Some(first) = names.insert(&s.name, s.line) {
                    problem(
                        Severity::Error,
                        s.line,
                        place.clone(),
                        format!("signal name repeats the one on line {first}"),
                    );
                }
                if s.multiplexed {
                    problem(
                        Severity::Lint,
                        s.line,
                        place.clone(),
                        "multiplexed signals are not supported by this codec".into(),
                    );
                }
                match s.layout.occupied_bits() {
                    Some(mask) if s.layout.fits_in(m.size) => {
                        if used & mask != 0 && !s.multiplexed {
                            let other =
                                owner.iter().find(|(om, _)| om & mask != 0).map_or("another signal", |(_, n)| n);
                            problem(Severity::Error, s.line, place.clone(), format!("overlaps {other}"));
                        }
                        used |= mask;
                        owner.push((mask, &s.name));
                    }
                    _ => problem(
                        Severity::Error,
                        s.line,
                        place.clone(),
                        format!("bits {}|{} lie outside the {}-byte frame", s.layout.start_bit, s.layout.len, m.size),
                    ),
                }
                if s.layout.factor == 0.0 || !s.layout.factor.is_finite() || !s.layout.offset.is_finite() {
                    problem(
                        Severity::Error,
                        s.line,
                        place.clone(),
                        "factor must be finite and non-zero, offset finite".into(),
                    );
                    continue;
                }
                if s.min > s.max {
                    problem(Severity::Lint, s.line, place.clone(), format!("min {} is above max {}", s.min, s.max));
                }
                let (lo, hi) = (s.layout.raw_of(s.min), s.layout.raw_of(s.max));
                let (lo, hi) = if lo <= hi { (lo, hi) } else { (hi, lo) };
                let (rmin, rmax) = (s.layout.raw_min() as f64, s.layout.raw_max() as f64);
                if lo < rmin - 0.5 || hi > rmax + 0.5 {
                    problem(
                        Severity::Lint,
                        s.line,
                        place.clone(),
                        format!(
                            "range [{}, {}] needs raw {}..{} but {} {}-bit raw values hold {}..{}",
                            s.min,
                            s.max,
                            lo.round(),
                            hi.round(),
                            if s.layout.signed { "signed" } else { "unsigned" },
                            s.layout.len,
                            rmin,
                            rmax
                        ),
                    );
                }
                if s.unit.trim().is_empty() {
                    problem(
                        Severity::Lint,
                        s.line,
                        place.clone(),
                        "no unit: expected a unit (\"-\" for dimensionless)".into(),
                    );
                }
            }
            if m.e2e {
                let ok_crc = m.signal("Crc").is_some_and(|s| {
                    s.layout.start_bit == 0
                        && s.layout.len == 8
                        && s.layout.byte_order == ByteOrder::LittleEndian
                        && !s.layout.signed
                });
                let ok_ctr = m.signal("AliveCounter").is_some_and(|s| {
                    s.layout.start_bit == 8
                        && s.layout.len == 4
                        && s.layout.byte_order == ByteOrder::LittleEndian
                        && !s.layout.signed
                });
                if !ok_crc || !ok_ctr {
                    problem(
                        Severity::Lint,
                        m.line,
                        place.clone(),
                        "E2EProtected needs an unsigned Intel signal Crc at 0|8 and AliveCounter at 8|4".into(),
                    );
                }
            }
        }
        if self.messages.is_empty() {
            out.push(Problem {
                line: 1,
                place: self.file.clone(),
                text: "no messages (BO_): expected at least one".into(),
                severity: Severity::Error,
            });
        }
        out.sort_by_key(|p| p.line);
        out
    }

    /// Bus load of the cyclic schedule at `bitrate_bps`, worst-case bit stuffing.
    pub fn bus_load(&self, bitrate_bps: u32) -> BusLoad {
        let messages: Vec<MessageLoad> = self
            .messages
            .iter()
            // The schedule of a run: cyclic messages on their cycle, event messages at their
            // fastest (a cycle time on an event message is its shortest interval). Messages sent
            // only while their sender is in some state (CyclicIfActive: regen.dbc's handshake,
            // never on the bus during a run) and NoMsgSendType are left out of the total.
            .filter(|m| matches!(m.send_type, SendType::Cyclic | SendType::Event))
            .filter_map(|m| {
                let cycle = m.cycle_time_ms?;
                let bits = worst_case_frame_bits(m.size, m.extended);
                let load = f64::from(bits) * (1000.0 / f64::from(cycle)) / f64::from(bitrate_bps.max(1));
                Some(MessageLoad { name: m.name.clone(), id: m.id, frame_bits: bits, cycle_time_ms: cycle, load })
            })
            .collect();
        let total = messages.iter().map(|m| m.load).sum();
        BusLoad { bitrate_bps, messages, total }
    }
}

/// What a newer layout of a message set changes that a reader of the older one cannot ignore.
///
/// The rule a minor version bump must keep: every message of the older layout is still there
/// under the same id, from the same sender, with the same length, cycle time, send type and
/// protection; every signal of it keeps its bits, byte order, sign, scale, offset, range, unit and
/// value table; and signals the newer layout adds sit only in bits no older signal used. A newer
/// layout may add messages. Anything this returns needs a major bump. Comments are not layout.
pub fn layout_changes(old: &Database, new: &Database) -> Vec<String> {
    let mut out = Vec::new();
    for om in &old.messages {
        let Some(nm) = new.messages.iter().find(|m| m.id == om.id && m.extended == om.extended) else {
            out.push(format!("{} ({:#x}): removed", om.name, om.id));
            continue;
        };
        let what = |field: &str, a: String, b: String| format!("{} ({:#x}): {field} {a} became {b}", om.name, om.id);
        if nm.name != om.name {
            out.push(what("name", om.name.clone(), nm.name.clone()));
        }
        if nm.size != om.size {
            out.push(what("length", om.size.to_string(), nm.size.to_string()));
        }
        if nm.sender != om.sender {
            out.push(what("sender", om.sender.clone(), nm.sender.clone()));
        }
        if nm.cycle_time_ms != om.cycle_time_ms {
            out.push(what("cycle time", format!("{:?} ms", om.cycle_time_ms), format!("{:?} ms", nm.cycle_time_ms)));
        }
        if nm.send_type != om.send_type {
            out.push(what("send type", format!("{:?}", om.send_type), format!("{:?}", nm.send_type)));
        }
        if nm.e2e != om.e2e {
            out.push(what("E2E protection", om.e2e.to_string(), nm.e2e.to_string()));
        }
        let mut old_bits = 0u64;
        for os in &om.signals {
            old_bits |= os.layout.occupied_bits().unwrap_or(0);
            let Some(ns) = nm.signal(&os.name) else {
                out.push(format!("{}.{}: removed", om.name, os.name));
                continue;
            };
            let sig = |field: &str, a: String, b: String| format!("{}.{}: {field} {a} became {b}", om.name, os.name);
            if ns.layout != os.layout {
                out.push(sig("layout", layout_text(&os.layout), layout_text(&ns.layout)));
            }
            if ns.min != os.min || ns.max != os.max {
                out.push(sig("range", format!("[{}, {}]", os.min, os.max), format!("[{}, {}]", ns.min, ns.max)));
            }
            if ns.unit != os.unit {
                out.push(sig("unit", format!("{:?}", os.unit), format!("{:?}", ns.unit)));
            }
            if ns.values != os.values {
                out.push(sig("value table", format!("{:?}", os.values), format!("{:?}", ns.values)));
            }
        }
        for ns in nm.signals.iter().filter(|s| om.signal(&s.name).is_none()) {
            let overlap = ns.layout.occupied_bits().unwrap_or(0) & old_bits;
            if overlap != 0 {
                out.push(format!(
                    "{}.{}: a new signal in bits an older reader decodes (bits {})",
                    om.name,
                    ns.name,
                    bit_list(overlap)
                ));
            }
        }
    }
    out
}

fn layout_text(l: &Layout) -> String {
    format!(
        "{}|{}@{}{} ({},{})",
        l.start_bit,
        l.len,
        if l.byte_order == ByteOrder::LittleEndian { 1 } else { 0 },
        if l.signed { '-' } else { '+' },
        l.factor,
        l.offset
    )
}

fn bit_list(mask: u64) -> String {
    (0..64).filter(|b| mask & (1 << b) != 0).map(|b| b.to_string()).collect::<Vec<_>>().join(", ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dbc_text_reads_utf8_and_falls_back_to_windows_1252_but_refuses_binary() {
        let (t, e) = dbc_text("\u{FEFF}VERSION \"\u{B0}C\"".as_bytes()).unwrap();
        assert_eq!((t.as_ref(), e), ("VERSION \"\u{B0}C\"", TextEncoding::Utf8));
        // Windows-1252: 0xB0 is the degree sign, 0xFC ü, 0x80 the euro sign, 0x96 an en dash;
        // 0x81 (undefined) decodes to U+0081 as WHATWG's decoder does.
        let (t, e) = dbc_text(b"\xB0C K\xFChl \x80 \x96 \x81").unwrap();
        assert_eq!((t.as_ref(), e), ("\u{B0}C K\u{FC}hl \u{20AC} \u{2013} \u{81}", TextEncoding::Windows1252));
        assert!(dbc_text(b"\x7FELF\x00\x01").is_err());
    }

    fn broken() -> Database {
        let text = include_str!("../../tests/fixtures/broken.dbc");
        Database::parse(text, "broken.dbc").expect("parses")
    }

    fn find<'a>(problems: &'a [Problem], place: &str, needle: &str) -> &'a Problem {
        problems
            .iter()
            .find(|p| p.place == place && p.text.contains(needle))
            .unwrap_or_else(|| panic!("no problem at {place} containing {needle:?} in {problems:#?}"))
    }

    #[test]
    fn each_kind_of_problem_is_found_with_its_line() {
        let problems = broken().problems();
        assert_eq!(find(&problems, "First.Speed", "range [0, 10000] needs raw 0..100000").line, 10);
        assert_eq!(find(&problems, "First.Overlap", "overlaps Speed").line, 11);
        assert_eq!(find(&problems, "First.Outside", "outside the 4-byte frame").line, 12);
        assert_eq!(find(&problems, "First.NoUnit", "no unit").line, 13);
        assert_eq!(find(&problems, "Second", "id 0x100 is also used by First (line 9)").line, 15);
        assert_eq!(find(&problems, "Third", "no GenMsgCycleTime").line, 18);
        assert_eq!(problems.len(), 6, "{problems:#?}");
    }

    #[test]
    fn the_regen_message_set_has_no_problems() {
        let db = Database::parse(include_str!("../regen.dbc"), "regen.dbc").expect("parses");
        assert_eq!(db.problems(), vec![]);
        assert_eq!(db.version, "2.0");
        assert!(db.messages.iter().all(|m| m.e2e && m.cycle_time_ms.is_some()));
    }

    #[test]
    fn designed_schedule_stays_within_half_the_bus_at_one_megabit() {
        let db = Database::parse(include_str!("../regen.dbc"), "regen.dbc").expect("parses");
        let load = db.bus_load(1_000_000);
        // Hand count: 1 ms frames 135 + 115 + 135 bits, 10 ms frames 135+105+135+125+115,
        // 20 ms 135, 100 ms 135 → 0.45460 of 1 Mbit/s.
        assert!((load.total - 0.4546).abs() < 1e-9, "{}", load.total);
        assert!(load.total <= 0.5);
        // At 500 kbit/s the same schedule would not fit: the check must be able to fail.
        assert!(db.bus_load(500_000).total > 0.5);
    }

    #[test]
    fn syntax_errors_name_file_and_line() {
        let e = Database::parse(include_str!("../../tests/fixtures/syntax.dbc"), "syntax.dbc").unwrap_err();
        assert_eq!(e.file, "syntax.dbc");
        assert_eq!(e.line, Some(5), "{e}");
        assert!(e.to_string().starts_with("syntax.dbc:5: not valid DBC syntax"), "{e}");
    }
}
