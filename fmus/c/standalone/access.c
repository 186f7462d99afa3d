/* fmus standalone: the getters and setters (see access.h). */
#include "access.h"

#include <limits.h>
#include <math.h>
#include <string.h>

#include "../common/pytext.h"
#include "instance.h"

static const char *const TYPE_NAMES[] = {"Real", "Integer", "Boolean"};   /* as the table names them */

long fmus_python_vr(unsigned vr)
{
    return vr <= INT_MAX ? (long)vr : (long)vr - (long)UINT_MAX - 1;
}

const char *fmus_call_name(const Instance *instance, const char *kind, int type)
{
    static const char *const fmi2[2][3] = {{"getReal", "getInteger", "getBoolean"},
                                           {"setReal", "setInteger", "setBoolean"}};
    static const char *const fmi3[2][3] = {{"getFloat64", "getInt32", "getBoolean"},
                                           {"setFloat64", "setInt32", "setBoolean"}};
    int set = kind[0] == 's';
    return instance->version == 2 ? fmi2[set][type] : fmi3[set][type];
}

void fmus_put_value(FmusText *t, int type, double value)
{
    if (type == FMUS_REAL)
        fmus_text_float(t, value);
    else if (type == FMUS_BOOLEAN)
        fmus_text_bool(t, value != 0.0);
    else
        fmus_text_printf(t, "%d", (int)value);
}

/* The variable of value reference vr if it is one of `type`, else NULL. */
static const FmuVariable *of_type(const FmuTable *table, unsigned vr, int type)
{
    long v = fmus_python_vr(vr);
    return v >= 0 && (size_t)v < table->n_variables && table->variables[v].type == type ? &table->variables[v] : NULL;
}

/* Why vr is not a value reference of a `type` variable (VariableTable.describe_wrong_ref). */
static void describe_wrong_ref(FmusText *t, const FmuTable *table, unsigned vr, int type)
{
    long v = fmus_python_vr(vr);
    if (v >= 0 && (size_t)v < table->n_variables)
        fmus_text_printf(t, "value reference %ld (%s) is %s, not %s", v, table->variables[v].name,
                         TYPE_NAMES[table->variables[v].type], TYPE_NAMES[type]);
    else
        fmus_text_printf(t, "value reference %ld does not exist", v);
}

void fmus_get(Instance *instance, int type, const unsigned vr[], size_t n, double *reals, int *ints, size_t n_values)
{
    const FmuTable *table = instance->table;
    const Snapshot *now = &instance->now;
    size_t i, wrong = 0;
    if (now->dirty)
        fmus_refresh(instance);
    for (i = 0; i < n; i++) {       /* one pass: the values (the type's default for a wrong reference) */
        int good = of_type(table, vr[i], type) != NULL;
        wrong += !good;
        if (i >= n_values)
            continue;
        if (type == FMUS_REAL)
            reals[i] = good ? now->reals[vr[i]] : 0.0;
        else
            ints[i] = good ? (type == FMUS_BOOLEAN ? now->ints[vr[i]] != 0 : now->ints[vr[i]]) : 0;
    }
    if (wrong) {                    /* one message naming every wrong reference */
        char message[FMUS_TEXT_SIZE];
        FmusText t;
        fmus_text_init(&t, message, sizeof message);
        fmus_text_printf(&t, "%s at t=", fmus_call_name(instance, "get", type));
        fmus_text_float(&t, now->clock.time);
        fmus_text_put(&t, ": ");
        for (i = 0, wrong = 0; i < n; i++)
            if (!of_type(table, vr[i], type)) {
                if (wrong++)
                    fmus_text_put(&t, "; ");
                describe_wrong_ref(&t, table, vr[i], type);
            }
        fmus_fail(instance, FMUS_ERROR, message);
    }
}

