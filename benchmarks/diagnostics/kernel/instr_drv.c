/* The driver of instr.sh: one call of the hybrid chunk (pgr_batch_chunk) or of the bare step (pgr_bare_steps) of
 * the batch.c named by -DSRC, on 8 192 robots of random starts in [-5, 5] m x [-5, 5] m x [-pi, pi] (rand(), seed 1),
 * lambda1 = lambda2 = 0.1, the car of pgr bench, the arrays as the rows of one buffer in the engine's order (pgr_rows),
 * PGR_STATE_STRIDE doubles apart (the engine's layout) or, with -DGENERIC, N + 40 (lane_rows of N robots).
 * usage: instr_drv h|b SAMPLES */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include SRC

int main(int argc, char **argv)
{
    if (argc != 3) return 2;
#if defined(GENERIC) || !defined(PGR_STATE_STRIDE) /* rows apart as lane_rows lays out 8 192 robots (a batch.c before
    PGR_STATE_STRIDE: the same) : the kernel takes the addresses it is given */
    const long N = 8192, stride = N + 40;
#else /* the engine's own layout (batch.c: PGR_STATE_STRIDE), addressed from x */
    const long N = 8192, stride = PGR_STATE_STRIDE;
#endif
    const int samples = atoi(argv[2]);
    double *A = aligned_alloc(64, 16 * stride * sizeof(double));
    double *r[14];
    for (int k = 0; k < 14; k++) {
#ifdef PGR_STATE_STRIDE
        r[k] = A + pgr_rows[k] * stride; /* the engine's rows (pgr.batch.engine._Lanes.ARRAYS) */
#else
        r[k] = A + k * stride;
#endif
        memset(r[k], 0, N * sizeof(double));
    }
    srand(1);
    for (long i = 0; i < N; i++) {
        r[0][i] = 10.0 * rand() / RAND_MAX - 5.0;
        r[1][i] = 10.0 * rand() / RAND_MAX - 5.0;
        r[2][i] = 2.0 * M_PI * rand() / RAND_MAX - M_PI;
        r[3][i] = r[4][i] = 0.1;
    }
    /* n, lambda, L, tan(u2max), car, h, timed-out sample, the tolerances and stop rules of pgr.hybrid.rules.Termination */
    pgr_params p = {2.0, 0.5, 0.256, tan(M_PI / 6), 1, 0.01, 2000.0, 1e-4, 0.05, 1e-3, 1e-3, 1e-6, 0.0, 0.0, INFINITY};
    if (argv[1][0] == 'h')
        pgr_batch_chunk(N, &p, samples, 1, r[0], r[1], r[2], r[3], r[4], r[5], r[6], r[7], r[8], r[9], r[10], r[11],
                        r[12], r[13], NULL);
    else
        pgr_bare_steps(N, &p, samples, 1, r[0], r[1], r[2], 0.1, 0.1);
    double sum = 0.0;
    for (long i = 0; i < N; i++) sum += r[0][i] + r[1][i] + r[2][i] + r[6][i];
    printf("%.17g\n", sum);
    free(A);
    return 0;
}
