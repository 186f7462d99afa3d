/* fmus standalone: the FMI 3.0 functions of a standalone co-simulation FMU.
 *
 * Every function of fmi3Functions.h, as the pythonfmu FMUs' FMI 3.0 binary answers it
 * (fmus/c/shim/fmi3_shim.c around pythonfmu3's library): the shim's checks of handles, pointers
 * and nValues, its answers to what this FMU has not (model exchange, scheduled execution, event
 * and configuration mode, clocks, derivatives, types other than Float64, Int32 and Boolean), and
 * the adapter base's behaviour, with FMI 3.0's own (fmus/runtime/versions.py): the independent
 * variable time after the table's variables, the start time of fmi3EnterInitializationMode. The
 * shared life cycle, values and states are the layer's; the getters and setters and the refused
 * functions are in fmi3_values.c. What differs by design: the FMU state can be serialized, the
 * resource path is not used, and the messages of the refused functions do not name pythonfmu3.
 */
#include "fmi3.h"

#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include "log.h"
#include "state_calls.h"
#include "step.h"

/* ---------------------------------------------------------------- the host's logger */

static void emit(const Instance *instance, int status, const char *category, const char *text)
{
    fmi3LogMessageCallback logger = (fmi3LogMessageCallback)instance->logger;
    if (logger)   /* FMI 3.0: logMessage may be NULL, and then nothing is logged */
        logger(instance->environment, (fmi3Status)status, category, text);
}

static void log_to(fmi3LogMessageCallback logMessage, fmi3InstanceEnvironment environment, const char *format, ...)
{
    char text[FMUS_TEXT_SIZE];
    va_list args;
    if (!logMessage)
        return;
    va_start(args, format);
    vsnprintf(text, sizeof text, format, args);
    va_end(args);
    logMessage(environment, fmi3Error, "logStatusError", text);
}

/* ---------------------------------------------------------------- instantiation */

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Instance fmi3InstantiateCoSimulation(
    fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath, fmi3Boolean visible,
    fmi3Boolean loggingOn, fmi3Boolean eventModeUsed, fmi3Boolean earlyReturnAllowed,
    const fmi3ValueReference requiredIntermediateVariables[], size_t nRequiredIntermediateVariables,
    fmi3InstanceEnvironment instanceEnvironment, fmi3LogMessageCallback logMessage,
    fmi3IntermediateUpdateCallback intermediateUpdate)
{
    const char *name = instanceName ? instanceName : "";
    Instance *instance;
    (void)resourcePath;             /* nothing is read from resources/ */
    (void)visible, (void)earlyReturnAllowed, (void)requiredIntermediateVariables;
    (void)nRequiredIntermediateVariables, (void)intermediateUpdate;
    if (!instanceName) {
        log_to(logMessage, instanceEnvironment, "fmi3InstantiateCoSimulation: instanceName is NULL (FMI 3.0 "
               "requires it)");
        return NULL;
    }
    if (!instantiationToken || strcmp(instantiationToken, fmus_table.token) != 0) {
        log_to(logMessage, instanceEnvironment, "fmi3InstantiateCoSimulation of '%s': instantiationToken \"%s\" is "
               "not this FMU's instantiationToken \"%s\" (modelDescription.xml)", name,
               instantiationToken ? instantiationToken : "(NULL)", fmus_table.token);
        return NULL;
    }
    if (eventModeUsed) {
        log_to(logMessage, instanceEnvironment, "fmi3InstantiateCoSimulation of '%s': eventModeUsed is true, but "
               "this FMU has no event mode (hasEventMode is not \"true\" in its modelDescription.xml)", name);
        return NULL;
    }
    instance = fmus_instance_new(&fmus_table, 3, instanceName, loggingOn, emit, (void (*)(void))logMessage,
                                 instanceEnvironment);
    if (!instance) {
        log_to(logMessage, instanceEnvironment, "fmi3InstantiateCoSimulation: out of memory");
        return NULL;
    }
    return instance->handle;
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
                                          fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                          fmi3InstanceEnvironment instanceEnvironment,
                                          fmi3LogMessageCallback logMessage)
{
    (void)instanceName, (void)instantiationToken, (void)resourcePath, (void)visible, (void)loggingOn;
    log_to(logMessage, instanceEnvironment, "fmi3InstantiateModelExchange: this FMU supports co-simulation only "
           "(fmi3InstantiateCoSimulation)");
    return NULL;
}

