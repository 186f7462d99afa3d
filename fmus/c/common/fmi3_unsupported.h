/* fmus common: the FMI 3.0 functions of what neither runtime's FMUs have, as lists that each
 * runtime expands (X-macros) with its own row macros (its export, its check of the instance, its
 * refusal), so that both refuse the same functions for the same reason.
 *
 *   FMUS_FMI3_NO_TYPE_ACCESSORS(X)  X(name, parameters, type): the getters and setters of a type
 *                                   these FMUs have no variables of; fmi3OK for no value
 *                                   reference, else refused "<name>: " FMUS_FMI3_NO_TYPE(type)
 *   FMUS_FMI3_UNIMPLEMENTED(X)      X(name, parameters, why): variable dependencies, derivatives
 *                                   and clocks, refused "<name>: <why>"
 *   FMUS_FMI3_OTHER_INTERFACES(X)   X(name, parameters, why): model exchange and scheduled
 *                                   execution (these FMUs are co-simulation only)
 *
 * A runtime may say more after the reason (the shim: what pythonfmu3 implements). The parameters
 * are named as the row macros read them: c (the instance), and vr, nvr for the accessors. The
 * lists use the types of fmi3Functions.h, which the expanding unit includes; this header
 * includes nothing.
 */
#ifndef FMUS_COMMON_FMI3_UNSUPPORTED_H
#define FMUS_COMMON_FMI3_UNSUPPORTED_H

#define FMUS_FMI3_NO_TYPE(type) "this FMU has no " type " variables"
#define FMUS_FMI3_NO_DEPENDENCIES "this FMU does not report variable dependencies"
#define FMUS_FMI3_NO_DERIVATIVES "this FMU provides no derivatives"
#define FMUS_FMI3_NO_CLOCKS "this FMU has no clocks"
#define FMUS_FMI3_SCHEDULED_EXECUTION "scheduled execution only: this FMU supports co-simulation only"
#define FMUS_FMI3_MODEL_EXCHANGE "model exchange only: this FMU supports co-simulation only"

#define FMUS_FMI3_GETTER(type) (fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, type v[], size_t nv)
#define FMUS_FMI3_SETTER(type) (fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, const type v[], size_t nv)

#define FMUS_FMI3_NO_TYPE_ACCESSORS(X)                                         \
    X(fmi3GetFloat32, FMUS_FMI3_GETTER(fmi3Float32), "Float32")                \
    X(fmi3SetFloat32, FMUS_FMI3_SETTER(fmi3Float32), "Float32")                \
    X(fmi3GetInt8, FMUS_FMI3_GETTER(fmi3Int8), "Int8")                         \
    X(fmi3SetInt8, FMUS_FMI3_SETTER(fmi3Int8), "Int8")                         \
    X(fmi3GetUInt8, FMUS_FMI3_GETTER(fmi3UInt8), "UInt8")                      \
    X(fmi3SetUInt8, FMUS_FMI3_SETTER(fmi3UInt8), "UInt8")                      \
    X(fmi3GetInt16, FMUS_FMI3_GETTER(fmi3Int16), "Int16")                      \
    X(fmi3SetInt16, FMUS_FMI3_SETTER(fmi3Int16), "Int16")                      \
    X(fmi3GetUInt16, FMUS_FMI3_GETTER(fmi3UInt16), "UInt16")                   \
    X(fmi3SetUInt16, FMUS_FMI3_SETTER(fmi3UInt16), "UInt16")                   \
    X(fmi3GetUInt32, FMUS_FMI3_GETTER(fmi3UInt32), "UInt32")                   \
    X(fmi3SetUInt32, FMUS_FMI3_SETTER(fmi3UInt32), "UInt32")                   \
    X(fmi3GetBinary, (fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, size_t valueSizes[], \
                      fmi3Binary v[], size_t nv), "Binary")                    \
    X(fmi3SetBinary, (fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, const size_t valueSizes[], \
                      const fmi3Binary v[], size_t nv), "Binary")              \
    X(fmi3GetClock, (fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, fmi3Clock v[]), "Clock") \
    X(fmi3SetClock, (fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, const fmi3Clock v[]), "Clock")

