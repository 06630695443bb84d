//! The people's half of the evidence: plots (SVG, inline in the report and as files) and the
//! self-contained `report.html`.

use std::fmt::Write as _;

use crate::expect::fmt_value;
use crate::plot::{Series, line_chart};
use crate::record::{Column, SignalTable};
use crate::run::RunResult;
use crate::scenario::Scenario;

use super::{Summary, xml};

/// The plots, by file stem.
pub fn plots(table: &SignalTable) -> Vec<(&'static str, String)> {
    let col = |c: Column| table.col(c);
    let t = col(Column::TS);
    // Braking forces while the car moves: at standstill the brake hold would dominate the axis.
    let moving: Vec<bool> = col(Column::SpeedKph).iter().map(|v| *v > 0.1).collect();
    let while_moving =
        |c: Column| -> Vec<f64> { col(c).iter().zip(&moving).map(|(v, m)| if *m { *v } else { f64::NAN }).collect() };
    // A safe state at start-up (the plant before the first valid commands, the controller before
    // its inputs arrive) is no fault: as in the metrics, only what follows the first row out of it
    // counts.
    let after_start_up = |c: Column| col(c).iter().skip_while(|v| **v != 0.0).any(|v| *v != 0.0);
    let any_fault = col(Column::FaultActive).iter().any(|v| *v != 0.0)
        || after_start_up(Column::PlantSafeState)
        || after_start_up(Column::ControllerSafeState);
    vec![
        (
            "speed",
            line_chart(
                "Vehicle speed",
                "km/h",
                &t,
                // The reference first, so the measured speed is drawn over it.
                &[
                    Series { label: "reference", y: col(Column::RefSpeedKph), color: "#999" },
                    Series { label: "speed", y: col(Column::SpeedKph), color: "#1f77b4" },
                ],
            ),
        ),
        (
            "braking_force",
            line_chart(
                "Braking force by source, while moving",
                "N",
                &t,
                &[
                    Series { label: "demand", y: while_moving(Column::DemandForceN), color: "#000" },
                    Series { label: "regen", y: while_moving(Column::RegenForceN), color: "#2ca02c" },
                    Series { label: "friction front", y: while_moving(Column::FrictionForceFrontN), color: "#d62728" },
                    Series { label: "friction rear", y: while_moving(Column::FrictionForceRearN), color: "#ff7f0e" },
                ],
            ),
        ),
        (
            "soc",
            line_chart(
                "Battery SOC",
                "state of charge",
                &t,
                &[Series { label: "SOC", y: col(Column::Soc), color: "#9467bd" }],
            ),
        ),
        (
            "current",
            line_chart(
                "Currents",
                "A",
                &t,
                &[
                    Series { label: "pack", y: col(Column::PackCurrentA), color: "#8c564b" },
                    Series { label: "armature", y: col(Column::ArmatureCurrentA), color: "#e377c2" },
                    Series {
                        label: "regen command",
                        y: col(Column::RegenCurrentCmdA).iter().map(|x| -x).collect(),
                        color: "#17becf",
                    },
                    Series {
                        label: "−max charge",
                        y: col(Column::MaxChargeCurrentA).iter().map(|x| -x).collect(),
                        color: "#bcbd22",
                    },
                ],
            ),
        ),
        (
            "duty",
            line_chart(
                "Boost duty",
                "duty cycle",
                &t,
                &[Series { label: "duty", y: col(Column::BoostDuty), color: "#7f7f7f" }],
            ),
        ),
        (
            "slip",
            line_chart(
                "Wheel slip",
                "slip ratio",
                &t,
                &[
                    Series { label: "front", y: col(Column::FrontSlip), color: "#d62728" },
                    Series { label: "rear", y: col(Column::RearSlip), color: "#1f77b4" },
                ],
            ),
        ),
        (
            "adhesion",
            line_chart(
                "Road adhesion",
                "peak μ",
                &t,
                &[Series { label: "surface μ", y: col(Column::SurfaceMu), color: "#555" }],
            ),
        ),
        (
            "faults",
            if !any_fault {
                crate::plot::empty_chart(
                    "Fault timeline",
                    "No fault injected, and neither the plant nor the controller entered its safe state.",
                )
            } else {
                line_chart(
                    "Fault timeline",
                    "on / off",
                    &t,
                    &[
                        Series { label: "fault injected", y: col(Column::FaultActive), color: "#d62728" },
                        Series {
                            label: "plant safe state",
                            y: col(Column::PlantSafeState).iter().map(|x| x * 0.8).collect(),
                            color: "#ff7f0e",
                        },
                        Series {
                            label: "ctrl safe (×0.6)",
                            y: col(Column::ControllerSafeState).iter().map(|s| s * 0.6).collect(),
                            color: "#1f77b4",
                        },
                    ],
                )
            },
        ),
    ]
}

