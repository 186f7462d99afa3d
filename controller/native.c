/* The native twin of controller.native: SlidingModeLaw.evaluate of controller/sliding_mode.py
 * with the fuzzy unit's fast path of controller/fuzzy/unit.py (_fuzzify, _fire, _defuzzify),
 * the same floating point operations in the same order, so the results are those of the Python
 * path bit for bit. Compiled by fmus.packaging.native when an FMU embeds controller/native.py;
 * loaded with ctypes.
 *
 * Where the Python path raises (a non-finite e or de for the fuzzy unit, an empty output set, a
 * sigma whose square would overflow, a non-finite u) this returns a non-zero code and the caller
 * runs the Python path, which raises the error with its message. The checks are on the safe
 * side: a return of 0 means the Python path returns these very numbers. */
#include <math.h>

#define EXPORT __attribute__((visibility("default")))

/* consts: see controller/native.py (NativeLaw): the flag, the SMC gains, the scale factors, the
 * nominal K1, K2, K3 of each arm, the rule consequents (as doubles) and two output sets. */
enum {
    FUZZY = 0, LAMBDA_SMC = 1, GAMMA_SMC = 2, SF_E = 3, SF_DE = 4,
    ARM1 = 5, ARM2 = 8,                       /* K1, K2, K3 */
    LAMBDA_RULE = 11, GAMMA_RULE = 36,        /* 25 each, [5 * i_e + i_de] */
    LAMBDA_SET = 61, GAMMA_SET = 89,          /* SET_SIZE each */
    N_CONSTS = 117
};
/* One _OutputSet: width[5], p[5], hl2[5], hr2[5], gap[4], gap_mid[4]. */
enum { WIDTH = 0, P = 5, HL2 = 10, HR2 = 15, GAP = 20, GAP_MID = 24, SET_SIZE = 28 };
/* io: in theta_ref[4], omega_ref[4], theta[4], omega[4], u_eq_hat[4]; out (from OUT) u[4],
 * u_eq[4], sigma[4], lambda[4], Gamma[4], e[4], de[4], V[2]. */
enum { OUT = 20, N_IO = 50 };

enum { OK = 0, NON_FINITE_INPUT = 1, EMPTY_OUTPUT_SET = 2, OUT_OF_RANGE = 3, BAD_RULE = 4 };

/* |sigma| above this may square to infinity, where Python's ** raises OverflowError. */
#define SIGMA_LIMIT 1e150
/* |u| or |sum(u)| above this: left to Python (its sum of the torques decides whether it raises). */
#define TORQUE_LIMIT 1e300

/* Python's x ** 2 is libm's pow(x, 2.0), which differs from x * x in the last bit for about
 * one x in a thousand; the compiler folds pow(x, 2.0) into x * x, so the exponent is hidden
 * from it (a volatile read). */
static volatile double TWO = 2.0;

_Static_assert(LAMBDA_SET + SET_SIZE == GAMMA_SET && GAMMA_SET + SET_SIZE == N_CONSTS, "layout");

/* FuzzyUnit._fuzzify: (i, mu_i, mu_i+1) */
static int fuzzify(double x, double *g0, double *g1)
{
    double u, frac;
    int i;
    if (x >= 1.0) {
        *g0 = 0.0;
        *g1 = 1.0;
        return 3;
    }
    if (x <= -1.0) {
        *g0 = 1.0;
        *g1 = 0.0;
        return 0;
    }
    u = (x + 1.0) * 2.0;
    i = (int)u;
    frac = u - i;
    *g0 = 1.0 - frac;
    *g1 = frac;
    return i;
}

