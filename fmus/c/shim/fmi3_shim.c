/* fmus shim: the native entry point of an FMI 3.0 FMU built by fmus.packaging.
 *
 * Exports every function of FMI 3.0 (fmi3Functions.h: a host such as fmpy binds them all when it
 * loads the library) and forwards the co-simulation ones to pythonfmu3's export library
 * (FMUS_REAL_LIBRARY, beside this library in binaries/x86_64-linux/), with what the FMI 2.0 shim
 * (shim.c) does, from the same core (shim_core.h): the worst status the Python slave reported
 * during a call (fmus_report_status) merged into its result, the getters and the free inputs'
 * setters answered from the slave's values (fmus_attach), the build's Python started in a host
 * without one, pythonfmu3's abort at exit fixed, and the instances and FMU states wrapped and
 * checked. And what pythonfmu3 itself lacks:
 *   - fmi3DoStep: pythonfmu3 leaves *eventHandlingNeeded and *earlyReturn (and *terminateSimulation
 *     unless the slave's result has that attribute) uninitialised: all three are set false first,
 *     *lastSuccessfulTime is t + h after a successful step, t otherwise;
 *   - fmi3EnterInitializationMode: pythonfmu3 drops its arguments (it never calls the slave's
 *     setup_experiment), so during that call the slave asks fmus_experiment for them;
 *   - fmi3InstantiateCoSimulation: the instantiationToken and the resource path are checked (a
 *     plain absolute path, as FMI 3.0 passes it, or a file: URI), logMessage may be NULL (pythonfmu3
 *     calls its logger unchecked: it is given the shim's, which drops messages then);
 *   - the functions pythonfmu3 implements by throwing a C++ exception through its C interface
 *     (std::terminate: the host aborts) - the types other than Float64, Int32, Int64, UInt64,
 *     Boolean and String, clocks, variable dependencies, adjoint derivatives, scheduled execution -
 *     and those of model exchange and scheduled execution (this FMU is co-simulation only) are
 *     answered here: fmi3Error and a message (fmi3OK for a get or set of no value reference);
 *   - the getters and setters of an adapter's (scalar) variables: an nValues that is not
 *     nValueReferences (pythonfmu3 reads and writes it unchecked), see ACCESSOR;
 *   - the mode changes pythonfmu3 accepts in any state: configuration mode for an FMU without
 *     structural parameters, fmi3EnterStepMode without eventModeUsed.
 * Compiled by fmus/packaging/shim.py when an FMU is built (the -D definitions come from there). */

/* FMI 3.0's types (those of fmi3PlatformTypes.h and fmi3FunctionTypes.h, without a header: the core
 * includes Python's first). A check build may include the standard's headers before this file:
 * then theirs are used, and every definition below is checked against its prototype. */
#ifndef fmi3PlatformTypes_h
typedef void *fmi3Instance;
typedef void *fmi3InstanceEnvironment;
typedef void *fmi3FMUState;
typedef unsigned int fmi3ValueReference;   /* uint32_t */
typedef float fmi3Float32;
typedef double fmi3Float64;
typedef signed char fmi3Int8;
typedef unsigned char fmi3UInt8;
typedef short fmi3Int16;
typedef unsigned short fmi3UInt16;
typedef int fmi3Int32;
typedef unsigned int fmi3UInt32;
typedef long fmi3Int64;                    /* int64_t on x86_64 Linux */
typedef unsigned long fmi3UInt64;
typedef _Bool fmi3Boolean;                 /* bool: one byte */
typedef char fmi3Char;
typedef const fmi3Char *fmi3String;
typedef unsigned char fmi3Byte;
typedef const fmi3Byte *fmi3Binary;
typedef _Bool fmi3Clock;
#define fmi3True 1
#define fmi3False 0
#endif
#ifndef fmi3FunctionTypes_h
typedef enum { fmi3OK, fmi3Warning, fmi3Discard, fmi3Error, fmi3Fatal } fmi3Status;
typedef enum {
    fmi3Independent, fmi3Constant, fmi3Fixed, fmi3Tunable, fmi3Discrete, fmi3Dependent
} fmi3DependencyKind;
typedef enum { fmi3IntervalNotYetKnown, fmi3IntervalUnchanged, fmi3IntervalChanged } fmi3IntervalQualifier;
typedef void (*fmi3LogMessageCallback)(fmi3InstanceEnvironment instanceEnvironment, fmi3Status status,
                                       fmi3String category, fmi3String message);
