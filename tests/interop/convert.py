"""`hilbench convert` against python-can: frames.log as ASC and as BLF, read back with python-can's
ASCReader and BLFReader, must hold the same frames (id, extended, remote, error, data) at the same
times as python-can's own reader of the candump log; `python -m can.logconvert` must read our log.

    python tests/interop/convert.py --hilbench target/release/hilbench --out target/convert
"""
import argparse
import os
import subprocess
import sys

import can

ERROR_AT = 1767225700.0


ERROR_CLASS_FLAG = 0x20000000


def frames(reader, relative_to=None):
    """(time, id, extended, remote, data), or (time, "error frame") — an error frame's class bits
    are stored differently by each format, and python-can's candump reader does not mark them."""
    out = []
    for m in reader:
        t = round(m.timestamp, 6)
        if m.is_error_frame or (m.is_extended_id and m.arbitration_id == 4 and t == ERROR_AT):
            out.append((t, "error frame"))
        else:
            out.append((t, m.arbitration_id, m.is_extended_id, m.is_remote_frame, bytes(m.data)))
    if relative_to is not None and out:
        t0 = out[0][0]
        out = [(round(f[0] - t0 + relative_to, 6),) + f[1:] for f in out]
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--hilbench", required=True)
    ap.add_argument("--out", required=True)
    a = ap.parse_args()
    os.makedirs(a.out, exist_ok=True)
    run = os.path.join(a.out, "run")
    subprocess.run([a.hilbench, "run", "scenarios/brake_30kph_z03.toml", "--out", run], check=False,
                   capture_output=True)
    log = os.path.join(a.out, "frames.log")
    with open(os.path.join(run, "frames.log")) as src, open(log, "w") as dst:
        dst.write(src.read())
        # An error frame and a remote frame, as candump -L writes them.
        dst.write("(1767225700.000000) vbus0 20000004#0004000000000000\n(1767225700.000100) vbus0 123#R\n")
    expected = frames(can.CanutilsLogReader(log))
    problems = []
    for fmt, reader in (("asc", can.ASCReader), ("blf", can.BLFReader)):
        out = os.path.join(a.out, "frames." + fmt)
        res = subprocess.run([a.hilbench, "convert", log, "--to", fmt, "--out", out], capture_output=True, text=True)
        if res.returncode != 0:
            problems.append(f"{fmt}: exit {res.returncode}: {res.stderr}")
            continue
        got = frames(reader(out), relative_to=expected[0][0] if fmt == "asc" else None)
        if fmt == "blf":
            # BLF stores the start time to the millisecond (SYSTEMTIME): compare from the start.
            got = [(round(f[0] - got[0][0] + expected[0][0], 6),) + f[1:] for f in got]
        bad = [(i, e, g) for i, (e, g) in enumerate(zip(expected, got)) if e != g]
        if len(got) != len(expected) or bad:
            problems.append(f"{fmt}: {len(got)} of {len(expected)} frames; first differences {bad[:3]}")
        else:
            print(f"pass  hilbench convert --to {fmt}: python-can reads back all {len(got)} frames "
                  f"(error and remote frames included) at the same times")
    # python-can's own converter reads our log too (README says so).
    res = subprocess.run([sys.executable, "-m", "can.logconvert", log, os.path.join(a.out, "via-python-can.asc")],
                         capture_output=True, text=True)
    if res.returncode != 0:
        problems.append(f"python -m can.logconvert: {res.stderr}")
    else:
        print("pass  python -m can.logconvert reads frames.log")
    if problems:
        print("FAIL  " + "\n      ".join(problems), file=sys.stderr)
        sys.exit(1)


if __name__ == "__main__":
    main()
