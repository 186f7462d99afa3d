/* fmus standalone: one instance, its phases, the model's set-up and the refresh of its outputs
 * (see instance.h), as fmus/runtime/slave.py's AdapterSlave does them. */
#include "instance.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "../common/pytext.h"
#include "log.h"
#include "rules.h"
#include "state.h"

FmusRegistry fmus_handles = FMUS_REGISTRY_INIT;

static void *cleared(size_t n, size_t size)
{
    return calloc(n ? n : 1, size);
}

Instance *fmus_instance_new(const FmuTable *table, int version, const char *name, int logging_on, Emit emit,
                            void (*logger)(void), void *environment)
{
    Instance *instance = cleared(1, sizeof *instance);
    size_t n = table->n_variables;
    if (!instance)
        return NULL;
    instance->table = table;
    instance->version = version;
    instance->emit = emit;
    instance->logger = logger;
    instance->environment = environment;
    instance->name = malloc(strlen(name) + 1);
    instance->category_on = cleared(fmus_log_names(table), 1);
    instance->now.reals = cleared(n, sizeof(double));
    instance->now.ints = cleared(n, sizeof(int));
    instance->now.model = cleared(table->size(), 1);
    instance->model_copy = cleared(table->size(), 1);
    instance->saved_reals = cleared(n, sizeof(double));
    instance->saved_ints = cleared(n, sizeof(int));
    instance->parameters = cleared(table->n_parameters, sizeof(double));
    instance->in = cleared(table->n_in, sizeof(double));
    instance->out = cleared(table->n_out, sizeof(double));
    if (!instance->name || !instance->category_on || !instance->now.reals || !instance->now.ints ||
        !instance->now.model || !instance->model_copy || !instance->saved_reals || !instance->saved_ints || !instance->parameters || !instance->in || !instance->out) {
        fmus_instance_free(instance);
        return NULL;
    }
    strcpy(instance->name, name);
    instance->logging_on = logging_on != 0;
    instance->all_categories = 1;           /* no categories given yet: every one is logged */
    instance->last_successful_time = NAN;   /* pythonfmu's, before the first step */
    fmus_instance_reset(instance);
    if (!(instance->handle = fmus_handle_new(&fmus_handles, FMUS_LIVE_INSTANCE, instance))) {
        fmus_instance_free(instance);
        return NULL;
    }
    return instance;
}

void fmus_instance_free(Instance *instance)
{
    if (!instance)
        return;
    fmus_handle_free(&fmus_handles, instance->handle);
    fmus_states_free_all(instance);
    free(instance->name);
    free(instance->category_on);
    free(instance->now.reals);
    free(instance->now.ints);
    free(instance->now.model);
    free(instance->model_copy);
    free(instance->saved_reals);
    free(instance->saved_ints);
    free(instance->parameters);
    free(instance->in);
    free(instance->out);
    free(instance);
}

/* ---------------------------------------------------------------- the calls on a handle */

Instance *fmus_instance_of(const void *c)
{
    return fmus_handle_object(&fmus_handles, c, FMUS_LIVE_INSTANCE);
}

Instance *fmus_enter(const void *c, const char *function)
{
    Instance *instance = fmus_instance_of(c);
    if (!instance) {
        fmus_log_to_stderr(&fmus_table, "%s called with %s", function,
                           c ? "an instance that was freed (or is no instance of this FMU)" : "no instance (NULL)");
        return NULL;
    }
    instance->reported = FMUS_OK;
    return instance;
}

int fmus_leave(const Instance *instance, int status)
{
    return instance->reported > status && status < FMUS_FATAL ? instance->reported : status;
}

void fmus_instance_release(const void *c, const char *function)
{
    if (c)
        fmus_instance_free(fmus_enter(c, function));
}