typedef void (*fmi3ClockUpdateCallback)(fmi3InstanceEnvironment instanceEnvironment);
typedef void (*fmi3IntermediateUpdateCallback)(
    fmi3InstanceEnvironment instanceEnvironment, fmi3Float64 intermediateUpdateTime,
    fmi3Boolean intermediateVariableSetRequested, fmi3Boolean intermediateVariableGetAllowed,
    fmi3Boolean intermediateStepFinished, fmi3Boolean canReturnEarly,
    fmi3Boolean *earlyReturnRequested, fmi3Float64 *earlyReturnTime);
typedef void (*fmi3LockPreemptionCallback)();
typedef void (*fmi3UnlockPreemptionCallback)();
#endif

/* What the core needs to know (see shim_core.h) */
typedef fmi3Status Status;
typedef struct {
    fmi3LogMessageCallback log_message;      /* the host's logger, or NULL: nothing is logged */
    fmi3InstanceEnvironment environment;     /* its first argument */
    int event_mode_used;
    int structural;                          /* the FMU has structural parameters */
} Host;
#define FMUS_FREE_STATE "fmi3FreeFMUState"
#define FMUS_TOKEN "instantiationToken"
#define FMUS_CAN_GET_AND_SET "canGetAndSetFMUState"
#define FMUS_CAN_SERIALIZE "canSerializeFMUState"
#define FMUS_HAS_EVENT_MODE "hasEventMode"
#define FMUS_STRUCTURAL_PARAMETER "structuralParameter"

#include "shim_core.h"

/* The core's logger hook: to the host's logMessage, if it gave one. */
static void host_log(const Host *host, const char *name, int status, const char *text)
{
    (void)name;     /* FMI 3.0's logger has no instance name: the host knows its environment */
    if (host && host->log_message)
        host->log_message(host->environment, (fmi3Status)status,
                          status == fmi3Error ? "logStatusError" : "logStatusFatal", text);
}

/* The logger pythonfmu3 gets (it calls its logger without checking it): the instance is its
 * environment; to the host's logMessage, if any. */
static void relay(fmi3InstanceEnvironment environment, fmi3Status status, fmi3String category,
                  fmi3String message)
{
    const Instance *instance = environment;
    if (instance && instance->host.log_message)
        instance->host.log_message(instance->host.environment, status, category, message);
}

/* ---------------------------------------------------------------- the experiment */

/* The arguments of the fmi3EnterInitializationMode call in progress on this thread (active). */
typedef struct {
    int active, tolerance_defined, stop_defined;
    double tolerance, start, stop;
} Experiment;

static __thread Experiment experiment;

/* During fmi3EnterInitializationMode, on its thread: its arguments (where the pointers are not
 * NULL), and 1; else 0. The Python slave calls it (ctypes) to learn its start and stop time. */
EXPORT int fmus_experiment(int *tolerance_defined, double *tolerance, double *start, int *stop_defined,
                           double *stop)
{
    if (!experiment.active)
        return 0;
    if (tolerance_defined)
        *tolerance_defined = experiment.tolerance_defined;
    if (tolerance)
        *tolerance = experiment.tolerance;
    if (start)
        *start = experiment.start;
    if (stop_defined)
        *stop_defined = experiment.stop_defined;
    if (stop)
        *stop = experiment.stop;
    return 1;
}

/* ---------------------------------------------------------------- instantiation */

/* The local path of the resource folder `location`: FMI 3.0's absolute path (trailing separators
 * dropped) or a file: URI (the core's parsing), without a trailing slash. NULL and `why` if none. */
static const char *resource_folder(const char *location, char *path, size_t size, const char **why)
{
    size_t n = strlen(location);
    if (strncasecmp(location, "file:", 5) == 0)
        return local_path(location, path, size, why);
    if (location[0] != '/') {
        *why = "it is neither an absolute path nor a file: URI";
        return NULL;
    }
    if (n >= size) {
        *why = "its path is too long";
        return NULL;
    }
    memcpy(path, location, n + 1);
    while (n > 1 && path[n - 1] == '/')
        path[--n] = '\0';
    if ((*why = misread_by_pythonfmu(path)) != NULL)
        return NULL;
    return path;
}

EXPORT const char *fmi3GetVersion(void) { return "3.0"; }

