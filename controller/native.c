/* The controller's C model, the twin of controller/sampled.py's SampledController with the law of
 * controller/sliding_mode.py (SlidingModeLaw._evaluate_python) and the fuzzy unit's fast path of
 * controller/fuzzy/unit.py (_fuzzify, _fire, _defuzzify): the model contract of
 * fmus/c/standalone/model.h with the prefix "controller", on one plain struct. The same floating
 * point operations in the same order, so the results are the Python path's bit for bit; it fails
 * exactly where the Python path raises, and controller_explain says what Python says.
 *
 * controller_setup builds the nominal arms (plant/arm.py's TwoLinkArm.from_links), the fuzzy
 * output sets (_OutputSet, with Python's x ** 2) and Table 1's consequents (native_layout.h) from
 * the parameter values; keep_state 1 rebuilds them for a tunable parameter's change and keeps the
 * filter state. controller_evaluate is output_flat (the law's values, then Vdot),
 * controller_advance is advance_flat. The pythonfmu FMU loads it with ctypes (controller/native.py):
 * its entry point evaluates and steps it, and the Python law takes its values from controller_law. */
#include <math.h>
#include <stddef.h>

#include "../fmus/c/common/platform.h"
#include "../fmus/c/common/pytext.h"
#include "../fmus/c/common/status.h"
#include "native_layout.h"

/* What Python raises */
enum {
    CONTROLLER_OK = 0,
    CONTROLLER_E_NOT_FINITE = 1,        /* ValueError: e[k] must be finite (FuzzyUnit.evaluate_joints) */
    CONTROLLER_DE_NOT_FINITE = 2,       /* ValueError: de[k] must be finite */
    CONTROLLER_EMPTY_SET = 3,           /* EmptyOutputSetError */
    CONTROLLER_MATH_DOMAIN = 4,         /* ValueError: math domain error (math.cos of an infinity) */
    CONTROLLER_OVERFLOW = 5,            /* OverflowError: x ** 2 */
    CONTROLLER_NON_FINITE_U = 6,        /* ValueError: non-finite control torque */
    CONTROLLER_BAD_STEP = 7             /* ValueError: step size must be positive and finite */
};

typedef struct {
    double parameters[CONTROLLER_P_SIZE];
    double consts[CONTROLLER_C_SIZE];
    double state[CONTROLLER_S_SIZE];
    double io[CONTROLLER_LAW_SIZE];     /* the law's inputs and values */
    struct {                            /* what the last failure was, for controller_explain */
        int joint;
        double value, levels[5];
    } failure;
} Controller;

FMUS_MODEL_EXPORT size_t controller_size(void) { return sizeof(Controller); }
FMUS_MODEL_EXPORT unsigned controller_layout(void) { return CONTROLLER_LAYOUT; }
FMUS_MODEL_EXPORT double *controller_state(void *model) { return ((Controller *)model)->state; }
FMUS_MODEL_EXPORT double *controller_consts(void *model) { return ((Controller *)model)->consts; }

/* Python's x ** 2 is libm's pow(x, 2.0), which differs from x * x in the last bit for about
 * one x in a thousand; the compiler folds pow(x, 2.0) into x * x, so the exponent is hidden
 * from it (a volatile read). A finite x whose square is an infinity raises OverflowError. */
static volatile double TWO = 2.0;

static int square(double x, double *x2)
{
    *x2 = pow(x, TWO);
    return isinf(*x2) && isfinite(x) ? CONTROLLER_OVERFLOW : CONTROLLER_OK;
}

/* ---------------------------------------------------------------- set-up */

/* TwoLinkArm.from_links of nominal links i, i + 1: K1, K2, K3 */
static int arm(const double *p, int i, double *c)
{
    const double *m = p + CONTROLLER_P_M_NOM, *I = p + CONTROLLER_P_I_NOM, *L = p + CONTROLLER_P_L_NOM;
    const double *k = p + CONTROLLER_P_K_NOM;
    double ka2, la2, kb2;
    if (square(k[i], &ka2) || square(L[i], &la2) || square(k[i + 1], &kb2))
        return CONTROLLER_OVERFLOW;
    c[CONTROLLER_ARM_K1] = m[i] * ka2 + m[i + 1] * la2 + I[i];
    c[CONTROLLER_ARM_K2] = m[i + 1] * kb2 + I[i + 1];
    c[CONTROLLER_ARM_K3] = m[i + 1] * L[i] * k[i + 1];
    return CONTROLLER_OK;
}

