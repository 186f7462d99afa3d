/* The reference trajectory's C model, the twin of controller/trajectory.py's Trajectory.evaluate
 * (the approach _tips_approach, the transport _tips_transport) with the inverse kinematics of
 * controller/inverse_kinematics.py (inverse_kinematics, inverse_velocity, plant/kinematics.py's
 * tip_jacobian): the model contract of fmus/c/standalone/model.h with the prefix "trajectory", on
 * one plain struct without state. The same floating point operations in the same order and the
 * same libm functions CPython's math module calls, so the results are the Python path's bit for
 * bit; it fails exactly where the Python path raises (a time that is negative or not finite, the
 * cosine of an infinite angle, a target outside the workspace, not a number or at a singular
 * pose), and trajectory_explain says what Python says.
 *
 * The pythonfmu FMU loads it with ctypes (controller/trajectory_native.py): its entry point
 * evaluates it, and the Python trajectory takes its values from trajectory_reference. */
#include <math.h>
#include <stddef.h>

#include "../fmus/c/common/platform.h"
#include "../fmus/c/common/pytext.h"
#include "../fmus/c/common/status.h"
#include "trajectory_layout.h"

/* What Python raises */
enum {
    TRAJECTORY_OK = 0,
    TRAJECTORY_BAD_TIME = 1,            /* ValueError: t must be finite and >= 0 */
    TRAJECTORY_MATH_DOMAIN = 2,         /* ValueError: math domain error (math.cos of an infinity) */
    TRAJECTORY_NOT_A_NUMBER = 3,        /* ValueError: inverse kinematics ... is not a number */
    TRAJECTORY_UNREACHABLE = 4,         /* ValueError: cannot reach target ... */
    TRAJECTORY_SINGULAR_TARGET = 5,     /* ValueError: target ... gives a singular pose */
    TRAJECTORY_SINGULAR_POSE = 6        /* ValueError: pose ... is singular (inverse_velocity) */
};

/* TRAJECTORY_FIXED's order (trajectory_native.FIXED) */
enum { RATE, GRIP_TIME_TOLERANCE, ELBOW1, ELBOW2, CENTRE1, CENTRE2, SINGULARITY, TWO_PI, WORKSPACE };

/* The double nearest pi (CPython's Py_MATH_PI), for m_atan2's special cases */
static const double PI = 3.141592653589793;

typedef struct {
    double consts[TRAJECTORY_C_SIZE];
    double io[TRAJECTORY_REF_SIZE];     /* trajectory_reference's */
    struct {                            /* what the last failure was, for trajectory_explain */
        int arm;
        double x, y, cos_b, base_x, la, lb;       /* a target the inverse kinematics cannot serve */
        double qa, qb, det;                       /* a singular pose */
    } failure;
} Trajectory;

FMUS_MODEL_EXPORT size_t trajectory_size(void) { return sizeof(Trajectory); }
FMUS_MODEL_EXPORT unsigned trajectory_layout(void) { return TRAJECTORY_LAYOUT; }
FMUS_MODEL_EXPORT double *trajectory_consts(void *model) { return ((Trajectory *)model)->consts; }

/* CPython's math.sin and math.cos call libm's sin and cos one at a time; gcc would merge a sin
 * and a cos of the same argument into one sincos call, so they are called through pointers it
 * cannot see through (a volatile read). */
static double (*volatile SIN)(double) = sin;
static double (*volatile COS)(double) = cos;