/* FuzzyUnit._fire: the clip levels of the five terms of each output. */
static int fire(const double *c, double e, double de, double *lam, double *gam)
{
    double a0, a1, b0, b1, w[4];
    int ie = fuzzify(c[SF_E] * e, &a0, &a1);
    int jd = fuzzify(c[SF_DE] * de, &b0, &b1);
    int base = 5 * ie + jd, r[4], n, k;
    for (k = 0; k < 5; k++)
        lam[k] = gam[k] = 0.0;
    r[0] = base;     w[0] = a0 < b0 ? a0 : b0;
    r[1] = base + 1; w[1] = a0 < b1 ? a0 : b1;
    r[2] = base + 5; w[2] = a1 < b0 ? a1 : b0;
    r[3] = base + 6; w[3] = a1 < b1 ? a1 : b1;
    for (n = 0; n < 4; n++) {
        if (w[n] > 0.0) {
            if (r[n] < 0 || r[n] >= 25)
                return BAD_RULE;   /* never (a rule fires only inside the table): Python's IndexError */
            k = (int)c[LAMBDA_RULE + r[n]];
            if (w[n] > lam[k])
                lam[k] = w[n];
            k = (int)c[GAMMA_RULE + r[n]];
            if (w[n] > gam[k])
                gam[k] = w[n];
        }
    }
    return OK;
}

/* FuzzyUnit._defuzzify: the exact centroid of the clipped-and-joined output set. */
static int defuzzify(const double *s, const double *levels, double *out)
{
    double area = 0.0, moment = 0.0, prev = 0.0;
    int k;
    for (k = 0; k < 5; k++) {
        double w = levels[k];
        if (w > 0.0) {
            double w2 = w * w;
            double q = w - 0.5 * w2;
            double w3 = w2 * w / 6.0;
            area += s[WIDTH + k] * q;
            moment += q * s[P + k] + s[HL2 + k] * (0.5 * w - w3) + s[HR2 + k] * (0.5 * w - 0.5 * w2 + w3);
            if (prev > 0.0) {
                double m = w < prev ? w : prev, ov;
                if (m > 0.5)
                    m = 0.5;
                ov = s[GAP + k - 1] * (m - m * m);
                area -= ov;
                moment -= ov * s[GAP_MID + k - 1];
            }
        }
        prev = w;
    }
    if (!(area > 0.0))
        return EMPTY_OUTPUT_SET;
    *out = moment / area;
    return OK;
}

/* SlidingModeLaw.evaluate: io as above. 0 on success, non-zero where Python raises (or might). */
EXPORT int controller_evaluate(const double *c, double *io)
{
    const double *theta_ref = io, *omega_ref = io + 4, *theta = io + 8, *omega = io + 12;
    const double *u_eq_hat = io + 16;
    double *u = io + OUT, *u_eq = u + 4, *sigma = u + 8, *lam = u + 12, *gam = u + 16;
    double *e = u + 20, *de = u + 24, *V = u + 28;
    double s[4], total, two;
    int i, code;
    for (i = 0; i < 4; i++) {
        e[i] = theta_ref[i] - theta[i];
        de[i] = omega_ref[i] - omega[i];
    }
    if (c[FUZZY] != 0.0) {                         /* FuzzyUnit.evaluate_joints */
        for (i = 0; i < 4; i++)
            if (!(isfinite(e[i]) && isfinite(de[i])))
                return NON_FINITE_INPUT;
        for (i = 0; i < 4; i++) {
            double ll[5], gl[5];
            if ((code = fire(c, e[i], de[i], ll, gl)) != OK)
                return code;
            if ((code = defuzzify(c + LAMBDA_SET, ll, lam + i)) != OK)
                return code;
            if ((code = defuzzify(c + GAMMA_SET, gl, gam + i)) != OK)
                return code;
        }
    } else {
        for (i = 0; i < 4; i++) {
            lam[i] = c[LAMBDA_SMC];
            gam[i] = c[GAMMA_SMC];
        }
    }
    for (i = 0; i < 4; i++) {
        sigma[i] = lam[i] * e[i] + de[i];          /* Eq. 17 */
        if (!(fabs(sigma[i]) <= SIGMA_LIMIT))      /* also NaN */
            return OUT_OF_RANGE;
    }
    for (i = 0; i < 4; i++)
        s[i] = gam[i] * sigma[i];                  /* diag(Gamma) sigma */
    for (i = 0; i < 4; i++)
        u[i] = u_eq[i] = u_eq_hat[i];
    for (i = 0; i < 4; i += 2) {                   /* Eq. 27, M_nom block by block (TwoLinkArm.inertia) */
        const double *K = c + (i == 0 ? ARM1 : ARM2);
        double k3c = K[2] * cos(theta[i + 1]);
        double m11 = K[0] + K[1] + 2.0 * k3c, m12 = K[1] + k3c, m22 = K[1];
        u[i] += m11 * s[i] + m12 * s[i + 1];
        u[i + 1] += m12 * s[i] + m22 * s[i + 1];
    }
    two = TWO;
    V[0] = 0.5 * (pow(sigma[0], two) + pow(sigma[1], two));   /* Eq. 18 per arm */
    V[1] = 0.5 * (pow(sigma[2], two) + pow(sigma[3], two));
    total = 0.0 + u[0] + u[1] + u[2] + u[3];
    if (total - total != 0.0)
        return OUT_OF_RANGE;
    if (!(fabs(total) <= TORQUE_LIMIT))
        return OUT_OF_RANGE;
    for (i = 0; i < 4; i++)
        if (!(fabs(u[i]) <= TORQUE_LIMIT))
            return OUT_OF_RANGE;
    return OK;
}

