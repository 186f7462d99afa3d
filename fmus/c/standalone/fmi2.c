/* fmus standalone: the FMI 2.0 co-simulation functions of a standalone FMU.
 *
 * Every function the pythonfmu FMUs' FMI 2.0 binary exports (fmus/c/shim/fmi2_shim.c around
 * pythonfmu's library), answered as they answer it: the shim's checks of handles and pointers
 * first (refused with a message on the host's logger, or on stderr without an instance), then
 * the adapter base's behaviour (the layer's units), and pythonfmu's answers to what it does not
 * implement. Where the pythonfmu FMU would crash (a NULL array, a NULL category) this one
 * refuses the call with a message. What differs by design: the FMU state can be serialized
 * (state_calls.c, with the other FMU state functions), the resource location is not used
 * (nothing is read from resources/), and fmi2GetRealStatus's fmi2LastSuccessfulTime is the end
 * of the last step taken.
 */
#include "fmi2Functions.h"

#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include "access.h"
#include "instance.h"
#include "log.h"
#include "state_calls.h"
#include "step.h"

/* The start of the FMI call `name` on the handle `c`: its `instance`, or return fmi2Error. */
#define FMI2_ENTER(name) FMUS_ENTER(name, fmi2Error)

/* ---------------------------------------------------------------- the host's logger */

static void emit(const Instance *instance, int status, const char *category, const char *text)
{
    fmi2CallbackLogger logger = (fmi2CallbackLogger)instance->logger;
    logger(instance->environment, instance->name, (fmi2Status)status, *category ? category : NULL, text);
}

/* A message without an instance: to the host's logger if it gave one, else stderr. */
static void log_to(const fmi2CallbackFunctions *functions, const char *name, const char *format, ...)
{
    char text[FMUS_TEXT_SIZE], escaped[2 * FMUS_TEXT_SIZE];
    va_list args;
    va_start(args, format);
    vsnprintf(text, sizeof text, format, args);
    va_end(args);
    if (!functions || !functions->logger) {
        fmus_log_to_stderr(&fmus_table, "%s", text);
        return;
    }
    fmus_escape_percent(text, escaped, sizeof escaped);
    functions->logger(functions->componentEnvironment, name, fmi2Error, "logStatusError", escaped);
}

/* ---------------------------------------------------------------- life cycle */

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn)
{
    const char *name = instanceName ? instanceName : "";
    Instance *instance;
    (void)fmuResourceLocation;  /* nothing is read from resources/ */
    (void)visible;
    if (!functions || !functions->logger || !instanceName) {
        log_to(functions, name, "fmi2Instantiate: %s is NULL (FMI 2.0 requires it)",
               !instanceName ? "instanceName" : !functions ? "functions" : "functions->logger");
        return NULL;
    }
    if (fmuType != fmi2CoSimulation) {
        log_to(functions, name, "fmi2Instantiate of '%s': fmuType %d: this FMU supports co-simulation "
               "(fmi2CoSimulation = 1) only", name, (int)fmuType);
        return NULL;
    }
    if (!fmuGUID || strcmp(fmuGUID, fmus_table.token) != 0) {
        log_to(functions, name, "fmi2Instantiate of '%s': fmuGUID \"%s\" is not this FMU's GUID \"%s\" "
               "(modelDescription.xml)", name, fmuGUID ? fmuGUID : "(NULL)", fmus_table.token);
        return NULL;
    }
    instance = fmus_instance_new(&fmus_table, 2, instanceName, loggingOn != fmi2False, emit,
                                 (void (*)(void))functions->logger, functions->componentEnvironment);
    if (!instance) {
        log_to(functions, name, "fmi2Instantiate: out of memory");
        return NULL;
    }
    return instance->handle;
}

void fmi2FreeInstance(fmi2Component c)
{
    fmus_instance_release(c, "fmi2FreeInstance");
}

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[])
{
    FMI2_ENTER(fmi2SetDebugLogging);
    return (fmi2Status)fmus_set_debug_logging(instance, "fmi2SetDebugLogging", loggingOn, nCategories, categories);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    FMI2_ENTER(fmi2SetupExperiment);
    (void)toleranceDefined;
    (void)tolerance;
    fmus_setup_experiment(instance, "setupExperiment", startTime, stopTimeDefined != fmi2False, stopTime);
    return (fmi2Status)fmus_leave(instance, FMUS_OK);
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    FMI2_ENTER(fmi2EnterInitializationMode);
    fmus_enter_initialization(instance);
    return (fmi2Status)fmus_leave(instance, FMUS_OK);
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    FMI2_ENTER(fmi2ExitInitializationMode);
    fmus_exit_initialization(instance);
    return (fmi2Status)fmus_leave(instance, FMUS_OK);
}

