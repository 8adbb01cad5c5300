/* The EKF-SLAM filter's kernels for point landmarks (d = 2, readings (range, bearing)): the one hand copy of
 * four pieces of pgr.library.estimation, which tests pin it to (tests/test_filter_kernel.py; pgr.library.estimation.kernel
 * calls it).
 *
 *   pgr_point_readings  h(X, j) and its Jacobians Hr, Hl (6-18), (6-20)-(6-21), corrected:
 *                       measurement.predict_measurement;
 *   pgr_point_d2        the individual Mahalanobis distance of every feature to every candidate landmark in
 *                       closed form: association._point_d2;
 *   pgr_point_joint     the joint innovation's B = Sigma H^T, S = H Sigma H^T + R, its Cholesky factor L,
 *                       w = L^-1 nu and nis = w^T w: EKFSlam.joint_terms (and, over the joint block of Sigma
 *                       alone, association.joint_d2);
 *   pgr_odometry_run    the filter loop between two scans (runs._filter_loop): the motion model
 *                       (motion.*_step), EKFSlam.predict, the dead reckoning, the records.
 *
 * Sigma is the filter's n x n array, C order, of which only the lower triangle (row >= column) is kept. Built
 * without -ffast-math, with -ffp-contract=off and without vectorisation: the expressions are the Python code's
 * in its order, each rounded as there, so the readings, the distances and the odometry have its bits where the
 * elementary functions are the same (libm's: Python's math module always, NumPy's arctan2 except where NumPy
 * dispatches it to its own SVML code, on AVX-512 machines, within an ulp); the joint terms differ from BLAS and
 * LAPACK's sums by rounding. With a few features and tens of candidate landmarks a scan, the NumPy code's time is
 * that of its calls, not of its arithmetic. An index out of range makes a function return -1 before it writes
 * anything (the caller then runs the NumPy code, which raises). */
#include <math.h>
#include <stdint.h>

#define PGR_PI 3.14159265358979323846
#define PGR_TWO_PI 6.28318530717958647692