EXPORT fmi3Instance fmi3InstantiateCoSimulation(
    fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
    fmi3Boolean visible, fmi3Boolean loggingOn, fmi3Boolean eventModeUsed,
    fmi3Boolean earlyReturnAllowed, const fmi3ValueReference requiredIntermediateVariables[],
    size_t nRequiredIntermediateVariables, fmi3InstanceEnvironment instanceEnvironment,
    fmi3LogMessageCallback logMessage, fmi3IntermediateUpdateCallback intermediateUpdate)
{
    typedef fmi3Instance (*instantiate_t)(
        fmi3String, fmi3String, fmi3String, fmi3Boolean, fmi3Boolean, fmi3Boolean, fmi3Boolean,
        const fmi3ValueReference[], size_t, fmi3InstanceEnvironment, fmi3LogMessageCallback,
        fmi3IntermediateUpdateCallback);
    static instantiate_t f;
    char resources[4096], folder[4100], why[8192];
    Description description;
    Host host = {logMessage, instanceEnvironment, eventModeUsed, 0};
    const char *name = instanceName ? instanceName : "", *problem;
    Instance *instance;
    fmi3Instance component;
    if (!f)
        f = (instantiate_t)resolve("fmi3InstantiateCoSimulation");
    if (!f) {
        log_to(&host, name, fmi3Fatal, "%s",
               load_error[0] ? load_error : "fmus shim: fmi3InstantiateCoSimulation not found");
        return NULL;
    }
    if (!instanceName) {
        log_to(&host, name, fmi3Error, "fmi3InstantiateCoSimulation: instanceName is NULL (FMI 3.0 "
               "requires it)");
        return NULL;
    }
    if (!resourcePath || !*resourcePath) {
        log_to(&host, name, fmi3Error, "fmi3InstantiateCoSimulation of '%s': resourcePath is %s: this "
               "FMU needs the path of its resources folder", name, resourcePath ? "empty" : "NULL");
        return NULL;
    }
    if (!resource_folder(resourcePath, resources, sizeof resources, &problem)) {
        log_to(&host, name, fmi3Error, "fmi3InstantiateCoSimulation of '%s': resourcePath \"%s\" is "
               "not the absolute path of a folder (nor a local file URI: file:///path, file:/path or "
               "file://localhost/path): %s", name, resourcePath, problem);
        return NULL;
    }
    if (resources_problem("resourcePath", resourcePath, resources, "instantiationToken",
                          "instantiationToken", instantiationToken, &description, why, sizeof why)) {
        log_to(&host, name, fmi3Error, "fmi3InstantiateCoSimulation of '%s': %s", name, why);
        return NULL;
    }
    if (eventModeUsed && !description.has_event_mode) {
        log_to(&host, name, fmi3Error, "fmi3InstantiateCoSimulation of '%s': eventModeUsed is true, "
               "but this FMU has no event mode (hasEventMode is not \"true\" in its "
               "modelDescription.xml)", name);
        return NULL;
    }
    host.structural = description.has_structural_parameters;
    if (!(instance = new_instance(&host, name, &description))) {
        log_to(&host, name, fmi3Error, "fmi3InstantiateCoSimulation: out of memory");
        return NULL;
    }
    snprintf(folder, sizeof folder, "%s/", resources);   /* FMI 3.0: with a trailing separator */
    ATTACHING(instance, component = f(instanceName, instantiationToken, folder, visible, loggingOn,
                                      eventModeUsed, earlyReturnAllowed, requiredIntermediateVariables,
                                      nRequiredIntermediateVariables, instance, relay,
                                      intermediateUpdate));
    return born(instance, component);
}

/* Co-simulation only: pythonfmu3 would make a co-simulation slave of a model exchange instance,
 * and throws through C for scheduled execution. */
EXPORT fmi3Instance fmi3InstantiateModelExchange(
    fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
    fmi3Boolean visible, fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
    fmi3LogMessageCallback logMessage)
{
    Host host = {logMessage, instanceEnvironment, 0, 0};
    log_to(&host, instanceName ? instanceName : "", fmi3Error, "fmi3InstantiateModelExchange: this FMU "
           "supports co-simulation only (fmi3InstantiateCoSimulation)");
    return NULL;
}

EXPORT fmi3Instance fmi3InstantiateScheduledExecution(
    fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
    fmi3Boolean visible, fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
    fmi3LogMessageCallback logMessage, fmi3ClockUpdateCallback clockUpdate,
    fmi3LockPreemptionCallback lockPreemption, fmi3UnlockPreemptionCallback unlockPreemption)
{
    Host host = {logMessage, instanceEnvironment, 0, 0};
    log_to(&host, instanceName ? instanceName : "", fmi3Error, "fmi3InstantiateScheduledExecution: "
           "this FMU supports co-simulation only (fmi3InstantiateCoSimulation)");
    return NULL;
}

EXPORT void fmi3FreeInstance(fmi3Instance c)
{
    static void (*f)(fmi3Instance);
    if (!f && live(c))
        f = (void (*)(fmi3Instance))resolve("fmi3FreeInstance");
    free_instance(c, "fmi3FreeInstance", f);
}

/* ---------------------------------------------------------------- the forwarded functions */

