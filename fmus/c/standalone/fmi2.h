/* fmus standalone: what the two units of the FMI 2.0 functions share (fmi2.c: instantiation, the
 * life cycle, the getters and setters, doStep and the status functions; fmi2_states.c: FMU states
 * and their serialization). */
#ifndef FMUS_STANDALONE_FMI2_H
#define FMUS_STANDALONE_FMI2_H

#include "fmi2Functions.h"

#include "instance.h"

/* The instance of a host's handle, or NULL. */
Instance *fmus_fmi2_live(fmi2Component c);
/* A call with a handle that is no live instance: said on stderr, fmi2Error. */
fmi2Status fmus_fmi2_not_an_instance(const char *function, fmi2Component c);
/* The call's own status merged with the worst the layer reported during it. */
fmi2Status fmus_fmi2_leave(const Instance *instance, int status);

/* The instance of `c` for the call `name`, its reported status cleared, or return the refusal. */
#define FMI2_ENTER(name)                                                       \
    Instance *instance = fmus_fmi2_live(c);                                    \
    if (!instance)                                                             \
        return fmus_fmi2_not_an_instance(#name, c);                            \
    instance->reported = FMUS_OK

#endif /* FMUS_STANDALONE_FMI2_H */
