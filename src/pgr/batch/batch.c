/* pgr batch kernel: PGR-O to the origin for many robots at once (car-like with saturation, or
 * two-wheeled), zero-order hold with the exact arc of pgr.models.arc_step, and the hybrid rules of
 * pgr.hybrid.rules in their order (converged or captured, singular stop, time-out) plus y-axis
 * crossings, reversals, the path length and the peak curvature |theta'| / |u1| (the peak steering
 * is atan(L kappa)). This file is the one hand copy of those rules and of the law
 * (pgr.laws.pgr_origin.origin_evaluate); tests pin it to the NumPy engine, which calls them.
 *
 * The inner loop runs across robots and is branch-free (selects), so gcc vectorises it with
 * glibc's vector math (libmvec: sin, atan in AVX-512 / AVX2). cos(x) is written sin(x + pi/2):
 * gcc would otherwise fuse sin and cos into sincos, which has no vector variant. Gain switching
 * at a stop is done by the Python driver between chunks (pgr.batch). Compiled by pgr.batch on
 * first use with -O3 -march=native -ffast-math -fno-associative-math -fno-reciprocal-math
 * -fopenmp; every division is guarded, every special value (x = 0, the origin) is a select, so
 * finite-math-only is safe for finite inputs.
 */
#include <math.h>
#include <omp.h>
#include <stdint.h>
#include <time.h>

#ifndef PGR_BLOCK
#define PGR_BLOCK 2048 /* robots per block: a block's arrays should stay in cache */
#endif

#define HALF_PI 1.57079632679489661923
#define TWO_PI 6.28318530717958647692

typedef struct {
    double n, lam, wheelbase, tan_max; /* tan_max: tan(u2max); huge without a limit */
    int32_t is_car;
    double h;
    double n_steps; /* the first sample index that is timed out (pgr.hybrid.rules.steps_until_timeout) */
    double pos_tol2, head_tol, stop_speed, stop_turn, stop_ratio2, capture2;
    double stall_at_goal; /* 1: a stall inside the position tolerance is a stop too (the complete strategy) */
    double max_crossings; /* the complete strategy's chatter rule: a stop at this many crossings since cross_base;
                             inf: off */
} pgr_params;

/* u1 (2-18) and the demanded turn rate w = -lambda e + theta_r' (2-19), overflow-safe: the gradient
 * term on positions scaled by max(|x|, n|y|); theta_r = atan(n y / x), on the y-axis the limit from
 * the right, 0 at the origin (pgr.laws.pgr_origin). c, s: cos and sin of the heading. */
static inline double pgr_turn_demand(double xi, double yi, double ti, double c, double s, double l1, double l2,
                                     double n, double lam, double *u1_out)
{
    const double u1 = -(l1 * xi * c + l2 * yi * s);
    const double sc = fmax(fabs(xi), n * fabs(yi));
    const double inv = 1.0 / ((sc == 0.0) ? 1.0 : sc); /* one division instead of two */
    const double xs = xi * inv, ys = yi * inv;
    const double den = xs * xs + (n * ys) * (n * ys);
    const double u1s = -(l1 * xs * c + l2 * ys * s);
    const double ff = (sc == 0.0) ? 0.0 : n * (xs * s - ys * c) * u1s / ((sc == 0.0) ? 1.0 : den);
    const double q = n * yi / ((xi == 0.0) ? 1.0 : xi);
    const double axis = yi > 0.0 ? HALF_PI : (yi < 0.0 ? -HALF_PI : 0.0);
    const double thr = (xi == 0.0) ? axis : atan(q);
    *u1_out = u1;
    return -lam * (ti - thr) + ff; /* unicycle: u2; car: N / L (tan(u2) = N / u1) */
}

/* The exact arc over h (pgr.models.arc_step) from (x, y, theta) with c, s = cos, sin(theta) (already
 * known from the law): the cos and sin of the mid heading theta + half by the angle sum from c, s and
 * sin(half), two vector sin calls fewer; cos(half) = +-sqrt(1 - sin(half)^2), negative only for
 * pi/2 < |half| < 3 pi/2 (mod 2 pi). */
static inline void pgr_arc(double xi, double yi, double ti, double c, double s, double u1, double omega, double h,
                           double *xn, double *yn, double *tn)
{
    const double half = 0.5 * omega * h;
    const double hs = half * half;
    const double sh = sin(half);
    const double sinc = fabs(half) < 1e-4 ? 1.0 - hs / 6.0 + hs * hs / 120.0 : sh / (half == 0.0 ? 1.0 : half);
    const double ds = u1 * h * sinc;
    const double hw = half - TWO_PI * rint(half * (1.0 / TWO_PI));
    const double ch = copysign(sqrt(fmax(1.0 - sh * sh, 0.0)), HALF_PI - fabs(hw));
    *xn = xi + ds * (c * ch - s * sh);
    *yn = yi + ds * (s * ch + c * sh);
    *tn = ti + 2.0 * half;
}

