//! A passive view of a live bus, decoded with a DBC: per message its rate, its last values with
//! units, and, for the messages of our own message set, the E2E supervision's verdicts.
//!
//! Sans-IO like the supervisor it uses: frames and their receive times go in ([`Monitor::on_frame`]),
//! a table comes out, as text for a terminal ([`Monitor::render`]) or JSON for the live page
//! ([`Monitor::table`]). `hilbench monitor` feeds it from SocketCAN or from a log replayed on
//! the virtual bus. The rate is the frames of the last second (the window slides with the frames'
//! own timestamps, so a replay at any speed shows the recorded rates).

use std::collections::{BTreeMap, VecDeque};

use dbc::messages::MESSAGES;
use dbc::runtime::{DecodeError, Decoder};
use firmware_link::frame::{Id, raw_id};
use firmware_link::supervision::{ErrorCounters, Supervisor, SupervisorConfig, Verdict};
use serde_json::{Value, json};

const RATE_WINDOW_US: u64 = 1_000_000;

/// One signal's last value.
#[derive(Clone, Debug, PartialEq)]
pub struct SignalValue {
    /// Name in the DBC.
    pub name: String,
    /// Physical value.
    pub value: f64,
    /// Unit.
    pub unit: String,
    /// Value-table label.
    pub label: Option<String>,
}

/// One message's row.
#[derive(Clone, Debug, Default)]
pub struct Row {
    /// Name in the DBC (None: the DBC does not have this id).
    pub name: Option<String>,
    /// Frames seen.
    pub count: u64,
    recent_us: VecDeque<u64>,
    /// Last decoded values.
    pub signals: Vec<SignalValue>,
    /// Why the last frame could not be decoded.
    pub error: Option<String>,
    /// E2E counts (only for messages of our message set).
    pub e2e: Option<ErrorCounters>,
}

impl Row {
    /// Frames in the last second before the newest, Hz.
    pub fn rate_hz(&self) -> f64 {
        self.recent_us.len() as f64 * 1e6 / RATE_WINDOW_US as f64
    }

    /// The E2E column: `ok`, the classes that failed, or `-` when not protected here.
    pub fn e2e_text(&self) -> String {
        let Some(c) = self.e2e else { return "-".into() };
        let mut bad = Vec::new();
        for (n, what) in [
            (c.lost_frames, "lost"),
            (c.repeated, "repeated"),
            (c.wrong_sequence, "wrong sequence"),
            (c.wrong_crc, "wrong crc"),
            (c.invalid_counter, "invalid counter"),
            (c.wrong_length, "wrong length"),
        ] {
            if n > 0 {
                bad.push(format!("{n} {what}"));
            }
        }
        if bad.is_empty() { format!("ok {}", c.ok + c.ok_some_lost) } else { bad.join(", ") }
    }

    fn e2e_ok(&self) -> bool {
        self.e2e.is_none_or(|c| c.errors() + c.lost_frames == 0)
    }
}

/// The monitor's state.
pub struct Monitor {
    decoder: Decoder,
    e2e: Option<Supervisor>,
    rows: BTreeMap<Id, Row>,
    frames: u64,
    undecodable: u64,
    first_us: Option<u64>,
    last_us: u64,
}

impl Monitor {
    /// A monitor decoding with `decoder`. E2E is checked for the messages of our message set
    /// that the DBC has under the same id and name (a foreign DBC gets no E2E column).
    pub fn new(decoder: Decoder) -> Self {
        let ours: Vec<_> = MESSAGES
            .iter()
            .copied()
            .filter(|m| decoder.message(m.id).is_some_and(|d| d.name == m.name && d.e2e))
            .collect();
        let e2e = (!ours.is_empty()).then(|| Supervisor::new(&ours, SupervisorConfig::default()));
        Self { decoder, e2e, rows: BTreeMap::new(), frames: 0, undecodable: 0, first_us: None, last_us: 0 }
    }

    /// One frame received at `time_us`.
    pub fn on_frame(&mut self, time_us: u64, id: Id, data: &[u8]) {
        self.frames += 1;
        self.first_us.get_or_insert(time_us);
        self.last_us = self.last_us.max(time_us);
        let row = self.rows.entry(id).or_default();
        row.count += 1;
        row.recent_us.push_back(time_us);
        while row.recent_us.front().is_some_and(|&t| t + RATE_WINDOW_US <= time_us) {
            row.recent_us.pop_front();
        }
        if let Some(sup) = self.e2e.as_mut()
            && sup.on_frame(time_us, id, data) != Verdict::UnknownId
        {
            row.e2e = Some(sup.counters(id));
        }
        match self.decoder.decode(id, data) {
            Ok(d) => {
                row.name = Some(d.message.name.clone());
                row.error = None;
                row.signals = d
                    .signals
                    .iter()
                    .map(|s| SignalValue {
                        name: s.name.to_string(),
                        value: s.value,
                        unit: d
                            .message
                            .signals
                            .iter()
                            .find(|m| m.name == s.name)
                            .map(|m| m.unit.clone())
                            .unwrap_or_default(),
                        label: s.label.map(str::to_string),
                    })
                    .collect();
            }
            Err(e) => {
                self.undecodable += 1;
                row.name = self.decoder.message(id).map(|m| m.name.clone());
                row.error = Some(match e {
                    DecodeError::UnknownId { .. } => "not in the DBC".into(),
                    e => e.to_string(),
                });
            }
        }
    }