/* _OutputSet of five centres (output_membership_functions: feet at the neighbouring centres, the
 * outer ones mirrored) */
static int output_set(const double *centers, double *s)
{
    double feet[7];
    int k;
    feet[0] = centers[0] - (centers[1] - centers[0]);
    for (k = 0; k < 5; k++)
        feet[k + 1] = centers[k];
    feet[6] = centers[4] + (centers[4] - centers[3]);
    for (k = 0; k < 5; k++) {
        double a = feet[k], b = feet[k + 1], c = feet[k + 2];
        s[CONTROLLER_SET_WIDTH + k] = c - a;
        s[CONTROLLER_SET_P + k] = (b - a) * a + (c - b) * b;
        if (square(b - a, s + CONTROLLER_SET_HL2 + k) || square(c - b, s + CONTROLLER_SET_HR2 + k))
            return CONTROLLER_OVERFLOW;
    }
    for (k = 0; k < 4; k++) {
        s[CONTROLLER_SET_GAP + k] = centers[k + 1] - centers[k];
        s[CONTROLLER_SET_GAP_MID + k] = 0.5 * (centers[k] + centers[k + 1]);
    }
    return CONTROLLER_OK;
}

/* SlidingModeLaw(params) (and ControllerState() with keep_state 0); the parameters are checked. */
FMUS_MODEL_EXPORT int controller_setup(void *model, const double *parameters, int keep_state)
{
    Controller *m = model;
    double c[CONTROLLER_C_SIZE];
    int i;
    for (i = 0; i < CONTROLLER_C_SIZE; i++)
        c[i] = 0.0;
    if (arm(parameters, 0, c + CONTROLLER_C_ARM1) || arm(parameters, 2, c + CONTROLLER_C_ARM2))
        return CONTROLLER_OVERFLOW;
    if (parameters[CONTROLLER_P_FUZZY] != 0.0) {          /* FuzzyUnit(params.fuzzy_parameters()) */
        for (i = 0; i < 25; i++) {
            c[CONTROLLER_C_LAMBDA_RULE + i] = CONTROLLER_LAMBDA_RULE[i];
            c[CONTROLLER_C_GAMMA_RULE + i] = CONTROLLER_GAMMA_RULE[i];
        }
        if (output_set(parameters + CONTROLLER_P_LAMBDA_CENTERS, c + CONTROLLER_C_LAMBDA_SET)
            || output_set(parameters + CONTROLLER_P_GAMMA_CENTERS, c + CONTROLLER_C_GAMMA_SET))
            return CONTROLLER_OVERFLOW;
    }
    for (i = 0; i < CONTROLLER_P_SIZE; i++)
        m->parameters[i] = parameters[i];
    for (i = 0; i < CONTROLLER_C_SIZE; i++)
        m->consts[i] = c[i];
    if (!keep_state)
        for (i = 0; i < CONTROLLER_S_SIZE; i++)
            m->state[i] = 0.0;
    return CONTROLLER_OK;
}

/* ---------------------------------------------------------------- the fuzzy unit */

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

/* FuzzyUnit._fire: the clip levels of the five terms of each output (the (up to) four rules with
 * non-zero antecedents, (ie|ie+1) x (jd|jd+1)). */
