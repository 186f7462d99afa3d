/* fmus standalone: what the two units of the FMI 2.0 functions share (fmi2.c: instantiation, the
 * life cycle, the getters and setters, doStep and the status functions; fmi2_states.c: FMU states
 * and their serialization). */
#ifndef FMUS_STANDALONE_FMI2_H
#define FMUS_STANDALONE_FMI2_H

#include "fmi2Functions.h"

#include "instance.h"

/* The start of the FMI call `name` on the handle `c`: its `instance`, or return fmi2Error. */
#define FMI2_ENTER(name) FMUS_ENTER(name, fmi2Error)

#endif /* FMUS_STANDALONE_FMI2_H */
