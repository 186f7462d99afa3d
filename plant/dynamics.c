/* The plant's hot path (plant/dynamics.h): plant/dynamics.py's accelerations and plant/integrators.py's
 * rk4, the same floating point operations in the same order, so the results are the Python path's
 * bit for bit, and the same failures: Python's math.sin raises on an infinity, its ** on an
 * overflow, its math.ceil on an infinity or a NaN. */
#include "dynamics.h"

#include <math.h>

#include "native_layout.h"

#define MAX_NEWTON_ITERATIONS 30   /* plant.dynamics.MAX_NEWTON_ITERATIONS */

/* The compiler folds pow(x, 2.0) into x * x, so the exponent is hidden from it (a volatile read). */
static volatile double TWO = 2.0;

int dynamics_square(double x, double *square)
{
    *square = pow(x, TWO);
    return isinf(*square) && isfinite(x) ? DYNAMICS_OVERFLOW : DYNAMICS_OK;
}

typedef struct {
    double i11, i12, i22;        /* inverse mass block */
    double j11, j12, j21, j22;   /* tip Jacobian */
    double alpha_a, alpha_b;     /* unloaded joint accelerations */
    double a0x, a0y;             /* unloaded tip acceleration */
} FreeMotion;

/* _arm_free_motion on one arm's constants c (PLANT_ARM_*) */
static void arm_free_motion(const double *c, double qa, double qb, double wa, double wb, double ta, double tb,
                            FreeMotion *f)
{
    double sb = sin(qb), cb = cos(qb);
    double k3c = c[PLANT_ARM_K3] * cb, k3s = c[PLANT_ARM_K3] * sb;
    double m11 = c[PLANT_ARM_K1] + c[PLANT_ARM_K2] + 2.0 * k3c, m12 = c[PLANT_ARM_K2] + k3c, m22 = c[PLANT_ARM_K2];
    double det = m11 * m22 - m12 * m12;
    double ra, rb, la = c[PLANT_ARM_LA], lb = c[PLANT_ARM_LB], sa, ca, sab, cab, wab2, wa2, bx, by;
    f->i11 = m22 / det;
    f->i12 = -m12 / det;
    f->i22 = m11 / det;
    ra = ta + k3s * (wb * wb + 2.0 * wa * wb) - c[PLANT_ARM_BA] * wa;
    rb = tb - k3s * wa * wa - c[PLANT_ARM_BB] * wb;
    f->alpha_a = f->i11 * ra + f->i12 * rb;
    f->alpha_b = f->i12 * ra + f->i22 * rb;
    sa = sin(qa);
    ca = cos(qa);
    sab = sa * cb + ca * sb;
    cab = ca * cb - sa * sb;
    f->j11 = -la * sa - lb * sab;
    f->j12 = -lb * sab;
    f->j21 = la * ca + lb * cab;
    f->j22 = lb * cab;
    wab2 = (wa + wb) * (wa + wb);
    wa2 = wa * wa;
    bx = -la * ca * wa2 - lb * cab * wab2;
    by = -la * sa * wa2 - lb * sab * wab2;
    f->a0x = f->j11 * f->alpha_a + f->j12 * f->alpha_b + bx;
    f->a0y = f->j21 * f->alpha_a + f->j22 * f->alpha_b + by;
}

/* _force_map: p = Minv J^T-block (2x2), g = J p */
static void force_map(const FreeMotion *f, double sx, double sy, double *p, double *g)
{
    double t11 = sx * f->j11, t12 = sy * f->j21, t21 = sx * f->j12, t22 = sy * f->j22;
    p[0] = f->i11 * t11 + f->i12 * t21;
    p[1] = f->i11 * t12 + f->i12 * t22;
    p[2] = f->i12 * t11 + f->i22 * t21;
    p[3] = f->i12 * t12 + f->i22 * t22;
    g[0] = f->j11 * p[0] + f->j12 * p[2];
    g[1] = f->j11 * p[1] + f->j12 * p[3];
    g[2] = f->j21 * p[0] + f->j22 * p[2];
    g[3] = f->j21 * p[1] + f->j22 * p[3];
}