fmi2Status fmi2Terminate(fmi2Component c)
{
    FMI2_ENTER(fmi2Terminate);
    fmus_terminate(instance);
    return (fmi2Status)fmus_leave(instance, FMUS_OK);
}

fmi2Status fmi2Reset(fmi2Component c)
{
    FMI2_ENTER(fmi2Reset);
    fmus_instance_reset(instance);
    return (fmi2Status)fmus_leave(instance, FMUS_OK);
}

/* ---------------------------------------------------------------- getters and setters */

/* Refuse a NULL array the call would read or write (pythonfmu would crash). */
#define ARRAYS(name, vr, n, value)                                             \
    if ((!(vr) && (n)) || (!(value) && (n)))                                   \
    return (fmi2Status)fmus_refuse(instance, #name ": %s is NULL", !(vr) ? "vr" : "value")

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[])
{
    FMI2_ENTER(fmi2GetReal);
    ARRAYS(fmi2GetReal, vr, nvr, value);
    fmus_get(instance, FMUS_REAL, vr, nvr, value, NULL, nvr);
    return (fmi2Status)fmus_leave(instance, FMUS_OK);
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[])
{
    FMI2_ENTER(fmi2GetInteger);
    ARRAYS(fmi2GetInteger, vr, nvr, value);
    fmus_get(instance, FMUS_INTEGER, vr, nvr, NULL, value, nvr);
    return (fmi2Status)fmus_leave(instance, FMUS_OK);
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[])
{
    FMI2_ENTER(fmi2GetBoolean);
    ARRAYS(fmi2GetBoolean, vr, nvr, value);
    fmus_get(instance, FMUS_BOOLEAN, vr, nvr, NULL, value, nvr);
    return (fmi2Status)fmus_leave(instance, FMUS_OK);
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[])
{
    FMI2_ENTER(fmi2SetReal);
    ARRAYS(fmi2SetReal, vr, nvr, value);
    fmus_set(instance, FMUS_REAL, vr, nvr, value, NULL);
    return (fmi2Status)fmus_leave(instance, FMUS_OK);
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[])
{
    FMI2_ENTER(fmi2SetInteger);
    ARRAYS(fmi2SetInteger, vr, nvr, value);
    fmus_set(instance, FMUS_INTEGER, vr, nvr, NULL, value);
    return (fmi2Status)fmus_leave(instance, FMUS_OK);
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[])
{
    FMI2_ENTER(fmi2SetBoolean);
    ARRAYS(fmi2SetBoolean, vr, nvr, value);
    fmus_set(instance, FMUS_BOOLEAN, vr, nvr, NULL, value);
    return (fmi2Status)fmus_leave(instance, FMUS_OK);
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[])
{
    size_t i;
    FMI2_ENTER(fmi2GetString);
    ARRAYS(fmi2GetString, vr, nvr, value);
    fmus_no_such_type(instance, "getString", "String", vr, nvr);
    for (i = 0; i < nvr; i++)
        value[i] = "";
    return (fmi2Status)fmus_leave(instance, FMUS_OK);
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[])
{
    FMI2_ENTER(fmi2SetString);
    ARRAYS(fmi2SetString, vr, nvr, value);
    fmus_no_such_type(instance, "setString", "String", vr, nvr);
    return (fmi2Status)fmus_leave(instance, FMUS_OK);
}

/* ---------------------------------------------------------------- doStep */

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentFMUState)
{
    int done;
    FMI2_ENTER(fmi2DoStep);
    (void)noSetFMUStatePriorToCurrentFMUState;
    done = fmus_do_step(instance, currentCommunicationPoint, communicationStepSize);
    /* pythonfmu: fmi2Discard for a step not taken, the worse status reported with it */
    instance->last_successful_time = done ? currentCommunicationPoint + communicationStepSize
                                          : currentCommunicationPoint;
    return (fmi2Status)fmus_leave(instance, done ? FMUS_OK : FMUS_DISCARD);
}

