/* The plant's C model, the twin of plant/model.py's DualArmModel and of the DualArmPlant adapter's
 * step (fmus/plant_fmu.py): the model contract of fmus/c/standalone/model.h with the prefix
 * "plant", on one plain struct. plant_setup builds the constants from the parameter values as
 * plant/arm.py and plant/kinematics.py do, plant_evaluate is output_vector, plant_advance is step
 * (plant/segments.py's split, plant/noise.py's torque, the RK4 pieces of dynamics.c) followed by
 * output_vector at the FMU's time, the same floating point operations in the same order, so the
 * results are the Python path's bit for bit. Either fails exactly where the Python path raises,
 * changing nothing then but the failure's record, and plant_explain says what Python says.
 *
 * The pythonfmu FMU loads it with ctypes (plant/native.py): its entry point evaluates and steps it
 * (plant_shim_advance), and the Python path takes its RK4 pieces from it (plant_rk4_piece,
 * plant_forces). A standalone FMU's FMI layer calls the contract's functions. */
#include "native.h"

#include <math.h>

#include "../fmus/c/common/platform.h"
#include "explain.h"                    /* plant_explain, in a unit of its own */
#include "noise.h"

#define INDEX_TOLERANCE 1e-7            /* plant.noise.INDEX_TOLERANCE */
#define CHANGE_TIME_TOLERANCE 1e-9      /* plant.segments.CHANGE_TIME_TOLERANCE */
#define MAX_STEP_SUBSTEPS 1000000.0     /* plant.model.MAX_STEP_SUBSTEPS */

FMUS_MODEL_EXPORT size_t plant_size(void) { return sizeof(Plant); }
FMUS_MODEL_EXPORT unsigned plant_layout(void) { return PLANT_LAYOUT; }
FMUS_MODEL_EXPORT double *plant_state(void *model) { return ((Plant *)model)->state; }
FMUS_MODEL_EXPORT double *plant_consts(void *model) { return ((Plant *)model)->consts; }

/* ---------------------------------------------------------------- set-up */

/* TwoLinkArm.from_links of link a = index i, b = i + 1 into one arm's constants c. */
static int arm(const double *p, int i, double *c)
{
    double ka2, la2, kb2;
    const double *m = p + PLANT_P_M, *I = p + PLANT_P_I, *L = p + PLANT_P_L, *k = p + PLANT_P_K;
    if (dynamics_square(k[i], &ka2) || dynamics_square(L[i], &la2) || dynamics_square(k[i + 1], &kb2))
        return DYNAMICS_OVERFLOW;
    c[PLANT_ARM_K1] = m[i] * ka2 + m[i + 1] * la2 + I[i];
    c[PLANT_ARM_K2] = m[i + 1] * kb2 + I[i + 1];
    c[PLANT_ARM_K3] = m[i + 1] * L[i] * k[i + 1];
    c[PLANT_ARM_LA] = L[i];
    c[PLANT_ARM_LB] = L[i + 1];
    c[PLANT_ARM_BA] = p[PLANT_P_B + i];
    c[PLANT_ARM_BB] = p[PLANT_P_B + i + 1];
    return DYNAMICS_OK;
}

/* DualArmModel(params) and its initial_state (keep_state 0); the parameters are checked. */
FMUS_MODEL_EXPORT int plant_setup(void *model, const double *parameters, int keep_state)
{
    Plant *m = model;
    double consts[PLANT_C_SIZE];
    int i;
    if (arm(parameters, 0, consts + PLANT_C_ARM1) || arm(parameters, 2, consts + PLANT_C_ARM2))
        return DYNAMICS_OVERFLOW;
    consts[PLANT_C_MU] = parameters[PLANT_P_MU];
    consts[PLANT_C_G] = parameters[PLANT_P_G];
    consts[PLANT_C_BASE1_X] = 0.5 * parameters[PLANT_P_D2];      /* arm_bases */
    consts[PLANT_C_BASE2_X] = -0.5 * parameters[PLANT_P_D2];
    for (i = 0; i < PLANT_P_SIZE; i++)
        m->parameters[i] = parameters[i];
    for (i = 0; i < PLANT_C_SIZE; i++)
        m->consts[i] = consts[i];
    if (!keep_state) {
        for (i = 0; i < PLANT_S_SIZE; i++)
            m->state[i] = 0.0;
        for (i = 0; i < 4; i++) {
            m->state[PLANT_S_X + i] = parameters[PLANT_P_THETA_START + i];
            m->state[PLANT_S_X + 4 + i] = parameters[PLANT_P_OMEGA_START + i];
        }
        m->state[PLANT_S_LOAD_POSITION] = parameters[PLANT_P_LOAD_START_X];
        m->state[PLANT_S_LOAD_POSITION + 1] = parameters[PLANT_P_LOAD_START_Y];
    }
    return DYNAMICS_OK;
}

