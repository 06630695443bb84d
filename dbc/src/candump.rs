//! candump `-L` log lines: `(1699999999.123456) vcan0 123#DEADBEEF`.
//!
//! The exchange format of can-utils (candump, canplayer), python-can, cantools and SavvyCAN; the
//! bench records `frames.log` in it. Timestamps are written from integer microseconds so that
//! two lockstep runs write byte-identical logs.

/// One frame from a log.
#[derive(Debug, Clone, PartialEq)]
pub struct LogFrame {
    /// Timestamp, seconds.
    pub time_s: f64,
    /// Interface name.
    pub iface: String,
    /// Identifier without flags.
    pub id: u32,
    /// Written with 8 hex digits (29-bit id).
    pub extended: bool,
    /// Remote-transmission request.
    pub remote: bool,
    /// An error frame (`2000xxxx#…`, CAN_ERR_FLAG): `id` holds the error class bits.
    pub error: bool,
    /// Payload (empty for a remote frame).
    pub data: Vec<u8>,
}

/// A line that is not a classical CAN frame in candump `-L` form.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct ParseError(pub String);

fn err<T>(what: impl Into<String>) -> Result<T, ParseError> {
    Err(ParseError(what.into()))
}

impl LogFrame {
    /// The frame's identifier; `None` for an error frame, whose id field holds error classes.
    pub fn can_id(&self) -> Option<embedded_can::Id> {
        if self.error {
            return None;
        }
        if self.extended {
            embedded_can::ExtendedId::new(self.id).map(embedded_can::Id::Extended)
        } else {
            u16::try_from(self.id).ok().and_then(embedded_can::StandardId::new).map(embedded_can::Id::Standard)
        }
    }
}

/// Parses one line of a candump `-L` log (or `-x`'s R/T variant).
pub fn parse_line(line: &str) -> Result<LogFrame, ParseError> {
    let mut parts = line.split_whitespace();
    let (Some(ts), Some(iface), Some(frame), extra, None) =
        (parts.next(), parts.next(), parts.next(), parts.next(), parts.next())
    else {
        return err("expected three fields: (timestamp) interface id#data, and R or T from candump -x");
    };
    // candump -L -x appends the direction: R received, T transmitted.
    if let Some(x) = extra
        && !matches!(x, "R" | "T")
    {
        return err(format!("{x:?} after the frame: expected R or T (candump -x) or nothing"));
    }
    let Some(ts) = ts.strip_prefix('(').and_then(|t| t.strip_suffix(')')) else {
        return err(format!("timestamp {ts:?}: expected (seconds.micros)"));
    };
    let time_s: f64 = match ts.parse() {
        Ok(t) if f64::is_finite(t) && t >= 0.0 => t,
        _ => return err(format!("timestamp {ts:?}: expected a non-negative number of seconds")),
    };
    let Some((id_text, rest)) = frame.split_once('#') else {
        return err(format!("frame {frame:?}: expected id#data"));
    };
    if rest.starts_with('#') {
        return err("CAN FD frames (id##flags data) are not classical CAN");
    }
    let extended = match id_text.len() {
        3 => false,
        8 => true,
        _ => return err(format!("id {id_text:?}: expected 3 hex digits (11-bit) or 8 (29-bit)")),
    };
    // from_str_radix alone would accept a leading '+'.
    let Some(id) =
        id_text.bytes().all(|b| b.is_ascii_hexdigit()).then(|| u32::from_str_radix(id_text, 16).ok()).flatten()
    else {
        return err(format!("id {id_text:?}: not hexadecimal"));
    };
    const CAN_ERR_FLAG: u32 = 0x2000_0000;
    let error = extended && id & CAN_ERR_FLAG != 0 && id & 0xC000_0000 == 0;
    let (id, extended) = if error { (id & !CAN_ERR_FLAG, false) } else { (id, extended) };
    if !error && ((!extended && id > 0x7FF) || id > 0x1FFF_FFFF) {
        return err(format!("id {id_text:?}: out of range"));
    }
    if error && rest.starts_with('R') {
        return err(format!("frame {frame:?}: an error frame (CAN_ERR_FLAG) is not a remote request"));
    }
    if let Some(dlc) = rest.strip_prefix('R') {
        if !dlc.is_empty() && !matches!(dlc, "0" | "1" | "2" | "3" | "4" | "5" | "6" | "7" | "8") {
            return err(format!("remote frame length {dlc:?}: expected 0..8"));
        }
        return Ok(LogFrame { time_s, iface: iface.to_string(), id, extended, remote: true, error, data: Vec::new() });
    }
    let hex = rest.replace('.', "");
    if !hex.bytes().all(|b| b.is_ascii_hexdigit()) {
        return err(format!("data {rest:?}: not hexadecimal"));
    }
    if hex.len() % 2 != 0 || hex.len() > 16 {
        return err(format!("data {rest:?}: expected 0..8 bytes as pairs of hex digits"));
    }
    let mut data = Vec::with_capacity(hex.len() / 2);
    for i in (0..hex.len()).step_by(2) {
        match u8::from_str_radix(&hex[i..i + 2], 16) {
            Ok(b) => data.push(b),
            Err(_) => return err(format!("data {rest:?}: not hexadecimal")),
        }
    }
    Ok(LogFrame { time_s, iface: iface.to_string(), id, extended, remote: false, error, data })
}

