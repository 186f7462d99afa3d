/* fmus standalone: the FMI 2.0 FMU state functions (fmi2.c has the others): get, set and free a
 * state, and its serialization (state.c), with the shim's checks of handles and pointers. */
#include "fmi2.h"

#include "log.h"
#include "state.h"

/* ---------------------------------------------------------------- FMU states */

/* The live state `s` of a call on `instance`, or NULL (refused with a message). */
static State *checked_state(Instance *instance, const char *function, fmi2FMUstate s)
{
    State *state = fmus_state_of(s);
    if (!s)
        fmus_refuse(instance, "%s: the FMU state is NULL", function);
    else if (!state)
        fmus_refuse(instance, "%s: the FMU state was freed (or is no FMU state of this FMU)", function);
    return state;
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s)
{
    State *state;
    FMI2_ENTER(fmi2GetFMUstate);
    if (!s)
        return (fmi2Status)fmus_refuse(instance, "fmi2GetFMUstate: the pointer to the FMU state is NULL");
    if (*s) {                       /* FMI: the state given is overwritten */
        if (!(state = checked_state(instance, "fmi2GetFMUstate", *s)))
            return fmi2Error;
        fmus_state_retake(instance, state);
        return fmi2OK;
    }
    if (!(state = fmus_state_take(instance)))
        return (fmi2Status)fmus_refuse(instance, "fmi2GetFMUstate: out of memory");
    *s = state->handle;
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s)
{
    State *state;
    FMI2_ENTER(fmi2SetFMUstate);
    if (!(state = checked_state(instance, "fmi2SetFMUstate", s)))
        return fmi2Error;
    fmus_state_restore(instance, state);
    return (fmi2Status)fmus_leave(instance, FMUS_OK);
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s)
{
    State *state;
    FMI2_ENTER(fmi2FreeFMUstate);
    if (!s || !*s)
        return fmi2OK;              /* FMI: freeing a NULL state does nothing */
    if (!(state = checked_state(instance, "fmi2FreeFMUstate", *s)))
        return fmi2Error;
    fmus_state_free(state);
    *s = NULL;
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *size)
{
    State *state;
    FMI2_ENTER(fmi2SerializedFMUstateSize);
    if (!size)
        return (fmi2Status)fmus_refuse(instance, "fmi2SerializedFMUstateSize: the pointer to the size is NULL");
    if (!(state = checked_state(instance, "fmi2SerializedFMUstateSize", s)))
        return fmi2Error;
    *size = fmus_serialized_size(instance, state);
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte serializedState[], size_t size)
{
    State *state;
    size_t needed;
    FMI2_ENTER(fmi2SerializeFMUstate);
    if (!(state = checked_state(instance, "fmi2SerializeFMUstate", s)))
        return fmi2Error;
    needed = fmus_serialized_size(instance, state);
    if (size < needed || !serializedState)
        return (fmi2Status)fmus_refuse(instance, "fmi2SerializeFMUstate: the buffer (%lu bytes%s) cannot hold the "
                                       "state (%lu bytes, fmi2SerializedFMUstateSize)", (unsigned long)size,
                                       serializedState ? "" : ", NULL", (unsigned long)needed);
    fmus_serialize(instance, state, (unsigned char *)serializedState);
    return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *s)
{
    char why[FMUS_TEXT_SIZE];
    State *state;
    FMI2_ENTER(fmi2DeSerializeFMUstate);
    if (!s)
        return (fmi2Status)fmus_refuse(instance, "fmi2DeSerializeFMUstate: the pointer to the FMU state is NULL");
    if (!serializedState && size)
        return (fmi2Status)fmus_refuse(instance, "fmi2DeSerializeFMUstate: serializedState is NULL");
    if (*s) {
        if (!(state = checked_state(instance, "fmi2DeSerializeFMUstate", *s)))
            return fmi2Error;
        if (!fmus_deserialize(instance, (const unsigned char *)serializedState, size, state, why, sizeof why))
            return (fmi2Status)fmus_refuse(instance, "fmi2DeSerializeFMUstate: %s", why);
        return fmi2OK;
    }
    if (!(state = fmus_state_take(instance)))
        return (fmi2Status)fmus_refuse(instance, "fmi2DeSerializeFMUstate: out of memory");
    if (!fmus_deserialize(instance, (const unsigned char *)serializedState, size, state, why, sizeof why)) {
        fmus_state_free(state);
        return (fmi2Status)fmus_refuse(instance, "fmi2DeSerializeFMUstate: %s", why);
    }
    *s = state->handle;
    return fmi2OK;
}
