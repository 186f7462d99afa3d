/* fmus shim: the native entry point of an FMI 3.0 FMU built by fmus.packaging.
 *
 * Exports every function of FMI 3.0 (fmi3Functions.h: a host such as fmpy binds them all when it
 * loads the library; those pythonfmu3 cannot answer are in fmi3_refused.c) and forwards the
 * co-simulation ones to pythonfmu3's export library (FMUS_REAL_LIBRARY, beside this library in
 * binaries/x86_64-linux/), with what the FMI 2.0 shim (fmi2_shim.c) does, from the same units:
 * the worst status the Python slave reported during a call merged into its result, the getters
 * and the free inputs' setters answered from the slave's values, a Python started in a host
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
 *   - the getters and setters of an adapter's (scalar) variables: an nValues that is not
 *     nValueReferences (pythonfmu3 reads and writes it unchecked), see ACCESSOR;
 *   - the mode changes pythonfmu3 accepts in any state: configuration mode for an FMU without
 *     structural parameters, fmi3EnterStepMode without eventModeUsed.
 * Compiled by fmus/packaging/shim.py when an FMU is built, with the -D definitions of what its
 * modelDescription.xml declares:
 *   FMUS_TOKEN                        its instantiationToken (a C string)
 *   FMUS_CAN_GET_AND_SET_STATE        canGetAndSetFMUState (0 or 1)
 *   FMUS_CAN_SERIALIZE_STATE          canSerializeFMUState (0 or 1)
 *   FMUS_HAS_EVENT_MODE               hasEventMode (0 or 1)
 *   FMUS_HAS_STRUCTURAL_PARAMETERS    1 if a variable has causality "structuralParameter" */
#include <dlfcn.h>
#include <stdio.h>
#include <string.h>

#include "fmi3_real.h"
#include "forward.h"
#include "real.h"
#include "uri.h"
#include "values.h"

#if !defined(FMUS_TOKEN) || !defined(FMUS_CAN_GET_AND_SET_STATE) || !defined(FMUS_CAN_SERIALIZE_STATE) || \
    !defined(FMUS_HAS_EVENT_MODE) || !defined(FMUS_HAS_STRUCTURAL_PARAMETERS)
#error "FMUS_TOKEN, FMUS_CAN_GET_AND_SET_STATE, FMUS_CAN_SERIALIZE_STATE, FMUS_HAS_EVENT_MODE and FMUS_HAS_STRUCTURAL_PARAMETERS must be defined"
#endif

const Declared declared = {FMUS_TOKEN, "instantiationToken", FMUS_CAN_GET_AND_SET_STATE,
                           FMUS_CAN_SERIALIZE_STATE, "canGetAndSetFMUState", "canSerializeFMUState"};

Fmi3Real real;

const char *resolve_real(void *library)
{
    REAL_FUNCTIONS(REAL_LOOKUP)
    return NULL;
}

void free_real_state(Instance *instance, void *real_state)
{
    if (real_state)
        real.fmi3FreeFMUState(instance->real, &real_state);
}