fmi3Instance fmi3InstantiateScheduledExecution(
    fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath, fmi3Boolean visible,
    fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment, fmi3LogMessageCallback logMessage,
    fmi3ClockUpdateCallback clockUpdate, fmi3LockPreemptionCallback lockPreemption,
    fmi3UnlockPreemptionCallback unlockPreemption)
{
    (void)instanceName, (void)instantiationToken, (void)resourcePath, (void)visible, (void)loggingOn;
    (void)clockUpdate, (void)lockPreemption, (void)unlockPreemption;
    log_to(logMessage, instanceEnvironment, "fmi3InstantiateScheduledExecution: this FMU supports co-simulation "
           "only (fmi3InstantiateCoSimulation)");
    return NULL;
}

void fmi3FreeInstance(fmi3Instance c)
{
    fmus_instance_release(c, "fmi3FreeInstance");
}

/* ---------------------------------------------------------------- life cycle */

fmi3Status fmi3SetDebugLogging(fmi3Instance c, fmi3Boolean loggingOn, size_t nCategories,
                               const fmi3String categories[])
{
    FMI3_ENTER(fmi3SetDebugLogging);
    return (fmi3Status)fmus_set_debug_logging(instance, "fmi3SetDebugLogging", loggingOn, nCategories, categories);
}

fmi3Status fmi3EnterInitializationMode(fmi3Instance c, fmi3Boolean toleranceDefined, fmi3Float64 tolerance,
                                       fmi3Float64 startTime, fmi3Boolean stopTimeDefined, fmi3Float64 stopTime)
{
    FMI3_ENTER(fmi3EnterInitializationMode);
    (void)toleranceDefined, (void)tolerance;
    fmus_setup_experiment(instance, "enterInitializationMode", startTime, stopTimeDefined, stopTime);
    fmus_enter_initialization(instance);
    return (fmi3Status)fmus_leave(instance, FMUS_OK);
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance c)
{
    FMI3_ENTER(fmi3ExitInitializationMode);
    fmus_exit_initialization(instance);
    return (fmi3Status)fmus_leave(instance, FMUS_OK);
}

fmi3Status fmi3Terminate(fmi3Instance c)
{
    FMI3_ENTER(fmi3Terminate);
    fmus_terminate(instance);
    return (fmi3Status)fmus_leave(instance, FMUS_OK);
}

fmi3Status fmi3Reset(fmi3Instance c)
{
    FMI3_ENTER(fmi3Reset);
    fmus_instance_reset(instance);
    return (fmi3Status)fmus_leave(instance, FMUS_OK);
}

#define NO_STRUCTURAL "this FMU has no structural parameters (FMI 3.0 allows configuration mode only for an " \
    "FMU with variables of causality structuralParameter)"
#define NO_EVENT_MODE "the instance was created with eventModeUsed false (FMI 3.0 allows event mode only " \
    "with eventModeUsed true)"

fmi3Status fmi3EnterConfigurationMode(fmi3Instance c)
{
    FMI3_ENTER(fmi3EnterConfigurationMode);
    return (fmi3Status)fmus_refuse(instance, "fmi3EnterConfigurationMode: " NO_STRUCTURAL);
}

fmi3Status fmi3ExitConfigurationMode(fmi3Instance c)
{
    FMI3_ENTER(fmi3ExitConfigurationMode);
    return (fmi3Status)fmus_refuse(instance, "fmi3ExitConfigurationMode: " NO_STRUCTURAL);
}

fmi3Status fmi3EnterStepMode(fmi3Instance c)
{
    FMI3_ENTER(fmi3EnterStepMode);
    return (fmi3Status)fmus_refuse(instance, "fmi3EnterStepMode: " NO_EVENT_MODE ": it is in step mode from "
                                   "fmi3ExitInitializationMode on");
}