int dynamics_accelerations(const double *c, const double *x, const double *tau, double mass, const double *guess,
                           double *alpha, double *F, double *a, int *solved, DynamicsFailure *failure)
{
    FreeMotion f1, f2;
    double p1[4], g1[4], p2[4], g2[4];
    double cx, cy, h, wg, mu = c[PLANT_C_MU], g = c[PLANT_C_G], mu2, ax, ay, square;
    int it, i;
    for (i = 0; i < 4; i++)                    /* math.sin and math.cos raise on an infinity */
        if (isinf(x[i]))
            return DYNAMICS_MATH_DOMAIN;
    arm_free_motion(c + PLANT_C_ARM1, x[0], x[1], x[4], x[5], tau[0], tau[1], &f1);
    arm_free_motion(c + PLANT_C_ARM2, x[2], x[3], x[6], x[7], tau[2], tau[3], &f2);
    if (mass == 0.0) {
        alpha[0] = f1.alpha_a; alpha[1] = f1.alpha_b; alpha[2] = f2.alpha_a; alpha[3] = f2.alpha_b;
        F[0] = F[1] = F[2] = F[3] = 0.0;
        *solved = 0;
        return DYNAMICS_OK;
    }
    force_map(&f1, 1.0, -1.0, p1, g1);
    force_map(&f2, -1.0, -1.0, p2, g2);
    cx = 0.5 * (f1.a0x + f2.a0x);
    cy = 0.5 * (f1.a0y + f2.a0y);
    h = 0.5 * mass;
    wg = h * g;
    mu2 = mu * mu;
    ax = guess ? guess[0] : 0.0;
    ay = guess ? guess[1] : 0.0;
    for (it = 0; it < MAX_NEWTON_ITERATIONS; it++) {
        double q, grip, dgrip, fs, f1v, f2v, df1x, df2x, rx, ry, d11, d12, d21, d22, det, dx, dy;
        if (dynamics_square(h * ay, &square))
            return DYNAMICS_OVERFLOW;
        q = sqrt(square + wg * wg);
        grip = q / mu;
        dgrip = h * h * ay / (mu2 * grip);
        fs = h * ay;
        if (ax >= 0.0) {
            f1v = grip; f2v = grip + mass * ax; df1x = 0.0; df2x = mass;
        } else {
            f1v = grip - mass * ax; f2v = grip; df1x = -mass; df2x = 0.0;
        }
        rx = ax - cx - 0.5 * (g1[0] * f1v + g1[1] * fs + g2[0] * f2v + g2[1] * fs);
        ry = ay - cy - 0.5 * (g1[2] * f1v + g1[3] * fs + g2[2] * f2v + g2[3] * fs);
        d11 = 1.0 - 0.5 * (g1[0] * df1x + g2[0] * df2x);
        d12 = -0.5 * (g1[0] * dgrip + g1[1] * h + g2[0] * dgrip + g2[1] * h);
        d21 = -0.5 * (g1[2] * df1x + g2[2] * df2x);
        d22 = 1.0 - 0.5 * (g1[2] * dgrip + g1[3] * h + g2[2] * dgrip + g2[3] * h);
        det = d11 * d22 - d12 * d21;
        dx = (d22 * rx - d12 * ry) / det;
        dy = (d11 * ry - d21 * rx) / det;
        ax -= dx;
        ay -= dy;
        if (!(isfinite(ax) && isfinite(ay)))
            break;
        if (fabs(dx) + fabs(dy) <= 1e-14 * (1.0 + fabs(ax) + fabs(ay))) {
            /* interaction_forces */
            double gr, gy, fa, fb, fsv = 0.5 * mass * ay;
            if (dynamics_square(0.5 * mass * ay, &gy) || dynamics_square(0.5 * mass * g, &square))
                return DYNAMICS_OVERFLOW;
            gr = sqrt(gy + square) / mu;
            if (ax >= 0.0) {
                fa = gr; fb = gr + mass * ax;
            } else {
                fa = gr - mass * ax; fb = gr;
            }
            alpha[0] = f1.alpha_a + p1[0] * fa + p1[1] * fsv;
            alpha[1] = f1.alpha_b + p1[2] * fa + p1[3] * fsv;
            alpha[2] = f2.alpha_a + p2[0] * fb + p2[1] * fsv;
            alpha[3] = f2.alpha_b + p2[2] * fb + p2[3] * fsv;
            F[0] = fa; F[1] = fsv; F[2] = fb; F[3] = fsv;
            a[0] = ax;
            a[1] = ay;
            *solved = 1;
            return DYNAMICS_OK;
        }
    }
    failure->mass = mass;
    failure->ax = ax;
    failure->ay = ay;
    for (i = 0; i < 4; i++) {
        failure->theta[i] = x[i];
        failure->omega[i] = x[4 + i];
    }
    return DYNAMICS_FORCE_SOLVE;
}

