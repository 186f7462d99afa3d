/* fmus standalone: the FMU state functions of both FMI versions (see state_calls.h). */
#include "state_calls.h"

#include "log.h"
#include "state.h"

/* The live state `s` of a call on `instance`, or NULL (refused with a message). */
static State *checked_state(Instance *instance, const char *function, void *s)
{
    State *state = fmus_state_of(s);
    if (!s)
        fmus_refuse(instance, "%s: the FMU state is NULL", function);
    else if (!state)
        fmus_refuse(instance, "%s: the FMU state was freed (or is no FMU state of this FMU)", function);
    return state;
}

int fmus_get_state(void *c, const char *function, void **s)
{
    State *state;
    FMUS_ENTER_AS(function, FMUS_ERROR);
    if (!s)
        return fmus_refuse(instance, "%s: the pointer to the FMU state is NULL", function);
    if (*s) {                       /* FMI: the state given is overwritten */
        if (!(state = checked_state(instance, function, *s)))
            return FMUS_ERROR;
        fmus_state_retake(instance, state);
        return FMUS_OK;
    }
    if (!(state = fmus_state_take(instance)))
        return fmus_refuse(instance, "%s: out of memory", function);
    *s = state->handle;
    return FMUS_OK;
}

int fmus_set_state(void *c, const char *function, void *s)
{
    State *state;
    FMUS_ENTER_AS(function, FMUS_ERROR);
    if (!(state = checked_state(instance, function, s)))
        return FMUS_ERROR;
    fmus_state_restore(instance, state);
    return fmus_leave(instance, FMUS_OK);
}

int fmus_free_state(void *c, const char *function, void **s)
{
    State *state;
    FMUS_ENTER_AS(function, FMUS_ERROR);
    if (!s || !*s)
        return FMUS_OK;             /* FMI: freeing a NULL state does nothing */
    if (!(state = checked_state(instance, function, *s)))
        return FMUS_ERROR;
    fmus_state_free(state);
    *s = NULL;
    return FMUS_OK;
}

int fmus_state_size(void *c, const char *function, void *s, size_t *size)
{
    State *state;
    FMUS_ENTER_AS(function, FMUS_ERROR);
    if (!size)
        return fmus_refuse(instance, "%s: the pointer to the size is NULL", function);
    if (!(state = checked_state(instance, function, s)))
        return FMUS_ERROR;
    *size = fmus_serialized_size(instance, state);
    return FMUS_OK;
}

int fmus_serialize_state(void *c, const char *function, const char *size_function, void *s,
                         unsigned char *bytes, size_t size)
{
    State *state;
    size_t needed;
    FMUS_ENTER_AS(function, FMUS_ERROR);
    if (!(state = checked_state(instance, function, s)))
        return FMUS_ERROR;
    needed = fmus_serialized_size(instance, state);
    if (size < needed || !bytes)
        return fmus_refuse(instance, "%s: the buffer (%lu bytes%s) cannot hold the state (%lu bytes, %s)", function,
                           (unsigned long)size, bytes ? "" : ", NULL", (unsigned long)needed, size_function);
    fmus_serialize(instance, state, bytes);
    return FMUS_OK;
}

int fmus_deserialize_state(void *c, const char *function, const unsigned char *bytes, size_t size, void **s)
{
    char why[FMUS_TEXT_SIZE];
    State *state;
    FMUS_ENTER_AS(function, FMUS_ERROR);
    if (!s)
        return fmus_refuse(instance, "%s: the pointer to the FMU state is NULL", function);
    if (!bytes && size)
        return fmus_refuse(instance, "%s: serializedState is NULL", function);
    if (!*s)                        /* a new state, else *s overwritten (as fmus_get_state's) */
        state = fmus_state_take(instance);
    else if (!(state = checked_state(instance, function, *s)))
        return FMUS_ERROR;
    if (!state)
        return fmus_refuse(instance, "%s: out of memory", function);
    if (!fmus_deserialize(instance, bytes, size, state, why, sizeof why)) {
        if (!*s)
            fmus_state_free(state);
        return fmus_refuse(instance, "%s: %s", function, why);
    }
    *s = state->handle;
    return FMUS_OK;
}
