"""Where the hybrid loop's time goes: builds of batch.c with parts of the rules taken out, and other loop
designs, each timed against the bare step by kb.py (one thread, 8 192 lanes, per thread CPU second).

usage: python benchmarks/diagnostics/kernel/ablate.py [VARIANT ...]   (default: all; R= and REPS= as kb.py;
LAYOUT=40: the arrays as the rows of one buffer, as the engine lays out its lanes, kb.py's @40)

Variants, written to a temporary folder from src/pgr/batch/batch.c as of commit 17083cb (BASE_REV; needs git). A, B, C, nodiv and skipfast are not
correct kernels (parts left out); split, pipe, skip, sink, ownmath, skipown and vext are: the same events
and counts as base for every robot, the poses within a few units in the last place (gcc contracts other
products into fused multiply-adds; ownmath and skipown: their own sin, cos and atan, within 2 ulp of mpmath
on 4,000 random arguments in each of [-4, 4], [-100, 100] and [-1e5, 1e5]):
  base    the kernel as it is
  A       only the commit of x, y, theta where the status is running (no rules, no counts)
  B       A + steps, path length and peak curvature (with its division)
  C       B + the sign of u1, crossings and reversals (no stop rules)
  nodiv   base with the curvature's division left out (|theta'| instead of |theta'| / |u1|)
  split   two passes a sample: the dynamics (the vector calls) into scratch rows, then the rules
  pipe    one pass, software-pipelined: the dynamics of vector i and the rules of vector i - 8
  simd16  base with the hybrid loop at simdlen(16): two 8-lane vectors an iteration, their calls interleaved
  skip    the rules only where they can fire: a first pass takes the plain step (commit, steps, path, peak
          curvature) in every running lane that is not near the goal, slow, across x = 0, off its last sign of
          u1, at the chatter limit or timing out, and marks the others; a second pass runs the whole loop body,
          the dynamics again, for each 8-lane vector with a marked lane (about 1.5 % of them here)
  skipfast  skip's first pass alone (not correct: the marked lanes never move), the ceiling of that design
  sink    skip's test in one loop: the plain step under one mask, the rules and all their stores under the other,
          for gcc to sink into a block it runs only where that mask is set (gcc makes a block of each store)
  ownmath base with sin, cos and atan of our own inlined into the loop (Cody-Waite reduction, polynomials fitted
          by mpmath.chebyfit), so the loop makes no vector call: the bare step and the kernel both use them
  skipown skip with ownmath's functions
  vext    skip's test with a real branch: the loop written on 8-lane vectors (GCC vector extensions), a vector
          whose robots have all ended skipped, the plain step where no lane can meet a rule, the whole rules
          only in a vector where one can (gcc's vectoriser cannot branch on a whole vector; this can). Its
          test of a whole vector is an AVX-512 instruction (_mm512_test_epi64_mask): x86-64 with AVX-512 only
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[3]
#: the batch.c these variants patch: the gcc-vectorised loop of 17083cb, which they were written for and measured
#: against (the current batch.c runs on explicit vectors and in segments; its text no longer matches)
BASE_REV = "17083cb"
SRC = subprocess.run(
    ["git", "-C", str(ROOT), "show", f"{BASE_REV}:src/pgr/batch/batch.c"], check=True, capture_output=True, text=True
).stdout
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


def _parts(src: str = SRC) -> tuple[int, int, int, str]:
    a0 = src.index(RULES_HEAD)
    end = src.index("            }\n        }\n    }\n}", a0) + len("            }\n")
    rules = src[a0:end]
    return src.index(LOOP_HEAD), a0, end, rules


def _with_body(body: str) -> str:
    _, a0, end, _ = _parts()
    return SRC[:a0] + body + SRC[end:]


def _scratch(text: str) -> str:
    head = "    for (int32_t k = 0; k < chunk; k++) {\n        if ((k & 15) == 0)"
    assert head in text, "batch.c's sample loop changed: update ablate.py"
    return text.replace(head, SCRATCH + head, 1)


OWN_MATH = """#define PGR_PIO2_1 1.5707963267948966
#define PGR_PIO2_2 6.123233995736766e-17
#define PGR_PIO2_3 (-1.4973849048591698e-33)
static inline __attribute__((always_inline)) void pgr_sincos(double x, double *s_out, double *c_out)
{
    const double q = rint(x * 0.6366197723675814);
    double r = fma(-q, PGR_PIO2_1, x);
    r = fma(-q, PGR_PIO2_2, r);
    r = fma(-q, PGR_PIO2_3, r);
    const double z = r * r;
    double ps = 1.5918129294866608e-10;
    ps = fma(ps, z, -2.5051131845003624e-08);
    ps = fma(ps, z, 2.755731610255244e-06);
    ps = fma(ps, z, -0.00019841269836758574);
    ps = fma(ps, z, 0.008333333333330948);
    ps = fma(ps, z, -0.16666666666666666);
    const double sr = fma(r * z, ps, r);
    double pc = -1.1382632425521717e-11;
    pc = fma(pc, z, 2.08761462684032e-09);
    pc = fma(pc, z, -2.7557317271729793e-07);
    pc = fma(pc, z, 2.480158729876569e-05);
    pc = fma(pc, z, -0.0013888888888887398);
    pc = fma(pc, z, 0.041666666666666664);
    const double cr = fma(z * z, pc, fma(-0.5, z, 1.0));
    const double m = q - 4.0 * floor(q * 0.25);
    const int odd = (m == 1.0) | (m == 3.0);
    const double s0 = odd ? cr : sr, c0 = odd ? sr : cr;
    *s_out = (m >= 2.0) ? -s0 : s0;
    *c_out = ((m == 1.0) | (m == 2.0)) ? -c0 : c0;
}
static inline __attribute__((always_inline)) double pgr_atan(double x)
{
    const double a = fabs(x);
    const int big = a > 2.414213562373095, mid = a > 0.41421356237309503;
    const double t = big ? -1.0 / a : (mid ? (a - 1.0) / (a + 1.0) : a);
    const double base = big ? 1.5707963267948966 : (mid ? 0.7853981633974483 : 0.0);
    const double lo = big ? 6.123233995736766e-17 : (mid ? 3.061616997868383e-17 : 0.0);
    const double z = t * t;
    double p = -0.01917688711906226;
    p = fma(p, z, 0.03923165829558719);
    p = fma(p, z, -0.0508544973794026);
    p = fma(p, z, 0.0585814891280221);
    p = fma(p, z, -0.06664511447381948);
    p = fma(p, z, 0.07692183190826087);
    p = fma(p, z, -0.09090904578123903);
    p = fma(p, z, 0.11111111015256361);
    p = fma(p, z, -0.14285714284666542);
    p = fma(p, z, 0.1999999999999552);
    p = fma(p, z, -0.3333333333333333);
    return copysign(base + (t + fma(t * z, p, lo)), x);
}
"""
#: the plain step of one robot (the state, its clock, the path length and the peak curvature), in MAYBE and SINK
PLAIN_STEP = """                x[i] = xn;
                y[i] = yn;
                th[i] = tn;
                steps[i] += 1.0;
                path[i] += au1 * h;
                kappa[i] = fmax(kappa[i], fabs(omega) / au1);
