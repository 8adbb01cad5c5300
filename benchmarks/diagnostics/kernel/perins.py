"""The hot loop of a batch.c instruction by instruction: the instructions a 4-lane vector (AVX2 build) of the hybrid
chunk or of the bare step runs, between and around the libmvec calls, and how many of them have a stack operand
(values spilled around the calls, which clobber every vector register). valgrind's callgrind with --dump-instr on
instr_drv.c (8,192 robots, 64 samples), the kernel's own flags; the counts are exact where the machine's speed is not.

usage: perins.py SRC.c h|b [OUT.txt]   (h: the hybrid chunk, b: the bare step; OUT: the hot listing, address, count,
instruction; needs valgrind, objdump and a C compiler; run from this folder)"""

import collections
import os
import re
import subprocess
import sys
import tempfile

from pgr.batch import kernel as K

VECTORS = 8192 * 64 // 4  # vector-steps of instr_drv's run (4 lanes)


def costs(path: str, binary: str) -> collections.Counter:
    """Instructions executed at each address of ``binary`` (callgrind's "positions: instr line" format)."""
    cost, names, ob, addr, after_calls = collections.Counter(), {}, "", 0, False
    for ln in open(path, encoding="utf-8"):
        m = re.match(r"(c?ob)=\((\d+)\)(?: (.*))?", ln)
        if m:
            if m.group(3):
                names[m.group(2)] = m.group(3).strip()
            if m.group(1) == "ob":
                ob = names.get(m.group(2), "")
            continue
        if ln.startswith("calls="):
            after_calls = True
            continue
        if not ln[:1] or ln[0] not in "+-*0123456789":
            continue
        parts = ln.split()
        a = parts[0]
        if a.startswith("0x"):
            addr = int(a, 16)
        elif a[0] in "+-":
            addr += int(a)
        if after_calls:  # the inclusive cost of a call, not an instruction's
            after_calls = False
            continue
        if len(parts) > 2 and ob.endswith(binary):
            cost[addr] += int(parts[2])
    return cost


def main() -> None:
    if len(sys.argv) < 3 or sys.argv[2] not in ("h", "b"):
        sys.exit(__doc__)
    src, mode = os.path.abspath(sys.argv[1]), sys.argv[2]
    flags = [f for f in K._FLAGS if f != "-fPIC"]
    with tempfile.TemporaryDirectory() as tmp:
        drv, out = os.path.join(tmp, "drv"), os.path.join(tmp, "cg.out")
        subprocess.run(["gcc", *flags, f'-DSRC="{src}"', "instr_drv.c", "-o", drv, "-lm", "-lmvec"], check=True)
        subprocess.run(
            ["valgrind", "--tool=callgrind", "--dump-instr=yes", f"--callgrind-out-file={out}", drv, mode, "64"],
            check=True,
            capture_output=True,
        )
        cost = costs(out, "drv")
        asm = subprocess.run(["objdump", "-d", "--no-show-raw-insn", drv], check=True, capture_output=True, text=True)
    lines = {}
    for ln in asm.stdout.splitlines():
        m = re.match(r"\s*([0-9a-f]+):\s+(.*)", ln)
        if m:
            lines[int(m.group(1), 16)] = m.group(2).strip()
    hot = sorted((a, c) for a, c in cost.items() if c >= VECTORS // 4 and a in lines)
    if len(sys.argv) > 3:
        with open(sys.argv[3], "w", encoding="utf-8") as fh:
            fh.writelines(f"{a:x} {c:9d} {lines[a]}\n" for a, c in hot)
    section, n, stack = 0, 0.0, 0.0
    print(f"{src} ({'hybrid chunk' if mode == 'h' else 'bare step'}), instructions a vector, libmvec's own aside:")
    total = total_stack = 0.0
    for a, c in hot:
        s, k = lines[a], c / VECTORS
        if "call" in s:
            print(f"  before call {section + 1}: {n:6.1f}, with a stack operand {stack:5.1f}")
            section, n, stack = section + 1, 0.0, 0.0
            continue
        on_stack = "rsp" in s or "rbp" in s
        n, stack = n + k, stack + k * on_stack
        total, total_stack = total + k, total_stack + k * on_stack
    print(f"  after the last call: {n:6.1f}, with a stack operand {stack:5.1f}")
    print(f"  in all: {total:.1f}, with a stack operand {total_stack:.1f}")


if __name__ == "__main__":
    main()
