//! What the kernel says of a SocketCAN interface before a run uses it.
//!
//! Why: a down interface binds a CAN socket without complaint and fails only at the first send
//! (ENETDOWN), so the bench refuses it up front with the command that brings it up. And a real
//! bus whose bit rate or sample point differs from the board's does not fail to start: it shows as
//! intermittent error frames later. So the start line says what the interface is set to.
//!
//! Up or down and the queue length come from sysfs (`/sys/class/net/IFACE/flags`,
//! `tx_queue_len`), which every Linux has. The CAN settings (bit rate, sample point, SJW, the
//! controller's state) come from `ip -details -json link show dev IFACE` (iproute2) when it is
//! installed; a virtual interface (vcan) has none.

use std::path::Path;

/// An interface's state and, where the kernel reports them, its CAN settings.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct InterfaceInfo {
    /// The interface's name.
    pub name: String,
    /// Administratively up (IFF_UP).
    pub up: bool,
    /// Transmit queue length, frames.
    pub txqueuelen: Option<u64>,
    /// iproute2's link kind (`can`, `vcan`, `slcan` …).
    pub kind: Option<String>,
    /// Nominal bit rate, bit/s.
    pub bitrate_bps: Option<u64>,
    /// Sample point, as a fraction of the bit.
    pub sample_point: Option<f64>,
    /// Resynchronisation jump width, time quanta.
    pub sjw_tq: Option<u64>,
    /// The CAN controller's state (`ERROR-ACTIVE`, `ERROR-PASSIVE`, `BUS-OFF`, …).
    pub can_state: Option<String>,
}

impl InterfaceInfo {
    /// Reads what sysfs and iproute2 say of `iface`; `None` if sysfs does not know it (the socket's
    /// own open then reports the missing interface).
    pub fn read(iface: &str) -> Option<Self> {
        let dir = Path::new("/sys/class/net").join(iface);
        let flags = std::fs::read_to_string(dir.join("flags")).ok()?;
        let flags = u64::from_str_radix(flags.trim().trim_start_matches("0x"), 16).ok()?;
        let mut info = Self {
            name: iface.to_string(),
            up: flags & 0x1 != 0,
            txqueuelen: std::fs::read_to_string(dir.join("tx_queue_len")).ok().and_then(|t| t.trim().parse().ok()),
            ..Self::default()
        };
        if let Ok(out) =
            std::process::Command::new("ip").args(["-details", "-json", "link", "show", "dev", iface]).output()
            && out.status.success()
        {
            info.merge_ip_json(&String::from_utf8_lossy(&out.stdout));
        }
        Some(info)
    }

    /// Takes the CAN settings from `ip -details -json link show` output (anything it cannot read
    /// is left unknown).
    pub fn merge_ip_json(&mut self, text: &str) {
        let Ok(v) = serde_json::from_str::<serde_json::Value>(text) else { return };
        let Some(link) = v.as_array().and_then(|a| a.first()) else { return };
        let info = &link["linkinfo"];
        self.kind = info["info_kind"].as_str().map(str::to_string).or(self.kind.take());
        let data = &info["info_data"];
        let bt = &data["bittiming"];
        self.bitrate_bps = bt["bitrate"].as_u64().or(self.bitrate_bps);
        // iproute2 prints the sample point as a string ("0.750").
        self.sample_point = bt["sample_point"]
            .as_f64()
            .or_else(|| bt["sample_point"].as_str().and_then(|s| s.parse().ok()))
            .or(self.sample_point);
        self.sjw_tq = bt["sjw"].as_u64().or(self.sjw_tq);
        self.can_state = data["state"].as_str().map(str::to_string).or(self.can_state.take());
        if let Some(q) = link["txqlen"].as_u64() {
            self.txqueuelen = Some(q);
        }
    }

