/* fmus shim: the FMI 3.0 functions the shim answers itself, for pythonfmu3 cannot.
 *
 * What pythonfmu3 does not implement for a co-simulation FMU: it throws a C++ exception through C
 * for most of these (std::terminate: the host aborts) - the types other than Float64, Int32,
 * Int64, UInt64, Boolean and String, clocks, variable dependencies, adjoint derivatives,
 * scheduled execution -; the others belong to model exchange or scheduled execution (this FMU is
 * co-simulation only). The instance is checked, the call refused with fmi3Error and a message
 * (fmi3OK for a get or set of no value reference). Their other arguments are not read. */
#include "fmi3Functions.h"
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

#define REFUSED(name, params, why)                                             \
    FMUS_EXPORT fmi3Status name params                                         \
    {                                                                          \
        Instance *instance = instance_of(c);                                                \
        if (!instance)                                                   \
            return not_an_instance(#name, c);                           \
        return refuse(instance, #name ": " why);                               \
    }

/* A get or set of a type pythonfmu3 has no variables of (fmi3OK if it asks for nothing). */
#define NO_TYPE(name, params, type)                                            \
    FMUS_EXPORT fmi3Status name params                                              \
    {                                                                          \
        Instance *instance = instance_of(c);                                                \
        if (!instance)                                                   \
            return not_an_instance(#name, c);                           \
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