"""

MAYBE = (
    """            const double r2 = xi * xi + yi * yi;
            const int active = status[i] == 0.0;
            const int maybe = (r2 <= pos_tol2) | (fabs(u1) < stop_speed) | (xi * xn <= 0.0) |
                              (u1_sign[i] * u1 <= 0.0) |
                              (complete ? (crossings[i] - cross_base[i] >= max_crossings) : 0) |
                              (timing_out ? (steps[i] >= n_steps) : 0) | ((capture2 > 0.0) & (r2 <= capture2));
            const int ev = active & maybe;
            EVR[i - lo] = ev ? 1.0 : 0.0;
            nev += ev ? 1.0 : 0.0;
            if (active & !maybe) {
                const double au1 = fabs(u1);
"""
    + PLAIN_STEP
    + """            }
        }
"""
)


SINK = (
    """            /* the rules at this sample, in the order of pgr.hybrid.rules.evaluate */
            const double r2 = xi * xi + yi * yi;
            const int active = status[i] == 0.0;
            const double au1 = fabs(u1);
            /* a rule can fire, or a count change, only near the goal, slow, across x = 0, with u1 not of its
               last sign, at the chatter limit or at the time-out: every other running lane takes the plain step */
            const int maybe = (r2 <= pos_tol2) | (au1 < stop_speed) | (xi * xn <= 0.0) | (u1_sign[i] * u1 <= 0.0) |
                              (complete ? (crossings[i] - cross_base[i] >= max_crossings) : 0) |
                              (timing_out ? (steps[i] >= n_steps) : 0) | ((capture2 > 0.0) & (r2 <= capture2));
            if (active & !maybe) {
"""
    + PLAIN_STEP
    + """            }
            if (active & maybe) { /* every store under this one mask: gcc sinks them and the rules into one block */
                const double wrapped = ti - TWO_PI * rint(ti * (1.0 / TWO_PI));
                const int near = r2 <= pos_tol2;
                const int slow = au1 < stop_speed;
                const int at_goal = near & (fabs(wrapped) <= head_tol);
                const int stalled = (r2 <= capture2) & slow & (capture2 > 0.0);
                const int conv = at_goal | stalled;
                const double g2 = (l1 * xi) * (l1 * xi) + (l2 * yi) * (l2 * yi);
                const int away = !near & (u1 * u1 < stop_ratio2 * g2);
                const int stall = !conv & slow & (fabs(omega) < stop_turn) &
                                  (complete ? away | ((stall_at_goal != 0.0) & near) : away);
                const int chatter = complete ? (crossings[i] - cross_base[i] >= max_crossings) : 0;
                const int stop = complete ? stall | (!conv & chatter) : stall;
                const int tout = timing_out ? !conv & !stop & (steps[i] >= n_steps) : 0;
                const int go = !conv & !stop & !tout;
                const int cross = (((xi < 0.0) & (xn > 0.0)) | ((xi > 0.0) & (xn < 0.0))) & (xn * xn + yn * yn > pos_tol2);
                const double prev = u1_sign[i];
                const int rev = prev * u1 < 0.0;
                const double curv = (au1 == 0.0) ? 0.0 : fabs(omega) / ((au1 == 0.0) ? 1.0 : au1);
                status[i] = conv ? 1.0 : (stop ? 2.0 : (tout ? 3.0 : 0.0));
                u1_at_stop[i] = stop ? u1 : u1_at_stop[i];
                x[i] = go ? xn : xi;
                y[i] = go ? yn : yi;
                th[i] = go ? tn : ti;
                steps[i] += go ? 1.0 : 0.0;
                path[i] += go ? au1 * h : 0.0;
                kappa[i] = go ? fmax(kappa[i], curv) : kappa[i];
                u1_sign[i] = (go & (u1 != 0.0)) ? copysign(1.0, u1) : prev;
                crossings[i] += (go & cross) ? 1.0 : 0.0;
                reversals[i] += (go & rev) ? 1.0 : 0.0;
            }