void fmus_instance_reset(Instance *instance)
{
    const FmuTable *table = instance->table;
    Snapshot *now = &instance->now;
    size_t vr;
    for (vr = 0; vr < table->n_variables; vr++) {
        const FmuVariable *v = &table->variables[vr];
        if (v->type == FMUS_REAL)
            now->reals[vr] = v->start;
        else
            now->ints[vr] = (int)v->start;
    }
    memset(now->model, 0, table->size());
    memset(&now->clock, 0, sizeof now->clock);
    now->start_time = 0.0;
    now->dirty = now->needs_setup = 1;
    now->model_ready = 0;
    now->has_error = 0;
    now->error[0] = '\0';
    instance->phase = FMUS_INSTANTIATED;
    instance->stop_defined = 0;
    instance->stop_time = 0.0;
}

/* ---------------------------------------------------------------- failures */

void fmus_fail(Instance *instance, int status, const char *message)
{
    Snapshot *now = &instance->now;
    fmus_log_slave(instance, status, message);
    if (status > instance->reported)
        instance->reported = status;
    if (!now->has_error) {
        FmusText t;
        fmus_text_init(&t, now->error, sizeof now->error);
        fmus_text_put(&t, message);
        now->has_error = 1;
    }
}

void fmus_fail_hook(Instance *instance, int status, const char *what, double t, const char *exception)
{
    char message[FMUS_TEXT_SIZE];
    FmusText text;
    fmus_text_init(&text, message, sizeof message);
    fmus_text_put(&text, what);
    fmus_text_put(&text, " failed at t=");
    fmus_text_float(&text, t);
    fmus_text_put(&text, ": ");
    fmus_text_put(&text, exception);
    fmus_fail(instance, status, message);
}

int fmus_explain(Instance *instance, int code, double t, double h, char *text, size_t size)
{
    int status = FMUS_ERROR;
    text[0] = '\0';
    instance->table->explain(instance->now.model, code, t, h, instance->in, &status, text, size);
    return status == FMUS_DISCARD ? FMUS_DISCARD : FMUS_ERROR;
}

/* ---------------------------------------------------------------- the phases */

void fmus_setup_experiment(Instance *instance, const char *call, double start, int stop_defined, double stop)
{
    Snapshot *now = &instance->now;
    if (!isfinite(start)) {
        char message[256];
        FmusText t;
        fmus_text_init(&t, message, sizeof message);
        fmus_text_put(&t, call);
        fmus_text_put(&t, ": startTime = ");
        fmus_text_float(&t, start);
        fmus_text_put(&t, " is not finite");
        fmus_fail(instance, FMUS_ERROR, message);
        return;
    }
    now->start_time = start;
    now->clock.time = now->clock.base = start;   /* Clock.start */
    now->clock.step = now->clock.count = 0.0;
    instance->stop_defined = stop_defined;
    instance->stop_time = stop;
}

void fmus_enter_initialization(Instance *instance)
{
    instance->phase = FMUS_INITIALIZATION;
    instance->now.dirty = 1;
}

void fmus_exit_initialization(Instance *instance)
{
    Snapshot *now = &instance->now;
    instance->phase = FMUS_STEP;
    if (now->has_error) {
        char message[FMUS_TEXT_SIZE];
        FmusText t;
        fmus_text_init(&t, message, sizeof message);
        fmus_text_put(&t, "exitInitializationMode at t=");
        fmus_text_float(&t, now->clock.time);
        fmus_text_put(&t, ": the instance is in the error state (");
        fmus_text_put(&t, now->error);
        fmus_text_put(&t, ")");
        fmus_fail(instance, FMUS_ERROR, message);
        return;
    }
    now->dirty = 1;
    fmus_refresh(instance);
}

void fmus_terminate(Instance *instance)
{
    instance->phase = FMUS_TERMINATED;
}

const char *fmus_phase_name(int phase)
{
    static const char *const names[] = {"Instantiated", "Initialization", "Step", "Terminated"};
    return names[phase];
}

/* ---------------------------------------------------------------- the model */

double fmus_value(const Snapshot *s, const FmuTable *table, unsigned vr)
{
    return table->variables[vr].type == FMUS_REAL ? s->reals[vr] : (double)s->ints[vr];
}