/// Appends one log line (with a trailing newline) for a frame at `time_us` microseconds.
pub fn write_line(out: &mut String, time_us: u64, iface: &str, id: u32, extended: bool, data: &[u8]) {
    let mut bytes = Vec::with_capacity(64);
    LineWriter::new(iface).write(&mut bytes, time_us, id, extended, data);
    // Every byte written is ASCII but the interface name, which came in as a `str`.
    out.push_str(core::str::from_utf8(&bytes).unwrap_or_default());
}

const HEX: &[u8; 16] = b"0123456789ABCDEF";

/// `"00".."99"`, two ASCII digits per entry.
const DIGIT_PAIRS: [[u8; 2]; 100] = {
    let mut t = [[0u8; 2]; 100];
    let mut i = 0;
    while i < 100 {
        t[i] = [b'0' + (i / 10) as u8, b'0' + (i % 10) as u8];
        i += 1;
    }
    t
};

/// Two upper-case hex digits per byte value.
const HEX_PAIRS: [[u8; 2]; 256] = {
    let mut t = [[0u8; 2]; 256];
    let mut i = 0;
    while i < 256 {
        t[i] = [HEX[i >> 4], HEX[i & 0xF]];
        i += 1;
    }
    t
};

/// Writes candump `-L` lines for one interface into a byte buffer.
///
/// Built for the bench's frame log, which writes a line per frame, hundreds of thousands per run:
/// the `(seconds.micros) iface ` prefix is formatted once per distinct timestamp (every frame of a
/// step shares it), digits and hex come from pair tables, and a line reaches `out` in one copy.
#[derive(Debug, Clone)]
pub struct LineWriter {
    /// `(seconds.micros) iface `, for `time_us`.
    prefix: Vec<u8>,
    iface: Vec<u8>,
    time_us: Option<u64>,
}

/// Appends the decimal digits of `v` (two at a time from a pair table). The bench's CSV writer
/// uses it too.
pub fn push_decimal(out: &mut Vec<u8>, mut v: u64) {
    let mut buf = [0u8; 20];
    let mut i = buf.len();
    while v >= 100 {
        i -= 2;
        buf[i..i + 2].copy_from_slice(&DIGIT_PAIRS[(v % 100) as usize]);
        v /= 100;
    }
    if v >= 10 {
        i -= 2;
        buf[i..i + 2].copy_from_slice(&DIGIT_PAIRS[v as usize]);
    } else {
        i -= 1;
        buf[i] = b'0' + v as u8;
    }
    out.extend_from_slice(&buf[i..]);
}

impl LineWriter {
    /// A writer for frames seen on `iface`.
    pub fn new(iface: &str) -> Self {
        Self { prefix: Vec::with_capacity(32 + iface.len()), iface: iface.as_bytes().to_vec(), time_us: None }
    }

    /// Re-formats the prefix for a new timestamp.
    fn stamp(&mut self, time_us: u64) {
        let micros = (time_us % 1_000_000) as usize;
        let p = &mut self.prefix;
        p.clear();
        p.push(b'(');
        push_decimal(p, time_us / 1_000_000);
        p.push(b'.');
        p.extend_from_slice(&DIGIT_PAIRS[micros / 10_000]);
        p.extend_from_slice(&DIGIT_PAIRS[micros / 100 % 100]);
        p.extend_from_slice(&DIGIT_PAIRS[micros % 100]);
        p.extend_from_slice(b") ");
        p.extend_from_slice(&self.iface);
        p.push(b' ');
        self.time_us = Some(time_us);
    }

