/* fmus shim: the native entry point of an FMI 2.0 FMU built by fmus.packaging.
 *
 * Forwards the FMI 2.0 co-simulation API to pythonfmu's export library (FMUS_REAL_LIBRARY, beside
 * this library in binaries/<platform>/), returns the worst status that the Python slave reported
 * during the call (fmus_report_status), answers the getters and the free inputs' setters from the
 * slave's values without entering Python (fmus_attach), and, in a process without Python, first
 * starts the interpreter the FMU was built with (FMUS_LIBPYTHON, FMUS_PYEXE). What it shares with
 * the FMI 3.0 shim (fmi3_shim.c) is in shim_core.h. Compiled by fmus/packaging/shim.py when an FMU is
 * built; the -D definitions above come from there. See that module's docstring. */

/* FMI 2.0's types, before the core (which keeps the host's callbacks in every instance); nothing
 * here needs a header. */
typedef void *fmi2Component;
typedef void *fmi2ComponentEnvironment;
typedef void *fmi2FMUstate;
typedef unsigned int fmi2ValueReference;
typedef double fmi2Real;
typedef int fmi2Integer;
typedef int fmi2Boolean;
typedef char fmi2Char;
typedef const fmi2Char *fmi2String;
typedef char fmi2Byte;
typedef int fmi2Status;      /* fmi2OK .. fmi2Pending = 0 .. 5 */
typedef int fmi2Type;
typedef int fmi2StatusKind;
typedef void (*fmi2CallbackLogger)(fmi2ComponentEnvironment, fmi2String, fmi2Status,
                                   fmi2String, fmi2String, ...);
typedef struct {
    fmi2CallbackLogger logger;
    void *allocateMemory;
    void *freeMemory;
    void *stepFinished;
    fmi2ComponentEnvironment componentEnvironment;
} fmi2CallbackFunctions;

/* What the core needs to know (see shim_core.h) */
typedef fmi2Status Status;
typedef fmi2CallbackFunctions Host;   /* pythonfmu keeps the pointer it is given: the instance's copy */
#define FMUS_FREE_STATE "fmi2FreeFMUstate"
#define FMUS_TOKEN "guid"
#define FMUS_CAN_GET_AND_SET "canGetAndSetFMUstate"
#define FMUS_CAN_SERIALIZE "canSerializeFMUstate"

#include "shim_core.h"

enum { fmi2OK = 0, fmi2Warning = 1, fmi2Error = 3, fmi2Fatal = 4 };
enum { fmi2CoSimulation = 1 };
enum { fmi2False = 0 };
enum { fmi2Terminated = 3 };   /* fmi2StatusKind */

/* The core's logger hook: to the host's logger (a format: '%' escaped), or stderr without one. */
static void host_log(const Host *functions, const char *name, int status, const char *text)
{
    char escaped[4096];
    size_t i, j = 0;
    if (!functions || !functions->logger) {
        fprintf(stderr, "%s\n", text);
        return;
    }
    for (i = 0; text[i] && j + 2 < sizeof escaped; i++) {  /* the host takes it as a format */
        if (text[i] == '%')
            escaped[j++] = '%';
        escaped[j++] = text[i];
    }
    escaped[j] = '\0';
    functions->logger(functions->componentEnvironment, name, status,
                      status == fmi2Error ? "logStatusError" : "logStatusFatal", escaped);
}

/* ---------------------------------------------------------------- fmi2Instantiate's checks */

/* NULL if this FMU may be instantiated so, else why not (in `why`). `resources` gets the path,
 * `description` what modelDescription.xml declares (all capabilities, if it cannot be read). */