/* ---------------------------------------------------------------- FMU states (state_calls.c) */

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s)
{
    return (fmi2Status)fmus_get_state(c, "fmi2GetFMUstate", s);
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s)
{
    return (fmi2Status)fmus_set_state(c, "fmi2SetFMUstate", s);
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s)
{
    return (fmi2Status)fmus_free_state(c, "fmi2FreeFMUstate", s);
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *size)
{
    return (fmi2Status)fmus_state_size(c, "fmi2SerializedFMUstateSize", s, size);
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte serializedState[], size_t size)
{
    return (fmi2Status)fmus_serialize_state(c, "fmi2SerializeFMUstate", "fmi2SerializedFMUstateSize", s,
                                            (unsigned char *)serializedState, size);
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *s)
{
    return (fmi2Status)fmus_deserialize_state(c, "fmi2DeSerializeFMUstate", (const unsigned char *)serializedState,
                                              size, s);
}

/* ---------------------------------------------------------------- the status, and what pythonfmu does not implement */

/* pythonfmu's answer to a function it does not implement: `status`, with its message. */
static fmi2Status not_supported(Instance *instance, int status, const char *category, const char *message)
{
    fmus_log_library(instance, status, category, message);
    return (fmi2Status)status;
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value)
{
    FMI2_ENTER(fmi2GetRealStatus);
    if (s != fmi2LastSuccessfulTime)
        return not_supported(instance, FMUS_DISCARD, "", "Invalid status inquiry for fmi2GetRealStatus");
    if (!value)
        return (fmi2Status)fmus_refuse(instance, "fmi2GetRealStatus: the pointer to the value is NULL");
    *value = instance->last_successful_time;
    return fmi2OK;
}

/* These FMUs never ask to end the simulation (fmus/c/shim/fmi2_shim.c): a discarded step is a
 * step they could not compute, and a master may retry it or stop. */
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value)
{
    FMI2_ENTER(fmi2GetBooleanStatus);
    if (s != fmi2Terminated)
        return not_supported(instance, FMUS_DISCARD, "", "FMI function not supported: fmi2GetBooleanStatus");
    if (!value)
        return (fmi2Status)fmus_refuse(instance, "fmi2GetBooleanStatus: the pointer to the value is NULL");
    *value = fmi2False;
    return fmi2OK;
}

/* A function pythonfmu does not implement at all: `status`, in `category` (its arguments unread). */
#define NOT_SUPPORTED(name, parameters, status, category)                      \
    fmi2Status name parameters                                                 \
    {                                                                          \
        FMI2_ENTER(name);                                                      \
        return not_supported(instance, status, category, "FMI function not supported: " #name); \
    }

#if defined(__GNUC__)
#pragma GCC diagnostic ignored "-Wunused-parameter"   /* the unimplemented functions' parameters */
#endif

NOT_SUPPORTED(fmi2GetDirectionalDerivative,
              (fmi2Component c, const fmi2ValueReference vUnknown_ref[], size_t nUnknown,
               const fmi2ValueReference vKnown_ref[], size_t nKnown, const fmi2Real dvKnown[], fmi2Real dvUnknown[]),
              FMUS_ERROR, "cppfmu")
NOT_SUPPORTED(fmi2SetRealInputDerivatives,
              (fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer order[],
               const fmi2Real value[]), FMUS_ERROR, "cppfmu")
NOT_SUPPORTED(fmi2GetRealOutputDerivatives,
              (fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer order[],
               fmi2Real value[]), FMUS_ERROR, "cppfmu")
NOT_SUPPORTED(fmi2CancelStep, (fmi2Component c), FMUS_ERROR, "")
NOT_SUPPORTED(fmi2GetStatus, (fmi2Component c, const fmi2StatusKind s, fmi2Status *value), FMUS_ERROR, "")
NOT_SUPPORTED(fmi2GetIntegerStatus, (fmi2Component c, const fmi2StatusKind s, fmi2Integer *value), FMUS_DISCARD, "")
NOT_SUPPORTED(fmi2GetStringStatus, (fmi2Component c, const fmi2StatusKind s, fmi2String *value), FMUS_DISCARD, "")