/* pythonfmu3 copies the category names into std::strings: a NULL one would throw through C */
static int null_category(size_t n, const fmi3String categories[])
{
    size_t i;
    if (n && !categories)
        return 1;
    for (i = 0; i < n; i++)
        if (!categories[i])
            return 1;
    return 0;
}

FORWARD_UNLESS(fmi3SetDebugLogging,
               (fmi3Instance c, fmi3Boolean loggingOn, size_t nCategories, const fmi3String categories[]),
               (c, loggingOn, nCategories, categories),
               null_category(nCategories, categories), "categories (or one of them) is NULL")

EXPORT fmi3Status fmi3EnterInitializationMode(fmi3Instance c, fmi3Boolean toleranceDefined,
                                              fmi3Float64 tolerance, fmi3Float64 startTime,
                                              fmi3Boolean stopTimeDefined, fmi3Float64 stopTime)
{
    Instance *instance = c;
    Experiment outer = experiment;
    fmi3Status status;
    REAL(fmi3EnterInitializationMode, f,
         (fmi3Instance, fmi3Boolean, fmi3Float64, fmi3Float64, fmi3Boolean, fmi3Float64));
    if (!live(instance))
        return not_an_instance("fmi3EnterInitializationMode", instance);
    /* pythonfmu3 passes none of the arguments on: the slave asks fmus_experiment */
    experiment.active = 1;
    experiment.tolerance_defined = toleranceDefined;
    experiment.tolerance = tolerance;
    experiment.start = startTime;
    experiment.stop_defined = stopTimeDefined;
    experiment.stop = stopTime;
    WITH_REPORTED(status, status = f(instance->real, toleranceDefined, tolerance, startTime,
                                     stopTimeDefined, stopTime));
    experiment = outer;
    return status;
}

FORWARD(fmi3ExitInitializationMode, (fmi3Instance c), (c))
FORWARD(fmi3Terminate, (fmi3Instance c), (c))

EXPORT fmi3Status fmi3Reset(fmi3Instance c)
{
    REAL(fmi3Reset, f, (void *));
    return reset(c, "fmi3Reset", f);
}

/* Forwarded: pythonfmu3 only notes the mode (no Python is called, and it accepts any call in any
 * state). Configuration mode is for structural parameters (FMI 3.0: not to be entered by an FMU
 * without them), event mode needs eventModeUsed (and so hasEventMode, checked when the instance
 * was created), and so does fmi3EnterStepMode, which leaves event mode: without eventModeUsed the
 * instance is in step mode from fmi3ExitInitializationMode on. */
#define NO_STRUCTURAL "this FMU has no structural parameters (FMI 3.0 allows configuration mode only " \
    "for an FMU with variables of causality structuralParameter)"
#define NO_EVENT_MODE "the instance was created with eventModeUsed false (FMI 3.0 allows event mode " \
    "only with eventModeUsed true)"
FORWARD_UNLESS(fmi3EnterConfigurationMode, (fmi3Instance c), (c), !instance->host.structural, NO_STRUCTURAL)
FORWARD_UNLESS(fmi3ExitConfigurationMode, (fmi3Instance c), (c), !instance->host.structural, NO_STRUCTURAL)
FORWARD_UNLESS(fmi3EnterStepMode, (fmi3Instance c), (c), !instance->host.event_mode_used,
               NO_EVENT_MODE ": it is in step mode from fmi3ExitInitializationMode on")
FORWARD_UNLESS(fmi3EnterEventMode, (fmi3Instance c), (c), !instance->host.event_mode_used, NO_EVENT_MODE)

/* In event mode only (eventModeUsed): pythonfmu3 calls the slave's update_discrete_states and sets
 * the outputs it finds as attributes of the result, the others are false here first. */
EXPORT fmi3Status fmi3UpdateDiscreteStates(fmi3Instance c, fmi3Boolean *discreteStatesNeedUpdate,
                                           fmi3Boolean *terminateSimulation,
                                           fmi3Boolean *nominalsOfContinuousStatesChanged,
                                           fmi3Boolean *valuesOfContinuousStatesChanged,
                                           fmi3Boolean *nextEventTimeDefined, fmi3Float64 *nextEventTime)
{
    Instance *instance = c;
    fmi3Status status;
    REAL(fmi3UpdateDiscreteStates, f, (fmi3Instance, fmi3Boolean *, fmi3Boolean *, fmi3Boolean *,
                                       fmi3Boolean *, fmi3Boolean *, fmi3Float64 *));
    if (!live(instance))
        return not_an_instance("fmi3UpdateDiscreteStates", instance);
    if (!instance->host.event_mode_used)
        return refuse(instance, "fmi3UpdateDiscreteStates: " NO_EVENT_MODE);
    if (!discreteStatesNeedUpdate || !terminateSimulation || !nominalsOfContinuousStatesChanged ||
        !valuesOfContinuousStatesChanged || !nextEventTimeDefined || !nextEventTime)
        return refuse(instance, "fmi3UpdateDiscreteStates: an output pointer is NULL (FMI 3.0 requires "
                      "all six)");
    *discreteStatesNeedUpdate = *terminateSimulation = *nominalsOfContinuousStatesChanged =
        *valuesOfContinuousStatesChanged = *nextEventTimeDefined = fmi3False;
    *nextEventTime = 0.0;
    WITH_REPORTED(status, status = f(instance->real, discreteStatesNeedUpdate, terminateSimulation,
                                     nominalsOfContinuousStatesChanged, valuesOfContinuousStatesChanged,
                                     nextEventTimeDefined, nextEventTime));
    return status;
}