/// The self-contained HTML page.
pub fn report_html(scn: &Scenario, summary: &Summary, r: &RunResult, plots: &[(&str, String)]) -> String {
    let mut s = String::new();
    let verdict = match summary.verdict {
        "pass" => "<b style=\"color:#2a2\">PASSED</b>".to_string(),
        "fail" => "<b style=\"color:#c22\">FAILED</b>".to_string(),
        v => format!("<b style=\"color:#c22\">NO VERDICT ({})</b>", xml(v)),
    };
    let _ = write!(
        s,
        "<!doctype html><html><head><meta charset=\"utf-8\"><title>{0}</title><style>body{{font-family:sans-serif;max-width:1000px;margin:2em auto;}}table{{border-collapse:collapse}}td,th{{border:1px solid #ccc;padding:3px 8px;text-align:left}}</style></head><body><h1>{0}</h1><p>{1}</p><p id=\"verdict\">{verdict} · seed {2} · {3} · {4}</p>",
        xml(&scn.name),
        xml(&scn.description),
        summary.seed,
        xml(&r.port),
        xml(&summary.mode),
    );
    if let Some(a) = &summary.reason {
        let _ = write!(s, "<p style=\"color:#c22\">Run did not complete ({}): {}</p>", xml(&summary.status), xml(a));
    }
    s.push_str(
        "<h2>Verdicts</h2><table><tr><th>expectation</th><th>from</th><th>result</th><th>measured</th><th>detail</th></tr>",
    );
    for o in &r.outcomes {
        let _ = write!(
            s,
            "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
            xml(&o.name),
            serde_json::to_value(o.source).ok().and_then(|v| v.as_str().map(str::to_string)).unwrap_or_default(),
            if o.pass { "pass" } else { "<b>FAIL</b>" },
            o.measured.map_or("—".into(), fmt_value),
            xml(&o.detail)
        );
    }
    s.push_str("</table><h2>Metrics</h2><table><tr><th>metric</th><th>value</th><th>unit</th></tr>");
    for (m, v) in r.metrics.iter() {
        let _ = write!(
            s,
            "<tr><td title=\"{}\">{}</td><td>{}</td><td>{}</td></tr>",
            xml(m.doc()),
            xml(m.name()),
            v.map_or("—".into(), fmt_value),
            xml(m.unit())
        );
    }
    s.push_str("</table><h2>Link counters</h2><table>");
    let link = serde_json::to_value(&r.link).unwrap_or_default();
    flatten_rows(&mut s, "", &link);
    // What the bus did and who was on it: the same objects as summary.json's.
    s.push_str("</table><h2>Bus health</h2><table>");
    match &summary.bus_health {
        Some(b) => flatten_rows(&mut s, "", &serde_json::to_value(b).unwrap_or_default()),
        None => s.push_str("<tr><td>not recorded (the run did not complete)</td></tr>"),
    }
    s.push_str("</table><h2>Session</h2><table>");
    match &summary.session {
        Some(x) => flatten_rows(&mut s, "", &serde_json::to_value(x).unwrap_or_default()),
        None => s.push_str("<tr><td>none: the builtin controller runs in process, without the handshake</td></tr>"),
    }
    s.push_str("</table><h2>Timing</h2><table>");
    let timing = serde_json::to_value(&r.timing).unwrap_or_default();
    flatten_rows(&mut s, "", &timing);
    s.push_str("</table><h2>Plots</h2>");
    for (_, svg) in plots {
        s.push_str(svg);
        s.push_str("<br>");
    }
    s.push_str("</body></html>\n");
    s
}

fn flatten_rows(s: &mut String, prefix: &str, v: &serde_json::Value) {
    match v {
        serde_json::Value::Object(m) => {
            for (k, v) in m {
                let key = if prefix.is_empty() { k.clone() } else { format!("{prefix}.{k}") };
                flatten_rows(s, &key, v);
            }
        }
        serde_json::Value::Null => {
            let _ = write!(s, "<tr><td>{}</td><td>—</td></tr>", xml(prefix));
        }
        other => {
            let text = match other {
                serde_json::Value::Number(n) => n.as_f64().map_or_else(|| n.to_string(), fmt_value),
                serde_json::Value::String(t) => t.clone(),
                o => o.to_string(),
            };
            let _ = write!(s, "<tr><td>{}</td><td>{}</td></tr>", xml(prefix), xml(&text));
        }
    }
}