/* status: 0 running, 1 converged, 2 stopped (the driver may switch gains and reset to 0),
 * 3 time-out. steps[i] is the robot's own sample index (its clock). */
/* car, complete and timing_out are constants in each copy (see run_block): each copy leaves out the work
 * whose result it knows (the turn-rate clamp of a two-wheeled robot, the complete strategy's rules, a time-out
 * no robot of the block can reach in this chunk), with the same results to the last bit. */
static inline __attribute__((always_inline)) void
run_block_as(long lo, long hi, const pgr_params *p, int32_t chunk, const int car, const int complete,
             const int timing_out, double *restrict x, double *restrict y, double *restrict th,
             const double *restrict lam1, const double *restrict lam2, double *restrict status,
             double *restrict steps, double *restrict crossings, double *restrict u1_at_stop,
             double *restrict u1_sign, double *restrict reversals, double *restrict path, double *restrict kappa,
             const double *restrict cross_base)
{
    const double n = p->n, lam = p->lam, L = p->wheelbase, T = p->tan_max, h = p->h;
    const double n_steps = p->n_steps;
    /* parameters as locals: loads through p inside the loop could alias the stores and block
       vectorisation */
    const double pos_tol2 = p->pos_tol2, head_tol = p->head_tol, stop_speed = p->stop_speed,
                 stop_turn = p->stop_turn, stop_ratio2 = p->stop_ratio2, capture2 = p->capture2,
                 stall_at_goal = p->stall_at_goal, max_crossings = p->max_crossings;
    for (int32_t k = 0; k < chunk; k++) {
        if ((k & 15) == 0) { /* stop early when the whole block is done (a sum vectorises; an OR reduction does not) */
            double running = 0.0;
            for (long i = lo; i < hi; i++) running += (status[i] == 0.0) ? 1.0 : 0.0;
            if (running == 0.0) break;
        }
        /* independent robots: tell gcc so (restrict is lost when this is inlined into the OpenMP region) */
#pragma omp simd
        for (long i = lo; i < hi; i++) {
            /* the rules' tests are int masks combined by & and | (gcc keeps them in AVX-512 mask registers);
               a state array is written only where it changes (masked stores, no load-blend-store) */
            const double xi = x[i], yi = y[i], ti = th[i], l1 = lam1[i], l2 = lam2[i];
            const double c = sin(ti + HALF_PI), s = sin(ti);
            double u1;
            const double w = pgr_turn_demand(xi, yi, ti, c, s, l1, l2, n, lam, &u1);
            const double lim = fabs(u1) * T / L;
            const double omega = car ? fmin(fmax(w, -lim), lim) : w;
            /* the arc first: the rules below then run after the last vector call (sin), and their masks are not
               spilled across it */
            double xn, yn, tn;
            pgr_arc(xi, yi, ti, c, s, u1, omega, h, &xn, &yn, &tn);
            /* the rules at this sample, in the order of pgr.hybrid.rules.evaluate */
            const double r2 = xi * xi + yi * yi;
            const double wrapped = ti - TWO_PI * rint(ti * (1.0 / TWO_PI));
            const int active = status[i] == 0.0;
            const int near = r2 <= pos_tol2;
            const int slow = fabs(u1) < stop_speed;
            const int at_goal = near & (fabs(wrapped) <= head_tol);
            const int stalled = (r2 <= capture2) & slow & (capture2 > 0.0);
            const int conv = at_goal | stalled; /* converged or captured */
            const double g2 = (l1 * xi) * (l1 * xi) + (l2 * yi) * (l2 * yi);
            /* without the complete strategy stall_at_goal = 0 and max_crossings = inf: its terms are 0 */
            const int away = !near & (u1 * u1 < stop_ratio2 * g2);
            const int stall = !conv & slow & (fabs(omega) < stop_turn) &
                              (complete ? away | ((stall_at_goal != 0.0) & near) : away);
            const int chatter = complete ? (crossings[i] - cross_base[i] >= max_crossings) : 0;
            const int stop = complete ? stall | (!conv & chatter) : stall;
            const int tout = timing_out ? !conv & !stop & (steps[i] >= n_steps) : 0;
            const int go = active & !conv & !stop & !tout;
            const int cross = (((xi < 0.0) & (xn > 0.0)) | ((xi > 0.0) & (xn < 0.0))) & (xn * xn + yn * yn > pos_tol2);
            /* pgr.hybrid.rules.reversal: the last nonzero sign of u1 changed; the sign is +-1 or 0, so
               prev * u1 < 0 is exactly "both nonzero and opposite" */
            const double prev = u1_sign[i];
            const int rev = prev * u1 < 0.0;
            const double au1 = fabs(u1);
            const double curv = (au1 == 0.0) ? 0.0 : fabs(omega) / ((au1 == 0.0) ? 1.0 : au1);
            /* the status changes at most once: conv, stop and tout exclude each other */
            if (active & (conv | stop | tout)) status[i] = conv ? 1.0 : (stop ? 2.0 : 3.0);
            if (active & stop) u1_at_stop[i] = u1;
            if (go) {
                x[i] = xn;
                y[i] = yn;
                th[i] = tn;
                steps[i] += 1.0;
                path[i] += au1 * h;
                kappa[i] = fmax(kappa[i], curv);
                if (u1 != 0.0) u1_sign[i] = copysign(1.0, u1);
                if (cross) crossings[i] += 1.0;
                if (rev) reversals[i] += 1.0;
            }
        }
    }
}

