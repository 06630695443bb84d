#!/usr/bin/env python3
"""Interop of the Rust codec with cantools and with the C code cantools generates.

What a C firmware team uses is `cantools` (strict load, `generate_c_source`); this checks that the
Rust codec, the run-time decoder behind `hilbench decode`, and that C code all agree on regen.dbc:

1. cantools encodes seeded random values for every message; Rust decodes them to the same
   physical values and encodes them to the same bytes (`interop check`).
2. Rust encodes seeded random values (`interop generate`); cantools decodes them to the same
   values and encodes them to the same bytes.
3. A candump log of random frames (known ids with arbitrary payloads, unknown ids, malformed
   lines): `hilbench decode` gives what cantools decodes, and reports the malformed lines.
4. The C code from `cantools generate_c_source`, compiled with gcc, packs the vectors' raw values
   to the same bytes, unpacks and decodes them to the same physical values, and its `_encode`
   differs from ours only where it truncates instead of rounding (counted and printed).

Usage: interop.py --interop-bin PATH --hilbench-bin PATH [--seed N] [--count N]
Exit status 0 when everything agrees.
"""

import argparse
import json
import os
import random
import re
import subprocess
import sys
import tempfile

import cantools
from cantools.database.can.c_source import camel_to_snake_case

HERE = os.path.dirname(os.path.abspath(__file__))
DBC = os.path.join(HERE, "..", "regen.dbc")


def close(a, b):
    return abs(a - b) <= 1e-9 * max(1.0, abs(b))


def raw_bounds(sig):
    lo = round((sig.minimum - sig.offset) / sig.scale)
    hi = round((sig.maximum - sig.offset) / sig.scale)
    if sig.is_signed:
        lo = max(lo, -(1 << (sig.length - 1)))
        hi = min(hi, (1 << (sig.length - 1)) - 1)
    else:
        lo = max(lo, 0)
        hi = min(hi, (1 << sig.length) - 1)
    return lo, hi


def cantools_vectors(db, rng, count):
    out = []
    for msg in db.messages:
        for _ in range(count):
            raws = {s.name: rng.randint(*raw_bounds(s)) for s in msg.signals}
            phys = {s.name: raws[s.name] * s.scale + s.offset for s in msg.signals}
            data = msg.encode(phys, scaling=True, strict=True)
            out.append({"message": msg.name, "id": msg.frame_id, "signals": phys, "raw": raws, "data": data.hex().upper()})
    return out


def fail(problems, text):
    problems.append(text)
    print("MISMATCH:", text, file=sys.stderr)


def check_rust_vectors(db, vectors, problems):
    for v in vectors:
        msg = db.get_message_by_frame_id(v["id"])
        data = bytes.fromhex(v["data"])
        got = msg.decode(data, decode_choices=False, scaling=True)
        for name, want in v["signals"].items():
            if not close(got[name], want):
                fail(problems, f"cantools decodes {msg.name}.{name} of {v['data']} as {got[name]}, Rust encoded {want}")
        again = msg.encode(v["signals"], scaling=True, strict=True)
        if again != data:
            fail(problems, f"cantools encodes {msg.name} {v['signals']} as {again.hex()}, Rust as {v['data']}")
    return len(vectors)


def random_log(db, rng, path, n_frames):
    """A candump -L log of random frames; returns the expected decode per line number."""
    ids = [m.frame_id for m in db.messages]
    expected = {}
    lines = []
    t = 1_700_000_000_000_000
    for i in range(n_frames):
        t += rng.randint(1, 5000)
        r = rng.random()
        if r < 0.03:
            lines.append(rng.choice(["garbage line", f"({t // 10**6}.{t % 10**6:06d}) vcan0 12#00", f"({t // 10**6}.{t % 10**6:06d}) vcan0 080#0"]))
            expected[len(lines)] = "malformed"
            continue
        if r < 0.15:
            fid = rng.choice([x for x in range(0x700, 0x7FF) if x not in ids])
            data = bytes(rng.randrange(256) for _ in range(rng.randint(0, 8)))
        else:
            fid = rng.choice(ids)
            data = bytes(rng.randrange(256) for _ in range(db.get_message_by_frame_id(fid).length))
        lines.append(f"({t // 10**6}.{t % 10**6:06d}) vcan0 {fid:03X}#{data.hex().upper()}")
        expected[len(lines)] = (t / 1e6, fid, data)
    with open(path, "w") as f:
        f.write("\n".join(lines) + "\n")
    return expected


def check_decode(db, hilbench, rng, workdir, problems):
    log = os.path.join(workdir, "random.log")
    expected = random_log(db, rng, log, 2000)
    res = subprocess.run([hilbench, "decode", log], capture_output=True, text=True)
    if res.returncode != 0:
        fail(problems, f"hilbench decode exited {res.returncode}: {res.stderr}")
        return 0
    decoded = [json.loads(l) for l in res.stdout.splitlines()]
    frames = [(ln, e) for ln, e in sorted(expected.items()) if e != "malformed"]
    malformed = sorted(ln for ln, e in expected.items() if e == "malformed")
    if len(decoded) != len(frames):
        fail(problems, f"hilbench decode printed {len(decoded)} objects for {len(frames)} frames")
    for (ln, (t, fid, data)), obj in zip(frames, decoded):
        if obj["id"] != fid or abs(obj["t"] - t) > 1e-6 or obj["iface"] != "vcan0":
            fail(problems, f"line {ln}: header {obj} vs t={t} id={fid:#x}")
            continue
        try:
            msg = db.get_message_by_frame_id(fid)
        except KeyError:
            if obj["message"] is not None or obj.get("data") != data.hex().upper():
                fail(problems, f"line {ln}: unknown id {fid:#x} gave {obj}")
            continue
        want = msg.decode(data, decode_choices=False, scaling=True)
        if obj["message"] != msg.name:
            fail(problems, f"line {ln}: message {obj['message']} vs {msg.name}")
            continue
        for name, value in want.items():
            if not close(obj["signals"][name], value):
                fail(problems, f"line {ln}: {msg.name}.{name} = {obj['signals'][name]}, cantools {value}")
    reported = sorted(int(m.group(1)) for m in re.finditer(r"random\.log:(\d+): skipped", res.stderr))
    if reported != malformed:
        fail(problems, f"malformed lines reported {reported}, expected {malformed}")
    return len(frames)


