/* C yardstick for benchmarks/throughput.py: the same model, RK4 and torque as the JAX rollout.
 *
 * Structure of arrays, robots in the inner loop so gcc vectorises it; built by the benchmark with
 *   gcc -O3 -march=native -ffast-math -fopenmp -DREAL=float|double -DROLLING=0|1
 * glibc's vector maths library (libmvec) then vectorises exp and sin; cos(b) is written
 * sin(b + pi/2) so gcc does not fuse it with sin into a scalar sincos.
 *
 * Model ([HR2017]; PAPER_NOTES): Q = tau - N f sgn(dphi) with the sigmoid (4.2),
 *   printed model (3.29): ddphi = M^-1 Q through the fixed eigenvectors of M;
 *   rolling model: body accelerations with the m_pc w v terms, ddphi = J dv/dt (2.9);
 * pose rates (2.15)-(2.18), (3.31)-(3.32). Torque tau_i(t) = a sum_j sin(w_j t + phi_jib),
 * evaluated as a sum_j (sin(w_j t) cos(phi) + cos(w_j t) sin(phi)) with per-robot cos/sin(phi).
 *
 * Usage: c_yardstick PHASES_FILE B STEPS DT
 *   PHASES_FILE: float64 binary, cos(phi) then sin(phi), each [3][4][B].
 * Prints: seconds, then x_S, y_S, beta, dphi_1 of robot 0 and of robot B-1, then sum x_S.
 *
 * Built with -DCLOSED=1: the closed loop of montecarlo.ComputedTorque (mecanum_jax/montecarlo/
 * _controller.py) on the controller's model (the plant's, -DROLLING), gains KP, KD and the clip
 * TAU_MAX, with the reference tabulated once per half step for all robots, as rollout does:
 *   c_yardstick TABLE_FILE B STEPS DT STATE_FILE
 *   TABLE_FILE: float64 [2 STEPS + 3][12] (reference pose, world velocity, body velocity, body
 *   acceleration at t = j dt / 2); STATE_FILE: float64 [11][B] initial states (phi 0-3, dphi 4-7,
 *   x_S, y_S, beta).
 */
#include <math.h>
#include <omp.h>
#include <stdio.h>
#include <stdlib.h>

#ifndef REAL
#define REAL double
#endif
#ifndef ROLLING
#define ROLLING 0
#endif
#ifndef CLOSED
#define CLOSED 0
#endif
#define KP 5.0
#define KD 50.0
#define TAU_MAX 1.0
#define K 3
typedef REAL real;
#define EXP(x) _Generic((x), float: expf, default: exp)(x)
#define SIN(x) _Generic((x), float: sinf, default: sin)(x)
#define fmin(a, b) _Generic((a), float: fminf, default: fmin)(a, b)

static const double FREQ[K] = {0.3, 0.7, 1.3};
static const double AMP = 0.05;

/* paper's robot (Section 4): A, B, C [kg m^2], f [m], geometry [m], g */
static const double PA = 1.125e-3, PB = 0.0734 * 0.0025 / (16 * 0.253 * 0.253), PC = 5e-4, PF = 0.002;
static const double PK = 0.05, PS = 0.253, PG = 9.81;

/* Right-hand side for one robot at stage c (0: t, 1: t + dt/2, 2: t + dt): wheel rates d0..d3,
 * angle be -> ddphi e0..e3 and pose rates vxw, vyw, om. Scalars only, so the robot loop vectorises. */
#if ROLLING
#define ACCEL                                                                                  \
    real ax = (u1 / k + m_pc * om * vy) / m_e, ay = (u2 / k - m_pc * om * vx) / m_e;           \
    real aw = s * u3 / k / I_e;                                                                \
    e0 = (ax - ay - aw * s) / k; e1 = (ax + ay + aw * s) / k;                                  \
    e2 = (ax + ay - aw * s) / k; e3 = (ax - ay + aw * s) / k;
