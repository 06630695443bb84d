"""The Python package driving an external controller over SocketCAN (issue 35), run by
tests/vcan/suite.sh inside the VM with regen-ecu already on vcan0 (it serves session after
session).

1. A lockstep Bench stepped from Python in chunks of 100 leaves the same frames.log and
   signals.csv as `hilbench run` of the same scenario against the same board.
2. A corruption injected at run time on EcuFast is seen by the plant's supervision (WRONGCRC),
   the plant's counters say so while the run goes on, and the run completes.
3. A real-time Bench completes: frames flowed both ways and the controller was heard.

Exit 0 when all hold; each line printed says what was seen.
"""

import argparse
import filecmp
import subprocess
import sys
from pathlib import Path

import regen_hil

SCN = "scenarios/brake_30kph_z03.toml"
BUS = dict(bus="socketcan:vcan0", controller="external")


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", required=True, type=Path)
    ap.add_argument("--hilbench", default="target/release/hilbench")
    a = ap.parse_args()
    ok = True

    cli = subprocess.run([a.hilbench, "run", SCN, "--bus", "socketcan:vcan0", "--ecu", "external", "--out", str(a.out / "cli"), "-q"])
    with regen_hil.Bench(SCN, out=a.out / "stepped", **BUS) as b:
        chunks = 0
        while b.step(100) < b.steps_total:
            chunks += 1
        stepped = b.finish()
    same = all(filecmp.cmp(a.out / "cli" / f, a.out / "stepped" / f, shallow=False) for f in ("frames.log", "signals.csv"))
    print(f"1. lockstep over vcan0, {chunks + 1} chunks from Python: exit {stepped.code} (CLI {cli.returncode}), frames.log and signals.csv {'identical' if same else 'DIFFER'}")
    ok &= same and stepped.code == cli.returncode == 0

    with regen_hil.Bench(SCN, out=a.out / "injected", **BUS) as b:
        b.step(1000)
        before = b.counters["plant_rx"]["wrong_crc"]
        b.inject(fault={"kind": "corrupt", "message": "EcuFast", "for_s": 0.05})
        b.step(200)
        after = b.counters["plant_rx"]["wrong_crc"]
        injected = b.counters["injected"]["corrupted"]
        r = b.finish()
    print(f"2. corrupt EcuFast injected at 1 s for 50 ms: {injected} frames corrupted, plant WRONGCRC {before} -> {after}; run {r.status}, triggers {[t['what'] for t in r.triggers]}")
    ok &= before == 0 and after > 0 and injected > 0 and r.status == "completed"

    scn = regen_hil.load("tests/vcan/realtime_emulated.toml")
    with regen_hil.Bench(scn, out=a.out / "realtime", mode="realtime", **BUS) as b:
        b.step(500)
        r = b.finish()
    link = r.summary["link"]
    print(f"3. real time over vcan0: {r.status}, {link['plant_tx']['frames']} frames sent, {link['plant_rx']['ok']} received OK, commands valid {r.metrics['commands_valid_s']:.2f} s; verdict {r.summary['verdict']}, exit {r.code}")
    ok &= r.status == "completed" and link["plant_tx"]["frames"] > 1000 and link["plant_rx"]["ok"] > 1000 and r.passed == (r.code == 0)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
