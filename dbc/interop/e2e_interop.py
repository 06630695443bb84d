"""The bench's E2E profiles against an independent implementation, both ways.

The `autosar-e2e` package (MIT, a C implementation of AUTOSAR's E2E library) checks frames the
bench protected (Profile 1 in every data id mode, Profile 2, Profile 5; random payloads, lengths,
data ids, offsets and counters), and protects frames the bench then checks. Exit 0 only if every
frame agrees. Run by tools/test:
    python dbc/interop/e2e_interop.py --bin target/debug/examples/e2e_vectors [--n 3000]
"""
import argparse
import json
import random
import subprocess
import sys

import e2e.p01 as p1
import e2e.p02 as p2
import e2e.p05 as p5

MODES = {"p01_both": p1.E2E_P01_DATAID_BOTH, "p01_alt": p1.E2E_P01_DATAID_ALT,
         "p01_low": p1.E2E_P01_DATAID_LOW, "p01_nibble": p1.E2E_P01_DATAID_NIBBLE}


def id_list(data_id):
    return bytes(((data_id & 0xFF) + i * 17) & 0xFF for i in range(16))


def check(name, data_id, offset, data):
    if name in MODES:
        return p1.e2e_p01_check(data, data_id, data_id_mode=MODES[name], length=len(data), offset=offset)
    if name == "p02":
        return p2.e2e_p02_check(data, id_list(data_id), length=len(data))
    return p5.e2e_p05_check(data, data_id, length=len(data), offset=offset)


def counter_of(name, offset, data):
    if name == "p05":
        return data[offset + 2]
    return data[offset + 1] & 0x0F


def protect(name, data_id, offset, data, counter):
    # The reference keeps its own counter and increments it before protecting: write the counter
    # we want minus one, then protect with increment.
    if name == "p05":
        data[offset + 2] = (counter - 1) % 256
        p5.e2e_p05_protect(data, data_id, length=len(data), offset=offset)
    elif name == "p02":
        data[1] = (data[1] & 0xF0) | ((counter - 1) % 16)
        p2.e2e_p02_protect(data, id_list(data_id), length=len(data))
    else:
        data[offset + 1] = (data[offset + 1] & 0xF0) | ((counter - 1) % 15)
        p1.e2e_p01_protect(data, data_id, data_id_mode=MODES[name], length=len(data), offset=offset)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--bin", required=True)
    ap.add_argument("--n", type=int, default=3000)
    a = ap.parse_args()
    out = subprocess.run([a.bin, "emit", str(a.n), "7"], capture_output=True, text=True, check=True).stdout
    bad = 0
    frames = [json.loads(l) for l in out.splitlines()]
    for f in frames:
        d = bytearray.fromhex(f["data"])
        if not check(f["profile"], f["data_id"], f["offset"], d) or counter_of(f["profile"], f["offset"], d) != f["counter"]:
            bad += 1
            if bad <= 5:
                print("the reference rejects the bench's frame:", f)
    rng = random.Random(11)
    lines = []
    for k in range(a.n):
        name = list(MODES) + ["p02", "p05"]
        name = name[k % len(name)]
        n = rng.randint(3, 8)
        data_id = rng.randrange(0x10000)
        if name == "p01_low":
            data_id &= 0xFF
        if name == "p01_nibble":
            data_id &= 0x0FFF
        offset = 0 if name == "p02" else rng.randrange(max(1, n - (3 if name == "p05" else 2)))
        d = bytearray(rng.randrange(256) for _ in range(n))
        modulus = 256 if name == "p05" else 16 if name == "p02" else 15
        counter = rng.randrange(modulus)
        protect(name, data_id, offset, d, counter)
        # The reference's counters: P1 skips 15, so a wanted counter the increment cannot reach
        # is taken as what it wrote.
        counter = counter_of(name, offset, d)
        lines.append(f"{name} {data_id} {offset} {counter} {d.hex()}")
    res = subprocess.run([a.bin, "check"], input="\n".join(lines) + "\n", capture_output=True, text=True, check=True).stdout.split()
    rejected = [l for l, r in zip(lines, res) if r != "ok"]
    for l in rejected[:5]:
        print("the bench rejects the reference's frame:", l)
    print(f"E2E interop: {len(frames) - bad} of {len(frames)} bench frames accepted by autosar-e2e, "
          f"{len(lines) - len(rejected)} of {len(lines)} autosar-e2e frames accepted by the bench "
          f"(Profile 1 both/alt/low/nibble, Profile 2, Profile 5)")
    sys.exit(1 if bad or rejected or len(res) != len(lines) else 0)


if __name__ == "__main__":
    main()
