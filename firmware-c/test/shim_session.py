#!/usr/bin/env python3
"""A bench stand-in that holds regen-ecu-c (the C template's SocketCAN shim) to the session protocol
of message set 2.0 over a real SocketCAN interface (vcan0 in tests/vcan/run's VM), one shim process
for every run, as a suite uses a board:

1. EcuInfo Idle arrives unasked, every 20 ms.
2. Session 1, lockstep: PlantSession Start every 20 ms until EcuInfo Ready echoes it; 300 steps of
   the plant's frames and PlantStep; each answered EcuBrake / EcuStatus on their multiples and
   EcuFast last echoing the step, every counter from 0; a repeated tick and an out-of-sequence tick
   are not answered (the next good tick's answer is the next frame); LastStep answered, then Idle.
3. Session 2, the same run: its answers are session 1's byte for byte (run state reset on Start).
4. Session 3 asks for session protocol 1: Refused, echoing 3.
5. Session 4, real time at 4 ms: Ready; the first measurement starts EcuFast on the shim's clock
   (StepEcho 0); Abort ends it.
6. Session 5, real time: the bench goes silent; the shim is Idle again after 1 s on its own.
The shim runs with --sessions 4 and must exit 0 after the fourth session ends, with its summary.

usage: shim_session.py --shim build/host/regen-ecu-c --dbc ../dbc/regen.dbc [--iface vcan0]
Needs python-can and cantools (tools/venv). Waits on frames, never on fixed sleeps: every wait has
a deadline and fails with what it was waiting for.
"""
import argparse
import subprocess
import sys
import time

import can
import cantools

PROTOCOL = (2, 0)
# Deadlines only catch a hang: under TCG on a loaded machine the guest can be very slow.
DEADLINE_S = 30.0


class Failed(Exception):
    pass


def crc8(data):
    """AUTOSAR E2E Profile 1: CRC-8 0x1D from 0x00, no final XOR (message set 2.0)."""
    crc = 0x00
    for b in data:
        crc ^= b
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1D) & 0xFF if crc & 0x80 else (crc << 1) & 0xFF
    return crc


def protect(frame_id, data, counter):
    data = bytearray(data)
    data[1] = (data[1] & 0xF0) | counter
    data[0] = crc8(bytes([frame_id & 0xFF, frame_id >> 8]) + bytes(data[1:]))
    return bytes(data)


