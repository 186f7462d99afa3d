/* fmus shim: the shim's own messages, to the host's logger (see log.c). */
#ifndef FMUS_SHIM_LOG_H
#define FMUS_SHIM_LOG_H

#include <stdarg.h>

#include "wrappers.h"

/* Defined by the version's unit: `text` to the logger in `host` (NULL: none given), as `status`. */
void host_log(const Host *host, const char *name, int status, const char *text);

/* A message (a printf format and its arguments) to the logger of `host`. */
void log_to(const Host *host, const char *name, int status, const char *format, ...)
    __attribute__((format(printf, 4, 5)));

/* Log the message as an error of `instance` and return FMUS_ERROR. */
int refuse(Instance *instance, const char *format, ...) __attribute__((format(printf, 2, 3)));

/* Refuse `function`, which needs the capability `attribute` (of <CoSimulation>). */
int unsupported(Instance *instance, const char *function, const char *attribute);

/* FMUS_ERROR, with a message on stderr: `function` got the handle `c`, which is no live instance. */
int not_an_instance(const char *function, const void *c);

#endif /* FMUS_SHIM_LOG_H */