#else
#define ACCEL /* (3.29) through the eigenvectors of M */                                       \
    real a1 = u1 * i1, a2 = u2 * i1, a3 = u3 * i3, a4 = u4 * i4;                               \
    e0 = a1 - a2 - a3 + a4; e1 = a1 + a2 + a3 + a4; e2 = a1 + a2 - a3 - a4; e3 = a1 - a2 + a3 - a4;
#endif
#define TAU(w, c) (S[c][0] * cph[(0 * 4 + w) * B + b] + C[c][0] * sph[(0 * 4 + w) * B + b] +  \
                   S[c][1] * cph[(1 * 4 + w) * B + b] + C[c][1] * sph[(1 * 4 + w) * B + b] +  \
                   S[c][2] * cph[(2 * 4 + w) * B + b] + C[c][2] * sph[(2 * 4 + w) * B + b])
/* the sigmoid (4.2); the argument is capped at 80 (the sigmoid is -1 there to the last bit) because
 * -ffast-math computes the division by a reciprocal estimate that gives NaN at infinity */
#define SGN(x) ((real)2 / ((real)1 + EXP(fmin((real)(-10 * (x)), (real)80))) - (real)1)
/* generalised forces q0..q3 at rates d0..d3 -> ddphi e0..e3 and body rates vx, vy, om */
#define PLANT(d0, d1, d2, d3)                                                                  \
    real u1 = q0 + q1 + q2 + q3, u2 = -q0 + q1 + q2 - q3;                                      \
    real u3 = -q0 + q1 - q2 + q3, u4 = q0 + q1 - q2 - q3;                                      \
    (void)u4;                                                                                  \
    vx = k / 4 * (d0 + d1 + d2 + d3); vy = k / 4 * (-d0 + d1 + d2 - d3);                       \
    om = k / (4 * s) * (-d0 + d1 - d2 + d3);                                                   \
    ACCEL
#if CLOSED
#define CLIP(x) ((x) > (real)TAU_MAX ? (real)TAU_MAX : ((x) < -(real)TAU_MAX ? -(real)TAU_MAX : (x)))
#if ROLLING /* minimum-norm torques of the rolling model for ddphi a0..a3 at rates d0..d3 */
#define INVDYN(a0, a1, a2, a3, D0, D1, D2, D3)                                                 \
    real cvx = k / 4 * (D0 + D1 + D2 + D3), cvy = k / 4 * (-D0 + D1 + D2 - D3);               \
    real com = k / (4 * s) * (-D0 + D1 - D2 + D3);                                             \
    real cax = k / 4 * (a0 + a1 + a2 + a3), cay = k / 4 * (-a0 + a1 + a2 - a3);               \
    real caw = k / (4 * s) * (-a0 + a1 - a2 + a3);                                             \
    real f1 = nf * (s0 + s1 + s2 + s3), f2 = nf * (-s0 + s1 + s2 - s3), f3 = nf * (-s0 + s1 - s2 + s3); \
    real m1 = (k * (m_e * cax - m_pc * com * cvy) + f1) / 4, m2 = (k * (m_e * cay + m_pc * com * cvx) + f2) / 4; \
    real m3 = (k / s * I_e * caw + f3) / 4;                                                    \
    t0 = m1 - m2 - m3; t1 = m1 + m2 + m3; t2 = m1 + m2 - m3; t3 = m1 - m2 + m3;
#else /* (3.28): M ddphi + N f sgn(dphi), M through its eigenvectors */
#define INVDYN(a0, a1, a2, a3, D0, D1, D2, D3)                                                 \
    real m1 = l1 * (a0 + a1 + a2 + a3) / 4, m2 = l1 * (-a0 + a1 + a2 - a3) / 4;               \
    real m3 = l3 * (-a0 + a1 - a2 + a3) / 4, m4 = l4 * (a0 + a1 - a2 - a3) / 4;                \
    t0 = m1 - m2 - m3 + m4 + nf * s0; t1 = m1 + m2 + m3 + m4 + nf * s1;                       \
    t2 = m1 + m2 - m3 - m4 + nf * s2; t3 = m1 - m2 + m3 - m4 + nf * s3;
