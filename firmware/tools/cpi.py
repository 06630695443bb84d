#!/usr/bin/env python3
"""Cycles of the firmware's control steps on a Cortex-M4 at 168 MHz, estimated from an instruction
trace, and where they go.

QEMU runs the profile image (firmware/src/profile.rs) with `-singlestep -d exec,nochain`: one
log line per executed instruction, its address. Between the markers regen_trace_begin and
regen_trace_end are 30 node steps; each node step (its input frames decoded and supervised, the
controller, its frames encoded) runs from regen_trace_step to regen_trace_pause. Each executed instruction is priced with the Cortex-M4's
cycle table (ARM DDI 0439B, Cortex-M4 TRM r0p1, table 3-1 for the integer instructions and table
7-1 for the FPU's), which assumes zero-wait memory, under two models:

  low   P = 1 (a taken branch refills the pipeline in one cycle, its best case), neighbouring
        single loads/stores pipelined to one cycle each, IT folded, UDIV/SDIV 2 cycles;
        instructions always fetched without a wait (a perfect flash accelerator).
  high  P = 3 (the worst refill), every load/store single 2 cycles, IT one cycle, UDIV/SDIV 12,
        and instruction fetch through a model of the STM32F4's ART accelerator (RM0390 3.4.2:
        64 lines of 128 bits; modelled fully associative, least recently used) with flash at 5
        wait states: a line not in the cache costs 5 cycles when reached by a branch, and
        max(0, 6 - cycles spent in the previous line) when reached sequentially (the prefetch
        buffer fetches the next line while the current one runs). Literal-pool loads go through
        the 8-line data cache the same way; other data loads are not modelled (the step's data
        is in SRAM, zero-wait, apart from constant tables, which are few and small).

Usage: cpi.py ELF TRACE [--pil-worst INSTRUCTIONS]
Prints per-step instructions and cycles, the worst step, the instruction mix, the division and
soft-float instructions executed, and the functions the worst step spends its cycles in.
"""
import bisect
import collections
import re
import subprocess
import sys

CORE_HZ = 168e6
STEP_S = 1e-3

FP_3 = ("vmla", "vmls", "vnmla", "vnmls", "vfma", "vfms", "vfnma", "vfnms")
FP_14 = ("vdiv", "vsqrt")
BRANCH = re.compile(r"(b|bl|bx|blx|cbz|cbnz)(eq|ne|cs|hs|cc|lo|mi|pl|vs|vc|hi|ls|ge|lt|gt|le)?")
SOFT_F64 = re.compile(r"__aeabi_(d[a-z0-9]+|[a-z0-9]*2d)\b|__[a-z]*df[0-9]?\b|__[a-z]*df[a-z]+[0-9]?\b")


def disassemble(elf):
    """address -> (mnemonic, operands, size)"""
    raw = subprocess.run(["arm-none-eabi-objdump", "-d", elf], capture_output=True, text=True, check=True).stdout
    insns = {}
    for line in raw.splitlines():
        m = re.match(r"^\s+([0-9a-f]+):\t([0-9a-f]{4})( [0-9a-f]{4})?\s*\t(\S+)\s*(.*)$", line)
        if m:
            ops = m.group(5).split("@")[0].strip()
            insns[int(m.group(1), 16)] = (m.group(4).lower(), ops, 4 if m.group(3) else 2)
    return insns


def symbols(elf):
    out = subprocess.run(["arm-none-eabi-nm", "-C", "-n", "-S", elf], capture_output=True, text=True, check=True).stdout
    syms = []
    for line in out.splitlines():
        p = line.split(None, 3)
        if len(p) == 4 and p[2] in "tTwW":
            syms.append((int(p[0], 16), int(p[1], 16), p[3]))
    return syms


def reg_count(ops):
    m = re.search(r"\{([^}]*)\}", ops)
    if not m:
        return 1
    n = 0
    for part in m.group(1).split(","):
        part = part.strip()
        r = re.match(r"([rsd])(\d+)-[rsd](\d+)", part)
        if r:
            k = int(r.group(3)) - int(r.group(2)) + 1
            n += 2 * k if r.group(1) == "d" else k
        elif part:
            n += 2 if part.startswith("d") else 1
    return n


