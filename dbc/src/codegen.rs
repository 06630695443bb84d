//! Rust source for the typed codec, generated from a [`Database`] by the build script.
//!
//! Why our own generator rather than dbc-codegen: we need the E2E helpers on every protected
//! message, saturating setters beside the range-checked ones, a static `MessageSpec` table that
//! the link's supervisor and the bus-load model read, units in every accessor name, and one
//! validator shared with `hilbench dbc check`.
//!
//! Every typed accessor is resolved at generation time: a constant shift and mask on the message's
//! 64-bit word, the range test and the scale as literals, no 128-bit maths and no copy per signal
//! (the cost of a setter is then close to what `cantools generate_c_source` emits; tools/bench-codec
//! measures both). The arithmetic is the run-time `codec`'s, written out, so the two cannot round
//! differently, and generated tests check each accessor against the run-time decoder. Name-based
//! access (`signal`, `set_signal`) goes through the shared `codec` functions.

use std::fmt::Write as _;

use crate::model::{Database, Message, Signal};

/// Rust-identifier suffix for a DBC unit, so that names carry units (`motor_speed_rpm`).
pub fn unit_suffix(unit: &str) -> Option<&'static str> {
    Some(match unit {
        "-" | "step" | "" => "",
        "rpm" => "rpm",
        "A" => "a",
        "V" => "v",
        "rad/s" => "radps",
        "m/s^2" => "mps2",
        "m/s" => "mps",
        "km/h" => "kph",
        "%" => "pct",
        "N.m" => "nm",
        "N" => "n",
        "degC" => "degc",
        "s" => "s",
        "ms" => "ms",
        "us" => "us",
        "W" => "w",
        _ => return None,
    })
}

/// `MotorSpeed` → `motor_speed`.
pub fn snake(name: &str) -> String {
    let mut out = String::new();
    let chars: Vec<char> = name.chars().collect();
    for (i, &c) in chars.iter().enumerate() {
        if c.is_ascii_uppercase() {
            let prev_lower = i > 0 && (chars[i - 1].is_ascii_lowercase() || chars[i - 1].is_ascii_digit());
            let next_lower = chars.get(i + 1).is_some_and(|n| n.is_ascii_lowercase());
            let prev_upper = i > 0 && chars[i - 1].is_ascii_uppercase();
            if i > 0 && (prev_lower || (prev_upper && next_lower)) && !out.ends_with('_') {
                out.push('_');
            }
            out.push(c.to_ascii_lowercase());
        } else {
            out.push(c);
        }
    }
    out
}

/// `PLANT` → `Plant`, `ECU` → `Ecu`, `Esc_1` → `Esc1`: a node name as a Rust variant.
fn camel(name: &str) -> String {
    let mut out = String::new();
    for part in name.split(['_', '-']).filter(|p| !p.is_empty()) {
        let mut cs = part.chars();
        if let Some(c) = cs.next() {
            out.push(c.to_ascii_uppercase());
            out.extend(cs.map(|c| c.to_ascii_lowercase()));
        }
    }
    out
}

fn upper(name: &str) -> String {
    snake(name).to_ascii_uppercase()
}

/// How the generated accessors present a signal.
enum Kind {
    /// A value table: a Rust enum.
    Enum,
    /// One bit, 0..1, no table: a bool.
    Flag,
    /// Everything else: a physical `f64`.
    Number,
}

fn kind(s: &Signal) -> Kind {
    if !s.values.is_empty() {
        Kind::Enum
    } else if s.layout.len == 1 && s.layout.factor == 1.0 && s.layout.offset == 0.0 && !s.layout.signed {
        Kind::Flag
    } else {
        Kind::Number
    }
}

fn raw_type(s: &Signal) -> &'static str {
    match (s.layout.signed, s.layout.len) {
        (true, 0..=8) => "i8",
        (true, 9..=16) => "i16",
        (true, 17..=32) => "i32",
        (true, _) => "i64",
        (false, 0..=8) => "u8",
        (false, 9..=16) => "u16",
        (false, 17..=32) => "u32",
        (false, _) => "u64",
    }
}

fn f(v: f64) -> String {
    let s = format!("{v:?}");
    if s.contains('.') || s.contains('e') || s.contains("inf") || s.contains("NaN") { s } else { format!("{s}.0") }
}

/// An `f32` literal without its suffix (the caller appends `_f32`): the value rounded to single
/// precision, printed so that it reads back as exactly that single.
fn f32lit(v: f64) -> String {
    let s = format!("{:?}", v as f32);
    if s.contains('.') || s.contains('e') || s.contains("inf") || s.contains("NaN") { s } else { format!("{s}.0") }
}

fn doc(out: &mut String, indent: &str, text: &str) {
    for line in text.lines() {
        let _ = writeln!(out, "{indent}/// {}", line.trim());
    }
}

/// Errors that stop generation: the generator must never emit code for a DBC the checker rejects.
pub fn generate(db: &Database) -> Result<(String, String), String> {
    let problems = db.problems();
    if !problems.is_empty() {
        let list: Vec<String> = problems.iter().map(|p| format!("{}:{p}", db.file)).collect();
        return Err(list.join("\n"));
    }
    parse_version(&db.version).map_err(|e| format!("{}: {e}", db.file))?;
    for m in &db.messages {
        for s in &m.signals {
            if unit_suffix(&s.unit).is_none() {
                return Err(format!(
                    "{}:{}: {}.{}: unit {:?} has no Rust name suffix in codegen::unit_suffix",
                    db.file, s.line, m.name, s.name, s.unit
                ));
            }
            if matches!(kind(s), Kind::Enum) && (s.layout.factor != 1.0 || s.layout.offset != 0.0) {
                return Err(format!("{}.{}: a value table needs factor 1 and offset 0", m.name, s.name));
            }
        }
    }
    Ok((messages_source(db), tests_source(db)))
}