static void fire(const Controller *m, double e, double de, double *lam, double *gam)
{
    const double *c = m->consts;
    double a0, a1, b0, b1, w[4];
    int ie = fuzzify(m->parameters[CONTROLLER_P_SF_E] * e, &a0, &a1);
    int jd = fuzzify(m->parameters[CONTROLLER_P_SF_DE] * de, &b0, &b1);
    int base = 5 * ie + jd, r[4], n, k;
    for (k = 0; k < 5; k++)
        lam[k] = gam[k] = 0.0;
    r[0] = base;     w[0] = a0 < b0 ? a0 : b0;
    r[1] = base + 1; w[1] = a0 < b1 ? a0 : b1;
    r[2] = base + 5; w[2] = a1 < b0 ? a1 : b0;
    r[3] = base + 6; w[3] = a1 < b1 ? a1 : b1;
    for (n = 0; n < 4; n++) {
        if (w[n] > 0.0) {
            k = (int)c[CONTROLLER_C_LAMBDA_RULE + r[n]];
            if (w[n] > lam[k])
                lam[k] = w[n];
            k = (int)c[CONTROLLER_C_GAMMA_RULE + r[n]];
            if (w[n] > gam[k])
                gam[k] = w[n];
        }
    }
}

/* FuzzyUnit._defuzzify: the exact centroid of the clipped-and-joined output set. */
static int defuzzify(Controller *m, const double *s, const double *levels, double *out)
{
    double area = 0.0, moment = 0.0, prev = 0.0;
    int k;
    for (k = 0; k < 5; k++) {
        double w = levels[k];
        if (w > 0.0) {
            double w2 = w * w;
            double q = w - 0.5 * w2;
            double w3 = w2 * w / 6.0;
            area += s[CONTROLLER_SET_WIDTH + k] * q;
            moment += q * s[CONTROLLER_SET_P + k] + s[CONTROLLER_SET_HL2 + k] * (0.5 * w - w3)
                      + s[CONTROLLER_SET_HR2 + k] * (0.5 * w - 0.5 * w2 + w3);
            if (prev > 0.0) {
                double mm = w < prev ? w : prev, ov;
                if (mm > 0.5)
                    mm = 0.5;
                ov = s[CONTROLLER_SET_GAP + k - 1] * (mm - mm * mm);
                area -= ov;
                moment -= ov * s[CONTROLLER_SET_GAP_MID + k - 1];
            }
        }
        prev = w;
    }
    if (!(area > 0.0)) {
        for (k = 0; k < 5; k++)
            m->failure.levels[k] = levels[k];
        return CONTROLLER_EMPTY_SET;
    }
    *out = moment / area;
    return CONTROLLER_OK;
}

/* ---------------------------------------------------------------- the law */

/* CPython's math.cos calls libm's; here through a pointer gcc cannot see through, as the
 * plant's. */
static double (*volatile COS)(double) = cos;

