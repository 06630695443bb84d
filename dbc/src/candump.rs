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

/// The longest line [`LogReader`] reads. A candump `-L` line is at most about 90 bytes (a 20-digit
/// timestamp, a 15-byte interface name, a 29-bit id, 8 data bytes, `-x`'s direction); 1 KiB
/// leaves room for any whitespace a tool adds and still bounds what one line can cost.
pub const MAX_LINE_BYTES: usize = 1024;

/// Why [`LogReader`] skipped a line.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum Skip {
    /// The line is longer than [`MAX_LINE_BYTES`]: no candump line is; its bytes were read
    /// through, not kept.
    #[error("{0} bytes long, longer than any candump line ({MAX_LINE_BYTES} bytes at most)")]
    TooLong(u64),
    /// Not UTF-8 text.
    #[error("not UTF-8")]
    NotUtf8,
    /// Text, but not a frame.
    #[error("{0}")]
    Malformed(ParseError),
}

/// Reads a candump `-L` log line by line in memory that does not depend on the input: a line
/// longer than [`MAX_LINE_BYTES`] is read through and reported as [`Skip::TooLong`] instead of
/// being collected (a log with a 1 GB line once cost 1 GB to decode). Yields each line that is
/// not blank, with its 1-based number, as a frame or the reason it was skipped; a read error
/// ends the iteration (as an `Err` naming the line). [`LogReader::offset`] and
/// [`LogReader::resume`] let a second pass start where an earlier one noted a position.
#[derive(Debug)]
pub struct LogReader<R> {
    inner: R,
    line: Vec<u8>,
    /// Lines consumed so far.
    lines: usize,
    /// Bytes consumed so far.
    offset: u64,
    failed: bool,
}

impl<R: std::io::BufRead> LogReader<R> {
    /// Reads `inner` from its start.
    pub fn new(inner: R) -> Self {
        Self::resume(inner, 0, 0)
    }

    /// Reads `inner`, positioned `offset` bytes into a log after `lines` whole lines (as
    /// [`LogReader::offset`] and [`LogReader::lines`] gave them), numbering lines from there.
    pub fn resume(inner: R, lines: usize, offset: u64) -> Self {
        Self { inner, line: Vec::with_capacity(128), lines, offset, failed: false }
    }

    /// Bytes consumed: the offset of the next line.
    pub fn offset(&self) -> u64 {
        self.offset
    }

    /// Lines consumed (blank ones included).
    pub fn lines(&self) -> usize {
        self.lines
    }

    /// The next line's bytes into `self.line` (at most [`MAX_LINE_BYTES`] of them); its full
    /// length, or None at the end of the input.
    fn next_line(&mut self) -> std::io::Result<Option<u64>> {
        self.line.clear();
        let mut len = 0u64;
        loop {
            let buf = match self.inner.fill_buf() {
                Ok(b) => b,
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
                Err(e) => return Err(e),
            };
            if buf.is_empty() {
                return Ok((len > 0).then_some(len));
            }
            let (take, end) = match buf.iter().position(|&b| b == b'\n') {
                Some(i) => (i, true),
                None => (buf.len(), false),
            };
            let room = MAX_LINE_BYTES.saturating_sub(self.line.len()).min(take);
            self.line.extend_from_slice(&buf[..room]);
            len += take as u64;
            let used = take + usize::from(end);
            self.inner.consume(used);
            self.offset += used as u64;
            if end {
                return Ok(Some(len));
            }
        }
    }
}

impl<R: std::io::BufRead> Iterator for LogReader<R> {
    type Item = std::io::Result<(usize, Result<LogFrame, Skip>)>;

    fn next(&mut self) -> Option<Self::Item> {
        while !self.failed {
            let len = match self.next_line() {
                Ok(Some(len)) => len,
                Ok(None) => return None,
                Err(e) => {
                    self.failed = true;
                    let msg = format!("reading line {}: {e}", self.lines + 1);
                    return Some(Err(std::io::Error::new(e.kind(), msg)));
                }
            };
            self.lines += 1;
            if len > MAX_LINE_BYTES as u64 {
                return Some(Ok((self.lines, Err(Skip::TooLong(len)))));
            }
            let Ok(text) = core::str::from_utf8(&self.line) else {
                return Some(Ok((self.lines, Err(Skip::NotUtf8))));
            };
            if text.trim().is_empty() {
                continue;
            }
            return Some(Ok((self.lines, parse_line(text).map_err(Skip::Malformed))));
        }
        None
    }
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

