/* The native twin of plant.native: the hot path of plant/dynamics.py (accelerations, with the
 * implicit interaction-force solve) and of plant/integrators.py (an RK4 piece), the same floating
 * point operations in the same order, so the results are those of the Python path bit for bit.
 * Compiled by fmus.packaging.native when an FMU embeds plant/native.py; loaded with ctypes. */
#include <math.h>

#include "noise.h"

#define EXPORT __attribute__((visibility("default")))

/* Python's x ** 2 is libm's pow(x, 2.0), which differs from x * x in the last bit for about
 * one x in a thousand; the compiler folds pow(x, 2.0) into x * x, so the exponent is hidden
 * from it (a volatile read). */
static volatile double TWO = 2.0;
#define MAX_NEWTON_ITERATIONS 30   /* plant.dynamics.MAX_NEWTON_ITERATIONS */

/* consts: per arm K1, K2, K3, la, lb, ba, bb (arm 1 at 0, arm 2 at 7), then mu, g. */
enum { ARM2 = 7, MU = 14, G = 15, N_CONSTS = 16 };

typedef struct {
    double i11, i12, i22;        /* inverse mass block */
    double j11, j12, j21, j22;   /* tip Jacobian */
    double alpha_a, alpha_b;     /* unloaded joint accelerations */
    double a0x, a0y;             /* unloaded tip acceleration */
} FreeMotion;

/* _arm_free_motion */
static void arm_free_motion(const double *c, double qa, double qb, double wa, double wb,
                            double ta, double tb, FreeMotion *f)
{
    double sb = sin(qb), cb = cos(qb);
    double k3c = c[2] * cb, k3s = c[2] * sb;
    double m11 = c[0] + c[1] + 2.0 * k3c, m12 = c[1] + k3c, m22 = c[1];
    double det = m11 * m22 - m12 * m12;
    double ra, rb, la = c[3], lb = c[4], sa, ca, sab, cab, wab2, wa2, bx, by;
    f->i11 = m22 / det;
    f->i12 = -m12 / det;
    f->i22 = m11 / det;
    ra = ta + k3s * (wb * wb + 2.0 * wa * wb) - c[5] * wa;
    rb = tb - k3s * wa * wa - c[6] * wb;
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

/* accelerations: alpha[4], F[4] and the load acceleration a[2] (with *solved = 1; 0 without a
 * load). `guess` (or NULL) is where Newton starts. 0 on success, 1 if the solve failed. */
static int accelerations(const double *c, const double *x, const double *tau, double mass,
                         const double *guess, double *alpha, double *F, double *a, int *solved)
{
    FreeMotion f1, f2;
    double p1[4], g1[4], p2[4], g2[4];
    double cx, cy, h, wg, mu = c[MU], g = c[G], mu2, ax, ay, two = TWO;
    int it;
    arm_free_motion(c, x[0], x[1], x[4], x[5], tau[0], tau[1], &f1);
    arm_free_motion(c + ARM2, x[2], x[3], x[6], x[7], tau[2], tau[3], &f2);
    if (mass == 0.0) {
        alpha[0] = f1.alpha_a; alpha[1] = f1.alpha_b; alpha[2] = f2.alpha_a; alpha[3] = f2.alpha_b;
        F[0] = F[1] = F[2] = F[3] = 0.0;
        *solved = 0;
        return 0;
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
        double q = sqrt(pow(h * ay, two) + wg * wg);
        double grip = q / mu, dgrip = h * h * ay / (mu2 * grip), fs = h * ay;
        double f1v, f2v, df1x, df2x, rx, ry, d11, d12, d21, d22, det, dx, dy;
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
            double gr = sqrt(pow(0.5 * mass * ay, two) + pow(0.5 * mass * g, two)) / mu;
            double fa, fb, fsv = 0.5 * mass * ay;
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
            return 0;
        }
    }
    return 1;
}

