//! The fit report: `fit.json` (every estimate with its interval, the residuals, the held-out
//! errors) and `fit.html` (the same as tables, with measured-against-modelled plots). The HTML is
//! one self-contained file with inline SVG, like the run report.

use std::fmt::Write as _;

use super::{FitReport, Trace};
use bench::plot::{Series, esc, line_chart};

/// The JSON report.
pub fn json(r: &FitReport) -> String {
    serde_json::to_string_pretty(r).unwrap_or_else(|e| format!("{{\"error\": \"{e}\"}}"))
}

/// A trace as a chart; gaps in time (more than ten times the median spacing) are drawn as gaps.
fn chart(t: &Trace) -> String {
    let mut dts: Vec<f64> = t.time_s.windows(2).map(|w| w[1] - w[0]).collect();
    dts.sort_by(f64::total_cmp);
    let median = dts.get(dts.len() / 2).copied().unwrap_or(1.0);
    let (mut x, mut meas, mut fit, mut prior) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for k in 0..t.time_s.len() {
        if k > 0 && t.time_s[k] - t.time_s[k - 1] > 10.0 * median {
            x.push(t.time_s[k - 1]);
            meas.push(f64::NAN);
            fit.push(f64::NAN);
            prior.push(f64::NAN);
        }
        x.push(t.time_s[k]);
        meas.push(t.measured[k]);
        fit.push(t.fitted[k]);
        prior.push(t.prior.as_ref().map_or(f64::NAN, |p| p[k]));
    }
    // Drawn in this order, so the measured trace stays visible on top of a fit that matches it.
    let mut series = Vec::new();
    if t.prior.is_some() {
        series.push(Series { label: "prior", y: prior, color: "#1f77b4" });
    }
    series.push(Series { label: "fitted", y: fit, color: "#d62728" });
    series.push(Series { label: "measured", y: meas, color: "#222" });
    line_chart(&t.title, &t.unit, &x, &series)
}

fn num(v: f64) -> String {
    if v == 0.0 {
        "0".into()
    } else if v.abs() >= 1e-2 && v.abs() < 1e5 {
        format!("{v:.5}")
    } else {
        format!("{v:.4e}")
    }
}

/// The HTML report.
pub fn html(r: &FitReport) -> String {
    let mut s = String::new();
    let _ = write!(
        s,
        "<!doctype html><html lang=\"en\"><head><meta charset=\"utf-8\"><title>hilbench fit: {}</title>\
         <style>body{{font-family:sans-serif;max-width:1000px;margin:2em auto;color:#222}}\
         table{{border-collapse:collapse;margin:.5em 0}}td,th{{border:1px solid #ccc;padding:2px 8px;text-align:right}}\
         td:first-child,th:first-child{{text-align:left}}.note{{color:#555}}</style></head><body>\
         <h1>Plant fit</h1><p>Data: <code>{}</code>, {} rows; fitted on the first {} rows, the rest held out.</p>",
        esc(&r.origin),
        esc(&r.origin),
        r.rows,
        r.fit_rows
    );
    for m in &r.models {
        let _ = write!(
            s,
            "<h2>{}</h2><p>{} rows, residual RMS {} {}, condition number {:.3e}.</p>\
             <table><tr><th>parameter</th><th>estimate</th><th>± 95 %</th><th>prior</th><th>change</th><th>unit</th><th>written</th></tr>",
            esc(&m.model),
            m.rows,
            num(m.residual_rms),
            esc(&m.residual_unit),
            m.condition
        );
        for e in &m.estimates {
            let change =
                if e.prior != 0.0 { format!("{:+.2} %", (e.value / e.prior - 1.0) * 100.0) } else { "–".into() };
            let _ = write!(
                s,
                "<tr><td><code>{}</code></td><td>{}</td><td>{}</td><td>{}</td><td>{change}</td><td>{}</td><td>{}</td></tr>",
                esc(&e.name),
                num(e.value),
                num(e.ci95),
                num(e.prior),
                esc(&e.unit),
                if e.written { "yes" } else { "no" }
            );
        }
        s.push_str("</table>");
        for n in &m.notes {
            let _ = write!(s, "<p class=\"note\">{}</p>", esc(n));
        }
        for t in &m.traces {
            s.push_str(&chart(t));
        }
    }
    for k in &r.skipped {
        let _ = write!(s, "<p class=\"note\">Skipped: {}</p>", esc(k));
    }
    s.push_str("<h2>Held-out re-simulation</h2>");
    match (&r.validation, &r.validation_skipped) {
        (Some(v), _) => {
            let _ = write!(
                s,
                "<p>The logged commands from {:.1} s to {:.1} s drive each plant open-loop from the logged state.</p>\
                 <table><tr><th>RMS error</th><th>fitted</th><th>prior</th></tr>\
                 <tr><td>speed (km/h)</td><td>{:.3}</td><td>{:.3}</td></tr>\
                 <tr><td>pack current (A)</td><td>{:.3}</td><td>{:.3}</td></tr></table>",
                v.from_s,
                v.to_s,
                v.speed_rms_kph,
                v.speed_rms_kph_prior,
                v.pack_current_rms_a,
                v.pack_current_rms_a_prior
            );
            for t in &v.traces {
                s.push_str(&chart(t));
            }
        }
        (None, Some(why)) => {
            let _ = write!(s, "<p class=\"note\">Not done: {}</p>", esc(why));
        }
        (None, None) => {}
    }
    s.push_str("</body></html>\n");
    s
}