    /// A reader that hands out at most 7 bytes per `fill_buf`, so lines span many refills.
    struct Trickle<'a>(&'a [u8]);

    impl std::io::Read for Trickle<'_> {
        fn read(&mut self, out: &mut [u8]) -> std::io::Result<usize> {
            let n = out.len().min(self.0.len()).min(7);
            out[..n].copy_from_slice(&self.0[..n]);
            self.0 = &self.0[n..];
            Ok(n)
        }
    }

    #[test]
    fn the_reader_numbers_lines_skips_bad_ones_and_resumes_at_an_offset() {
        let text = b"(1.000000) can0 123#11\n\n(1.5) can0 ZZZ#00\n\xff\xfe\n(2.000000) can0 7FF#\r\n(3.0) can0 001#01";
        let mut r = LogReader::new(std::io::BufReader::with_capacity(3, Trickle(text)));
        let (n, f) = r.next().unwrap().unwrap();
        assert_eq!((n, f.unwrap().id), (1, 0x123));
        let (n, skip) = r.next().unwrap().unwrap();
        assert_eq!(n, 3, "blank line 2 is not yielded but counted");
        assert!(matches!(skip, Err(Skip::Malformed(_))), "{skip:?}");
        assert_eq!(r.next().unwrap().unwrap(), (4, Err(Skip::NotUtf8)));
        let at = (r.lines(), r.offset());
        let (n, f) = r.next().unwrap().unwrap();
        assert_eq!((n, f.unwrap().id), (5, 0x7FF));
        let (n, f) = r.next().unwrap().unwrap();
        assert_eq!((n, f.unwrap().data), (6, vec![1]), "a last line without a newline");
        assert!(r.next().is_none());
        // A second pass from the noted position reads the same lines under the same numbers.
        let rest = &text[usize::try_from(at.1).unwrap()..];
        let again: Vec<usize> = LogReader::resume(rest, at.0, at.1).map(|x| x.unwrap().0).collect();
        assert_eq!(again, vec![5, 6]);
    }

    #[test]
    fn an_overlong_line_is_read_through_in_bounded_memory_and_reported() {
        // 10 MB of one line between two frames: skipped with its length, the next line read,
        // and the reader never holds more than MAX_LINE_BYTES of it.
        let mut text = b"(1.0) can0 123#11\n".to_vec();
        text.extend(std::iter::repeat_n(b'A', 10_000_000));
        text.extend_from_slice(b"\n(2.0) can0 124#22\n");
        let mut r = LogReader::new(std::io::BufReader::new(&text[..]));
        assert!(r.next().unwrap().unwrap().1.is_ok());
        assert_eq!(r.next().unwrap().unwrap(), (2, Err(Skip::TooLong(10_000_000))));
        assert!(r.line.capacity() <= MAX_LINE_BYTES.max(128), "held {} bytes", r.line.capacity());
        let (n, f) = r.next().unwrap().unwrap();
        assert_eq!((n, f.unwrap().id), (3, 0x124));
        // Exactly MAX_LINE_BYTES is still read as a line (here: a malformed one).
        let mut text = vec![b' '; MAX_LINE_BYTES - 17];
        text.extend_from_slice(b"(1.0) can0 123#11");
        assert_eq!(text.len(), MAX_LINE_BYTES);
        let (_, f) = LogReader::new(&text[..]).next().unwrap().unwrap();
        assert_eq!(f.unwrap().id, 0x123);
        text.insert(0, b' ');
        let (_, f) = LogReader::new(&text[..]).next().unwrap().unwrap();
        assert_eq!(f, Err(Skip::TooLong(MAX_LINE_BYTES as u64 + 1)));
    }

    #[test]
    fn a_read_error_names_its_line_and_ends_the_reading() {
        struct Broken(usize);
        impl std::io::Read for Broken {
            fn read(&mut self, out: &mut [u8]) -> std::io::Result<usize> {
                if self.0 == 0 {
                    return Err(std::io::Error::other("disk on fire"));
                }
                self.0 -= 1;
                out[..18].copy_from_slice(b"(1.0) can0 123#11\n");
                Ok(18)
            }
        }
        let mut r = LogReader::new(std::io::BufReader::new(Broken(2)));
        assert!(r.next().unwrap().is_ok());
        assert!(r.next().unwrap().is_ok());
        let e = r.next().unwrap().unwrap_err();
        assert_eq!(e.to_string(), "reading line 3: disk on fire");
        assert!(r.next().is_none());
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
