/* pgr batch kernel: PGR-O to the origin for many robots at once (car-like with saturation, or
 * two-wheeled), zero-order hold with the exact arc of pgr.library.models.arc_step, and the hybrid rules of
 * pgr.library.hybrid.rules in their order (converged or captured, singular stop, time-out) plus y-axis
 * crossings, reversals, the path length and the peak curvature |theta'| / |u1| (the peak steering
 * is atan(L kappa)). This file is the one hand copy of those rules and of the law
 * (pgr.library.laws.pgr_origin.origin_evaluate); tests pin it to the NumPy engine, which calls them.
 *
 * One source, three builds (the vocabulary V, M below): on x86-64 with glibc >= 2.35 the loops run on explicit
 * vectors, 8 lanes with AVX-512 and 4 with AVX2 and FMA (AMD Zen, most desktop Intel), with glibc's vector sin and
 * atan (libmvec) called directly, and a vector branches as a whole (a pair of vectors of ended robots is skipped; where no
 * lane can meet a rule the rules are left out; two vectors are stepped side by side, see pgr_dynamics); everywhere
 * else (or with -DPGR_NO_EXPLICIT, which PGR_KERNEL_PORTABLE=1 sets) the same lines run per robot in branch-free
 * `omp simd` loops that gcc vectorises with libmvec (AVX-512 / AVX2 / ...), to the same bits as the loop of pgr
 * 0.2. The explicit builds gave the same events and counts as the portable one on every start tested, the poses
 * agree to rounding (tests/library/simulation/test_kernel_builds.py).
 * cos(x) is written sin(x + pi/2): gcc would otherwise fuse sin and cos into sincos, which has no vector
 * variant. Gain switching at a stop is done by the Python driver between chunks (pgr.library.simulation); inside a chunk a
 * lane whose robot ended or stopped takes a ready robot of the driver's reserve, and where none is ready the block's
 * running robots gather in its first lanes (explicit builds; pgr_batch_chunk_refill, pgr_gather). Compiled by
 * pgr.library.simulation on first use with -O3 -march=native -ffast-math -fno-associative-math -fno-reciprocal-math
 * -fopenmp; every division is guarded, every special value (x = 0, the origin) is a select, so
 * finite-math-only is safe for finite inputs. */
#include <math.h>
#include <omp.h>
#include <stdint.h>
#include <time.h>

#ifndef PGR_BLOCK
#define PGR_BLOCK 2048 /* robots per block: a block's arrays should stay in cache */
#endif

#define HALF_PI 1.57079632679489661923
#define TWO_PI 6.28318530717958647692

/* The loop's vocabulary: V a value of one robot or of a vector of robots, M a test of them. With AVX-512
 * (AVX-512F) the loops below run on explicit 8-lane vectors: the law, the arc and the rules are these same
 * lines on __m512d, libmvec's vector sin and atan are called directly, a test is a mask register, and a
 * vector can branch as a whole (skip a pair of vectors whose robots have all ended, take the plain step where
 * no lane can meet a rule). With AVX2 and FMA the same on 4-lane __m256d, a test a vector of all-ones or all-zeros
 * lanes. Elsewhere (or with -DPGR_NO_EXPLICIT) V is a double and M an int, the lines run per robot inside
 * `omp simd` loops and gcc vectorises them with libmvec as before; the branches of a whole vector then are
 * per-lane selects (PGR_WHOLE 0: every lane takes the full rules, as the loop of pgr 0.2). MANY(m): the test holds
 * in some lane (a branch of the whole vector); VSTA: a store to every lane. */
#if defined(__GLIBC__) && defined(__GLIBC_PREREQ)
#if __GLIBC_PREREQ(2, 35) /* libmvec's 8-lane atan, called by name below, came with glibc 2.35 */
#define PGR_LIBMVEC_ATAN 1
#endif
#endif
#if defined(__AVX512F__) && defined(PGR_LIBMVEC_ATAN) && !defined(PGR_NO_EXPLICIT)
#include <immintrin.h>
#define PGR_EXPLICIT 1
#define PGR_LANES 8
#define PGR_PAIR 2 /* vectors stepped side by side (pgr_dynamics) */
typedef __m512d V;
typedef __mmask8 M;
extern __m512d _ZGVeN8v_sin(__m512d);
extern __m512d _ZGVeN8v_atan(__m512d);
#define VB(a) _mm512_set1_pd(a)
#define VLD(p) _mm512_loadu_pd(p)
#define VST(p, m, v) _mm512_mask_storeu_pd((p), (m), (v)) /* only where m is set */
#define VSTA(p, v) _mm512_storeu_pd((p), (v)) /* every lane */
#define VLT(a, b) _mm512_cmp_pd_mask((a), (b), _CMP_LT_OQ)
#define VLE(a, b) _mm512_cmp_pd_mask((a), (b), _CMP_LE_OQ)
#define VGT(a, b) _mm512_cmp_pd_mask((a), (b), _CMP_GT_OQ)
#define VGE(a, b) _mm512_cmp_pd_mask((a), (b), _CMP_GE_OQ)
#define VEQ(a, b) _mm512_cmp_pd_mask((a), (b), _CMP_EQ_OQ)
#define VNE(a, b) _mm512_cmp_pd_mask((a), (b), _CMP_NEQ_UQ)
#define MNOT(m) ((M)~(m))
#define MALL(b) ((b) ? (M)0xFF : (M)0) /* a test of one value (a setting) for every lane */
#define MANY(m) ((m) != 0) /* the test holds in some lane */
#define MFULL(m) ((m) == (M)0xFF) /* in every lane */
#define PGR_BLEND 0 /* a store under a test is one instruction */
#define VSEL(m, a, b) _mm512_mask_blend_pd((m), (b), (a)) /* m ? a : b */
#define VABS(a) _mm512_abs_pd(a)
#define VMAX(a, b) _mm512_max_pd((a), (b))
#define VMIN(a, b) _mm512_min_pd((a), (b))
#define VSQRT(a) _mm512_sqrt_pd(a)
#define VFMA(a, b, c) _mm512_fmadd_pd((a), (b), (c)) /* a * b + c, rounded once */
#define VRINT(a) _mm512_roundscale_pd((a), _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC)
#define VDIVZ(m, a, b) _mm512_maskz_div_pd((m), (a), (b)) /* m ? a / b : 0, divided only where m is set */
#define VSIN(a) _ZGVeN8v_sin(a)
#define VATAN(a) _ZGVeN8v_atan(a)
#define PGR_WHOLE 1 /* a test of a whole vector is a branch */
#elif defined(__AVX2__) && defined(__FMA__) && defined(PGR_LIBMVEC_ATAN) && !defined(PGR_NO_EXPLICIT)
/* AVX2 with FMA (x86-64 without AVX-512: AMD Zen, most desktop and laptop Intel): 4-lane vectors, a test is a
 * vector of all-ones or all-zeros lanes, a store where a test holds is a blend with the old numbers and a whole
 * store (the lanes of a vector belong to one thread; AMD's masked store is microcoded) */