/// A signal's place in the 64-bit word its message loads, resolved at generation time so that
/// every accessor is a constant shift and mask (no layout read at run time, no 128-bit maths, no
/// copy per signal).
struct Packing {
    /// `le` or `be`: which word helper of the message the accessor uses.
    word: &'static str,
    /// Bit 0 of the signal in that word.
    shift: u32,
    /// Width in bits.
    len: u32,
    /// Low `len` bits set.
    mask: u64,
}

fn packing(s: &Signal) -> Packing {
    // `Database::problems` has already rejected layouts that do not fit, so the shift exists.
    let shift = s.layout.word_shift().unwrap_or(0);
    let len = u32::from(s.layout.len);
    let mask = if len >= 64 { u64::MAX } else { (1u64 << len) - 1 };
    let word = match s.layout.byte_order {
        crate::spec::ByteOrder::LittleEndian => "le",
        crate::spec::ByteOrder::BigEndian => "be",
    };
    Packing { word, shift, len, mask }
}

/// Expression reading the raw value of `s` as `raw_ty` (sign-extended when signed).
fn extract_expr(s: &Signal, raw_ty: &str) -> String {
    let p = packing(s);
    if s.layout.signed {
        let left = 64 - p.shift - p.len;
        let right = 64 - p.len;
        format!("((self.{}_word() << {left}) as i64 >> {right}) as {raw_ty}", p.word)
    } else if p.len >= 64 {
        format!("(self.{}_word() >> {}) as {raw_ty}", p.word, p.shift)
    } else {
        format!("((self.{}_word() >> {}) & {:#x}) as {raw_ty}", p.word, p.shift, p.mask)
    }
}

/// Statements writing the `i64` expression `raw` (its low bits) into `s`'s place.
fn insert_stmts(s: &Signal, raw: &str) -> String {
    let p = packing(s);
    let keep = !(p.mask << p.shift);
    format!(
        "let word = (self.{w}_word() & {keep:#x}) | (({raw} as u64 & {mask:#x}) << {sh});\n        self.set_{w}_word(word);",
        w = p.word,
        mask = p.mask,
        sh = p.shift
    )
}

/// The raw range the bits can hold, as `i64` (what encoding clamps into after rounding).
fn raw_bounds(s: &Signal) -> (i64, i64) {
    let lo = s.layout.raw_min().max(i128::from(i64::MIN)) as i64;
    let hi = s.layout.raw_max().min(i128::from(i64::MAX)) as i64;
    (lo, hi)
}

/// The raw value of a finite, in-range physical `value`, as the run-time `codec::encode` computes it.
fn raw_of_expr(s: &Signal) -> String {
    let (lo, hi) = raw_bounds(s);
    let scaled = if s.layout.offset == 0.0 {
        format!("value / {}", f(s.layout.factor))
    } else {
        format!("(value - {}) / {}", f(s.layout.offset), f(s.layout.factor))
    };
    format!("codec::round({scaled}).clamp({lo}, {hi})")
}

/// `value` outside `[min, max]` (NaN included); infinite bounds need an explicit finiteness test.
fn refused_cond(s: &Signal) -> String {
    let range = format!("!(value >= {} && value <= {})", f(s.min), f(s.max));
    if s.min.is_finite() && s.max.is_finite() { range } else { format!("!value.is_finite() || {range}") }
}

fn word_helpers(out: &mut String, m: &Message) {
    let n = m.size;
    for w in ["le", "be"] {
        if !m.signals.iter().any(|s| packing(s).word == w) {
            continue;
        }
        if n >= 8 {
            let _ = writeln!(
                out,
                "    #[inline(always)]\n    const fn {w}_word(&self) -> u64 {{\n        u64::from_{w}_bytes(self.raw)\n    }}\n"
            );
            let _ = writeln!(
                out,
                "    #[inline(always)]\n    fn set_{w}_word(&mut self, word: u64) {{\n        self.raw = word.to_{w}_bytes();\n    }}\n"
            );
        } else {
            let _ = writeln!(
                out,
                "    #[inline(always)]\n    fn {w}_word(&self) -> u64 {{\n        let mut b = [0u8; 8];\n        b[..{n}].copy_from_slice(&self.raw);\n        u64::from_{w}_bytes(b)\n    }}\n"
            );
            let _ = writeln!(
                out,
                "    #[inline(always)]\n    fn set_{w}_word(&mut self, word: u64) {{\n        self.raw.copy_from_slice(&word.to_{w}_bytes()[..{n}]);\n    }}\n"
            );
        }
    }
}

fn accessor_name(s: &Signal) -> String {
    let base = snake(&s.name);
    match unit_suffix(&s.unit) {
        Some("") | None => base,
        Some(u) => format!("{base}_{u}"),
    }
}

