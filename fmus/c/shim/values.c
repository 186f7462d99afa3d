/* fmus shim: the attachment of the Python slave's values and the fast getters and setters (see
 * values.h). */
#include <math.h>

#include "values.h"

FMUS_THREAD_LOCAL Values *shim_attaching;

FMUS_EXPORT int fmus_attach(double *reals, int *ints, const unsigned char *kinds, int *control, size_t n)
{
    Values *x = shim_attaching;
    if (!x || !reals || !ints || !kinds || !control)
        return 0;
    x->reals = reals;
    x->ints = ints;
    x->kinds = kinds;
    x->control = control;
    x->clock = NULL;
    x->native = NULL;
    x->n = n;
    return 1;
}

FMUS_EXPORT int fmus_attach_native(double *clock, const NativeModel *native)
{
    Values *x = shim_attaching;
    if (!x || !x->n || !clock || !native)
        return 0;
    x->clock = clock;
    x->native = native;
    return 1;
}

/* The attached values, brought up to date where the native model can (for a getter), or NULL. */
static Values *fresh(Values *x, const unsigned vr[], size_t n, const void *v)
{
    if (!x->n || (!vr && n) || (!v && n))
        return NULL;
    if (!x->control[FRESH])
        native_refresh(x);
    return x->control[FRESH] ? x : NULL;
}

/* 1 if every one of the n value references is attached and has the bit `kind`. */
static int all_of(const Values *x, const unsigned vr[], size_t n, int kind)
{
    size_t i;
    for (i = 0; i < n; i++)
        if (vr[i] >= x->n || !(x->kinds[vr[i]] & kind))
            return 0;
    return 1;
}

/* 1 if every one of the n value references is a free input of the type `kind`; *feedthrough: one
 * is a feedthrough input (the outputs then go stale). */
static int free_inputs(const Values *x, const unsigned vr[], size_t n, int kind, int *feedthrough)
{
    size_t i;
    *feedthrough = 0;
    for (i = 0; i < n; i++) {
        if (vr[i] >= x->n || (x->kinds[vr[i]] & (kind | KIND_FREE_INPUT)) != (kind | KIND_FREE_INPUT))
            return 0;
        *feedthrough |= x->kinds[vr[i]] & KIND_FEEDTHROUGH;
    }
    return 1;
}

/* The values may be stored by a setter of n values (the free inputs' setters only while SETTABLE). */
static int settable(const Values *x, const unsigned vr[], size_t n, const void *v)
{
    return x->n && x->control[SETTABLE] && (vr || !n) && (v || !n);
}

int fast_get_reals(Values *x, const unsigned vr[], size_t n, double v[])
{
    size_t i;
    if (!(x = fresh(x, vr, n, v)) || !all_of(x, vr, n, KIND_REAL))
        return 0;
    for (i = 0; i < n; i++)
        v[i] = x->reals[vr[i]];
    return 1;
}

int fast_get_ints(Values *x, int kind, const unsigned vr[], size_t n, int v[])
{
    size_t i;
    if (!(x = fresh(x, vr, n, v)) || !all_of(x, vr, n, kind))
        return 0;
    for (i = 0; i < n; i++)
        v[i] = x->ints[vr[i]];
    return 1;
}

int fast_get_bools(Values *x, const unsigned vr[], size_t n, bool v[])
{
    size_t i;
    if (!(x = fresh(x, vr, n, v)) || !all_of(x, vr, n, KIND_BOOLEAN))
        return 0;
    for (i = 0; i < n; i++)
        v[i] = x->ints[vr[i]] != 0;
    return 1;
}

int fast_set_reals(Values *x, const unsigned vr[], size_t n, const double v[])
{
    int feedthrough;
    size_t i;
    if (!settable(x, vr, n, v) || !free_inputs(x, vr, n, KIND_REAL, &feedthrough))
        return 0;
    for (i = 0; i < n; i++)
        if (!isfinite(v[i]))        /* Python refuses it and says why */
            return 0;
    for (i = 0; i < n; i++)
        x->reals[vr[i]] = v[i];
    if (feedthrough)
        x->control[FRESH] = 0;
    return 1;
}

int fast_set_ints(Values *x, int kind, const unsigned vr[], size_t n, const int v[])
{
    int feedthrough;
    size_t i;
    if (!settable(x, vr, n, v) || !free_inputs(x, vr, n, kind, &feedthrough))
        return 0;
    for (i = 0; i < n; i++)
        x->ints[vr[i]] = kind == KIND_BOOLEAN ? v[i] != 0 : v[i];
    if (feedthrough)
        x->control[FRESH] = 0;
    return 1;
}

int fast_set_bools(Values *x, const unsigned vr[], size_t n, const bool v[])
{
    int feedthrough;
    size_t i;
    if (!settable(x, vr, n, v) || !free_inputs(x, vr, n, KIND_BOOLEAN, &feedthrough))
        return 0;
    for (i = 0; i < n; i++)         /* any byte a host stored in a bool */
        x->ints[vr[i]] = *(const unsigned char *)&v[i] != 0;
    if (feedthrough)
        x->control[FRESH] = 0;
    return 1;
}