/* A block of robots for up to `chunk` samples, in the copy of the loop for this model, strategy and clock. */
static void run_block(long lo, long hi, const pgr_params *p, int32_t chunk, double *x, double *y, double *th,
                      const double *lam1, const double *lam2, double *status, double *steps, double *crossings,
                      double *u1_at_stop, double *u1_sign, double *reversals, double *path, double *kappa,
                      const double *cross_base)
{
    double latest = 0.0; /* a robot's clock grows by at most one a sample */
    for (long i = lo; i < hi; i++) latest = fmax(latest, steps[i]);
    const int timing_out = latest + (double)chunk - 1.0 >= p->n_steps;
    /* not isfinite(): finite-math-only folds it to 1. A count never exceeds 2^53, so a larger max_crossings (inf:
       off) never fires */
    const int complete = p->stall_at_goal != 0.0 || p->max_crossings <= 9007199254740992.0;
#define PGR_RUN(CAR, COMPLETE, TIMING_OUT)                                                                            \
    run_block_as(lo, hi, p, chunk, CAR, COMPLETE, TIMING_OUT, x, y, th, lam1, lam2, status, steps, crossings,      \
                 u1_at_stop, u1_sign, reversals, path, kappa, cross_base)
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
}

/* The robots past the last whole vector (count % PGR_VEC of them) run in a vector of their own: copied into
 * PGR_VEC-lane buffers padded with inactive lanes (status 1), run by the same loop, copied back. Left in place
 * they would run in gcc's scalar remainder loop, with glibc's scalar sin and atan instead of libmvec's, and a
 * robot's last bits would depend on the lane it runs in (measured: 45 of 50 random starts, 13 copies of one
 * robot, 640 samples). PGR_VEC = 8, the doubles of one 512-bit vector, a multiple of every narrower width. */