/* The core's logger hook: to the host's logMessage, if it gave one. */
void host_log(const Host *host, const char *name, int status, const char *text)
{
    (void)name;     /* FMI 3.0's logger has no instance name: the host knows its environment */
    if (host->log_message)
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

static FMUS_THREAD_LOCAL Experiment experiment;

/* During fmi3EnterInitializationMode, on its thread: its arguments (where the pointers are not
 * NULL), and 1; else 0. The Python slave calls it (ctypes) to learn its start and stop time. */
FMUS_EXPORT int fmus_experiment(int *tolerance_defined, double *tolerance, double *start, int *stop_defined,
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

FMUS_EXPORT const char *fmi3GetVersion(void) { return fmi3Version; }

/* NULL if this FMU may be instantiated so, else why not (in `why`). `resources` gets the path. */
static const char *instantiation_problem(fmi3String token, fmi3String resourcePath, fmi3Boolean eventModeUsed,
                                         char *resources, size_t size, char *why, size_t why_size)
{
    const char *problem;
    if (!resourcePath || !*resourcePath) {
        snprintf(why, why_size, "resourcePath is %s: this FMU needs the path of its resources folder",
                 resourcePath ? "empty" : "NULL");
        return why;
    }
    if (!resource_folder(resourcePath, resources, size, &problem)) {
        snprintf(why, why_size, "resourcePath \"%s\" is not the absolute path of a folder (nor a local "
                 "file URI: file:///path, file:/path or file://localhost/path): %s", resourcePath, problem);
        return why;
    }
    if (resources_problem("resourcePath", resourcePath, resources, why, why_size))
        return why;
    if (!token || strcmp(token, declared.token) != 0) {
        snprintf(why, why_size, "instantiationToken \"%s\" is not this FMU's instantiationToken \"%s\" "
                 "(modelDescription.xml)", token ? token : "(NULL)", declared.token);
        return why;
    }
    if (eventModeUsed && !FMUS_HAS_EVENT_MODE) {
        snprintf(why, why_size, "eventModeUsed is true, but this FMU has no event mode (hasEventMode is "
                 "not \"true\" in its modelDescription.xml)");
        return why;
    }
    return NULL;
}

FMUS_EXPORT fmi3Instance fmi3InstantiateCoSimulation(
    fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
    fmi3Boolean visible, fmi3Boolean loggingOn, fmi3Boolean eventModeUsed,
    fmi3Boolean earlyReturnAllowed, const fmi3ValueReference requiredIntermediateVariables[],
    size_t nRequiredIntermediateVariables, fmi3InstanceEnvironment instanceEnvironment,
    fmi3LogMessageCallback logMessage, fmi3IntermediateUpdateCallback intermediateUpdate)
{
    char resources[4096], folder[4100], why[8192];
    const char *name = instanceName ? instanceName : "";
    Host host;
    Instance *instance;
    fmi3Instance component;
    memset(&host, 0, sizeof host);
    host.log_message = logMessage;
    host.environment = instanceEnvironment;
    host.event_mode_used = eventModeUsed;
    if (!real_ready()) {
        log_to(&host, name, fmi3Fatal, "%s", real_error());
        return NULL;
    }
    if (!instanceName) {
        log_to(&host, name, fmi3Error, "fmi3InstantiateCoSimulation: instanceName is NULL (FMI 3.0 "
               "requires it)");
        return NULL;
    }
    if (instantiation_problem(instantiationToken, resourcePath, eventModeUsed, resources, sizeof resources,
                              why, sizeof why)) {
        log_to(&host, name, fmi3Error, "fmi3InstantiateCoSimulation of '%s': %s", name, why);
        return NULL;
    }
    if (!(instance = new_instance(&host, name))) {
        log_to(&host, name, fmi3Error, "fmi3InstantiateCoSimulation: out of memory");
        return NULL;
    }
    snprintf(folder, sizeof folder, "%s/", resources);   /* FMI 3.0: with a trailing separator */
    ATTACHING(&instance->values,
              component = real.fmi3InstantiateCoSimulation(instanceName, instantiationToken, folder, visible,
                                                           loggingOn, eventModeUsed, earlyReturnAllowed,
                                                           requiredIntermediateVariables,
                                                           nRequiredIntermediateVariables, instance, relay,
                                                           intermediateUpdate));
    if (!component)
        log_to(&host, name, fmi3Error, "fmi3InstantiateCoSimulation of '%s': pythonfmu3 could not create "
               "the Python slave%s", name, loggingOn ? " (its messages are above)" : " (instantiate with "
               "loggingOn for pythonfmu3's messages)");
    return born(instance, component);
}

FMUS_EXPORT void fmi3FreeInstance(fmi3Instance c)
{
    free_instance(c, "fmi3FreeInstance", real.fmi3FreeInstance);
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

FMUS_EXPORT fmi3Status fmi3EnterInitializationMode(fmi3Instance c, fmi3Boolean toleranceDefined,
                                                   fmi3Float64 tolerance, fmi3Float64 startTime,
                                                   fmi3Boolean stopTimeDefined, fmi3Float64 stopTime)
{
    Instance *instance = instance_of(c);
    Experiment outer = experiment;
    fmi3Status status;
    if (!instance)
        return not_an_instance("fmi3EnterInitializationMode", c);
    /* pythonfmu3 passes none of the arguments on: the slave asks fmus_experiment */
    experiment.active = 1;
    experiment.tolerance_defined = toleranceDefined;
    experiment.tolerance = tolerance;
    experiment.start = startTime;
    experiment.stop_defined = stopTimeDefined;
    experiment.stop = stopTime;
    WITH_REPORTED(status, status = real.fmi3EnterInitializationMode(instance->real, toleranceDefined, tolerance,
                                                                    startTime, stopTimeDefined, stopTime));
    experiment = outer;
    return status;
}

FORWARD(fmi3ExitInitializationMode, (fmi3Instance c), (c))
FORWARD(fmi3Terminate, (fmi3Instance c), (c))

/* pythonfmu3's Reset creates a new Python slave, whose values are attached. */
FMUS_EXPORT fmi3Status fmi3Reset(fmi3Instance c)
{
    Instance *instance = instance_of(c);
    fmi3Status status;
    if (!instance)
        return not_an_instance("fmi3Reset", c);
    ATTACHING(&instance->values, WITH_REPORTED(status, status = real.fmi3Reset(instance->real)));
    return status;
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
FORWARD_UNLESS(fmi3EnterConfigurationMode, (fmi3Instance c), (c), !FMUS_HAS_STRUCTURAL_PARAMETERS, NO_STRUCTURAL)
FORWARD_UNLESS(fmi3ExitConfigurationMode, (fmi3Instance c), (c), !FMUS_HAS_STRUCTURAL_PARAMETERS, NO_STRUCTURAL)
FORWARD_UNLESS(fmi3EnterStepMode, (fmi3Instance c), (c), !instance->host.event_mode_used,
               NO_EVENT_MODE ": it is in step mode from fmi3ExitInitializationMode on")
FORWARD_UNLESS(fmi3EnterEventMode, (fmi3Instance c), (c), !instance->host.event_mode_used, NO_EVENT_MODE)

/* In event mode only (eventModeUsed): pythonfmu3 calls the slave's update_discrete_states and sets
 * the outputs it finds as attributes of the result, the others are false here first. */
FMUS_EXPORT fmi3Status fmi3UpdateDiscreteStates(fmi3Instance c, fmi3Boolean *discreteStatesNeedUpdate,
                                                fmi3Boolean *terminateSimulation,
                                                fmi3Boolean *nominalsOfContinuousStatesChanged,
                                                fmi3Boolean *valuesOfContinuousStatesChanged,
                                                fmi3Boolean *nextEventTimeDefined, fmi3Float64 *nextEventTime)
{
    Instance *instance = instance_of(c);
    fmi3Status status;
    if (!instance)
        return not_an_instance("fmi3UpdateDiscreteStates", c);
    if (!instance->host.event_mode_used)
        return refuse(instance, "fmi3UpdateDiscreteStates: " NO_EVENT_MODE);
    if (!discreteStatesNeedUpdate || !terminateSimulation || !nominalsOfContinuousStatesChanged ||
        !valuesOfContinuousStatesChanged || !nextEventTimeDefined || !nextEventTime)
        return refuse(instance, "fmi3UpdateDiscreteStates: an output pointer is NULL (FMI 3.0 requires "
                      "all six)");
    *discreteStatesNeedUpdate = *terminateSimulation = *nominalsOfContinuousStatesChanged =
        *valuesOfContinuousStatesChanged = *nextEventTimeDefined = fmi3False;
    *nextEventTime = 0.0;
    WITH_REPORTED(status, status = real.fmi3UpdateDiscreteStates(instance->real, discreteStatesNeedUpdate,
                                                                  terminateSimulation,
                                                                  nominalsOfContinuousStatesChanged,
                                                                  valuesOfContinuousStatesChanged,
                                                                  nextEventTimeDefined, nextEventTime));
    return status;
}

FMUS_EXPORT fmi3Status fmi3DoStep(fmi3Instance c, fmi3Float64 currentCommunicationPoint,
                                  fmi3Float64 communicationStepSize,
                                  fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                  fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation,
                                  fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime)
{
    Instance *instance = instance_of(c);
    fmi3Status status;
    const double t = currentCommunicationPoint, h = communicationStepSize;
    if (!instance)
        return not_an_instance("fmi3DoStep", c);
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
    WITH_REPORTED(status, status = real.fmi3DoStep(instance->real, t, h, noSetFMUStatePriorToCurrentPoint,
                                                   eventHandlingNeeded, terminateSimulation, earlyReturn,
                                                   lastSuccessfulTime));
    *lastSuccessfulTime = status <= fmi3Warning ? t + h : t;
    return status;
}
