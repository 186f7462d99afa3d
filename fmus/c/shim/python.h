/* fmus shim: a Python for a host that runs none (see python.c). */
#ifndef FMUS_SHIM_PYTHON_H
#define FMUS_SHIM_PYTHON_H

#include <stddef.h>

/* The environment variables a user sets to start another Python than the build's (python.c). */
#define FMUS_PYTHON_VARIABLE "FMUS_PYTHON"
#define FMUS_LIBPYTHON_VARIABLE "FMUS_LIBPYTHON"

/* Make sure a Python interpreter runs in the process (the host's, or one started here): 0, or -1
 * with the reason in `why` (a whole message). */
int start_python(char *why, size_t size);

#endif /* FMUS_SHIM_PYTHON_H */
