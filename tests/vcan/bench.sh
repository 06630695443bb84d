#!/bin/bash
# Issue 12's lockstep benchmark over vcan0, inside the VM: `tools/bench-vcan` runs it as
# `tests/vcan/run tests/vcan/bench.sh`. Side by side, rounds interleaved:
# - the C baseline (target/vcan-bench/vcan-pingpong: the same frames per step, one write/read per
#   frame, and batched with sendmmsg/recvmmsg);
# - hilbench + regen-ecu as two processes, SCENARIO in lockstep (frames.log recorded), this build
#   and, if BASE_DIR names a folder holding another build's hilbench and regen-ecu, that one;
# each with both processes on one vCPU (taskset -c 0), on a vCPU each (plant 0, controller 1), and
# unpinned.
# and, for scale, the same scenario in one process on the virtual bus (no link at all: what the
# simulation's own computation costs under emulation, where floating point is done in software).
# Prints every run, then the medians in µs per 1 ms step and the ratios to the C baseline.
# Arguments (the VM passes no environment): [SCENARIO (ece15) [ROUNDS (3) [C_STEPS (20000) [BASE_DIR]]]].
set -u
B=target/release
S=${1:-ece15}
ROUNDS=${2:-3}
N=${3:-20000}
BASE=${4:-}
T=${TMPDIR:-/tmp}
res=$T/bench-results.txt
: > "$res"
builds=("now:$B")
[ -n "$BASE" ] && builds+=("base:$BASE")

lockstep() { # lockstep DIR PLANT_CPUS ECU_CPUS: one two-process run; prints µs per step
    local dir=$1 pb=() pe=() ecu
    [ -n "$2" ] && pb=(taskset -c "$2") && pe=(taskset -c "$3")
    "${pe[@]}" "$dir/regen-ecu" --iface vcan0 --lockstep > "$T/ecu.log" 2>&1 & ecu=$!
    if "${pb[@]}" "$dir/hilbench" run "scenarios/$S.toml" --bus socketcan:vcan0 --ecu external --out "$T/run" > "$T/run.log" 2>&1; then
        python3 -c "import json; t = json.load(open('$T/run/summary.json'))['timing']; print(f\"{1000 / t['speedup']:.1f}\")"
    else
        echo "FAIL"; tail -n 5 "$T/run.log" >&2
    fi
    kill -INT $ecu 2>/dev/null; wait $ecu 2>/dev/null
    rm -rf "$T/run"
}

inprocess() { # inprocess DIR: the scenario on the virtual bus, builtin controller; prints µs per step
    if "$1/hilbench" run "scenarios/$S.toml" --out "$T/run" > "$T/run.log" 2>&1; then
        python3 -c "import json; t = json.load(open('$T/run/summary.json'))['timing']; print(f\"{1000 / t['speedup']:.1f}\")"
    else
        echo "FAIL"; tail -n 5 "$T/run.log" >&2
    fi
    rm -rf "$T/run"
}

for r in $(seq 1 "$ROUNDS"); do
    for b in "${builds[@]}"; do
        name=${b%%:*} dir=${b#*:}
        us=$(inprocess "$dir")
        echo "round $r in-process hilbench($name) $S on the virtual bus: $us us per step"
        echo "in-process rust-$name $us" >> "$res"
    done
    for pin in one-cpu split unpinned; do
        case $pin in
            one-cpu) P=(taskset -c 0) cpus=(0 0) split=() ;;
            split) P=() cpus=(0 1) split=(-s) ;;
            unpinned) P=() cpus=("" "") split=() ;;
        esac
        for mode in plain batched; do
            flag=("${split[@]}"); [ $mode = batched ] && flag+=(-b)
            out=$("${P[@]}" target/vcan-bench/vcan-pingpong "${flag[@]}" -n "$N" vcan0)
            echo "round $r $pin C-$mode: $out"
            us=$(echo "$out" | sed -n 's/.* \([0-9.]*\) us per step.*/\1/p')
            echo "$pin C-$mode $us" >> "$res"
        done
        for b in "${builds[@]}"; do
            name=${b%%:*} dir=${b#*:}
            us=$(lockstep "$dir" "${cpus[@]}")
            echo "round $r $pin hilbench+regen-ecu($name) $S: $us us per step"
            echo "$pin rust-$name $us" >> "$res"
        done
    done
done

python3 - "$res" "$S" <<'PY'
import statistics, sys
from collections import defaultdict
runs = defaultdict(list)
for line in open(sys.argv[1]):
    pin, what, us = line.split()
    if us != "FAIL":
        runs[(pin, what)].append(float(us))
print(f"\nmedians, µs per 1 ms step (lockstep over vcan0; {sys.argv[2]} for hilbench + regen-ecu):")
for pin in ("in-process", "one-cpu", "split", "unpinned"):
    base = statistics.median(runs[(pin, "C-batched")]) if (pin, "C-batched") in runs else None
    plain = statistics.median(runs[(pin, "C-plain")]) if (pin, "C-plain") in runs else None
    for (p, what), v in sorted(runs.items()):
        if p != pin or not v:
            continue
        m = statistics.median(v)
        ratio = f"{m / base:.2f}x C batched, {m / plain:.2f}x C plain" if base and plain else ""
        print(f"  {pin:9} {what:18} {m:8.1f}  ({1000 / m:.2f}x real time; {len(v)} runs) {ratio}")
PY
