/* fmus shim: the instances and FMU states the host gets handles of instead of pythonfmu's pointers.
 *
 * The handles are those of the common registry (fmus/c/common/registry.h, shared with the
 * standalone runtime): a call with a freed, foreign or NULL handle returns an error and a message
 * instead of crashing. */
#ifndef FMUS_SHIM_WRAPPERS_H
#define FMUS_SHIM_WRAPPERS_H

#include <stddef.h>

#include "fmi2FunctionTypes.h"
#include "fmi3FunctionTypes.h"
#include "registry.h"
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
    FmusHandle *handle;                 /* what the host holds */
    struct Instance *owner;
    void *real;
    struct State *next;                 /* the owner's next live state */
} State;

typedef struct Instance {
    FmusHandle *handle;                 /* what the host holds */
    void *real;
    Values values;                      /* values.n == 0: none attached, everything goes to Python */
    State *states;                      /* live states taken from this instance */
    Host host;
    char name[256];
    /* FMI 2.0's fmi2LastSuccessfulTime of a step the shim took in C, which pythonfmu never sees:
     * stepped_in_c 1 while the last doStep was one (its end in step_end), else pythonfmu answers */
    int stepped_in_c;
    double step_end;
} Instance;

/* The instance behind the handle `c` a host passed, or NULL if that is no live instance of this
 * FMU (NULL, freed, foreign). */
Instance *instance_of(const void *c);

/* A new instance named `name` with its handle, or NULL (out of memory); its real component is
 * set by `born`. */
Instance *new_instance(const Host *host, const char *name);

/* The handle of the instance around the real library's `component`, or NULL (the instance
 * discarded) if that is NULL. */
void *born(Instance *instance, void *component);

/* Free the instance behind `c` (a handle the host passed to `function`) with the real library's
 * free function `f`, and the states the host did not free. */
void free_instance(void *c, const char *function, void (*f)(void *));

/* A new live state of `owner` around the real library's `real_state`, with its handle, or NULL
 * (out of memory). */
State *new_state(Instance *owner, void *real_state);

/* Take the `state` from its owner and free it (its handle is dead from now on). */
void unlink_state(State *state);

/* The state behind the handle `handle` a host passed in a call on `instance`: a live state, or
 * NULL (refused, logged). */
State *checked_state(Instance *instance, const char *function, void *handle);

/* Defined by the version's unit: the real library's FreeFMUstate on a state it returned. */
void free_real_state(Instance *instance, void *real_state);

#endif /* FMUS_SHIM_WRAPPERS_H */