/// The named-bits type of a bit-field signal: one constant per bit, named as the DBC's `BitNames`
/// attribute names it, so no code writes a bit position of its own.
fn bits_type(out: &mut String, m: &Message, s: &Signal) {
    let tn = enum_name(m, s);
    let raw_ty = raw_type(s);
    let _ = writeln!(out, "/// The bits of `{}.{}`, named by its `BitNames` attribute.", m.name, s.name);
    let _ = writeln!(out, "#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]");
    let _ = writeln!(out, "pub struct {tn}(pub {raw_ty});\n");
    let _ = writeln!(out, "impl {tn} {{");
    for (i, name) in s.bit_names.iter().enumerate() {
        let _ = writeln!(out, "    /// Bit {i}: `{name}`.\n    pub const {}: Self = Self(1 << {i});", upper(name));
    }
    let list: Vec<String> = s.bit_names.iter().map(|n| format!("\"{n}\"")).collect();
    let _ = writeln!(
        out,
        "    /// The bits' names, bit 0 first.\n    pub const NAMES: [&'static str; {}] = [{}];",
        s.bit_names.len(),
        list.join(", ")
    );
    let _ = writeln!(out, "    /// No bit set.\n    pub const EMPTY: Self = Self(0);");
    let _ = writeln!(
        out,
        "    /// Whether every bit of `other` is set.\n    pub const fn contains(self, other: Self) -> bool {{\n        self.0 & other.0 == other.0 && other.0 != 0\n    }}"
    );
    let _ = writeln!(
        out,
        "    /// Both sets of bits.\n    pub const fn union(self, other: Self) -> Self {{\n        Self(self.0 | other.0)\n    }}"
    );
    let _ = writeln!(
        out,
        "    /// `other` set or cleared.\n    pub const fn with(self, other: Self, on: bool) -> Self {{\n        if on {{ Self(self.0 | other.0) }} else {{ Self(self.0 & !other.0) }}\n    }}"
    );
    let _ = writeln!(
        out,
        "    /// The names of the bits set, bit 0 first (bits without a name are left out).\n    pub fn names(self) -> impl Iterator<Item = &'static str> {{\n        Self::NAMES.into_iter().enumerate().filter(move |(i, _)| self.0 & (1 << i) != 0).map(|(_, n)| n)\n    }}\n}}\n"
    );
    let _ = writeln!(
        out,
        "impl core::ops::BitOr for {tn} {{\n    type Output = Self;\n    fn bitor(self, rhs: Self) -> Self {{\n        self.union(rhs)\n    }}\n}}\n"
    );
    let _ = writeln!(
        out,
        "impl core::ops::BitOrAssign for {tn} {{\n    fn bitor_assign(&mut self, rhs: Self) {{\n        *self = self.union(rhs);\n    }}\n}}\n"
    );
}

fn enum_name(m: &Message, s: &Signal) -> String {
    format!("{}{}", m.name, s.name)
}

fn messages_source(db: &Database) -> String {
    let mut out = String::new();
    let (major, minor) = parse_version(&db.version).unwrap_or((0, 0));
    let _ = writeln!(out, "// Generated by dbc's build script from {}. Do not edit.\n", db.file);
    let _ = writeln!(out, "use crate::codec::{{self, CodecError}};");
    let _ = writeln!(out, "use crate::spec::{{ByteOrder, Layout, MessageSpec, SignalSpec}};\n");
    let _ = writeln!(out, "/// Message-set version from the DBC's `VERSION \"{}\"`: (major, minor).", db.version);
    let _ = writeln!(out, "pub const MESSAGE_SET_VERSION: (u8, u8) = ({major}, {minor});\n");
    for m in &db.messages {
        message_source(&mut out, m);
    }
    // The message table and the sum type.
    let _ = writeln!(out, "/// Every message of the set, in DBC order.");
    let _ = writeln!(out, "pub static MESSAGES: &[&MessageSpec] = &[");
    for m in &db.messages {
        let _ = writeln!(out, "    &{}::SPEC,", m.name);
    }
    let _ = writeln!(out, "];\n");
    let _ = writeln!(out, "/// How many messages the set has (the length of [`MESSAGES`], for fixed-capacity tables).");
    let _ = writeln!(out, "pub const MESSAGE_COUNT: usize = {};\n", db.messages.len());
    // Nodes (BU_) and what each sends, so that no code picks a sender by comparing its name.
    let _ = writeln!(out, "/// The nodes of the set (`BU_`).");
    let _ = writeln!(out, "#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]\npub enum Node {{");
    for n in &db.nodes {
        let _ = writeln!(out, "    /// `{n}`.\n    {},", camel(n));
    }
    let _ = writeln!(out, "}}\n\nimpl Node {{");
    let _ = writeln!(
        out,
        "    /// Every node, in DBC order.\n    pub const ALL: [Node; {}] = [{}];",
        db.nodes.len(),
        db.nodes.iter().map(|n| format!("Node::{}", camel(n))).collect::<Vec<_>>().join(", ")
    );
    let _ = writeln!(
        out,
        "    /// The name in the DBC.\n    pub const fn name(self) -> &'static str {{\n        match self {{"
    );
    for n in &db.nodes {
        let _ = writeln!(out, "            Node::{} => \"{n}\",", camel(n));
    }
    let _ = writeln!(out, "        }}\n    }}");
    let _ = writeln!(
        out,
        "    /// The messages this node sends, in DBC order.\n    pub const fn transmits(self) -> &'static [&'static MessageSpec] {{\n        match self {{"
    );
    for n in &db.nodes {
        let _ = writeln!(out, "            Node::{} => {}_TX,", camel(n), upper(n));
    }
    let _ = writeln!(out, "        }}\n    }}");
    let _ = writeln!(
        out,
        "    /// The node that sends `spec`.\n    pub fn of(spec: &MessageSpec) -> Option<Node> {{\n        Self::ALL.into_iter().find(|n| n.name() == spec.sender)\n    }}\n}}\n"
    );
    for n in &db.nodes {
        let sent: Vec<&Message> = db.messages.iter().filter(|m| &m.sender == n).collect();
        let _ = writeln!(out, "/// What `{n}` sends, in DBC order.");
        let _ = writeln!(out, "pub static {}_TX: &[&MessageSpec] = &[", upper(n));
        for m in &sent {
            let _ = writeln!(out, "    &{}::SPEC,", m.name);
        }
        let _ = writeln!(out, "];\n");
    }
    let _ = writeln!(out, "/// Any message of the set, decoded.");
    let _ = writeln!(out, "#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]");
    let _ = writeln!(out, "pub enum Message {{");
    for m in &db.messages {
        let _ = writeln!(out, "    /// See [`{0}`].\n    {0}({0}),", m.name);
    }
    let _ = writeln!(out, "}}\n");
    let _ = writeln!(out, "impl Message {{");
    let _ = writeln!(out, "    /// Decodes a frame of the set; an unknown id or a wrong length is an error.");
    let _ = writeln!(out, "    pub fn decode(id: embedded_can::Id, data: &[u8]) -> Result<Self, CodecError> {{");
    let _ = writeln!(out, "        match id {{");
    for m in &db.messages {
        let _ = writeln!(out, "            {}::ID => {}::from_bytes(data).map(Self::{}),", m.name, m.name, m.name);
    }
    let _ = writeln!(
        out,
        "            embedded_can::Id::Standard(s) => Err(CodecError::UnknownId {{ id: u32::from(s.as_raw()), extended: false }}),"
    );
    let _ = writeln!(
        out,
        "            embedded_can::Id::Extended(e) => Err(CodecError::UnknownId {{ id: e.as_raw(), extended: true }}),"
    );
    let _ = writeln!(out, "        }}\n    }}\n");
    let methods: [(&str, &str, &str); 3] = [
        ("The message's static description.", "spec(&self) -> &'static MessageSpec", "&{}::SPEC"),
        ("Payload bytes.", "bytes(&self) -> &[u8]", "m.bytes()"),
        ("Physical value of a signal by DBC name.", "signal(&self, name: &str) -> Option<f64>", "m.signal(name)"),
    ];
    for (doc_line, sig, body) in methods {
        let _ = writeln!(out, "    /// {doc_line}\n    pub fn {sig} {{\n        match self {{");
        for m in &db.messages {
            let (bind, body) =
                if body.starts_with("m.") { ("m", body.to_string()) } else { ("_", body.replace("{}", &m.name)) };
            let _ = writeln!(out, "            Self::{}({bind}) => {body},", m.name);
        }
        let _ = writeln!(out, "        }}\n    }}\n");
    }
    let _ = writeln!(out, "    /// Sets a signal by DBC name from a physical value, range-checked.");
    let _ = writeln!(
        out,
        "    pub fn set_signal(&mut self, name: &str, value: f64) -> Result<(), CodecError> {{\n        match self {{"
    );
    for m in &db.messages {
        let _ = writeln!(out, "            Self::{}(m) => m.set_signal(name, value),", m.name);
    }
    let _ = writeln!(out, "        }}\n    }}\n}}");
    out
}

