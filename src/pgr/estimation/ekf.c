/* The EKF-SLAM filter's per-scan kernels for point landmarks (d = 2, readings (range, bearing)): the one
 * hand copy of three NumPy functions of pgr.estimation, which tests pin it to (pgr.estimation.kernel).
 *
 *   pgr_point_readings  h(X, j) and its Jacobians Hr, Hl (6-18), (6-20)-(6-21), corrected:
 *                       measurement.predict_measurement;
 *   pgr_point_d2        the individual Mahalanobis distance of every feature to every candidate landmark in
 *                       closed form: association._point_d2;
 *   pgr_point_joint     the joint innovation's B = Sigma H^T, S = H Sigma H^T + R, its Cholesky factor L,
 *                       w = L^-1 nu and nis = w^T w: EKFSlam.joint_terms (and, over the joint block of Sigma
 *                       alone, association.joint_d2).
 *
 * Sigma is the filter's n x n array, C order, of which only the lower triangle (row >= column) is kept. Built
 * without -ffast-math and with -ffp-contract=off: the readings and the distances are the NumPy code's
 * expressions in its order, so their bits are the same (the elementary functions are libm's, as NumPy's are);
 * the joint terms differ from BLAS and LAPACK's sums by rounding. With a few features and tens of candidate
 * landmarks a scan, the NumPy code's time is that of its calls, not of its arithmetic. */
#include <math.h>
#include <stdint.h>

#define PGR_PI 3.14159265358979323846
#define PGR_TWO_PI 6.28318530717958647692

/* pgr.geometry.pose.wrap: the angle in (-pi, pi], exactly (fmod is exact, so is the one step after it) */
static double pgr_wrap(double a)
{
    if (a > -PGR_PI && a <= PGR_PI) return a;
    const double r = fmod(a, PGR_TWO_PI);
    return r > PGR_PI ? r - PGR_TWO_PI : (r <= -PGR_PI ? r + PGR_TWO_PI : r);
}

/* Sigma[i, j] from the lower triangle */
static inline double pgr_sigma(const double *P, long n, long i, long j) { return i >= j ? P[i * n + j] : P[j * n + i]; }

/* h(X, j) for the landmarks lm[idx[c]] (lm: N x 2) from the pose (px, py, ph): zh (nc x 2), Hr (nc x 2 x 3),
 * Hl (nc x 2 x 2). */
void pgr_point_readings(double px, double py, double ph, const double *lm, const int64_t *idx, long nc, double *zh,
                        double *Hr, double *Hl)
{
    for (long c = 0; c < nc; c++) {
        const double dx = lm[2 * idx[c]] - px, dy = lm[2 * idx[c] + 1] - py;
        const double q = fmax(dx * dx + dy * dy, 1e-12);
        const double r = sqrt(q);
        zh[2 * c] = r;
        zh[2 * c + 1] = pgr_wrap(atan2(dy, dx) - ph);
        double *hl = Hl + 4 * c, *hr = Hr + 6 * c;
        hl[0] = dx / r;
        hl[1] = dy / r;
        hl[2] = -(dy / q);
        hl[3] = dx / q;
        hr[0] = -hl[0];
        hr[1] = -hl[1];
        hr[2] = 0.0;
        hr[3] = -hl[2];
        hr[4] = -hl[3];
        hr[5] = -1.0;
    }
}

/* d2[f, c] (k x nc): the Mahalanobis distance of feature z[f] (noise R[f], 2 x 2) to the reading zh[c] of landmark
 * cand[c] with Jacobian Hl[c]: S = A Cov(m - p, phi) A^T + R, from nine entries of Sigma (association._point_d2);
 * inf where S is not positive (det <= 0). */
void pgr_point_d2(const double *P, long n, const int64_t *cand, long nc, const double *zh, const double *Hl,
                  const double *z, const double *R, long k, double *d2)
{
    const double pxx = P[0], pxy = P[n], pyy = P[n + 1], pxh = P[2 * n], pyh = P[2 * n + 1], phh = P[2 * n + 2];
    for (long c = 0; c < nc; c++) {
        const long i = 3 + 2 * cand[c];
        const double *ri = P + i * n, *rj = P + (i + 1) * n;
        const double mxpx = ri[0], mxpy = ri[1], mxph = ri[2], mypx = rj[0], mypy = rj[1], myph = rj[2];
        const double mxmx = ri[i], mymx = rj[i], mymy = rj[i + 1];
        const double cxx = mxmx - 2.0 * mxpx + pxx;
        const double cxy = mymx - mxpy - mypx + pxy;
        const double cyy = mymy - 2.0 * mypy + pyy;
        const double chx = mxph - pxh;
        const double chy = myph - pyh;
        const double a0 = Hl[4 * c], a1 = Hl[4 * c + 1], b0 = Hl[4 * c + 2], b1 = Hl[4 * c + 3];
        const double s00 = a0 * (a0 * cxx + a1 * cxy) + a1 * (a0 * cxy + a1 * cyy);
        const double s10 = b0 * (a0 * cxx + a1 * cxy) + b1 * (a0 * cxy + a1 * cyy) - (a0 * chx + a1 * chy);
        const double s11 = b0 * (b0 * cxx + b1 * cxy) + b1 * (b0 * cxy + b1 * cyy) - 2.0 * (b0 * chx + b1 * chy) + phh;
        for (long f = 0; f < k; f++) {
            const double *rf = R + 4 * f;
            const double S00 = s00 + rf[0];
            const double S10 = s10 + 0.5 * (rf[2] + rf[1]);
            const double S11 = s11 + rf[3];
            const double x = z[2 * f] - zh[2 * c];
            const double y = pgr_wrap(z[2 * f + 1] - zh[2 * c + 1]);
            const double det = S00 * S11 - S10 * S10;
            const double q = S11 * x * x - 2.0 * S10 * x * y + S00 * y * y;
            d2[f * nc + c] = det > 0.0 ? q / det : INFINITY;
        }
    }
}