    /// Appends the line (with its newline) of a frame at `time_us` microseconds. A payload longer
    /// than 8 bytes is written up to its 8th byte (classical CAN).
    pub fn write(&mut self, out: &mut Vec<u8>, time_us: u64, id: u32, extended: bool, data: &[u8]) {
        if self.time_us != Some(time_us) {
            self.stamp(time_us);
        }
        // id (at most 8 hex digits), '#', at most 16 hex digits, '\n'.
        let mut tail = [0u8; 26];
        let mut n = if extended {
            for (i, slot) in tail[..8].iter_mut().enumerate() {
                *slot = HEX[((id >> (4 * (7 - i))) & 0xF) as usize];
            }
            8
        } else {
            tail[0] = HEX[((id >> 8) & 0xF) as usize];
            tail[1] = HEX[((id >> 4) & 0xF) as usize];
            tail[2] = HEX[(id & 0xF) as usize];
            3
        };
        tail[n] = b'#';
        n += 1;
        for &b in data.iter().take(8) {
            tail[n..n + 2].copy_from_slice(&HEX_PAIRS[usize::from(b)]);
            n += 2;
        }
        tail[n] = b'\n';
        n += 1;
        out.reserve(self.prefix.len() + n);
        out.extend_from_slice(&self.prefix);
        out.extend_from_slice(&tail[..n]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn candump_x_directions_and_error_frames_parse() {
        let f = parse_line("(1.000000) can0 123#11 R").unwrap();
        assert_eq!((f.id, f.data.as_slice(), f.error), (0x123, &[0x11][..], false));
        assert!(parse_line("(1.000000) can0 123#11 T").is_ok());
        assert!(parse_line("(1.000000) can0 123#11 X").unwrap_err().to_string().contains("R or T"));
        let e = parse_line("(1.000000) can0 20000080#0000000000000000").unwrap();
        assert!(e.error && !e.extended && !e.remote);
        assert_eq!(e.id, 0x80);
        assert_eq!(e.data.len(), 8);
        assert!(parse_line("(1.0) can0 40000001#00").is_err(), "other flag bits are not a frame");
    }

    #[test]
    fn parses_standard_extended_and_remote_frames() {
        let f = parse_line("(1699999999.123456) vcan0 123#DEADBEEF").unwrap();
        assert_eq!(
            (f.id, f.extended, f.iface.as_str(), f.data.as_slice()),
            (0x123, false, "vcan0", &[0xDE, 0xAD, 0xBE, 0xEF][..])
        );
        assert!((f.time_s - 1_699_999_999.123_456).abs() < 1e-6);
        let f = parse_line("(0.5) can0 1ABCDEF0#").unwrap();
        assert!(f.extended && f.data.is_empty());
        assert!(parse_line("(0.5) can0 080#R").unwrap().remote);
    }

    #[test]
    fn malformed_lines_say_what_was_expected() {
        for (line, needle) in [
            ("garbage", "three fields"),
            ("1.0 vcan0 123#00", "timestamp"),
            ("(1.0) vcan0 12#00", "3 hex digits"),
            ("(1.0) vcan0 800#00", "out of range"),
            ("(1.0) vcan0 123#0", "pairs of hex"),
            ("(1.0) vcan0 123#zz", "not hexadecimal"),
            ("(1.0) vcan0 123##1AA", "CAN FD"),
            ("(1.0) vcan0 123#001122334455667788", "0..8 bytes"),
        ] {
            let e = parse_line(line).unwrap_err();
            assert!(e.0.contains(needle), "{line:?}: {e}");
        }
    }

    #[test]
    fn regression_fuzz_multibyte_character_in_data_is_an_error_not_a_panic() {
        // libFuzzer found this: slicing the data field by byte index split a UTF-8 character.
        let line = std::str::from_utf8(b"(5) G 2ee#.FF\xf3\xb6\x88\x80").unwrap();
        assert!(parse_line(line).unwrap_err().0.contains("not hexadecimal"));
        assert!(parse_line("(1.0) vcan0 +FF#00").unwrap_err().0.contains("not hexadecimal"));
    }

    #[test]
    fn written_lines_parse_back() {
        let mut s = String::new();
        write_line(&mut s, 12_000_345, "vcan0", 0x80, false, &[1, 2, 0xAB]);
        assert_eq!(s, "(12.000345) vcan0 080#0102AB\n");
        let f = parse_line(s.trim_end()).unwrap();
        assert_eq!((f.id, f.data), (0x80, vec![1, 2, 0xAB]));
    }

    /// The fast writer against a plain `format!` of the same line, over timestamps of every digit
    /// count (the prefix is re-formatted only when the time changes, so times repeat here),
    /// standard and extended ids and every payload length.
    #[test]
    fn line_writer_matches_a_plain_formatter() {
        let mut w = LineWriter::new("can_long0");
        let mut out = Vec::new();
        let mut want = String::new();
        let mut x = 0x9E37_79B9_7F4A_7C15u64;
        for k in 0..4000u64 {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            let time_us = if k % 3 == 0 { x >> (x % 64) } else { k / 2 * 1000 + 1_767_225_600_000_000 };
            let extended = k % 5 == 0;
            let id = if extended { (x >> 3) as u32 & 0x1FFF_FFFF } else { (x >> 5) as u32 & 0x7FF };
            let data: Vec<u8> = (0..(k % 9) as usize).map(|i| (x >> (i * 7)) as u8).collect();
            w.write(&mut out, time_us, id, extended, &data);
            let hex: String = data.iter().map(|b| format!("{b:02X}")).collect();
            let idw = if extended { 8 } else { 3 };
            want.push_str(&format!(
                "({}.{:06}) can_long0 {id:0idw$X}#{hex}\n",
                time_us / 1_000_000,
                time_us % 1_000_000
            ));
        }
        assert_eq!(String::from_utf8(out).unwrap(), want);
    }
}