"""
)


VEXT_HELPERS = """
/* ---- 8-lane vectors (GCC vector extensions) ---- */
typedef double vd __attribute__((vector_size(64)));
typedef long vl __attribute__((vector_size(64)));
#define VW 8
static inline __attribute__((always_inline)) vd vld(const double *p) { vd v; memcpy(&v, p, sizeof v); return v; }
static inline __attribute__((always_inline)) void vst(double *p, vd v) { memcpy(p, &v, sizeof v); }
static inline __attribute__((always_inline)) vd vb(double a) { return (vd){a, a, a, a, a, a, a, a}; }
static inline __attribute__((always_inline)) vd vsel(vl m, vd a, vd b) { return (vd)(((vl)a & m) | ((vl)b & ~m)); }
static inline __attribute__((always_inline)) vd vabs(vd a) { return (vd)((vl)a & (vl){0} + 0x7fffffffffffffffL); }
static inline __attribute__((always_inline)) vd vcopysign(vd mag, vd sgn)
{
    const vl s = (vl){0} + (long)0x8000000000000000UL;
    return (vd)(((vl)mag & ~s) | ((vl)sgn & s));
}
static inline __attribute__((always_inline)) vd vmax(vd a, vd b) { return vsel(a > b, a, b); }
static inline __attribute__((always_inline)) vd vmin(vd a, vd b) { return vsel(a < b, a, b); }
#include <immintrin.h>
static inline __attribute__((always_inline)) int vany(vl m)
{
    return _mm512_test_epi64_mask((__m512i)m, (__m512i)m) != 0;
}
#define VMAP(NAME, F)                                                                                      \\
    static inline __attribute__((always_inline)) vd NAME(vd a)                                             \\
    {                                                                                                      \\
        double in[VW] __attribute__((aligned(64))), out[VW] __attribute__((aligned(64)));                  \\
        memcpy(in, &a, sizeof a);                                                                          \\
        _Pragma("omp simd simdlen(8)") for (int j = 0; j < VW; j++) out[j] = F(in[j]);                     \\
        vd r;                                                                                              \\
        memcpy(&r, out, sizeof r);                                                                         \\
        return r;                                                                                          \\
    }
