/* fmus shim: the forwarding of an FMI call to the real library, for the version's unit. It defines
 * before including this file `Status` (its fmiXStatus) and the table `real` of the real library's
 * functions (resolved once, see real.h), a member of the FMI function's name each. */
#ifndef FMUS_SHIM_FORWARD_H
#define FMUS_SHIM_FORWARD_H

#include "log.h"
#include "platform.h"
#include "report.h"
#include "wrappers.h"

/* An FMI function whose first parameter `c` is the instance: checked, refused with the message
 * `...` (a format and its arguments) when `bad`, else forwarded. */
#define FORWARD_UNLESS(name, params, args, bad, ...)                           \
    FMUS_EXPORT Status name params                                             \
    {                                                                          \
        Instance *instance = instance_of(c);                                                \
        Status status;                                                         \
        if (!instance)                                                   \
            return not_an_instance(#name, c);                           \
        if (bad)                                                               \
            return refuse(instance, #name ": " __VA_ARGS__);                   \
        c = instance->real;                                                    \
        WITH_REPORTED(status, status = real.name args);                        \
        return status;                                                         \
    }

/* An FMI function whose first parameter `c` is the instance: checked, then forwarded. */
#define FORWARD(name, params, args) FORWARD_UNLESS(name, params, args, 0, "%s", "")

/* The table's member of the function `name`, and its lookup in `library` (in resolve_real). */
#define REAL_MEMBER(name) name##TYPE *name;
#define REAL_LOOKUP(name)                                                      \
    if (!(real.name = (name##TYPE *)dlsym(library, #name)))                    \
        return #name;

#endif /* FMUS_SHIM_FORWARD_H */
