/* The native twin of controller.trajectory_native: Trajectory.evaluate of controller/trajectory.py
 * (the approach _tips_approach, the transport _tips_transport) with the inverse kinematics of
 * controller/inverse_kinematics.py (inverse_kinematics, inverse_velocity, plant/kinematics.py's
 * tip_jacobian), the same floating point operations in the same order and the same libm
 * functions CPython's math module calls, so the results are those of the Python path bit for bit.
 * Compiled by fmus.packaging.native when an FMU embeds controller/trajectory_native.py; loaded with
 * ctypes.
 *
 * Where the Python path raises (t negative or not finite, a target outside the workspace or at a
 * singular pose, a singular Jacobian) this returns a non-zero code and the caller runs the Python
 * path, which raises the error with its message. The checks are on the safe side: a return of 0
 * means the Python path returns these very numbers. */
#include <math.h>

#define EXPORT __attribute__((visibility("default")))

/* consts: see controller/trajectory_native.py (NativeTrajectory), all doubles. */
enum {
    RATE = 0, T_GRASP = 1, T_SWITCH = 2,
    TIP1_START_X = 3, TIP1_START_Y = 4, TIP2_START_X = 5, TIP2_START_Y = 6,
    TIP1_FINAL_X = 7, TIP1_FINAL_Y = 8, TIP2_FINAL_X = 9, TIP2_FINAL_Y = 10,
    CIRCLE_X = 11, CIRCLE_Y = 12, CIRCLE_R = 13, PSI_START = 14, PSI_FINAL = 15,
    HALF_D1 = 16, LOAD_WAIT_X = 17, LOAD_WAIT_Y = 18,
    BASE1 = 19, BASE2 = 20, L1 = 21, L2 = 22, L3 = 23, L4 = 24,
    ELBOW1 = 25, ELBOW2 = 26, CENTRE1 = 27, CENTRE2 = 28,
    SINGULARITY = 29, TWO_PI = 30,
    N_CONSTS = 31
};
/* io: in t; out (from OUT) theta[4], omega[4], load[2], tip1[2], tip2[2] and the grip flag as one
 * byte (0 or 1) in the first byte of io[GRIP] (Python reads it with struct's "?"). */
enum { OUT = 1, GRIP = 15, N_IO = 16 };

enum { OK = 0, BAD_TIME = 1, NON_FINITE = 2, UNREACHABLE = 3, SINGULAR = 4 };

/* CPython's math.sin and math.cos call libm's sin and cos one at a time; gcc would merge a sin
 * and a cos of the same argument into one sincos call, so they are called through pointers it
 * cannot see through (a volatile read). */
static double (*volatile SIN)(double) = sin;
static double (*volatile COS)(double) = cos;

/* CPython's m_atan2 (Modules/mathmodule.c): its special cases, else libm's atan2. */
static double py_atan2(double y, double x)
{
    if (isnan(x) || isnan(y))
        return NAN;
    if (isinf(y)) {
        if (isinf(x))
            return copysign(copysign(1.0, x) == 1.0 ? 0.25 * M_PI : 0.75 * M_PI, y);
        return copysign(0.5 * M_PI, y);
    }
    if (isinf(x) || y == 0.0)
        return copysign(1.0, x) == 1.0 ? copysign(0.0, y) : copysign(M_PI, y);
    return atan2(y, x);
}

/* CPython's m_remainder for finite x and y != 0 (the only case here; exact). */
static double py_remainder(double x, double y)
{
    double absx = fabs(x), absy = fabs(y), m, c, r;
    m = fmod(absx, absy);
    c = absy - m;
    if (m < c)
        r = m;
    else if (m > c)
        r = -c;
    else
        r = m - 2.0 * fmod(0.5 * (absx - m), absy);
    return copysign(1.0, x) * r;
}

/* inverse_kinematics: (qa, qb), or UNREACHABLE where Python raises (outside the workspace,
 * singular, not a number). */
static int inverse_kinematics(const double *c, double base_x, double la, double lb, double x,
                              double y, double elbow_sign, double qa_centre, double *qa, double *qb)
{
    double tol = c[SINGULARITY];
    double dx = x - base_x;
    double cos_b = (dx * dx + y * y - la * la - lb * lb) / (2.0 * la * lb);
    double sin_b_sq = 1.0 - cos_b * cos_b;
    double sin_b, a;
    if (!(sin_b_sq >= tol * tol))
        return UNREACHABLE;
    sin_b = elbow_sign > 0.0 ? sqrt(sin_b_sq) : -sqrt(sin_b_sq);
    *qb = py_atan2(sin_b, cos_b);
    a = py_atan2(y, dx) - py_atan2(lb * sin_b, la + lb * cos_b);
    if (!isfinite(a))
        return NON_FINITE;   /* never (finite targets pass the check above): left to Python */
    *qa = qa_centre + py_remainder(a - qa_centre, c[TWO_PI]);
    return OK;
}

