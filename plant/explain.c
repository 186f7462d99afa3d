/* What the plant's Python raises where its C model fails (plant_explain, native.h): the type and
 * the message of plant/dynamics.py, plant/model.py, plant/noise.py and the DualArmPlant adapter
 * (fmus/plant_fmu.py, which words a non-finite state with the step's inputs), values written as
 * Python's f-strings write them (message.c), and the FMI status: discard for ForceSolveError,
 * the adapter's discard_on, else error. */
#include "explain.h"

#include "../fmus/c/common/status.h"
#include "message.h"
#include "native.h"

FMUS_MODEL_EXPORT void plant_explain(const void *model, int code, double t, double h, const double *in, int *status,
                                     char *text, size_t size)
{
    const Plant *m = model;
    const DynamicsFailure *d = &m->failure.dynamics;
    const double *p = m->parameters;
    Message s;
    message_start(&s, text, size);
    *status = code == DYNAMICS_FORCE_SOLVE ? FMUS_DISCARD : FMUS_ERROR;   /* the adapter's discard_on */
    switch (code) {
    case DYNAMICS_FORCE_SOLVE:
        message_str(&s, "ForceSolveError: implicit interaction-force solve did not converge in 30 Newton iterations "
                        "(load mass ");
        message_float(&s, d->mass);
        message_str(&s, " kg, last load acceleration (");
        message_float(&s, d->ax);
        message_str(&s, ", ");
        message_float(&s, d->ay);
        message_str(&s, ") m/s^2, theta=");
        message_tuple(&s, d->theta, 4);
        message_str(&s, ", omega=");
        message_tuple(&s, d->omega, 4);
        message_str(&s, ")");
        break;
    case DYNAMICS_MATH_DOMAIN:
        message_str(&s, "ValueError: math domain error");
        break;
    case DYNAMICS_OVERFLOW:
        message_str(&s, "OverflowError: (34, 'Numerical result out of range')");
        break;
    case DYNAMICS_INFINITE_INT:
        message_str(&s, "OverflowError: cannot convert float infinity to integer");
        break;
    case DYNAMICS_NAN_INT:
        message_str(&s, "ValueError: cannot convert float NaN to integer");
        break;
    case PLANT_NON_FINITE:
        message_str(&s, "NonFiniteStateError: the state (theta[1..4], omega[1..4]) became non-finite over the step "
                        "from t=");
        message_float(&s, t);
        message_str(&s, " to t=");
        message_float(&s, t + h);
        message_str(&s, " with u[1..4] = ");
        message_tuple(&s, in + PLANT_IN_U, 4);
        message_str(&s, ", grip = ");
        message_bool(&s, in[PLANT_IN_GRIP] != 0.0);
        message_str(&s, ": plant state became non-finite at t=");
        message_float(&s, m->failure.time);
        message_str(&s, ": x=");
        message_tuple(&s, m->failure.x, 8);
        message_str(&s, " (inputs u=");
        message_tuple(&s, in + PLANT_IN_U, 4);
        message_str(&s, ")");
        break;
    case PLANT_NEGATIVE_ROW:
        message_str(&s, "ValueError: noise interval index must be non-negative, got ");
        message_int(&s, m->failure.row);
        message_str(&s, " (time before 0?)");
        break;
    case PLANT_BAD_STEP:
        message_str(&s, "ValueError: step size must be positive and finite, got ");
        message_float(&s, h);
        message_str(&s, " at t=");
        message_float(&s, t);
        break;
    case PLANT_LONG_STEP:
        message_str(&s, "ValueError: a step of ");
        message_float(&s, h);
        message_str(&s, " s would take ");
        message_float(&s, m->failure.substeps);
        message_str(&s, " RK4 substeps (of at most max_substep = ");
        message_float(&s, p[PLANT_P_MAX_SUBSTEP]);
        message_str(&s, " s, and at least one per noise interval of noise_period = ");
        message_float(&s, p[PLANT_P_NOISE_PERIOD]);
        message_str(&s, " s while noise_std > 0), more than the 1000000 a step may take: take shorter communication "
                        "steps");
        break;
    default:
        message_str(&s, "RuntimeError: the compiled plant failed with code ");
        message_int(&s, code);
        break;
    }
}
