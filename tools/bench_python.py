"""The Python package's lockstep speed against the CLI's (BENCHMARKS.md, "Python package").

Three ways to run one scenario, interleaved so that machine noise falls on all of them alike:
the CLI (`hilbench run SCN --no-frames`), `regen_hil.run` (the whole scenario from one call), and
a `regen_hil.Bench` stepped from Python in chunks of --chunk steps. Each prints the median of
--repeat runs of the run loop's own wall time (summary.json's timing.wall_s) and of the whole call
(process or function, evidence included), and the ratios to the CLI's (speed = CLI time / time).
"""

import argparse
import json
import statistics
import subprocess
import tempfile
import time
from pathlib import Path

import regen_hil


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--hilbench", required=True)
    ap.add_argument("--scenario", default="scenarios/ece15.toml")
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--chunk", type=int, default=100)
    a = ap.parse_args()
    tmp = Path(tempfile.mkdtemp(prefix="bench-python-"))
    times = {"cli": [], "run": [], "stepped": []}
    for i in range(a.repeat):
        for way in times:
            out = tmp / f"{way}{i}"
            t0 = time.perf_counter()
            if way == "cli":
                subprocess.run([a.hilbench, "run", a.scenario, "--no-frames", "--out", str(out), "-q"], check=True, capture_output=True)
            elif way == "run":
                r = regen_hil.run(a.scenario, frames=False, out=out)
                assert r.passed, r.problems()
            else:
                with regen_hil.Bench(a.scenario, frames=False, out=out) as b:
                    while b.step(a.chunk) < b.steps_total:
                        pass
                    r = b.finish()
                assert r.passed, r.problems()
            whole = time.perf_counter() - t0
            loop = json.loads((out / "summary.json").read_text())["timing"]["wall_s"]
            times[way].append((loop, whole))
    steps = json.loads((tmp / "cli0" / "summary.json").read_text())["timing"]["steps"]
    med = {w: (statistics.median(t[0] for t in v), statistics.median(t[1] for t in v)) for w, v in times.items()}
    print(f"{a.scenario}: {steps} lockstep steps, median of {a.repeat} interleaved runs each")
    print(f"{'':28} {'loop wall s':>12} {'speed':>7} {'whole call s':>13} {'speed':>7}")
    names = {"cli": "CLI (hilbench run)", "run": "regen_hil.run", "stepped": f"Bench.step({a.chunk}) loop"}
    for w, (loop, whole) in med.items():
        print(f"{names[w]:28} {loop:12.4f} {med['cli'][0] / loop:6.0%} {whole:13.4f} {med['cli'][1] / whole:6.0%}")


if __name__ == "__main__":
    main()