class Bench:
    def __init__(self, iface, db):
        self.bus = can.Bus(interface="socketcan", channel=iface, receive_own_messages=False)
        self.db = db
        self.counters = {}
        self.major, self.minor = (int(x) for x in db.version.split("."))

    def send(self, name, values, counter=None):
        m = self.db.get_message_by_name(name)
        raw = dict(Crc=0, AliveCounter=0, **values)
        data = m.encode(raw, scaling=False, strict=True)
        if counter is None:
            counter = self.counters.get(name, 0)
            self.counters[name] = (counter + 1) % 15
        self.bus.send(can.Message(arbitration_id=m.frame_id, data=protect(m.frame_id, data, counter),
                                  is_extended_id=False))

    def recv_until(self, pred, what, timeout_s=DEADLINE_S):
        """Frames until pred(msg) holds; returns (that message, every frame before it)."""
        deadline = time.monotonic() + timeout_s
        seen = []
        while True:
            left = deadline - time.monotonic()
            if left <= 0:
                last = [(hex(m.arbitration_id), self.decode(m)) for m in seen[-4:]]
                raise Failed(f"no {what} within {timeout_s} s (saw {len(seen)} frames; the last: {last})")
            m = self.bus.recv(timeout=left)
            if m is None:
                continue
            if pred(m):
                return m, seen
            seen.append(m)

    def decode(self, m):
        return self.db.decode_message(m.arbitration_id, m.data, decode_choices=False, scaling=False)

    def info(self, state, echo=None, what=""):
        def ok(m):
            if m.arbitration_id != 0x121:
                return False
            d = self.decode(m)
            return d["SessionState"] == state and (echo is None or d["SessionEcho"] == echo)
        m, _ = self.recv_until(ok, what or f"EcuInfo state {state} echo {echo}")
        d = self.decode(m)
        assert crc8(bytes([0x21, 0x01]) + bytes(m.data[1:])) == m.data[0], "EcuInfo CRC"
        assert (d["ProtocolMajor"], d["ProtocolMinor"]) == PROTOCOL, d
        assert (d["MsgSetMajor"], d["MsgSetMinor"]) == (self.major, self.minor), d
        return d

    def start(self, sid, lockstep, step_us=1000, protocol_major=PROTOCOL[0], expect="Ready"):
        """Start every 20 ms until EcuInfo answers it (Ready, or Refused)."""
        state = {"Ready": 1, "Refused": 3}[expect]
        self.counters["PlantSession"] = 0
        deadline = time.monotonic() + DEADLINE_S
        while time.monotonic() < deadline:
            self.send("PlantSession", dict(Command=0, SessionMode=int(lockstep), SessionId=sid, StepLength=step_us,
                                           ProtocolMajor=protocol_major, ProtocolMinor=0, MsgSetMajor=self.major,
                                           MsgSetMinor=self.minor))
            t_next = time.monotonic() + 0.02
            while time.monotonic() < t_next:
                m = self.bus.recv(timeout=max(0.0, t_next - time.monotonic()))
                if m is not None and m.arbitration_id == 0x121:
                    d = self.decode(m)
                    if d["SessionState"] == state and d["SessionEcho"] == sid:
                        return d
        raise Failed(f"session {sid} never answered {expect}")

    def measurements(self, k):
        """Step k's plant frames on their cycles (ms at 1 ms a step)."""
        self.send("PlantFast", dict(HallSector=1, MotorSpeed=600, ArmatureCurrent=0, DcLinkVoltage=720, BackEmf=540))
        if k % 10 == 0:
            self.send("PlantChassis", dict(WheelSpeedFront=6000, WheelSpeedRear=6000, LongAccel=-2000))
            self.send("PlantDriver", dict(BrakePedal=300 if k > 50 else 0, AccelPedal=0))
            self.send("PlantBattery", dict(Soc=6000, PackVoltage=7200, PackCurrent=0))
            self.send("PlantBms", dict(MaxChargeCurrent=5000, MaxDischargeCurrent=5000, PackTemperature=650))
        if k % 100 == 0:
            self.send("PlantStatus", dict(PlantMode=1, PlantSafeState=0, RunState=1, MsgSetMajor=self.major,
                                          MsgSetMinor=self.minor, SimTime=k))

    def tick(self, k, last=False, counter=None):
        self.send("PlantStep", dict(LastStep=int(last), Step=k), counter=counter)

    def answer(self, k):
        """Step k's answer: the frames up to its EcuFast, checked."""
        m, before = self.recv_until(lambda m: m.arbitration_id == 0x100, f"EcuFast answering step {k}")
        if k == 0:
            before = [f for f in before if f.arbitration_id != 0x121]  # Ready heartbeats until step 0
        d = self.decode(m)
        assert d["StepEcho"] == k & 0xFF, f"step {k}: EcuFast echoes {d['StepEcho']}"
        ids = [f.arbitration_id for f in before]
        want = ([0x110] if k % 10 == 0 else []) + ([0x120] if k % 20 == 0 else [])
        assert ids == want, f"step {k}: frames before EcuFast {[hex(i) for i in ids]}, expected {[hex(i) for i in want]}"
        for f in before + [m]:
            i = f.arbitration_id
            assert crc8(bytes([i & 0xFF, i >> 8]) + bytes(f.data[1:])) == f.data[0], f"step {k}: CRC of {i:#x}"
        return before + [m]


