#!/usr/bin/env python3
"""Fails on any loop in the firmware's source that could wait for ever.

A register poll that never ends (`while FLAG == 0 {}`) hangs a board silently when the hardware
it waits for is missing: no crystal, no transceiver, a peripheral without its clock. The rule
this checks, over every .rs file of firmware/src and firmware/board-logic/src:

- a `while` loop with an empty body is refused outright: it can only be a spin on a condition
  (use `board_logic::wait::wait_until`, which has a deadline and a poll cap);
- every other `while` and every `loop` must say why it ends, or why it must not, in a comment on
  its line or in the comment right above it: `// bounded: <why>` or `// forever: <why>` (the main
  loop; a halt);
- `for` loops are bounded by their iterator and need nothing.

It is a reviewer's rule, made mechanical: the comment cannot prove the bound, but a loop without
one cannot get in unnoticed. tools/firmware boot-check is the proof for the boot path: it boots
the NUCLEO image in an emulator that has none of its peripherals, and every wait must give up.

Usage: check-waits.py [--self-test] [DIR...]  (default: firmware/src firmware/board-logic/src)
"""
import pathlib
import re
import sys

KEYWORD = re.compile(r"\b(while|loop)\b")
JUSTIFIED = re.compile(r"//\s*(bounded|forever):\s*\S.{8,}")


def strip(line):
    """The line without its // comment and string literals (good enough for this code base)."""
    line = re.sub(r'"(\\.|[^"\\])*"', '""', line)
    line = re.sub(r"'(\\.|[^'\\])'", "''", line)
    return line.split("//", 1)[0]


def check(text, name):
    problems, loops = [], 0
    lines = text.splitlines()
    in_block_comment = False
    for i, raw in enumerate(lines):
        code = raw
        if in_block_comment:
            if "*/" not in code:
                continue
            code = code.split("*/", 1)[1]
            in_block_comment = False
        if "/*" in code and "*/" not in code.split("/*", 1)[1]:
            in_block_comment = True
            code = code.split("/*", 1)[0]
        if code.lstrip().startswith(("//", "//!", "///")):
            continue
        code = strip(code)
        for m in KEYWORD.finditer(code):
            loops += 1
            where = f"{name}:{i + 1}"
            rest = code[m.end():] + " " + " ".join(strip(l) for l in lines[i + 1:i + 4])
            if m.group(1) == "while" and re.match(r"[^{;]*\{\s*\}", rest):
                problems.append(f"{where}: `while … {{}}` spins on a condition with nothing to stop it; "
                                "use board_logic::wait::wait_until (deadline and poll cap)")
                continue
            # The loop's line, and the comment block right above it.
            context = [raw]
            j = i - 1
            while j >= 0 and lines[j].lstrip().startswith("//"):
                context.append(lines[j])
                j -= 1
            if not any(JUSTIFIED.search(c) for c in context):
                problems.append(f"{where}: `{m.group(1)}` without `// bounded: <why>` or `// forever: <why>` "
                                "on its line or in the comment right above")
    return problems, loops


SELF_TEST = [
    ("spin", "fn f() {\n    while reg.read() & 1 == 0 {}\n}\n", 1),
    ("spin over lines", "fn f() {\n    while !ready()\n    {\n    }\n}\n", 1),
    ("bare loop", "fn f() {\n    loop {\n        if x() { break; }\n    }\n}\n", 1),
    ("bare while", "fn f() {\n    while x() {\n        y();\n    }\n}\n", 1),
    ("annotated", "fn f() {\n    // bounded: at most three mailboxes\n    while x() {\n        y();\n    }\n}\n", 0),
    ("main loop", "fn f() -> ! {\n    loop {\n        // forever: the main loop, fed to the watchdog\n    }\n}\n", 1),
    ("main loop ok", "fn f() -> ! {\n    // forever: the main loop, fed to the watchdog\n    loop {}\n}\n", 0),
    ("for is fine", "fn f() {\n    for _ in 0..3 {}\n}\n", 0),
    ("in a comment", "// while waiting we loop\nfn f() {}\n", 0),
    ("in a string", "fn f() { let s = \"loop while\"; }\n", 0),
    ("empty reason", "fn f() {\n    // bounded:\n    loop { break; }\n}\n", 1),
    ("reason two lines up", "fn f() {\n    // forever: the main loop, which\n    // feeds the watchdog\n    loop {}\n}\n", 0),
    ("reason above code", "fn f() {\n    // bounded: at most three\n    x();\n    loop { break; }\n}\n", 1),
]


def self_test():
    bad = 0
    for name, text, want in SELF_TEST:
        got = len(check(text, name)[0])
        if got != want:
            print(f"check-waits self-test: {name}: {got} problems, expected {want}")
            bad += 1
    if bad:
        sys.exit(1)
    print(f"check-waits self-test: {len(SELF_TEST)} cases as expected")


def main():
    args = sys.argv[1:]
    if args and args[0] == "--self-test":
        self_test()
        args = args[1:]
        if not args:
            return
    root = pathlib.Path(__file__).resolve().parent.parent
    dirs = [pathlib.Path(a) for a in args] or [root / "src", root / "board-logic" / "src"]
    problems, loops, files = [], 0, 0
    for d in dirs:
        for f in sorted(d.rglob("*.rs")):
            p, n = check(f.read_text(), str(f.relative_to(root.parent)) if f.is_relative_to(root.parent) else str(f))
            problems += p
            loops += n
            files += 1
    if files == 0 or loops == 0:
        sys.exit(f"check-waits: no loops found in {files} files: nothing was checked")
    for p in problems:
        print(p)
    if problems:
        sys.exit(f"check-waits: {len(problems)} of {loops} loops in {files} files could wait for ever")
    print(f"check-waits: {loops} loops in {files} files, each bounded or a deliberate forever")


if __name__ == "__main__":
    main()