fn parse_version(v: &str) -> Result<(u8, u8), String> {
    crate::spec::parse_version(v)
        .ok_or_else(|| format!("VERSION {v:?}: expected MAJOR.MINOR, each 0..=255 (e.g. \"2.0\")"))
}

fn message_source(out: &mut String, m: &Message) {
    let n = m.size;
    let cycle = m.cycle_time_ms.unwrap_or(0);
    let up = upper(&m.name);
    // Enums first.
    for s in &m.signals {
        if let Kind::Enum = kind(s) {
            let en = enum_name(m, s);
            let _ = writeln!(out, "/// Value table of `{}.{}`.", m.name, s.name);
            let _ = writeln!(out, "#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]");
            let _ = writeln!(out, "#[repr({})]", raw_type(s));
            let _ = writeln!(out, "pub enum {en} {{");
            for (raw, label) in &s.values {
                let _ = writeln!(out, "    /// Raw value {raw}.\n    {label} = {raw},");
            }
            let _ = writeln!(out, "}}\n");
            let _ = writeln!(out, "impl {en} {{");
            let _ = writeln!(out, "    /// Every variant, in raw order.");
            let _ = writeln!(
                out,
                "    pub const ALL: &'static [Self] = &[{}];",
                s.values.iter().map(|(_, l)| format!("Self::{l}")).collect::<Vec<_>>().join(", ")
            );
            let _ = writeln!(out, "    /// The variant for a raw value, if any.");
            let _ = writeln!(out, "    pub const fn from_raw(raw: i64) -> Option<Self> {{\n        match raw {{");
            for (raw, label) in &s.values {
                let _ = writeln!(out, "            {raw} => Some(Self::{label}),");
            }
            let _ = writeln!(out, "            _ => None,\n        }}\n    }}");
            let _ = writeln!(out, "    /// The DBC label.");
            let _ = writeln!(out, "    pub const fn label(self) -> &'static str {{\n        match self {{");
            for (_, label) in &s.values {
                let _ = writeln!(out, "            Self::{label} => \"{label}\",");
            }
            let _ = writeln!(out, "        }}\n    }}\n}}\n");
        }
    }
    // Bit fields: a named-bits type per signal with a `BitNames` attribute.
    for s in m.signals.iter().filter(|s| !s.bit_names.is_empty()) {
        bits_type(out, m, s);
    }
    // Signal table.
    let _ = writeln!(out, "const {up}_SIGNALS: [SignalSpec; {}] = [", m.signals.len());
    for s in &m.signals {
        let order = match s.layout.byte_order {
            crate::spec::ByteOrder::LittleEndian => "LittleEndian",
            crate::spec::ByteOrder::BigEndian => "BigEndian",
        };
        let _ = writeln!(
            out,
            "    SignalSpec {{ name: \"{}\", layout: Layout {{ start_bit: {}, len: {}, byte_order: ByteOrder::{order}, signed: {}, factor: {}, offset: {} }}, min: {}, max: {}, unit: \"{}\" }},",
            s.name,
            s.layout.start_bit,
            s.layout.len,
            s.layout.signed,
            f(s.layout.factor),
            f(s.layout.offset),
            f(s.min),
            f(s.max),
            s.unit
        );
    }
    let _ = writeln!(out, "];\n");
    // Struct.
    if let Some(c) = &m.comment {
        doc(out, "", c);
        let _ = writeln!(out, "///");
    }
    let _ = writeln!(
        out,
        "/// Id `{:#05x}`, {} bytes, every {} ms, sent by {}{}.",
        m.id,
        n,
        cycle,
        m.sender,
        if m.e2e { ", E2E protected" } else { "" }
    );
    let _ = writeln!(out, "#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]");
    let _ = writeln!(out, "pub struct {} {{\n    raw: [u8; {n}],\n}}\n", m.name);
    let _ =
        writeln!(out, "impl Default for {} {{\n    fn default() -> Self {{\n        Self::new()\n    }}\n}}\n", m.name);
    let _ = writeln!(out, "impl {} {{", m.name);
    let id_expr = if m.extended {
        format!(
            "match embedded_can::ExtendedId::new({:#x}) {{\n        Some(id) => embedded_can::Id::Extended(id),\n        None => panic!(\"id checked by the generator\"),\n    }}",
            m.id
        )
    } else {
        format!(
            "match embedded_can::StandardId::new({:#x}) {{\n        Some(id) => embedded_can::Id::Standard(id),\n        None => panic!(\"id checked by the generator\"),\n    }}",
            m.id
        )
    };
    let _ = writeln!(
        out,
        "    /// CAN id (`embedded_can::Id`: its order is the arbitration order).\n    pub const ID: embedded_can::Id = {id_expr};"
    );
    let _ = writeln!(
        out,
        "    /// The id's raw number ({} bits).\n    pub const RAW_ID: u32 = {:#x};",
        if m.extended { 29 } else { 11 },
        m.id
    );
    let _ = writeln!(out, "    /// Data length in bytes.\n    pub const DLC: usize = {n};");
    let _ = writeln!(out, "    /// `GenMsgCycleTime`, ms.\n    pub const CYCLE_TIME_MS: u32 = {cycle};");
    let _ = writeln!(
        out,
        "    /// Static description.\n    pub const SPEC: MessageSpec = MessageSpec {{ name: \"{}\", id: Self::ID, dlc: {n}, cycle_time_ms: {cycle}, send_type: crate::spec::SendType::{:?}, start_delay_ms: {}, sender: \"{}\", e2e: {}, signals: &{up}_SIGNALS }};",
        m.name, m.send_type, m.start_delay_ms, m.sender, m.e2e
    );
    let _ =
        writeln!(out, "    /// All bits zero (the CRC and counter then still need [`Self::protect`] where protected).");
    let _ = writeln!(out, "    pub const fn new() -> Self {{\n        Self {{ raw: [0; {n}] }}\n    }}\n");
    let _ = writeln!(out, "    /// From a payload; its length must be the DLC.");
    let _ = writeln!(
        out,
        "    pub fn from_bytes(data: &[u8]) -> Result<Self, CodecError> {{\n        let raw: [u8; {n}] = data.try_into().map_err(|_| CodecError::WrongLength {{ message: \"{}\", expected: {n}, actual: data.len() }})?;\n        Ok(Self {{ raw }})\n    }}\n",
        m.name
    );
    let _ = writeln!(out, "    /// From a frame's id and payload; another id or a wrong length is an error.");
    let _ = writeln!(
        out,
        "    pub fn from_frame(id: embedded_can::Id, data: &[u8]) -> Result<Self, CodecError> {{\n        if id != Self::ID {{\n            return Err(CodecError::WrongId {{ message: \"{}\", id: match id {{ embedded_can::Id::Standard(s) => u32::from(s.as_raw()), embedded_can::Id::Extended(e) => e.as_raw() }} }});\n        }}\n        Self::from_bytes(data)\n    }}\n",
        m.name
    );
    let _ = writeln!(
        out,
        "    /// Payload bytes.\n    pub const fn bytes(&self) -> &[u8; {n}] {{\n        &self.raw\n    }}\n"
    );
    if m.e2e {
        let _ = writeln!(out, "    /// Writes the alive counter and the CRC (E2E Profile 1 style, data id = CAN id).");
        let _ = writeln!(
            out,
            "    pub fn protect(&mut self, counter: u8) -> &mut Self {{\n        crate::e2e::protect(Self::RAW_ID as u16, &mut self.raw, counter);\n        self\n    }}\n"
        );
        let _ = writeln!(out, "    /// Checks CRC and counter range.");
        let _ = writeln!(
            out,
            "    pub fn check_e2e(&self) -> crate::e2e::E2eCheck {{\n        crate::e2e::check(Self::RAW_ID as u16, &self.raw)\n    }}\n"
        );
    }
    word_helpers(out, m);
    for (i, s) in m.signals.iter().enumerate() {
        let acc = accessor_name(s);
        let raw_ty = raw_type(s);
        let spec_val = format!("{up}_SIGNALS[{i}]");
        let mut d = format!("`{}`", s.name);
        if let Some(c) = &s.comment {
            d.push_str(": ");
            d.push_str(c);
        }
        let range =
            format!("{} ..= {} {}, factor {}, offset {}", s.min, s.max, s.unit, s.layout.factor, s.layout.offset);
        let physical = format!("raw as f64 * {} + {}", f(s.layout.factor), f(s.layout.offset));
        let (lo, hi) = raw_bounds(s);
        let slack = s.layout.factor.abs() * 0.5;
        let _ = writeln!(out, "    /// Raw value of {d}");
        let _ = writeln!(
            out,
            "    #[inline]\n    pub fn {}_raw(&self) -> {raw_ty} {{\n        {}\n    }}\n",
            snake(&s.name),
            extract_expr(s, raw_ty)
        );
        let _ = writeln!(out, "    /// Sets the raw value of `{}`, checked against {range}.", s.name);
        let _ = writeln!(
            out,
            "    #[inline]\n    pub fn set_{sn}_raw(&mut self, raw: {raw_ty}) -> Result<&mut Self, CodecError> {{\n        let raw = i64::from(raw);\n        let value = {physical};\n        if !(raw >= {lo} && raw <= {hi} && value >= {min} && value <= {max}) {{\n            return Err(CodecError::OutOfRange {{ signal: \"{name}\", value, min: {smin}, max: {smax} }});\n        }}\n        {ins}\n        Ok(self)\n    }}\n",
            sn = snake(&s.name),
            min = f(s.min - slack),
            max = f(s.max + slack),
            name = s.name,
            smin = f(s.min),
            smax = f(s.max),
            ins = insert_stmts(s, "raw"),
        );
        match kind(s) {
            Kind::Enum => {
                let en = enum_name(m, s);
                let _ = writeln!(out, "    /// {d}");
                let _ = writeln!(
                    out,
                    "    #[inline]\n    pub fn {acc}(&self) -> Result<{en}, CodecError> {{\n        let raw = i64::from(self.{sn}_raw());\n        {en}::from_raw(raw).ok_or(CodecError::UnknownEnumValue {{ signal: \"{}\", raw }})\n    }}\n",
                    s.name,
                    sn = snake(&s.name)
                );
                let _ = writeln!(out, "    /// Sets `{}`.", s.name);
                let _ = writeln!(
                    out,
                    "    #[inline]\n    pub fn set_{acc}(&mut self, value: {en}) -> &mut Self {{\n        {}\n        self\n    }}\n",
                    insert_stmts(s, "(value as i64)")
                );
            }
            Kind::Flag => {
                let _ = writeln!(out, "    /// {d}");
                let _ = writeln!(
                    out,
                    "    #[inline]\n    pub fn {acc}(&self) -> bool {{\n        self.{}_raw() != 0\n    }}\n",
                    snake(&s.name)
                );
                let _ = writeln!(out, "    /// Sets `{}`.", s.name);
                let _ = writeln!(
                    out,
                    "    #[inline]\n    pub fn set_{acc}(&mut self, value: bool) -> &mut Self {{\n        {}\n        self\n    }}\n",
                    insert_stmts(s, "i64::from(value)")
                );
            }
            Kind::Number => {
                let _ = writeln!(out, "    /// {d} ({range}).");
                let _ = writeln!(
                    out,
                    "    #[inline]\n    pub fn {acc}(&self) -> f64 {{\n        let raw = self.{}_raw();\n        {physical}\n    }}\n",
                    snake(&s.name)
                );
                let _ = writeln!(out, "    /// Sets `{}`; outside {range} is an error.", s.name);
                let _ = writeln!(
                    out,
                    "    #[inline]\n    pub fn set_{acc}(&mut self, value: f64) -> Result<&mut Self, CodecError> {{\n        if {} {{\n            return Err(codec::refusal(&{spec_val}, value));\n        }}\n        let raw = {};\n        {}\n        Ok(self)\n    }}\n",
                    refused_cond(s),
                    raw_of_expr(s),
                    insert_stmts(s, "raw")
                );
                let bounds_check = if s.min.is_finite() && s.max.is_finite() {
                    String::new()
                } else {
                    format!(
                        "\n        if !value.is_finite() {{\n            return Err(CodecError::NotFinite {{ signal: \"{}\" }});\n        }}",
                        s.name
                    )
                };
                // Single precision: the getter and the saturating setter a board with a
                // single-precision FPU uses. The scale becomes a multiplication by the reciprocal
                // (exact for the decimal scales of a DBC like this one; the generator says so when
                // it is not), so a step has no division and no f64.
                let inv = 1.0 / s.layout.factor;
                let _ = writeln!(out, "    /// {d} in single precision ({range}; f32 arithmetic only).");
                let _ = writeln!(
                    out,
                    "    #[inline]\n    pub fn {acc}_f32(&self) -> f32 {{\n        let raw = self.{}_raw();\n        raw as f32 * {}_f32 + {}_f32\n    }}\n",
                    snake(&s.name),
                    f32lit(s.layout.factor),
                    f32lit(s.layout.offset)
                );
                let _ = writeln!(
                    out,
                    "    /// Sets `{}` clamped into its range in single precision (× {} for ÷ {}); NaN is an error.",
                    s.name,
                    f32lit(inv),
                    f32lit(s.layout.factor)
                );
                let _ = writeln!(
                    out,
                    "    #[inline]\n    pub fn set_{acc}_f32_saturating(&mut self, value: f32) -> Result<&mut Self, CodecError> {{\n        if value.is_nan() {{\n            return Err(CodecError::NotFinite {{ signal: \"{}\" }});\n        }}\n        let value = value.clamp({}_f32, {}_f32);\n        let raw = {round}((value - {}_f32) * {}_f32).clamp({lo}, {hi});\n        {}\n        Ok(self)\n    }}\n",
                    s.name,
                    f32lit(s.min),
                    f32lit(s.max),
                    f32lit(s.layout.offset),
                    f32lit(inv),
                    insert_stmts(s, "raw"),
                    round = if lo >= i64::from(i32::MIN) && hi <= i64::from(i32::MAX) {
                        "codec::round_f32_i32"
                    } else {
                        "codec::round_f32"
                    },
                );
                let _ = writeln!(out, "    /// Sets `{}` clamped into its range; NaN is an error.", s.name);
                let _ = writeln!(
                    out,
                    "    #[inline]\n    pub fn set_{acc}_saturating(&mut self, value: f64) -> Result<&mut Self, CodecError> {{\n        if value.is_nan() {{\n            return Err(CodecError::NotFinite {{ signal: \"{}\" }});\n        }}\n        let value = value.clamp({}, {});{bounds_check}\n        let raw = {};\n        {}\n        Ok(self)\n    }}\n",
                    s.name,
                    f(s.min),
                    f(s.max),
                    raw_of_expr(s),
                    insert_stmts(s, "raw")
                );
            }
        }
    }
    for s in m.signals.iter().filter(|s| !s.bit_names.is_empty()) {
        let tn = enum_name(m, s);
        let sn = snake(&s.name);
        let _ = writeln!(
            out,
            "    /// `{}` as its named bits.\n    #[inline]\n    pub fn {sn}_named(&self) -> {tn} {{\n        {tn}(self.{sn}_raw())\n    }}\n",
            s.name
        );
        let _ = writeln!(
            out,
            "    /// Sets `{}` from its named bits.\n    #[inline]\n    pub fn set_{sn}_named(&mut self, bits: {tn}) -> &mut Self {{\n        {}\n        self\n    }}\n",
            s.name,
            insert_stmts(s, "bits.0")
        );
    }
    // Name-based access routes through the same spec entries as the typed accessors.
    let _ =
        writeln!(out, "    /// Physical value of a signal by DBC name (enumerations and flags as their raw number).");
    let _ = writeln!(out, "    pub fn signal(&self, name: &str) -> Option<f64> {{\n        let spec = match name {{");
    for (i, s) in m.signals.iter().enumerate() {
        let _ = writeln!(out, "            \"{}\" => &{up}_SIGNALS[{i}],", s.name);
    }
    let _ = writeln!(
        out,
        "            _ => return None,\n        }};\n        Some(codec::get_physical(&self.raw, spec))\n    }}\n"
    );
    let _ = writeln!(out, "    /// Sets a signal by DBC name from a physical value, range-checked.");
    let _ = writeln!(
        out,
        "    pub fn set_signal(&mut self, name: &str, value: f64) -> Result<(), CodecError> {{\n        let spec = match name {{"
    );
    for (i, s) in m.signals.iter().enumerate() {
        let _ = writeln!(out, "            \"{}\" => &{up}_SIGNALS[{i}],", s.name);
    }
    let _ = writeln!(
        out,
        "            _ => return Err(CodecError::UnknownSignal),\n        }};\n        codec::set_physical(&mut self.raw, spec, value)\n    }}\n}}\n"
    );
    // embedded-can Frame.
    let _ = writeln!(out, "impl embedded_can::Frame for {} {{", m.name);
    let _ = writeln!(
        out,
        "    fn new(id: impl Into<embedded_can::Id>, data: &[u8]) -> Option<Self> {{\n        if id.into() == Self::ID {{ Self::from_bytes(data).ok() }} else {{ None }}\n    }}"
    );
    let _ = writeln!(
        out,
        "    fn new_remote(_id: impl Into<embedded_can::Id>, _dlc: usize) -> Option<Self> {{\n        None\n    }}"
    );
    let _ = writeln!(out, "    fn is_extended(&self) -> bool {{\n        {}\n    }}", m.extended);
    let _ = writeln!(out, "    fn is_remote_frame(&self) -> bool {{\n        false\n    }}");
    let _ = writeln!(out, "    fn id(&self) -> embedded_can::Id {{\n        Self::ID\n    }}");
    let _ = writeln!(out, "    fn dlc(&self) -> usize {{\n        Self::DLC\n    }}");
    let _ = writeln!(out, "    fn data(&self) -> &[u8] {{\n        &self.raw\n    }}\n}}\n");
    // The message-set trait, so that generic code (a publisher, a table of supervised messages)
    // takes any message.
    let (protect, check) = if m.e2e {
        ("self.protect(counter);", "Self::check_e2e(self)")
    } else {
        ("let _ = counter;", "crate::e2e::E2eCheck::NotProtected")
    };
    let _ = writeln!(
        out,
        "impl crate::message::Message for {name} {{\n    const SPEC: MessageSpec = Self::SPEC;\n    fn from_bytes(data: &[u8]) -> Result<Self, CodecError> {{\n        Self::from_bytes(data)\n    }}\n    fn bytes(&self) -> &[u8] {{\n        &self.raw\n    }}\n    fn protect_with(&mut self, counter: u8) {{\n        {protect}\n    }}\n    fn check(&self) -> crate::e2e::E2eCheck {{\n        {check}\n    }}\n}}\n",
        name = m.name
    );
}