void fmus_gather(Instance *instance)
{
    const FmuTable *table = instance->table;
    size_t i;
    for (i = 0; i < table->n_in; i++) {
        unsigned vr = table->in_vr[i];
        instance->in[i] = table->variables[vr].type == FMUS_REAL ? instance->now.reals[vr]
                                                                 : (double)(instance->now.ints[vr] != 0);
    }
}

long fmus_publish(Instance *instance)
{
    const FmuTable *table = instance->table;
    Snapshot *now = &instance->now;
    size_t i;
    int finite = 1;
    for (i = 0; i < table->n_out; i++) {
        unsigned vr = table->out_vr[i];
        if (vr == FMUS_NO_OUTPUT)
            continue;
        if (table->variables[vr].type == FMUS_REAL) {
            now->reals[vr] = instance->out[i];
            finite &= isfinite(instance->out[i]) != 0;
        } else {
            now->ints[vr] = instance->out[i] != 0.0;
        }
    }
    if (finite)   /* every output is among the model's values (CModel.check): all are finite */
        return -1;
    for (i = 0; i < table->n_variables; i++) {     /* the first Real output that is not, as the base finds it */
        const FmuVariable *v = &table->variables[i];
        if (v->causality == FMUS_OUTPUT && v->type == FMUS_REAL && !isfinite(now->reals[i]))
            return (long)i;
    }
    return -1;
}

void fmus_fail_output(Instance *instance, const char *call, long vr, double t)
{
    char message[FMUS_TEXT_SIZE];
    FmusText text;
    fmus_text_init(&text, message, sizeof message);
    fmus_text_printf(&text, "%s: output %s = ", call, instance->table->variables[vr].name);
    fmus_text_float(&text, instance->now.reals[vr]);
    fmus_text_put(&text, " at t=");
    fmus_text_float(&text, t);
    fmus_text_put(&text, " is not a finite number");
    fmus_fail(instance, FMUS_ERROR, message);
}

int fmus_setup_model(Instance *instance, int keep_state, char *why, size_t size)
{
    const FmuTable *table = instance->table;
    Snapshot *now = &instance->now;
    size_t vr;
    int code;
    for (vr = 0; vr < table->n_parameters; vr++)
        instance->parameters[vr] = fmus_value(now, table, (unsigned)vr);
    if (!fmus_check_rules(table, now, why, size))
        return 0;
    if (keep_state)
        memcpy(instance->model_copy, now->model, table->size());
    code = table->setup(now->model, instance->parameters, keep_state);
    if (code) {
        fmus_gather(instance);
        fmus_explain(instance, code, now->clock.time, 0.0, why, size);
        if (keep_state)
            memcpy(now->model, instance->model_copy, table->size());
        return 0;
    }
    return 1;
}

void fmus_refresh(Instance *instance)
{
    Snapshot *now = &instance->now;
    char why[FMUS_TEXT_SIZE];
    long bad;
    int code;
    if (instance->phase == FMUS_INSTANTIATED || now->has_error)
        return;
    if (now->needs_setup) {
        now->model_ready = 0;
        if (!fmus_setup_model(instance, 0, why, sizeof why)) {
            fmus_fail_hook(instance, FMUS_ERROR, "setup_model/compute_outputs", now->clock.time, why);
            return;
        }
        now->needs_setup = 0;
        now->model_ready = 1;
    }
    fmus_gather(instance);
    code = instance->table->evaluate(now->model, now->clock.time, instance->in, instance->out);
    if (code) {   /* the refresh reports any failure as an error, a discard type's too */
        fmus_explain(instance, code, now->clock.time, 0.0, why, sizeof why);
        fmus_fail_hook(instance, FMUS_ERROR, "setup_model/compute_outputs", now->clock.time, why);
        return;
    }
    if ((bad = fmus_publish(instance)) >= 0)
        fmus_fail_output(instance, "compute_outputs", bad, now->clock.time);
    else
        now->dirty = 0;
}