/* The state's rate k = (omega, alpha) at x; the guess is updated as DualArmModel.derivative's. */
static int derivative(const double *c, const double *x, const double *tau, double mass,
                      double *guess, int *has_guess, double *k)
{
    double F[4], a[2];
    int solved, i;
    if (accelerations(c, x, tau, mass, *has_guess ? guess : 0, k + 4, F, a, &solved))
        return 1;
    for (i = 0; i < 4; i++)
        k[i] = x[4 + i];
    *has_guess = solved;
    if (solved) {
        guess[0] = a[0];
        guess[1] = a[1];
    }
    return 0;
}

EXPORT int dualarm_forces(const double *c, double *io);

/* plant.integrators.rk4 on [a, b]. io: x[8] (in: the state at a, out: at b), tau[4], mass, a, b,
 * max_substep, guess[2], has_guess (in and out), then F[4] at b (out: DualArmModel.forces at the
 * end, with the guess reached). 0 on success, 1 if a force solve failed. */
EXPORT int dualarm_rk4_piece(const double *c, double *io)
{
    double *x = io, *guess = io + 16;
    const double *tau = io + 8;
    double mass = io[12], a = io[13], b = io[14], max_substep = io[15];
    double span = b - a, dt, half, sixth, k1[8], k2[8], k3[8], k4[8], y[8];
    int has_guess = io[18] != 0.0, n, step, i;
    n = (int)ceil(span / max_substep - 1e-9);
    if (n < 1)
        n = 1;
    dt = span / n;
    half = 0.5 * dt;
    sixth = dt / 6.0;
    for (step = 0; step < n; step++) {
        if (derivative(c, x, tau, mass, guess, &has_guess, k1))
            return 1;
        for (i = 0; i < 8; i++) y[i] = x[i] + half * k1[i];
        if (derivative(c, y, tau, mass, guess, &has_guess, k2))
            return 1;
        for (i = 0; i < 8; i++) y[i] = x[i] + half * k2[i];
        if (derivative(c, y, tau, mass, guess, &has_guess, k3))
            return 1;
        for (i = 0; i < 8; i++) y[i] = x[i] + dt * k3[i];
        if (derivative(c, y, tau, mass, guess, &has_guess, k4))
            return 1;
        for (i = 0; i < 8; i++)
            x[i] = x[i] + sixth * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i]);
    }
    io[18] = has_guess;
    return dualarm_forces(c, io);
}

/* DualArmModel.forces: F[4] at x (io as dualarm_rk4_piece's; F written to io[19..22]). */
EXPORT int dualarm_forces(const double *c, double *io)
{
    double alpha[4], a[2];
    int solved;
    return accelerations(c, io, io + 8, io[12], io[18] != 0.0 ? io + 16 : 0, alpha, io + 19, a, &solved);
}

/* ---------------------------------------------------------------- the stepping model
 * DualArmModel.step and output_vector of plant/model.py (with plant/segments.py's split of a step
 * and plant/noise.py's torque) for a caller that steps the plant in C (an FMU's native entry
 * point, fmus/c/shim/shim_core.h): plant_evaluate(model, t, in, out) is output_vector at t,
 * plant_advance(model, t, h, at, in, out) the step from t to t + h (in: u[4], grip as 0.0 or 1.0)
 * that leaves output_vector at `at` (the FMU's time after the step, not always t + h) in out and
 * keeps the new state only where every value is finite. Either
 * returns non-zero, changing nothing, where Python raises or might (a force solve that does not
 * converge, a non-finite state or value, a time before 0 with noise, a load change on a noise
 * boundary): the caller then runs the Python path, which says what is wrong. The noise rows are
 * computed here (plant/noise.c), the same as plant/noise.py's. */

/* PlantState in PlantState.pack's order: x[8], F[4], held (0.0 or 1.0), load_position[2] */
enum { X = 0, F = 8, HELD = 12, LOAD_POSITION = 13, N_STATE = 15 };
/* The parameters the step needs besides the dynamics' constants (plant/native.py, NativePlant) */
enum { D1 = 0, BASE1_X = 1, BASE2_X = 2, MASS_INITIAL = 3, MASS_FINAL = 4, CHANGE_TIME = 5,
       NOISE_STD = 6, NOISE_PERIOD = 7, NOISE_SEED = 8, MAX_SUBSTEP = 9, N_PARAMETERS = 10 };