EXPORT fmi3Status fmi3DoStep(fmi3Instance c, fmi3Float64 currentCommunicationPoint,
                             fmi3Float64 communicationStepSize,
                             fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                             fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation,
                             fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime)
{
    Instance *instance = c;
    fmi3Status status;
    const double t = currentCommunicationPoint, h = communicationStepSize;
    REAL(fmi3DoStep, f, (fmi3Instance, fmi3Float64, fmi3Float64, fmi3Boolean, fmi3Boolean *,
                         fmi3Boolean *, fmi3Boolean *, fmi3Float64 *));
    if (!live(instance))
        return not_an_instance("fmi3DoStep", instance);
    if (!eventHandlingNeeded || !terminateSimulation || !earlyReturn || !lastSuccessfulTime)
        return refuse(instance, "fmi3DoStep: %s is NULL (FMI 3.0 requires the four output pointers)",
                      !eventHandlingNeeded ? "eventHandlingNeeded" : !terminateSimulation ?
                      "terminateSimulation" : !earlyReturn ? "earlyReturn" : "lastSuccessfulTime");
    /* pythonfmu3 sets none of the first and the third, the second only if the slave's result
     * has the attribute terminateSimulation */
    *eventHandlingNeeded = *terminateSimulation = *earlyReturn = fmi3False;
    if (native_step(&instance->values, t, h)) {   /* a step the attached model takes in C */
        *lastSuccessfulTime = t + h;
        return fmi3OK;
    }
    *lastSuccessfulTime = t;
    WITH_REPORTED(status, status = f(instance->real, t, h, noSetFMUStatePriorToCurrentPoint,
                                     eventHandlingNeeded, terminateSimulation, earlyReturn,
                                     lastSuccessfulTime));
    *lastSuccessfulTime = status <= fmi3Warning ? t + h : t;
    return status;
}

/* ---------------------------------------------------------------- getters and setters
 * Float64, Int32 and Boolean scalars (nValues == nValueReferences) are answered by the core's fast
 * path where the attached values allow (see Values), the others forwarded, their arrays checked
 * (pythonfmu3 reads nValueReferences references and nValues values unchecked). fmi3Boolean is a
 * one-byte bool, the store's Booleans are ints (0 or 1): converted.
 * An instance with attached values is an adapter's, whose variables are all scalars: nValues is
 * nValueReferences. A getter's larger nValues is refused (pythonfmu3 would read past the end of
 * the slave's list of values: a crash for Boolean and String, a Python exception left set for the
 * others), a smaller one fills that many values; a setter's other nValues is refused (the slave
 * would set only as many variables as there are values, and say OK). */
#define BYTE_TRUTH(x) (*(const unsigned char *)&(x) != 0)   /* any byte a host stored in a bool */
#define NO_FAST(instance, vr, n, v) 0

FAST_GETTER(fast_get_float64, fmi3Float64, reals, KIND_REAL)
FAST_GETTER(fast_get_int32, fmi3Int32, ints, KIND_INTEGER)
FAST_GETTER(fast_get_boolean, fmi3Boolean, ints, KIND_BOOLEAN)
FAST_SETTER(fast_set_float64, fmi3Float64, reals, KIND_REAL, isfinite, SAME)
FAST_SETTER(fast_set_int32, fmi3Int32, ints, KIND_INTEGER, ANY, SAME)
FAST_SETTER(fast_set_boolean, fmi3Boolean, ints, KIND_BOOLEAN, ANY, BYTE_TRUTH)

#define GETTER_COUNT(nv, nvr) ((nv) > (nvr))     /* what a scalar-only FMU's getter refuses */
#define SETTER_COUNT(nv, nvr) ((nv) != (nvr))

