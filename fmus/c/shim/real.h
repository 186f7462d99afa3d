/* fmus shim: the real library, pythonfmu's (or pythonfmu3's) export library, shipped beside the
 * shim as FMUS_REAL_LIBRARY (see real.c). */
#ifndef FMUS_SHIM_REAL_H
#define FMUS_SHIM_REAL_H

/* Load it, once per process: 1 if it is ready (every function the shim forwards to resolved),
 * else 0, and real_error() says why (also written on stderr). Called by the instantiation
 * functions; a live instance implies a ready library (instances are born from it). */
int real_ready(void);
const char *real_error(void);

/* Defined by the version's unit: look up every function of `library` it forwards to (dlsym) into
 * its table. NULL if all are there, else the name of one that is missing. Called once, by
 * real_ready, before any instance exists. */
const char *resolve_real(void *library);

#endif /* FMUS_SHIM_REAL_H */