/* output_vector: theta[4], omega[4], F[4], load_mass, Td[4], tip1[2], tip2[2], load[2], grasp_error */
enum { OUT_F = 8, OUT_MASS = 12, OUT_TD = 13, OUT_TIP1 = 17, OUT_TIP2 = 19, OUT_LOAD = 21,
       OUT_GRASP = 23, N_OUT = 24 };
#define INDEX_TOLERANCE 1e-7          /* plant.noise.INDEX_TOLERANCE */
#define CHANGE_TIME_TOLERANCE 1e-9    /* plant.segments.CHANGE_TIME_TOLERANCE */

typedef struct {
    const double *consts;             /* the dynamics' (N_CONSTS) */
    double *state;                    /* N_STATE */
    double p[N_PARAMETERS];
    double io[23];                    /* dualarm_rk4_piece's */
} Plant;

/* CPython's math.sin and math.cos call libm's one at a time; gcc would merge a sin and a cos of
 * the same argument into one sincos call, so they are called through pointers it cannot see
 * through (a volatile read). */
static double (*volatile SIN)(double) = sin;
static double (*volatile COS)(double) = cos;

static double load_mass(const Plant *m, double t)
{
    return t >= m->p[CHANGE_TIME] ? m->p[MASS_FINAL] : m->p[MASS_INITIAL];
}

/* NoiseTorque.row(j) into td: 0 where Python raises (j < 0: a time before 0; j infinite). */
static int noise_row(const Plant *m, double j, double *td)
{
    if (!(m->p[NOISE_STD] > 0.0)) {
        td[0] = td[1] = td[2] = td[3] = 0.0;
        return 1;
    }
    if (!(j >= 0.0 && j < INFINITY))
        return 0;
    plant_noise_row(m->p[NOISE_SEED], m->p[NOISE_STD], j, td);
    return 1;
}

static void tip_position(double base_x, double la, double lb, double qa, double qb, double *tip)
{
    double qab = qa + qb;
    tip[0] = base_x + la * COS(qa) + lb * COS(qab);
    tip[1] = la * SIN(qa) + lb * SIN(qab);
}

/* output_vector at t of the state s into out: 0 if a noise row is missing. */
static int outputs(const Plant *m, double t, const double *s, double *out)
{
    const double *c = m->consts;
    int i;
    for (i = 0; i < 12; i++)
        out[i] = s[i];                                   /* x, F */
    out[OUT_MASS] = load_mass(m, t);
    if (!noise_row(m, floor(t / m->p[NOISE_PERIOD] + INDEX_TOLERANCE), out + OUT_TD))
        return 0;
    tip_position(m->p[BASE1_X], c[3], c[4], s[X], s[X + 1], out + OUT_TIP1);
    tip_position(m->p[BASE2_X], c[ARM2 + 3], c[ARM2 + 4], s[X + 2], s[X + 3], out + OUT_TIP2);
    if (s[HELD] != 0.0) {
        double dx = out[OUT_TIP1] - out[OUT_TIP2] - m->p[D1], dy = out[OUT_TIP1 + 1] - out[OUT_TIP2 + 1];
        out[OUT_LOAD] = 0.5 * (out[OUT_TIP1] + out[OUT_TIP2]);
        out[OUT_LOAD + 1] = 0.5 * (out[OUT_TIP1 + 1] + out[OUT_TIP2 + 1]);
        out[OUT_GRASP] = sqrt(dx * dx + dy * dy);
    } else {
        out[OUT_LOAD] = s[LOAD_POSITION];
        out[OUT_LOAD + 1] = s[LOAD_POSITION + 1];
        out[OUT_GRASP] = 0.0;
    }
    return 1;
}