#define PGR_VEC 8
static void run_tail(long lo, long count, const pgr_params *p, int32_t chunk, double *x, double *y, double *th,
                     const double *lam1, const double *lam2, double *status, double *steps, double *crossings,
                     double *u1_at_stop, double *u1_sign, double *reversals, double *path, double *kappa,
                     const double *cross_base)
{
    const long n = count - lo;
    double b[14][PGR_VEC];
    double *arr[14] = {x, y, th, (double *)lam1, (double *)lam2, status, steps, crossings, u1_at_stop, u1_sign,
                       reversals, path, kappa, (double *)cross_base};
    for (int a = 0; a < 14; a++)
        for (long j = 0; j < PGR_VEC; j++) b[a][j] = arr[a][lo + (j < n ? j : 0)];
    for (long j = n; j < PGR_VEC; j++) b[5][j] = 1.0; /* padding: converged, never moves */
    run_block(0, PGR_VEC, p, chunk, b[0], b[1], b[2], b[3], b[4], b[5], b[6], b[7], b[8], b[9], b[10], b[11], b[12],
              b[13]);
    for (int a = 0; a < 14; a++) {
        if (a == 3 || a == 4 || a == 13) continue; /* lam1, lam2, cross_base: read only */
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

/* Run every robot for up to `chunk` samples; OpenMP threads over blocks of robots, never more threads than
 * blocks (an idle thread would only cost a wake-up). busy (NULL, or 3 doubles a thread): each thread adds its
 * wall and CPU seconds inside blocks and the number of blocks it ran, the load balance of the call. */
void pgr_batch_chunk(long count, const pgr_params *p, int32_t chunk, int32_t nthreads,
                     double *x, double *y, double *th, const double *lam1, const double *lam2,
                     double *status, double *steps, double *crossings, double *u1_at_stop, double *u1_sign,
                     double *reversals, double *path, double *kappa, const double *cross_base, double *busy)
{
    const long block = PGR_BLOCK; /* a multiple of PGR_VEC */
    const long whole = count - count % PGR_VEC; /* robots in whole vectors; the rest: run_tail */
    const long nblocks = (whole + block - 1) / block;
    const int32_t nt = (nblocks < nthreads) ? (int32_t)(nblocks > 0 ? nblocks : 1) : nthreads;
    if (whole < count) {
        double w0 = 0.0, c0 = 0.0, w1, c1;
        if (busy) pgr_clocks(&w0, &c0);
        run_tail(whole, count, p, chunk, x, y, th, lam1, lam2, status, steps, crossings, u1_at_stop, u1_sign,
                 reversals, path, kappa, cross_base);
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
            run_block(lo, hi, p, chunk, x, y, th, lam1, lam2, status, steps, crossings, u1_at_stop, u1_sign,
                      reversals, path, kappa, cross_base);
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
}

/* The complete strategy's manoeuvres (pgr.hybrid.manoeuvre): robot i (lane[i] in the kernel's arrays) plays
 * pieces of constant (u1, theta') = (pu1, pom)[i * width + k] up to arc length ends[i * width + k], from its
 * sample k0[i] on, for up to `chunk` samples: the piece at a sample is the one that contains v (steps h - k0 h)
 * (the number of ends <= it). state[i] is set to 1 when the manoeuvre is over (PGR-O takes over at that
 * sample) and 2 when the time allowed has passed first; it stays 0 while the manoeuvre goes on. */
/* no fused multiply-add here: the piece at a sample must be decided by the same roundings as
   pgr.hybrid.manoeuvre.command_at, (t - t0) * v against the cumulated lengths */
__attribute__((optimize("fp-contract=off"))) void pgr_manoeuvre_chunk(long count, const pgr_params *p, int32_t chunk, int32_t width, double v,
                         const double *lane, const double *k0, const double *ends, const double *pu1,
                         const double *pom, const double *npieces, double *state,
                         double *x, double *y, double *th, double *steps, double *crossings, double *u1_sign,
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
            const double xi = x[l], yi = y[l], ti = th[l];
            /* exact arc over h (pgr.models.arc_step) */
            const double half = 0.5 * omega * h;
            const double hs = half * half;
            const double sinc = fabs(half) < 1e-4 ? 1.0 - hs / 6.0 + hs * hs / 120.0 : sin(half) / half;
            const double ds = u1 * h * sinc;
            const double xn = xi + ds * cos(ti + half), yn = yi + ds * sin(ti + half);
            const double cross = (((xi < 0.0) && (xn > 0.0)) || ((xi > 0.0) && (xn < 0.0))) &&
                                 (xn * xn + yn * yn > pos_tol2);
            const double sg = u1 > 0.0 ? 1.0 : (u1 < 0.0 ? -1.0 : 0.0);
            const double prev = u1_sign[l];
            reversals[l] += (prev != 0.0 && sg != 0.0 && sg != prev) ? 1.0 : 0.0;
            if (sg != 0.0) u1_sign[l] = sg;
            const double au1 = fabs(u1);
            if (au1 != 0.0) kappa[l] = fmax(kappa[l], fabs(omega) / au1);
            path[l] += au1 * h;
            crossings[l] += cross;
            x[l] = xn;
            y[l] = yn;
            th[l] = ti + 2.0 * half;
            steps[l] += 1.0;
        }
    }
}

/* The bare step, the benchmark's limit (pgr bench: `limit`): the car-like law, the saturation and the exact
 * arc of the kernel above (the same functions, flags and blocks), every lane active, no rules, no events, no
 * per-robot gains. */
void pgr_bare_steps(long count, const pgr_params *p, int32_t n_steps, int32_t nthreads,
                    double *x, double *y, double *th, double l1, double l2)
{
    const long block = PGR_BLOCK;
    const long nblocks = (count + block - 1) / block;
    const int32_t nt = (nblocks < nthreads) ? (int32_t)(nblocks > 0 ? nblocks : 1) : nthreads;
    const double n = p->n, lam = p->lam, L = p->wheelbase, T = p->tan_max, h = p->h;
#pragma omp parallel for schedule(dynamic, 1) num_threads(nt) if (nt > 1)
    for (long b = 0; b < nblocks; b++) {
        const long lo = b * block, hi = (lo + block < count) ? lo + block : count;
        for (int32_t k = 0; k < n_steps; k++) {
#pragma omp simd
            for (long i = lo; i < hi; i++) {
                const double xi = x[i], yi = y[i], ti = th[i];
                const double c = sin(ti + HALF_PI), s = sin(ti);
                double u1;
                const double w = pgr_turn_demand(xi, yi, ti, c, s, l1, l2, n, lam, &u1);
                const double lim = fabs(u1) * T / L;
                const double omega = fmin(fmax(w, -lim), lim);
                double xn, yn, tn;
                pgr_arc(xi, yi, ti, c, s, u1, omega, h, &xn, &yn, &tn);
                x[i] = xn;
                y[i] = yn;
                th[i] = tn;
            }
        }
    }
}