/* The joint terms of k pairs (feature a, landmark lj[a]) with the readings' Jacobians Hr (k x 2 x 3), Hl (k x 2 x
 * 2), the features' noise Rf (k x 2 x 2) and the stacked innovation nu (2k). H's non-zero columns are the pose's
 * and the k landmarks', idx = (0, 1, 2, 3 + 2 lj[0], 4 + 2 lj[0], ...).
 *   full = 1: B = Sigma H^T over all n rows (n x 2k); full = 0: over the rows idx only ((3 + 2k) x 2k).
 *   S = H B[idx] + blockdiag(Rf), made symmetric as 0.5 (S + S^T) (2k x 2k);
 *   L its Cholesky factor (lower, zeros above), w = L^-1 nu, *nis = w^T w.
 * Returns 0, or j + 1 when the j-th pivot is not positive (S not positive definite or not finite; L, w and nis
 * are then not set). */
int pgr_point_joint(const double *P, long n, long k, const int64_t *lj, const double *Hr, const double *Hl,
                    const double *Rf, const double *nu, int full, double *B, double *S, double *L, double *w,
                    double *nis)
{
    const long km = 2 * k, ni = 3 + 2 * k;
    /* B's rows: every row of Sigma, or only those of idx */
    const long rows = full ? n : ni;
    for (long t = 0; t < rows; t++) {
        long g = t;
        if (!full) g = t < 3 ? t : 3 + 2 * lj[(t - 3) / 2] + (t - 3) % 2;
        const double p0 = pgr_sigma(P, n, g, 0), p1 = pgr_sigma(P, n, g, 1), p2 = pgr_sigma(P, n, g, 2);
        double *b = B + t * km;
        for (long a = 0; a < k; a++) {
            const long ja = 3 + 2 * lj[a];
            const double l0 = pgr_sigma(P, n, g, ja), l1 = pgr_sigma(P, n, g, ja + 1);
            for (long r = 0; r < 2; r++) {
                const double *hr = Hr + 6 * a + 3 * r, *hl = Hl + 4 * a + 2 * r;
                b[2 * a + r] = p0 * hr[0] + p1 * hr[1] + p2 * hr[2] + l0 * hl[0] + l1 * hl[1];
            }
        }
    }
    /* S = H B[idx] */
    for (long a = 0; a < k; a++) {
        const long ja = 3 + 2 * lj[a];
        const double *b0 = B, *b1 = B + km, *b2 = B + 2 * km;
        const double *bl0 = B + (full ? ja : 3 + 2 * a) * km, *bl1 = B + (full ? ja + 1 : 4 + 2 * a) * km;
        for (long r = 0; r < 2; r++) {
            const double *hr = Hr + 6 * a + 3 * r, *hl = Hl + 4 * a + 2 * r;
            double *s = S + (2 * a + r) * km;
            for (long q = 0; q < km; q++)
                s[q] = hr[0] * b0[q] + hr[1] * b1[q] + hr[2] * b2[q] + hl[0] * bl0[q] + hl[1] * bl1[q];
        }
    }
    for (long a = 0; a < k; a++)
        for (long r = 0; r < 2; r++)
            for (long c = 0; c < 2; c++) S[(2 * a + r) * km + 2 * a + c] += Rf[4 * a + 2 * r + c];
    for (long i = 0; i < km; i++)
        for (long j = 0; j < i; j++) {
            const double v = 0.5 * (S[i * km + j] + S[j * km + i]);
            S[i * km + j] = v;
            S[j * km + i] = v;
        }
    /* Cholesky, row by row (Cholesky-Banachiewicz) */
    for (long i = 0; i < km; i++) {
        for (long j = 0; j <= i; j++) {
            double v = S[i * km + j];
            for (long c = 0; c < j; c++) v -= L[i * km + c] * L[j * km + c];
            if (j == i) {
                if (!(v > 0.0) || !isfinite(v)) return (int)i + 1;
                L[i * km + i] = sqrt(v);
            } else {
                L[i * km + j] = v / L[j * km + j];
            }
        }
        for (long j = i + 1; j < km; j++) L[i * km + j] = 0.0;
    }
    double acc = 0.0;
    for (long i = 0; i < km; i++) {
        double v = nu[i];
        for (long c = 0; c < i; c++) v -= L[i * km + c] * w[c];
        w[i] = v / L[i * km + i];
        acc += w[i] * w[i];
    }
    *nis = acc;
    return 0;
}
