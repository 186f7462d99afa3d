/* fmus shim: the native entry point of an FMI 2.0 FMU built by fmus.packaging.
 *
 * Forwards the FMI 2.0 co-simulation API to pythonfmu's export library (FMUS_REAL_LIBRARY, beside
 * this library in binaries/<platform>/), returns the worst status that the Python slave reported
 * during the call (report.c), answers the getters and the free inputs' setters from the slave's
 * values without entering Python (values.c, native.c), and, in a process without Python, first
 * starts one (python.c). What it shares with the FMI 3.0 shim (fmi3_shim.c) is in the other units
 * of this folder. Compiled by fmus/packaging/shim.py when an FMU is built, with the -D definitions
 * of what its modelDescription.xml declares:
 *   FMUS_TOKEN                    its guid (a C string)
 *   FMUS_CAN_GET_AND_SET_STATE    canGetAndSetFMUstate (0 or 1)
 *   FMUS_CAN_SERIALIZE_STATE      canSerializeFMUstate (0 or 1)
 * See that module's docstring. */
#include <dlfcn.h>
#include <stdio.h>
#include <string.h>

#include "fmi2Functions.h"

typedef fmi2Status Status;

#include "forward.h"
#include "real.h"
#include "states.h"
#include "uri.h"
#include "values.h"

#if !defined(FMUS_TOKEN) || !defined(FMUS_CAN_GET_AND_SET_STATE) || !defined(FMUS_CAN_SERIALIZE_STATE)
#error "FMUS_TOKEN, FMUS_CAN_GET_AND_SET_STATE and FMUS_CAN_SERIALIZE_STATE must be defined"
#endif

const Declared declared = {FMUS_TOKEN, "GUID", FMUS_CAN_GET_AND_SET_STATE, FMUS_CAN_SERIALIZE_STATE,
                           "canGetAndSetFMUstate", "canSerializeFMUstate"};

/* The functions of pythonfmu's library the shim forwards to: all 32 but the two it answers. */
#define REAL_FUNCTIONS(X)                                                      \
    X(fmi2Instantiate) X(fmi2FreeInstance) X(fmi2SetDebugLogging) X(fmi2SetupExperiment) \
    X(fmi2EnterInitializationMode) X(fmi2ExitInitializationMode) X(fmi2Terminate) X(fmi2Reset) \
    X(fmi2GetReal) X(fmi2GetInteger) X(fmi2GetBoolean) X(fmi2GetString)       \
    X(fmi2SetReal) X(fmi2SetInteger) X(fmi2SetBoolean) X(fmi2SetString)       \
    X(fmi2GetFMUstate) X(fmi2SetFMUstate) X(fmi2FreeFMUstate) X(fmi2SerializedFMUstateSize) \
    X(fmi2SerializeFMUstate) X(fmi2DeSerializeFMUstate) X(fmi2GetDirectionalDerivative) \
    X(fmi2SetRealInputDerivatives) X(fmi2GetRealOutputDerivatives) X(fmi2DoStep) X(fmi2CancelStep) \
    X(fmi2GetStatus) X(fmi2GetRealStatus) X(fmi2GetIntegerStatus) X(fmi2GetBooleanStatus) \
    X(fmi2GetStringStatus)

static struct { REAL_FUNCTIONS(REAL_MEMBER) } real;

const char *resolve_real(void *library)
{
    REAL_FUNCTIONS(REAL_LOOKUP)
    return NULL;
}

void free_real_state(Instance *instance, void *real_state)
{
    if (real_state)
        real.fmi2FreeFMUstate(instance->real, &real_state);
}