/* Trajectory(params) and its _native_constants; the parameters are checked. */
FMUS_MODEL_EXPORT int trajectory_setup(void *model, const double *p, int keep_state)
{
    Trajectory *m = model;
    double *c = m->consts;
    int i;
    (void)keep_state;                   /* no state */
    c[TRAJECTORY_C_RATE] = TRAJECTORY_FIXED[RATE];
    c[TRAJECTORY_C_T_GRASP] = p[TRAJECTORY_P_T_GRASP];
    c[TRAJECTORY_C_T_SWITCH] = p[TRAJECTORY_P_T_GRASP] - TRAJECTORY_FIXED[GRIP_TIME_TOLERANCE];
    c[TRAJECTORY_C_TIP1_START] = p[TRAJECTORY_P_TIP1_START_X];
    c[TRAJECTORY_C_TIP1_START + 1] = p[TRAJECTORY_P_TIP1_START_Y];
    c[TRAJECTORY_C_TIP2_START] = p[TRAJECTORY_P_TIP2_START_X];
    c[TRAJECTORY_C_TIP2_START + 1] = p[TRAJECTORY_P_TIP2_START_Y];
    c[TRAJECTORY_C_TIP1_FINAL] = p[TRAJECTORY_P_TIP1_FINAL_X];
    c[TRAJECTORY_C_TIP1_FINAL + 1] = p[TRAJECTORY_P_TIP1_FINAL_Y];
    c[TRAJECTORY_C_TIP2_FINAL] = p[TRAJECTORY_P_TIP2_FINAL_X];
    c[TRAJECTORY_C_TIP2_FINAL + 1] = p[TRAJECTORY_P_TIP2_FINAL_Y];
    c[TRAJECTORY_C_CIRCLE] = p[TRAJECTORY_P_CIRCLE_X];
    c[TRAJECTORY_C_CIRCLE + 1] = p[TRAJECTORY_P_CIRCLE_Y];
    c[TRAJECTORY_C_CIRCLE_R] = p[TRAJECTORY_P_CIRCLE_R];
    c[TRAJECTORY_C_PSI_START] = p[TRAJECTORY_P_PSI_START];
    c[TRAJECTORY_C_PSI_FINAL] = p[TRAJECTORY_P_PSI_FINAL];
    c[TRAJECTORY_C_HALF_D1] = 0.5 * p[TRAJECTORY_P_D1];
    /* the load waits at the start of the transport arc */
    c[TRAJECTORY_C_LOAD_WAIT] = p[TRAJECTORY_P_CIRCLE_X] + p[TRAJECTORY_P_CIRCLE_R] * COS(p[TRAJECTORY_P_PSI_START]);
    c[TRAJECTORY_C_LOAD_WAIT + 1] = p[TRAJECTORY_P_CIRCLE_Y] + p[TRAJECTORY_P_CIRCLE_R] * SIN(p[TRAJECTORY_P_PSI_START]);
    c[TRAJECTORY_C_BASE] = 0.5 * p[TRAJECTORY_P_D2];             /* arm_bases */
    c[TRAJECTORY_C_BASE + 1] = -0.5 * p[TRAJECTORY_P_D2];
    for (i = 0; i < 4; i++)
        c[TRAJECTORY_C_L + i] = p[TRAJECTORY_P_L + i];
    c[TRAJECTORY_C_ELBOW] = TRAJECTORY_FIXED[ELBOW1];
    c[TRAJECTORY_C_ELBOW + 1] = TRAJECTORY_FIXED[ELBOW2];
    c[TRAJECTORY_C_CENTRE] = TRAJECTORY_FIXED[CENTRE1];
    c[TRAJECTORY_C_CENTRE + 1] = TRAJECTORY_FIXED[CENTRE2];
    c[TRAJECTORY_C_SINGULARITY] = TRAJECTORY_FIXED[SINGULARITY];
    c[TRAJECTORY_C_TWO_PI] = TRAJECTORY_FIXED[TWO_PI];
    return TRAJECTORY_OK;
}

