/* lagmodel: the standalone runtime's test model, a first-order lag on the contract of
 * fmus/c/standalone/model.h (the real models' contract), with every case the layer must
 * handle: tunable gains and offsets (a set-up with the state kept), a discarded step, an error in
 * a step and in an evaluation, a set-up that fails beyond the parameter rules.
 *
 *   x(t + h) = v + (x(t) - v) exp(-k h),  v = u + u_bias while enabled, else 0
 *   y[i] = gain[i] u + offset[i],  enabled = enable
 *
 * Its Python twin (lag.py) steps this C through ctypes, as the project's adapters step theirs. */
#include "../../../../fmus/c/standalone/model.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#include "../../../../fmus/c/common/pyrepr.h"

/* The parameters in the order of their value references (lag.py's LagParameters) */
enum { K, X_START, GAIN, OFFSET = GAIN + 2, LIMIT = OFFSET + 2, X_MAX = LIMIT + 2, BREAKPOINTS = X_MAX + 1,
       DELAY = BREAKPOINTS + 3, NOISE, SEED, N_PARAMETERS };
enum { U, ENABLE, U_BIAS };                 /* the inputs */
enum { OUT_X, OUT_Y1, OUT_Y2, OUT_ENABLED };  /* the values */
/* The failures, their codes */
enum { DIVERGED = 1, NOT_FINITE, INPUT_WHILE_DISABLED, DELAY_TOO_LONG };
#define MAX_DELAY 5

typedef struct {
    double p[N_PARAMETERS];
    double x;                               /* the state */
    double failed_x;                        /* scratch: the value that failed a step */
} Lag;

FMUS_MODEL_EXPORT size_t lag_size(void)
{
    return sizeof(Lag);
}

FMUS_MODEL_EXPORT int lag_setup(void *model, const double *parameters, int keep_state)
{
    Lag *lag = model;
    if (parameters[DELAY] > MAX_DELAY) {
        lag->failed_x = parameters[DELAY];
        return DELAY_TOO_LONG;
    }
    memcpy(lag->p, parameters, sizeof lag->p);
    if (!keep_state)
        lag->x = parameters[X_START];
    return 0;
}

/* The values for the state x at time t. */
static int values(const Lag *lag, double x, const double *in, double *out)
{
    if (in[ENABLE] == 0.0 && in[U] != 0.0)
        return INPUT_WHILE_DISABLED;
    out[OUT_X] = x;
    out[OUT_Y1] = lag->p[GAIN] * in[U] + lag->p[OFFSET];
    out[OUT_Y2] = lag->p[GAIN + 1] * in[U] + lag->p[OFFSET + 1];
    out[OUT_ENABLED] = in[ENABLE];
    return 0;
}

FMUS_MODEL_EXPORT int lag_evaluate(void *model, double t, const double *in, double *out)
{
    (void)t;
    return values(model, ((Lag *)model)->x, in, out);
}

FMUS_MODEL_EXPORT int lag_advance(void *model, double t, double h, double end, const double *in, double *out)
{
    Lag *lag = model;
    double v = in[ENABLE] != 0.0 ? in[U] + in[U_BIAS] : 0.0;
    double x = v + (lag->x - v) * exp(-lag->p[K] * h);
    int code;
    (void)t, (void)end;
    lag->failed_x = x;
    if (!isfinite(x))
        return NOT_FINITE;
    if (fabs(x) > lag->p[X_MAX])
        return DIVERGED;
    if ((code = values(lag, x, in, out)) != 0)
        return code;
    lag->x = x;
    return 0;
}

FMUS_MODEL_EXPORT void lag_explain(const void *model, int code, double t, double h, const double *in, int *status,
                                   char *text, size_t size)
{
    const Lag *lag = model;
    char a[FMUS_REPR_SIZE], b[FMUS_REPR_SIZE], c[FMUS_REPR_SIZE];
    (void)h;
    *status = code == DIVERGED ? FMUS_DISCARD : FMUS_ERROR;
    switch (code) {
    case DIVERGED:
        snprintf(text, size, "LagDiverged: x = %s beyond x_max = %s after the step from t=%s",
                 fmus_repr_double(lag->failed_x, a), fmus_repr_double(lag->p[X_MAX], b), fmus_repr_double(t, c));
        break;
    case NOT_FINITE:
        snprintf(text, size, "LagStateError: x = %s is not finite after the step from t=%s",
                 fmus_repr_double(lag->failed_x, a), fmus_repr_double(t, b));
        break;
    case INPUT_WHILE_DISABLED:
        snprintf(text, size, "ValueError: u = %s while disabled: the lag takes no input then",
                 fmus_repr_double(in[U], a));
        break;
    case DELAY_TOO_LONG:
        snprintf(text, size, "ValueError: delay = %d is more than the %d steps the lag can delay",
                 (int)lag->failed_x, MAX_DELAY);
        break;
    default:
        snprintf(text, size, "RuntimeError: lag failure %d", code);
    }
}