VMAP(vsin, sin)
VMAP(vatan, atan)
VMAP(vrint, rint)
VMAP(vsqrt, sqrt)

static inline __attribute__((always_inline)) vd v_turn_demand(vd xi, vd yi, vd ti, vd c, vd s, vd l1, vd l2, double n,
                                                              double lam, vd *u1_out)
{
    const vd zero = vb(0.0), one = vb(1.0);
    const vd u1 = -(l1 * xi * c + l2 * yi * s);
    const vd sc = vmax(vabs(xi), n * vabs(yi));
    const vl sc0 = sc == zero;
    const vd inv = one / vsel(sc0, one, sc);
    const vd xs = xi * inv, ys = yi * inv;
    const vd den = xs * xs + (n * ys) * (n * ys);
    const vd u1s = -(l1 * xs * c + l2 * ys * s);
    const vd ff = vsel(sc0, zero, n * (xs * s - ys * c) * u1s / vsel(sc0, one, den));
    const vl x0 = xi == zero;
    const vd q = n * yi / vsel(x0, one, xi);
    const vd axis = vsel(yi > zero, vb(HALF_PI), vsel(yi < zero, vb(-HALF_PI), zero));
    const vd thr = vsel(x0, axis, vatan(q));
    *u1_out = u1;
    return -lam * (ti - thr) + ff;
}