EXPORT int plant_evaluate(void *model, double t, const double *in, double *out)
{
    (void)in;
    return outputs(model, t, ((Plant *)model)->state, out) ? 0 : 1;
}

/* One piece [a, b] of a step (DualArmModel.piece_inputs, rk4_piece) on the state in io. */
static int piece(Plant *m, double a, double b, const double *u, int grip)
{
    double *io = m->io, td[4], mid = 0.5 * (a + b);
    int i;
    if (!noise_row(m, floor(mid / m->p[NOISE_PERIOD]), td))
        return 1;
    for (i = 0; i < 4; i++)
        io[8 + i] = u[i] + td[i];
    io[12] = grip ? load_mass(m, mid) : 0.0;
    io[13] = a;
    io[14] = b;
    io[15] = m->p[MAX_SUBSTEP];
    if (dualarm_rk4_piece(m->consts, io))
        return 1;
    for (i = 0; i < 8; i++)
        if (!isfinite(io[i]))
            return 1;
    return 0;
}

EXPORT int plant_advance(void *model, double t, double h, double at, const double *in, double *out)
{
    Plant *m = model;
    double *io = m->io, *s = m->state, next[N_STATE], end = t + h, a = t, tol, b, j, change;
    int grip = in[4] != 0.0, change_pending, i;
    for (i = 0; i < 8; i++)
        io[i] = s[X + i];
    io[18] = 0.0;                                        /* no guess at the start of a step */
    /* step_segments: the noise boundaries strictly inside, and the load change, in order */
    tol = CHANGE_TIME_TOLERANCE * (fabs(t) > 1.0 ? fabs(t) : 1.0);
    change = m->p[CHANGE_TIME];
    change_pending = t + tol < change && change < end - tol;
    if (m->p[NOISE_STD] > 0.0) {
        double period = m->p[NOISE_PERIOD], noise_tol = INDEX_TOLERANCE * period;
        for (j = floor(t / period + INDEX_TOLERANCE) + 1.0, b = j * period; b < end - noise_tol;
             j += 1.0, b = j * period) {
            if (!(b > t + noise_tol))
                continue;
            if (change_pending && change <= b) {
                if (change == b)
                    return 1;                            /* a piece of no length: left to Python */
                if (piece(m, a, change, in, grip))
                    return 1;
                a = change;
                change_pending = 0;
            }
            if (piece(m, a, b, in, grip))
                return 1;
            a = b;
        }
    }
    if (change_pending) {
        if (piece(m, a, change, in, grip))
            return 1;
        a = change;
    }
    if (piece(m, a, end, in, grip))
        return 1;
    for (i = 0; i < 8; i++)
        next[X + i] = io[i];
    for (i = 0; i < 4; i++)
        next[F + i] = io[19 + i];                        /* the forces at the end of the last piece */
    next[HELD] = grip;
    if (s[HELD] != 0.0 && !grip) {                       /* released: where the grasp left it */
        double tip1[2], tip2[2];
        const double *c = m->consts;
        tip_position(m->p[BASE1_X], c[3], c[4], s[X], s[X + 1], tip1);
        tip_position(m->p[BASE2_X], c[ARM2 + 3], c[ARM2 + 4], s[X + 2], s[X + 3], tip2);
        next[LOAD_POSITION] = 0.5 * (tip1[0] + tip2[0]);
        next[LOAD_POSITION + 1] = 0.5 * (tip1[1] + tip2[1]);
    } else {
        next[LOAD_POSITION] = s[LOAD_POSITION];
        next[LOAD_POSITION + 1] = s[LOAD_POSITION + 1];
    }
    if (!outputs(m, at, next, out))
        return 1;
    for (i = 0; i < N_OUT; i++)
        if (!isfinite(out[i]))
            return 1;
    for (i = 0; i < N_STATE; i++)
        s[i] = next[i];
    return 0;
}

EXPORT int dualarm_n_state(void) { return N_STATE; }
EXPORT int dualarm_n_parameters(void) { return N_PARAMETERS; }
EXPORT int dualarm_n_consts(void) { return N_CONSTS; }
