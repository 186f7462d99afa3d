/* fmus shim: the FMU state functions: the capabilities the modelDescription.xml declares
 * (compiled in, see wrappers.h), the handles checked, the states wrapped. */
#include "log.h"
#include "report.h"
#include "states.h"
#include "wrappers.h"

/* Return the refusal unless `instance` is live and declares the capability `flag`. */
#define ADMIT(function, flag, attribute)                                       \
    if (!instance)                                                             \
        return not_an_instance(function, c);                                   \
    if (!declared.flag)                                                        \
        return unsupported(instance, function, declared.attribute)

/* A failed GetFMUstate or DeSerializeFMUstate: free what pythonfmu returned anyway. */
static int discard_taken(Instance *instance, void *taken, int status)
{
    free_real_state(instance, taken);
    return status;
}

/* GetFMUstate and DeSerializeFMUstate: a new state in *s, or `state` (the state *s, NULL if none)
 * overwritten (FMI lets the host pass one to reuse; pythonfmu would leak it). */
static int store_state(Instance *instance, const char *function, void **s, State *state, void *taken)
{
    if (state) {
        free_real_state(instance, state->real);
        state->real = taken;
        return FMUS_OK;
    }
    if (!(state = new_state(instance, taken))) {
        free_real_state(instance, taken);
        return refuse(instance, "%s: out of memory", function);
    }
    *s = state->handle;
    return FMUS_OK;
}

/* The end of GetFMUstate and DeSerializeFMUstate: `taken` returned by the real call with `status`,
 * for *s (its state `reuse`, or NULL). */
static int keep_taken(Instance *instance, const char *function, void **s, State *reuse, void *taken, int status)
{
    if (status > FMUS_WARNING)
        return discard_taken(instance, taken, status);
    if (!taken)
        return refuse(instance, "%s: pythonfmu returned no state", function);
    if (store_state(instance, function, s, reuse, taken) != FMUS_OK)
        return FMUS_ERROR;
    return status;
}

/* The checks of GetFMUstate and DeSerializeFMUstate before the real call: FMUS_OK and in *reuse
 * the live state *s to overwrite (NULL: a new one), or the refusal. */
static int state_to_fill(Instance *instance, const char *function, void **s, State **reuse)
{
    if (!s)
        return refuse(instance, "%s: the pointer to the FMU state is NULL", function);
    if (*s && !(*reuse = checked_state(instance, function, *s)))
        return FMUS_ERROR;
    return FMUS_OK;
}

int get_state(void *c, const char *function, int (*f)(void *, void **), void **s)
{
    Instance *instance = instance_of(c);
    void *taken = NULL;
    State *reuse = NULL;
    int status;
    ADMIT(function, can_get_and_set_state, get_and_set_attribute);
    if ((status = state_to_fill(instance, function, s, &reuse)) != FMUS_OK)
        return status;
    WITH_REPORTED(status, status = f(instance->real, &taken));
    return keep_taken(instance, function, s, reuse, taken, status);
}

int set_state(void *c, const char *function, int (*f)(void *, void *), void *s)
{
    Instance *instance = instance_of(c);
    State *state;
    int status;
    ADMIT(function, can_get_and_set_state, get_and_set_attribute);
    if (!(state = checked_state(instance, function, s)))
        return FMUS_ERROR;
    WITH_REPORTED(status, status = f(instance->real, state->real));
    return status;
}

int free_state(void *c, const char *function, int (*f)(void *, void **), void **s)
{
    Instance *instance = instance_of(c);
    State *state;
    int status;
    ADMIT(function, can_get_and_set_state, get_and_set_attribute);
    if (!s || !*s)
        return FMUS_OK;     /* FMI: freeing a NULL state does nothing */
    if (!(state = checked_state(instance, function, *s)))
        return FMUS_ERROR;
    WITH_REPORTED(status, status = f(instance->real, &state->real));
    unlink_state(state);
    *s = NULL;
    return status;
}

int state_size(void *c, const char *function, int (*f)(void *, void *, size_t *), void *s, size_t *n)
{
    Instance *instance = instance_of(c);
    State *state;
    int status;
    ADMIT(function, can_serialize_state, serialize_attribute);
    if (!(state = checked_state(instance, function, s)))
        return FMUS_ERROR;
    WITH_REPORTED(status, status = f(instance->real, state->real, n));
    return status;
}

int serialize_state(void *c, const char *function, int (*f)(void *, void *, void *, size_t), void *s,
                    void *b, size_t n)
{
    Instance *instance = instance_of(c);
    State *state;
    int status;
    ADMIT(function, can_serialize_state, serialize_attribute);
    if (!(state = checked_state(instance, function, s)))
        return FMUS_ERROR;
    WITH_REPORTED(status, status = f(instance->real, state->real, b, n));
    return status;
}

int deserialize_state(void *c, const char *function, int (*f)(void *, const void *, size_t, void **),
                      const void *b, size_t n, void **s)
{
    Instance *instance = instance_of(c);
    void *taken = NULL;
    State *reuse = NULL;
    int status;
    ADMIT(function, can_serialize_state, serialize_attribute);
    if ((status = state_to_fill(instance, function, s, &reuse)) != FMUS_OK)
        return status;
    WITH_REPORTED(status, status = f(instance->real, b, n, &taken));
    return keep_taken(instance, function, s, reuse, taken, status);
}