#include <immintrin.h>
#define PGR_EXPLICIT 1
#define PGR_LANES 4
#define PGR_PAIR 2
typedef __m256d V;
typedef __m256i M;
extern __m256d _ZGVdN4v_sin(__m256d);
extern __m256d _ZGVdN4v_atan(__m256d);
#define PGR_MD(m) _mm256_castsi256_pd(m)
#define PGR_CMP(a, b, op) _mm256_castpd_si256(_mm256_cmp_pd((a), (b), (op)))
#define VB(a) _mm256_set1_pd(a)
#define VLD(p) _mm256_loadu_pd(p)
/* a store under a test is a load, a blend and a whole store (a masked store, vmaskmovpd, is slower in the hybrid
   loop: docs/performance.md, "Stores: a blend under a test, whole where every lane runs"): it rewrites the lanes where the test fails with their own numbers, so nothing else may write any
   lane of the vector during the call. That holds: a block's lanes are its thread's, the reserve's columns lie past
   the lanes, and the tail's vector runs before the threads start */
#define VST(p, m, v) _mm256_storeu_pd((p), _mm256_blendv_pd(_mm256_loadu_pd(p), (v), PGR_MD(m)))
#define PGR_BLEND 1
#define VSTA(p, v) _mm256_storeu_pd((p), (v))
#define VLT(a, b) PGR_CMP(a, b, _CMP_LT_OQ)
#define VLE(a, b) PGR_CMP(a, b, _CMP_LE_OQ)
#define VGT(a, b) PGR_CMP(a, b, _CMP_GT_OQ)
#define VGE(a, b) PGR_CMP(a, b, _CMP_GE_OQ)
#define VEQ(a, b) PGR_CMP(a, b, _CMP_EQ_OQ)
#define VNE(a, b) PGR_CMP(a, b, _CMP_NEQ_UQ)
#define MNOT(m) (~(m))
#define MALL(b) _mm256_set1_epi64x((b) ? -1 : 0)
#define MANY(m) (!_mm256_testz_si256((m), (m)))
#define MFULL(m) (_mm256_movemask_pd(PGR_MD(m)) == 0xF)
#define VSEL(m, a, b) _mm256_blendv_pd((b), (a), PGR_MD(m)) /* m ? a : b */
#define VABS(a) _mm256_andnot_pd(_mm256_set1_pd(-0.0), (a))
#define VMAX(a, b) _mm256_max_pd((a), (b))
#define VMIN(a, b) _mm256_min_pd((a), (b))
#define VSQRT(a) _mm256_sqrt_pd(a)
#define VFMA(a, b, c) _mm256_fmadd_pd((a), (b), (c))
#define VRINT(a) _mm256_round_pd((a), _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC)
#define VDIVZ(m, a, b) _mm256_and_pd(PGR_MD(m), (a) / VSEL((m), (b), VB(1.0))) /* m ? a / b : 0 */
#define VSIN(a) _ZGVdN4v_sin(a)
#define VATAN(a) _ZGVdN4v_atan(a)
#define PGR_WHOLE 1
#else
#define PGR_EXPLICIT 0
#define PGR_LANES 1
#define PGR_PAIR 1 /* gcc's vectoriser lays out the per-robot loop itself */
typedef double V;
typedef int M;
#define VB(a) ((double)(a))
#define VLD(p) (*(p))
#define VST(p, m, v)                                                                                                   \
    do {                                                                                                               \
        if (m) *(p) = (v);                                                                                             \
    } while (0)
#define VSTA(p, v) (*(p) = (v))
#define VLT(a, b) ((a) < (b))
#define VLE(a, b) ((a) <= (b))
#define VGT(a, b) ((a) > (b))
#define VGE(a, b) ((a) >= (b))
#define VEQ(a, b) ((a) == (b))
#define VNE(a, b) ((a) != (b))
#define MNOT(m) (!(m))
#define MALL(b) (b)
#define MANY(m) (m)
#define MFULL(m) (m)
#define PGR_BLEND 0
#define VSEL(m, a, b) ((m) ? (a) : (b))
#define VABS(a) fabs(a)
#define VMAX(a, b) fmax((a), (b))
#define VMIN(a, b) fmin((a), (b))
#define VSQRT(a) sqrt(a)
#ifdef FP_FAST_FMA /* the machine has a multiply-add: one rounding, in every copy of the loop */
#define VFMA(a, b, c) fma((a), (b), (c))
#else /* fma() would be a library call, a rounding the loop of pgr 0.2 never had (nor can gcc contract here) */
#define VFMA(a, b, c) ((a) * (b) + (c))
#endif
#define VRINT(a) rint(a)
#define VDIVZ(m, a, b) ((m) ? (a) / ((m) ? (b) : 1.0) : 0.0)
#define VSIN(a) sin(a)
#define VATAN(a) atan(a)
#define PGR_WHOLE 0
#endif

_Static_assert(PGR_BLOCK % PGR_LANES == 0, "a block is a whole number of vectors");
_Static_assert(!PGR_EXPLICIT || PGR_PAIR == 2, "the explicit loops step two vectors side by side");

/* The lanes of the build's vectors: 8 with explicit AVX-512 vectors, 4 with AVX2, 1 where gcc vectorises per-robot
 * lines. */
int32_t pgr_kernel_lanes(void) { return PGR_LANES; }

/* The engine's state (pgr.library.simulation.batch._Lanes): the rows of one buffer PGR_STATE_STRIDE doubles apart, the kernel's 14
 * arrays among them in the rows of pgr_state_rows, named by pgr_state_names (pgr.library.hybrid.state declares
 * them; tests/library/simulation/test_kernel_builds.py checks that the two agree and that the engine's state takes
 * this path). Room for 24,576 robots (16,384 lanes and a
 * reserve of 8,192, pgr.library.simulation.batch.LANES and RESERVE) and 40 doubles more: rows 320 bytes apart modulo 4 KiB (rows a
 * multiple of 4 KiB apart alias a vector's loads with its stores, lane_rows). Where the arrays lie so, run_block
 * addresses all of them from x at constant offsets: one register for 14 rows, where separate addresses leave the loop
 * short of registers (the libmvec calls clobber all but five), which then reloads them from the stack at every
 * sample. Elsewhere the same loop takes the addresses it is given. */
#ifndef PGR_STATE_STRIDE
#define PGR_STATE_STRIDE 24616L
#endif
long pgr_state_stride(void) { return PGR_STATE_STRIDE; }
/* The kernel's 14 arrays in the order of its arguments, each with its row in the engine's state (_Lanes.ARRAYS; x's
 * is row 0): the one list of them, from which pgr_rows, the layout's test and run_block's addresses are made. */
#define PGR_STATE_ROWS(A)                                                                                              \
    A(x, 0) A(y, 1) A(theta, 2) A(lambda1, 3) A(lambda2, 4) A(status, 5) A(steps, 6) A(crossings, 7)                   \
    A(u1_at_stop, 12) A(sign, 13) A(reversals, 8) A(path, 9) A(kappa, 10) A(crossings_base, 14)
#define PGR_ROW_OF(name, row) row,
static const int32_t pgr_rows[14] = {PGR_STATE_ROWS(PGR_ROW_OF)};
#undef PGR_ROW_OF
void pgr_state_rows(int32_t *out)
{
    for (int k = 0; k < 14; k++) out[k] = pgr_rows[k];
}
/* the arguments' names, in their order, comma-separated: pgr.library.hybrid.state.KERNEL_ARGS (a test compares) */
#define PGR_NAME_STRING(name, row) #name ","
const char *pgr_state_names(void) { return PGR_STATE_ROWS(PGR_NAME_STRING); }
#undef PGR_NAME_STRING
/* 1 where the 14 arrays (a[k]: pgr_batch_chunk's arguments, in their order) lie so; compared as integers: the
 * addresses are formed only where they are in one buffer */