/* The i-th value of a set, as the variable's Python type holds it (a double of it). */
static double set_value(int type, const double *reals, const int *ints, size_t i)
{
    return type == FMUS_REAL ? reals[i] : type == FMUS_BOOLEAN ? (double)(ints[i] != 0) : (double)ints[i];
}

static void put_bound(FmusText *t, const FmuVariable *v, int has, double bound)
{
    if (has)
        fmus_put_value(t, v->type, bound);
    else
        fmus_text_put(t, "None");
}

/* What keeps x from being set to variable vr (VariableTable.check_values), or NONE. */
enum { NONE, WRONG_REFERENCE, AN_OUTPUT, FIXED_NOW, NOT_FINITE, OUT_OF_BOUNDS };

static int problem(const Instance *instance, const FmuVariable *v, int type, double x)
{
    int initialized = instance->phase == FMUS_STEP || instance->phase == FMUS_TERMINATED;
    if (!v)
        return WRONG_REFERENCE;
    if (v->causality == FMUS_OUTPUT)
        return AN_OUTPUT;
    if (v->causality == FMUS_PARAMETER && v->variability == FMUS_FIXED && initialized)
        return FIXED_NOW;
    if (type == FMUS_REAL && !isfinite(x))
        return NOT_FINITE;
    if ((v->has_min && !(x >= v->min)) || (v->has_max && !(x <= v->max)))
        return OUT_OF_BOUNDS;
    return NONE;
}

/* The message of a problem (the text of VariableTable.check_values). */
static void describe(FmusText *t, const Instance *instance, unsigned vr, const FmuVariable *v, int type, double x,
                     int kind)
{
    static const char *const causalities[] = {"parameter", "input", "output"};
    switch (kind) {
    case WRONG_REFERENCE:
        describe_wrong_ref(t, instance->table, vr, type);
        return;
    case AN_OUTPUT:
    case FIXED_NOW:
        fmus_text_printf(t, kind == AN_OUTPUT ? "output %s cannot be set (value " :
                         "fixed parameter %s cannot be changed after initialization (value ", v->name);
        fmus_put_value(t, type, x);
        fmus_text_put(t, " rejected)");
        return;
    default:
        fmus_text_printf(t, "%s %s = ", causalities[v->causality], v->name);
        fmus_put_value(t, type, x);
        if (kind == NOT_FINITE) {
            fmus_text_put(t, " rejected: not a finite number");
            return;
        }
        fmus_text_put(t, " rejected: outside [");
        put_bound(t, v, v->has_min, v->min);
        fmus_text_put(t, ", ");
        put_bound(t, v, v->has_max, v->max);
        fmus_text_put(t, "]");
    }
}

static void store(Snapshot *now, int type, unsigned vr, double x)
{
    if (type == FMUS_REAL)
        now->reals[vr] = x;
    else
        now->ints[vr] = (int)x;
}

/* The checked values applied (AdapterSlave._apply): parameters before initialization mark the
 * model for a set-up, tunable ones between steps set it up again, with the values from before
 * the call put back if that fails. */
