/* fmus shim: the FMI 3.0 functions the shim answers itself, for pythonfmu3 cannot.
 *
 * What pythonfmu3 does not implement for a co-simulation FMU: it throws a C++ exception through C
 * for most of these (std::terminate: the host aborts) - the types other than Float64, Int32,
 * Int64, UInt64, Boolean and String, clocks, variable dependencies, adjoint derivatives,
 * scheduled execution -; the others belong to model exchange or scheduled execution (this FMU is
 * co-simulation only). The instance is checked, the call refused with fmi3Error and a message
 * (fmi3OK for a get or set of no value reference). Their other arguments are not read. The list
 * is fmus/c/common/fmi3_unsupported.h, which the standalone FMUs refuse too. */
#include "fmi3Functions.h"
#include "fmi3_unsupported.h"
#include "log.h"
#include "platform.h"
#include "wrappers.h"

#pragma GCC diagnostic ignored "-Wunused-parameter"   /* refused: their arguments are not read */

/* Co-simulation only: pythonfmu3 would make a co-simulation slave of a model exchange instance,
 * and throws through C for scheduled execution. */
static fmi3Instance no_instance(const char *function, fmi3String instanceName,
                                fmi3InstanceEnvironment instanceEnvironment, fmi3LogMessageCallback logMessage)
{
    Host host = {{0}, 0, 0, 0};
    host.log_message = logMessage;
    host.environment = instanceEnvironment;
    log_to(&host, instanceName ? instanceName : "", fmi3Error, "%s: this FMU supports co-simulation only "
           "(fmi3InstantiateCoSimulation)", function);
    return NULL;
}

FMUS_EXPORT fmi3Instance fmi3InstantiateModelExchange(
    fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
    fmi3Boolean visible, fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
    fmi3LogMessageCallback logMessage)
{
    return no_instance("fmi3InstantiateModelExchange", instanceName, instanceEnvironment, logMessage);
}

FMUS_EXPORT fmi3Instance fmi3InstantiateScheduledExecution(
    fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
    fmi3Boolean visible, fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
    fmi3LogMessageCallback logMessage, fmi3ClockUpdateCallback clockUpdate,
    fmi3LockPreemptionCallback lockPreemption, fmi3UnlockPreemptionCallback unlockPreemption)
{
    return no_instance("fmi3InstantiateScheduledExecution", instanceName, instanceEnvironment, logMessage);
}

/* Refused with the list's reason (fmus/c/common/fmi3_unsupported.h), which says what pythonfmu3
 * lacks where it has a part in it. */
#define REFUSED(name, params, why)                                             \
    FMUS_EXPORT fmi3Status name params                                         \
    {                                                                          \
        Instance *instance = instance_of(c);                                   \
        if (!instance)                                                         \
            return not_an_instance(#name, c);                                  \
        return refuse(instance, #name ": " why);                               \
    }
#define UNIMPLEMENTED(name, params, why) REFUSED(name, params, why " (pythonfmu3 implements none)")

/* A get or set of a type pythonfmu3 has no variables of (fmi3OK if it asks for nothing). */
#define NO_TYPE(name, params, type)                                            \
    FMUS_EXPORT fmi3Status name params                                         \
    {                                                                          \
        Instance *instance = instance_of(c);                                   \
        if (!instance)                                                         \
            return not_an_instance(#name, c);                                  \
        if (nvr == 0)                                                          \
            return fmi3OK;                                                     \
        return refuse(instance, #name ": " FMUS_FMI3_NO_TYPE(type) " (pythonfmu3 supports Float64, Int32, " \
                      "Int64, UInt64, Boolean and String only)");              \
    }

FMUS_FMI3_NO_TYPE_ACCESSORS(NO_TYPE)
FMUS_FMI3_UNIMPLEMENTED(UNIMPLEMENTED)
FMUS_FMI3_OTHER_INTERFACES(REFUSED)
