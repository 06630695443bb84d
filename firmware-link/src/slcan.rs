//! The slcan (LAWICEL) ASCII protocol that USB serial CAN adapters speak, and that the emulated
//! firmware speaks over its UART: one line per frame or command, ended by `\r`.
//!
//! Frames: `tIIILDD…` (11-bit id as 3 hex digits, DLC as 1, data as 2 per byte) and `TIIIIIIIILDD…`
//! (29-bit id as 8). Commands the adapter side answers with `\r` (or BEL, 0x07, for an error): `O`
//! open, `C` close, `S0`–`S8` bit rate (S8 is 1 Mbit/s), `V` version (`V1013\r`). Linux's
//! `slcand`/`slcan_attach` speak the same to make a tty a SocketCAN interface (`slcan0`).
//!
//! `no_std`: the firmware parses with it, the bench's slcan transport too.

use crate::frame::Frame;

/// The longest line: `T` + 8 id digits + DLC + 16 data digits + `\r`.
pub const MAX_LINE: usize = 1 + 8 + 1 + 16 + 1;

/// What one line says.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Line {
    /// A data frame.
    Frame(Frame),
    /// `O`: open the channel.
    Open,
    /// `C`: close it.
    Close,
    /// `Sn`: bit rate index 0–8.
    Bitrate(u8),
    /// `V`: version query.
    Version,
    /// An empty line: the adapter's acknowledgement.
    Ack,
    /// BEL: the adapter refused a command.
    Refused,
}

/// Why a line could not be parsed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LineError {
    /// A character that is not a hex digit where one belongs.
    NotHex,
    /// Too few or too many characters for what the line says.
    Length,
    /// DLC above 8, or an id out of its range.
    Range,
    /// A command letter slcan does not have.
    Unknown,
}

fn hex_value(c: u8) -> Result<u32, LineError> {
    match c {
        b'0'..=b'9' => Ok(u32::from(c - b'0')),
        b'a'..=b'f' => Ok(u32::from(c - b'a' + 10)),
        b'A'..=b'F' => Ok(u32::from(c - b'A' + 10)),
        _ => Err(LineError::NotHex),
    }
}

fn hex_field(s: &[u8]) -> Result<u32, LineError> {
    s.iter().try_fold(0u32, |acc, &c| Ok((acc << 4) | hex_value(c)?))
}

/// Parses one line without its `\r`.
pub fn parse(line: &[u8]) -> Result<Line, LineError> {
    let Some((&kind, rest)) = line.split_first() else {
        return Ok(Line::Ack);
    };
    match kind {
        b't' | b'T' => {
            let id_len = if kind == b't' { 3 } else { 8 };
            if rest.len() < id_len + 1 {
                return Err(LineError::Length);
            }
            let id = hex_field(&rest[..id_len])?;
            let dlc = hex_value(rest[id_len])? as usize;
            if dlc > 8 {
                return Err(LineError::Range);
            }
            let data = &rest[id_len + 1..];
            if data.len() != 2 * dlc {
                return Err(LineError::Length);
            }
            let mut bytes = [0u8; 8];
            for (b, pair) in bytes.iter_mut().zip(data.chunks_exact(2)) {
                *b = hex_field(pair)? as u8;
            }
            Frame::from_raw(id, kind == b'T', &bytes[..dlc]).map(Line::Frame).ok_or(LineError::Range)
        }
        b'O' if rest.is_empty() => Ok(Line::Open),
        b'C' if rest.is_empty() => Ok(Line::Close),
        b'V' if rest.is_empty() => Ok(Line::Version),
        b'S' => match rest {
            [d @ b'0'..=b'8'] => Ok(Line::Bitrate(d - b'0')),
            _ => Err(LineError::Range),
        },
        0x07 if rest.is_empty() => Ok(Line::Refused),
        b'O' | b'C' | b'V' => Err(LineError::Length),
        _ => Err(LineError::Unknown),
    }
}

const HEX: &[u8; 16] = b"0123456789ABCDEF";

