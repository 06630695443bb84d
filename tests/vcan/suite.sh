#!/bin/bash
# The SocketCAN tests, run by tools/test as `tests/vcan/run tests/vcan/suite.sh` (vcan0 and vcan1
# exist; the release binaries are built beforehand; results go to $VCAN_OUT). Exit 0 if all pass.
set -u
B=target/release
O=${VCAN_OUT:?run me through tests/vcan/run}
failures=0
# candump must keep up with 3 600 frames/s under emulation: give its socket a large buffer.
sysctl -qw net.core.rmem_max=33554432 net.core.rmem_default=8388608 2>/dev/null || true
pass() { echo "pass  $1"; }
fail() { echo "FAIL  $1"; shift; for f in "$@"; do [ -f "$f" ] && tail -n 25 "$f" | sed 's/^/      /'; done; failures=$((failures + 1)); }
stop() { kill -INT "$1" 2>/dev/null; wait "$1" 2>/dev/null; }

# 1. The transport conformance body over vcan0.
if $B/examples/link_conformance --iface vcan0 > "$O/conformance.log" 2>&1; then pass "transport conformance over vcan0"; else fail "transport conformance over vcan0" "$O/conformance.log"; fi

# 2. hilbench and regen-ecu as two processes: ECE-15 in lockstep, the same metrics as on the
#    virtual bus; candump captures the traffic meanwhile.
$B/hilbench run scenarios/ece15.toml --out "$O/ece15_virtual" > "$O/ece15_virtual.log" 2>&1
candump -d -r 33554432 -L vcan0 > "$O/candump.log" 2> "$O/candump.err" & dump=$!
$B/regen-ecu --iface vcan0 --lockstep > "$O/ecu_lockstep.log" 2>&1 & ecu=$!
sleep 0.5
if $B/hilbench run scenarios/ece15.toml --bus socketcan:vcan0 --ecu external --out "$O/ece15_vcan" > "$O/ece15_vcan.log" 2>&1; then rc=0; else rc=$?; fi
stop $ecu
sleep 0.3; kill $dump 2>/dev/null; wait $dump 2>/dev/null
if [ $rc = 0 ] && python3 - "$O/ece15_virtual/summary.json" "$O/ece15_vcan/summary.json" > "$O/compare.log" 2>&1 <<'PY'
import json, sys
a, b = (json.load(open(p)) for p in sys.argv[1:3])
keys = [("distance_m",), ("energy", "braking_j"), ("energy", "regen_j"), ("energy", "friction_j"), ("energy", "recovery_ratio"),
        ("soc", "end"), ("max_front_slip",), ("max_front_lock_s",), ("charge_limit_exceeded_s",)]
bad = []
for k in keys:
    va, vb = a, b
    for p in k:
        va, vb = va[p], vb[p]
    print(".".join(k), va, vb)
    if va != vb:
        bad.append(k)
sys.exit(1 if bad or not b["passed"] else 0)
PY
then pass "ECE-15 lockstep, hilbench + regen-ecu over vcan0: metrics identical to the virtual bus ($(grep -o '[0-9]*× real time' "$O/ece15_vcan.log"))"; else fail "ECE-15 lockstep over vcan0" "$O/ece15_vcan.log" "$O/compare.log" "$O/ecu_lockstep.log"; fi

# 3. candump's capture is the bench's frames.log, frame for frame, and decodes with the DBC. A third
#    socket on vcan sees each sender's frames in order, but no global order between two senders on
#    an SMP guest (each frame is delivered on its sender's CPU), so the capture is compared as a
#    multiset: no captured frame absent from frames.log, and nothing missing but the frames candump
#    itself reports dropped (-d: the kernel's overflow counter for its socket). Every frame carries
#    its own alive counter and CRC, so equal multisets mean the same traffic.
if python3 - "$O/candump.log" "$O/ece15_vcan/frames.log" > "$O/capture.log" 2>&1 <<'PY'
import re, sys
from collections import Counter
cap, drops = [], 0
for line in open(sys.argv[1]):
    m = re.search(r"total drops (\d+)", line)
    if m:
        drops = max(drops, int(m.group(1)))
    elif line.strip():
        cap.append(line.split()[2])
log = [l.split()[2] for l in open(sys.argv[2]) if l.strip()]
extra = Counter(cap) - Counter(log)
missing = sum((Counter(log) - Counter(cap)).values())
moved = sum(a != b for a, b in zip(cap, log))
print(f"{len(cap)} captured + {drops} dropped by candump = {len(cap) + drops} of {len(log)} logged; {moved} positions differ in order")
if extra:
    print("captured but never logged:", list(extra)[:5])
