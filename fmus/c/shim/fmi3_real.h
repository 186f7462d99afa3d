/* fmus shim: the FMI 3.0 shim's table of pythonfmu3's functions, shared by its units (fmi3_shim.c
 * resolves it once, see real.h; fmi3_values.c reads it too). */
#ifndef FMUS_SHIM_FMI3_REAL_H
#define FMUS_SHIM_FMI3_REAL_H

#include "fmi3Functions.h"

typedef fmi3Status Status;

#include "forward.h"

/* The functions of pythonfmu3's library the shim forwards to. */
#define REAL_FUNCTIONS(X)                                                      \
    X(fmi3InstantiateCoSimulation) X(fmi3FreeInstance) X(fmi3SetDebugLogging) \
    X(fmi3EnterInitializationMode) X(fmi3ExitInitializationMode) X(fmi3Terminate) X(fmi3Reset) \
    X(fmi3EnterConfigurationMode) X(fmi3ExitConfigurationMode) X(fmi3EnterStepMode) \
    X(fmi3EnterEventMode) X(fmi3UpdateDiscreteStates) X(fmi3DoStep)           \
    X(fmi3GetFloat64) X(fmi3GetInt32) X(fmi3GetBoolean) X(fmi3GetInt64) X(fmi3GetUInt64) X(fmi3GetString) \
    X(fmi3SetFloat64) X(fmi3SetInt32) X(fmi3SetBoolean) X(fmi3SetInt64) X(fmi3SetUInt64) X(fmi3SetString) \
    X(fmi3GetFMUState) X(fmi3SetFMUState) X(fmi3FreeFMUState) X(fmi3SerializedFMUStateSize) \
    X(fmi3SerializeFMUState) X(fmi3DeserializeFMUState)

typedef struct { REAL_FUNCTIONS(REAL_MEMBER) } Fmi3Real;

extern Fmi3Real real;


#endif /* FMUS_SHIM_FMI3_REAL_H */