/* pgr.library.geometry.pose.wrap: the angle in (-pi, pi], exactly (fmod is exact, so is the one step after it) */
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
int pgr_point_readings(double px, double py, double ph, const double *lm, long N, const int64_t *idx, long nc,
                       double *zh, double *Hr, double *Hl)
{
    for (long c = 0; c < nc; c++)
        if (idx[c] < 0 || idx[c] >= N) return -1;
    for (long c = 0; c < nc; c++) {
        const double dx = lm[2 * idx[c]] - px, dy = lm[2 * idx[c] + 1] - py;
        const double s = dx * dx + dy * dy;
        const double q = s < 1e-12 ? 1e-12 : s; /* np.maximum: NaN stays NaN */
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
    return 0;
}

/* d2[f, c] (k x nc): the Mahalanobis distance of feature z[f] (noise R[f], 2 x 2) to the reading zh[c] of landmark
 * cand[c] with Jacobian Hl[c]: S = A Cov(m - p, phi) A^T + R, from nine entries of Sigma (association._point_d2);
 * inf where S is not positive (det <= 0). */
int pgr_point_d2(const double *P, long n, const int64_t *cand, long nc, const double *zh, const double *Hl,
                 const double *z, const double *R, long k, double *d2)
{
    if (n < 3) return -1;
    for (long c = 0; c < nc; c++)
        if (cand[c] < 0 || 3 + 2 * cand[c] + 1 >= n) return -1;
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
    return 0;
}

/* The joint terms of k pairs (feature a, landmark lj[a]) with the readings' Jacobians Hr (k x 2 x 3), Hl (k x 2 x
 * 2), the features' noise Rf (k x 2 x 2) and the stacked innovation nu (2k). H's non-zero columns are the pose's
 * and the k landmarks', idx = (0, 1, 2, 3 + 2 lj[0], 4 + 2 lj[0], ...).
 *   full = 1: B = Sigma H^T over all n rows (n x 2k); full = 0: over the rows idx only ((3 + 2k) x 2k).
 *   S = H B[idx] + blockdiag(Rf), made symmetric as 0.5 (S + S^T) (2k x 2k);
 *   L its Cholesky factor (lower, zeros above), w = L^-1 nu, *nis = w^T w.
 * Returns 0, or j + 1 when the j-th pivot is not positive (S not positive definite or not finite; L, w and nis
 * are then not set), or -1 when a landmark index is out of range. */
int pgr_point_joint(const double *P, long n, long k, const int64_t *lj, const double *Hr, const double *Hl,
                    const double *Rf, const double *nu, int full, double *B, double *S, double *L, double *w,
                    double *nis)
{
    if (n < 3) return -1;
    for (long a = 0; a < k; a++)
        if (lj[a] < 0 || 3 + 2 * lj[a] + 1 >= n) return -1;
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

/* ------------------------------------------------------------------ odometry between two scans */

/* pgr.library.estimation.motion.offset_point_step: the pose, G's two free entries (d x' / d phi, d y' / d phi) and V */
static void pgr_offset_point_step(const double *pose, double v, double omega, double dt, double a, double b,
                                  int midpoint, double *nw, double *g02, double *g12, double *V)
{
    const double x = pose[0], y = pose[1], phi = pose[2];
    const double pm = midpoint ? phi + 0.5 * omega * dt : phi;
    const double c = cos(pm), s = sin(pm);
    const double ox = a * s + b * c;
    const double oy = a * c - b * s;
    nw[0] = x + dt * (v * c - omega * ox);
    nw[1] = y + dt * (v * s + omega * oy);
    nw[2] = phi + dt * omega;
    const double dxdp = dt * (-v * s - omega * oy);
    const double dydp = dt * (v * c - omega * ox);
    *g02 = dxdp;
    *g12 = dydp;
    double v01 = -dt * ox, v11 = dt * oy;
    if (midpoint) {
        v01 += 0.5 * dt * dxdp;
        v11 += 0.5 * dt * dydp;
    }
    V[0] = dt * c;
    V[1] = v01;
    V[2] = dt * s;
    V[3] = v11;
    V[4] = 0.0;
    V[5] = dt;
}

/* motion.car_step */
static void pgr_car_step(const double *pose, double v, double steer, double dt, double L, double a, double b,
                         int midpoint, double *nw, double *g02, double *g12, double *V)
{
    const double t = tan(steer);
    const double omega = v * t / L;
    double W[6];
    pgr_offset_point_step(pose, v, omega, dt, a, b, midpoint, nw, g02, g12, W);
    const double dw_dv = t / L;
    const double dw_ds = v * (1.0 + t * t) / L;
    for (int r = 0; r < 3; r++) {
        V[2 * r] = W[2 * r] + W[2 * r + 1] * dw_dv;
        V[2 * r + 1] = W[2 * r + 1] * dw_ds;
    }
}

/* motion.victoria_park_step */
static void pgr_victoria_park_step(const double *pose, double e, double steer, double dt, double L, double a,
                                   double b, double H, double *nw, double *g02, double *g12, double *V)
{
    const double t = tan(steer);
    const double den = 1.0 - t * H / L;
    const double v = e / den;
    double W[6];
    pgr_car_step(pose, v, steer, dt, L, a, b, 0, nw, g02, g12, W);
    const double dv_de = 1.0 / den;
    const double dv_ds = e * H * (1.0 + t * t) / (L * den * den);
    for (int r = 0; r < 3; r++) {
        V[2 * r] = W[2 * r] * dv_de;
        V[2 * r + 1] = W[2 * r + 1] + W[2 * r] * dv_ds;
    }
}

/* model: 0 unicycle (u = v, omega), 1 car (v, steer), 2 Victoria Park (encoder speed, steer); prm = wheelbase,
 * a, b, encoder offset, midpoint */
static void pgr_model_step(int model, const double *prm, const double *pose, double u0, double u1, double dt,
                           double *nw, double *g02, double *g12, double *V)
{
    if (model == 2)
        pgr_victoria_park_step(pose, u0, u1, dt, prm[0], prm[1], prm[2], prm[3], nw, g02, g12, V);
    else if (model == 1)
        pgr_car_step(pose, u0, u1, dt, prm[0], prm[1], prm[2], prm[4] != 0.0, nw, g02, g12, V);
    else
        pgr_offset_point_step(pose, u0, u1, dt, prm[1], prm[2], prm[4] != 0.0, nw, g02, g12, V);
}

/* EKFSlam.predict over dt with the controls (u0, u1), its unit-G branch (G = I + (g02, g12, 0) e_phi^T, the
 * models' form) term by term, on the state st (see pgr_odometry_run) and the pending pose block a .. f */
static void pgr_predict(int model, const double *prm, double u0, double u1, double dt, const double *M,
                        const double *Md, const double *Q, int landmarks, double *st, double *pb)
{
    double nw[3], g02, g12, V[6];
    pgr_model_step(model, prm, st, u0, u1, dt, nw, &g02, &g12, V);
    st[0] = nw[0];
    st[1] = nw[1];
    st[2] = nw[2];
    const double a = pb[0], b = pb[1], c = pb[2], d = pb[3], e = pb[4], f = pb[5];
    const double a00 = a + g02 * d, a01 = b + g02 * e, a02 = d + g02 * f;
    const double a10 = b + g12 * d, a11 = c + g12 * e, a12 = e + g12 * f;
    double n00 = a00 + a02 * g02;
    double n10 = a10 + a12 * g02;
    double n11 = a11 + a12 * g12;
    double n20 = d + f * g02;
    double n21 = e + f * g12;
    double n22 = f;
    double m00 = M[0], m11 = M[3];
    const double m01 = M[1], m10 = M[2];
    if (Md) { /* ekf_slam.StepNoise: the floor plus the densities over the step */
        m00 = m00 + Md[0] / dt;
        m11 = m11 + (Md[1] + Md[2] * u1 * u1) / dt;
    }
    const double ms = 0.5 * (m01 + m10);
    const double v00 = V[0], v01 = V[1], v10 = V[2], v11 = V[3], v20 = V[4], v21 = V[5];
    const double w00 = v00 * m00 + v01 * ms, w01 = v00 * ms + v01 * m11;
    const double w10 = v10 * m00 + v11 * ms, w11 = v10 * ms + v11 * m11;
    const double w20 = v20 * m00 + v21 * ms, w21 = v20 * ms + v21 * m11;
    n00 += w00 * v00 + w01 * v01;
    n10 += w10 * v00 + w11 * v01;
    n11 += w10 * v10 + w11 * v11;
    n20 += w20 * v00 + w21 * v01;
    n21 += w20 * v10 + w21 * v11;
    n22 += w20 * v20 + w21 * v21;
    if (Q) { /* the pose noise of the step: Q dt, made symmetric as EKFSlam.predict does */
        n00 += Q[0] * dt;
        n10 += 0.5 * (Q[3] * dt + Q[1] * dt);
        n11 += Q[4] * dt;
        n20 += 0.5 * (Q[6] * dt + Q[2] * dt);
        n21 += 0.5 * (Q[7] * dt + Q[5] * dt);
        n22 += Q[8] * dt;
    }
    pb[0] = n00, pb[1] = n10, pb[2] = n11, pb[3] = n20, pb[4] = n21, pb[5] = n22;
    if (landmarks) { /* Phi <- G Phi (Phi = G at the first pending prediction) */
        double *ph = st + 9;
        if (st[18] == 0.0) {
            ph[0] = 1.0, ph[1] = 0.0, ph[2] = g02;
            ph[3] = 0.0, ph[4] = 1.0, ph[5] = g12;
            ph[6] = 0.0, ph[7] = 0.0, ph[8] = 1.0;
            st[18] = 1.0;
        } else {
            ph[0] = ph[0] + g02 * ph[6], ph[1] = ph[1] + g02 * ph[7], ph[2] = ph[2] + g02 * ph[8];
            ph[3] = ph[3] + g12 * ph[6], ph[4] = ph[4] + g12 * ph[7], ph[5] = ph[5] + g12 * ph[8];
        }
    }
    st[23] += 1.0;
}

/* The filter loop (pgr.studies.dataset_runs._filter_loop) over the odometry intervals k0 .. k1 - 1, which hold no
 * scan: at each, the prediction to the interval's end, the heading wrapped, the dead-reckoning step over the
 * whole interval, the records; then, with stop, the prediction of interval k1 to the time t_stop of its first
 * scan (which the caller then takes). odo: the odometry times, ctl: the controls (K x 2), M the control noise
 * (2 x 2; with Md, the densities q0, q1, q2 of ekf_slam.StepNoise, M + diag(q0, q1 + q2 u1^2) / dt), Q the
 * additive pose noise per second (3 x 3) or NULL. st holds the state in and out: the pose (0-2),
 * the pending pose block (a, b, c, d, e, f) of Sigma (3-8), the pending product Phi of the G's by rows (9-17) and
 * whether it is set (18), t_last (19), the dead-reckoning pose (20-22), the predictions made (23), the records of
 * the pose block made (24). landmarks: Phi is kept (the map's cross-covariance waits for it). The records of
 * interval k go to row k of poses and dr (3 a row; the caller passes the address of its arrays' row 1, so interval
 * k lands in their row k + 1, row 0 being the pose before the loop); every cov_every-th (k + 1 a multiple of it) the time and the
 * pose block (3 x 3) to cov_t and covs at the next record's index st[24]. */
void pgr_odometry_run(int model, const double *prm, long k0, long k1, int stop, double t_stop, const double *odo,
                      const double *ctl, const double *M, const double *Md, const double *Q, int landmarks, double *st,
                      double *poses, double *dr, long cov_every, double *cov_t, double *covs)
{
    double *pb = st + 3;
    long ncov = (long)st[24];
    for (long k = k0; k < k1; k++) {
        const double u0 = ctl[2 * k], u1 = ctl[2 * k + 1], t_next = odo[k + 1];
        const double dt = t_next - st[19];
        if (dt > 0.0) {
            pgr_predict(model, prm, u0, u1, dt, M, Md, Q, landmarks, st, pb);
            st[19] = t_next;
        }
        st[2] = pgr_wrap(st[2]);
        double nw[3], g02, g12, V[6];
        pgr_model_step(model, prm, st + 20, u0, u1, t_next - odo[k], nw, &g02, &g12, V);
        st[20] = nw[0];
        st[21] = nw[1];
        st[22] = nw[2];
        double *p = poses + 3 * k, *q = dr + 3 * k;
        p[0] = st[0], p[1] = st[1], p[2] = st[2];
        q[0] = nw[0], q[1] = nw[1], q[2] = nw[2];
        if ((k + 1) % cov_every == 0) {
            double *cv = covs + 9 * ncov;
            cov_t[ncov] = t_next;
            cv[0] = pb[0], cv[1] = pb[1], cv[2] = pb[3];
            cv[3] = pb[1], cv[4] = pb[2], cv[5] = pb[4];
            cv[6] = pb[3], cv[7] = pb[4], cv[8] = pb[5];
            ncov++;
        }
    }
    st[24] = (double)ncov;
    if (stop) {
        const double dt = t_stop - st[19];
        if (dt > 0.0) {
            pgr_predict(model, prm, ctl[2 * k1], ctl[2 * k1 + 1], dt, M, Md, Q, landmarks, st, pb);
            st[19] = t_stop;
        }
    }
}
