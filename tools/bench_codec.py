#!/usr/bin/env python3
"""The generated Rust codec against the C that `cantools generate_c_source` emits, same frames.

Both sides do the same work per iteration, for every message of regen.dbc: set every data signal
from a physical value with the range checked (Rust: the generated setter; C: `_is_in_phys_range`
then `_encode`, then `_pack`), write the alive counter and the E2E CRC (AUTOSAR Profile 1 over the
data id and the payload, as `dbc::e2e`), then from the payload bytes check the CRC and decode every
signal back to its physical value (Rust: `from_bytes` and the getters; C: `_unpack` and `_decode`).

The inputs are seeded random raw values inside each signal's range, given as physical values a
quarter step away from the raw value towards larger magnitude, so that cantools' truncating
`_encode` and our rounding setter mean the same raw value; the outputs (every payload, then every
decoded value) must then be identical byte for byte, and they are compared before anything is
counted.

With --check the two are built, run and compared only (tools/test does this). Otherwise each is run
under callgrind counting only its workload function, and the instructions per iteration (all
messages) are printed with their ratio.

Usage: bench_codec.py --rust-bin PATH --out DIR [--iterations N] [--seed N] [--check]
"""

import argparse
import os
import random
import re
import struct
import subprocess
import sys

import cantools
from cantools.database.can.c_source import camel_to_snake_case

HERE = os.path.dirname(os.path.abspath(__file__))
DBC = os.path.join(HERE, "..", "dbc", "regen.dbc")
E2E = ("Crc", "AliveCounter")


def data_signals(msg):
    return [s for s in msg.signals if s.name not in E2E]


def raw_bounds(sig):
    lo = round((sig.minimum - sig.offset) / sig.scale)
    hi = round((sig.maximum - sig.offset) / sig.scale)
    if sig.is_signed:
        lo, hi = max(lo, -(1 << (sig.length - 1))), min(hi, (1 << (sig.length - 1)) - 1)
    else:
        lo, hi = max(lo, 0), min(hi, (1 << sig.length) - 1)
    return lo, hi


def value_for(sig, rng):
    """A physical value whose truncated and rounded raw values agree, inside [min, max]."""
    if sig.choices:
        return float(rng.choice(sorted(sig.choices)))
    lo, hi = raw_bounds(sig)
    if sig.scale == 1 and sig.offset == 0:
        return float(rng.randint(lo, hi))
    while True:
        raw = rng.randint(lo + 1, hi - 1)
        value = (raw + (0.25 if raw >= 0 else -0.25)) * sig.scale + sig.offset
        scaled = (value - sig.offset) / sig.scale
        if sig.minimum <= value <= sig.maximum and int(scaled) == raw and round(scaled) == raw:
            return value


C_HEAD = r"""
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "regen.h"

static uint8_t crc_table[256];

static void crc_init(void) {
    for (int i = 0; i < 256; i++) {
        uint8_t c = (uint8_t)i;
        for (int b = 0; b < 8; b++) c = (c & 0x80) ? (uint8_t)((c << 1) ^ 0x1D) : (uint8_t)(c << 1);
        crc_table[i] = c;
    }
}

/* AUTOSAR E2E Profile 1 (data id mode both): CRC-8 0x1D from 0x00, no final XOR, over the data
 * id (low byte, high byte) and the payload but byte 0. */
static uint8_t frame_crc(uint16_t id, const uint8_t *p, int n) {
    uint8_t c = 0x00;
    c = crc_table[c ^ (uint8_t)(id & 0xFF)];
    c = crc_table[c ^ (uint8_t)(id >> 8)];
    for (int i = 1; i < n; i++) c = crc_table[c ^ p[i]];
    return c;
}

__attribute__((noinline)) int codec_workload(const double *in, long iterations, uint8_t *frames, double *out) {
    uint8_t counter = 0;
    for (long k = 0; k < iterations; k++) {
        uint8_t *start = frames;
"""

C_TAIL = r"""
        counter = counter >= 14 ? 0 : counter + 1;
    }
    return 0;
}

int main(int argc, char **argv) {
    if (argc != 3) { fprintf(stderr, "usage: harness IN OUT\n"); return 2; }
    FILE *f = fopen(argv[1], "rb");
    if (!f) { perror(argv[1]); return 2; }
    double n;
    if (fread(&n, 8, 1, f) != 1) return 2;
    long iterations = (long)n;
    double *in = malloc(sizeof(double) * VALUES * iterations);
    if (fread(in, 8, VALUES * iterations, f) != (size_t)(VALUES * iterations)) { fprintf(stderr, "short input\n"); return 2; }
    fclose(f);
    uint8_t *frames = calloc(BYTES, iterations);
    double *out = calloc(sizeof(double) * VALUES, iterations);
    crc_init();
    int rc = codec_workload(in, iterations, frames, out);
    if (rc != 0) { fprintf(stderr, "codec_workload failed at %d\n", rc); return 1; }
    FILE *o = fopen(argv[2], "wb");
    fwrite(frames, BYTES, iterations, o);
    fwrite(out, sizeof(double) * VALUES, iterations, o);
    fclose(o);
    return 0;
}
"""