/* ---------------------------------------------------------------- the noise and the outputs */

static int noise_on(const Plant *m)
{
    return m->parameters[PLANT_P_NOISE_STD] > 0.0;
}

/* math.floor(x) as Python takes it: an infinity or a NaN raises. */
static int python_floor(double x, double *j)
{
    if (isnan(x))
        return DYNAMICS_NAN_INT;
    if (isinf(x))
        return DYNAMICS_INFINITE_INT;
    *j = floor(x);
    return DYNAMICS_OK;
}

/* NoiseTorque.row(j) */
static int noise_row(Plant *m, double j, double *td)
{
    if (!noise_on(m)) {
        td[0] = td[1] = td[2] = td[3] = 0.0;
        return DYNAMICS_OK;
    }
    if (j < 0.0) {
        m->failure.row = j;
        return PLANT_NEGATIVE_ROW;
    }
    plant_noise_row(m->parameters[PLANT_P_NOISE_SEED], m->parameters[PLANT_P_NOISE_STD], j, td);
    return DYNAMICS_OK;
}

/* NoiseTorque.at(t) */
static int noise_at(Plant *m, double t, double *td)
{
    double j = 0.0;
    int code;
    if (noise_on(m) && (code = python_floor(t / m->parameters[PLANT_P_NOISE_PERIOD] + INDEX_TOLERANCE, &j)))
        return code;
    return noise_row(m, j, td);
}

/* CPython's math.sin and math.cos call libm's one at a time; gcc would merge a sin and a cos of
 * the same argument into one sincos call, so they are called through pointers it cannot see
 * through (a volatile read). */
static double (*volatile SIN)(double) = sin;
static double (*volatile COS)(double) = cos;

static void tip_position(double base_x, const double *arm_c, double qa, double qb, double *tip)
{
    double qab = qa + qb, la = arm_c[PLANT_ARM_LA], lb = arm_c[PLANT_ARM_LB];
    tip[0] = base_x + la * COS(qa) + lb * COS(qab);
    tip[1] = la * SIN(qa) + lb * SIN(qab);
}

static double load_mass(const Plant *m, double t)
{
    const double *p = m->parameters;
    return t >= p[PLANT_P_LOAD_MASS_CHANGE_TIME] ? p[PLANT_P_LOAD_MASS_FINAL] : p[PLANT_P_LOAD_MASS_INITIAL];
}

/* output_vector at t of the state s into out */
static int outputs(Plant *m, double t, const double *s, double *out)
{
    const double *c = m->consts;
    int i, code;
    for (i = 0; i < 4; i++) {
        out[PLANT_O_THETA + i] = s[PLANT_S_X + i];
        out[PLANT_O_OMEGA + i] = s[PLANT_S_X + 4 + i];
        out[PLANT_O_F + i] = s[PLANT_S_F + i];
    }
    out[PLANT_O_LOAD_MASS] = load_mass(m, t);
    if ((code = noise_at(m, t, out + PLANT_O_TD)))
        return code;
    tip_position(c[PLANT_C_BASE1_X], c + PLANT_C_ARM1, s[PLANT_S_X], s[PLANT_S_X + 1], out + PLANT_O_TIP1_X);
    tip_position(c[PLANT_C_BASE2_X], c + PLANT_C_ARM2, s[PLANT_S_X + 2], s[PLANT_S_X + 3], out + PLANT_O_TIP2_X);
    if (s[PLANT_S_HELD] != 0.0) {
        double dx = out[PLANT_O_TIP1_X] - out[PLANT_O_TIP2_X] - m->parameters[PLANT_P_D1];
        double dy = out[PLANT_O_TIP1_Y] - out[PLANT_O_TIP2_Y];
        out[PLANT_O_LOAD_X] = 0.5 * (out[PLANT_O_TIP1_X] + out[PLANT_O_TIP2_X]);
        out[PLANT_O_LOAD_Y] = 0.5 * (out[PLANT_O_TIP1_Y] + out[PLANT_O_TIP2_Y]);
        out[PLANT_O_GRASP_ERROR] = sqrt(dx * dx + dy * dy);
    } else {
        out[PLANT_O_LOAD_X] = s[PLANT_S_LOAD_POSITION];
        out[PLANT_O_LOAD_Y] = s[PLANT_S_LOAD_POSITION + 1];
        out[PLANT_O_GRASP_ERROR] = 0.0;
    }
    return DYNAMICS_OK;
}

