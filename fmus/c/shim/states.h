/* fmus shim: the FMU state functions around the real library's (see states.c). Each takes the
 * instance handle `c` the host passed to `function` and the real library's function `f`, as the
 * version's unit adapts it (an int status), and returns the call's status. */
#ifndef FMUS_SHIM_STATES_H
#define FMUS_SHIM_STATES_H

#include <stddef.h>

int get_state(void *c, const char *function, int (*f)(void *, void **), void **s);
int set_state(void *c, const char *function, int (*f)(void *, void *), void *s);
int free_state(void *c, const char *function, int (*f)(void *, void **), void **s);
int state_size(void *c, const char *function, int (*f)(void *, void *, size_t *), void *s, size_t *n);
int serialize_state(void *c, const char *function, int (*f)(void *, void *, void *, size_t), void *s,
                    void *b, size_t n);
int deserialize_state(void *c, const char *function, int (*f)(void *, const void *, size_t, void **),
                      const void *b, size_t n, void **s);

#endif /* FMUS_SHIM_STATES_H */