int32_t pgr_state_layout(const double *const *a)
{
    for (int k = 0; k < 14; k++)
        if ((intptr_t)a[k] != (intptr_t)a[0] + (intptr_t)pgr_rows[k] * PGR_STATE_STRIDE * (intptr_t)sizeof(double))
            return 0;
    return 1;
}

typedef struct {
    double n, lambda, wheelbase, tan_max; /* tan_max: tan(u2max); huge without a limit */
    int32_t is_car;
    double h;
    double n_steps; /* the first sample index that is timed out (pgr.library.hybrid.rules.steps_until_timeout) */
    double pos_tol2, head_tol, stop_speed, stop_turn, stop_ratio2, capture2;
    double stall_at_goal; /* 1: a stall inside the position tolerance is a stop too (the complete strategy) */
    double max_crossings; /* the complete strategy's chatter rule: a stop at this many crossings since crossings_base;
                             inf: off */
} pgr_params;

/* u1 (2-18) and the demanded turn rate w = -lambda e + theta_r' (2-19), overflow-safe: the gradient
 * term on positions scaled by max(|x|, n|y|); theta_r = atan(n y / x), on the y-axis the limit from
 * the right, 0 at the origin (pgr.library.laws.pgr_origin). c, s: cos and sin of the heading. The vector atan is
 * called after the divisions, which then run while it does. */
static inline __attribute__((always_inline)) V pgr_turn_demand(V xi, V yi, V ti, V c, V s, V l1, V l2, double n,
                                                               double lambda, V *u1_out)
{
    const V zero = VB(0.0), one = VB(1.0);
    const V u1 = -(l1 * xi * c + l2 * yi * s);
    const V sc = VMAX(VABS(xi), n * VABS(yi));
    const M sc0 = VEQ(sc, zero);
    const V inv = one / VSEL(sc0, one, sc); /* one division instead of two */
    const V xs = xi * inv, ys = yi * inv;
    const V den = xs * xs + (n * ys) * (n * ys);
    const V u1s = -(l1 * xs * c + l2 * ys * s);
    const V ff = VSEL(sc0, zero, n * (xs * s - ys * c) * u1s / VSEL(sc0, one, den));
    const M x0 = VEQ(xi, zero);
    const V q = n * yi / VSEL(x0, one, xi);
    const V axis = VSEL(VGT(yi, zero), VB(HALF_PI), VSEL(VLT(yi, zero), VB(-HALF_PI), zero));
    const V thr = VSEL(x0, axis, VATAN(q));
    *u1_out = u1;
    return -lambda * (ti - thr) + ff; /* unicycle: u2; car: N / L (tan(u2) = N / u1) */
}

/* The exact arc over h (pgr.library.models.arc_step) from (x, y, theta) with c, s = cos, sin(theta) (already
 * known from the law) and sh = sin(half), half = omega h / 2: the cos and sin of the mid heading theta + half
 * by the angle sum, two vector sin calls fewer; cos(half) = +-sqrt(1 - sin(half)^2), negative only for
 * pi/2 < |half| < 3 pi/2 (mod 2 pi). */
static inline __attribute__((always_inline)) void pgr_arc(V xi, V yi, V ti, V c, V s, V u1, V half, V sh, double h,
                                                          V *xn, V *yn, V *tn)
{
    const V hs = half * half;
    const V sinc = VSEL(VLT(VABS(half), VB(1e-4)), 1.0 - hs / 6.0 + hs * hs / 120.0,
                        sh / VSEL(VEQ(half, VB(0.0)), VB(1.0), half));
    const V ds = u1 * h * sinc;
    const V hw = half - TWO_PI * VRINT(half * (1.0 / TWO_PI));
    const V chm = VSQRT(VMAX(1.0 - sh * sh, VB(0.0)));
    const V ch = VSEL(VLT(HALF_PI - VABS(hw), VB(0.0)), -chm, chm); /* copysign(chm, pi/2 - |hw|) */
    *xn = xi + ds * (c * ch - s * sh);
    *yn = yi + ds * (s * ch + c * sh);
    *tn = ti + 2.0 * half;
}

/* One sample of the car-like (or two-wheeled) step of the robots at g, g + PGR_LANES, ... (nv vectors of
 * PGR_LANES robots; nv a constant at each call): the law, the saturation and the arc; the gains per robot
 * (lambda1[g], lambda2[g]) or the same for all (*lambda1, *lambda2). The nv vectors go through each stage side by side:
 * one vector's step is a chain of dependent operations (sin, the law, atan, the clamp, sin, the arc) that the
 * processor cannot overlap with the next vector's (it is longer than the reorder window), two chains side by
 * side keep its units busy (two are faster than one, four no faster than two: docs/performance.md, "Two vectors
 * side by side"). Each lane's operations are the same, so are its bits. The loops over the nv vectors are unrolled
 * (PGR_UNROLL): gcc 12 left the law's loop rolled, its values in stack arrays indexed by j, which costs instructions
 * and time (docs/performance.md, "The pair's loops unrolled"). */
#define PGR_UNROLL _Pragma("GCC unroll 2")
/* pgr_dynamics in its two stages: pgr_law (the loads, the cos and sin of the heading, the law with its atan, the
 * clamp: u1, omega and half = omega h / 2) and pgr_move (sin(half), the sample's last vector call, and the arc).
 * Between them the hybrid loop finds whether the rules can be left out (pgr_maybe). */
static inline __attribute__((always_inline)) void pgr_law(long g, int nv, const double *x, const double *y,
                                                          const double *theta, const double *lambda1, const double *lambda2,
                                                          int per_robot, double n, double lambda, double T, double L,
                                                          double h, int car, V *xi, V *yi, V *ti, V *c, V *s, V *u1,
                                                          V *omega, V *half)
{
    PGR_UNROLL for (int j = 0; j < nv; j++) {
        const long gj = g + (long)j * PGR_LANES;
        xi[j] = VLD(x + gj);
        yi[j] = VLD(y + gj);
        ti[j] = VLD(theta + gj);
        c[j] = VSIN(ti[j] + HALF_PI);
    }
    PGR_UNROLL for (int j = 0; j < nv; j++) s[j] = VSIN(ti[j]);
    PGR_UNROLL for (int j = 0; j < nv; j++) {
        const long gj = g + (long)j * PGR_LANES;
        const V l1 = per_robot ? VLD(lambda1 + gj) : VB(*lambda1), l2 = per_robot ? VLD(lambda2 + gj) : VB(*lambda2);
        const V w = pgr_turn_demand(xi[j], yi[j], ti[j], c[j], s[j], l1, l2, n, lambda, &u1[j]);
        const V lim = VABS(u1[j]) * T / L;
        omega[j] = car ? VMIN(VMAX(w, -lim), lim) : w;
        half[j] = 0.5 * omega[j] * h;
    }
}
static inline __attribute__((always_inline)) void pgr_move(int nv, const V *xi, const V *yi, const V *ti,
                                                           const V *c, const V *s, const V *u1, const V *half,
                                                           double h, V *xn, V *yn, V *tn)
{
    V sh[PGR_PAIR];
    PGR_UNROLL for (int j = 0; j < nv; j++) sh[j] = VSIN(half[j]);
    PGR_UNROLL for (int j = 0; j < nv; j++)
        pgr_arc(xi[j], yi[j], ti[j], c[j], s[j], u1[j], half[j], sh[j], h, &xn[j], &yn[j], &tn[j]);
}
static inline __attribute__((always_inline)) void pgr_dynamics(long g, int nv, const double *x, const double *y,
                                                               const double *theta, const double *lambda1,
                                                               const double *lambda2, int per_robot, double n,
                                                               double lambda, double T, double L, double h, int car,
                                                               V *u1, V *omega, V *xn, V *yn, V *tn)
{
    V xi[PGR_PAIR], yi[PGR_PAIR], ti[PGR_PAIR], c[PGR_PAIR], s[PGR_PAIR], half[PGR_PAIR];
    pgr_law(g, nv, x, y, theta, lambda1, lambda2, per_robot, n, lambda, T, L, h, car, xi, yi, ti, c, s, u1, omega, half);
    pgr_move(nv, xi, yi, ti, c, s, u1, half, h, xn, yn, tn);
}