def classify(mn, ops):
    """(kind, cycles low, cycles high) before branch refills and fetch waits; kind is load,
    store (single transfers, which pipeline with each other), it, or other."""
    head = re.sub(r"\.(n|w)$", "", mn).split(".")[0]
    if re.fullmatch(r"it[te]{0,3}", head):
        return ("it", 0, 1)
    if head.startswith("v"):
        if head.startswith(FP_14):
            return ("other", 14, 14)
        if head.startswith(FP_3):
            return ("other", 3, 3)
        double = ".64" in mn or ops.startswith("d")
        if head.startswith("vldr"):
            return ("load", 3 if double else 2, 3 if double else 2)
        if head.startswith("vstr"):
            return ("store", 3 if double else 2, 3 if double else 2)
        if head.startswith(("vldm", "vpop", "vstm", "vpush")):
            n = 1 + reg_count(ops)
            return ("other", n, n)
        if head.startswith("vmov") and re.match(r"[rd]\d+, [rd]\d+, ", ops + ", "):
            return ("other", 2, 2)
        return ("other", 1, 1)
    if BRANCH.fullmatch(head):
        return ("other", 1, 1)
    if head.startswith(("tbb", "tbh")):
        return ("other", 2, 2)
    if head.startswith(("udiv", "sdiv")):
        return ("other", 2, 12)
    if head.startswith(("ldm", "pop", "stm", "push")):
        n = 1 + reg_count(ops)
        return ("other", n, n)
    if head.startswith(("ldrd", "strd")):
        return ("other", 3, 3)
    if head.startswith("ldr"):
        return ("load", 2, 2)
    if head.startswith("str"):
        return ("store", 2, 2)
    return ("other", 1, 1)


class Lru:
    def __init__(self, lines):
        self.lines, self.d = lines, collections.OrderedDict()

    def touch(self, tag):
        hit = tag in self.d
        if hit:
            self.d.move_to_end(tag)
        else:
            self.d[tag] = True
            if len(self.d) > self.lines:
                self.d.popitem(last=False)
        return hit