/* CPython's m_atan2 (Modules/mathmodule.c): its special cases, else libm's atan2. */
static double py_atan2(double y, double x)
{
    if (isnan(x) || isnan(y))
        return NAN;
    if (isinf(y)) {
        if (isinf(x))
            return copysign(copysign(1.0, x) == 1.0 ? 0.25 * PI : 0.75 * PI, y);
        return copysign(0.5 * PI, y);
    }
    if (isinf(x) || y == 0.0)
        return copysign(1.0, x) == 1.0 ? copysign(0.0, y) : copysign(PI, y);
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

/* inverse_kinematics of arm `arm` (0, 1) to (x, y): (qa, qb); where Python raises, its case
 * (_ik_error) with what its message needs. */
static int inverse_kinematics(Trajectory *m, int arm, double x, double y, double *qa, double *qb)
{
    const double *c = m->consts;
    double base_x = c[TRAJECTORY_C_BASE + arm], la = c[TRAJECTORY_C_L + 2 * arm], lb = c[TRAJECTORY_C_L + 2 * arm + 1];
    double tol = c[TRAJECTORY_C_SINGULARITY], centre = c[TRAJECTORY_C_CENTRE + arm];
    double dx = x - base_x;
    double cos_b = (dx * dx + y * y - la * la - lb * lb) / (2.0 * la * lb);
    double sin_b_sq = 1.0 - cos_b * cos_b;
    double sin_b, a;
    if (!(sin_b_sq >= tol * tol)) {
        m->failure.arm = arm + 1;
        m->failure.x = x;
        m->failure.y = y;
        m->failure.cos_b = cos_b;
        m->failure.base_x = base_x;
        m->failure.la = la;
        m->failure.lb = lb;
        if (isnan(cos_b))
            return TRAJECTORY_NOT_A_NUMBER;
        return fabs(cos_b) > 1.0 + TRAJECTORY_FIXED[WORKSPACE] ? TRAJECTORY_UNREACHABLE : TRAJECTORY_SINGULAR_TARGET;
    }
    sin_b = c[TRAJECTORY_C_ELBOW + arm] > 0.0 ? sqrt(sin_b_sq) : -sqrt(sin_b_sq);
    *qb = py_atan2(sin_b, cos_b);
    a = py_atan2(y, dx) - py_atan2(lb * sin_b, la + lb * cos_b);
    *qa = centre + py_remainder(a - centre, c[TRAJECTORY_C_TWO_PI]);
    return TRAJECTORY_OK;
}

/* inverse_velocity with tip_jacobian: (wa, wb), or where Python raises, the pose. */
static int inverse_velocity(Trajectory *m, int arm, double qa, double qb, double vx, double vy, double *wa, double *wb)
{
    const double *c = m->consts;
    double la = c[TRAJECTORY_C_L + 2 * arm], lb = c[TRAJECTORY_C_L + 2 * arm + 1];
    double sa = SIN(qa), ca = COS(qa);
    double sab = SIN(qa + qb), cab = COS(qa + qb);
    double j11 = (-la) * sa - lb * sab, j12 = (-lb) * sab;
    double j21 = la * ca + lb * cab, j22 = lb * cab;
    double det = j11 * j22 - j12 * j21;
    if (!(fabs(det) >= c[TRAJECTORY_C_SINGULARITY] * la * lb)) {
        m->failure.arm = arm + 1;
        m->failure.qa = qa;
        m->failure.qb = qb;
        m->failure.det = det;
        return TRAJECTORY_SINGULAR_POSE;
    }
    *wa = (j22 * vx - j12 * vy) / det;
    *wb = (j11 * vy - j21 * vx) / det;
    return TRAJECTORY_OK;
}

/* Trajectory._evaluate_python at t into v (TRAJECTORY_O_*, grip as *grip). */
static int reference(Trajectory *m, double t, double *v, int *grip)
{
    const double *c = m->consts;
    double *theta = v + TRAJECTORY_O_THETA, *omega = v + TRAJECTORY_O_OMEGA;
    double x1, y1, vx1, vy1, x2, y2, vx2, vy2;
    int code;
    if (!(0.0 <= t && t < INFINITY))
        return TRAJECTORY_BAD_TIME;
    *grip = t >= c[TRAJECTORY_C_T_SWITCH];
    if (*grip) {                                   /* _tips_transport */
        double s = t - c[TRAJECTORY_C_T_GRASP];
        double decay = exp(-c[TRAJECTORY_C_RATE] * s * s);
        double dpsi = c[TRAJECTORY_C_PSI_START] - c[TRAJECTORY_C_PSI_FINAL];
        double psi = c[TRAJECTORY_C_PSI_FINAL] + dpsi * decay;
        double psi_rate = -2.0 * c[TRAJECTORY_C_RATE] * s * decay * dpsi;
        double cp, sp, cx, cy, vx, vy, h = c[TRAJECTORY_C_HALF_D1], r = c[TRAJECTORY_C_CIRCLE_R];
        if (isinf(psi))
            return TRAJECTORY_MATH_DOMAIN;            /* math.cos raises on an infinity */
        cp = COS(psi);
        sp = SIN(psi);
        cx = c[TRAJECTORY_C_CIRCLE] + r * cp;
        cy = c[TRAJECTORY_C_CIRCLE + 1] + r * sp;
        vx = (-r) * sp * psi_rate;
        vy = r * cp * psi_rate;
        x1 = cx + h; y1 = cy; vx1 = vx; vy1 = vy;
        x2 = cx - h; y2 = cy; vx2 = vx; vy2 = vy;
        v[TRAJECTORY_O_LOAD] = cx;
        v[TRAJECTORY_O_LOAD + 1] = cy;
    } else {                                       /* _tips_approach */
        double decay = exp(-c[TRAJECTORY_C_RATE] * t * t);
        double ddecay = -2.0 * c[TRAJECTORY_C_RATE] * t * decay;
        double a1x = c[TRAJECTORY_C_TIP1_START] - c[TRAJECTORY_C_TIP1_FINAL];
        double a1y = c[TRAJECTORY_C_TIP1_START + 1] - c[TRAJECTORY_C_TIP1_FINAL + 1];
        double a2x = c[TRAJECTORY_C_TIP2_START] - c[TRAJECTORY_C_TIP2_FINAL];
        double a2y = c[TRAJECTORY_C_TIP2_START + 1] - c[TRAJECTORY_C_TIP2_FINAL + 1];
        x1 = c[TRAJECTORY_C_TIP1_FINAL] + a1x * decay;
        y1 = c[TRAJECTORY_C_TIP1_FINAL + 1] + a1y * decay;
        vx1 = a1x * ddecay;
        vy1 = a1y * ddecay;
        x2 = c[TRAJECTORY_C_TIP2_FINAL] + a2x * decay;
        y2 = c[TRAJECTORY_C_TIP2_FINAL + 1] + a2y * decay;
        vx2 = a2x * ddecay;
        vy2 = a2y * ddecay;
        v[TRAJECTORY_O_LOAD] = c[TRAJECTORY_C_LOAD_WAIT];
        v[TRAJECTORY_O_LOAD + 1] = c[TRAJECTORY_C_LOAD_WAIT + 1];
    }
    if ((code = inverse_kinematics(m, 0, x1, y1, theta, theta + 1))
        || (code = inverse_kinematics(m, 1, x2, y2, theta + 2, theta + 3))
        || (code = inverse_velocity(m, 0, theta[0], theta[1], vx1, vy1, omega, omega + 1))
        || (code = inverse_velocity(m, 1, theta[2], theta[3], vx2, vy2, omega + 2, omega + 3)))
        return code;
    v[TRAJECTORY_O_TIP1] = x1;
    v[TRAJECTORY_O_TIP1 + 1] = y1;
    v[TRAJECTORY_O_TIP2] = x2;
    v[TRAJECTORY_O_TIP2 + 1] = y2;
    return TRAJECTORY_OK;
}

/* Trajectory.evaluate_flat on io (TRAJECTORY_REF_*): t in, the values out with the grip flag as
 * one byte (0 or 1) in the first byte of its double (Python reads it with struct's "?"). */
FMUS_MODEL_EXPORT int trajectory_reference(void *model, double *io)
{
    int grip = 0, code = reference(model, io[TRAJECTORY_REF_T], io + TRAJECTORY_REF_THETA, &grip);
    if (!code)
        *(unsigned char *)(io + TRAJECTORY_REF_GRIP) = (unsigned char)grip;
    return code;
}

/* The values at t (grip as 0.0 or 1.0); no inputs, no state. */
FMUS_MODEL_EXPORT int trajectory_evaluate(void *model, double t, const double *in, double *out)
{
    int grip = 0, code = reference(model, t, out, &grip);
    (void)in;
    if (!code)
        out[TRAJECTORY_O_GRIP] = grip;
    return code;
}

/* ---------------------------------------------------------------- what Python says */

static void where(FmusText *s, int arm)
{
    fmus_text_put(s, "ValueError: arm ");
    fmus_text_int(s, arm);
    fmus_text_put(s, " ");
}

static void target(FmusText *s, double x, double y)
{
    fmus_text_put(s, "target (");
    fmus_text_float(s, x);
    fmus_text_put(s, ", ");
    fmus_text_float(s, y);
    fmus_text_put(s, ") m");
}

static void when(FmusText *s, double t)
{
    fmus_text_put(s, " at t = ");
    fmus_text_float(s, t);
    fmus_text_put(s, " s");
}

/* _ik_error's distance from the base and workspace */
static void workspace(FmusText *s, const Trajectory *m, const char *between)
{
    double dx = m->failure.x - m->failure.base_x, dy = m->failure.y, la = m->failure.la, lb = m->failure.lb;
    fmus_text_float(s, sqrt(dx * dx + dy * dy));
    fmus_text_put(s, " m from the base (");
    fmus_text_float(s, m->failure.base_x);
    fmus_text_put(s, between);
    fmus_text_float(s, fabs(la - lb));
    fmus_text_put(s, ", ");
    fmus_text_float(s, la + lb);
}

FMUS_MODEL_EXPORT void trajectory_explain(const void *model, int code, double t, double h, const double *in,
                                          int *status, char *text, size_t size)
{
    const Trajectory *m = model;
    FmusText s;
    fmus_text_init(&s, text, size);
    *status = FMUS_ERROR;
    (void)h;
    (void)in;
    switch (code) {
    case TRAJECTORY_BAD_TIME:
        fmus_text_put(&s, "ValueError: t must be finite and >= 0, got ");
        fmus_text_float(&s, t);
        break;
    case TRAJECTORY_MATH_DOMAIN:
        fmus_text_put(&s, "ValueError: math domain error");
        break;
    case TRAJECTORY_NOT_A_NUMBER:
        where(&s, m->failure.arm);
        fmus_text_put(&s, "inverse kinematics");
        when(&s, t);
        fmus_text_put(&s, ": ");
        target(&s, m->failure.x, m->failure.y);
        fmus_text_put(&s, " is not a number");
        break;
    case TRAJECTORY_UNREACHABLE:
        where(&s, m->failure.arm);
        fmus_text_put(&s, "cannot reach ");
        target(&s, m->failure.x, m->failure.y);
        when(&s, t);
        fmus_text_put(&s, ": its distance ");
        workspace(&s, m, ", 0) is outside the workspace [");
        fmus_text_put(&s, "] m");
        break;
    case TRAJECTORY_SINGULAR_TARGET:
        where(&s, m->failure.arm);
        target(&s, m->failure.x, m->failure.y);
        when(&s, t);
        fmus_text_put(&s, " gives a singular pose (distance ");
        workspace(&s, m, ", 0), workspace [");
        fmus_text_put(&s, "] m; |sin elbow| < ");
        fmus_text_float(&s, TRAJECTORY_FIXED[SINGULARITY]);
        fmus_text_put(&s, "): the joint rates are undefined");
        break;
    case TRAJECTORY_SINGULAR_POSE:
        where(&s, m->failure.arm);
        fmus_text_put(&s, "pose (qa, qb) = (");
        fmus_text_float(&s, m->failure.qa);
        fmus_text_put(&s, ", ");
        fmus_text_float(&s, m->failure.qb);
        fmus_text_put(&s, ") rad");
        when(&s, t);
        fmus_text_put(&s, " is singular (det J = ");
        fmus_text_float(&s, m->failure.det);
        fmus_text_put(&s, "): the joint rates are undefined");
        break;
    default:
        fmus_text_put(&s, "RuntimeError: the compiled trajectory failed with code ");
        fmus_text_int(&s, code);
        break;
    }
}