/* A step taken where `go` is set: the new pose, the clock, the path length and the peak curvature |theta'| / |u1|
 * (divided where `moving`, |u1| != 0, is set; 0 elsewhere). full (a constant): `go` and `moving` are known to be set
 * in every lane, and the stores are whole (where a store under a test is a blend with the old numbers, PGR_BLEND, a whole
 * store saves a load and a blend: docs/performance.md, "Stores: a blend under a test, whole where every lane runs"). */
#define PGR_VST(p, m, v)                                                                                               \
    do {                                                                                                               \
        if (full) VSTA((p), (v));                                                                                      \
        else VST((p), (m), (v));                                                                                       \
    } while (0)
/* The counts of the step (the clock, the path length, the peak curvature) and its pose: pgr_commit is the two. The
 * hybrid loop takes a plain step's counts before its arc and its pose after (pgr_maybe). */
static inline __attribute__((always_inline)) void pgr_commit_counts(long g, M go, M moving, V stp, V au1, V omega,
                                                                    double h, double *steps, double *path,
                                                                    double *kappa, const int full)
{
    PGR_VST(steps + g, go, stp + 1.0);
    /* fused by hand (where the machine has a multiply-add): gcc's contraction of a * b + c depends on the code
       around it (an earlier version of the paired loop fused this product in one copy and not in the other), and
       a robot's bits must not depend on the copy of the loop it runs in */
    PGR_VST(path + g, go, VFMA(au1, VB(h), VLD(path + g)));
    V ratio;
    if (full) ratio = VABS(omega) / au1; /* u1 != 0 in every lane (the plain step): no select of the divisor */
    else ratio = VDIVZ(moving, VABS(omega), au1);
    PGR_VST(kappa + g, go, VMAX(VLD(kappa + g), ratio));
}
static inline __attribute__((always_inline)) void pgr_commit_pose(long g, M go, V xn, V yn, V tn, double *x,
                                                                  double *y, double *theta, const int full)
{
    PGR_VST(x + g, go, xn);
    PGR_VST(y + g, go, yn);
    PGR_VST(theta + g, go, tn);
}
static inline __attribute__((always_inline)) void pgr_commit(long g, M go, M moving, V xn, V yn, V tn, V stp, V au1,
                                                             V omega, double h, double *x, double *y, double *theta,
                                                             double *steps, double *path, double *kappa,
                                                             const int full)
{
    pgr_commit_pose(g, go, xn, yn, tn, x, y, theta, full);
    pgr_commit_counts(g, go, moving, stp, au1, omega, h, steps, path, kappa, full);
}
#undef PGR_VST

/* x * x + y * y rounded as pgr.library.hybrid.rules rounds it: each product on its own, then the sum. gcc would fuse one
 * product into the sum (a multiply-add rounds once), and a robot exactly on a tolerance (|(x, y)| = 0.01 m) would
 * then meet the rule in one engine and not in the other (tests/library/simulation/test_batch.py). With explicit vectors an empty asm
 * keeps the products apart (no instruction); the portable build's vectorised loop cannot hold one, and may fuse. */
#if PGR_EXPLICIT
#define PGR_APART(v)                                                                                                   \
    __extension__({                                                                                                    \
        V pgr_apart_ = (v);                                                                                            \
        __asm__("" : "+x"(pgr_apart_));                                                                               \
        pgr_apart_;                                                                                                    \
    })
#else
#define PGR_APART(v) (v)
#endif
static inline __attribute__((always_inline)) V pgr_norm2(V a, V b) { return PGR_APART(a * a) + PGR_APART(b * b); }

/* status: 0 running, 1 converged, 2 stopped (the driver may switch gains and reset to 0),
 * 3 time-out. steps[i] is the robot's own sample index (its clock). */
/* The state arrays and the settings of a block's loop, in one place for the two functions below. */
#define PGR_STATE_ARGS                                                                                                 \
    double *restrict x, double *restrict y, double *restrict theta, const double *restrict lambda1,                         \
        const double *restrict lambda2, double *restrict status, double *restrict steps, double *restrict crossings,     \
        double *restrict u1_at_stop, double *restrict sign, double *restrict reversals, double *restrict path,      \
        double *restrict kappa, const double *restrict crossings_base
#define PGR_STATE                                                                                                      \
    x, y, theta, lambda1, lambda2, status, steps, crossings, u1_at_stop, sign, reversals, path, kappa, crossings_base

/* The terms of a vector's `maybe` (the lanes where a rule might fire or a count change) that pgr_rules and pgr_maybe
 * share: the time-out (in copies that can reach it) and the complete strategy's chatter limit. */
static inline __attribute__((always_inline)) M pgr_maybe_late(long g, const pgr_params *q, const int complete,
                                                              const int timing_out, V stp, const double *crossings,
                                                              const double *crossings_base)
{
    M m = MALL(0);
    if (timing_out) m |= VGE(stp, VB(q->n_steps));
    if (complete) m |= VGE(VLD(crossings + g) - VLD(crossings_base + g), VB(q->max_crossings));
    return m;
}

/* The rules at one sample for the vector at g (PGR_LANES robots) whose step (u1, omega) to (xn, yn, tn) is
 * known, in the order of pgr.library.hybrid.rules.evaluate, and the step taken where no rule ends the robot. */
