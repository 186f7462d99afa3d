/* fmus common: the handles of instances and FMU states (see registry.h). */
#include "registry.h"

#include <stdlib.h>

FmusHandle *fmus_handle_new(FmusRegistry *registry, unsigned magic, void *object)
{
    FmusHandle *handle;
    fmus_lock(&registry->mutex);
    handle = registry->free;
    if (handle)
        registry->free = handle->next_free;
    fmus_unlock(&registry->mutex);
    if (!handle && !(handle = malloc(sizeof *handle)))
        return NULL;
    handle->registry = registry;
    handle->object = object;
    handle->next_free = NULL;
    handle->magic = magic;
    return handle;
}

void fmus_handle_free(FmusRegistry *registry, FmusHandle *handle)
{
    if (!handle)
        return;
    handle->magic = FMUS_DEAD;
    handle->object = NULL;
    fmus_lock(&registry->mutex);
    handle->next_free = registry->free;
    registry->free = handle;
    fmus_unlock(&registry->mutex);
}

void *fmus_handle_object(const FmusRegistry *registry, const void *handle, unsigned magic)
{
    const FmusHandle *h = handle;
    if (!h || h->magic != magic || h->registry != registry)
        return NULL;
    return h->object;
}

