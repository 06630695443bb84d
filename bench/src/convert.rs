//! candump `-L` logs into the formats Vector's tools read: ASC (text) and BLF (binary logging
//! format), for `hilbench convert`.
//!
//! Why here and not only `python -m can.logconvert`: a HIL engineer hands frames.log to CANoe or
//! CANalyzer, and the bench should not need Python for that. The layouts follow python-can 4.6's
//! ASCWriter and BLFWriter (their readers check this in `tests/interop/convert.py`): ASC with
//! absolute timestamps in seconds from the first frame and the start time in the header; BLF with
//! a 144-byte `LOGG` header (start and stop as SYSTEMTIME, UTC), uncompressed `LOG_CONTAINER`
//! objects of at most 128 KiB, each holding whole `CAN_MESSAGE` objects (v1 headers, nanosecond
//! timestamps from the start) or `CAN_ERROR_EXT` objects for error frames. Interfaces become
//! channels 1, 2, … in order of first appearance.

use std::io::Write;

use dbc::candump::LogFrame;

const CONTAINER_MAX: usize = 128 * 1024;
const CAN_MESSAGE: u32 = 1;
const CAN_ERROR_EXT: u32 = 73;
const LOG_CONTAINER: u32 = 10;
const TIME_ONE_NANS: u32 = 2;
const CAN_MSG_EXT: u32 = 0x8000_0000;
const REMOTE_FLAG: u8 = 0x80;
const FILE_HEADER_SIZE: usize = 144;

/// Channel numbers (1-based) by interface name, in order of first appearance.
#[derive(Debug, Default)]
pub struct Channels(Vec<String>);

impl Channels {
    /// The channel of `iface`.
    pub fn of(&mut self, iface: &str) -> usize {
        match self.0.iter().position(|i| i == iface) {
            Some(p) => p + 1,
            None => {
                self.0.push(iface.to_string());
                self.0.len()
            }
        }
    }
}

/// Civil date and time (UTC) of a Unix time in s: (year, month, day, weekday 0 = Sunday, hour,
/// minute, second, millisecond).
fn civil(t_s: f64) -> (i64, u32, u32, u32, u32, u32, u32, u32) {
    let ms_total = (t_s * 1000.0).round() as i64;
    let (days, ms_of_day) = (ms_total.div_euclid(86_400_000), ms_total.rem_euclid(86_400_000));
    // Howard Hinnant's days_from_civil, inverted.
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = (doy - (153 * mp + 2) / 5 + 1) as u32;
    let month = if mp < 10 { mp + 3 } else { mp - 9 } as u32;
    let year = yoe + era * 400 + i64::from(month <= 2);
    let weekday = (days + 4).rem_euclid(7) as u32;
    let s = (ms_of_day / 1000) as u32;
    (year, month, day, weekday, s / 3600, s / 60 % 60, s % 60, (ms_of_day % 1000) as u32)
}

fn asc_date(t_s: f64) -> String {
    const DAYS: [&str; 7] = ["Sun", "Mon", "Tue", "Wed", "Thu", "Fri", "Sat"];
    const MONTHS: [&str; 12] = ["Jan", "Feb", "Mar", "Apr", "May", "Jun", "Jul", "Aug", "Sep", "Oct", "Nov", "Dec"];
    let (y, mo, d, wd, h, mi, s, ms) = civil(t_s);
    format!(
        "{} {} {d:02} {h:02}:{mi:02}:{s:02}.{ms:03} {y}",
        DAYS[wd as usize],
        MONTHS[(mo as usize).saturating_sub(1).min(11)]
    )
}

