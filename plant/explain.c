/* What the plant's Python raises where its C model fails (plant_explain, native.h): the type and
 * the message of plant/dynamics.py, plant/model.py, plant/noise.py and the DualArmPlant adapter
 * (fmus/plant_fmu.py, which words a non-finite state with the step's inputs), values written as
 * Python's f-strings write them (fmus/c/common/pytext.c), and the FMI status: discard for
 * ForceSolveError, the adapter's discard_on, else error. */
#include "explain.h"

#include "../fmus/c/common/pytext.h"
#include "../fmus/c/common/status.h"
#include "native.h"

FMUS_MODEL_EXPORT void plant_explain(const void *model, int code, double t, double h, const double *in, int *status,
                                     char *text, size_t size)
{
    const Plant *m = model;
    const DynamicsFailure *d = &m->failure.dynamics;
    const double *p = m->parameters;
    FmusText s;
    fmus_text_init(&s, text, size);
    *status = code == DYNAMICS_FORCE_SOLVE ? FMUS_DISCARD : FMUS_ERROR;   /* the adapter's discard_on */
    switch (code) {
    case DYNAMICS_FORCE_SOLVE:
        fmus_text_put(&s, "ForceSolveError: implicit interaction-force solve did not converge in 30 Newton iterations "
                          "(load mass ");
        fmus_text_float(&s, d->mass);
        fmus_text_put(&s, " kg, last load acceleration (");
        fmus_text_float(&s, d->ax);
        fmus_text_put(&s, ", ");
        fmus_text_float(&s, d->ay);
        fmus_text_put(&s, ") m/s^2, theta=");
        fmus_text_tuple(&s, d->theta, 4);
        fmus_text_put(&s, ", omega=");
        fmus_text_tuple(&s, d->omega, 4);
        fmus_text_put(&s, ")");
        break;
    case DYNAMICS_MATH_DOMAIN:
        fmus_text_put(&s, "ValueError: math domain error");
        break;
    case DYNAMICS_OVERFLOW:
        fmus_text_put(&s, "OverflowError: (34, 'Numerical result out of range')");
        break;
    case DYNAMICS_INFINITE_INT:
        fmus_text_put(&s, "OverflowError: cannot convert float infinity to integer");
        break;
    case DYNAMICS_NAN_INT:
        fmus_text_put(&s, "ValueError: cannot convert float NaN to integer");
        break;
    case PLANT_NON_FINITE:
        fmus_text_put(&s, "NonFiniteStateError: the state (theta[1..4], omega[1..4]) became non-finite over the step "
                          "from t=");
        fmus_text_float(&s, t);
        fmus_text_put(&s, " to t=");
        fmus_text_float(&s, t + h);
        fmus_text_put(&s, " with u[1..4] = ");
        fmus_text_tuple(&s, in + PLANT_IN_U, 4);
        fmus_text_put(&s, ", grip = ");
        fmus_text_bool(&s, in[PLANT_IN_GRIP] != 0.0);
        fmus_text_put(&s, ": plant state became non-finite at t=");
        fmus_text_float(&s, m->failure.time);
        fmus_text_put(&s, ": x=");
        fmus_text_tuple(&s, m->failure.x, 8);
        fmus_text_put(&s, " (inputs u=");
        fmus_text_tuple(&s, in + PLANT_IN_U, 4);
        fmus_text_put(&s, ")");
        break;
    case PLANT_NEGATIVE_ROW:
        fmus_text_put(&s, "ValueError: noise interval index must be non-negative, got ");
        fmus_text_int(&s, m->failure.row);
        fmus_text_put(&s, " (time before 0?)");
        break;
    case PLANT_BAD_STEP:
        fmus_text_put(&s, "ValueError: step size must be positive and finite, got ");
        fmus_text_float(&s, h);
        fmus_text_put(&s, " at t=");
        fmus_text_float(&s, t);
        break;
    case PLANT_LONG_STEP:
        fmus_text_put(&s, "ValueError: a step of ");
        fmus_text_float(&s, h);
        fmus_text_put(&s, " s would take ");
        fmus_text_float(&s, m->failure.substeps);
        fmus_text_put(&s, " RK4 substeps (of at most max_substep = ");
        fmus_text_float(&s, p[PLANT_P_MAX_SUBSTEP]);
        fmus_text_put(&s, " s, and at least one per noise interval of noise_period = ");
        fmus_text_float(&s, p[PLANT_P_NOISE_PERIOD]);
        fmus_text_put(&s, " s while noise_std > 0), more than the 1000000 a step may take: take shorter communication "
                        "steps");
        break;
    default:
        fmus_text_put(&s, "RuntimeError: the compiled plant failed with code ");
        fmus_text_int(&s, code);
        break;
    }
}