def lockstep_run(b, sid, steps):
    b.start(sid, lockstep=True)
    for name in ("PlantFast", "PlantChassis", "PlantDriver", "PlantBattery", "PlantBms", "PlantStatus", "PlantStep"):
        b.counters[name] = 0
    frames = []
    for k in range(steps):
        b.measurements(k)
        last = k == steps - 1
        b.tick(k, last=last)
        got = b.answer(k)
        if k == 0:
            assert all(f.data[1] & 0x0F == 0 for f in got), "step 0: every counter starts at 0"
        if k == 120:
            # The same tick again (its counter repeated) and a tick two steps ahead: neither is
            # answered, so the next answer is step 121's.
            b.tick(k, counter=b.counters["PlantStep"] - 1 if b.counters["PlantStep"] else 14)
            b.tick(k + 2)
        frames += [(f.arbitration_id, bytes(f.data)) for f in got]
    d = b.info(0, sid, f"EcuInfo Idle after session {sid}'s last step")
    assert d["TxErrorCount"] == 0 and d["RxErrorCount"] == 0 and d["CanBusState"] == 0, d
    return frames


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--shim", required=True)
    ap.add_argument("--dbc", required=True)
    ap.add_argument("--iface", default="vcan0")
    a = ap.parse_args()
    db = cantools.database.load_file(a.dbc)
    b = Bench(a.iface, db)
    shim = subprocess.Popen([a.shim, "--iface", a.iface, "--sessions", "4"], stderr=subprocess.PIPE, text=True)
    try:
        b.info(0, 0, "EcuInfo Idle at power-up")
        t0 = time.monotonic()
        b.info(0, 0, "a second EcuInfo Idle")
        period = time.monotonic() - t0
        print(f"1. EcuInfo Idle unasked (the next after {period * 1000:.0f} ms)")
        s1 = lockstep_run(b, 1, 300)
        print(f"2. session 1: 300 lockstep steps, {len(s1)} frames answered in order, a repeated and an "
              "out-of-sequence tick unanswered, Idle after LastStep")
        s2 = lockstep_run(b, 2, 300)
        assert s1 == s2, "session 2's frames differ from session 1's: run state was not reset"
        print(f"3. session 2: {len(s2)} frames, byte for byte session 1's")
        b.start(3, lockstep=True, protocol_major=1, expect="Refused")
        print("4. session 3 (protocol 1): Refused")
        b.start(4, lockstep=False, step_us=4000)
        b.counters = {}
        b.measurements(0)
        first, _ = b.recv_until(lambda m: m.arbitration_id == 0x100, "a real-time EcuFast")
        n = 0
        while n < 50:
            m, _ = b.recv_until(lambda m: m.arbitration_id == 0x100, "real-time EcuFast frames")
            assert b.decode(m)["StepEcho"] == 0
            n += 1
        # The kernel's receive timestamps: the shim's pace, not this script's.
        per = (m.timestamp - first.timestamp) / n
        b.send("PlantSession", dict(Command=2, SessionMode=0, SessionId=4, StepLength=4000, ProtocolMajor=2,
                                    ProtocolMinor=0, MsgSetMajor=b.major, MsgSetMinor=b.minor))
        b.info(0, 4, "EcuInfo Idle after Abort")
        print(f"5. session 4, real time at 4 ms: EcuFast on the shim's clock every {per * 1000:.1f} ms, Idle on Abort")
        b.start(5, lockstep=False)
        b.counters = {}
        b.measurements(0)
        first, _ = b.recv_until(lambda m: m.arbitration_id == 0x100, "session 5's first EcuFast")
        t_silent = first.timestamp  # the last plant frame went just before it
        m, _ = b.recv_until(lambda m: m.arbitration_id == 0x121 and b.decode(m)["SessionState"] == 0,
                            "EcuInfo Idle after 1 s of silence")
        # The shim's own clock decides; the kernel's timestamps measure it (not before 1 s).
        lost_after = m.timestamp - t_silent
        assert 0.95 < lost_after < 10.0, f"Idle after {lost_after:.2f} s of silence"
        print(f"6. session 5: Idle {lost_after:.2f} s after the bench went silent")
        rc = shim.wait(timeout=DEADLINE_S)
        err = shim.stderr.read()
        assert rc == 0, f"regen-ecu-c exit {rc}:\n{err}"
        assert "4 sessions joined, 1 refused, 4 ended (1 with the bench lost)" in err, err
        assert "2 PlantStep ticks repeated, 2 out of sequence" in err, err
        print("7. regen-ecu-c exited 0 after its fourth session:")
        print("\n".join("   " + line for line in err.strip().splitlines()))
    except (Failed, AssertionError) as e:
        if shim.poll() is None:
            shim.terminate()
        try:
            _, err = shim.communicate(timeout=DEADLINE_S)
        except subprocess.TimeoutExpired:
            shim.kill()
            _, err = shim.communicate()
        sys.exit(f"shim_session: {e}\nregen-ecu-c's stderr:\n{err}")
    finally:
        if shim.poll() is None:
            shim.terminate()
            shim.wait(timeout=DEADLINE_S)
        b.bus.shutdown()


if __name__ == "__main__":
    main()