static inline __attribute__((always_inline)) void
pgr_rules(long g, const pgr_params *p, const int complete, const int timing_out, M active, V u1, V omega, V xn,
          V yn, V tn, PGR_STATE_ARGS)
{
    const double h = p->h, n_steps = p->n_steps;
    const double pos_tol2 = p->pos_tol2, head_tol = p->head_tol, stop_speed = p->stop_speed,
                 stop_turn = p->stop_turn, stop_ratio2 = p->stop_ratio2, capture2 = p->capture2,
                 stall_at_goal = p->stall_at_goal, max_crossings = p->max_crossings;
    /* the rules' tests are masks combined by & and |; a state array is written only where it changes */
    const V zero = VB(0.0), one = VB(1.0);
    /* the rules at this sample, in the order of pgr.library.hybrid.rules.evaluate. The state is read again: with
       explicit vectors a load costs less than a value kept alive across the vector calls, which is
       spilled (gcc's vectoriser merges the loads) */
    const V xi = VLD(x + g), yi = VLD(y + g), ti = VLD(theta + g), prev = VLD(sign + g), stp = VLD(steps + g);
    const V r2 = pgr_norm2(xi, yi);
    const V au1 = VABS(u1);
    const M near = VLE(r2, VB(pos_tol2));
    const M slow = VLT(au1, VB(stop_speed));
    if (PGR_WHOLE) {
        /* a rule can fire or a count change only near the goal, slow (a capture too), across x = 0, with
           u1 off its last sign, at the time-out or at the chatter limit: where no running lane of the vector is
           any of these, each takes the plain step (what the rules below do there). (One test on the least of
           r2 - pos_tol2, |u1| - stop_speed, xi xn and prev u1 is slower than the four.) */
        M maybe = near | slow | VLE(xi * xn, zero) | VLE(prev * u1, zero);
        if (timing_out || complete) maybe |= pgr_maybe_late(g, p, complete, timing_out, stp, crossings, crossings_base);
        /* u1 != 0 in every running lane below (prev * u1 > 0). The usual case first, in one test: every lane runs
           and none can meet a rule */
        if (PGR_BLEND && MFULL(active & MNOT(maybe))) {
            pgr_commit(g, active, active, xn, yn, tn, stp, au1, omega, h, x, y, theta, steps, path, kappa, 1);
            return;
        }
        if (!MANY(active & maybe)) {
            pgr_commit(g, active, active, xn, yn, tn, stp, au1, omega, h, x, y, theta, steps, path, kappa, 0);
            return;
        }
    }
    const V wrapped = ti - TWO_PI * VRINT(ti * (1.0 / TWO_PI));
    const M at_goal = near & VLE(VABS(wrapped), VB(head_tol));
    const M stalled = VLE(r2, VB(capture2)) & slow & MALL(capture2 > 0.0);
    const M conv = at_goal | stalled; /* converged or captured */
    const V l1 = VLD(lambda1 + g), l2 = VLD(lambda2 + g);
    const V g2 = (l1 * xi) * (l1 * xi) + (l2 * yi) * (l2 * yi);
    /* without the complete strategy stall_at_goal = 0 and max_crossings = inf: its terms are 0 */
    const M away = MNOT(near) & VLT(u1 * u1, stop_ratio2 * g2);
    const M stall = MNOT(conv) & slow & VLT(VABS(omega), VB(stop_turn)) &
                    (complete ? (M)(away | (MALL(stall_at_goal != 0.0) & near)) : away);
    const V cr = VLD(crossings + g);
    const M chatter = complete ? VGE(cr - VLD(crossings_base + g), VB(max_crossings)) : MALL(0);
    const M stop = complete ? (M)(stall | (MNOT(conv) & chatter)) : stall;
    const M tout = timing_out ? (M)(MNOT(conv) & MNOT(stop) & VGE(stp, VB(n_steps))) : MALL(0);
    const M go = active & MNOT(conv) & MNOT(stop) & MNOT(tout);
    const M cross = ((VLT(xi, zero) & VGT(xn, zero)) | (VGT(xi, zero) & VLT(xn, zero))) &
                    VGT(pgr_norm2(xn, yn), VB(pos_tol2));
    /* pgr.library.hybrid.rules.reversal: the last nonzero sign of u1 changed; the sign is +-1 or 0, so
       prev * u1 < 0 is exactly "both nonzero and opposite" */
    const M rev = VLT(prev * u1, zero);
    const M moving = VNE(au1, zero);
    /* the status changes at most once: conv, stop and tout exclude each other */
    VST(status + g, active & (conv | stop | tout), VSEL(conv, one, VSEL(stop, VB(2.0), VB(3.0))));
    VST(u1_at_stop + g, active & stop, u1);
    pgr_commit(g, go, moving, xn, yn, tn, stp, au1, omega, h, x, y, theta, steps, path, kappa, 0);
    VST(sign + g, go & moving, VSEL(VLT(u1, zero), VB(-1.0), one));
    VST(crossings + g, go & cross, cr + 1.0);
    VST(reversals + g, go & rev, VLD(reversals + g) + 1.0);
}

/* The lanes of the vector at g where pgr_rules might not take the plain step at this sample, found before the arc
 * (pgr_move): a superset of pgr_rules' own `maybe`, so that where it is set in no lane of a vector whose robots all
 * run, the rules would take the plain step (pgr_commit with full = 1 on AVX2; AVX-512's masked stores with every lane
 * set, the same numbers). The hybrid loop then takes that step's counts at once and its pose after the arc, stored as
 * the bare step stores it: the same numbers, without the values the rules keep alive across the arc's vector call
 * (they would spill to the stack around it). The arc's x is
 * not known yet, so its crossing of x = 0 is bounded: the arc moves x by |ds cos(theta + half)| <= |u1| h (|ds| =
 * |u1| h |sin(half) / half|), and xi xn <= 0 (a change of sign, a zero, or a product that underflows) needs |xi| <=
 * |u1| h (1 + 1e-6) + 1e-150 (the margins cover rounding). near is taken with a margin too: this r2 may be fused
 * into a multiply-add, the rules' (pgr_norm2) is not. The other tests are pgr_rules' own. */
static inline __attribute__((always_inline)) M pgr_maybe(long g, const pgr_params *q, const int complete,
                                                          const int timing_out, V u1, const double *x,
                                                          const double *y, const double *steps,
                                                          const double *crossings, const double *sign,
                                                          const double *crossings_base)
{
    const V zero = VB(0.0);
    const V xi = VLD(x + g), yi = VLD(y + g), au1 = VABS(u1);
    M maybe = VLE(xi * xi + yi * yi, VB(q->pos_tol2 * (1.0 + 1e-9) + 1e-300)) | VLT(au1, VB(q->stop_speed)) |
              VLE(VABS(xi), VFMA(au1, VB(q->h * (1.0 + 1e-6)), VB(1e-150))) | VLE(VLD(sign + g) * u1, zero);
    if (timing_out || complete)
        maybe |= pgr_maybe_late(g, q, complete, timing_out, VLD(steps + g), crossings, crossings_base);
    return maybe;
}
/* pgr_maybe inside run_block_as, with its settings and state */
#define PGR_MAYBE(g, u1) pgr_maybe((g), &q, complete, timing_out, (u1), x, y, steps, crossings, sign, crossings_base)

/* car, complete and timing_out are constants in each copy (see run_block): each copy leaves out the work
 * whose result it knows (the turn-rate clamp of a two-wheeled robot, the complete strategy's rules, a time-out
 * no robot of the block can reach in this chunk), with the same results to the last bit. With explicit vectors
 * two vectors are stepped side by side (pgr_dynamics), two whose robots have all ended are skipped (a pair with one
 * such vector is stepped whole, its idle lanes' results not stored: a test for it costs more than it saves, since in
 * the engine such pairs are rare, its running robots gather in a block's first lanes at each segment), and an odd
 * vector at the end runs alone. */