static const char *instantiation_problem(fmi2Type fmuType, fmi2String fmuGUID, fmi2String location,
                                         char *resources, size_t size, Description *description,
                                         char *why, size_t why_size)
{
    const char *problem;
    if (fmuType != fmi2CoSimulation) {
        snprintf(why, why_size, "fmuType %d: this FMU supports co-simulation (fmi2CoSimulation = 1) "
                 "only", fmuType);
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
    return resources_problem("fmuResourceLocation", location, resources, "fmuGUID", "GUID", fmuGUID,
                             description, why, why_size);
}

/* ---------------------------------------------------------------- the FMI functions */

EXPORT const char *fmi2GetTypesPlatform(void) { return "default"; }
EXPORT const char *fmi2GetVersion(void) { return "2.0"; }

EXPORT fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType,
                                     fmi2String fmuGUID, fmi2String fmuResourceLocation,
                                     const fmi2CallbackFunctions *functions,
                                     fmi2Boolean visible, fmi2Boolean loggingOn)
{
    typedef fmi2Component (*instantiate_t)(fmi2String, fmi2Type, fmi2String, fmi2String,
                                           const fmi2CallbackFunctions *, fmi2Boolean, fmi2Boolean);
    static instantiate_t f;
    char resources[4096], why[8192];
    Description description;
    const char *name = instanceName ? instanceName : "";
    Instance *instance;
    fmi2Component component;
    if (!f)
        f = (instantiate_t)resolve("fmi2Instantiate");
    if (!f) {
        log_to(functions, name, fmi2Fatal, "%s",
               load_error[0] ? load_error : "fmus shim: fmi2Instantiate not found");
        return NULL;
    }
    if (!functions || !functions->logger || !instanceName) {
        log_to(functions, name, fmi2Error, "fmi2Instantiate: %s is NULL (FMI 2.0 requires it)",
               !instanceName ? "instanceName" : !functions ? "functions" : "functions->logger");
        return NULL;
    }
    if (instantiation_problem(fmuType, fmuGUID, fmuResourceLocation, resources, sizeof resources,
                              &description, why, sizeof why)) {
        log_to(functions, name, fmi2Error, "fmi2Instantiate of '%s': %s", name, why);
        return NULL;
    }
    if (!(instance = new_instance(functions, name, &description))) {
        log_to(functions, name, fmi2Error, "fmi2Instantiate: out of memory");
        return NULL;
    }
    /* pythonfmu's logger keeps the pointer it is given: give it our copy */
    ATTACHING(instance, component = f(instanceName, fmuType, fmuGUID, resources, &instance->host,
                                      visible, loggingOn));
    return born(instance, component);
}

EXPORT void fmi2FreeInstance(fmi2Component c)
{
    static void (*f)(fmi2Component);
    if (!f && live(c))
        f = (void (*)(fmi2Component))resolve("fmi2FreeInstance");
    free_instance(c, "fmi2FreeInstance", f);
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

EXPORT fmi2Status fmi2Reset(fmi2Component c)
{
    REAL(fmi2Reset, f, (void *));
    return reset(c, "fmi2Reset", f);
}

/* The getters and setters: answered by the core's fast path where the attached values allow
 * (see Values), else forwarded to Python. */
FAST_GETTER(fast_get_real, fmi2Real, reals, KIND_REAL)
FAST_GETTER(fast_get_integer, fmi2Integer, ints, KIND_INTEGER)
FAST_GETTER(fast_get_boolean, fmi2Boolean, ints, KIND_BOOLEAN)
FAST_SETTER(fast_set_real, fmi2Real, reals, KIND_REAL, isfinite, SAME)
FAST_SETTER(fast_set_integer, fmi2Integer, ints, KIND_INTEGER, ANY, SAME)
FAST_SETTER(fast_set_boolean, fmi2Boolean, ints, KIND_BOOLEAN, ANY, TRUTH)

#define GETTER(name, type, fast)                                               \
    EXPORT fmi2Status name(fmi2Component c, const fmi2ValueReference vr[], size_t n, type v[]) \
    {                                                                          \
        Instance *instance = c;                                                \
        fmi2Status status;                                                     \
        REAL(name, f, (fmi2Component, const fmi2ValueReference[], size_t, type[])); \
        if (!live(instance))                                                   \
            return not_an_instance(#name, instance);                           \
        if (fast(instance, vr, n, v))                                          \
            return fmi2OK;                                                     \
        WITH_REPORTED(status, status = f(instance->real, vr, n, v));           \
        return status;                                                         \
    }

#define SETTER(name, type, fast)                                               \
    EXPORT fmi2Status name(fmi2Component c, const fmi2ValueReference vr[], size_t n, const type v[]) \
    {                                                                          \
        Instance *instance = c;                                                \
        fmi2Status status;                                                     \
        REAL(name, f, (fmi2Component, const fmi2ValueReference[], size_t, const type[])); \
        if (!live(instance))                                                   \
            return not_an_instance(#name, instance);                           \
        if (fast(instance, vr, n, v))                                          \
            return fmi2OK;                                                     \
        WITH_REPORTED(status, status = f(instance->real, vr, n, v));           \
        return status;                                                         \
    }

GETTER(fmi2GetReal, fmi2Real, fast_get_real)
GETTER(fmi2GetInteger, fmi2Integer, fast_get_integer)
GETTER(fmi2GetBoolean, fmi2Boolean, fast_get_boolean)
SETTER(fmi2SetReal, fmi2Real, fast_set_real)
SETTER(fmi2SetInteger, fmi2Integer, fast_set_integer)
SETTER(fmi2SetBoolean, fmi2Boolean, fast_set_boolean)
FORWARD(fmi2GetString,
        (fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[]),
        (c, vr, n, v))
FORWARD(fmi2SetString,
        (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[]),
        (c, vr, n, v))

/* The FMU state functions: the core's (checks, wrappers, capabilities) around pythonfmu's. */
EXPORT fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s)
{
    REAL(fmi2GetFMUstate, f, (void *, void **));
    return get_state(c, "fmi2GetFMUstate", f, s);
}

EXPORT fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s)
{
    REAL(fmi2SetFMUstate, f, (void *, void *));
    return set_state(c, "fmi2SetFMUstate", f, s);
}

EXPORT fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s)
{
    REAL(fmi2FreeFMUstate, f, (void *, void **));
    return free_state(c, "fmi2FreeFMUstate", f, s);
}

