"""The junit.xml of a passing, a failing and an interrupted run validates against the common JUnit
schema (JUnit.xsd, see README.md), and says what CI needs: a time on every testcase, failures with
a type and the bound, an interrupted run as an error, unique suite names per scenario x strategy x seed.

    python tests/junit/validate.py --hilbench target/release/hilbench --out target/junit
"""
import argparse
import os
import subprocess
import sys

from lxml import etree


def run(hilbench, out, args, interrupt=False):
    cmd = [hilbench, "run"] + args + ["--no-frames", "--out", out]
    if not interrupt:
        subprocess.run(cmd, capture_output=True, text=True)
        return
    proc = subprocess.Popen(cmd, stderr=subprocess.PIPE, stdout=subprocess.DEVNULL, text=True)
    for line in proc.stderr:
        if "running; evidence streams" in line:
            proc.send_signal(2)
            break
    proc.communicate(timeout=120)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--hilbench", required=True)
    ap.add_argument("--out", required=True)
    a = ap.parse_args()
    schema = etree.XMLSchema(etree.parse(os.path.join(os.path.dirname(__file__), "JUnit.xsd")))
    cases = {
        "pass": (["scenarios/brake_30kph_z03.toml"], False),
        "fail": (["scenarios/brake_30kph_z03.toml", "--strategy", "friction-only"], False),
        "interrupted": (["scenarios/ece15.toml", "--mode", "realtime"], True),
    }
    problems, suites = [], set()
    for name, (args, interrupt) in cases.items():
        out = os.path.join(a.out, name)
        run(a.hilbench, out, args, interrupt)
        doc = etree.parse(os.path.join(out, "junit.xml"))
        if not schema.validate(doc):
            problems.append(f"{name}: {schema.error_log}")
            continue
        suite = doc.getroot()
        suites.add(suite.get("name"))
        cases_ = suite.findall("testcase")
        if any(c.get("time") is None for c in cases_):
            problems.append(f"{name}: a testcase without time")
        failures = suite.findall("testcase/failure")
        errors = suite.findall("testcase/error")
        if name == "pass" and (failures or errors):
            problems.append(f"pass: {len(failures)} failures, {len(errors)} errors")
        if name == "fail" and not any(f.get("type") and ("(min" in f.get("message", "") or "(max" in f.get("message", "")) for f in failures):
            problems.append("fail: no failure with a type and its bound")
        if name == "interrupted":
            if not any(e.get("type") == "interrupted" for e in errors):
                problems.append("interrupted: no <error type=\"interrupted\">")
            if failures or len(suite.findall("testcase/skipped")) != len(cases_) - 1:
                problems.append("interrupted: its verdicts must be skipped (not judged), not failed")
        print(f"pass  junit.xml of a {name} run valid against JUnit.xsd: {suite.get('tests')} tests, "
              f"{suite.get('failures')} failures, {suite.get('errors')} errors, {suite.get('skipped')} skipped, "
              f"suite {suite.get('name')}")
    # pass and interrupted differ by scenario, pass and fail by strategy.
    if len(suites) < 3 and not problems:
        problems.append(f"suite names collide: {suites}")
    if problems:
        print("FAIL  " + "\n      ".join(problems), file=sys.stderr)
        sys.exit(1)


if __name__ == "__main__":
    main()