static void apply(Instance *instance, int type, const unsigned vr[], size_t n, const double *reals, const int *ints)
{
    const FmuTable *table = instance->table;
    Snapshot *now = &instance->now;
    char names[FMUS_TEXT_SIZE], why[FMUS_TEXT_SIZE], what[FMUS_TEXT_SIZE];
    FmusText listed, t;
    size_t i, j;
    int tunable = 0, initialized = instance->phase == FMUS_STEP || instance->phase == FMUS_TERMINATED;
    for (i = 0; i < n && !tunable; i++)
        tunable = initialized && table->variables[vr[i]].causality == FMUS_PARAMETER;
    if (tunable) {   /* what a failed set-up puts back */
        memcpy(instance->saved_reals, now->reals, table->n_variables * sizeof *now->reals);
        memcpy(instance->saved_ints, now->ints, table->n_variables * sizeof *now->ints);
    }
    fmus_text_init(&listed, names, sizeof names);
    for (i = 0; i < n; i++) {
        const FmuVariable *v = &table->variables[vr[i]];
        store(now, type, vr[i], set_value(type, reals, ints, i));
        if (v->causality == FMUS_PARAMETER && !initialized) {
            now->needs_setup = now->dirty = 1;
        } else if (v->causality == FMUS_PARAMETER) {
            for (j = 0; j < i && vr[j] != vr[i]; j++)   /* each name once, in the order set */
                ;
            if (j == i)
                fmus_text_printf(&listed, "%s%s", listed.length ? ", " : "", v->name);
        } else if (v->feedthrough) {
            now->dirty = 1;
        }
    }
    if (!tunable)
        return;
    if (fmus_setup_model(instance, 1, why, sizeof why)) {
        now->dirty = 1;
        return;
    }
    memcpy(now->reals, instance->saved_reals, table->n_variables * sizeof *now->reals);
    memcpy(now->ints, instance->saved_ints, table->n_variables * sizeof *now->ints);
    fmus_text_init(&t, what, sizeof what);
    fmus_text_printf(&t, "%s: parameters_changed(%s)", fmus_call_name(instance, "set", type), names);
    fmus_fail_hook(instance, FMUS_ERROR, what, now->clock.time, why);
}

void fmus_set(Instance *instance, int type, const unsigned vr[], size_t n, const double *reals, const int *ints)
{
    const FmuTable *table = instance->table;
    const char *call = fmus_call_name(instance, "set", type);
    char message[FMUS_TEXT_SIZE];
    size_t i;
    int problems = 0;
    FmusText t;
    fmus_text_init(&t, message, sizeof message);
    if (instance->phase == FMUS_TERMINATED) {
        int v = instance->version;
        fmus_text_printf(&t, "%s of ", call);
        for (i = 0; i < n; i++) {
            long r = fmus_python_vr(vr[i]);
            if (r >= 0 && (size_t)r < table->n_variables)
                fmus_text_printf(&t, "%s%s", i ? ", " : "", table->variables[r].name);
            else
                fmus_text_printf(&t, "%s#%ld", i ? ", " : "", r);
        }
        fmus_text_printf(&t, " after fmi%dTerminate: FMI %d.0 allows no set in the Terminated state (fmi%dReset first)",
                         v, v, v);
        fmus_fail(instance, FMUS_ERROR, message);
        return;
    }
    for (i = 0; i < n; i++) {   /* the messages formatted only for a problem: the good path is the hot one */
        const FmuVariable *v = of_type(table, vr[i], type);
        double x = set_value(type, reals, ints, i);
        int kind = problem(instance, v, type, x);
        if (kind == NONE)
            continue;
        fmus_text_init(&t, message, sizeof message);
        fmus_text_printf(&t, "%s at t=", call);
        fmus_text_float(&t, instance->now.clock.time);
        fmus_text_put(&t, ": ");
        describe(&t, instance, vr[i], v, type, x, kind);
        fmus_fail(instance, FMUS_ERROR, message);
        problems++;
    }
    if (!problems)
        apply(instance, type, vr, n, reals, ints);
}

void fmus_no_such_type(Instance *instance, const char *call, const char *type, const unsigned vr[], size_t n)
{
    char message[FMUS_TEXT_SIZE];
    size_t i;
    FmusText t;
    if (!n)
        return;
    fmus_text_init(&t, message, sizeof message);
    fmus_text_printf(&t, "%s: value references [", call);
    for (i = 0; i < n; i++)
        fmus_text_printf(&t, "%s%ld", i ? ", " : "", fmus_python_vr(vr[i]));
    fmus_text_put(&t, "] at t=");
    fmus_text_float(&t, instance->now.clock.time);
    fmus_text_printf(&t, ": this FMU has no %s variables", type);
    fmus_fail(instance, FMUS_ERROR, message);
}