static inline __attribute__((always_inline)) void v_arc(vd xi, vd yi, vd ti, vd c, vd s, vd u1, vd omega, double h,
                                                        vd *xn, vd *yn, vd *tn)
{
    const vd half = 0.5 * omega * h;
    const vd hs = half * half;
    const vd sh = vsin(half);
    const vd sinc = vsel(vabs(half) < vb(1e-4), 1.0 - hs / 6.0 + hs * hs / 120.0,
                         sh / vsel(half == vb(0.0), vb(1.0), half));
    const vd ds = u1 * h * sinc;
    const vd hw = half - TWO_PI * vrint(half * (1.0 / TWO_PI));
    const vd ch = vcopysign(vsqrt(vmax(1.0 - sh * sh, vb(0.0))), HALF_PI - vabs(hw));
    *xn = xi + ds * (c * ch - s * sh);
    *yn = yi + ds * (s * ch + c * sh);
    *tn = ti + 2.0 * half;
}
"""
VEXT_LOOP = """        for (long g = lo; g < hi; g += VW) {
            const vd zero = vb(0.0), one = vb(1.0);
            const vd st = vld(status + g);
            const vl active = st == zero;
            if (!vany(active)) continue; /* a vector of robots that have all ended costs nothing */
            const vd xi = vld(x + g), yi = vld(y + g), ti = vld(th + g), l1 = vld(lam1 + g), l2 = vld(lam2 + g);
            const vd c = vsin(ti + HALF_PI), s = vsin(ti);
            vd u1;
            const vd w = v_turn_demand(xi, yi, ti, c, s, l1, l2, n, lam, &u1);
            const vd lim = vabs(u1) * T / L;
            const vd omega = car ? vmin(vmax(w, -lim), lim) : w;
            vd xn, yn, tn;
            v_arc(xi, yi, ti, c, s, u1, omega, h, &xn, &yn, &tn);
            const vd r2 = xi * xi + yi * yi;
            const vd au1 = vabs(u1);
            const vd prev = vld(u1_sign + g);
            const vd stp = vld(steps + g);
            const vl near = r2 <= pos_tol2;
            const vl slow = au1 < stop_speed;
            /* a rule fires or a count changes only near the goal, slow, across x = 0, with u1 off its last
               sign, at the chatter limit or the time-out: otherwise the plain step */
            vl maybe = near | slow | (xi * xn <= zero) | (prev * u1 <= zero);
            if (capture2 > 0.0) maybe |= r2 <= capture2;
            if (timing_out) maybe |= stp >= n_steps;
            if (complete) maybe |= (vld(crossings + g) - vld(cross_base + g)) >= max_crossings;
            if (!vany(active & maybe)) {
                vst(x + g, vsel(active, xn, xi));
                vst(y + g, vsel(active, yn, yi));
                vst(th + g, vsel(active, tn, ti));
                vst(steps + g, stp + (vd)((vl)one & active));
                vst(path + g, vld(path + g) + (vd)((vl)(au1 * h) & active));
                const vd kap = vld(kappa + g);
                vst(kappa + g, vsel(active, vmax(kap, vabs(omega) / vsel(active, au1, one)), kap));
                continue;
            }
            /* the rules at this sample, in the order of pgr.hybrid.rules.evaluate */
            const vd wrapped = ti - TWO_PI * vrint(ti * (1.0 / TWO_PI));
            const vl at_goal = near & (vabs(wrapped) <= head_tol);
            const vl stalled = (capture2 > 0.0) ? ((r2 <= capture2) & slow) : (vl){0};
            const vl conv = at_goal | stalled;
            const vd g2 = (l1 * xi) * (l1 * xi) + (l2 * yi) * (l2 * yi);
            const vl away = ~near & (u1 * u1 < stop_ratio2 * g2);
            const vl stall = ~conv & slow & (vabs(omega) < stop_turn) &
                             (complete ? (away | ((stall_at_goal != 0.0) ? near : (vl){0})) : away);
            const vd cr = vld(crossings + g);
            const vl chatter = complete ? ((cr - vld(cross_base + g)) >= max_crossings) : (vl){0};
            const vl stop = complete ? (stall | (~conv & chatter)) : stall;
            const vl tout = timing_out ? (~conv & ~stop & (stp >= n_steps)) : (vl){0};
            const vl go = active & ~conv & ~stop & ~tout;
            const vl cross = (((xi < zero) & (xn > zero)) | ((xi > zero) & (xn < zero))) & (xn * xn + yn * yn > pos_tol2);
            const vl rev = prev * u1 < zero;
            const vl u0 = au1 == zero;
            const vd curv = vsel(u0, zero, vabs(omega) / vsel(u0, one, au1));
            vst(status + g, vsel(active & conv, one, vsel(active & stop, vb(2.0), vsel(active & tout, vb(3.0), st))));
            vst(u1_at_stop + g, vsel(active & stop, u1, vld(u1_at_stop + g)));
            vst(x + g, vsel(go, xn, xi));
            vst(y + g, vsel(go, yn, yi));
            vst(th + g, vsel(go, tn, ti));
            vst(steps + g, stp + (vd)((vl)one & go));
            vst(path + g, vld(path + g) + (vd)((vl)(au1 * h) & go));
            const vd kap = vld(kappa + g);
            vst(kappa + g, vsel(go, vmax(kap, curv), kap));
            vst(u1_sign + g, vsel(go & ~u0, vcopysign(one, u1), prev));
            vst(crossings + g, cr + (vd)((vl)one & go & cross));
            vst(reversals + g, vld(reversals + g) + (vd)((vl)one & go & rev));
        }
    }
}