/* inverse_velocity with tip_jacobian: (wa, wb), or SINGULAR where Python raises. */
static int inverse_velocity(const double *c, double la, double lb, double qa, double qb,
                            double vx, double vy, double *wa, double *wb)
{
    double sa = SIN(qa), ca = COS(qa);
    double sab = SIN(qa + qb), cab = COS(qa + qb);
    double j11 = (-la) * sa - lb * sab, j12 = (-lb) * sab;
    double j21 = la * ca + lb * cab, j22 = lb * cab;
    double det = j11 * j22 - j12 * j21;
    if (!(fabs(det) >= c[SINGULARITY] * la * lb))
        return SINGULAR;
    *wa = (j22 * vx - j12 * vy) / det;
    *wb = (j11 * vy - j21 * vx) / det;
    return OK;
}

/* Trajectory.evaluate: io as above. 0 on success, non-zero where Python raises (or might). */
EXPORT int trajectory_evaluate(const double *c, double *io)
{
    double t = io[0];
    double *theta = io + OUT, *omega = theta + 4, *load = theta + 8, *tip1 = theta + 10;
    double *tip2 = theta + 12;
    double x1, y1, vx1, vy1, x2, y2, vx2, vy2;
    int grip, code;
    if (!(0.0 <= t && t < INFINITY))
        return BAD_TIME;
    grip = t >= c[T_SWITCH];
    if (grip) {                                    /* _tips_transport */
        double s = t - c[T_GRASP];
        double decay = exp(-c[RATE] * s * s);
        double dpsi = c[PSI_START] - c[PSI_FINAL];
        double psi = c[PSI_FINAL] + dpsi * decay;
        double psi_rate = -2.0 * c[RATE] * s * decay * dpsi;
        double cp, sp, cx, cy, vx, vy, h = c[HALF_D1];
        if (!isfinite(psi))
            return NON_FINITE;                     /* math.cos raises (inf) or the IK does (nan) */
        cp = COS(psi);
        sp = SIN(psi);
        cx = c[CIRCLE_X] + c[CIRCLE_R] * cp;
        cy = c[CIRCLE_Y] + c[CIRCLE_R] * sp;
        vx = (-c[CIRCLE_R]) * sp * psi_rate;
        vy = c[CIRCLE_R] * cp * psi_rate;
        x1 = cx + h; y1 = cy; vx1 = vx; vy1 = vy;
        x2 = cx - h; y2 = cy; vx2 = vx; vy2 = vy;
        load[0] = cx;
        load[1] = cy;
    } else {                                       /* _tips_approach */
        double decay = exp(-c[RATE] * t * t);
        double ddecay = -2.0 * c[RATE] * t * decay;
        double a1x = c[TIP1_START_X] - c[TIP1_FINAL_X], a1y = c[TIP1_START_Y] - c[TIP1_FINAL_Y];
        double a2x = c[TIP2_START_X] - c[TIP2_FINAL_X], a2y = c[TIP2_START_Y] - c[TIP2_FINAL_Y];
        x1 = c[TIP1_FINAL_X] + a1x * decay;
        y1 = c[TIP1_FINAL_Y] + a1y * decay;
        vx1 = a1x * ddecay;
        vy1 = a1y * ddecay;
        x2 = c[TIP2_FINAL_X] + a2x * decay;
        y2 = c[TIP2_FINAL_Y] + a2y * decay;
        vx2 = a2x * ddecay;
        vy2 = a2y * ddecay;
        load[0] = c[LOAD_WAIT_X];
        load[1] = c[LOAD_WAIT_Y];
    }
    if ((code = inverse_kinematics(c, c[BASE1], c[L1], c[L2], x1, y1, c[ELBOW1], c[CENTRE1],
                                   theta, theta + 1)) != OK)
        return code;
    if ((code = inverse_kinematics(c, c[BASE2], c[L3], c[L4], x2, y2, c[ELBOW2], c[CENTRE2],
                                   theta + 2, theta + 3)) != OK)
        return code;
    if ((code = inverse_velocity(c, c[L1], c[L2], theta[0], theta[1], vx1, vy1, omega, omega + 1)) != OK)
        return code;
    if ((code = inverse_velocity(c, c[L3], c[L4], theta[2], theta[3], vx2, vy2, omega + 2, omega + 3)) != OK)
        return code;
    tip1[0] = x1; tip1[1] = y1;
    tip2[0] = x2; tip2[1] = y2;
    *(unsigned char *)(io + GRIP) = (unsigned char)grip;
    return OK;
}

/* The trajectory as a sampled model for a caller that evaluates it in C (an FMU's native entry
 * point, fmus/c/shim/shim_core.h): evaluate(model, t, in, out) with no inputs and out the 14 reals
 * and the grip flag (0.0 or 1.0) of trajectory_evaluate; no state. */
typedef struct {
    const double *consts;
    double io[N_IO];
} Model;

EXPORT int trajectory_model_evaluate(void *model, double t, const double *in, double *out)
{
    Model *m = model;
    int code, i;
    (void)in;
    m->io[0] = t;
    if ((code = trajectory_evaluate(m->consts, m->io)) != OK)
        return code;
    for (i = 0; i < GRIP - OUT; i++)
        out[i] = m->io[OUT + i];
    out[GRIP - OUT] = *(const unsigned char *)(m->io + GRIP);
    return OK;
}

EXPORT int trajectory_n_consts(void) { return N_CONSTS; }
EXPORT int trajectory_n_io(void) { return N_IO; }