FMUS_MODEL_EXPORT int plant_evaluate(void *model, double t, const double *in, double *out)
{
    Plant *m = model;
    (void)in;
    return outputs(m, t, m->state, out);
}

/* ---------------------------------------------------------------- a step */

/* One piece [a, b] of a step (DualArmModel.piece_inputs, rk4_piece, the check after it) on the
 * state in m->io. */
static int piece(Plant *m, double a, double b, const double *in)
{
    double *io = m->io, td[4] = {0.0, 0.0, 0.0, 0.0}, mid = 0.5 * (a + b), j = 0.0;
    int i, code;
    if (noise_on(m) && ((code = python_floor(mid / m->parameters[PLANT_P_NOISE_PERIOD], &j))
                        || (code = noise_row(m, j, td))))
        return code;
    for (i = 0; i < 4; i++)
        io[PLANT_IO_TAU + i] = in[PLANT_IN_U + i] + td[i];
    io[PLANT_IO_MASS] = in[PLANT_IN_GRIP] != 0.0 ? load_mass(m, mid) : 0.0;
    io[PLANT_IO_A] = a;
    io[PLANT_IO_B] = b;
    io[PLANT_IO_MAX_SUBSTEP] = m->parameters[PLANT_P_MAX_SUBSTEP];
    if ((code = dynamics_rk4_piece(m->consts, io, &m->failure.dynamics)))
        return code;
    for (i = 0; i < 8; i++)
        if (!isfinite(io[PLANT_IO_X + i])) {
            m->failure.time = b;
            for (i = 0; i < 8; i++)
                m->failure.x[i] = io[PLANT_IO_X + i];
            return PLANT_NON_FINITE;
        }
    return DYNAMICS_OK;
}