#endif
/* the computed-torque law at stage row R (12 reference values) for the state d0..d3, x, y, be */
#define CONTROL(R, D0, D1, D2, D3, x, y, be)                                                                 \
    real t0, t1, t2, t3;                                                                       \
    {                                                                                          \
        const real *rw = (R);                                                                  \
        real ik = 1 / k, ws_ = rw[11] * (s * ik);                                              \
        real ff0 = rw[9] * ik - rw[10] * ik - ws_, ff1 = rw[9] * ik + rw[10] * ik + ws_;        \
        real ff2 = rw[9] * ik + rw[10] * ik - ws_, ff3 = rw[9] * ik - rw[10] * ik + ws_;        \
        real eb = rw[2] - (be); eb -= (real)(2 * M_PI) * NEARBYINT(eb * (real)(0.5 / M_PI));    \
        real w0 = rw[3] + (real)KP * (rw[0] - (x)), w1 = rw[4] + (real)KP * (rw[1] - (y));      \
        real w2 = rw[5] + (real)KP * eb;                                                       \
        real cvx_ = w0 * cb + w1 * sb, cvy_ = -w0 * sb + w1 * cb, cws = w2 * (s * ik);         \
        real r0 = cvx_ * ik - cvy_ * ik - cws, r1 = cvx_ * ik + cvy_ * ik + cws;                \
        real r2 = cvx_ * ik + cvy_ * ik - cws, r3 = cvx_ * ik - cvy_ * ik + cws;                \
        real a0 = ff0 + (real)KD * (r0 - (D0)), a1 = ff1 + (real)KD * (r1 - (D1));             \
        real a2 = ff2 + (real)KD * (r2 - (D2)), a3 = ff3 + (real)KD * (r3 - (D3));             \
        INVDYN(a0, a1, a2, a3, D0, D1, D2, D3)                                                                 \
        t0 = CLIP(t0); t1 = CLIP(t1); t2 = CLIP(t2); t3 = CLIP(t3);                            \
    }
#define NEARBYINT(x) _Generic((x), float: nearbyintf, default: nearbyint)(x)
#define RATES(c, d0, d1, d2, d3, x, y, be)                                                     \
    {                                                                                          \
        real sb = SIN((real)(be)), cb = SIN((real)((be) + hpi)); /* shared with the controller */ \
        real s0 = SGN(d0), s1 = SGN(d1), s2 = SGN(d2), s3 = SGN(d3);                           \
        CONTROL(row + (c) * 12, d0, d1, d2, d3, x, y, be)                                     \
        real q0 = t0 - nf * s0, q1 = t1 - nf * s1, q2 = t2 - nf * s2, q3 = t3 - nf * s3;       \
        PLANT(d0, d1, d2, d3)                                                                  \
        vxw = vx * cb - vy * sb; vyw = vx * sb + vy * cb;                                      \
    }
#else
#define RATES(c, d0, d1, d2, d3, x, y, be)                                                     \
    {                                                                                          \
        real q0 = TAU(0, c) - nf * SGN(d0), q1 = TAU(1, c) - nf * SGN(d1);                     \
        real q2 = TAU(2, c) - nf * SGN(d2), q3 = TAU(3, c) - nf * SGN(d3);                     \
        PLANT(d0, d1, d2, d3)                                                                  \
        real sb = SIN((real)(be)), cb = SIN((real)((be) + hpi)); /* (3.31)-(3.32) inverted */                  \
        vxw = vx * cb - vy * sb; vyw = vx * sb + vy * cb;                                      \
    }
#endif

/* One RK4 step of robots lo..hi-1; a separate function so that every base and stride is a
 * local value and gcc vectorises the robot loop. */