static inline __attribute__((always_inline)) void run_block_as(long lo, long hi, const pgr_params *p,
                                                               int32_t chunk, const int car, const int complete,
                                                               const int timing_out, PGR_STATE_ARGS)
{
    /* the parameters as a local copy: loads through p inside the loop could alias the stores and block
       vectorisation */
    const pgr_params q = *p;
    const double n = q.n, lambda = q.lambda, L = q.wheelbase, T = q.tan_max, h = q.h;
    for (int32_t k = 0; k < chunk; k++) {
#if PGR_EXPLICIT
        long g = lo;
        for (; g + 2 * PGR_LANES <= hi; g += 2 * PGR_LANES) {
            const M on0 = VEQ(VLD(status + g), VB(0.0)); /* a robot of the vector runs */
            const M on1 = VEQ(VLD(status + g + PGR_LANES), VB(0.0));
            V u1[2], omega[2], xn[2], yn[2], tn[2];
            if (MANY(on0 | on1)) {
                V xi[2], yi[2], ti[2], c[2], s[2], half[2];
                pgr_law(g, 2, x, y, theta, lambda1, lambda2, 1, n, lambda, T, L, h, car, xi, yi, ti, c, s, u1, omega, half);
                /* the usual case: every robot of the two vectors runs and takes the plain step (pgr_maybe), its
                   counts now, its pose after the arc. The arc is written out in each branch: computed once before
                   them, its results spill to the stack; the two copies are the same lines on the same values
                   (tests/library/simulation/test_kernel_builds.py checks a robot's bits beside robots that take
                   either) */
                const int plain = MFULL(on0 & on1 & MNOT(PGR_MAYBE(g, u1[0]) | PGR_MAYBE(g + PGR_LANES, u1[1])));
                if (plain) {
                    PGR_UNROLL for (int j = 0; j < 2; j++) {
                        const long gj = g + (long)j * PGR_LANES;
                        pgr_commit_counts(gj, MALL(1), MALL(1), VLD(steps + gj), VABS(u1[j]), omega[j], h, steps,
                                          path, kappa, 1);
                    }
                }
                /* (two tests of plain, not one: with one, gcc allocates the registers worse) */
                if (plain) {
                    pgr_move(2, xi, yi, ti, c, s, u1, half, h, xn, yn, tn);
                    PGR_UNROLL for (int j = 0; j < 2; j++)
                        pgr_commit_pose(g + (long)j * PGR_LANES, MALL(1), xn[j], yn[j], tn[j], x, y, theta, 1);
                } else {
                    pgr_move(2, xi, yi, ti, c, s, u1, half, h, xn, yn, tn);
                    pgr_rules(g, &q, complete, timing_out, on0, u1[0], omega[0], xn[0], yn[0], tn[0], PGR_STATE);
                    /* the first vector's rules before the second's: left to itself gcc interleaves the two, and the
                       values the two keep alive at once spill */
                    __asm__ volatile("" ::: "memory");
                    pgr_rules(g + PGR_LANES, &q, complete, timing_out, on1, u1[1], omega[1], xn[1], yn[1], tn[1],
                              PGR_STATE);
                }
            }
        }
        if (g < hi) { /* an odd vector at the end */
            const M on = VEQ(VLD(status + g), VB(0.0));
            if (MANY(on)) {
                V u1, omega, xn, yn, tn;
                pgr_dynamics(g, 1, x, y, theta, lambda1, lambda2, 1, n, lambda, T, L, h, car, &u1, &omega, &xn, &yn, &tn);
                pgr_rules(g, &q, complete, timing_out, on, u1, omega, xn, yn, tn, PGR_STATE);
            }
        }
#else
        /* independent robots: tell gcc so (restrict is lost when this is inlined into the OpenMP region) */
#pragma omp simd
        for (long g = lo; g < hi; g++) {
            V u1, omega, xn, yn, tn;
            pgr_dynamics(g, 1, x, y, theta, lambda1, lambda2, 1, n, lambda, T, L, h, car, &u1, &omega, &xn, &yn, &tn);
            pgr_rules(g, &q, complete, timing_out, status[g] == 0.0, u1, omega, xn, yn, tn, PGR_STATE);
        }
#endif
    }
}
#undef PGR_MAYBE

/* The robots ready to run that wait outside the kernel's lanes (pgr.library.simulation.batch: the worker's reserve): the
 * state is `rows` rows of doubles `stride` apart from `state` (the kernel's arrays are some of them, the
 * driver's own, such as the robot's id, the others), and ready[0 .. *nready) are the columns, past the lanes, of
 * robots ready to run (status 0), taken from the end. NULL: no reserve. */
typedef struct {
    double *state;
    long stride;
    int32_t rows;
    const int64_t *ready;
    int64_t *nready;
} pgr_reserve;

/* A lane whose robot is not running (it ended, stopped or is in a manoeuvre) takes the next robot of the reserve:
 * the two columns of every row are swapped, so the robot that left (its status says why) waits in the reserve's
 * column for the driver, and no robot's numbers change. Atomic: the threads of one call share the reserve. 0 when
 * the reserve is empty (*nready then ends below 0: the caller sets it back to 0). */
static int pgr_take_ready(long lane, const pgr_reserve *r)
{
    const int64_t j = __atomic_sub_fetch(r->nready, 1, __ATOMIC_RELAXED);
    if (j < 0) return 0;
    const long col = (long)r->ready[j];
    double *base = r->state;
    for (int32_t k = 0; k < r->rows; k++, base += r->stride) {
        const double t = base[lane];
        base[lane] = base[col];
        base[col] = t;
    }
    return 1;
}

#if PGR_EXPLICIT
/* The running robots of lanes lo .. hi to the lowest of them: the last running lane and the first idle one swap
 * their columns in every row of the reserve's state (as pgr_take_ready does), until no idle lane is below a
 * running one; the end of the running lanes is returned. A robot's numbers do not depend on its lane; the driver
 * finds its robots by their id row. (The portable build runs every lane of its loop anyway: it gathers none.) */
static long pgr_gather(long lo, long hi, const double *status, const pgr_reserve *r)
{
    long i = lo, j = hi - 1;
    for (;;) {
        while (i < j && status[i] == 0.0) i++;
        while (j > i && status[j] != 0.0) j--;
        if (i >= j) break;
        double *base = r->state;
        for (int32_t k = 0; k < r->rows; k++, base += r->stride) {
            const double t = base[i];
            base[i] = base[j];
            base[j] = t;
        }
        i++;
        j--;
    }
    while (i < hi && status[i] == 0.0) i++; /* i: the first idle lane, all running robots are below it */
    return i;
}
#endif

/* A block of robots for up to `chunk` samples, in segments of PGR_SEGMENT samples. Before each segment the lanes
 * whose robots no longer run take ready robots of the reserve (if any), the block stops when none of its robots
 * runs, and the segment runs in the copy of the loop for this model, strategy and clock. */
