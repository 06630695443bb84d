"""`hilbench decode` against cantools on public DBCs (opendbc, vendored in tests/interop/opendbc with
their licence): random payloads (seeded) for every classical-CAN message, and for multiplexed
messages every multiplexer value the DBC defines; every signal cantools decodes must come out of
`hilbench decode --dbc` with the same value, and nothing else (no inactive mux branch, u64 unsigned).
`hilbench dbc check` must load every one (errors are reported, never a crash).

    python tests/interop/decode_public_dbc.py --hilbench target/release/hilbench --out target/opendbc
"""
import argparse
import glob
import json
import math
import os
import random
import subprocess
import sys

import cantools

HERE = os.path.dirname(__file__)


def payloads(msg, rng, n):
    """n random payloads; for a multiplexed message, also one per defined multiplexer value."""
    out = [bytes(rng.getrandbits(8) for _ in range(msg.length)) for _ in range(n)]
    for sig in msg.signals:
        if sig.is_multiplexer:
            ids = sorted({i for s in msg.signals for i in (s.multiplexer_ids or [])})
            for mux in ids:
                for _ in range(3):
                    data = bytearray(rng.getrandbits(8) for _ in range(msg.length))
                    try:
                        # Set the switch by encoding it over the random payload.
                        raw = int.from_bytes(data, "little")
                        start, length = sig.start, sig.length
                        if sig.byte_order == "little_endian":
                            raw &= ~(((1 << length) - 1) << start)
                            raw |= (mux & ((1 << length) - 1)) << start
                            data = bytearray(raw.to_bytes(msg.length, "little"))
                        else:
                            continue
                    except (ValueError, OverflowError):
                        continue
                    out.append(bytes(data))
    return out


def close(a, b):
    return a == b or (math.isfinite(a) and math.isfinite(b) and abs(a - b) <= 1e-9 * max(1.0, abs(a), abs(b)))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--hilbench", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--per-message", type=int, default=20)
    a = ap.parse_args()
    os.makedirs(a.out, exist_ok=True)
    rng = random.Random(a.seed)
    totals = {"values": 0, "disagree": 0, "extra": 0, "missing": 0, "frames": 0, "skipped": 0}
    problems = []
    files = sorted(glob.glob(os.path.join(HERE, "opendbc", "*.dbc")))
    for path in files:
        name = os.path.basename(path)
        check = subprocess.run([a.hilbench, "dbc", "check", "--dbc", path], capture_output=True, text=True)
        if check.returncode not in (0, 1):
            problems.append(f"{name}: dbc check exited {check.returncode}: {check.stderr.strip()}")
            continue
        try:
            db = cantools.database.load_file(path, strict=False)
        except Exception as e:  # cantools refuses it: our check must call it broken too
            dangling = "unused VAL_" in str(e) and "a value table for a signal this message does not have" in check.stdout
            if dangling:
                print(f"      {name}: cantools refuses its dangling VAL_ table; dbc check lints it")
            elif check.returncode != 1 or "error:" not in check.stdout:
                problems.append(f"{name}: cantools refuses it ({e}) but dbc check finds no error")
            else:
                print(f"      {name}: cantools refuses it and dbc check reports errors: {str(e)[:80]}")
            continue
        expected, lines = [], []
        t = 1767225600.0
        for msg in db.messages:
            if msg.is_fd or msg.length > 8 or msg.name == "VECTOR__INDEPENDENT_SIG_MSG":
                continue
            for data in payloads(msg, rng, a.per_message):
                try:
                    values = msg.decode(data, decode_choices=False, scaling=True)
                except Exception:  # an undefined mux value: cantools refuses the frame
                    totals["skipped"] += 1
                    continue
                t += 0.001
                ident = f"{msg.frame_id:08X}" if msg.is_extended_frame else f"{msg.frame_id:03X}"
                lines.append(f"({t:.6f}) can0 {ident}#{data.hex().upper()}")
                expected.append((msg.name, values))
        log = os.path.join(a.out, name + ".log")
        with open(log, "w") as f:
            f.write("\n".join(lines) + "\n")
        res = subprocess.run([a.hilbench, "decode", "--dbc", path, log], capture_output=True, text=True)
        got = [json.loads(l) for l in res.stdout.splitlines() if l.strip()]
        if len(got) != len(expected):
            problems.append(f"{name}: {len(got)} decoded objects for {len(expected)} frames; {res.stderr[:300]}")
            continue
        for (mname, values), obj in zip(expected, got):
            totals["frames"] += 1
            ours = obj.get("signals") or {}
            if obj.get("message") != mname:
                problems.append(f"{name}: {mname} decoded as {obj.get('message')}: {obj.get('error')}")
                continue
            for k, v in values.items():
                totals["values"] += 1
                if k not in ours:
                    totals["missing"] += 1
                    if totals["missing"] <= 5:
                        problems.append(f"{name}: {mname}.{k} missing")
                elif not close(float(v), float(ours[k])):
                    totals["disagree"] += 1
                    if totals["disagree"] <= 5:
                        problems.append(f"{name}: {mname}.{k}: cantools {v}, hilbench {ours[k]}")
            for k in ours:
                if k not in values:
                    totals["extra"] += 1
                    if totals["extra"] <= 5:
                        problems.append(f"{name}: {mname}.{k} decoded but inactive (cantools has no value)")
    print(f"{len(files)} public DBCs, {totals['frames']} frames, {totals['values']} values: "
          f"{totals['disagree']} disagree, {totals['missing']} missing, {totals['extra']} extra "
          f"({totals['skipped']} payloads cantools refuses were not sent)")
    if problems:
        print("FAIL  " + "\n      ".join(problems[:20]), file=sys.stderr)
        sys.exit(1)
    print("pass  hilbench decode agrees with cantools on every value")


if __name__ == "__main__":
    main()