static void step_range(long lo, long hi, long B, real *restrict st, const real *restrict cph,
                       const real *restrict sph, const real S[3][K], const real C[3][K],
                       real h, real nf, real k, real s, real m_pc, real m_e, real I_e,
                       real i1, real i3, real i4, const real *restrict row, real l1, real l3, real l4) {
    const real hpi = (real)M_PI_2, h2 = h / 2, h6 = h / 6;
    real *restrict p0 = st, *restrict p1 = st + B, *restrict p2 = st + 2 * B, *restrict p3 = st + 3 * B;
    real *restrict w0 = st + 4 * B, *restrict w1 = st + 5 * B, *restrict w2 = st + 6 * B,
         *restrict w3 = st + 7 * B;
    real *restrict xs = st + 8 * B, *restrict ys = st + 9 * B, *restrict bs = st + 10 * B;
    (void)m_pc; (void)m_e; (void)I_e; (void)i1; (void)i3; (void)i4; (void)row; (void)l1; (void)l3; (void)l4;
    (void)cph; (void)sph; (void)S; (void)C;
#pragma omp simd
    for (long b = lo; b < hi; b++) {
        real d0 = w0[b], d1 = w1[b], d2 = w2[b], d3 = w3[b], be = bs[b], x0 = xs[b], y0 = ys[b];
        real e0, e1, e2, e3, vx, vy, om, vxw, vyw;
        (void)x0; (void)y0;
        /* stage 1 */
        RATES(0, d0, d1, d2, d3, x0, y0, be)
        real kp0 = d0, kp1 = d1, kp2 = d2, kp3 = d3, kd0 = e0, kd1 = e1, kd2 = e2, kd3 = e3;
        real kx = vxw, ky = vyw, kb = om;
        /* stage 2 */
        real f0 = d0 + h2 * e0, f1 = d1 + h2 * e1, f2 = d2 + h2 * e2, f3 = d3 + h2 * e3;
        real fb = be + h2 * om, fx = x0 + h2 * vxw, fy = y0 + h2 * vyw;
        (void)fx; (void)fy;
        RATES(1, f0, f1, f2, f3, fx, fy, fb)
        kp0 += 2 * f0; kp1 += 2 * f1; kp2 += 2 * f2; kp3 += 2 * f3;
        kd0 += 2 * e0; kd1 += 2 * e1; kd2 += 2 * e2; kd3 += 2 * e3;
        kx += 2 * vxw; ky += 2 * vyw; kb += 2 * om;
        /* stage 3 */
        f0 = d0 + h2 * e0; f1 = d1 + h2 * e1; f2 = d2 + h2 * e2; f3 = d3 + h2 * e3;
        fb = be + h2 * om; fx = x0 + h2 * vxw; fy = y0 + h2 * vyw;
        RATES(1, f0, f1, f2, f3, fx, fy, fb)
        kp0 += 2 * f0; kp1 += 2 * f1; kp2 += 2 * f2; kp3 += 2 * f3;
        kd0 += 2 * e0; kd1 += 2 * e1; kd2 += 2 * e2; kd3 += 2 * e3;
        kx += 2 * vxw; ky += 2 * vyw; kb += 2 * om;
        /* stage 4 */
        f0 = d0 + h * e0; f1 = d1 + h * e1; f2 = d2 + h * e2; f3 = d3 + h * e3;
        fb = be + h * om; fx = x0 + h * vxw; fy = y0 + h * vyw;
        RATES(2, f0, f1, f2, f3, fx, fy, fb)
        kp0 += f0; kp1 += f1; kp2 += f2; kp3 += f3;
        kd0 += e0; kd1 += e1; kd2 += e2; kd3 += e3;
        kx += vxw; ky += vyw; kb += om;
        p0[b] += h6 * kp0; p1[b] += h6 * kp1; p2[b] += h6 * kp2; p3[b] += h6 * kp3;
        w0[b] = d0 + h6 * kd0; w1[b] = d1 + h6 * kd1; w2[b] = d2 + h6 * kd2; w3[b] = d3 + h6 * kd3;
        xs[b] += h6 * kx; ys[b] += h6 * ky; bs[b] = be + h6 * kb;
    }
}

