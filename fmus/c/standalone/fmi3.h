/* fmus standalone: what the two units of the FMI 3.0 functions share (fmi3.c: instantiation, the
 * life cycle, doStep and FMU states; fmi3_values.c: the getters and setters, and the functions
 * this FMU refuses). */
#ifndef FMUS_STANDALONE_FMI3_H
#define FMUS_STANDALONE_FMI3_H

#include "fmi3Functions.h"

#include "instance.h"

/* The instance of a host's handle, or NULL. */
Instance *fmus_fmi3_live(fmi3Instance c);
/* A call with a handle that is no live instance: said on stderr, fmi3Error. */
fmi3Status fmus_fmi3_not_an_instance(const char *function, fmi3Instance c);
/* The call's own status merged with the worst the layer reported during it. */
fmi3Status fmus_fmi3_leave(const Instance *instance, int status);

/* The instance of `c` for the call `name`, its reported status cleared, or return the refusal. */
#define FMI3_ENTER(name)                                                       \
    Instance *instance = fmus_fmi3_live(c);                                    \
    if (!instance)                                                             \
        return fmus_fmi3_not_an_instance(#name, c);                            \
    instance->reported = FMUS_OK

#endif /* FMUS_STANDALONE_FMI3_H */
