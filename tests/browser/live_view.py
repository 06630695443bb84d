"""Browser test of `hilbench run --live`: a headless Chromium opens the live page during a run.

Checks, each waiting on a condition with a deadline: the page fills in (every plot draws a line,
the panels have values), it updates while the run goes on (simulated time and the plotted points
differ between two DOM reads, and the two screenshots differ), it shows the run's final verdict
(the same as the bench's exit code), and it logs no console errors. Screenshots are kept in --out.

    python3 tests/browser/live_view.py --hilbench target/release/hilbench --out target/browser
"""
import argparse
import os
import re
import subprocess
import sys
import time

sys.path.insert(0, os.path.dirname(__file__))
from cdp import Browser, Failure  # noqa: E402

PLOTS = ["speed", "pedals", "regen", "friction", "soc", "pack", "slip", "states", "latency"]
VERDICT_BY_EXIT = {0: "PASS", 1: "FAIL", 2: "NO VERDICT"}


def start(cmd, what):
    """Starts a hilbench command with --live and returns (process, url) once it prints its URL."""
    proc = subprocess.Popen(cmd, stderr=subprocess.PIPE, stdout=subprocess.DEVNULL, text=True)
    lines = []
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        line = proc.stderr.readline()
        if not line:
            break
        lines.append(line)
        m = re.search(r"live view at (http://\S+)", line)
        if m:
            return proc, m.group(1), lines
    proc.kill()
    raise Failure(f"{what}: no 'live view at' line; stderr: {''.join(lines)}")


def check_run(hilbench, out, mode, scenario, extra):
    name = f"run-{mode}"
    cmd = [hilbench, "run", scenario, "--mode", mode, "--out", os.path.join(out, name), "--live"] + extra
    proc, url, lines = start(cmd, name)
    browser = Browser()
    try:
        browser.navigate(url)
        browser.wait_for("document.getElementById('conn').textContent === 'live'", "the page to connect", 30)
        drawn = " && ".join(f"+document.getElementById('canvas-{p}').dataset.drawn > 0" for p in PLOTS
                            if not (p == "latency" and mode == "lockstep"))
        browser.wait_for(drawn, "every plot to draw a line", 60)
        first = browser.eval("[+document.getElementById('t-sim').textContent, "
                             "+document.getElementById('canvas-speed').dataset.points]")
        shot1 = browser.screenshot(os.path.join(out, f"{name}-1.png"))
        browser.wait_for(f"+document.getElementById('t-sim').textContent > {first[0]} && "
                         f"+document.getElementById('canvas-speed').dataset.points > {first[1]}",
                         "simulated time and the plotted points to grow", 60)
        shot2 = browser.screenshot(os.path.join(out, f"{name}-2.png"))
        if shot1 == shot2:
            raise Failure(f"{name}: two screenshots of a running page are identical")
        for table in ("now", "controller", "link", "timing"):
            if not browser.eval(f"document.getElementById('{table}').rows.length"):
                raise Failure(f"{name}: panel {table} is empty")
        verdict = browser.wait_for(
            "['PASS','FAIL','NO VERDICT'].includes(document.getElementById('verdict').textContent) && "
            "document.getElementById('verdict').textContent", "the final verdict", 120)
        code = proc.wait(timeout=120)
        rest = proc.stderr.read()
        if VERDICT_BY_EXIT.get(code) != verdict:
            raise Failure(f"{name}: the page says {verdict}, the bench exited {code}; stderr: {''.join(lines)}{rest}")
        browser.wait_for("document.getElementById('conn').textContent.startsWith('run ended')",
                         "the page to say the run ended", 30)
        outcomes = browser.eval("document.getElementById('outcomes').children.length")
        if verdict != "NO VERDICT" and not outcomes:
            raise Failure(f"{name}: the verdict panel lists no outcomes")
        browser.screenshot(os.path.join(out, f"{name}-final.png"))
        errors = browser.errors()
        if errors:
            raise Failure(f"{name}: console errors: {errors}")
        print(f"pass  live view, {mode}: plots drew and grew (t {first[0]} s → later), verdict {verdict} "
              f"= exit {code}, {outcomes} outcomes, no console errors")
    finally:
        browser.close()
        if proc.poll() is None:
            proc.kill()
            proc.wait()


def check_monitor(hilbench, out, log):
    name = "monitor"
    cmd = [hilbench, "monitor", "--replay", log, "--speed", "1", "--duration", "6", "--live"]
    proc, url, lines = start(cmd, name)
    browser = Browser()
    try:
        browser.navigate(url)
        count = "+(document.querySelector('#monitor tr[data-id=\"0x100\"] td:nth-child(3)') || {}).textContent"
        first = browser.wait_for(count, "the monitor table to show EcuFast", 30)
        browser.wait_for(f"{count} > {first}", "EcuFast's count to grow", 30)
        rows = browser.eval("document.querySelectorAll('#monitor tr[data-id]').length")
        if rows < 9:
            raise Failure(f"{name}: {rows} messages in the table, expected every message of the log")
        e2e = browser.eval("document.querySelector('#monitor tr[data-id=\"0x100\"] td:nth-child(5)').textContent")
        if not e2e.startswith("ok "):
            raise Failure(f"{name}: EcuFast E2E column says {e2e!r}")
        browser.screenshot(os.path.join(out, f"{name}.png"))
        code = proc.wait(timeout=60)
        if code != 0:
            raise Failure(f"{name}: exit {code}; stderr: {''.join(lines)}{proc.stderr.read()}")
        browser.wait_for("document.getElementById('conn').textContent.startsWith('run ended')",
                         "the page to say the monitor ended", 30)
        errors = browser.errors()
        if errors:
            raise Failure(f"{name}: console errors: {errors}")
        print(f"pass  live monitor: {rows} messages, EcuFast count grew from {first}, E2E {e2e!r}, no console errors")
    finally:
        browser.close()
        if proc.poll() is None:
            proc.kill()
            proc.wait()


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--hilbench", required=True)
    ap.add_argument("--out", required=True)
    a = ap.parse_args()
    os.makedirs(a.out, exist_ok=True)
    try:
        check_run(a.hilbench, a.out, "realtime", "scenarios/brake_60kph_z03.toml", [])
        check_run(a.hilbench, a.out, "lockstep", "scenarios/ece15.toml", ["--live-pace", "25"])
        check_monitor(a.hilbench, a.out, os.path.join(a.out, "run-lockstep", "frames.log"))
    except Failure as e:
        print(f"FAIL  {e}", file=sys.stderr)
        sys.exit(1)


if __name__ == "__main__":
    main()
