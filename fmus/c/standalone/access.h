/* fmus standalone: the getters and setters, with the checks of fmus/runtime/access.py and
 * fmus/runtime/table.py.
 *
 * A getter brings stale outputs up to date first (even for no value reference, as the Python
 * runtime does), then answers; a wrong value reference is one error naming every wrong one, with
 * the type's default in its place. A setter checks every value (a wrong reference, an output, a
 * fixed parameter once initialized, a value its variable rejects: one message each), then
 * applies all of them or none; tunable parameters set between steps set the model up again with
 * its state kept, and a rule that fails puts the old values back. Value references are read as
 * pythonfmu reads them, as C ints (4294967295 is -1 in the messages).
 */
#ifndef FMUS_STANDALONE_ACCESS_H
#define FMUS_STANDALONE_ACCESS_H

#include <stddef.h>

#include "../common/pytext.h"
#include "instance.h"
#include "../common/platform.h"

FMUS_INTERNAL_BEGIN

/* The values of the n variables vr of `type` (FMUS_REAL into reals, FMUS_INTEGER and
 * FMUS_BOOLEAN into ints, a Boolean as 0 or 1); only the first n_values are written. */
void fmus_get(Instance *instance, int type, const unsigned vr[], size_t n, double *reals, int *ints, size_t n_values);
/* Set the n variables vr of `type` to reals[i] (FMUS_REAL) or ints[i] (a Boolean: true if not 0). */
void fmus_set(Instance *instance, int type, const unsigned vr[], size_t n, const double *reals, const int *ints);

/* A get or set `call` ("getString") of the n value references vr of a `type` ("String") these
 * FMUs have no variables of: an error naming them (versions.py's _no_such_type); nothing if n is 0. */
void fmus_no_such_type(Instance *instance, const char *call, const char *type, const unsigned vr[], size_t n);

/* A value of a variable of `type` (FMUS_REAL, INTEGER, BOOLEAN) as Python writes it: 0.001, 3, True. */
void fmus_put_value(FmusText *t, int type, double value);

/* A value reference as Python sees it (pythonfmu passes it as a C int). */
long fmus_python_vr(unsigned vr);
/* The name of the `kind` ("get" or "set") call of `type` in the instance's FMI version. */
const char *fmus_call_name(const Instance *instance, const char *kind, int type);

FMUS_INTERNAL_END

#endif /* FMUS_STANDALONE_ACCESS_H */