static double *read_doubles(const char *path, long n) {
    FILE *fh = fopen(path, "rb");
    if (!fh) { perror(path); exit(2); }
    double *buf = malloc(sizeof(double) * n);
    if (fread(buf, sizeof(double), n, fh) != (size_t)n) { fprintf(stderr, "%s: short file\n", path); exit(2); }
    fclose(fh);
    return buf;
}

int main(int argc, char **argv) {
    if (argc != 5 + CLOSED) {
        fprintf(stderr, CLOSED ? "usage: %s TABLE B STEPS DT STATE\n" : "usage: %s PHASES B STEPS DT\n", argv[0]);
        return 2;
    }
    long B = atol(argv[2]), steps = atol(argv[3]);
    double dt = atof(argv[4]);
    /* the state, component q of robot b at state[q * B + b]: phi 0-3, dphi 4-7, x_S, y_S, beta */
    real *restrict state = calloc(11 * B, sizeof(real));
    real *cph = NULL, *sph = NULL, *table = NULL;
#if CLOSED
    long rows = 2 * steps + 3;
    double *tb = read_doubles(argv[1], rows * 12), *st = read_doubles(argv[5], 11 * B);
    table = malloc(sizeof(real) * rows * 12);
    for (long i = 0; i < rows * 12; i++) table[i] = (real)tb[i];
    for (long i = 0; i < 11 * B; i++) state[i] = (real)st[i];
    free(tb); free(st);
#else
    double *buf = read_doubles(argv[1], 2 * K * 4 * B);
    cph = malloc(sizeof(real) * K * 4 * B); sph = malloc(sizeof(real) * K * 4 * B);
    for (long i = 0; i < K * 4 * B; i++) { cph[i] = (real)buf[i]; sph[i] = (real)buf[K * 4 * B + i]; }
    free(buf);
#endif

    const real k = PK, s = PS;
    const real m_pc = 8.0 * PA / (PK * PK);
    const real nf = m_pc * PG / 4.0 * PF;           /* N f, (3.47) */
    const real l1 = 2.0 * PA + PC, l3 = 4.0 * PB + PC, l4 = PC;  /* eigenvalues of M */
    const real i1 = 1.0 / (4.0 * l1), i3 = 1.0 / (4.0 * l3), i4 = 1.0 / (4.0 * l4);
    const real m_e = 4.0 * l1 / (PK * PK), I_e = 4.0 * PS * PS * l3 / (PK * PK);
    const real h = (real)dt;

    double t0 = omp_get_wtime();
    for (long n = 0; n < steps; n++) {
        real S[3][K], C[3][K]; /* sin, cos(w_j t) at the stage times t, t + dt/2, t + dt */
        for (int c = 0; c < 3; c++)
            for (int j = 0; j < K; j++) {
                double t = (n + 0.5 * c) * dt, a = 2.0 * M_PI * FREQ[j] * t;
                S[c][j] = (real)(AMP * sin(a)); C[c][j] = (real)(AMP * cos(a));
            }
#pragma omp parallel
        {
            int nt = omp_get_num_threads(), id = omp_get_thread_num();
            long per = (B + nt - 1) / nt, lo = id * per, hi = lo + per < B ? lo + per : B;
            if (lo < hi)
                step_range(lo, hi, B, state, cph, sph, (const real(*)[K])S, (const real(*)[K])C,
                           h, nf, k, s, m_pc, m_e, I_e, i1, i3, i4, table ? table + 2 * n * 12 : NULL,
                           l1, l3, l4);
        }
    }
    double el = omp_get_wtime() - t0;
    double sum = 0;
    const real *xs = state + 8 * B, *ys = state + 9 * B, *bs = state + 10 * B, *d1 = state + 4 * B;
    for (long b = 0; b < B; b++) sum += xs[b];
    printf("%.6f\n%.17g %.17g %.17g %.17g\n%.17g %.17g %.17g %.17g\n%.17g\n", el,
           (double)xs[0], (double)ys[0], (double)bs[0], (double)d1[0],
           (double)xs[B - 1], (double)ys[B - 1], (double)bs[B - 1], (double)d1[B - 1], sum);
    return 0;
}