/// Writes `frames` as ASC.
pub fn write_asc(out: &mut impl Write, frames: &[LogFrame]) -> std::io::Result<()> {
    let start = frames.first().map_or(0.0, |f| f.time_s);
    let date = asc_date(start);
    writeln!(out, "date {date}")?;
    writeln!(out, "base hex  timestamps absolute")?;
    writeln!(out, "internal events logged")?;
    writeln!(out, "// version 9.0.0")?;
    writeln!(out, "Begin Triggerblock {date}")?;
    writeln!(out, "{:>11.6} Start of measurement", 0.0)?;
    let mut channels = Channels::default();
    for f in frames {
        let t = f.time_s - start;
        let ch = channels.of(&f.iface);
        if f.error {
            writeln!(out, "{t:>11.6} {ch}  ErrorFrame")?;
            continue;
        }
        let id = if f.extended { format!("{:X}x", f.id) } else { format!("{:X}", f.id) };
        if f.remote {
            writeln!(out, "{t:>11.6} {ch}  {id:<15} Rx   r")?;
            continue;
        }
        let data: Vec<String> = f.data.iter().map(|b| format!("{b:02X}")).collect();
        writeln!(out, "{t:>11.6} {ch}  {id:<15} Rx   d {} {}", f.data.len(), data.join(" "))?;
    }
    writeln!(out, "End TriggerBlock")
}

fn systemtime(t_s: f64) -> [u16; 8] {
    let (y, mo, d, wd, h, mi, s, ms) = civil(t_s);
    [y as u16, mo as u16, wd as u16, d as u16, h as u16, mi as u16, s as u16, ms as u16]
}

fn object(buf: &mut Vec<u8>, kind: u32, t_ns: u64, body: &[u8]) {
    let header = 16 + 16;
    let size = header + body.len();
    buf.extend_from_slice(b"LOBJ");
    buf.extend_from_slice(&(header as u16).to_le_bytes());
    buf.extend_from_slice(&1u16.to_le_bytes());
    buf.extend_from_slice(&(size as u32).to_le_bytes());
    buf.extend_from_slice(&kind.to_le_bytes());
    buf.extend_from_slice(&TIME_ONE_NANS.to_le_bytes());
    buf.extend_from_slice(&0u16.to_le_bytes());
    buf.extend_from_slice(&0u16.to_le_bytes());
    buf.extend_from_slice(&t_ns.to_le_bytes());
    buf.extend_from_slice(body);
    buf.resize(buf.len() + body.len() % 4, 0);
}

