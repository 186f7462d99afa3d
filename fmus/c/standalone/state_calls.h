/* fmus standalone: the FMU state functions of both FMI versions (fmiXGetFMUstate ..
 * fmiXDeSerializeFMUstate), with the shims' checks of handles and pointers; the FMI entry points
 * (fmi2.c, fmi3.c) pass their own name for the messages. Each takes the host's instance handle
 * `c` and returns the call's status. The states and their bytes are state.c's. */
#ifndef FMUS_STANDALONE_STATE_CALLS_H
#define FMUS_STANDALONE_STATE_CALLS_H

#include <stddef.h>
#include "../common/platform.h"

FMUS_INTERNAL_BEGIN

/* The state of the instance now in *s: a new one, or the state *s overwritten (FMI lets a host
 * pass one to reuse). */
int fmus_get_state(void *c, const char *function, void **s);
int fmus_set_state(void *c, const char *function, void *s);
/* Free *s and set it to NULL (a NULL state: nothing). */
int fmus_free_state(void *c, const char *function, void **s);
int fmus_state_size(void *c, const char *function, void *s, size_t *size);
/* `size_function` is the version's fmiXSerializedFMUstateSize, named where the buffer is too small. */
int fmus_serialize_state(void *c, const char *function, const char *size_function, void *s,
                         unsigned char *bytes, size_t size);
/* The state of the `size` bytes in *s: a new one, or the state *s overwritten. */
int fmus_deserialize_state(void *c, const char *function, const unsigned char *bytes, size_t size, void **s);

FMUS_INTERNAL_END

#endif /* FMUS_STANDALONE_STATE_CALLS_H */