#ifndef PGR_SEGMENT
#define PGR_SEGMENT 16
#endif
static void run_block(long lo, long hi, const pgr_params *p, int32_t chunk, double *x, double *y, double *theta,
                      const double *lambda1, const double *lambda2, double *status, double *steps, double *crossings,
                      double *u1_at_stop, double *sign, double *reversals, double *path, double *kappa,
                      const double *crossings_base, const pgr_reserve *reserve)
{
    /* not isfinite(): finite-math-only folds it to 1. A count never exceeds 2^53, so a larger max_crossings (inf:
       off) never fires */
    const int complete = p->stall_at_goal != 0.0 || p->max_crossings <= 9007199254740992.0;
#define PGR_NAME_OF(name, row) name,
    const double *const arrays[14] = {PGR_STATE_ROWS(PGR_NAME_OF)};
#undef PGR_NAME_OF
    const int fixed = pgr_state_layout(arrays);
#define PGR_FIXED_ARG(name, row) , x + (long)(row) * PGR_STATE_STRIDE
    for (int32_t k = 0; k < chunk; k += PGR_SEGMENT) {
        const int32_t seg = (chunk - k < PGR_SEGMENT) ? chunk - k : PGR_SEGMENT;
        /* the running robots and the latest clock among them (a sum and a max vectorise; an OR reduction does not) */
        double running = 0.0, latest = 0.0;
        for (long i = lo; i < hi; i++) {
            const int on = status[i] == 0.0;
            running += on ? 1.0 : 0.0;
            latest = fmax(latest, on ? steps[i] : 0.0);
        }
        if (reserve && running < (double)(hi - lo) && __atomic_load_n(reserve->nready, __ATOMIC_RELAXED) > 0) {
            for (long i = lo; i < hi; i++) {
                if (status[i] == 0.0) continue;
                if (!pgr_take_ready(i, reserve)) break;
                running += 1.0;
                latest = fmax(latest, steps[i]); /* a restarted robot comes in with its own clock */
            }
        }
        if (running == 0.0) break;
        long end = hi; /* the segment runs lanes lo .. end */
#if PGR_EXPLICIT
        /* lanes still idle (the reserve had too few ready robots): the running robots move to the block's first
           lanes, and the segment runs only the vectors that hold them, instead of running vectors with idle lanes */
        if (reserve && running < (double)(hi - lo)) {
            const long r = pgr_gather(lo, hi, status, reserve) - lo;
            end = lo + (r + PGR_LANES - 1) / PGR_LANES * PGR_LANES;
        }
#endif
        /* a robot's clock grows by at most one a sample */
        const int timing_out = latest + (double)seg - 1.0 >= p->n_steps;
#define PGR_RUN(CAR, COMPLETE, TIMING_OUT)                                                                            \
    do {                                                                                                               \
        if (fixed)                                                                                                     \
            run_block_as(lo, end, p, seg, CAR, COMPLETE, TIMING_OUT PGR_STATE_ROWS(PGR_FIXED_ARG));               \
        else                                                                                                           \
            run_block_as(lo, end, p, seg, CAR, COMPLETE, TIMING_OUT, x, y, theta, lambda1, lambda2, status, steps, crossings, \
                         u1_at_stop, sign, reversals, path, kappa, crossings_base);                                     \
    } while (0)
        if (p->is_car) {
            if (complete) {
                if (timing_out) PGR_RUN(1, 1, 1); else PGR_RUN(1, 1, 0);
            } else {
                if (timing_out) PGR_RUN(1, 0, 1); else PGR_RUN(1, 0, 0);
            }
        } else {
            if (complete) {
                if (timing_out) PGR_RUN(0, 1, 1); else PGR_RUN(0, 1, 0);
            } else {
                if (timing_out) PGR_RUN(0, 0, 1); else PGR_RUN(0, 0, 0);
            }
        }
#undef PGR_RUN
#undef PGR_FIXED_ARG
    }
}

/* The robots past the last whole vector (count % PGR_VEC of them) run in a vector of their own: copied into
 * PGR_VEC-lane buffers padded with inactive lanes (status 1), run by the same loop, copied back. Left in place
 * they would run in gcc's scalar remainder loop, with glibc's scalar sin and atan instead of libmvec's, and a
 * robot's last bits would depend on the lane it runs in (a test checks they do not). PGR_VEC = 8, the doubles of one 512-bit vector, a multiple of every narrower width. */
#define PGR_VEC 8
_Static_assert(PGR_VEC % PGR_LANES == 0, "the tail's vector is a whole number of the build's");
static void run_tail(long lo, long count, const pgr_params *p, int32_t chunk, double *x, double *y, double *theta,
                     const double *lambda1, const double *lambda2, double *status, double *steps, double *crossings,
                     double *u1_at_stop, double *sign, double *reversals, double *path, double *kappa,
                     const double *crossings_base)
{
    const long n = count - lo;
    double b[14][PGR_VEC];
    double *arr[14] = {x, y, theta, (double *)lambda1, (double *)lambda2, status, steps, crossings, u1_at_stop, sign,
                       reversals, path, kappa, (double *)crossings_base};
    for (int a = 0; a < 14; a++)
        for (long j = 0; j < PGR_VEC; j++) b[a][j] = arr[a][lo + (j < n ? j : 0)];
    for (long j = n; j < PGR_VEC; j++) b[5][j] = 1.0; /* padding: converged, never moves */
    run_block(0, PGR_VEC, p, chunk, b[0], b[1], b[2], b[3], b[4], b[5], b[6], b[7], b[8], b[9], b[10], b[11], b[12],
              b[13], NULL); /* no reserve: its columns are in the arrays, not in these buffers */
    for (int a = 0; a < 14; a++) {
        if (a == 3 || a == 4 || a == 13) continue; /* lambda1, lambda2, crossings_base: read only */
        for (long j = 0; j < n; j++) arr[a][lo + j] = b[a][j];
    }
}

/* Seconds of this thread: wall (CLOCK_MONOTONIC) and CPU (CLOCK_THREAD_CPUTIME_ID, the time this thread
 * was actually running, whatever else the machine does). */
static inline void pgr_clocks(double *wall, double *cpu)
{
    struct timespec a, b;
    clock_gettime(CLOCK_MONOTONIC, &a);
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &b);
    *wall = a.tv_sec + 1e-9 * a.tv_nsec;
    *cpu = b.tv_sec + 1e-9 * b.tv_nsec;
}

/* Run every robot of the lanes 0 .. count for up to `chunk` samples; OpenMP threads over blocks of robots, never
 * more threads than blocks (an idle thread would only cost a wake-up). busy (NULL, or 3 doubles a thread): each
 * thread adds its wall and CPU seconds inside blocks and the number of blocks it ran, the load balance of the call.
 * The reserve (state, stride, rows, ready, nready; ready NULL: none, see pgr_reserve): a lane whose robot ends,
 * stops or starts a manoeuvre takes a ready robot of the reserve at the next segment, the robot that left waits
 * in the reserve's column for the driver; lanes left idle then take the block's last running robots (pgr_gather,
 * explicit builds). The robots past the last whole vector take none. */
void pgr_batch_chunk_refill(long count, const pgr_params *p, int32_t chunk, int32_t nthreads,
                            double *x, double *y, double *theta, const double *lambda1, const double *lambda2,
                            double *status, double *steps, double *crossings, double *u1_at_stop, double *sign,
                            double *reversals, double *path, double *kappa, const double *crossings_base, double *busy,
                            double *state, long stride, int32_t rows, const int64_t *ready, int64_t *nready)
{
    const pgr_reserve reserve = {state, stride, rows, ready, nready};
    const pgr_reserve *r = (ready && nready && state) ? &reserve : NULL;
    const long block = PGR_BLOCK; /* a multiple of PGR_VEC */
    const long whole = count - count % PGR_VEC; /* robots in whole vectors; the rest: run_tail */
    const long nblocks = (whole + block - 1) / block;
    const int32_t nt = (nblocks < nthreads) ? (int32_t)(nblocks > 0 ? nblocks : 1) : nthreads;
    if (whole < count) {
        double w0 = 0.0, c0 = 0.0, w1, c1;
        if (busy) pgr_clocks(&w0, &c0);
        run_tail(whole, count, p, chunk, x, y, theta, lambda1, lambda2, status, steps, crossings, u1_at_stop, sign,
                 reversals, path, kappa, crossings_base);
        if (busy) {
            pgr_clocks(&w1, &c1);
            busy[0] += w1 - w0;
            busy[1] += c1 - c0;
        }
    }
#pragma omp parallel num_threads(nt) if (nt > 1)
    {
        double w0 = 0.0, c0 = 0.0, w1, c1;
        long mine = 0;
        if (busy) pgr_clocks(&w0, &c0);
#pragma omp for schedule(dynamic, 1) nowait
        for (long b = 0; b < nblocks; b++) {
            const long lo = b * block, hi = (lo + block < whole) ? lo + block : whole;
            run_block(lo, hi, p, chunk, x, y, theta, lambda1, lambda2, status, steps, crossings, u1_at_stop, sign,
                      reversals, path, kappa, crossings_base, r);
            mine++;
        }
        if (busy) {
            pgr_clocks(&w1, &c1);
            const int t = omp_get_thread_num();
            busy[3 * t] += w1 - w0;
            busy[3 * t + 1] += c1 - c0;
            busy[3 * t + 2] += (double)mine;
        }
    }
    if (r && *nready < 0) *nready = 0; /* taken from an empty reserve */
}