/// Writes `frames` as BLF.
pub fn write_blf(out: &mut impl Write, frames: &[LogFrame]) -> std::io::Result<()> {
    let start = frames.first().map_or(0.0, |f| f.time_s);
    let stop = frames.last().map_or(0.0, |f| f.time_s);
    let mut channels = Channels::default();
    let mut containers: Vec<Vec<u8>> = vec![Vec::new()];
    for f in frames {
        let t_ns = ((f.time_s - start) * 1e9).round().max(0.0) as u64;
        let ch = channels.of(&f.iface) as u16;
        let id = f.id | if f.extended { CAN_MSG_EXT } else { 0 };
        let mut data = [0u8; 8];
        let n = f.data.len().min(8);
        data[..n].copy_from_slice(&f.data[..n]);
        let mut body = Vec::with_capacity(32);
        let kind = if f.error {
            // channel, length, flags, ecc, position, dlc, frame length, id, ext flags, data.
            body.extend_from_slice(&ch.to_le_bytes());
            body.extend_from_slice(&0u16.to_le_bytes());
            body.extend_from_slice(&0u32.to_le_bytes());
            body.extend_from_slice(&[0, 0, n as u8, 0]);
            body.extend_from_slice(&0u32.to_le_bytes());
            body.extend_from_slice(&id.to_le_bytes());
            body.extend_from_slice(&0u16.to_le_bytes());
            body.extend_from_slice(&[0, 0]);
            body.extend_from_slice(&data);
            CAN_ERROR_EXT
        } else {
            body.extend_from_slice(&ch.to_le_bytes());
            body.push(if f.remote { REMOTE_FLAG } else { 0 });
            body.push(n as u8);
            body.extend_from_slice(&id.to_le_bytes());
            body.extend_from_slice(&data);
            CAN_MESSAGE
        };
        let mut obj = Vec::with_capacity(64);
        object(&mut obj, kind, t_ns, &body);
        if containers.last().is_some_and(|c| c.len() + obj.len() > CONTAINER_MAX) {
            containers.push(Vec::new());
        }
        if let Some(c) = containers.last_mut() {
            c.extend_from_slice(&obj);
        }
    }
    containers.retain(|c| !c.is_empty());
    let mut body = Vec::new();
    let mut uncompressed = FILE_HEADER_SIZE as u64;
    for c in &containers {
        let size = 16 + 16 + c.len();
        body.extend_from_slice(b"LOBJ");
        body.extend_from_slice(&16u16.to_le_bytes());
        body.extend_from_slice(&1u16.to_le_bytes());
        body.extend_from_slice(&(size as u32).to_le_bytes());
        body.extend_from_slice(&LOG_CONTAINER.to_le_bytes());
        body.extend_from_slice(&0u16.to_le_bytes()); // no compression
        body.extend_from_slice(&[0; 6]);
        body.extend_from_slice(&(c.len() as u32).to_le_bytes());
        body.extend_from_slice(&[0; 4]);
        body.extend_from_slice(c);
        body.resize(body.len() + size % 4, 0);
        uncompressed += 32 + c.len() as u64;
    }
    let mut head = Vec::with_capacity(FILE_HEADER_SIZE);
    head.extend_from_slice(b"LOGG");
    head.extend_from_slice(&(FILE_HEADER_SIZE as u32).to_le_bytes());
    head.extend_from_slice(&[0, 0, 0, 0, 2, 6, 8, 1]);
    head.extend_from_slice(&((FILE_HEADER_SIZE + body.len()) as u64).to_le_bytes());
    head.extend_from_slice(&uncompressed.to_le_bytes());
    head.extend_from_slice(&(frames.len() as u32).to_le_bytes());
    head.extend_from_slice(&0u32.to_le_bytes());
    for v in systemtime(start).iter().chain(systemtime(stop).iter()) {
        head.extend_from_slice(&v.to_le_bytes());
    }
    head.resize(FILE_HEADER_SIZE, 0);
    out.write_all(&head)?;
    out.write_all(&body)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame(t: f64, id: u32, data: &[u8]) -> LogFrame {
        LogFrame {
            time_s: t,
            iface: "vbus0".into(),
            id,
            extended: false,
            remote: false,
            error: false,
            data: data.to_vec(),
        }
    }

    #[test]
    fn dates_are_civil_utc() {
        assert_eq!(asc_date(1_767_225_600.0), "Thu Jan 01 00:00:00.000 2026");
        assert_eq!(asc_date(951_782_400.5), "Tue Feb 29 00:00:00.500 2000");
        assert_eq!(systemtime(0.0), [1970, 1, 4, 1, 0, 0, 0, 0]);
    }

    #[test]
    fn asc_lines_look_like_canoe_and_python_can_write_them() {
        let mut out = Vec::new();
        write_asc(&mut out, &[frame(1_767_225_600.0, 0x80, &[0xE9, 0x10]), frame(1_767_225_600.001_5, 0x100, &[])])
            .expect("write");
        let text = String::from_utf8(out).expect("utf-8");
        assert!(text.starts_with("date Thu Jan 01 00:00:00.000 2026\nbase hex  timestamps absolute\n"), "{text}");
        assert!(text.contains("\n   0.000000 1  80              Rx   d 2 E9 10\n"), "{text}");
        assert!(text.contains("\n   0.001500 1  100             Rx   d 0 \n"), "{text}");
        assert!(text.ends_with("End TriggerBlock\n"));
    }

    #[test]
    fn blf_objects_fill_containers_of_at_most_128_kib() {
        let frames: Vec<LogFrame> = (0..10_000).map(|k| frame(k as f64 * 1e-3, 0x80, &[k as u8; 8])).collect();
        let mut out = Vec::new();
        write_blf(&mut out, &frames).expect("write");
        assert_eq!(&out[..4], b"LOGG");
        assert_eq!(u64::from_le_bytes(out[16..24].try_into().expect("8 bytes")), out.len() as u64);
        assert_eq!(u32::from_le_bytes(out[32..36].try_into().expect("4 bytes")), 10_000);
        // 48-byte objects, 10 000 of them: 480 000 bytes in four containers.
        let containers = out.windows(4).filter(|w| *w == b"LOBJ").count() - 10_000;
        assert_eq!(containers, 4);
    }
}