sys.exit(0 if not extra and missing == drops else 1)
PY
then
    grep -v DROPCOUNT "$O/candump.log" > "$O/candump_frames.log"
    $B/hilbench decode "$O/candump_frames.log" > "$O/capture.jsonl" 2> "$O/capture_decode.err"
    if [ ! -s "$O/capture_decode.err" ] && ! grep -q '"message":null' "$O/capture.jsonl"; then
        pass "candump capture matches frames.log ($(head -1 "$O/capture.log")) and every frame decodes"
    else fail "every captured frame decodes" "$O/capture_decode.err"; fi
else fail "candump capture matches frames.log" "$O/capture.log" "$O/candump.err"; fi

# 4. A log replayed by canplayer is read back by the bench's decoder.
$B/hilbench run scenarios/brake_30kph_z03.toml --out "$O/replay_src" > /dev/null 2>&1
candump -d -r 33554432 -L vcan1 > "$O/replayed.log" 2>/dev/null & dump=$!
sleep 0.3
canplayer -I "$O/replay_src/frames.log" vcan1=vbus0
sleep 0.5; kill $dump 2>/dev/null; wait $dump 2>/dev/null
$B/hilbench decode "$O/replay_src/frames.log" > "$O/replay_src.jsonl" 2>/dev/null
$B/hilbench decode "$O/replayed.log" > "$O/replayed.jsonl" 2>/dev/null
if python3 - "$O/replay_src.jsonl" "$O/replayed.jsonl" > "$O/replay.log" 2>&1 <<'PY'
import json, sys
a, b = ([ (o["message"], o.get("signals")) for o in map(json.loads, open(p))] for p in sys.argv[1:3])
print(len(a), "logged,", len(b), "replayed")
sys.exit(0 if a == b and a else 1)
PY
then pass "canplayer replay read back by hilbench decode ($(head -1 "$O/replay.log"))"; else fail "canplayer replay" "$O/replay.log"; fi

# 5. A short real-time run with regen-ecu free-running completes and reports its timing.
$B/regen-ecu --iface vcan0 > "$O/ecu_rt.log" 2>&1 & ecu=$!
if $B/hilbench run scenarios/brake_30kph_z03.toml --mode realtime --bus socketcan:vcan0 --ecu external --out "$O/rt" > "$O/rt.log" 2>&1 \
    && python3 -c "import json,sys; t=json.load(open('$O/rt/summary.json'))['timing']; print('p50', t['latency_p50_us'], 'us, p99', t['latency_p99_us'], 'us, max', t['latency_max_us'], 'us, overruns', t['overruns'], ', late commands', t['late_commands']); sys.exit(0 if t['latency_p99_us'] is not None else 1)" > "$O/rt_timing.log" 2>&1
then pass "real-time run over vcan0 with regen-ecu: $(cat "$O/rt_timing.log")"; else fail "real-time run over vcan0" "$O/rt.log" "$O/rt_timing.log"; fi
stop $ecu

# 6a. regen-ecu killed mid-run in lockstep: the run ends with exit 2 and says why.
$B/regen-ecu --iface vcan0 --lockstep > "$O/ecu_kill.log" 2>&1 & ecu=$!
sleep 0.3
$B/hilbench run scenarios/ece15.toml --bus socketcan:vcan0 --ecu external --out "$O/killed" > "$O/killed.log" 2>&1 & bench=$!
sleep 3; kill -9 $ecu; wait $ecu 2>/dev/null
wait $bench; rc=$?
if [ $rc = 2 ] && grep -q "no EcuFast answering step" "$O/killed.log" && python3 -c "import json,sys; s=json.load(open('$O/killed/summary.json')); sys.exit(0 if s['aborted'] and not s['passed'] else 1)"; then
    pass "regen-ecu killed in lockstep: exit 2, $(grep -o 'no EcuFast answering step [0-9]*' "$O/killed.log")"
else fail "regen-ecu killed in lockstep (exit $rc)" "$O/killed.log"; fi

# 6b. Killed in real time: the plant detects the silence, reaches its safe state, stops the car.
$B/regen-ecu --iface vcan0 > "$O/ecu_kill_rt.log" 2>&1 & ecu=$!
$B/hilbench run tests/vcan/kill_realtime.toml --mode realtime --bus socketcan:vcan0 --ecu external --out "$O/killed_rt" > "$O/killed_rt.log" 2>&1 & bench=$!
sleep 1.5; kill -9 $ecu; wait $ecu 2>/dev/null
if wait $bench; then pass "regen-ecu killed in real time: plant safe state reached, car stopped"; else fail "regen-ecu killed in real time" "$O/killed_rt.log"; fi

echo "$failures SocketCAN check(s) failed"
[ $failures = 0 ]
