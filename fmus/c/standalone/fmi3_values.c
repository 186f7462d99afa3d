/* fmus standalone: the FMI 3.0 getters and setters, and the functions this FMU refuses (see fmi3.h).
 *
 * Float64, Int32 and Boolean are the table's Real, Integer and Boolean (fmus/c/standalone/access.c);
 * the value reference after the table's is time, FMI 3.0's independent variable, which
 * fmi3GetFloat64 answers with the FMU's time and every other call refuses naming it. Int64,
 * UInt64 and String: these FMUs have none (an error for any value reference). Every variable is
 * a scalar, so nValues is nValueReferences (a getter may ask for fewer). The other types, and
 * the functions of model exchange, scheduled execution, clocks and derivatives, are refused.
 */
#include "fmi3.h"

#include <stdlib.h>

#include "../common/fmi3_unsupported.h"
#include "../common/pytext.h"
#include "access.h"
#include "log.h"

typedef char int32_is_int[sizeof(fmi3Int32) == sizeof(int) ? 1 : -1];   /* Int32 values are the table's ints */

#define NULL_ARRAY(name, vr, nvr, v, nv)                                       \
    if ((!(vr) && (nvr)) || (!(v) && (nv)))                                    \
    return (fmi3Status)fmus_refuse(instance, #name ": %s is NULL", !(vr) && (nvr) ? "valueReferences" : "values")

#define COUNT(name, bad, nv, nvr)                                              \
    if (bad)                                                                   \
    return (fmi3Status)fmus_refuse(instance, #name ": nValues = %lu for nValueReferences = %lu: every variable of " \
                                   "this FMU is a scalar (nValues must be nValueReferences)", (unsigned long)(nv), \
                                   (unsigned long)(nvr))

/* A getter's checks (it may fill fewer values than asked for) and a setter's. */
#define GETTER(name) NULL_ARRAY(name, vr, nvr, v, nv); COUNT(name, nv > nvr, nv, nvr)
#define SETTER(name) NULL_ARRAY(name, vr, nvr, v, nv); COUNT(name, nv != nvr, nv, nvr)

/* Whether vr[] names time (the value reference after the table's variables). */
static int has_time(const Instance *instance, const fmi3ValueReference vr[], size_t nvr)
{
    size_t i;
    for (i = 0; i < nvr; i++)
        if (fmus_python_vr(vr[i]) == (long)instance->table->n_variables)
            return 1;
    return 0;
}

/* The refusal of a call that names time (versions.py's _time_in). */
static void time_refused(Instance *instance, const char *call, const char *why)
{
    char message[FMUS_TEXT_SIZE];
    FmusText t;
    fmus_text_init(&t, message, sizeof message);
    fmus_text_printf(&t, "%s at t=", call);
    fmus_text_float(&t, instance->now.clock.time);
    fmus_text_printf(&t, ": value reference %lu is time, the independent variable: %s",
                     (unsigned long)instance->table->n_variables, why);
    fmus_fail(instance, FMUS_ERROR, message);
}

/* ---------------------------------------------------------------- Float64, Int32, Boolean */

fmi3Status fmi3GetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, fmi3Float64 v[], size_t nv)
{
    fmi3ValueReference *others;
    double *values;
    size_t i, j, k;
    FMI3_ENTER(fmi3GetFloat64);
    GETTER(fmi3GetFloat64);
    if (!has_time(instance, vr, nvr)) {
        fmus_get(instance, FMUS_REAL, vr, nvr, v, NULL, nv);
        return (fmi3Status)fmus_leave(instance, FMUS_OK);
    }
    others = malloc(nvr * sizeof *others);
    values = malloc(nvr * sizeof *values);
    if (!others || !values) {
        free(others);
        free(values);
        return (fmi3Status)fmus_refuse(instance, "fmi3GetFloat64: out of memory");
    }
    for (i = j = 0; i < nvr; i++)   /* the others from the table, time from the clock */
        if (fmus_python_vr(vr[i]) != (long)instance->table->n_variables)
            others[j++] = vr[i];
    fmus_get(instance, FMUS_REAL, others, j, values, NULL, j);
    for (i = k = 0; i < nv; i++)
        v[i] = fmus_python_vr(vr[i]) == (long)instance->table->n_variables ? instance->now.clock.time : values[k++];
    free(others);
    free(values);
    return (fmi3Status)fmus_leave(instance, FMUS_OK);
}

fmi3Status fmi3GetInt32(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, fmi3Int32 v[], size_t nv)
{
    size_t i;
    FMI3_ENTER(fmi3GetInt32);
    GETTER(fmi3GetInt32);
    if (has_time(instance, vr, nvr)) {
        time_refused(instance, "getInt32", "it is Float64, not Int32");
        for (i = 0; i < nv; i++)
            v[i] = 0;
    } else {
        fmus_get(instance, FMUS_INTEGER, vr, nvr, NULL, (int *)v, nv);
    }
    return (fmi3Status)fmus_leave(instance, FMUS_OK);
}