/// Property tests of every generated accessor against the run-time decoder, one per message.
fn tests_source(db: &Database) -> String {
    let mut out = String::new();
    let _ = writeln!(out, "// Generated by dbc's build script. Do not edit.");
    for m in &db.messages {
        let up = upper(&m.name);
        let args: Vec<String> = m
            .signals
            .iter()
            .map(|s| {
                let lo = s.layout.raw_of(s.min).round().max(s.layout.raw_min() as f64) as i64;
                let hi = s.layout.raw_of(s.max).round().min(s.layout.raw_max() as f64) as i64;
                format!("{} in {lo}i64..={hi}i64", snake(&s.name))
            })
            .collect();
        let _ = writeln!(out, "proptest::proptest! {{");
        let _ = writeln!(
            out,
            "    #[test]\n    fn {}_typed_accessors_agree_with_the_runtime_decoder({}) {{",
            snake(&m.name),
            args.join(", ")
        );
        let _ = writeln!(out, "        let db = runtime_db();\n        let mut msg = {}::new();", m.name);
        for (i, s) in m.signals.iter().enumerate() {
            let sn = snake(&s.name);
            let acc = accessor_name(s);
            let spec = format!("{up}_SIGNALS[{i}]");
            let _ = writeln!(out, "        let {sn}_phys = {spec}.layout.to_physical({sn});");
            match kind(s) {
                Kind::Enum => {
                    let _ = writeln!(
                        out,
                        "        if let Some(v) = {}::from_raw({sn}) {{ msg.set_{acc}(v); }} else {{ msg.set_{sn}_raw({sn} as _).expect(\"raw in range\"); }}",
                        enum_name(m, s)
                    );
                }
                Kind::Flag => {
                    let _ = writeln!(out, "        msg.set_{acc}({sn} != 0);");
                }
                Kind::Number => {
                    let _ = writeln!(out, "        msg.set_{acc}({sn}_phys).expect(\"in-range value encodes\");");
                }
            }
        }
        let _ =
            writeln!(out, "        let decoded = db.decode({}::ID, msg.bytes()).expect(\"runtime decode\");", m.name);
        for (i, s) in m.signals.iter().enumerate() {
            let sn = snake(&s.name);
            let acc = accessor_name(s);
            let _ = writeln!(out, "        proptest::prop_assert_eq!(msg.{sn}_raw() as i64, {sn});");
            match kind(s) {
                Kind::Enum => {
                    let _ = writeln!(
                        out,
                        "        proptest::prop_assert_eq!(msg.{acc}().ok().map(|v| v as i64), {}::from_raw({sn}).map(|v| v as i64));",
                        enum_name(m, s)
                    );
                }
                Kind::Flag => {
                    let _ = writeln!(out, "        proptest::prop_assert_eq!(msg.{acc}(), {sn} != 0);");
                }
                Kind::Number => {
                    let _ = writeln!(out, "        proptest::prop_assert_eq!(msg.{acc}(), {sn}_phys);");
                    if s.layout.len <= 24 {
                        // Single precision holds every raw value of up to 24 bits: the f32 path
                        // reads the value within an ulp and writes the same raw value back.
                        let _ = writeln!(
                            out,
                            "        let single = msg.{acc}_f32();\n        proptest::prop_assert!((f64::from(single) - {sn}_phys).abs() <= {sn}_phys.abs() * 2e-7 + {} * 1e-3, \"{{single}} vs {{}}\", {sn}_phys);\n        let mut again = msg;\n        again.set_{acc}_f32_saturating(single).expect(\"finite\");\n        proptest::prop_assert_eq!(again.{sn}_raw() as i64, {sn});",
                            f(s.layout.factor.abs())
                        );
                    }
                }
            }
            let _ = writeln!(out, "        proptest::prop_assert_eq!(msg.signal(\"{}\"), Some({sn}_phys));", s.name);
            let _ = writeln!(out, "        proptest::prop_assert_eq!(decoded.signals[{i}].value, {sn}_phys);");
        }
        let _ = writeln!(
            out,
            "        let again = {}::from_bytes(msg.bytes()).expect(\"length\");\n        proptest::prop_assert_eq!(again, msg);",
            m.name
        );
        let _ = writeln!(out, "    }}\n}}\n");
        setters_test(&mut out, m);
    }
    out
}

