//! The evidence a run leaves in its output directory, for people and for CI.
//!
//! `summary.json` (scenario, seed, versions, verdicts with measured values, metrics, link counters,
//! timing), `frames.log` (candump -L, replayable with canplayer, decodable with cantools),
//! `signals.csv`, `junit.xml` (one test case per expectation), `report.html` (self-contained, with
//! the plots inline) and the plots as SVG files.

use std::fmt::Write as _;
use std::path::Path;

use serde_json::json;

use crate::BenchError;
use crate::plot::{Series, line_chart};
use crate::run::{COLUMNS, RunResult};
use crate::scenario::Scenario;

fn col(r: &RunResult, name: &str) -> Vec<f64> {
    let n = COLUMNS.len();
    let i = COLUMNS.iter().position(|c| *c == name).unwrap_or(0);
    r.signals.chunks_exact(n).map(|row| row[i]).collect()
}

fn xml(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

/// The summary as JSON.
pub fn summary(scn: &Scenario, seed: u64, mode: &str, r: &RunResult) -> serde_json::Value {
    let mut metrics = serde_json::Map::new();
    for (k, v) in &r.metrics {
        // Nested keys (energy.regen_j) become nested objects.
        let mut parts = k.split('.').peekable();
        let mut obj = &mut metrics;
        while let Some(p) = parts.next() {
            if parts.peek().is_none() {
                obj.insert(p.to_string(), v.map_or(serde_json::Value::Null, |x| json!(x)));
            } else {
                obj = obj.entry(p.to_string()).or_insert_with(|| json!({})).as_object_mut().expect("object");
            }
        }
    }
    let mut out = serde_json::Map::new();
    out.insert("scenario".into(), json!({"name": scn.name, "file": scn.file, "description": scn.description}));
    out.insert("seed".into(), json!(seed));
    out.insert("mode".into(), json!(mode));
    out.insert("link".into(), json!(r.port));
    out.insert(
        "versions".into(),
        json!({
            "bench": env!("CARGO_PKG_VERSION"),
            "message_set": format!("{}.{}", regen_dbc::messages::MESSAGE_SET_VERSION.0, regen_dbc::messages::MESSAGE_SET_VERSION.1),
            "dbc_fnv1a64": format!("{:016x}", regen_dbc::messages::DBC_FNV1A64),
        }),
    );
    out.insert("passed".into(), json!(r.passed()));
    out.insert("aborted".into(), r.aborted.as_ref().map_or(serde_json::Value::Null, |a| json!(a)));
    out.insert("expectations".into(), json!(r.outcomes));
    for (k, v) in metrics {
        out.insert(k, v);
    }
    out.insert("link_counters".into(), json!(r.link));
    out.insert("faults_injected".into(), json!(r.fault_counts));
    out.insert("timing".into(), json!(r.timing));
    serde_json::Value::Object(out)
}

/// JUnit XML: one test case per expectation, plus one for the run completing.
pub fn junit(scn: &Scenario, r: &RunResult) -> String {
    let mut s = String::from("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
    let failures = r.outcomes.iter().filter(|o| !o.pass).count() + usize::from(r.aborted.is_some());
    let _ = writeln!(
        s,
        "<testsuite name=\"{}\" tests=\"{}\" failures=\"{failures}\" time=\"{:.3}\">",
        xml(&scn.name),
        r.outcomes.len() + 1,
        r.timing.wall_s
    );
    let _ = write!(s, "  <testcase classname=\"{}\" name=\"run completes\">", xml(&scn.name));
    if let Some(a) = &r.aborted {
        let _ = write!(s, "<failure message=\"{}\"/>", xml(a));
    }
    s.push_str("</testcase>\n");
    for o in &r.outcomes {
        let _ = write!(s, "  <testcase classname=\"{}\" name=\"{}\">", xml(&scn.name), xml(&o.name));
        if !o.pass {
            let _ = write!(s, "<failure message=\"{}\"/>", xml(&o.detail));
        }
        s.push_str("</testcase>\n");
    }
    s.push_str("</testsuite>\n");
    s
}

/// The signals table as CSV.
pub fn signals_csv(r: &RunResult) -> String {
    let mut s = COLUMNS.join(",");
    s.push('\n');
    for row in r.signals.chunks_exact(COLUMNS.len()) {
        for (i, v) in row.iter().enumerate() {
            if i > 0 {
                s.push(',');
            }
            let _ = write!(s, "{v}");
        }
        s.push('\n');
    }
    s
}

/// The plots, by file stem.
pub fn plots(r: &RunResult) -> Vec<(&'static str, String)> {
    let t = col(r, "t_s");
    let mut out = Vec::new();
    out.push((
        "speed",
        line_chart(
            "Vehicle speed",
            "km/h",
            &t,
            &[
                Series { label: "speed", y: col(r, "speed_kph"), color: "#1f77b4" },
                Series { label: "reference", y: col(r, "ref_speed_kph"), color: "#999" },
            ],
        ),
    ));
    out.push((
        "braking_force",
        line_chart(
            "Braking force by source",
            "N",
            &t,
            &[
                Series { label: "demand", y: col(r, "demand_force_n"), color: "#000" },
                Series { label: "regen", y: col(r, "regen_force_n"), color: "#2ca02c" },
                Series { label: "friction front", y: col(r, "friction_force_front_n"), color: "#d62728" },
                Series { label: "friction rear", y: col(r, "friction_force_rear_n"), color: "#ff7f0e" },
            ],
        ),
    ));
    out.push((
        "soc",
        line_chart("Battery SOC", "-", &t, &[Series { label: "SOC", y: col(r, "soc"), color: "#9467bd" }]),
    ));
    out.push((
        "current",
        line_chart(
            "Currents",
            "A",
            &t,
            &[
                Series { label: "pack", y: col(r, "pack_current_a"), color: "#8c564b" },
                Series { label: "armature", y: col(r, "armature_current_a"), color: "#e377c2" },
                Series {
                    label: "regen command",
                    y: col(r, "regen_current_cmd_a").iter().map(|x| -x).collect(),
                    color: "#17becf",
                },
                Series {
                    label: "−max charge",
                    y: col(r, "max_charge_current_a").iter().map(|x| -x).collect(),
                    color: "#bcbd22",
                },
            ],
        ),
    ));
    out.push((
        "duty",
        line_chart("Boost duty", "-", &t, &[Series { label: "duty", y: col(r, "boost_duty"), color: "#7f7f7f" }]),
    ));
    out.push((
        "slip",
        line_chart(
            "Wheel slip",
            "-",
            &t,
            &[
                Series { label: "front", y: col(r, "front_slip"), color: "#d62728" },
                Series { label: "rear", y: col(r, "rear_slip"), color: "#1f77b4" },
                Series { label: "surface μ", y: col(r, "surface_mu"), color: "#aaa" },
            ],
        ),
    ));
    out.push((
        "faults",
        line_chart(
            "Fault timeline",
            "0/1",
            &t,
            &[
                Series { label: "fault injected", y: col(r, "fault_active"), color: "#d62728" },
                Series {
                    label: "plant safe state",
                    y: col(r, "plant_safe_state").iter().map(|x| x * 0.8).collect(),
                    color: "#ff7f0e",
                },
                Series {
                    label: "ctrl safe (×0.6)",
                    y: col(r, "controller_state").iter().map(|s| if *s == 5.0 { 0.6 } else { 0.0 }).collect(),
                    color: "#1f77b4",
                },
            ],
        ),
    ));
    out
}

/// The self-contained HTML page.
pub fn report_html(scn: &Scenario, summary: &serde_json::Value, r: &RunResult, plots: &[(&str, String)]) -> String {
    let mut s = String::new();
    let verdict = if r.passed() { "<b style=\"color:#2a2\">PASSED</b>" } else { "<b style=\"color:#c22\">FAILED</b>" };
    let _ = write!(
        s,
        "<!doctype html><html><head><meta charset=\"utf-8\"><title>{0}</title><style>body{{font-family:sans-serif;max-width:1000px;margin:2em auto;}}table{{border-collapse:collapse}}td,th{{border:1px solid #ccc;padding:3px 8px;text-align:left}}</style></head><body><h1>{0}</h1><p>{1}</p><p>{verdict} · seed {2} · {3}</p>",
        xml(&scn.name),
        xml(&scn.description),
        summary["seed"],
        xml(&r.port)
    );
    if let Some(a) = &r.aborted {
        let _ = write!(s, "<p style=\"color:#c22\">Run aborted: {}</p>", xml(a));
    }
    s.push_str(
        "<h2>Expectations</h2><table><tr><th>expectation</th><th>result</th><th>measured</th><th>detail</th></tr>",
    );
    for o in &r.outcomes {
        let _ = write!(
            s,
            "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
            xml(&o.name),
            if o.pass { "pass" } else { "<b>FAIL</b>" },
            o.measured.map_or("—".into(), |m| format!("{m:.6}")),
            xml(&o.detail)
        );
    }
    s.push_str("</table><h2>Metrics</h2><table>");
    for (k, v) in &r.metrics {
        let _ = write!(s, "<tr><td>{}</td><td>{}</td></tr>", xml(k), v.map_or("—".into(), |x| format!("{x:.6}")));
    }
    s.push_str("</table><h2>Link counters</h2><table>");
    for (k, v) in &r.link {
        let _ = write!(s, "<tr><td>{}</td><td>{v}</td></tr>", xml(k));
    }
    let _ = write!(
        s,
        "</table><h2>Timing</h2><pre>{}</pre><h2>Plots</h2>",
        xml(&serde_json::to_string_pretty(&summary["timing"]).unwrap_or_default())
    );
    for (_, svg) in plots {
        s.push_str(svg);
        s.push_str("<br>");
    }
    s.push_str("</body></html>\n");
    s
}

/// Writes every file into `dir`.
pub fn write_all(
    dir: &Path,
    scn: &Scenario,
    seed: u64,
    mode: &str,
    r: &RunResult,
) -> Result<serde_json::Value, BenchError> {
    let io = |what: &str, e: std::io::Error| BenchError::Output(format!("{}: {what}: {e}", dir.display()));
    std::fs::create_dir_all(dir).map_err(|e| io("create", e))?;
    let sum = summary(scn, seed, mode, r);
    let plots = plots(r);
    let files: Vec<(String, String)> = vec![
        ("summary.json".into(), serde_json::to_string_pretty(&sum).unwrap_or_default() + "\n"),
        ("frames.log".into(), r.frames_log.clone()),
        ("signals.csv".into(), signals_csv(r)),
        ("junit.xml".into(), junit(scn, r)),
        ("report.html".into(), report_html(scn, &sum, r, &plots)),
    ];
    for (name, text) in
        files.iter().map(|(n, t)| (n.clone(), t)).chain(plots.iter().map(|(n, svg)| (format!("{n}.svg"), svg)))
    {
        std::fs::write(dir.join(&name), text).map_err(|e| io(&name, e))?;
    }
    Ok(sum)
}