def c_harness(db):
    lines = [C_HEAD]
    values = sum(len(data_signals(m)) for m in db.messages)
    nbytes = sum(m.length for m in db.messages)
    at = 0
    fail = 1
    for msg in db.messages:
        m = camel_to_snake_case(msg.name)
        lines.append(f"        {{ /* {msg.name} */")
        lines.append(f"            struct regen_{m}_t s;")
        lines.append("            memset(&s, 0, sizeof s);")
        for sig in data_signals(msg):
            f = camel_to_snake_case(sig.name)
            lines.append(f"            if (!regen_{m}_{f}_is_in_phys_range(in[{at}])) return {fail};")
            lines.append(f"            s.{f} = regen_{m}_{f}_encode(in[{at}]);")
            at += 1
            fail += 1
        lines.append("            s.alive_counter = counter;")
        lines.append(f"            regen_{m}_pack(frames, &s, {msg.length});")
        lines.append(f"            frames[0] = frame_crc({msg.frame_id}, frames, {msg.length});")
        lines.append(f"            frames += {msg.length};")
        lines.append("        }")
    at = 0
    lines.append("        frames = start;")
    for msg in db.messages:
        m = camel_to_snake_case(msg.name)
        lines.append(f"        {{ /* {msg.name} */")
        lines.append(f"            struct regen_{m}_t u;")
        lines.append(
            f"            if (frame_crc({msg.frame_id}, frames, {msg.length}) != frames[0] || (frames[1] & 0x0F) == 15) return {fail};"
        )
        fail += 1
        lines.append(f"            regen_{m}_unpack(&u, frames, {msg.length});")
        for sig in data_signals(msg):
            f = camel_to_snake_case(sig.name)
            lines.append(f"            out[{at}] = regen_{m}_{f}_decode(u.{f});")
            at += 1
        lines.append(f"            frames += {msg.length};")
        lines.append("        }")
    lines.append(f"        in += {values};\n        out += {values};")
    lines.append(C_TAIL)
    return f"#define VALUES {values}\n#define BYTES {nbytes}\n" + "\n".join(lines), values, nbytes


def callgrind_instructions(cmd, function, workdir):
    """Instructions callgrind counts inside `function` (a --toggle-collect pattern)."""
    out = os.path.join(workdir, "callgrind.out")
    res = subprocess.run(
        ["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}", f"--toggle-collect={function}"] + cmd,
        capture_output=True,
        text=True,
    )
    if res.returncode != 0:
        sys.exit(f"bench_codec: {' '.join(cmd)} under callgrind exited {res.returncode}:\n{res.stderr}")
    m = re.search(r"Collected\s*:\s*(\d+)", res.stderr)
    if not m:
        sys.exit(f"bench_codec: no 'Collected' line from callgrind:\n{res.stderr}")
    return int(m.group(1))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--rust-bin", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--iterations", type=int, default=20000)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--check", action="store_true")
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)
    db = cantools.database.load_file(DBC, strict=True)
    rng = random.Random(args.seed)
    print(f"bench_codec: seed {args.seed}, {args.iterations} iterations of all {len(db.messages)} messages")

    inputs = [float(args.iterations)]
    for _ in range(args.iterations):
        for msg in db.messages:
            inputs.extend(value_for(s, rng) for s in data_signals(msg))
    in_path = os.path.join(args.out, "inputs.f64")
    with open(in_path, "wb") as f:
        f.write(struct.pack(f"<{len(inputs)}d", *inputs))

    cdir = os.path.join(args.out, "c")
    os.makedirs(cdir, exist_ok=True)
    subprocess.run(["cantools", "generate_c_source", DBC, "-o", cdir], check=True, capture_output=True)
    src, values, nbytes = c_harness(db)
    with open(os.path.join(cdir, "harness.c"), "w") as f:
        f.write(src)
    exe = os.path.join(cdir, "harness")
    subprocess.run(
        ["gcc", "-O2", "-std=c99", "-Wall", "-Werror", "-g", "-o", exe, os.path.join(cdir, "harness.c"),
         os.path.join(cdir, "regen.c"), "-I", cdir],
        check=True,
    )

    c_out, rust_out = os.path.join(args.out, "c.out"), os.path.join(args.out, "rust.out")
    subprocess.run([exe, in_path, c_out], check=True)
    subprocess.run([args.rust_bin, in_path, rust_out], check=True)
    with open(c_out, "rb") as f:
        c_bytes = f.read()
    with open(rust_out, "rb") as f:
        rust_bytes = f.read()
    if c_bytes != rust_bytes:
        first = next((i for i, (a, b) in enumerate(zip(c_bytes, rust_bytes)) if a != b), min(len(c_bytes), len(rust_bytes)))
        frames_len = nbytes * args.iterations
        where = f"payload byte {first}" if first < frames_len else f"decoded value {(first - frames_len) // 8}"
        sys.exit(f"bench_codec: C and Rust outputs differ ({len(c_bytes)} vs {len(rust_bytes)} bytes), first at {where}")
    print(f"identical: {args.iterations * len(db.messages)} payloads and {args.iterations * values} decoded values")
    if args.check:
        return

    c_ir = callgrind_instructions([exe, in_path, c_out], "codec_workload", args.out)
    rust_ir = callgrind_instructions([args.rust_bin, in_path, rust_out], "*codec_workload*", args.out)
    per_c, per_rust = c_ir / args.iterations, rust_ir / args.iterations
    n = len(db.messages)
    print("instructions per iteration (encode + E2E + check + decode of all messages; callgrind):")
    print(f"  cantools generate_c_source, gcc -O2: {per_c:8.0f}  ({per_c / n:.0f} per message)")
    print(f"  dbc generated Rust, release:         {per_rust:8.0f}  ({per_rust / n:.0f} per message)")
    print(f"  ratio Rust / C: {per_rust / per_c:.2f}")


if __name__ == "__main__":
    main()