/// Property test: every generated physical and raw setter accepts, refuses and writes exactly as the
/// run-time `codec` does with the same spec, for values in and far outside the range, NaN and ±inf.
fn setters_test(out: &mut String, m: &Message) {
    let up = upper(&m.name);
    let numbers: Vec<(usize, &Signal)> =
        m.signals.iter().enumerate().filter(|(_, s)| matches!(kind(s), Kind::Number)).collect();
    if numbers.is_empty() {
        return;
    }
    let args: Vec<String> = numbers
        .iter()
        .map(|(_, s)| {
            let span = (s.max - s.min).abs().max(1.0);
            format!(
                "{} in proptest::prop_oneof![proptest::num::f64::ANY, {}..{}]",
                snake(&s.name),
                f(s.min - span),
                f(s.max + span)
            )
        })
        .collect();
    let _ = writeln!(out, "proptest::proptest! {{");
    let _ = writeln!(
        out,
        "    #[test]\n    fn {}_typed_setters_agree_with_the_runtime_codec({}) {{",
        snake(&m.name),
        args.join(", ")
    );
    let _ = writeln!(out, "        let mut msg = {}::new();\n        let mut want = [0u8; {}];", m.name, m.size);
    for (i, s) in &numbers {
        let sn = snake(&s.name);
        let acc = accessor_name(s);
        let spec = format!("{up}_SIGNALS[{i}]");
        let raw_ty = raw_type(s);
        let _ = writeln!(
            out,
            "        let got = msg.set_{acc}({sn}).map(|_| ());\n        proptest::prop_assert_eq!(got, crate::codec::set_physical(&mut want, &{spec}, {sn}));\n        proptest::prop_assert_eq!(msg.bytes(), &want);"
        );
        let _ = writeln!(
            out,
            "        let got = msg.set_{acc}_saturating(-{sn}).map(|_| ());\n        proptest::prop_assert_eq!(got, crate::codec::set_physical_saturating(&mut want, &{spec}, -{sn}));\n        proptest::prop_assert_eq!(msg.bytes(), &want);"
        );
        let _ = writeln!(
            out,
            "        let raw = {sn}.to_bits() as {raw_ty};\n        let got = msg.set_{sn}_raw(raw).map(|_| ());\n        proptest::prop_assert_eq!(got, crate::codec::set_raw(&mut want, &{spec}, i64::from(raw)));\n        proptest::prop_assert_eq!(msg.bytes(), &want);"
        );
    }
    let _ = writeln!(out, "    }}\n}}\n");
}
