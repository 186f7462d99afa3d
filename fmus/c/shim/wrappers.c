/* fmus shim: the instances and FMU states behind the host's handles (see wrappers.h). */
#include <stdio.h>
#include <stdlib.h>

#include "log.h"
#include "wrappers.h"

/* The handles of this library's instances and states (the common registry: a freed handle is
 * kept dead for reuse, never returned to malloc, so a stale one is safe to check). */
static FmusRegistry registry = FMUS_REGISTRY_INIT;

Instance *instance_of(const void *c)
{
    return fmus_handle_object(&registry, c, FMUS_LIVE_INSTANCE);
}

Instance *new_instance(const Host *host, const char *name)
{
    Instance *instance = malloc(sizeof *instance);
    if (!instance)
        return NULL;
    if (!(instance->handle = fmus_handle_new(&registry, FMUS_LIVE_INSTANCE, instance))) {
        free(instance);
        return NULL;
    }
    instance->real = NULL;
    instance->values.n = 0;
    instance->states = NULL;
    instance->stepped_in_c = 0;
    instance->host = *host;
    snprintf(instance->name, sizeof instance->name, "%s", name);
    return instance;
}

void *born(Instance *instance, void *component)
{
    void *handle = instance->handle;
    if (!component) {
        fmus_handle_free(&registry, instance->handle);
        free(instance);
        return NULL;
    }
    instance->real = component;
    return handle;
}

State *new_state(Instance *owner, void *real_state)
{
    State *state = malloc(sizeof *state);
    if (!state)
        return NULL;
    if (!(state->handle = fmus_handle_new(&registry, FMUS_LIVE_STATE, state))) {
        free(state);
        return NULL;
    }
    state->owner = owner;
    state->real = real_state;
    state->next = owner->states;
    owner->states = state;
    return state;
}

void unlink_state(State *state)
{
    State **link = &state->owner->states;
    while (*link && *link != state)
        link = &(*link)->next;
    if (*link)
        *link = state->next;
    fmus_handle_free(&registry, state->handle);
    free(state);
}

State *checked_state(Instance *instance, const char *function, void *handle)
{
    State *state;
    if (!handle) {
        refuse(instance, "%s: the FMU state is NULL", function);
        return NULL;
    }
    if (!(state = fmus_handle_object(&registry, handle, FMUS_LIVE_STATE))) {
        refuse(instance, "%s: the FMU state was freed (or is no FMU state of this FMU)", function);
        return NULL;
    }
    return state;
}

void free_instance(void *c, const char *function, void (*f)(void *))
{
    Instance *instance = instance_of(c);
    if (!c)
        return;
    if (!instance) {
        not_an_instance(function, c);
        return;
    }
    while (instance->states) {          /* the states the host did not free */
        free_real_state(instance, instance->states->real);
        unlink_state(instance->states);
    }
    fmus_handle_free(&registry, instance->handle);
    instance->values.n = 0;
    f(instance->real);
    free(instance);
}