def main():
    args = sys.argv[1:]
    pil_worst = None
    if "--pil-worst" in args:
        i = args.index("--pil-worst")
        pil_worst = float(args[i + 1])
        del args[i:i + 2]
    elf, trace = args
    insns = disassemble(elf)
    syms = symbols(elf)
    starts = [s[0] for s in syms]

    def func(a):
        i = bisect.bisect_right(starts, a) - 1
        if i >= 0 and a < syms[i][0] + max(syms[i][1], 2):
            return syms[i][2]
        return f"(no symbol, after {syms[i][2][:60]})" if i >= 0 else "?"

    names = ("regen_trace_begin", "regen_trace_step", "regen_trace_pause", "regen_trace_end")
    marks = {name: addr for addr, _, name in syms if name in names}
    if len(marks) != len(names):
        sys.exit(f"cpi.py: the trace markers are missing from {elf} (build with --features profile)")
    pcs = []
    pat = re.compile(rb"^Trace \d+: 0x[0-9a-f]+ \[[0-9a-f]+/([0-9a-f]+)/")
    with open(trace, "rb") as f:
        for line in f:
            m = pat.match(line)
            if m:
                pcs.append(int(m.group(1), 16))
    try:
        b = pcs.index(marks["regen_trace_begin"])
        e = pcs.index(marks["regen_trace_end"], b)
    except ValueError:
        sys.exit(f"cpi.py: the trace ({len(pcs)} instructions) does not reach both markers")
    window = pcs[b:e]
    unknown = sum(1 for a in window if a not in insns)
    if unknown:
        sys.exit(f"cpi.py: {unknown} traced addresses are not instructions of {elf}: wrong ELF?")

    icache, dcache = Lru(64), Lru(8)
    steps = []  # per step: dict
    cur = None
    prev_kind = None
    line_cycles, prev_line = 0, None
    mix = collections.Counter()
    funcs = collections.Counter()
    counting = False
    for n, a in enumerate(window):
        if a == marks["regen_trace_step"]:
            cur = {"insns": 0, "low": 0, "high": 0, "vdiv": 0, "softf64": 0}
            funcs = collections.Counter()
            counting = True
        elif a == marks["regen_trace_pause"] and cur is not None:
            cur["funcs"] = funcs
            steps.append(cur)
            counting = False
        mn, ops, size = insns[a]
        kind, lo, hi = classify(mn, ops)
        nxt = window[n + 1] if n + 1 < len(window) else a + size
        taken = nxt != a + size
        if taken:
            # Any change of flow (branch, BX, POP or LDR into the PC) refills the pipeline: P.
            lo += 1
            hi += 3
        if kind in ("load", "store") and prev_kind in ("load", "store"):
            lo = 1
        if kind == "load" and "[pc" in ops:
            m = re.search(r"\[pc, #(-?\d+)\]", ops)
            addr = ((a + 4) & ~3) + (int(m.group(1)) if m else 0)
            if not dcache.touch(addr >> 4):
                hi += 5
        # Instruction fetch through the ART (high model only).
        tag = a >> 4
        if tag != prev_line:
            if not icache.touch(tag):
                sequential = prev_line is not None and tag == prev_line + 1
                hi += max(0, 6 - line_cycles) if sequential else 5
            prev_line, line_cycles = tag, 0
        line_cycles += hi
        prev_kind = kind
        mix[re.sub(r"\.(n|w)$", "", mn).split(".")[0]] += 1
        if counting:
            cur["insns"] += 1
            cur["low"] += lo
            cur["high"] += hi
            f = func(a)
            funcs[f] += hi
            if mn.startswith("vdiv") or mn.startswith("vsqrt"):
                cur["vdiv"] += 1
            if SOFT_F64.search(f):
                cur["softf64"] += 1
    if not steps:
        sys.exit("cpi.py: no step markers in the trace window")
    total = {k: sum(s[k] for s in steps) for k in ("insns", "low", "high", "vdiv", "softf64")}
    worst = max(range(len(steps)), key=lambda i: steps[i]["high"])
    w = steps[worst]
    budget = CORE_HZ * STEP_S
    print(f"traced {len(steps)} node steps, {total['insns']} instructions "
          f"(QEMU -singlestep, {len(pcs)} instructions in the whole trace)")
    print(f"CPI over them: low {total['low'] / total['insns']:.2f}, high {total['high'] / total['insns']:.2f} "
          "(cycle model: Cortex-M4 TRM tables 3-1/7-1; see firmware/tools/cpi.py)")
    print(f"VDIV/VSQRT executed: {total['vdiv']} ({total['vdiv'] / len(steps):.1f} a step); "
          f"instructions in soft-float double routines: {total['softf64']}")
    print(f"worst traced step: #{worst}, {w['insns']} instructions, {w['low']}-{w['high']} cycles "
          f"= {100 * w['low'] / budget:.1f}-{100 * w['high'] / budget:.1f} % of 1 ms at 168 MHz")
    for i, s in enumerate(steps):
        print(f"  step {i:2}: {s['insns']:6} instructions, cycles {s['low']:6}-{s['high']:6} (CPI {s['high'] / max(1, s['insns']):.2f})")
    print("worst step, cycles (high model) by function:")
    for f, c in w["funcs"].most_common(12):
        print(f"  {c:6}  {100 * c / w['high']:4.1f} %  {f[:110]}")
    print("instruction mix over the traced steps (top 15):")
    print("  " + ", ".join(f"{k} {v}" for k, v in mix.most_common(15)))
    if pil_worst is not None:
        cpi_hi = w["high"] / w["insns"]
        cpi_lo = w["low"] / w["insns"]
        print(f"PIL's worst step, {pil_worst:.0f} instructions, at the worst traced step's CPI "
              f"{cpi_lo:.2f}-{cpi_hi:.2f}: {pil_worst * cpi_lo:.0f}-{pil_worst * cpi_hi:.0f} cycles = "
              f"{100 * pil_worst * cpi_lo / budget:.1f}-{100 * pil_worst * cpi_hi / budget:.1f} % of 1 ms at 168 MHz")


if __name__ == "__main__":
    main()
