"""Where the hybrid loop's time goes: builds of batch.c with parts of the rules taken out, and two loop
designs, each timed against the bare step by kb.py (one thread, 8 192 lanes, per thread CPU second).

usage: python benchmarks/diagnostics/kernel/ablate.py [VARIANT ...]   (default: all; R= and REPS= as kb.py)

Variants, written to a temporary folder from src/pgr/batch/batch.c. A, B, C and nodiv are not correct
kernels (parts left out); split and pipe are: the same events and counts as base for every robot, the
poses within a few units in the last place (gcc contracts other products into fused multiply-adds):
  base    the kernel as it is
  A       only the commit of x, y, theta where the status is running (no rules, no counts)
  B       A + steps, path length and peak curvature (with its division)
  C       B + the sign of u1, crossings and reversals (no stop rules)
  nodiv   base with the curvature's division left out (|theta'| instead of |theta'| / |u1|)
  split   two passes a sample: the dynamics (the vector calls) into scratch rows, then the rules
  pipe    one pass, software-pipelined: the dynamics of vector i and the rules of vector i - 8
  simd16  base with the hybrid loop at simdlen(16): two 8-lane vectors an iteration, their calls interleaved
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[3]
SRC = (ROOT / "src/pgr/batch/batch.c").read_text()
RULES_HEAD = "            /* the rules at this sample, in the order"
LOOP_HEAD = "        /* independent robots: tell gcc so"
SCRATCH = """    double XN[PGR_BLOCK] __attribute__((aligned(64))), YN[PGR_BLOCK] __attribute__((aligned(64))),
        TN[PGR_BLOCK] __attribute__((aligned(64))), U1[PGR_BLOCK] __attribute__((aligned(64))),
        OM[PGR_BLOCK] __attribute__((aligned(64)));
"""
DYN1 = """            const double xi = x[i], yi = y[i], ti = th[i], l1 = lam1[i], l2 = lam2[i];
            const double c = sin(ti + HALF_PI), s = sin(ti);
"""
DYN2 = """            double u1;
            const double w = pgr_turn_demand(xi, yi, ti, c, s, l1, l2, n, lam, &u1);
            const double lim = fabs(u1) * T / L;
            const double omega = car ? fmin(fmax(w, -lim), lim) : w;
            double xn, yn, tn;
            pgr_arc(xi, yi, ti, c, s, u1, omega, h, &xn, &yn, &tn);
            XN[i - lo] = xn; YN[i - lo] = yn; TN[i - lo] = tn; U1[i - lo] = u1; OM[i - lo] = omega;
"""


def _parts() -> tuple[int, int, int, str]:
    a0 = SRC.index(RULES_HEAD)
    end = SRC.index("            }\n        }\n    }\n}", a0) + len("            }\n")
    rules = SRC[a0:end]
    return SRC.index(LOOP_HEAD), a0, end, rules


def _with_body(body: str) -> str:
    _, a0, end, _ = _parts()
    return SRC[:a0] + body + SRC[end:]


def _scratch(text: str) -> str:
    head = "    for (int32_t k = 0; k < chunk; k++) {\n        if ((k & 15) == 0)"
    assert head in text, "batch.c's sample loop changed: update ablate.py"
    return text.replace(head, SCRATCH + head, 1)


def variants() -> dict[str, str]:
    start, a0, end, rules = _parts()
    go = "            const int go = status[i] == 0.0;\n            const double au1 = fabs(u1);\n"
    curv = "            const double curv = (au1 == 0.0) ? 0.0 : fabs(omega) / ((au1 == 0.0) ? 1.0 : au1);\n"
    commit = "x[i] = xn; y[i] = yn; th[i] = tn;"
    counts = " steps[i] += 1.0; path[i] += au1 * h; kappa[i] = fmax(kappa[i], curv);"
    signs = """            const int cross = (((xi < 0.0) & (xn > 0.0)) | ((xi > 0.0) & (xn < 0.0))) & (xn * xn + yn * yn > pos_tol2);
            const double prev = u1_sign[i];
            const int rev = prev * u1 < 0.0;
"""
    incr = (
        " if (u1 != 0.0) u1_sign[i] = copysign(1.0, u1); if (cross) crossings[i] += 1.0; if (rev) reversals[i] += 1.0;"
    )
    out = {"base": SRC}
    out["A"] = _with_body(go + "            if (go) { " + commit + " }\n")
    out["B"] = _with_body(go + curv + "            if (go) { " + commit + counts + " }\n")
    out["C"] = _with_body(go + curv + signs + "            if (go) { " + commit + counts + incr + " }\n")
    div = "fabs(omega) / ((au1 == 0.0) ? 1.0 : au1)"
    assert div in SRC
    out["nodiv"] = SRC.replace(div, "fabs(omega)")
    # the rules of one lane j, reading the dynamics from the scratch rows
    body = rules.replace("[i]", "[j]")
    head = (
        "            const double xi = x[j], yi = y[j], ti = th[j], l1 = lam1[j], l2 = lam2[j];\n"
        "            const double u1 = U1[j - lo], omega = OM[j - lo], xn = XN[j - lo], yn = YN[j - lo],"
        " tn = TN[j - lo];\n"
    )
    loop_end = SRC.index("            }\n        }\n    }\n}", a0) + len("            }\n        }\n")
    split = (
        "#pragma omp simd\n        for (long i = lo; i < hi; i++) {\n" + DYN1 + DYN2 + "        }\n"
        "#pragma omp simd\n        for (long j = lo; j < hi; j++) {\n" + head + body + "        }\n"
    )
    out["split"] = _scratch(SRC[:start] + split + SRC[loop_end:])
    rules_fn = (
        "#define PGR_RULES(J) do { const long j = (J);\\\n"
        + "\\\n".join(
            ln
            for ln in (head + body).split("\n")
            if ln.strip() and not ln.strip().startswith(("/*", "prev * u1", "spilled"))
        )
        + "\\\n} while (0)\n"
    )
    pipe = (
        rules_fn
        + "#pragma omp simd\n        for (long i = lo; i < lo + 8; i++) {\n"
        + DYN1
        + DYN2
        + "        }\n"
        + "#pragma omp simd safelen(8)\n        for (long i = lo + 8; i < hi; i++) {\n"
        + DYN1
        + "            PGR_RULES(i - 8);\n"
        + DYN2
        + "        }\n"
        + "#pragma omp simd\n        for (long i = hi - 8; i < hi; i++) PGR_RULES(i);\n"
    )
    out["pipe"] = _scratch(SRC[:start] + pipe + SRC[loop_end:])
    simd = SRC[start:].index("#pragma omp simd\n") + start
    out["simd16"] = SRC[:simd] + "#pragma omp simd simdlen(16)\n" + SRC[simd + len("#pragma omp simd\n") :]
    return out


def main() -> None:
    want = sys.argv[1:] or ["base", "A", "B", "C", "nodiv", "split", "pipe", "simd16"]
    td = Path(tempfile.mkdtemp())
    files = []
    for name, text in variants().items():
        if name in want:
            f = td / f"{name}.c"
            f.write_text(text)
            files.append(str(f))
    kb = Path(__file__).with_name("kb.py")
    subprocess.run([sys.executable, str(kb), *files], check=True, env=dict(os.environ))


if __name__ == "__main__":
    main()
