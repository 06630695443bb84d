#!/usr/bin/env python3
"""Holds the recording fake of driverlib (test/c2000_fake/driverlib.h) to C2000Ware's own headers, so
the board layer tested against the fake calls the real API:

- every CAN_* function the fake declares is declared by each device's driverlib/<device>/driverlib/
  can.h (extern or static inline), and the compiler finds the two declarations compatible (the fake's
  header and TI's prototypes in one translation unit: a conflicting declaration is an error);
- every constant the fake defines (flags, status bits, CANA_BASE) has TI's value, following TI's
  macros through can.h, inc/hw_can.h and inc/hw_memmap.h.

usage: check_driverlib.py C2000WARE FAKE_H CC [DEVICE...]
C2000WARE is a checkout of github.com/TexasInstruments/c2000ware-core-sdk (or an install of
C2000Ware); DEVICE defaults to every device directory with a driverlib can.h. Not in CI: the project
has no copy of C2000Ware. Exit 0 when every device agrees, 1 with each difference named.
"""
import os
import re
import subprocess
import sys
import tempfile

PROTO = re.compile(r"(?:extern\s+)?(?:static\s+inline\s+)?\b(void|bool|uint16_t|uint32_t)\s+(CAN_\w+)\s*\(([^)]*)\)\s*[;{]")
DEFINE = re.compile(r"^\s*#define\s+(\w+)\s+(.+?)\s*(?://.*)?$", re.M)


def strip_comments(text):
    text = re.sub(r"/\*.*?\*/", " ", text, flags=re.S)
    return re.sub(r"//[^\n]*", " ", text)


def prototypes(text):
    out = {}
    for ret, name, args in PROTO.findall(strip_comments(text)):
        out[name] = f"{ret} {name}({' '.join(args.split())})"
    return out


def defines(*texts):
    d = {}
    for t in texts:
        for name, value in DEFINE.findall(t):
            d.setdefault(name, value.strip())
    return d


def value(name, table, depth=0):
    v = table.get(name)
    if v is None or depth > 8:
        return None
    v = re.sub(r"//.*", "", v).strip()
    v = v.strip("()").strip()
    v = re.sub(r"\b(0[xX][0-9a-fA-F]+|\d+)[uUlL]+\b", r"\1", v)
    if re.fullmatch(r"0[xX][0-9a-fA-F]+|\d+", v):
        return int(v, 0)
    if re.fullmatch(r"\w+", v):
        return value(v, table, depth + 1)
    return None


def main():
    if len(sys.argv) < 4:
        sys.exit(__doc__)
    root, fake_h, cc = sys.argv[1:4]
    fake = open(fake_h).read()
    fake_protos = prototypes(fake)
    fake_consts = {n: value(n, defines(fake)) for n, _ in DEFINE.findall(fake)
                   if n.startswith(("CAN_", "CANA_", "CANB_")) and not n.startswith("REGEN")}
    libdir = os.path.join(root, "driverlib")
    devices = sys.argv[4:] or sorted(d for d in os.listdir(libdir)
                                     if os.path.isfile(os.path.join(libdir, d, "driverlib", "can.h")))
    bad = 0
    for dev in devices:
        base = os.path.join(libdir, dev, "driverlib")
        can_h = open(os.path.join(base, "can.h")).read()
        inc = [open(os.path.join(base, "inc", f)).read() for f in ("hw_can.h", "hw_memmap.h")
               if os.path.isfile(os.path.join(base, "inc", f))]
        real = prototypes(can_h)
        table = defines(can_h, *inc)
        problems = [f"{n} is not in {dev}'s can.h" for n in fake_protos if n not in real]
        absent = []
        for n, v in fake_consts.items():
            rv = value(n, table)
            if rv is None and n.endswith("_BASE"):
                absent.append(n)  # a part with one CAN module has no CANB_BASE
            elif rv is None:
                problems.append(f"{n}: no value in {dev}'s headers")
            elif rv != v:
                problems.append(f"{n}: fake {v:#x}, {dev} {rv:#x}")
        with tempfile.TemporaryDirectory() as tmp:
            src = os.path.join(tmp, "sig.c")
            with open(src, "w") as f:
                f.write('#include "driverlib.h"\n')
                for n in fake_protos:
                    if n in real:
                        f.write(f"extern {real[n]};\n")
            r = subprocess.run([cc, "-std=c99", "-fsyntax-only", "-Werror", "-I", os.path.dirname(fake_h), src],
                               capture_output=True, text=True)
            if r.returncode != 0:
                problems.append("declarations conflict:\n" + r.stderr)
        if problems:
            bad += 1
            print(f"{dev}: " + "; ".join(problems))
        else:
            print(f"{dev}: {len(fake_protos)} functions and {len(fake_consts) - len(absent)} constants as the fake "
                  f"declares them" + (f" ({', '.join(absent)}: not on this part)" if absent else ""))
    sys.exit(1 if bad else 0)


if __name__ == "__main__":
    main()
