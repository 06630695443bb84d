"""Browser test of report.html: a headless Chromium renders the report of a passing braking run and
of a fault-injection run; the page has its verdict, every section, every plot (each non-empty: a
line with points, or the fault panel's note when nothing happened), units in the metrics table, and
no console error. Full-page screenshots are kept in --out.

    python3 tests/browser/report_view.py --hilbench target/release/hilbench --out target/browser
"""
import argparse
import os
import subprocess
import sys

sys.path.insert(0, os.path.dirname(__file__))
from cdp import Browser, Failure  # noqa: E402

PLOTS = 8
SECTIONS = ["Verdicts", "Metrics", "Link counters", "Bus health", "Session", "Timing", "Plots"]


def check(hilbench, out, scenario, want_faults):
    folder = os.path.join(out, "report-" + scenario)
    res = subprocess.run([hilbench, "run", scenario, "--no-frames", "--out", folder], capture_output=True, text=True)
    if res.returncode not in (0, 1):
        raise Failure(f"{scenario}: run exited {res.returncode}: {res.stderr}")
    browser = Browser(width=1100, height=1400)
    try:
        browser.navigate("file://" + os.path.abspath(os.path.join(folder, "report.html")))
        verdict = browser.eval("document.getElementById('verdict').textContent")
        want = "PASSED" if res.returncode == 0 else "FAILED"
        if want not in verdict:
            raise Failure(f"{scenario}: verdict line {verdict!r}, the run exited {res.returncode}")
        h2 = browser.eval("[...document.querySelectorAll('h2')].map(h => h.textContent)")
        missing = [s for s in SECTIONS if s not in h2]
        if missing:
            raise Failure(f"{scenario}: sections missing: {missing}")
        plots = browser.eval("""[...document.querySelectorAll('svg')].map(s => ({
            title: (s.querySelector('text') || {}).textContent,
            points: [...s.querySelectorAll('polyline')].reduce((n, p) => n + p.points.numberOfItems, 0),
            width: s.getBoundingClientRect().width }))""")
        if len(plots) != PLOTS:
            raise Failure(f"{scenario}: {len(plots)} plots, expected {PLOTS}")
        for p in plots:
            empty_fault_panel = p["title"] == "Fault timeline" and not want_faults
            if p["width"] < 100 or (p["points"] < 2 and not empty_fault_panel):
                raise Failure(f"{scenario}: plot {p['title']!r} is empty ({p})")
        if want_faults == any(p["title"] == "Fault timeline" and p["points"] == 0 for p in plots):
            raise Failure(f"{scenario}: the fault timeline does not match the run (faults expected: {want_faults})")
        units = browser.eval("[...document.querySelectorAll('table')[1].querySelectorAll('tr')].slice(1)"
                             ".filter(r => r.cells[2] && r.cells[2].textContent.trim()).length")
        if units < 10:
            raise Failure(f"{scenario}: only {units} metrics carry a unit")
        metrics = browser.eval("document.querySelectorAll('table')[1].rows.length")
        height = browser.eval("document.documentElement.scrollHeight")
        browser.call("Emulation.setDeviceMetricsOverride", session=True, width=1100, height=height,
                     deviceScaleFactor=1, mobile=False)
        browser.screenshot(os.path.join(out, f"report-{scenario}.png"))
        errors = browser.errors()
        if errors:
            raise Failure(f"{scenario}: console errors: {errors}")
        print(f"pass  report.html of {scenario}: {verdict.split('·')[0].strip()}, {len(h2)} sections, "
              f"{len(plots)} plots drawn, {units} of {metrics - 1} metrics with units, no console errors")
    finally:
        browser.close()


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--hilbench", required=True)
    ap.add_argument("--out", required=True)
    a = ap.parse_args()
    os.makedirs(a.out, exist_ok=True)
    try:
        check(a.hilbench, a.out, "brake_60kph_z03", want_faults=False)
        check(a.hilbench, a.out, "can_drop", want_faults=True)
    except Failure as e:
        print(f"FAIL  {e}", file=sys.stderr)
        sys.exit(1)


if __name__ == "__main__":
    main()