/* SlidingModeLaw._evaluate_python on io (CONTROLLER_LAW_*): the law's values from the inputs. */
FMUS_MODEL_EXPORT int controller_law(void *model, double *io)
{
    Controller *m = model;
    const double *p = m->parameters;
    const double *theta_ref = io + CONTROLLER_LAW_THETA_REF, *omega_ref = io + CONTROLLER_LAW_OMEGA_REF;
    const double *theta = io + CONTROLLER_LAW_THETA, *omega = io + CONTROLLER_LAW_OMEGA;
    const double *u_eq_hat = io + CONTROLLER_LAW_U_EQ_HAT;
    double *u = io + CONTROLLER_LAW_U, *u_eq = io + CONTROLLER_LAW_U_EQ, *sigma = io + CONTROLLER_LAW_SIGMA;
    double *lam = io + CONTROLLER_LAW_LAMBDA, *gam = io + CONTROLLER_LAW_GAMMA, *e = io + CONTROLLER_LAW_E;
    double *de = io + CONTROLLER_LAW_DE, *V = io + CONTROLLER_LAW_V;
    double s[4], sq[4];
    int i, code;
    for (i = 0; i < 4; i++) {
        e[i] = theta_ref[i] - theta[i];
        de[i] = omega_ref[i] - omega[i];
    }
    if (p[CONTROLLER_P_FUZZY] != 0.0) {                   /* FuzzyUnit.evaluate_joints */
        for (i = 0; i < 4; i++) {
            int bad = !isfinite(e[i]) ? CONTROLLER_E_NOT_FINITE : !isfinite(de[i]) ? CONTROLLER_DE_NOT_FINITE : 0;
            if (bad) {
                m->failure.joint = i;
                m->failure.value = bad == CONTROLLER_E_NOT_FINITE ? e[i] : de[i];
                return bad;
            }
        }
        for (i = 0; i < 4; i++) {
            double ll[5], gl[5];
            fire(m, e[i], de[i], ll, gl);
            if ((code = defuzzify(m, m->consts + CONTROLLER_C_LAMBDA_SET, ll, lam + i))
                || (code = defuzzify(m, m->consts + CONTROLLER_C_GAMMA_SET, gl, gam + i)))
                return code;
        }
    } else {
        for (i = 0; i < 4; i++) {
            lam[i] = p[CONTROLLER_P_LAMBDA_SMC];
            gam[i] = p[CONTROLLER_P_GAMMA_SMC];
        }
    }
    for (i = 0; i < 4; i++)
        sigma[i] = lam[i] * e[i] + de[i];                 /* Eq. 17 */
    for (i = 0; i < 4; i++)
        s[i] = gam[i] * sigma[i];                         /* diag(Gamma) sigma */
    for (i = 0; i < 4; i++)
        u[i] = u_eq[i] = u_eq_hat[i];
    for (i = 0; i < 4; i += 2) {                          /* Eq. 27, M_nom block by block (TwoLinkArm.inertia) */
        const double *K = m->consts + (i == 0 ? CONTROLLER_C_ARM1 : CONTROLLER_C_ARM2);
        double k3c, m11, m12, m22;
        if (isinf(theta[i + 1]))                          /* math.cos raises on an infinity */
            return CONTROLLER_MATH_DOMAIN;
        k3c = K[CONTROLLER_ARM_K3] * COS(theta[i + 1]);
        m11 = K[CONTROLLER_ARM_K1] + K[CONTROLLER_ARM_K2] + 2.0 * k3c;
        m12 = K[CONTROLLER_ARM_K2] + k3c;
        m22 = K[CONTROLLER_ARM_K2];
        u[i] += m11 * s[i] + m12 * s[i + 1];
        u[i + 1] += m12 * s[i] + m22 * s[i + 1];
    }
    for (i = 0; i < 4; i++)                               /* Eq. 18 per arm */
        if (square(sigma[i], sq + i))
            return CONTROLLER_OVERFLOW;
    V[0] = 0.5 * (sq[0] + sq[1]);
    V[1] = 0.5 * (sq[2] + sq[3]);
    for (i = 0; i < 4; i++)
        if (!isfinite(u[i]))
            return CONTROLLER_NON_FINITE_U;
    return CONTROLLER_OK;
}

/* ---------------------------------------------------------------- the sampled controller */

/* SampledController.output_flat at t: the law's values (in: theta_ref[4], omega_ref[4], theta[4],
 * omega[4]; the filter state from the struct), then Vdot. */
FMUS_MODEL_EXPORT int controller_evaluate(void *model, double t, const double *in, double *out)
{
    Controller *m = model;
    const double *state = m->state;
    int code, i;
    for (i = 0; i < CONTROLLER_IN_SIZE; i++)
        m->io[i] = in[i];
    for (i = 0; i < 4; i++)
        m->io[CONTROLLER_LAW_U_EQ_HAT + i] = state[CONTROLLER_S_U_EQ_HAT + i];
    if ((code = controller_law(m, m->io)))
        return code;
    for (i = 0; i < CONTROLLER_O_VDOT; i++)
        out[i] = m->io[CONTROLLER_LAW_U + i];
    if (!state[CONTROLLER_S_HAS_PREVIOUS] || t <= state[CONTROLLER_S_PREVIOUS_TIME]) {
        out[CONTROLLER_O_VDOT] = out[CONTROLLER_O_VDOT + 1] = 0.0;
    } else {
        double dt = t - state[CONTROLLER_S_PREVIOUS_TIME];
        out[CONTROLLER_O_VDOT] = (out[CONTROLLER_O_V] - state[CONTROLLER_S_PREVIOUS_V]) / dt;
        out[CONTROLLER_O_VDOT + 1] = (out[CONTROLLER_O_V + 1] - state[CONTROLLER_S_PREVIOUS_V + 1]) / dt;
    }
    return CONTROLLER_OK;
}

