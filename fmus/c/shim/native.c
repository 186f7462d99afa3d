/* fmus shim: the native model, evaluated and stepped without Python (see values.h, NativeModel). */
#include <math.h>

#include "values.h"

/* 1 if every value reference the model reads or writes is one of the attached values: the model
 * comes from Python (ValueStore.offer), whose value references the shim does not trust blindly. */
static int within(const Values *x, const NativeModel *m)
{
    size_t i;
    for (i = 0; i < m->n_in; i++)
        if (m->in_vr[i] >= x->n)
            return 0;
    for (i = 0; i < m->n_out; i++)
        if (m->out_vr[i] != NO_OUTPUT && m->out_vr[i] >= x->n)
            return 0;
    return 1;
}

/* The model the shim may evaluate and step now, or NULL. */
static const NativeModel *native_model(const Values *x)
{
    const NativeModel *m = x->native;
    if (!x->n || !x->clock || !m || !x->control[STEPPABLE] || !m->evaluate || (m->n_in && !m->in_vr) ||
        (m->n_out && !m->out_vr) || (m->n_in && !m->in) || (m->n_out && !m->out) || !within(x, m))
        return NULL;
    return m;
}

/* The model's inputs into m->in (a Boolean as 0.0 or 1.0). */
static void native_gather(const Values *x, const NativeModel *m)
{
    size_t i;
    for (i = 0; i < m->n_in; i++) {
        unsigned vr = m->in_vr[i];
        m->in[i] = x->kinds[vr] & KIND_REAL ? x->reals[vr] : (double)(x->ints[vr] != 0);
    }
}

/* The inputs gathered, `evaluate` at `t`: 1 if its values are in m->out and finite. */
static int native_evaluate(const Values *x, const NativeModel *m, double t)
{
    size_t i;
    native_gather(x, m);
    if (m->evaluate(m->model, t, m->in, m->out))
        return 0;
    for (i = 0; i < m->n_out; i++)      /* the Python path refuses a non-finite output */
        if (m->out_vr[i] != NO_OUTPUT && (x->kinds[m->out_vr[i]] & KIND_REAL) && !isfinite(m->out[i]))
            return 0;
    return 1;
}

/* m->out into the outputs; they are up to date. */
static void native_publish(const Values *x, const NativeModel *m)
{
    size_t i;
    for (i = 0; i < m->n_out; i++) {
        unsigned vr = m->out_vr[i];
        if (vr == NO_OUTPUT)
            continue;
        if (x->kinds[vr] & KIND_REAL)
            x->reals[vr] = m->out[i];
        else
            x->ints[vr] = m->out[i] != 0.0;
    }
    x->control[FRESH] = 1;
}

int native_refresh(const Values *x)
{
    const NativeModel *m = native_model(x);
    if (!m || !native_evaluate(x, m, x->clock[TIME]))
        return 0;
    native_publish(x, m);
    return 1;
}

/* As in the slave's do_step, the step starts at the FMU's own time (`point` must be within the
 * tolerance of it) and the time advances as Clock.after does; a call the model declines goes to
 * Python, which checks it and says what is wrong. */
int native_step(const Values *x, double point, double h)
{
    const NativeModel *m = native_model(x);
    double *clock = x->clock;
    double t, end, base, count;
    if (!m || !(h > 0.0 && h < INFINITY))
        return 0;
    t = clock[TIME];
    if (point != t && !(fabs(point - t) <= m->time_tolerance * (fabs(t) > 1.0 ? fabs(t) : 1.0)))
        return 0;                   /* (no libm call: a host without Python may not load libm) */
    if (h == clock[STEP]) {
        base = clock[BASE];
        count = clock[COUNT] + 1.0;
        end = base + count * h;
    } else {
        base = t;
        count = 1.0;
        end = t + h;
    }
    if (!(end > t))
        return 0;
    if (m->advance && m->outputs_after_step) {   /* it leaves the values at the end in m->out */
        native_gather(x, m);
        if (m->advance(m->model, t, h, end, m->in, m->out))
            return 0;
    } else if (m->advance) {                     /* from the values at t, with the inputs set there */
        if (!native_evaluate(x, m, t) || m->advance(m->model, t, h, end, m->in, m->out))
            return 0;
    } else if (m->outputs_after_step && !native_evaluate(x, m, end)) {
        return 0;
    }
    clock[TIME] = end;
    clock[BASE] = base;
    clock[STEP] = h;
    clock[COUNT] = count;
    if (m->outputs_after_step)
        native_publish(x, m);
    else
        x->control[FRESH] = 0;
    return 1;
}
