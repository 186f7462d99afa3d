/* fmus standalone: what the two units of the FMI 3.0 functions share (fmi3.c: instantiation, the
 * life cycle, doStep and FMU states; fmi3_values.c: the getters and setters, and the functions
 * this FMU refuses). */
#ifndef FMUS_STANDALONE_FMI3_H
#define FMUS_STANDALONE_FMI3_H

#include "fmi3Functions.h"

#include "instance.h"
#include "../common/platform.h"

FMUS_INTERNAL_BEGIN

/* The start of the FMI call `name` on the handle `c`: its `instance`, or return fmi3Error. */
#define FMI3_ENTER(name) FMUS_ENTER(name, fmi3Error)

FMUS_INTERNAL_END

#endif /* FMUS_STANDALONE_FMI3_H */