/* pgr_batch_chunk_refill without a reserve. */
void pgr_batch_chunk(long count, const pgr_params *p, int32_t chunk, int32_t nthreads,
                     double *x, double *y, double *theta, const double *lambda1, const double *lambda2,
                     double *status, double *steps, double *crossings, double *u1_at_stop, double *sign,
                     double *reversals, double *path, double *kappa, const double *crossings_base, double *busy)
{
    pgr_batch_chunk_refill(count, p, chunk, nthreads, x, y, theta, lambda1, lambda2, status, steps, crossings, u1_at_stop,
                           sign, reversals, path, kappa, crossings_base, busy, NULL, 0, 0, NULL, NULL);
}

/* The complete strategy's manoeuvres (pgr.library.hybrid.manoeuvre): robot i (lane[i] in the kernel's arrays) plays
 * pieces of constant (u1, theta') = (pu1, pom)[i * width + k] up to arc length ends[i * width + k], from its
 * sample k0[i] on, for up to `chunk` samples: the piece at a sample is the one that contains v (steps h - k0 h)
 * (the number of ends <= it). state[i] is set to 1 when the manoeuvre is over (PGR-O takes over at that
 * sample) and 2 when the time allowed has passed first; it stays 0 while the manoeuvre goes on. */
/* no fused multiply-add here: the piece at a sample must be decided by the same roundings as
   pgr.library.hybrid.manoeuvre.command_at, (t - t0) * v against the cumulated lengths */
__attribute__((optimize("fp-contract=off"))) void pgr_manoeuvre_chunk(long count, const pgr_params *p, int32_t chunk, int32_t width, double v,
                         const double *lane, const double *k0, const double *ends, const double *pu1,
                         const double *pom, const double *npieces, double *state,
                         double *x, double *y, double *theta, double *steps, double *crossings, double *sign,
                         double *reversals, double *path, double *kappa, int32_t nthreads)
{
    const double h = p->h, n_steps = p->n_steps, pos_tol2 = p->pos_tol2;
#pragma omp parallel for schedule(dynamic, 64) num_threads(nthreads)
    for (long i = 0; i < count; i++) {
        const long l = (long)lane[i];
        for (int32_t c = 0; c < chunk; c++) {
            const double sarc = (steps[l] * h - k0[i] * h) * v;
            int32_t k = 0;
            while (k < width && ends[i * width + k] <= sarc) k++;
            if (k >= (int32_t)npieces[i]) { state[i] = 1.0; break; }
            if (steps[l] >= n_steps) { state[i] = 2.0; break; }
            const double u1 = pu1[i * width + k], omega = pom[i * width + k];
            const double xi = x[l], yi = y[l], ti = theta[l];
            /* exact arc over h (pgr.library.models.arc_step) */
            const double half = 0.5 * omega * h;
            const double hs = half * half;
            const double sinc = fabs(half) < 1e-4 ? 1.0 - hs / 6.0 + hs * hs / 120.0 : sin(half) / half;
            const double ds = u1 * h * sinc;
            const double xn = xi + ds * cos(ti + half), yn = yi + ds * sin(ti + half);
            const double cross = (((xi < 0.0) && (xn > 0.0)) || ((xi > 0.0) && (xn < 0.0))) &&
                                 (xn * xn + yn * yn > pos_tol2);
            const double sg = u1 > 0.0 ? 1.0 : (u1 < 0.0 ? -1.0 : 0.0);
            const double prev = sign[l];
            reversals[l] += (prev != 0.0 && sg != 0.0 && sg != prev) ? 1.0 : 0.0;
            if (sg != 0.0) sign[l] = sg;
            const double au1 = fabs(u1);
            if (au1 != 0.0) kappa[l] = fmax(kappa[l], fabs(omega) / au1);
            path[l] += au1 * h;
            crossings[l] += cross;
            x[l] = xn;
            y[l] = yn;
            theta[l] = ti + 2.0 * half;
            steps[l] += 1.0;
        }
    }
}

/* The bare step, the benchmark's limit (pgr bench: `limit`): the car-like law, the saturation and the exact
 * arc of the kernel above (the same functions, flags and blocks), every lane active, no rules, no events, no
 * per-robot gains. */
void pgr_bare_steps(long count, const pgr_params *p, int32_t n_steps, int32_t nthreads,
                    double *x, double *y, double *theta, double l1, double l2)
{
    const long block = PGR_BLOCK;
    const long whole = count - count % PGR_LANES; /* with explicit vectors the rest runs in a vector of its own */
    const long nblocks = (whole + block - 1) / block;
    const int32_t nt = (nblocks < nthreads) ? (int32_t)(nblocks > 0 ? nblocks : 1) : nthreads;
    const double n = p->n, lambda = p->lambda, L = p->wheelbase, T = p->tan_max, h = p->h;
#pragma omp parallel for schedule(dynamic, 1) num_threads(nt) if (nt > 1)
    for (long b = 0; b < nblocks; b++) {
        const long lo = b * block, hi = (lo + block < whole) ? lo + block : whole;
        for (int32_t k = 0; k < n_steps; k++) {
#if PGR_EXPLICIT
            for (long g = lo; g < hi; g += 2 * PGR_LANES) { /* two vectors side by side, as the engine's */
                V u1[2], omega[2], xn[2], yn[2], tn[2];
                /* each case with its own stores: a store loop over a variable count puts the results on the stack */
                if (g + PGR_LANES < hi) {
                    pgr_dynamics(g, 2, x, y, theta, &l1, &l2, 0, n, lambda, T, L, h, 1, u1, omega, xn, yn, tn);
                    VSTA(x + g + PGR_LANES, xn[1]);
                    VSTA(y + g + PGR_LANES, yn[1]);
                    VSTA(theta + g + PGR_LANES, tn[1]);
                } else {
                    pgr_dynamics(g, 1, x, y, theta, &l1, &l2, 0, n, lambda, T, L, h, 1, u1, omega, xn, yn, tn);
                }
                VSTA(x + g, xn[0]);
                VSTA(y + g, yn[0]);
                VSTA(theta + g, tn[0]);
            }
#else
#pragma omp simd
            for (long g = lo; g < hi; g++) {
                V u1, omega, xn, yn, tn;
                pgr_dynamics(g, 1, x, y, theta, &l1, &l2, 0, n, lambda, T, L, h, 1, &u1, &omega, &xn, &yn, &tn);
                VSTA(x + g, xn);
                VSTA(y + g, yn);
                VSTA(theta + g, tn);
            }
#endif
        }
    }
    if (whole < count) {
        double b[3][PGR_LANES];
        double *arr[3] = {x, y, theta};
        for (int a = 0; a < 3; a++)
            for (long j = 0; j < PGR_LANES; j++) b[a][j] = arr[a][whole + (whole + j < count ? j : 0)];
        for (int32_t k = 0; k < n_steps; k++) {
            V u1, omega, xn, yn, tn;
            pgr_dynamics(0, 1, b[0], b[1], b[2], &l1, &l2, 0, n, lambda, T, L, h, 1, &u1, &omega, &xn, &yn, &tn);
            VSTA(b[0], xn);
            VSTA(b[1], yn);
            VSTA(b[2], tn);
        }
        for (int a = 0; a < 3; a++)
            for (long j = 0; whole + j < count; j++) arr[a][whole + j] = b[a][j];
    }
}