/* The core's logger hook: to the host's logger (a format: '%' escaped), or stderr without one. */
void host_log(const Host *host, const char *name, int status, const char *text)
{
    const fmi2CallbackFunctions *functions = &host->fmi2;
    char escaped[4096];
    size_t i, j = 0;
    if (!functions->logger) {
        fprintf(stderr, "%s\n", text);
        return;
    }
    for (i = 0; text[i] && j + 2 < sizeof escaped; i++) {  /* the host takes it as a format */
        if (text[i] == '%')
            escaped[j++] = '%';
        escaped[j++] = text[i];
    }
    escaped[j] = '\0';
    functions->logger(functions->componentEnvironment, name, (fmi2Status)status,
                      status == fmi2Error ? "logStatusError" : "logStatusFatal", escaped);
}

/* ---------------------------------------------------------------- fmi2Instantiate */

/* NULL if this FMU may be instantiated so, else why not (in `why`). `resources` gets the path. */
static const char *instantiation_problem(fmi2Type fmuType, fmi2String fmuGUID, fmi2String location,
                                         char *resources, size_t size, char *why, size_t why_size)
{
    const char *problem;
    if (fmuType != fmi2CoSimulation) {
        snprintf(why, why_size, "fmuType %d: this FMU supports co-simulation (fmi2CoSimulation = 1) "
                 "only", (int)fmuType);
        return why;
    }
    if (!location || !*location) {
        snprintf(why, why_size, "fmuResourceLocation is %s: this FMU needs the URI of its resources "
                 "folder", location ? "empty" : "NULL");
        return why;
    }
    if (!local_path(location, resources, size, &problem)) {
        snprintf(why, why_size, "fmuResourceLocation \"%s\" is not a local file URI "
                 "(file:///path, file:/path or file://localhost/path): %s", location, problem);
        return why;
    }
    if (resources_problem("fmuResourceLocation", location, resources, why, why_size))
        return why;
    if (!fmuGUID || strcmp(fmuGUID, declared.token) != 0) {
        snprintf(why, why_size, "fmuGUID \"%s\" is not this FMU's GUID \"%s\" (modelDescription.xml)",
                 fmuGUID ? fmuGUID : "(NULL)", declared.token);
        return why;
    }
    return NULL;
}

FMUS_EXPORT const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
FMUS_EXPORT const char *fmi2GetVersion(void) { return fmi2Version; }

FMUS_EXPORT fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType,
                                          fmi2String fmuGUID, fmi2String fmuResourceLocation,
                                          const fmi2CallbackFunctions *functions,
                                          fmi2Boolean visible, fmi2Boolean loggingOn)
{
    char resources[4096], why[8192];
    const char *name = instanceName ? instanceName : "";
    Host host;
    Instance *instance;
    fmi2Component component;
    memset(&host, 0, sizeof host);
    if (functions)
        host.fmi2 = *functions;
    if (!real_ready()) {
        log_to(&host, name, fmi2Fatal, "%s", real_error());
        return NULL;
    }
    if (!functions || !functions->logger || !instanceName) {
        log_to(&host, name, fmi2Error, "fmi2Instantiate: %s is NULL (FMI 2.0 requires it)",
               !instanceName ? "instanceName" : !functions ? "functions" : "functions->logger");
        return NULL;
    }
    if (instantiation_problem(fmuType, fmuGUID, fmuResourceLocation, resources, sizeof resources,
                              why, sizeof why)) {
        log_to(&host, name, fmi2Error, "fmi2Instantiate of '%s': %s", name, why);
        return NULL;
    }
    if (!(instance = new_instance(&host, name))) {
        log_to(&host, name, fmi2Error, "fmi2Instantiate: out of memory");
        return NULL;
    }
    /* pythonfmu's logger keeps the pointer it is given: give it the instance's copy */
    ATTACHING(&instance->values, component = real.fmi2Instantiate(instanceName, fmuType, fmuGUID, resources,
                                                                  &instance->host.fmi2, visible, loggingOn));
    if (!component)
        log_to(&host, name, fmi2Error, "fmi2Instantiate of '%s': pythonfmu could not create the Python "
               "slave%s", name, loggingOn ? " (its messages are above)" : " (instantiate with loggingOn "
               "for pythonfmu's messages)");
    return born(instance, component);
}