/* DualArmModel.step from t over h into next, and output_vector at end into out. */
static int step(Plant *m, double t, double h, double end, const double *in, double *out, double *next)
{
    double *io = m->io, *s = m->state, stop = t + h, a = t, tol, change, substeps;
    const double *p = m->parameters;
    int grip = in[PLANT_IN_GRIP] != 0.0, change_pending, code, i;
    if (!(h > 0.0 && h < INFINITY))
        return PLANT_BAD_STEP;
    substeps = h / p[PLANT_P_MAX_SUBSTEP];
    if (noise_on(m) && h / p[PLANT_P_NOISE_PERIOD] > substeps)
        substeps = h / p[PLANT_P_NOISE_PERIOD];
    if (!(substeps <= MAX_STEP_SUBSTEPS)) {
        m->failure.substeps = substeps;
        return PLANT_LONG_STEP;
    }
    for (i = 0; i < 8; i++)
        io[PLANT_IO_X + i] = s[PLANT_S_X + i];
    io[PLANT_IO_HAS_GUESS] = 0.0;                        /* no guess at the start of a step */
    /* step_segments: the noise boundaries strictly inside, and the load change, in order (the
     * change after a boundary equal to it: Python's stable sort) */
    tol = CHANGE_TIME_TOLERANCE * (fabs(t) > 1.0 ? fabs(t) : 1.0);
    change = p[PLANT_P_LOAD_MASS_CHANGE_TIME];
    change_pending = t + tol < change && change < stop - tol;
    if (noise_on(m)) {
        double period = p[PLANT_P_NOISE_PERIOD], noise_tol = INDEX_TOLERANCE * period, first, k, b;
        if ((code = python_floor(t / period + INDEX_TOLERANCE, &first)))
            return code;
        /* j = first + k as Python's int, b = float(j) * P: the double sum is that int rounded */
        for (k = 1.0, b = (first + k) * period; b < stop - noise_tol; k += 1.0, b = (first + k) * period) {
            if (!(b > t + noise_tol))
                continue;
            if (change_pending && change < b) {
                if ((code = piece(m, a, change, in)))
                    return code;
                a = change;
                change_pending = 0;
            }
            if ((code = piece(m, a, b, in)))
                return code;
            a = b;
        }
    }
    if (change_pending) {
        if ((code = piece(m, a, change, in)))
            return code;
        a = change;
    }
    if ((code = piece(m, a, stop, in)))
        return code;
    for (i = 0; i < 8; i++)
        next[PLANT_S_X + i] = io[PLANT_IO_X + i];
    if (s[PLANT_S_HELD] != 0.0 && !grip) {               /* released: where the grasp left it */
        double tip1[2], tip2[2], td[4];
        const double *c = m->consts;
        if ((code = noise_at(m, t, td)))                 /* (Python takes the outputs at t) */
            return code;
        tip_position(c[PLANT_C_BASE1_X], c + PLANT_C_ARM1, s[PLANT_S_X], s[PLANT_S_X + 1], tip1);
        tip_position(c[PLANT_C_BASE2_X], c + PLANT_C_ARM2, s[PLANT_S_X + 2], s[PLANT_S_X + 3], tip2);
        next[PLANT_S_LOAD_POSITION] = 0.5 * (tip1[0] + tip2[0]);
        next[PLANT_S_LOAD_POSITION + 1] = 0.5 * (tip1[1] + tip2[1]);
    } else {
        next[PLANT_S_LOAD_POSITION] = s[PLANT_S_LOAD_POSITION];
        next[PLANT_S_LOAD_POSITION + 1] = s[PLANT_S_LOAD_POSITION + 1];
    }
    if ((code = dynamics_forces(m->consts, io, &m->failure.dynamics)))   /* with the last piece's torque */
        return code;
    for (i = 0; i < 4; i++)
        next[PLANT_S_F + i] = io[PLANT_IO_F + i];
    next[PLANT_S_HELD] = grip;
    return outputs(m, end, next, out);
}

/* The step from t over h (in: u[4], grip as 0.0 or 1.0) that leaves output_vector at end (the
 * FMU's time after the step, not always t + h) in out; the new state is kept where it succeeds. */
FMUS_MODEL_EXPORT int plant_advance(void *model, double t, double h, double end, const double *in, double *out)
{
    Plant *m = model;
    double next[PLANT_S_SIZE];
    int code = step(m, t, h, end, in, out, next), i;
    if (!code)
        for (i = 0; i < PLANT_S_SIZE; i++)
            m->state[i] = next[i];
    return code;
}

/* plant_advance for the pythonfmu shim, which takes a step only where Python would not fail: it
 * refuses a non-finite output (the slave's check after the step) and keeps the state then, and
 * Python takes that step again and reports it. */
FMUS_MODEL_EXPORT int plant_shim_advance(void *model, double t, double h, double end, const double *in, double *out)
{
    Plant *m = model;
    double next[PLANT_S_SIZE];
    int code = step(m, t, h, end, in, out, next), i;
    if (code)
        return code;
    for (i = 0; i < PLANT_O_SIZE; i++)
        if (!isfinite(out[i]))
            return PLANT_NON_FINITE_OUTPUT;
    for (i = 0; i < PLANT_S_SIZE; i++)
        m->state[i] = next[i];
    return 0;
}

/* ---------------------------------------------------------------- the Python path's pieces */

/* An RK4 piece on io (PLANT_IO_*), then the forces at its end where they can be computed. */
FMUS_MODEL_EXPORT int plant_rk4_piece(void *model, double *io)
{
    Plant *m = model;
    int code = dynamics_rk4_piece(m->consts, io, &m->failure.dynamics);
    if (!code)
        io[PLANT_IO_HAS_F] = dynamics_forces(m->consts, io, &m->failure.dynamics) == DYNAMICS_OK;
    return code;
}

FMUS_MODEL_EXPORT int plant_forces(void *model, double *io)
{
    Plant *m = model;
    return dynamics_forces(m->consts, io, &m->failure.dynamics);
}