/* The sampled controller of controller/sampled.py for a caller that evaluates and steps it in C
 * (an FMU's native entry point, fmus/c/shim/shim_core.h): evaluate(model, t, in, out) is
 * SampledController.output_flat (in: theta_ref[4], omega_ref[4], theta[4], omega[4]; out: the
 * law's N_FLAT values, then Vdot[2]), advance(model, t, h, end, in, out) is advance_flat from
 * those values (h positive and finite), on the state in ControllerState.pack's order. */
enum { U_EQ_HAT = 0, PREVIOUS_V = 4, PREVIOUS_TIME = 6, HAS_PREVIOUS = 7, N_STATE = 8 };
enum { N_FLAT = N_IO - OUT, VDOT = N_FLAT, N_SAMPLED_OUT = N_FLAT + 2 };
typedef struct {
    const double *consts;
    double *state;
    double T_filter;
    double io[N_IO];
} Sampled;

EXPORT int sampled_evaluate(void *model, double t, const double *in, double *out)
{
    Sampled *s = model;
    const double *state = s->state;
    int code, i;
    for (i = 0; i < 16; i++)
        s->io[i] = in[i];
    for (i = 0; i < 4; i++)
        s->io[16 + i] = state[U_EQ_HAT + i];
    if ((code = controller_evaluate(s->consts, s->io)) != OK)
        return code;
    for (i = 0; i < N_FLAT; i++)
        out[i] = s->io[OUT + i];
    if (!state[HAS_PREVIOUS] || t <= state[PREVIOUS_TIME]) {
        out[VDOT] = out[VDOT + 1] = 0.0;
    } else {
        double dt = t - state[PREVIOUS_TIME];
        out[VDOT] = (out[28] - state[PREVIOUS_V]) / dt;
        out[VDOT + 1] = (out[29] - state[PREVIOUS_V + 1]) / dt;
    }
    return OK;
}

EXPORT int sampled_advance(void *model, double t, double h, double end, const double *in, double *out)
{
    Sampled *s = model;
    double *state = s->state;
    double decay = exp(-h / s->T_filter);          /* sliding_mode.filter_step */
    int i;
    (void)end;
    (void)in;
    for (i = 0; i < 4; i++)
        state[U_EQ_HAT + i] = out[i] + (state[U_EQ_HAT + i] - out[i]) * decay;
    state[PREVIOUS_V] = out[28];
    state[PREVIOUS_V + 1] = out[29];
    state[PREVIOUS_TIME] = t;
    state[HAS_PREVIOUS] = 1.0;
    return OK;
}

EXPORT int controller_n_state(void) { return N_STATE; }
EXPORT int controller_n_consts(void) { return N_CONSTS; }
EXPORT int controller_n_io(void) { return N_IO; }