    /// Rows by id.
    pub fn rows(&self) -> impl Iterator<Item = (&Id, &Row)> {
        self.rows.iter()
    }

    /// Frames seen, and frames the DBC could not decode.
    pub fn frames(&self) -> (u64, u64) {
        (self.frames, self.undecodable)
    }

    fn elapsed_s(&self) -> f64 {
        self.first_us.map_or(0.0, |f| (self.last_us - f) as f64 * 1e-6)
    }

    /// The table as JSON (the live page's monitor view).
    pub fn table(&self) -> Value {
        let messages: Vec<Value> = self
            .rows
            .iter()
            .map(|(&id, r)| {
                json!({
                    "id": id_text(id),
                    "name": r.name,
                    "count": r.count,
                    "rate_hz": r.rate_hz(),
                    "e2e": r.e2e_text(),
                    "e2e_ok": r.e2e_ok(),
                    "error": r.error,
                    "signals": r.signals.iter().map(|s| json!({"name": s.name, "value": s.value, "unit": s.unit, "label": s.label})).collect::<Vec<_>>(),
                })
            })
            .collect();
        json!({"frames": self.frames, "undecodable": self.undecodable, "elapsed_s": self.elapsed_s(), "messages": messages})
    }

    /// The table as text, one message per block, like `cantools monitor`.
    pub fn render(&self) -> String {
        let mut out = format!(
            "{} frames in {:.1} s, {} not decodable with the DBC\n{:<10} {:<16} {:>8} {:>9}  E2E\n",
            self.frames,
            self.elapsed_s(),
            self.undecodable,
            "ID",
            "MESSAGE",
            "COUNT",
            "RATE Hz"
        );
        for (&id, r) in &self.rows {
            out.push_str(&format!(
                "{:<10} {:<16} {:>8} {:>9.1}  {}\n",
                id_text(id),
                r.name.as_deref().unwrap_or("?"),
                r.count,
                r.rate_hz(),
                r.e2e_text()
            ));
            if let Some(e) = &r.error {
                out.push_str(&format!("    ({e})\n"));
            }
            for s in &r.signals {
                let unit = if s.unit.is_empty() || s.unit == "-" { String::new() } else { format!(" {}", s.unit) };
                match &s.label {
                    Some(l) => out.push_str(&format!("    {} = {l}\n", s.name)),
                    None => out.push_str(&format!("    {} = {}{unit}\n", s.name, number(s.value))),
                }
            }
        }
        out
    }
}

fn id_text(id: Id) -> String {
    match id {
        Id::Extended(_) => format!("0x{:08X}", raw_id(id)),
        Id::Standard(_) => format!("0x{:03X}", raw_id(id)),
    }
}

/// Integers as integers, others with up to 4 decimals.
fn number(v: f64) -> String {
    if v.fract() == 0.0 && v.abs() < 1e15 {
        format!("{v:.0}")
    } else {
        let s = format!("{v:.4}");
        s.trim_end_matches('0').to_string()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use dbc::messages::PlantFast;

    fn plant_fast(counter: u8) -> [u8; 8] {
        let mut m = PlantFast::new();
        m.set_hall_sector_raw(3).expect("hall");
        m.protect(counter);
        *m.bytes()
    }

    #[test]
    fn rates_values_and_e2e_per_message() {
        let mut mon = Monitor::new(Decoder::regen());
        for k in 0..3000u64 {
            mon.on_frame(k * 1000, PlantFast::ID, &plant_fast((k % 15) as u8));
        }
        let mut bad = plant_fast(0);
        bad[7] ^= 0xFF;
        mon.on_frame(3_000_000, PlantFast::ID, &bad);
        mon.on_frame(3_000_000, firmware_link::frame::standard(0x7AB), &[1, 2]);
        let rows: Vec<_> = mon.rows().collect();
        assert_eq!(rows.len(), 2);
        let (_, pf) = rows[0];
        assert_eq!(pf.name.as_deref(), Some("PlantFast"));
        assert_eq!(pf.count, 3001);
        assert!((pf.rate_hz() - 1000.0).abs() <= 2.0, "{}", pf.rate_hz());
        assert!(pf.e2e_text().contains("1 wrong crc"), "{}", pf.e2e_text());
        assert!(pf.signals.iter().any(|s| s.name == "HallSector" && s.value == 3.0), "{:?}", pf.signals);
        let (_, unknown) = rows[1];
        assert_eq!(unknown.error.as_deref(), Some("not in the DBC"));
        assert_eq!(unknown.e2e_text(), "-");
        assert_eq!(mon.frames(), (3002, 1));
        let text = mon.render();
        assert!(text.contains("0x7AB"), "{text}");
        assert_eq!(mon.table()["messages"].as_array().map(Vec::len), Some(2));
    }
}
