/* fmus common: the handles a host holds (instances and FMU states), checked on every call.
 *
 * A host gets an FmusHandle, not the object behind it: a call with a freed, foreign or NULL
 * handle is answered with an error, never a crash (one comparison per call). A handle is live
 * while its magic is the kind's and its registry is this library's (a handle of another FMU's
 * library, which has its own registry, is foreign even where its magic matches). A freed handle
 * is marked dead and kept on the registry's free list for the next one, never returned to
 * malloc, so reading a stale handle's magic is always safe. A stale handle that a later object
 * has taken again is not detected (FMI leaves calls with freed handles undefined).
 *
 * The registry is the only global state of a library; its free list is guarded by its mutex,
 * so instances may be made and freed from any thread. An object is used by one thread at a
 * time (FMI's rule), so checking a handle takes no lock.
 */
#ifndef FMUS_COMMON_REGISTRY_H
#define FMUS_COMMON_REGISTRY_H

#include "platform.h"

FMUS_INTERNAL_BEGIN

/* The magic of a live handle of each kind, and of a freed one */
#define FMUS_LIVE_INSTANCE 0x494d5546u   /* "FUMI" */
#define FMUS_LIVE_STATE 0x53554d46u      /* "FMUS" */
#define FMUS_DEAD 0u

typedef struct FmusRegistry FmusRegistry;

typedef struct FmusHandle {
    unsigned magic;
    const FmusRegistry *registry;   /* whose handle it is */
    void *object;
    struct FmusHandle *next_free;
} FmusHandle;

struct FmusRegistry {
    FmusMutex mutex;
    FmusHandle *free;               /* freed handles, for reuse */
};

#define FMUS_REGISTRY_INIT {FMUS_MUTEX_INIT, NULL}

/* A live handle of kind `magic` for `object` (a freed one reused if there is one), or NULL if
 * out of memory. */
FmusHandle *fmus_handle_new(FmusRegistry *registry, unsigned magic, void *object);

/* Mark `handle` dead and keep it for reuse (NULL: nothing). */
void fmus_handle_free(FmusRegistry *registry, FmusHandle *handle);

/* The object of `handle` if it is a live handle of kind `magic` of `registry`, else NULL. */
void *fmus_handle_object(const FmusRegistry *registry, const void *handle, unsigned magic);

FMUS_INTERNAL_END

#endif /* FMUS_COMMON_REGISTRY_H */