#define FMUS_FMI3_UNIMPLEMENTED(X)                                             \
    X(fmi3GetNumberOfVariableDependencies,                                     \
      (fmi3Instance c, fmi3ValueReference valueReference, size_t *nDependencies), FMUS_FMI3_NO_DEPENDENCIES) \
    X(fmi3GetVariableDependencies,                                             \
      (fmi3Instance c, fmi3ValueReference dependent, size_t elementIndicesOfDependent[], \
       fmi3ValueReference independents[], size_t elementIndicesOfIndependents[], \
       fmi3DependencyKind dependencyKinds[], size_t nDependencies), FMUS_FMI3_NO_DEPENDENCIES) \
    X(fmi3GetDirectionalDerivative,                                            \
      (fmi3Instance c, const fmi3ValueReference unknowns[], size_t nUnknowns, \
       const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[], size_t nSeed, \
       fmi3Float64 sensitivity[], size_t nSensitivity), FMUS_FMI3_NO_DERIVATIVES) \
    X(fmi3GetAdjointDerivative,                                                \
      (fmi3Instance c, const fmi3ValueReference unknowns[], size_t nUnknowns, \
       const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[], size_t nSeed, \
       fmi3Float64 sensitivity[], size_t nSensitivity), FMUS_FMI3_NO_DERIVATIVES) \
    X(fmi3GetOutputDerivatives,                                                \
      (fmi3Instance c, const fmi3ValueReference valueReferences[], size_t nValueReferences, \
       const fmi3Int32 orders[], fmi3Float64 values[], size_t nValues), FMUS_FMI3_NO_DERIVATIVES) \
    X(fmi3GetIntervalDecimal,                                                  \
      (fmi3Instance c, const fmi3ValueReference valueReferences[], size_t nValueReferences, \
       fmi3Float64 intervals[], fmi3IntervalQualifier qualifiers[]), FMUS_FMI3_NO_CLOCKS) \
    X(fmi3GetIntervalFraction,                                                 \
      (fmi3Instance c, const fmi3ValueReference valueReferences[], size_t nValueReferences, \
       fmi3UInt64 counters[], fmi3UInt64 resolutions[], fmi3IntervalQualifier qualifiers[]), FMUS_FMI3_NO_CLOCKS) \
    X(fmi3GetShiftDecimal,                                                     \
      (fmi3Instance c, const fmi3ValueReference valueReferences[], size_t nValueReferences, \
       fmi3Float64 shifts[]), FMUS_FMI3_NO_CLOCKS)                             \
    X(fmi3GetShiftFraction,                                                    \
      (fmi3Instance c, const fmi3ValueReference valueReferences[], size_t nValueReferences, \
       fmi3UInt64 counters[], fmi3UInt64 resolutions[]), FMUS_FMI3_NO_CLOCKS)  \
    X(fmi3SetIntervalDecimal,                                                  \
      (fmi3Instance c, const fmi3ValueReference valueReferences[], size_t nValueReferences, \
       const fmi3Float64 intervals[]), FMUS_FMI3_NO_CLOCKS)                    \
    X(fmi3SetIntervalFraction,                                                 \
      (fmi3Instance c, const fmi3ValueReference valueReferences[], size_t nValueReferences, \
       const fmi3UInt64 counters[], const fmi3UInt64 resolutions[]), FMUS_FMI3_NO_CLOCKS) \
    X(fmi3SetShiftDecimal,                                                     \
      (fmi3Instance c, const fmi3ValueReference valueReferences[], size_t nValueReferences, \
       const fmi3Float64 shifts[]), FMUS_FMI3_NO_CLOCKS)                       \
    X(fmi3SetShiftFraction,                                                    \
      (fmi3Instance c, const fmi3ValueReference valueReferences[], size_t nValueReferences, \
       const fmi3UInt64 counters[], const fmi3UInt64 resolutions[]), FMUS_FMI3_NO_CLOCKS) \
    X(fmi3EvaluateDiscreteStates, (fmi3Instance c), FMUS_FMI3_NO_CLOCKS)

#define FMUS_FMI3_OTHER_INTERFACES(X)                                          \
    X(fmi3ActivateModelPartition,                                              \
      (fmi3Instance c, fmi3ValueReference clockReference, fmi3Float64 activationTime), \
      FMUS_FMI3_SCHEDULED_EXECUTION)                                           \
    X(fmi3EnterContinuousTimeMode, (fmi3Instance c), FMUS_FMI3_MODEL_EXCHANGE) \
    X(fmi3CompletedIntegratorStep,                                             \
      (fmi3Instance c, fmi3Boolean noSetFMUStatePriorToCurrentPoint, fmi3Boolean *enterEventMode, \
       fmi3Boolean *terminateSimulation), FMUS_FMI3_MODEL_EXCHANGE)            \
    X(fmi3SetTime, (fmi3Instance c, fmi3Float64 time), FMUS_FMI3_MODEL_EXCHANGE) \
    X(fmi3SetContinuousStates,                                                 \
      (fmi3Instance c, const fmi3Float64 continuousStates[], size_t nContinuousStates), FMUS_FMI3_MODEL_EXCHANGE) \
    X(fmi3GetContinuousStateDerivatives,                                       \
      (fmi3Instance c, fmi3Float64 derivatives[], size_t nContinuousStates), FMUS_FMI3_MODEL_EXCHANGE) \
    X(fmi3GetEventIndicators,                                                  \
      (fmi3Instance c, fmi3Float64 eventIndicators[], size_t nEventIndicators), FMUS_FMI3_MODEL_EXCHANGE) \
    X(fmi3GetContinuousStates,                                                 \
      (fmi3Instance c, fmi3Float64 continuousStates[], size_t nContinuousStates), FMUS_FMI3_MODEL_EXCHANGE) \
    X(fmi3GetNominalsOfContinuousStates,                                       \
      (fmi3Instance c, fmi3Float64 nominals[], size_t nContinuousStates), FMUS_FMI3_MODEL_EXCHANGE) \
    X(fmi3GetNumberOfEventIndicators, (fmi3Instance c, size_t *nEventIndicators), FMUS_FMI3_MODEL_EXCHANGE) \
    X(fmi3GetNumberOfContinuousStates, (fmi3Instance c, size_t *nContinuousStates), FMUS_FMI3_MODEL_EXCHANGE)

#endif /* FMUS_COMMON_FMI3_UNSUPPORTED_H */
