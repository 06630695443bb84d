//! Minimal SVG line charts for the report: no dependency, no JavaScript, readable as files.

use std::fmt::Write as _;

/// One series.
pub struct Series<'a> {
    /// Legend label.
    pub label: &'a str,
    /// Values, one per x.
    pub y: Vec<f64>,
    /// CSS colour.
    pub color: &'a str,
}

fn nice_ticks(lo: f64, hi: f64, n: usize) -> Vec<f64> {
    let span = (hi - lo).max(1e-12);
    let raw = span / n as f64;
    let mag = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 5.0, 10.0].iter().map(|m| m * mag).find(|s| span / s <= n as f64).unwrap_or(mag * 10.0);
    let mut t = (lo / step).ceil() * step;
    let mut out = Vec::new();
    while t <= hi + 1e-9 * span {
        out.push(t);
        t += step;
    }
    out
}

/// Escapes text for SVG and HTML.
pub fn esc(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;")
}

/// A line chart over time, 720 × 260 px.
pub fn line_chart(title: &str, y_label: &str, x: &[f64], series: &[Series<'_>]) -> String {
    chart(title, "time (s)", y_label, x, series)
}

/// A line chart with any x axis.
pub fn chart(title: &str, x_label: &str, y_label: &str, x: &[f64], series: &[Series<'_>]) -> String {
    let (w, h, l, r, t, b) = (720.0, 260.0, 60.0, 150.0, 28.0, 36.0);
    let (pw, ph) = (w - l - r, h - t - b);
    let xs = (x.first().copied().unwrap_or(0.0), x.last().copied().unwrap_or(1.0));
    let finite = series.iter().flat_map(|s| s.y.iter().copied()).filter(|v| v.is_finite());
    let (mut lo, mut hi) = finite.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
    if !lo.is_finite() {
        (lo, hi) = (0.0, 1.0);
    }
    if hi - lo < 1e-9 {
        lo -= 0.5;
        hi += 0.5;
    }
    let pad = (hi - lo) * 0.05;
    let (lo, hi) = (lo - pad, hi + pad);
    let sx = |v: f64| l + (v - xs.0) / (xs.1 - xs.0).max(1e-12) * pw;
    let sy = |v: f64| t + ph - (v - lo) / (hi - lo) * ph;
    let mut s = String::new();
    let _ = write!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}" font-family="sans-serif" font-size="11">"#
    );
    let _ = write!(
        s,
        r##"<rect width="{w}" height="{h}" fill="#fff"/><text x="{l}" y="18" font-size="13" font-weight="bold">{}</text>"##,
        esc(title)
    );
    for ty in nice_ticks(lo, hi, 5) {
        let y = sy(ty);
        let _ = write!(
            s,
            r##"<line x1="{l}" x2="{}" y1="{y:.1}" y2="{y:.1}" stroke="#ddd"/><text x="{}" y="{:.1}" text-anchor="end">{}</text>"##,
            l + pw,
            l - 4.0,
            y + 4.0,
            trim(ty)
        );
    }
    for tx in nice_ticks(xs.0, xs.1, 8) {
        let xx = sx(tx);
        let _ = write!(
            s,
            r##"<line x1="{xx:.1}" x2="{xx:.1}" y1="{t}" y2="{}" stroke="#eee"/><text x="{xx:.1}" y="{}" text-anchor="middle">{}</text>"##,
            t + ph,
            t + ph + 14.0,
            trim(tx)
        );
    }
    let _ = write!(s, r##"<rect x="{l}" y="{t}" width="{pw}" height="{ph}" fill="none" stroke="#888"/>"##);
    let _ = write!(s, r#"<text x="{}" y="{}" text-anchor="middle">{}</text>"#, l + pw / 2.0, h - 4.0, esc(x_label));
    let _ = write!(
        s,
        r#"<text transform="translate(14,{}) rotate(-90)" text-anchor="middle">{}</text>"#,
        t + ph / 2.0,
        esc(y_label)
    );
    let step = (x.len() / 1500).max(1);
    let mut ly = t + 12.0;
    for se in series {
        // One polyline per run of finite values: a gap (NaN) is drawn as a gap, not bridged.
        let mut pts = String::new();
        let flush = |pts: &mut String, s: &mut String| {
            if !pts.is_empty() {
                let _ = write!(s, r#"<polyline fill="none" stroke="{}" stroke-width="1.4" points="{pts}"/>"#, se.color);
                pts.clear();
            }
        };
        for (k, (xv, yv)) in x.iter().zip(&se.y).enumerate() {
            if !yv.is_finite() {
                flush(&mut pts, &mut s);
            } else if k % step == 0 {
                let _ = write!(pts, "{:.1},{:.1} ", sx(*xv), sy(*yv));
            }
        }
        flush(&mut pts, &mut s);
        let _ = write!(
            s,
            r#"<line x1="{}" x2="{}" y1="{ly}" y2="{ly}" stroke="{}" stroke-width="3"/>"#,
            l + pw + 10.0,
            l + pw + 28.0,
            se.color,
        );
        // The legend column is 118 px wide: long labels wrap rather than run off the image.
        for line in wrap(se.label, LEGEND_CHARS) {
            let _ = write!(s, r#"<text x="{}" y="{}">{}</text>"#, l + pw + 32.0, ly + 4.0, esc(&line));
            ly += 13.0;
        }
        ly += 3.0;
    }
    s.push_str("</svg>");
    s
}

/// Characters of an 11 px sans-serif label that fit the legend column.
const LEGEND_CHARS: usize = 19;

/// Splits `text` into lines of at most `width` characters at spaces (a longer word stands alone).
fn wrap(text: &str, width: usize) -> Vec<String> {
    let mut lines = Vec::new();
    let mut cur = String::new();
    for word in text.split_whitespace() {
        if !cur.is_empty() && cur.chars().count() + 1 + word.chars().count() > width {
            lines.push(std::mem::take(&mut cur));
        }
        if !cur.is_empty() {
            cur.push(' ');
        }
        cur.push_str(word);
    }
    if !cur.is_empty() || lines.is_empty() {
        lines.push(cur);
    }
    lines
}

/// A chart-sized panel that says there is nothing to plot, and why.
pub fn empty_chart(title: &str, note: &str) -> String {
    let (w, h) = (720.0, 70.0);
    format!(
        r##"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}" font-family="sans-serif" font-size="11"><rect width="{w}" height="{h}" fill="#fff"/><text x="60" y="18" font-size="13" font-weight="bold">{}</text><text x="60" y="48" fill="#555">{}</text></svg>"##,
        esc(title),
        esc(note)
    )
}

fn trim(v: f64) -> String {
    let s = format!("{v:.3}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" { "0".into() } else { s.to_string() }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn legend_labels_wrap_at_spaces_and_lose_no_word() {
        let label = "into the pack (terminal energy; the ratio counts chemical)";
        let lines = wrap(label, LEGEND_CHARS);
        assert!(lines.len() > 1);
        assert!(lines.iter().all(|l| l.chars().count() <= LEGEND_CHARS), "{lines:?}");
        assert_eq!(lines.join(" "), label);
        assert_eq!(wrap("short", LEGEND_CHARS), vec!["short".to_string()]);
        assert_eq!(wrap("", LEGEND_CHARS), vec![String::new()]);
    }
}