"""


def _vext() -> str:
    anchor = "#define TWO_PI 6.28318530717958647692\n"
    out = SRC.replace("#include <math.h>\n", "#include <math.h>\n#include <string.h>\n", 1)
    out = out.replace(anchor, anchor + VEXT_HELPERS, 1)
    a, b = out.index(LOOP_HEAD), out.index("/* A block of robots for up to `chunk` samples")
    return out[:a] + VEXT_LOOP + out[b:]


def _skip(second_pass: bool, src: str = SRC) -> str:
    start, a0, end, rules = _parts(src)
    loop_end = src.index("            }\n        }\n    }\n}", a0) + len("            }\n        }\n")
    dyn = src[src.index("            const double xi = x[i]", start) : a0]
    indent = lambda t: "\n".join(("    " + ln if ln.strip() else ln) for ln in t.split("\n"))  # noqa: E731
    body = rules.replace("            const int active = status[i] == 0.0;\n", "")
    text = "        double nev = 0.0;\n#pragma omp simd reduction(+ : nev)\n        for (long i = lo; i < hi; i++) {\n"
    text += dyn + MAYBE
    if second_pass:
        text += (
            "        if (nev == 0.0) continue;\n"
            "        for (long g = lo; g < hi; g += 8) {\n"
            "            double any = 0.0;\n"
            "            for (long j = 0; j < 8; j++) any += EVR[g - lo + j];\n"
            "            if (any == 0.0) continue;\n"
            "#pragma omp simd simdlen(8)\n"
            "            for (long i = g; i < g + 8; i++) {\n"
            + indent(dyn)
            + "                const int active = EVR[i - lo] != 0.0;\n"
            + indent(body)
            + "            }\n        }\n"
        )
    out = src[:start] + text + src[loop_end:]
    head = "    for (int32_t k = 0; k < chunk; k++) {\n        if ((k & 15) == 0)"
    return out.replace(head, "    double EVR[PGR_BLOCK] __attribute__((aligned(64)));\n" + head, 1)


def _own_math() -> str:
    arc = """    const double sh = sin(half);
    const double sinc = fabs(half) < 1e-4 ? 1.0 - hs / 6.0 + hs * hs / 120.0 : sh / (half == 0.0 ? 1.0 : half);
    const double ds = u1 * h * sinc;
    const double hw = half - TWO_PI * rint(half * (1.0 / TWO_PI));
    const double ch = copysign(sqrt(fmax(1.0 - sh * sh, 0.0)), HALF_PI - fabs(hw));"""
    own_arc = """    double sh, ch;
    pgr_sincos(half, &sh, &ch);
    const double sinc = fabs(half) < 1e-4 ? 1.0 - hs / 6.0 + hs * hs / 120.0 : sh / (half == 0.0 ? 1.0 : half);
    const double ds = u1 * h * sinc;"""
    calls = "const double c = sin(ti + HALF_PI), s = sin(ti);"
    assert arc in SRC and SRC.count(calls) == 2 and "atan(q);" in SRC, "batch.c changed: update ablate.py"
    out = SRC.replace("#define HALF_PI", OWN_MATH + "#define HALF_PI", 1).replace(arc, own_arc)
    out = out.replace(calls, "double c, s;\n            pgr_sincos(ti, &s, &c);").replace("atan(q);", "pgr_atan(q);")
    return out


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
    out["skip"] = _skip(True)
    out["skipfast"] = _skip(False)
    out["ownmath"] = _own_math()
    out["sink"] = _with_body(SINK)
    out["skipown"] = _skip(True, out["ownmath"])
    out["vext"] = _vext()
    return out


def main() -> None:
    want = sys.argv[1:] or list(variants())
    td = Path(tempfile.mkdtemp())
    files = []
    for name, text in variants().items():
        if name in want:
            f = td / f"{name}.c"
            f.write_text(text)
            files.append(str(f) + (f"@{os.environ['LAYOUT']}" if os.environ.get("LAYOUT") else ""))
    kb = Path(__file__).with_name("kb.py")
    subprocess.run([sys.executable, str(kb), *files], check=True, env=dict(os.environ))


if __name__ == "__main__":
    main()