/* SampledController.advance_flat from the values at t in out (controller_evaluate's): the filter
 * moved over [t, t + h] with u held (Eq. 26, sliding_mode.filter_step), V and t remembered. */
FMUS_MODEL_EXPORT int controller_advance(void *model, double t, double h, double end, const double *in, double *out)
{
    Controller *m = model;
    double *state = m->state, decay;
    int i;
    (void)end;
    (void)in;
    if (!(h > 0.0 && h < INFINITY))
        return CONTROLLER_BAD_STEP;
    decay = exp(-h / m->parameters[CONTROLLER_P_T_FILTER]);
    for (i = 0; i < 4; i++)
        state[CONTROLLER_S_U_EQ_HAT + i] = out[CONTROLLER_O_U + i]
                                           + (state[CONTROLLER_S_U_EQ_HAT + i] - out[CONTROLLER_O_U + i]) * decay;
    state[CONTROLLER_S_PREVIOUS_V] = out[CONTROLLER_O_V];
    state[CONTROLLER_S_PREVIOUS_V + 1] = out[CONTROLLER_O_V + 1];
    state[CONTROLLER_S_PREVIOUS_TIME] = t;
    state[CONTROLLER_S_HAS_PREVIOUS] = 1.0;
    return CONTROLLER_OK;
}

/* ---------------------------------------------------------------- what Python says */

FMUS_MODEL_EXPORT void controller_explain(const void *model, int code, double t, double h, const double *in,
                                          int *status, char *text, size_t size)
{
    const Controller *m = model;
    const double *io = m->io;
    FmusText s;
    fmus_text_init(&s, text, size);
    *status = FMUS_ERROR;
    switch (code) {
    case CONTROLLER_E_NOT_FINITE:
    case CONTROLLER_DE_NOT_FINITE:
        fmus_text_put(&s, code == CONTROLLER_E_NOT_FINITE ? "ValueError: e[" : "ValueError: de[");
        fmus_text_int(&s, m->failure.joint);
        fmus_text_put(&s, "] must be finite, got ");
        fmus_text_float(&s, m->failure.value);
        break;
    case CONTROLLER_EMPTY_SET:
        fmus_text_put(&s, "EmptyOutputSetError: aggregated output set has zero area (levels ");
        fmus_text_list(&s, m->failure.levels, 5);
        fmus_text_put(&s, ")");
        break;
    case CONTROLLER_MATH_DOMAIN:
        fmus_text_put(&s, "ValueError: math domain error");
        break;
    case CONTROLLER_OVERFLOW:
        fmus_text_put(&s, "OverflowError: (34, 'Numerical result out of range')");
        break;
    case CONTROLLER_NON_FINITE_U:
        fmus_text_put(&s, "ValueError: non-finite control torque u=");
        fmus_text_tuple(&s, io + CONTROLLER_LAW_U, 4);
        fmus_text_put(&s, " from theta_ref=");
        fmus_text_tuple(&s, io + CONTROLLER_LAW_THETA_REF, 4);
        fmus_text_put(&s, ", omega_ref=");
        fmus_text_tuple(&s, io + CONTROLLER_LAW_OMEGA_REF, 4);
        fmus_text_put(&s, ", theta=");
        fmus_text_tuple(&s, io + CONTROLLER_LAW_THETA, 4);
        fmus_text_put(&s, ", omega=");
        fmus_text_tuple(&s, io + CONTROLLER_LAW_OMEGA, 4);
        fmus_text_put(&s, ", u_eq_hat=");
        fmus_text_tuple(&s, io + CONTROLLER_LAW_U_EQ_HAT, 4);
        break;
    case CONTROLLER_BAD_STEP:
        fmus_text_put(&s, "ValueError: step size must be positive and finite, got ");
        fmus_text_float(&s, h);
        fmus_text_put(&s, " at t=");
        fmus_text_float(&s, t);
        break;
    default:
        fmus_text_put(&s, "RuntimeError: the compiled controller failed with code ");
        fmus_text_int(&s, code);
        break;
    }
    (void)in;
}