EXPORT fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *n)
{
    REAL(fmi2SerializedFMUstateSize, f, (void *, void *, size_t *));
    return state_size(c, "fmi2SerializedFMUstateSize", f, s, n);
}

EXPORT fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n)
{
    REAL(fmi2SerializeFMUstate, f, (void *, void *, void *, size_t));
    return serialize_state(c, "fmi2SerializeFMUstate", f, s, b, n);
}

EXPORT fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n,
                                          fmi2FMUstate *s)
{
    REAL(fmi2DeSerializeFMUstate, f, (void *, const void *, size_t, void **));
    return deserialize_state(c, "fmi2DeSerializeFMUstate", f, b, n, s);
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
EXPORT fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetPrior)
{
    Instance *instance = c;
    fmi2Status status;
    REAL(fmi2DoStep, f, (fmi2Component, fmi2Real, fmi2Real, fmi2Boolean));
    if (!live(instance))
        return not_an_instance("fmi2DoStep", instance);
    if (native_step(&instance->values, t, h))
        return fmi2OK;
    WITH_REPORTED(status, status = f(instance->real, t, h, noSetPrior));
    return status;
}
FORWARD(fmi2CancelStep, (fmi2Component c), (c))
FORWARD(fmi2GetStatus, (fmi2Component c, const fmi2StatusKind k, fmi2Status *v), (c, k, v))
FORWARD(fmi2GetRealStatus, (fmi2Component c, const fmi2StatusKind k, fmi2Real *v), (c, k, v))
FORWARD(fmi2GetIntegerStatus, (fmi2Component c, const fmi2StatusKind k, fmi2Integer *v), (c, k, v))

/* pythonfmu answers fmi2Terminated with true after any discarded step, which tells a master
   that the FMU asks to end the simulation (FMI 2.0, 4.2.3). These FMUs never ask that: a
   discarded step is a step they could not compute, and a master may retry it or stop. */
EXPORT fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind k, fmi2Boolean *v)
{
    Instance *instance = c;
    fmi2Status status;
    REAL(fmi2GetBooleanStatus, f, (fmi2Component, const fmi2StatusKind, fmi2Boolean *));
    if (!live(instance))
        return not_an_instance("fmi2GetBooleanStatus", instance);
    if (k == fmi2Terminated) {
        if (!v)
            return refuse(instance, "fmi2GetBooleanStatus: the pointer to the value is NULL");
        *v = fmi2False;
        return fmi2OK;
    }
    WITH_REPORTED(status, status = f(instance->real, k, v));
    return status;
}
FORWARD(fmi2GetStringStatus, (fmi2Component c, const fmi2StatusKind k, fmi2String *v), (c, k, v))
