#!/usr/bin/env python3
"""Runs the step benchmark (bench/step_bench.c) and prints what a control step costs, double path
against float path: instructions per step on the host (callgrind, x86-64: both paths in hardware),
with where they go, and instructions per step on a Cortex-M4F (QEMU netduinoplus2 -icount: double in
software, as on a C28x with FPU32 under EABI).

usage: run_bench.py BUILD_BENCH_DIR
"""
import os
import re
import subprocess
import sys
import tempfile

SHORT, LONG = 1000, 3000


def callgrind(binary, steps, out):
    # Only what the node does: the harness builds and protects the plant's frames itself.
    subprocess.run(["valgrind", "--tool=callgrind", "--toggle-collect=regen_node_receive",
                    f"--callgrind-out-file={out}", binary, str(steps)],
                   check=True, capture_output=True)
    total = None
    for line in open(out):
        if line.startswith(("summary:", "totals:")):
            total = int(line.split()[1])
    ann = subprocess.run(["callgrind_annotate", "--threshold=100", out], check=True, capture_output=True,
                         text=True).stdout
    selfc = {}
    for m in re.finditer(r"^\s*([\d,]+)\s+\([^)]*\)\s+\S+:(\S+)", ann, re.M):
        selfc[m.group(2)] = selfc.get(m.group(2), 0) + int(m.group(1).replace(",", ""))
    return total, selfc


def group(fn):
    if fn.startswith("regen_law_step") or fn in ("slip_scale", "clampf"):
        return "control law"
    if fn.endswith("_decode"):
        return "decoding (cantools' *_decode)"
    if fn.endswith(("_pack", "_unpack")):
        return "cantools' pack / unpack"
    if fn.startswith(("crc8", "regen_e2e", "regen_crc8", "regen_sup")):
        return "E2E and supervision"
    if fn.startswith(("regen_", "control", "emit", "decode", "fast_frame", "brake_frame", "status_frame",
                      "on_step_frame", "lockstep_step", "reached", "finish", "health", "slot", "is_plant")):
        return "node, session and encoding (regen_encode_raw is inlined)"
    return None


def host(bench):
    rows = {}
    with tempfile.TemporaryDirectory() as tmp:
        for path in ("double", "float"):
            b = os.path.join(bench, f"host-{path}", "step_bench")
            t1, s1 = callgrind(b, SHORT, os.path.join(tmp, f"{path}.1"))
            t2, s2 = callgrind(b, LONG, os.path.join(tmp, f"{path}.2"))
            per = {}
            for fn in set(s1) | set(s2):
                g = group(fn)
                if g:
                    per[g] = per.get(g, 0) + (s2.get(fn, 0) - s1.get(fn, 0)) / (LONG - SHORT)
            rows[path] = ((t2 - t1) / (LONG - SHORT), per)
    print("host, x86-64 gcc -O2, callgrind inside regen_node_receive: instructions per 1 ms step (its plant "
          f"frames received, the step answered), from runs of {SHORT} and {LONG} steps")
    print("| | double path | float path |")
    print("|---|---|---|")
    print(f"| whole step | {rows['double'][0]:,.0f} | {rows['float'][0]:,.0f} |")
    for g in sorted(set(rows["double"][1]) | set(rows["float"][1])):
        print(f"| {g} | {rows['double'][1].get(g, 0):,.0f} | {rows['float'][1].get(g, 0):,.0f} |")


def arm(bench):
    print()
    print("Cortex-M4F, arm-none-eabi-gcc -Os, QEMU netduinoplus2 -icount shift=0 (SysTick at 168 MHz, "
          "calibrated on a 2,000,000-instruction loop): instructions")
    print("| | double path | float path |")
    print("|---|---|---|")
    res = {}
    for path in ("double", "float"):
        elf = os.path.join(bench, f"arm-{path}", "step_bench.elf")
        out = subprocess.run(["timeout", "600", "qemu-system-arm", "-M", "netduinoplus2", "-nographic",
                              "-semihosting-config", "enable=on,target=native", "-icount", "shift=0", "-kernel", elf],
                             check=True, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True).stdout
        m = re.search(r"calibration (\d+) ticks for (\d+) instructions; (\d+) steps, ticks per step mean (\d+) max "
                      r"(\d+); per received plant frame mean (\d+) max (\d+)", out)
        if not m:
            sys.exit(f"{elf}: no result in {out!r}")
        cal, insns = int(m.group(1)), int(m.group(2))
        k = insns / cal
        res[path] = [int(m.group(i)) * k for i in (4, 5, 6, 7)]
        p = re.search(r"1000 encodes (\d+) ticks, 1000 decodes (\d+) ticks, 1000 empty iterations (\d+) ticks", out)
        empty = int(p.group(3))
        res[path] += [(int(p.group(1)) - empty) * k / 1000, (int(p.group(2)) - empty) * k / 1000]
    names = ["step (control + encoding), mean", "step, worst", "one received plant frame, mean",
             "one received plant frame, worst", "one signal encoded (regen_encode_raw of a float)",
             "one signal decoded (a cantools *_decode)"]
    for i, n in enumerate(names):
        print(f"| {n} | {res['double'][i]:,.0f} | {res['float'][i]:,.0f} |")
    d, f = res["double"], res["float"]
    print(f"| worst step at 168 MHz, one instruction a cycle | {d[1] / 168e3 * 100:.1f} % of 1 ms | "
          f"{f[1] / 168e3 * 100:.1f} % of 1 ms |")


if __name__ == "__main__":
    bench = sys.argv[1]
    host(bench)
    arm(bench)
