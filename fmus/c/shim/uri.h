/* fmus shim: the resource location a host passes at instantiation (see uri.c). */
#ifndef FMUS_SHIM_URI_H
#define FMUS_SHIM_URI_H

#include <stddef.h>

/* The local path of the file URI `uri` in `path` (RFC 8089: file:///p, file:/p,
 * file://localhost/p, percent-encoded octets decoded), without a trailing slash; NULL and `why`
 * set if it is none, or a path pythonfmu would misread. */
const char *local_path(const char *uri, char *path, size_t size, const char **why);

/* FMI 3.0's resource path: an absolute path (trailing separators dropped) or a file: URI (as
 * local_path), without a trailing slash; NULL and `why` set if it is neither. */
const char *resource_folder(const char *location, char *path, size_t size, const char **why);

/* NULL if `resources` (the local path of `location`, the argument `argument` of the call) is this
 * FMU's resources folder, else why not (in `why`). */
const char *resources_problem(const char *argument, const char *location, const char *resources,
                              char *why, size_t why_size);

#endif /* FMUS_SHIM_URI_H */