FMUS_EXPORT void fmi2FreeInstance(fmi2Component c)
{
    free_instance(c, "fmi2FreeInstance", real.fmi2FreeInstance);
}

FORWARD(fmi2SetDebugLogging,
        (fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cat[]),
        (c, on, n, cat))
FORWARD(fmi2SetupExperiment,
        (fmi2Component c, fmi2Boolean td, fmi2Real tol, fmi2Real t0, fmi2Boolean sd, fmi2Real t1),
        (c, td, tol, t0, sd, t1))
FORWARD(fmi2EnterInitializationMode, (fmi2Component c), (c))
FORWARD(fmi2ExitInitializationMode, (fmi2Component c), (c))
FORWARD(fmi2Terminate, (fmi2Component c), (c))

/* pythonfmu's Reset creates a new Python slave, whose values are attached. */
FMUS_EXPORT fmi2Status fmi2Reset(fmi2Component c)
{
    Instance *instance = instance_of(c);
    fmi2Status status;
    if (!instance)
        return not_an_instance("fmi2Reset", c);
    instance->stepped_in_c = 0;
    ATTACHING(&instance->values, WITH_REPORTED(status, status = real.fmi2Reset(instance->real)));
    return status;
}

/* The getters and setters: answered by the fast path where the attached values allow (see
 * values.h), else forwarded to Python. */
#define ACCESSOR(name, values_type, fast)                                      \
    FMUS_EXPORT fmi2Status name(fmi2Component c, const fmi2ValueReference vr[], size_t n, values_type v[]) \
    {                                                                          \
        Instance *instance = instance_of(c);                                                \
        fmi2Status status;                                                     \
        if (!instance)                                                   \
            return not_an_instance(#name, c);                           \
        if (fast)                                                              \
            return fmi2OK;                                                     \
        WITH_REPORTED(status, status = real.name(instance->real, vr, n, v));   \
        return status;                                                         \
    }

ACCESSOR(fmi2GetReal, fmi2Real, fast_get_reals(&instance->values, vr, n, v))
ACCESSOR(fmi2GetInteger, fmi2Integer, fast_get_ints(&instance->values, KIND_INTEGER, vr, n, v))
ACCESSOR(fmi2GetBoolean, fmi2Boolean, fast_get_ints(&instance->values, KIND_BOOLEAN, vr, n, v))
ACCESSOR(fmi2SetReal, const fmi2Real, fast_set_reals(&instance->values, vr, n, v))
ACCESSOR(fmi2SetInteger, const fmi2Integer, fast_set_ints(&instance->values, KIND_INTEGER, vr, n, v))
ACCESSOR(fmi2SetBoolean, const fmi2Boolean, fast_set_ints(&instance->values, KIND_BOOLEAN, vr, n, v))
FORWARD(fmi2GetString,
        (fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[]),
        (c, vr, n, v))
FORWARD(fmi2SetString,
        (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[]),
        (c, vr, n, v))

/* The FMU state functions: states.c's (checks, wrappers, capabilities) around pythonfmu's. */
static int get_real(void *c, void **s) { return real.fmi2GetFMUstate(c, s); }
static int set_real(void *c, void *s) { return real.fmi2SetFMUstate(c, s); }
static int free_real(void *c, void **s) { return real.fmi2FreeFMUstate(c, s); }
static int size_real(void *c, void *s, size_t *n) { return real.fmi2SerializedFMUstateSize(c, s, n); }
static int serialize_real(void *c, void *s, void *b, size_t n) { return real.fmi2SerializeFMUstate(c, s, b, n); }
static int deserialize_real(void *c, const void *b, size_t n, void **s)
{
    return real.fmi2DeSerializeFMUstate(c, b, n, s);
}

FMUS_EXPORT fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s)
{
    return get_state(c, "fmi2GetFMUstate", get_real, s);
}