C_HARNESS_HEAD = """
#include <stdio.h>
#include <string.h>
#include <stdint.h>
#include "regen.h"
static void hex(const uint8_t *d, int n) { for (int i = 0; i < n; i++) printf("%02X", d[i]); }
int main(void) {
"""


def c_round_trip(db, vectors, workdir, problems):
    subprocess.run(["cantools", "generate_c_source", DBC, "-o", workdir], check=True, capture_output=True)
    body = [C_HARNESS_HEAD]
    for i, v in enumerate(vectors):
        msg = db.get_message_by_name(v["message"])
        m = camel_to_snake_case(msg.name)
        body.append("  {")
        body.append(f"    struct regen_{m}_t s; uint8_t buf[8]; memset(&s, 0, sizeof s); memset(buf, 0, 8);")
        for sig in msg.signals:
            f = camel_to_snake_case(sig.name)
            body.append(f"    s.{f} = {v['raw'][sig.name]};")
        body.append(f"    int n = regen_{m}_pack(buf, &s, sizeof buf);")
        body.append(f'    printf("%d pack ", {i}); hex(buf, n); printf("\\n");')
        body.append(f"    struct regen_{m}_t u; regen_{m}_unpack(&u, buf, n);")
        for sig in msg.signals:
            f = camel_to_snake_case(sig.name)
            phys = repr(float(v["signals"][sig.name]))
            body.append(f'    printf("%d dec {sig.name} %.17g\\n", {i}, regen_{m}_{f}_decode(u.{f}));')
            body.append(f'    printf("%d enc {sig.name} %lld\\n", {i}, (long long)regen_{m}_{f}_encode({phys}));')
        body.append("  }")
    body.append("  return 0;\n}\n")
    src = os.path.join(workdir, "harness.c")
    with open(src, "w") as f:
        f.write("\n".join(body))
    exe = os.path.join(workdir, "harness")
    subprocess.run(["gcc", "-O1", "-std=c99", "-Wall", "-Werror", "-o", exe, src, os.path.join(workdir, "regen.c"), "-I", workdir], check=True)
    out = subprocess.run([exe], check=True, capture_output=True, text=True).stdout.splitlines()
    truncations = 0
    for line in out:
        parts = line.split()
        v = vectors[int(parts[0])]
        if parts[1] == "pack":
            if parts[2] != v["data"]:
                fail(problems, f"C packs {v['message']} raw {v['raw']} as {parts[2]}, Rust as {v['data']}")
        elif parts[1] == "dec":
            if not close(float(parts[3]), v["signals"][parts[2]]):
                fail(problems, f"C decodes {v['message']}.{parts[2]} as {parts[3]}, Rust {v['signals'][parts[2]]}")
        elif parts[1] == "enc":
            c_raw, raw = int(parts[3]), v["raw"][parts[2]]
            if c_raw != raw:
                # cantools' C encode casts (value - offset) / scale to an integer: truncation
                # toward zero. Allow exactly that and nothing else.
                sig = db.get_message_by_name(v["message"]).get_signal_by_name(parts[2])
                exact = (v["signals"][parts[2]] - sig.offset) / sig.scale
                if int(exact) == c_raw and abs(c_raw - raw) == 1:
                    truncations += 1
                else:
                    fail(problems, f"C encodes {v['message']}.{parts[2]} to raw {c_raw}, expected {raw}")
    return len(vectors), truncations


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--interop-bin", required=True)
    ap.add_argument("--hilbench-bin", required=True)
    ap.add_argument("--seed", type=int, default=20261213)
    ap.add_argument("--count", type=int, default=200)
    args = ap.parse_args()
    print(f"interop: seed {args.seed}, {args.count} vectors per message")
    db = cantools.database.load_file(DBC, strict=True)
    rng = random.Random(args.seed)
    problems = []
    with tempfile.TemporaryDirectory() as work:
        vec = cantools_vectors(db, rng, args.count)
        path = os.path.join(work, "cantools_vectors.json")
        with open(path, "w") as f:
            json.dump(vec, f)
        res = subprocess.run([args.interop_bin, "check", path], capture_output=True, text=True)
        print(res.stdout.strip())
        if res.returncode != 0:
            fail(problems, "Rust disagrees with cantools:\n" + res.stderr[-4000:])
        res = subprocess.run([args.interop_bin, "generate", str(args.seed), str(args.count)], capture_output=True, text=True, check=True)
        n = check_rust_vectors(db, json.loads(res.stdout), problems)
        print(f"cantools: {n} Rust vectors decode and encode identically")
        n = check_decode(db, args.hilbench_bin, rng, work, problems)
        print(f"hilbench decode: {n} random frames decode as cantools decodes them; malformed lines reported")
        n, trunc = c_round_trip(db, vec, work, problems)
        print(f"C (cantools generate_c_source + gcc): {n} vectors pack, unpack and decode identically; "
              f"its _encode truncated instead of rounding in {trunc} signal values (cantools behaviour)")
    if problems:
        print(f"interop: {len(problems)} mismatches", file=sys.stderr)
        return 1
    print("interop: all agree")
    return 0


if __name__ == "__main__":
    sys.exit(main())