    /// One line for the start of a run.
    pub fn summary(&self) -> String {
        let mut parts = vec![if self.up { "up".to_string() } else { "DOWN".to_string() }];
        parts.extend(self.kind.clone());
        match self.bitrate_bps {
            Some(b) => parts.push(format!("{b} bit/s")),
            None if self.kind.as_deref() == Some("can") => parts.push("bit rate not reported".into()),
            None => {}
        }
        parts.extend(self.sample_point.map(|s| format!("sample point {s:.3}")));
        parts.extend(self.sjw_tq.map(|s| format!("sjw {s}")));
        parts.extend(self.can_state.clone());
        parts.extend(self.txqueuelen.map(|q| format!("txqueuelen {q}")));
        format!("{}: {}", self.name, parts.join(", "))
    }

    /// The refusal for a down interface, with the commands that bring it up.
    pub fn down_message(&self) -> String {
        let n = &self.name;
        format!(
            "{n} is down: a CAN socket binds to it but cannot send. Bring it up first: a real adapter with \
             `sudo ip link set {n} up type can bitrate 1000000 sample-point 0.75 sjw 4` (match the board, \
             docs/real-bus.md), a vcan with `sudo ip link set {n} up`"
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// iproute2 6.1's `ip -details -json link show dev can0` for a gs_usb adapter, cut to the
    /// fields read (the format is iproute2's print_can_opt).
    const CAN0: &str = r#"[{"ifindex":5,"ifname":"can0","flags":["NOARP","UP","LOWER_UP","ECHO"],"mtu":16,"qdisc":"pfifo_fast","operstate":"UP","txqlen":1000,"link_type":"can","linkinfo":{"info_kind":"can","info_data":{"ctrlmode":["ONE-SHOT"],"state":"ERROR-ACTIVE","berr_counter":{"tx":0,"rx":0},"restart_ms":0,"bittiming":{"bitrate":1000000,"sample_point":"0.750","tq":20,"prop_seg":18,"phase_seg1":18,"phase_seg2":13,"sjw":1,"brp":1}}}}]"#;

    #[test]
    fn the_can_settings_come_from_ips_json_and_go_on_one_line() {
        let mut i = InterfaceInfo { name: "can0".into(), up: true, txqueuelen: Some(10), ..Default::default() };
        i.merge_ip_json(CAN0);
        assert_eq!(i.bitrate_bps, Some(1_000_000));
        assert_eq!(i.sample_point, Some(0.75));
        assert_eq!((i.sjw_tq, i.can_state.as_deref(), i.txqueuelen), (Some(1), Some("ERROR-ACTIVE"), Some(1000)));
        assert_eq!(
            i.summary(),
            "can0: up, can, 1000000 bit/s, sample point 0.750, sjw 1, ERROR-ACTIVE, txqueuelen 1000"
        );
    }

    #[test]
    fn a_vcan_has_no_bit_timing_and_bad_json_leaves_what_sysfs_said() {
        let mut i = InterfaceInfo { name: "vcan0".into(), up: false, txqueuelen: Some(1000), ..Default::default() };
        i.merge_ip_json(r#"[{"ifname":"vcan0","txqlen":1000,"linkinfo":{"info_kind":"vcan"}}]"#);
        assert_eq!(i.summary(), "vcan0: DOWN, vcan, txqueuelen 1000");
        let before = i.clone();
        i.merge_ip_json("not json {");
        i.merge_ip_json("[]");
        assert_eq!(i, before);
        assert!(i.down_message().contains("sudo ip link set vcan0 up"), "{}", i.down_message());
    }

    #[test]
    fn the_loopback_interface_reads_as_up_where_sysfs_has_it() {
        // Every Linux has lo; a machine without sysfs (a sandbox) gives None, never an error.
        if let Some(i) = InterfaceInfo::read("lo") {
            assert!(i.up, "{i:?}");
        }
        assert_eq!(InterfaceInfo::read("no-such-interface-x"), None);
    }
}
