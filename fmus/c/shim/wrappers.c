/* fmus shim: the instance and FMU-state wrappers and their registry (see wrappers.h). */
#include <stdio.h>
#include <stdlib.h>

#include "log.h"
#include "platform.h"
#include "wrappers.h"

#define LIVE_STATE 0x53554d46u          /* "FMUS" */
#define DEAD 0u

static FmusMutex registry = FMUS_MUTEX_INITIALIZER;
static Instance *free_instances;
static State *free_states;

/* Keep the wrapper of a freed (or never created) instance for the next one. */
static void recycle_instance(Instance *instance)
{
    fmus_lock(&registry);
    instance->next_free = free_instances;
    free_instances = instance;
    fmus_unlock(&registry);
}

Instance *new_instance(const Host *host, const char *name)
{
    Instance *instance;
    fmus_lock(&registry);
    instance = free_instances;
    if (instance)
        free_instances = instance->next_free;
    fmus_unlock(&registry);
    if (!instance && !(instance = malloc(sizeof *instance)))
        return NULL;
    instance->magic = DEAD;
    instance->values.n = 0;
    instance->host = *host;
    snprintf(instance->name, sizeof instance->name, "%s", name);
    instance->states = NULL;
    return instance;
}

Instance *born(Instance *instance, void *component)
{
    if (!component) {
        recycle_instance(instance);
        return NULL;
    }
    instance->real = component;
    instance->magic = LIVE_INSTANCE;
    return instance;
}

State *new_state(Instance *owner, void *real_state)
{
    State *state;
    fmus_lock(&registry);
    state = free_states;
    if (state)
        free_states = state->next;
    fmus_unlock(&registry);
    if (!state && !(state = malloc(sizeof *state)))
        return NULL;
    state->owner = owner;
    state->real = real_state;
    state->next = owner->states;
    owner->states = state;
    state->magic = LIVE_STATE;
    return state;
}

void unlink_state(State *state)
{
    State **link = &state->owner->states;
    while (*link && *link != state)
        link = &(*link)->next;
    if (*link)
        *link = state->next;
    state->magic = DEAD;
    fmus_lock(&registry);
    state->next = free_states;
    free_states = state;
    fmus_unlock(&registry);
}

State *checked_state(Instance *instance, const char *function, void *handle)
{
    State *state = handle;
    if (!state) {
        refuse(instance, "%s: the FMU state is NULL", function);
        return NULL;
    }
    if (state->magic != LIVE_STATE) {
        refuse(instance, "%s: the FMU state was freed (or is no FMU state of this FMU)", function);
        return NULL;
    }
    return state;
}

void free_instance(void *c, const char *function, void (*f)(void *))
{
    Instance *instance = c;
    if (!c)
        return;
    if (!live(instance)) {
        not_an_instance(function, instance);
        return;
    }
    while (instance->states) {          /* the states the host did not free */
        free_real_state(instance, instance->states->real);
        unlink_state(instance->states);
    }
    instance->magic = DEAD;
    instance->values.n = 0;
    if (f)
        f(instance->real);
    recycle_instance(instance);
}