fmi3Status fmi3GetBoolean(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, fmi3Boolean v[], size_t nv)
{
    int *values;
    size_t i;
    FMI3_ENTER(fmi3GetBoolean);
    GETTER(fmi3GetBoolean);
    if (!(values = malloc((nv ? nv : 1) * sizeof *values)))
        return (fmi3Status)fmus_refuse(instance, "fmi3GetBoolean: out of memory");
    fmus_get(instance, FMUS_BOOLEAN, vr, nvr, NULL, values, nv);
    for (i = 0; i < nv; i++)
        v[i] = values[i] != 0;
    free(values);
    return (fmi3Status)fmus_leave(instance, FMUS_OK);
}

fmi3Status fmi3SetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, const fmi3Float64 v[],
                          size_t nv)
{
    FMI3_ENTER(fmi3SetFloat64);
    SETTER(fmi3SetFloat64);
    if (has_time(instance, vr, nvr))
        time_refused(instance, "setFloat64", "it cannot be set (FMI 3.0 sets no independent variable)");
    else
        fmus_set(instance, FMUS_REAL, vr, nvr, v, NULL);
    return (fmi3Status)fmus_leave(instance, FMUS_OK);
}

fmi3Status fmi3SetInt32(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, const fmi3Int32 v[], size_t nv)
{
    FMI3_ENTER(fmi3SetInt32);
    SETTER(fmi3SetInt32);
    if (has_time(instance, vr, nvr))
        time_refused(instance, "setInt32", "it is Float64, not Int32");
    else
        fmus_set(instance, FMUS_INTEGER, vr, nvr, NULL, (const int *)v);
    return (fmi3Status)fmus_leave(instance, FMUS_OK);
}

fmi3Status fmi3SetBoolean(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, const fmi3Boolean v[],
                          size_t nv)
{
    int *values;
    size_t i;
    FMI3_ENTER(fmi3SetBoolean);
    SETTER(fmi3SetBoolean);
    if (!(values = malloc((nv ? nv : 1) * sizeof *values)))
        return (fmi3Status)fmus_refuse(instance, "fmi3SetBoolean: out of memory");
    for (i = 0; i < nv; i++)        /* any byte a host stored in a bool */
        values[i] = *(const unsigned char *)&v[i] != 0;
    fmus_set(instance, FMUS_BOOLEAN, vr, nvr, NULL, values);
    free(values);
    return (fmi3Status)fmus_leave(instance, FMUS_OK);
}

/* ---------------------------------------------------------------- Int64, UInt64, String: none */

#define NONE_GETTER(name, call, type, c_type, zero)                            \
    fmi3Status name(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, c_type v[], size_t nv) \
    {                                                                          \
        size_t i;                                                              \
        FMI3_ENTER(name);                                                      \
        GETTER(name);                                                          \
        fmus_no_such_type(instance, call, type, vr, nvr);                      \
        for (i = 0; i < nv; i++)                                               \
            v[i] = zero;                                                       \
        return (fmi3Status)fmus_leave(instance, FMUS_OK);                      \
    }

#define NONE_SETTER(name, call, type, c_type)                                  \
    fmi3Status name(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, const c_type v[], size_t nv) \
    {                                                                          \
        FMI3_ENTER(name);                                                      \
        SETTER(name);                                                          \
        fmus_no_such_type(instance, call, type, vr, nvr);                      \
        return (fmi3Status)fmus_leave(instance, FMUS_OK);                      \
    }

NONE_GETTER(fmi3GetInt64, "getInt64", "Int64", fmi3Int64, 0)
NONE_GETTER(fmi3GetUInt64, "getUInt64", "UInt64", fmi3UInt64, 0)
NONE_GETTER(fmi3GetString, "getString", "String", fmi3String, "")
NONE_SETTER(fmi3SetInt64, "setInt64", "Int64", fmi3Int64)
NONE_SETTER(fmi3SetUInt64, "setUInt64", "UInt64", fmi3UInt64)
NONE_SETTER(fmi3SetString, "setString", "String", fmi3String)

/* ---------------------------------------------------------------- refused (fmus/c/common/fmi3_unsupported.h) */

/* A get or set of a type this FMU has no variables of (fmi3OK if it names none). */
#define NO_TYPE(name, params, type)                                            \
    fmi3Status name params                                                     \
    {                                                                          \
        FMI3_ENTER(name);                                                      \
        if (nvr == 0)                                                          \
            return fmi3OK;                                                     \
        return (fmi3Status)fmus_refuse(instance, #name ": " FMUS_FMI3_NO_TYPE(type)); \
    }

/* A function of what this FMU has not: the instance checked, then refused with `why`. */
#define REFUSED(name, params, why)                                             \
    fmi3Status name params                                                     \
    {                                                                          \
        FMI3_ENTER(name);                                                      \
        return (fmi3Status)fmus_refuse(instance, #name ": " why);              \
    }

#if defined(__GNUC__)
#pragma GCC diagnostic ignored "-Wunused-parameter"   /* the refused functions' parameters */
#endif

FMUS_FMI3_NO_TYPE_ACCESSORS(NO_TYPE)
FMUS_FMI3_UNIMPLEMENTED(REFUSED)
FMUS_FMI3_OTHER_INTERFACES(REFUSED)