/// A frame as one slcan line, `\r` included; returns the buffer and the line's length.
pub fn encode(frame: &Frame) -> ([u8; MAX_LINE], usize) {
    let mut out = [0u8; MAX_LINE];
    let (kind, digits) = if frame.is_extended() { (b'T', 8) } else { (b't', 3) };
    let id = frame.raw_id();
    out[0] = kind;
    for i in 0..digits {
        out[1 + i] = HEX[((id >> (4 * (digits - 1 - i))) & 0xF) as usize];
    }
    let data = frame.data();
    let mut n = 1 + digits;
    out[n] = HEX[data.len()];
    n += 1;
    for b in data {
        out[n] = HEX[usize::from(b >> 4)];
        out[n + 1] = HEX[usize::from(b & 0xF)];
        n += 2;
    }
    out[n] = b'\r';
    (out, n + 1)
}

/// Splits a byte stream into lines: feed bytes, get a line at each `\r` (a `\n` is ignored, as
/// terminals add it). A line longer than [`MAX_LINE`] is dropped whole and reported once.
#[derive(Clone, Debug)]
pub struct LineBuffer {
    buf: [u8; MAX_LINE],
    len: usize,
    overflow: bool,
}

impl Default for LineBuffer {
    fn default() -> Self {
        Self { buf: [0; MAX_LINE], len: 0, overflow: false }
    }
}

/// What one byte completed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Fed<'a> {
    /// Nothing yet.
    More,
    /// A whole line, without its `\r`.
    Line(&'a [u8]),
    /// A line that did not fit, now dropped.
    TooLong,
}

impl LineBuffer {
    /// Takes one byte.
    pub fn feed(&mut self, b: u8) -> Fed<'_> {
        match b {
            b'\r' => {
                let (len, over) = (self.len, self.overflow);
                self.len = 0;
                self.overflow = false;
                if over { Fed::TooLong } else { Fed::Line(&self.buf[..len]) }
            }
            b'\n' => Fed::More,
            _ if self.len < self.buf.len() && !self.overflow => {
                self.buf[self.len] = b;
                self.len += 1;
                Fed::More
            }
            _ => {
                self.overflow = true;
                Fed::More
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn frames_and_commands_parse_as_lawicel_writes_them() {
        let f = parse(b"t1234DEADBEEF").unwrap();
        assert_eq!(f, Line::Frame(Frame::from_raw(0x123, false, &[0xDE, 0xAD, 0xBE, 0xEF]).unwrap()));
        assert_eq!(parse(b"T1ABCDEF00").unwrap(), Line::Frame(Frame::from_raw(0x1ABC_DEF0, true, &[]).unwrap()));
        assert_eq!(parse(b"O"), Ok(Line::Open));
        assert_eq!(parse(b"S8"), Ok(Line::Bitrate(8)));
        assert_eq!(parse(b""), Ok(Line::Ack));
        assert_eq!(parse(b"S9"), Err(LineError::Range));
        assert_eq!(parse(b"t12390"), Err(LineError::Range), "DLC 9");
        assert_eq!(parse(b"t1232AB"), Err(LineError::Length));
        assert_eq!(parse(b"t12G0"), Err(LineError::NotHex));
        assert_eq!(parse(b"t8000"), Err(LineError::Range), "an 11-bit id of 0x800");
        assert_eq!(parse(b"x"), Err(LineError::Unknown));
    }

    #[test]
    fn a_line_too_long_is_dropped_whole_and_the_next_one_parses() {
        let mut lb = LineBuffer::default();
        for &b in b"t123800112233445566778899AABB" {
            assert_eq!(lb.feed(b), Fed::More);
        }
        assert_eq!(lb.feed(b'\r'), Fed::TooLong);
        for &b in b"t1230" {
            lb.feed(b);
        }
        assert_eq!(lb.feed(b'\r'), Fed::Line(b"t1230"));
    }

    proptest! {
        #[test]
        fn every_frame_survives_a_round_trip(id in 0u32..0x2000_0000, ext: bool, data in proptest::collection::vec(any::<u8>(), 0..=8)) {
            let id = if ext { id } else { id & 0x7FF };
            let f = Frame::from_raw(id, ext, &data).unwrap();
            let (buf, n) = encode(&f);
            prop_assert_eq!(buf[n - 1], b'\r');
            let mut lb = LineBuffer::default();
            let mut got = None;
            for &b in &buf[..n] {
                if let Fed::Line(l) = lb.feed(b) {
                    got = Some(parse(l));
                }
            }
            prop_assert_eq!(got, Some(Ok(Line::Frame(f))));
        }
    }
}