/* The state's rate k = (omega, alpha) at x; the guess is updated as DualArmModel.derivative's. */
static int derivative(const double *c, const double *x, const double *tau, double mass, double *guess,
                      int *has_guess, double *k, DynamicsFailure *failure)
{
    double F[4], a[2];
    int solved, i, code;
    if ((code = dynamics_accelerations(c, x, tau, mass, *has_guess ? guess : 0, k + 4, F, a, &solved, failure)))
        return code;
    for (i = 0; i < 4; i++)
        k[i] = x[4 + i];
    *has_guess = solved;
    if (solved) {
        guess[0] = a[0];
        guess[1] = a[1];
    }
    return DYNAMICS_OK;
}

int dynamics_rk4_piece(const double *c, double *io, DynamicsFailure *failure)
{
    double *x = io + PLANT_IO_X, *guess = io + PLANT_IO_GUESS;
    const double *tau = io + PLANT_IO_TAU;
    double mass = io[PLANT_IO_MASS], span = io[PLANT_IO_B] - io[PLANT_IO_A], dt, half, sixth, n;
    double k1[8], k2[8], k3[8], k4[8], y[8];
    int has_guess = io[PLANT_IO_HAS_GUESS] != 0.0, i, code;
    long step, steps;
    n = span / io[PLANT_IO_MAX_SUBSTEP] - 1e-9;  /* max(1, math.ceil(...)) */
    if (isnan(n))
        return DYNAMICS_NAN_INT;
    if (isinf(n))
        return DYNAMICS_INFINITE_INT;
    n = ceil(n);
    if (n < 1.0)
        n = 1.0;
    if (n > 2e9)   /* never from a step (its substeps are limited): a caller's own piece, left to Python */
        return DYNAMICS_INFINITE_INT;
    steps = (long)n;
    dt = span / n;
    half = 0.5 * dt;
    sixth = dt / 6.0;
    for (step = 0; step < steps; step++) {
        if ((code = derivative(c, x, tau, mass, guess, &has_guess, k1, failure)))
            return code;
        for (i = 0; i < 8; i++) y[i] = x[i] + half * k1[i];
        if ((code = derivative(c, y, tau, mass, guess, &has_guess, k2, failure)))
            return code;
        for (i = 0; i < 8; i++) y[i] = x[i] + half * k2[i];
        if ((code = derivative(c, y, tau, mass, guess, &has_guess, k3, failure)))
            return code;
        for (i = 0; i < 8; i++) y[i] = x[i] + dt * k3[i];
        if ((code = derivative(c, y, tau, mass, guess, &has_guess, k4, failure)))
            return code;
        for (i = 0; i < 8; i++)
            x[i] = x[i] + sixth * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i]);
    }
    io[PLANT_IO_HAS_GUESS] = has_guess;
    return DYNAMICS_OK;
}

int dynamics_forces(const double *c, double *io, DynamicsFailure *failure)
{
    double alpha[4], a[2];
    int solved;
    return dynamics_accelerations(c, io + PLANT_IO_X, io + PLANT_IO_TAU, io[PLANT_IO_MASS],
                                  io[PLANT_IO_HAS_GUESS] != 0.0 ? io + PLANT_IO_GUESS : 0, alpha, io + PLANT_IO_F,
                                  a, &solved, failure);
}
