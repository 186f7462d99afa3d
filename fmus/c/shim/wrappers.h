/* fmus shim: the instance and FMU-state wrappers the host gets instead of pythonfmu's pointers.
 *
 * A call with a freed or foreign handle returns an error instead of crashing: one comparison per
 * call. Freed wrappers are marked dead and kept for reuse (never returned to malloc), so reading a
 * stale handle's magic is always safe; a stale handle reused by a later instance is not detected
 * (FMI leaves such calls undefined). */
#ifndef FMUS_SHIM_WRAPPERS_H
#define FMUS_SHIM_WRAPPERS_H

#include <stddef.h>

#include "fmi2FunctionTypes.h"
#include "fmi3FunctionTypes.h"
#include "values.h"

/* What the builder compiled in from the FMU's modelDescription.xml (fmus/packaging/shim.py): the
 * version's unit defines it from its -D definitions. */
typedef struct {
    const char *token;                  /* the guid (FMI 2.0) or the instantiationToken (FMI 3.0) */
    const char *token_name;             /* "GUID", "instantiationToken" */
    int can_get_and_set_state, can_serialize_state;
    const char *get_and_set_attribute;  /* the capabilities' attributes of <CoSimulation> */
    const char *serialize_attribute;
} Declared;

extern const Declared declared;

/* What the host gave at instantiation, kept in its instance: the logger of the shim's messages,
 * and what the version passes on. */
typedef struct {
    fmi2CallbackFunctions fmi2;         /* FMI 2.0: pythonfmu keeps the pointer it is given: this copy */
    fmi3LogMessageCallback log_message; /* FMI 3.0: the host's logger, or NULL (nothing is logged) */
    fmi3InstanceEnvironment environment;
    int event_mode_used;
} Host;

typedef struct State {
    unsigned magic;
    struct Instance *owner;
    void *real;
    struct State *next;                 /* the owner's next live state, or the next free wrapper */
} State;

typedef struct Instance {
    unsigned magic;
    void *real;
    Values values;                      /* values.n == 0: none attached, everything goes to Python */
    State *states;                      /* live states taken from this instance */
    Host host;
    char name[256];
    struct Instance *next_free;
} Instance;

#define LIVE_INSTANCE 0x494d5546u       /* "FUMI" */

/* 1 if `instance` is a live instance of this FMU. */
static inline int live(const Instance *instance)
{
    return instance && instance->magic == LIVE_INSTANCE;
}

/* A wrapper for a new instance named `name` (a reused one if any), or NULL (out of memory). Not
 * live until `born`. */
Instance *new_instance(const Host *host, const char *name);

/* The instance, live around the real library's `component`, or NULL (the wrapper recycled) if
 * that is NULL. */
Instance *born(Instance *instance, void *component);

/* Free the instance `c` (a handle the host passed to `function`) with the real library's free
 * function `f` (NULL: none), and the states the host did not free. */
void free_instance(void *c, const char *function, void (*f)(void *));

/* A new live state of `owner` around the real library's `real_state`, or NULL (out of memory). */
State *new_state(Instance *owner, void *real_state);

/* Take the live `state` from its owner and keep the wrapper for reuse. */
void unlink_state(State *state);

/* The state argument `handle` of a call on `instance`: a live state, or NULL (refused, logged). */
State *checked_state(Instance *instance, const char *function, void *handle);

/* Defined by the version's unit: the real library's FreeFMUstate on a state it returned. */
void free_real_state(Instance *instance, void *real_state);

#endif /* FMUS_SHIM_WRAPPERS_H */
