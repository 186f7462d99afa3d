/* fmus standalone: FMU states, and their serialization.
 *
 * An FMU state is a copy of the instance's Snapshot (fmus/runtime/snapshot.py): the values, the
 * clock, the flags, the error state and the model's memory (one plain struct: its bytes are its
 * state). Setting one puts all of it back, as the Python runtime does, and sets a model up that
 * was not yet (a state taken before initialization, set in Initialization or Step Mode). The
 * phase is the instance's own.
 *
 * Serialized, a state is a header (the magic "FMUSTATE", the format version, the FMU's token,
 * the number of variables and the size of the model's memory) and the state's fields in a fixed
 * little-endian layout: its bytes restore it exactly in any instance of this FMU, also in a
 * fresh one or in another process, and bytes of another FMU or build are refused with a message
 * saying which.
 */
#ifndef FMUS_STANDALONE_STATE_H
#define FMUS_STANDALONE_STATE_H

#include <stddef.h>

#include "instance.h"
#include "../common/platform.h"

FMUS_INTERNAL_BEGIN

typedef struct State {
    FmusHandle *handle;             /* the host's */
    Instance *owner;                /* the instance it was taken from: it frees the state left */
    struct State *next;             /* the owner's next live state */
    Snapshot snapshot;
} State;

/* The state behind a host's handle, or NULL if it is none of this FMU's live states. */
State *fmus_state_of(const void *handle);
/* A new state holding the owner's state now (registered with a handle), or NULL (out of memory). */
State *fmus_state_take(Instance *owner);
/* Overwrite `state` with the instance's state now (fmiXGetFMUstate with a state given). */
void fmus_state_retake(Instance *instance, State *state);
/* Put `state` back into the instance (fmiXSetFMUstate). */
void fmus_state_restore(Instance *instance, const State *state);
/* Free the state and its handle. */
void fmus_state_free(State *state);
/* Free every state taken from the instance and not freed (fmiXFreeInstance). */
void fmus_states_free_all(Instance *instance);

/* The bytes of `state` serialized. */
size_t fmus_serialized_size(const Instance *instance, const State *state);
/* Write `state` into bytes (fmus_serialized_size of them). */
void fmus_serialize(const Instance *instance, const State *state, unsigned char *bytes);
/* Read n bytes into `into` (a live state of the instance's FMU): 1, or 0 and why not in `why`
 * ("the 12 bytes ... "), `into` unchanged. */
int fmus_deserialize(const Instance *instance, const unsigned char *bytes, size_t n, State *into, char *why,
                     size_t size);

FMUS_INTERNAL_END

#endif /* FMUS_STANDALONE_STATE_H */