#define ACCESSOR(name, values_type, fast, bad_count)                           \
    EXPORT fmi3Status name(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, \
                           values_type v[], size_t nv)                         \
    {                                                                          \
        Instance *instance = c;                                                \
        fmi3Status status;                                                     \
        REAL(name, f, (fmi3Instance, const fmi3ValueReference[], size_t, values_type[], size_t)); \
        if (!live(instance))                                                   \
            return not_an_instance(#name, instance);                           \
        if (nv == nvr && fast(instance, vr, nvr, v))                           \
            return fmi3OK;                                                     \
        if ((!vr && nvr) || (!v && nv))                                        \
            return refuse(instance, #name ": %s is NULL", !vr && nvr ? "valueReferences" : "values"); \
        if (instance->values.n && bad_count(nv, nvr))                          \
            return refuse(instance, #name ": nValues = %zu for nValueReferences = %zu: every variable " \
                          "of this FMU is a scalar (nValues must be nValueReferences)", nv, nvr); \
        WITH_REPORTED(status, status = f(instance->real, vr, nvr, v, nv));     \
        return status;                                                         \
    }

ACCESSOR(fmi3GetFloat64, fmi3Float64, fast_get_float64, GETTER_COUNT)
ACCESSOR(fmi3GetInt32, fmi3Int32, fast_get_int32, GETTER_COUNT)
ACCESSOR(fmi3GetBoolean, fmi3Boolean, fast_get_boolean, GETTER_COUNT)
ACCESSOR(fmi3GetInt64, fmi3Int64, NO_FAST, GETTER_COUNT)
ACCESSOR(fmi3GetUInt64, fmi3UInt64, NO_FAST, GETTER_COUNT)
ACCESSOR(fmi3GetString, fmi3String, NO_FAST, GETTER_COUNT)
ACCESSOR(fmi3SetFloat64, const fmi3Float64, fast_set_float64, SETTER_COUNT)
ACCESSOR(fmi3SetInt32, const fmi3Int32, fast_set_int32, SETTER_COUNT)
ACCESSOR(fmi3SetBoolean, const fmi3Boolean, fast_set_boolean, SETTER_COUNT)
ACCESSOR(fmi3SetInt64, const fmi3Int64, NO_FAST, SETTER_COUNT)
ACCESSOR(fmi3SetUInt64, const fmi3UInt64, NO_FAST, SETTER_COUNT)
ACCESSOR(fmi3SetString, const fmi3String, NO_FAST, SETTER_COUNT)

/* ---------------------------------------------------------------- FMU states
 * The core's (checks, wrappers, the capabilities canGetAndSetFMUState and canSerializeFMUState)
 * around pythonfmu3's. */
EXPORT fmi3Status fmi3GetFMUState(fmi3Instance c, fmi3FMUState *s)
{
    REAL(fmi3GetFMUState, f, (void *, void **));
    return get_state(c, "fmi3GetFMUState", f, s);
}

EXPORT fmi3Status fmi3SetFMUState(fmi3Instance c, fmi3FMUState s)
{
    REAL(fmi3SetFMUState, f, (void *, void *));
    return set_state(c, "fmi3SetFMUState", f, s);
}

EXPORT fmi3Status fmi3FreeFMUState(fmi3Instance c, fmi3FMUState *s)
{
    REAL(fmi3FreeFMUState, f, (void *, void **));
    return free_state(c, "fmi3FreeFMUState", f, s);
}

EXPORT fmi3Status fmi3SerializedFMUStateSize(fmi3Instance c, fmi3FMUState s, size_t *size)
{
    REAL(fmi3SerializedFMUStateSize, f, (void *, void *, size_t *));
    if (!size && live(c))   /* pythonfmu3 writes it unchecked */
        return refuse(c, "fmi3SerializedFMUStateSize: the pointer to the size is NULL");
    return state_size(c, "fmi3SerializedFMUStateSize", f, s, size);
}

/* pythonfmu3 copies `size` bytes from the serialized state, however long that is: it gets the
 * state's own size (and a smaller buffer is refused). */
EXPORT fmi3Status fmi3SerializeFMUState(fmi3Instance c, fmi3FMUState s, fmi3Byte serializedState[],
                                        size_t size)
{
    size_t needed = 0;
    fmi3Status status;
    REAL(fmi3SerializeFMUState, f, (void *, void *, void *, size_t));
    REAL(fmi3SerializedFMUStateSize, measure, (void *, void *, size_t *));
    status = state_size(c, "fmi3SerializeFMUState", measure, s, &needed);
    if (status > fmi3Warning)
        return status;
    if (size < needed || (!serializedState && needed))
        return refuse(c, "fmi3SerializeFMUState: the buffer (%zu bytes%s) cannot hold the state (%zu "
                      "bytes, fmi3SerializedFMUStateSize)", size, serializedState ? "" : ", NULL", needed);
    return serialize_state(c, "fmi3SerializeFMUState", f, s, serializedState, needed);
}

EXPORT fmi3Status fmi3DeserializeFMUState(fmi3Instance c, const fmi3Byte serializedState[], size_t size,
                                          fmi3FMUState *s)
{
    REAL(fmi3DeserializeFMUState, f, (void *, const void *, size_t, void **));
    if (!serializedState && size && live(c))
        return refuse(c, "fmi3DeserializeFMUState: serializedState is NULL");
    return deserialize_state(c, "fmi3DeserializeFMUState", f, serializedState, size, s);
}

/* ---------------------------------------------------------------- answered here
 * What pythonfmu3 does not implement for a co-simulation FMU: it throws a C++ exception through C
 * for most of these (the host would abort); the others belong to model exchange or scheduled
 * execution. The instance is checked, the call refused with fmi3Error and a message. */
#define REFUSED(name, params, why)                                             \
    EXPORT fmi3Status name params                                              \
    {                                                                          \
        Instance *instance = c;                                                \
        if (!live(instance))                                                   \
            return not_an_instance(#name, instance);                           \
        return refuse(instance, #name ": " why);                               \
    }

/* A get or set of a type pythonfmu3 has no variables of (fmi3OK if it asks for nothing). */
#define NO_TYPE(name, params, type)                                            \
    EXPORT fmi3Status name params                                              \
    {                                                                          \
        Instance *instance = c;                                                \
        if (!live(instance))                                                   \
            return not_an_instance(#name, instance);                           \
        if (nvr == 0)                                                          \
            return fmi3OK;                                                     \
        return refuse(instance, #name ": this FMU has no " type " variables (pythonfmu3 supports "  \
                      "Float64, Int32, Int64, UInt64, Boolean and String only)"); \
    }

#define NO_TYPE_ACCESSORS(get, set, type, c_type)                              \
    NO_TYPE(get, (fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, c_type v[], size_t nv), type) \
    NO_TYPE(set, (fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, const c_type v[], size_t nv), type)

NO_TYPE_ACCESSORS(fmi3GetFloat32, fmi3SetFloat32, "Float32", fmi3Float32)
NO_TYPE_ACCESSORS(fmi3GetInt8, fmi3SetInt8, "Int8", fmi3Int8)
NO_TYPE_ACCESSORS(fmi3GetUInt8, fmi3SetUInt8, "UInt8", fmi3UInt8)
NO_TYPE_ACCESSORS(fmi3GetInt16, fmi3SetInt16, "Int16", fmi3Int16)
NO_TYPE_ACCESSORS(fmi3GetUInt16, fmi3SetUInt16, "UInt16", fmi3UInt16)
NO_TYPE_ACCESSORS(fmi3GetUInt32, fmi3SetUInt32, "UInt32", fmi3UInt32)
NO_TYPE(fmi3GetBinary, (fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, size_t valueSizes[],
                        fmi3Binary v[], size_t nv), "Binary")
NO_TYPE(fmi3SetBinary, (fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                        const size_t valueSizes[], const fmi3Binary v[], size_t nv), "Binary")
NO_TYPE(fmi3GetClock, (fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, fmi3Clock v[]), "Clock")
NO_TYPE(fmi3SetClock, (fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, const fmi3Clock v[]),
        "Clock")

#define NO_DEPENDENCIES "this FMU does not report variable dependencies (pythonfmu3 implements none)"
REFUSED(fmi3GetNumberOfVariableDependencies,
        (fmi3Instance c, fmi3ValueReference valueReference, size_t *nDependencies), NO_DEPENDENCIES)
REFUSED(fmi3GetVariableDependencies,
        (fmi3Instance c, fmi3ValueReference dependent, size_t elementIndicesOfDependent[],
         fmi3ValueReference independents[], size_t elementIndicesOfIndependents[],
         fmi3DependencyKind dependencyKinds[], size_t nDependencies), NO_DEPENDENCIES)

#define NO_DERIVATIVES "this FMU provides no derivatives (pythonfmu3 implements none)"
REFUSED(fmi3GetDirectionalDerivative,
        (fmi3Instance c, const fmi3ValueReference unknowns[], size_t nUnknowns,
         const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[], size_t nSeed,
         fmi3Float64 sensitivity[], size_t nSensitivity), NO_DERIVATIVES)
REFUSED(fmi3GetAdjointDerivative,
        (fmi3Instance c, const fmi3ValueReference unknowns[], size_t nUnknowns,
         const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[], size_t nSeed,
         fmi3Float64 sensitivity[], size_t nSensitivity), NO_DERIVATIVES)
REFUSED(fmi3GetOutputDerivatives,
        (fmi3Instance c, const fmi3ValueReference valueReferences[], size_t nValueReferences,
         const fmi3Int32 orders[], fmi3Float64 values[], size_t nValues), NO_DERIVATIVES)

#define NO_CLOCKS "this FMU has no clocks (pythonfmu3 implements none)"
REFUSED(fmi3GetIntervalDecimal,
        (fmi3Instance c, const fmi3ValueReference valueReferences[], size_t nValueReferences,
         fmi3Float64 intervals[], fmi3IntervalQualifier qualifiers[]), NO_CLOCKS)
REFUSED(fmi3GetIntervalFraction,
        (fmi3Instance c, const fmi3ValueReference valueReferences[], size_t nValueReferences,
         fmi3UInt64 counters[], fmi3UInt64 resolutions[], fmi3IntervalQualifier qualifiers[]), NO_CLOCKS)
REFUSED(fmi3GetShiftDecimal,
        (fmi3Instance c, const fmi3ValueReference valueReferences[], size_t nValueReferences,
         fmi3Float64 shifts[]), NO_CLOCKS)
REFUSED(fmi3GetShiftFraction,
        (fmi3Instance c, const fmi3ValueReference valueReferences[], size_t nValueReferences,
         fmi3UInt64 counters[], fmi3UInt64 resolutions[]), NO_CLOCKS)
REFUSED(fmi3SetIntervalDecimal,
        (fmi3Instance c, const fmi3ValueReference valueReferences[], size_t nValueReferences,
         const fmi3Float64 intervals[]), NO_CLOCKS)
REFUSED(fmi3SetIntervalFraction,
        (fmi3Instance c, const fmi3ValueReference valueReferences[], size_t nValueReferences,
         const fmi3UInt64 counters[], const fmi3UInt64 resolutions[]), NO_CLOCKS)
REFUSED(fmi3SetShiftDecimal,
        (fmi3Instance c, const fmi3ValueReference valueReferences[], size_t nValueReferences,
         const fmi3Float64 shifts[]), NO_CLOCKS)
REFUSED(fmi3SetShiftFraction,
        (fmi3Instance c, const fmi3ValueReference valueReferences[], size_t nValueReferences,
         const fmi3UInt64 counters[], const fmi3UInt64 resolutions[]), NO_CLOCKS)
REFUSED(fmi3EvaluateDiscreteStates, (fmi3Instance c), NO_CLOCKS)

#define SCHEDULED_EXECUTION "scheduled execution only: this FMU supports co-simulation only"
REFUSED(fmi3ActivateModelPartition,
        (fmi3Instance c, fmi3ValueReference clockReference, fmi3Float64 activationTime),
        SCHEDULED_EXECUTION)

#define MODEL_EXCHANGE "model exchange only: this FMU supports co-simulation only"
REFUSED(fmi3EnterContinuousTimeMode, (fmi3Instance c), MODEL_EXCHANGE)
REFUSED(fmi3CompletedIntegratorStep,
        (fmi3Instance c, fmi3Boolean noSetFMUStatePriorToCurrentPoint, fmi3Boolean *enterEventMode,
         fmi3Boolean *terminateSimulation), MODEL_EXCHANGE)
REFUSED(fmi3SetTime, (fmi3Instance c, fmi3Float64 time), MODEL_EXCHANGE)
REFUSED(fmi3SetContinuousStates,
        (fmi3Instance c, const fmi3Float64 continuousStates[], size_t nContinuousStates), MODEL_EXCHANGE)
REFUSED(fmi3GetContinuousStateDerivatives,
        (fmi3Instance c, fmi3Float64 derivatives[], size_t nContinuousStates), MODEL_EXCHANGE)
REFUSED(fmi3GetEventIndicators,
        (fmi3Instance c, fmi3Float64 eventIndicators[], size_t nEventIndicators), MODEL_EXCHANGE)
REFUSED(fmi3GetContinuousStates,
        (fmi3Instance c, fmi3Float64 continuousStates[], size_t nContinuousStates), MODEL_EXCHANGE)
REFUSED(fmi3GetNominalsOfContinuousStates,
        (fmi3Instance c, fmi3Float64 nominals[], size_t nContinuousStates), MODEL_EXCHANGE)
REFUSED(fmi3GetNumberOfEventIndicators, (fmi3Instance c, size_t *nEventIndicators), MODEL_EXCHANGE)
REFUSED(fmi3GetNumberOfContinuousStates, (fmi3Instance c, size_t *nContinuousStates), MODEL_EXCHANGE)
