/* fmus standalone: doStep (see step.h). */
#include "step.h"

#include <math.h>

#include "../common/pytext.h"

/* The call as the messages name it. */
static void put_call(FmusText *t, double point, double h)
{
    fmus_text_put(t, "doStep(currentCommunicationPoint=");
    fmus_text_float(t, point);
    fmus_text_put(t, ", communicationStepSize=");
    fmus_text_float(t, h);
    fmus_text_put(t, ")");
}

/* A refused step: "doStep(...) <problem>" (no space before a problem that starts with ':'). */
static int refused(Instance *instance, double point, double h, const char *problem, double a, const char *rest,
                   double b, const char *end)
{
    char message[FMUS_TEXT_SIZE];
    FmusText t;
    fmus_text_init(&t, message, sizeof message);
    put_call(&t, point, h);
    if (problem[0] != ':')
        fmus_text_put(&t, " ");
    fmus_text_put(&t, problem);
    fmus_text_float(&t, a);
    fmus_text_put(&t, rest);
    if (end) {
        fmus_text_float(&t, b);
        fmus_text_put(&t, end);
    }
    fmus_fail(instance, FMUS_ERROR, message);
    return 0;
}

/* The clock one step of h after `clock` (Clock.after): a new step size starts a new base. */
static Clock after(Clock clock, double h)
{
    Clock next;
    if (h == clock.step) {
        next.base = clock.base;
        next.count = clock.count + 1.0;
        next.time = next.base + next.count * h;
    } else {
        next.base = clock.time;
        next.count = 1.0;
        next.time = clock.time + h;
    }
    next.step = h;
    return next;
}

int fmus_do_step(Instance *instance, double point, double h)
{
    const FmuTable *table = instance->table;
    Snapshot *now = &instance->now;
    double t = now->clock.time, end, at, span;
    char why[FMUS_TEXT_SIZE], call[512];
    Clock next;
    FmusText text;
    long bad;
    int code;
    if (now->has_error) {
        char message[FMUS_TEXT_SIZE];
        fmus_text_init(&text, message, sizeof message);
        put_call(&text, point, h);
        fmus_text_put(&text, " refused at t=");
        fmus_text_float(&text, t);
        fmus_text_put(&text, ": the instance is in the error state (");
        fmus_text_put(&text, now->error);
        fmus_text_put(&text, ")");
        fmus_fail(instance, FMUS_ERROR, message);
        return 0;
    }
    if (instance->phase != FMUS_STEP) {
        char problem[64];
        FmusText p;
        fmus_text_init(&p, problem, sizeof problem);
        fmus_text_printf(&p, ": not allowed in %s Mode", fmus_phase_name(instance->phase));
        return refused(instance, point, h, "at t=", t, problem, 0.0, NULL);
    }
    if (!(h > 0.0 && h < INFINITY))
        return refused(instance, point, h, "at t=", t, ": communicationStepSize = ", h, " must be positive and finite");
    if (point != t && !(fabs(point - t) <= table->time_tolerance * (fabs(t) > 1.0 ? fabs(t) : 1.0)))
        return refused(instance, point, h, ": currentCommunicationPoint = ", point, " is not the FMU's time t=", t, "");
    next = after(now->clock, h);
    end = next.time;
    if (!(end > t))
        return refused(instance, point, h, "at t=", t, ": communicationStepSize = ", h,
                       " is too small to advance the time");
    if (now->needs_setup) {   /* only after restoring a state saved before initialization */
        fmus_refresh(instance);
        if (now->has_error)
            return 0;
    }
    fmus_gather(instance);
    code = 0;
    at = t;
    span = 0.0;             /* explain's h: 0 after an evaluate */
    if (table->has_state && !table->outputs_after_step)   /* the law at t, held over the step */
        code = table->evaluate(now->model, t, instance->in, instance->out);
    if (!code && table->has_state) {
        span = h;
        code = table->advance(now->model, t, h, end, instance->in, instance->out);
    } else if (!code && table->outputs_after_step) {      /* a function of time: its values at the end */
        at = end;
        code = table->evaluate(now->model, end, instance->in, instance->out);
    }
    if (code) {   /* reported at the step's start, where the FMU stays */
        int status = fmus_explain(instance, code, at, span, why, sizeof why);
        fmus_text_init(&text, call, sizeof call);
        put_call(&text, point, h);
        fmus_fail_hook(instance, status, call, t, why);
        return 0;
    }
    now->clock = next;
    if (!table->outputs_after_step) {
        now->dirty = 1;
        return 1;
    }
    if ((bad = fmus_publish(instance)) >= 0) {   /* the step is taken; its outputs are an error */
        fmus_text_init(&text, call, sizeof call);
        put_call(&text, point, h);
        fmus_fail_output(instance, call, bad, end);
        return 0;
    }
    now->dirty = 0;
    return 1;
}