fmi3Status fmi3EnterEventMode(fmi3Instance c)
{
    FMI3_ENTER(fmi3EnterEventMode);
    return (fmi3Status)fmus_refuse(instance, "fmi3EnterEventMode: " NO_EVENT_MODE);
}

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance c, fmi3Boolean *discreteStatesNeedUpdate,
                                    fmi3Boolean *terminateSimulation, fmi3Boolean *nominalsOfContinuousStatesChanged,
                                    fmi3Boolean *valuesOfContinuousStatesChanged, fmi3Boolean *nextEventTimeDefined,
                                    fmi3Float64 *nextEventTime)
{
    FMI3_ENTER(fmi3UpdateDiscreteStates);
    (void)discreteStatesNeedUpdate, (void)terminateSimulation, (void)nominalsOfContinuousStatesChanged;
    (void)valuesOfContinuousStatesChanged, (void)nextEventTimeDefined, (void)nextEventTime;
    return (fmi3Status)fmus_refuse(instance, "fmi3UpdateDiscreteStates: " NO_EVENT_MODE);
}

/* ---------------------------------------------------------------- doStep */

fmi3Status fmi3DoStep(fmi3Instance c, fmi3Float64 currentCommunicationPoint, fmi3Float64 communicationStepSize,
                      fmi3Boolean noSetFMUStatePriorToCurrentPoint, fmi3Boolean *eventHandlingNeeded,
                      fmi3Boolean *terminateSimulation, fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime)
{
    int done;
    FMI3_ENTER(fmi3DoStep);
    (void)noSetFMUStatePriorToCurrentPoint;
    if (!eventHandlingNeeded || !terminateSimulation || !earlyReturn || !lastSuccessfulTime)
        return (fmi3Status)fmus_refuse(instance, "fmi3DoStep: %s is NULL (FMI 3.0 requires the four output pointers)",
                                       !eventHandlingNeeded ? "eventHandlingNeeded" : !terminateSimulation ?
                                       "terminateSimulation" : !earlyReturn ? "earlyReturn" : "lastSuccessfulTime");
    *eventHandlingNeeded = *terminateSimulation = *earlyReturn = fmi3False;
    done = fmus_do_step(instance, currentCommunicationPoint, communicationStepSize);
    *lastSuccessfulTime = done ? currentCommunicationPoint + communicationStepSize : currentCommunicationPoint;
    return (fmi3Status)fmus_leave(instance, done ? FMUS_OK : FMUS_DISCARD);
}

/* ---------------------------------------------------------------- FMU states (state_calls.c) */

fmi3Status fmi3GetFMUState(fmi3Instance c, fmi3FMUState *s)
{
    return (fmi3Status)fmus_get_state(c, "fmi3GetFMUState", s);
}

fmi3Status fmi3SetFMUState(fmi3Instance c, fmi3FMUState s)
{
    return (fmi3Status)fmus_set_state(c, "fmi3SetFMUState", s);
}

fmi3Status fmi3FreeFMUState(fmi3Instance c, fmi3FMUState *s)
{
    return (fmi3Status)fmus_free_state(c, "fmi3FreeFMUState", s);
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance c, fmi3FMUState s, size_t *size)
{
    return (fmi3Status)fmus_state_size(c, "fmi3SerializedFMUStateSize", s, size);
}

fmi3Status fmi3SerializeFMUState(fmi3Instance c, fmi3FMUState s, fmi3Byte serializedState[], size_t size)
{
    return (fmi3Status)fmus_serialize_state(c, "fmi3SerializeFMUState", "fmi3SerializedFMUStateSize", s,
                                            serializedState, size);
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance c, const fmi3Byte serializedState[], size_t size,
                                   fmi3FMUState *s)
{
    Instance *instance = fmus_instance_of(c);
    if (instance && !serializedState && size)   /* FMI 3.0's shim checks the buffer first */
        return (fmi3Status)fmus_refuse(instance, "fmi3DeserializeFMUState: serializedState is NULL");
    return (fmi3Status)fmus_deserialize_state(c, "fmi3DeserializeFMUState", serializedState, size, s);
}