FMUS_EXPORT fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s)
{
    return set_state(c, "fmi2SetFMUstate", set_real, s);
}

FMUS_EXPORT fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s)
{
    return free_state(c, "fmi2FreeFMUstate", free_real, s);
}

FMUS_EXPORT fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *n)
{
    return state_size(c, "fmi2SerializedFMUstateSize", size_real, s, n);
}

FMUS_EXPORT fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n)
{
    return serialize_state(c, "fmi2SerializeFMUstate", serialize_real, s, b, n);
}

FMUS_EXPORT fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n, fmi2FMUstate *s)
{
    return deserialize_state(c, "fmi2DeSerializeFMUstate", deserialize_real, b, n, s);
}

FORWARD(fmi2GetDirectionalDerivative,
        (fmi2Component c, const fmi2ValueReference u[], size_t nu,
         const fmi2ValueReference z[], size_t nz, const fmi2Real dz[], fmi2Real du[]),
        (c, u, nu, z, nz, dz, du))
FORWARD(fmi2SetRealInputDerivatives,
        (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer order[],
         const fmi2Real v[]),
        (c, vr, n, order, v))
FORWARD(fmi2GetRealOutputDerivatives,
        (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer order[], fmi2Real v[]),
        (c, vr, n, order, v))

/* A step the attached model can take in C is taken there (see native_step), any other goes to
 * Python. */
FMUS_EXPORT fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetPrior)
{
    Instance *instance = instance_of(c);
    fmi2Status status;
    if (!instance)
        return not_an_instance("fmi2DoStep", c);
    if (native_step(&instance->values, t, h)) {
        instance->stepped_in_c = 1;
        instance->step_end = t + h;   /* what pythonfmu answers after a step of its own */
        return fmi2OK;
    }
    instance->stepped_in_c = 0;
    WITH_REPORTED(status, status = real.fmi2DoStep(instance->real, t, h, noSetPrior));
    return status;
}
FORWARD(fmi2CancelStep, (fmi2Component c), (c))
FORWARD(fmi2GetStatus, (fmi2Component c, const fmi2StatusKind k, fmi2Status *v), (c, k, v))
/* fmi2LastSuccessfulTime after a step the shim took in C: its end, as pythonfmu says after its own. */
FMUS_EXPORT fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind k, fmi2Real *v)
{
    Instance *instance = instance_of(c);
    fmi2Status status;
    if (!instance)
        return not_an_instance("fmi2GetRealStatus", c);
    if (k == fmi2LastSuccessfulTime && instance->stepped_in_c) {
        if (!v)
            return refuse(instance, "fmi2GetRealStatus: the pointer to the value is NULL");
        *v = instance->step_end;
        return fmi2OK;
    }
    WITH_REPORTED(status, status = real.fmi2GetRealStatus(instance->real, k, v));
    return status;
}
FORWARD(fmi2GetIntegerStatus, (fmi2Component c, const fmi2StatusKind k, fmi2Integer *v), (c, k, v))

/* pythonfmu answers fmi2Terminated with true after any discarded step, which tells a master
   that the FMU asks to end the simulation (FMI 2.0, 4.2.3). These FMUs never ask that: a
   discarded step is a step they could not compute, and a master may retry it or stop. */
FMUS_EXPORT fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind k, fmi2Boolean *v)
{
    Instance *instance = instance_of(c);
    fmi2Status status;
    if (!instance)
        return not_an_instance("fmi2GetBooleanStatus", c);
    if (k == fmi2Terminated) {
        if (!v)
            return refuse(instance, "fmi2GetBooleanStatus: the pointer to the value is NULL");
        *v = fmi2False;
        return fmi2OK;
    }
    WITH_REPORTED(status, status = real.fmi2GetBooleanStatus(instance->real, k, v));
    return status;
}
FORWARD(fmi2GetStringStatus, (fmi2Component c, const fmi2StatusKind k, fmi2String *v), (c, k, v))
