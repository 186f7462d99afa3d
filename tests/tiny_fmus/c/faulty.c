/* faulty.c: an FMI 2.0 co-simulation FMU that misbehaves on request, in plain C.

   Its output y is the time its last step reached (y = t + h), so every row of a run shows
   how far the steps went. The first fmi2DoStep that reaches the parameter fault_time
   (t + h >= fault_time) does what the parameter fault says:

       0  nothing (the FMU is well behaved)
       1  segfault (a write through a null pointer)
       2  busy loop (never returns; ignores every signal it can)
       3  abort()
       4  exit(0)
       5  stack overflow (unbounded recursion)
       6  a huge log message (HUGE_MESSAGE bytes), then fmi2Error

   tests/tiny_fmus/faulty_fmu.py compiles it and writes the matching modelDescription.xml.
   A binary FMU exports the fmi2 functions without prefix (FMI2_FUNCTION_PREFIX undefined). */
#include <signal.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

#ifndef MODEL_GUID
#error "define MODEL_GUID, the guid of modelDescription.xml: -DMODEL_GUID='\"{...}\"'"
#endif

/* The value references, in the order of the ModelVariables of modelDescription.xml. */
enum { FAULT_TIME, Y, N_REALS };
enum { FAULT, N_INTEGERS };
enum { NONE, SEGFAULT, BUSY_LOOP, ABORT, EXIT, STACK_OVERFLOW, HUGE_LOG };
#define HUGE_MESSAGE (64u << 20)

typedef struct {
    fmi2Real reals[N_REALS];
    fmi2Integer integers[N_INTEGERS];
    fmi2CallbackFunctions cb;
    char *name;
} Instance;

static volatile unsigned long spins;

static unsigned long recurse(unsigned long depth) {
    volatile char frame[4096];
    frame[depth % sizeof frame] = (char)depth;
    return recurse(depth + 1) + frame[0]; /* not a tail call: every frame stays */
}

static fmi2Status misbehave(Instance *c) {
    switch (c->integers[FAULT]) {
    case SEGFAULT:
        *(volatile int *)0 = 1;
        break;
    case BUSY_LOOP:
        signal(SIGINT, SIG_IGN);
        signal(SIGTERM, SIG_IGN);
        for (;;) spins++;
    case ABORT:
        abort();
    case EXIT:
        exit(0);
    case STACK_OVERFLOW:
        return recurse(0) ? fmi2OK : fmi2Error;
    case HUGE_LOG: {
        char *text = malloc(HUGE_MESSAGE + 1);
        if (text == NULL) return fmi2Fatal;
        memset(text, 'x', HUGE_MESSAGE);
        text[HUGE_MESSAGE] = '\0';
        c->cb.logger(c->cb.componentEnvironment, c->name, fmi2Error, "logStatusError", "%s", text);
        free(text);
        return fmi2Error;
    }
    }
    return fmi2OK;
}

FMI2_Export const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
FMI2_Export const char *fmi2GetVersion(void) { return fmi2Version; }

FMI2_Export fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String resources,
                                          const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                                          fmi2Boolean logging_on) {
    Instance *c;
    (void)resources, (void)visible, (void)logging_on;
    if (type != fmi2CoSimulation || strcmp(guid, MODEL_GUID) != 0 || functions == NULL) return NULL;
    c = calloc(1, sizeof *c);
    if (c == NULL) return NULL;
    c->cb = *functions;
    c->name = strdup(name);
    c->reals[FAULT_TIME] = 0.5;
    return c;
}

FMI2_Export void fmi2FreeInstance(fmi2Component component) {
    Instance *c = component;
    if (c == NULL) return;
    free(c->name);
    free(c);
}

FMI2_Export fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String categories[]) {
    (void)c, (void)on, (void)n, (void)categories;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2SetupExperiment(fmi2Component component, fmi2Boolean tolerance_defined,
                                           fmi2Real tolerance, fmi2Real start, fmi2Boolean stop_defined,
                                           fmi2Real stop) {
    Instance *c = component;
    (void)tolerance_defined, (void)tolerance, (void)stop_defined, (void)stop;
    c->reals[Y] = start;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2EnterInitializationMode(fmi2Component c) { (void)c; return fmi2OK; }
FMI2_Export fmi2Status fmi2ExitInitializationMode(fmi2Component c) { (void)c; return fmi2OK; }
FMI2_Export fmi2Status fmi2Terminate(fmi2Component c) { (void)c; return fmi2OK; }
FMI2_Export fmi2Status fmi2Reset(fmi2Component c) { (void)c; return fmi2OK; }

#define ACCESS(Type, values, count, copy)                                                                      \
    FMI2_Export fmi2Status fmi2Get##Type(fmi2Component component, const fmi2ValueReference vr[], size_t n,      \
                                         fmi2##Type value[]) {                                                 \
        Instance *c = component;                                                                               \
        for (size_t i = 0; i < n; i++) {                                                                       \
            if (vr[i] >= (count)) return fmi2Error;                                                            \
            value[i] = copy(c->values[vr[i]]);                                                                 \
        }                                                                                                      \
        return fmi2OK;                                                                                         \
    }                                                                                                          \
    FMI2_Export fmi2Status fmi2Set##Type(fmi2Component component, const fmi2ValueReference vr[], size_t n,      \
                                         const fmi2##Type value[]) {                                           \
        Instance *c = component;                                                                               \
        for (size_t i = 0; i < n; i++) {                                                                       \
            if (vr[i] >= (count)) return fmi2Error;                                                            \
            c->values[vr[i]] = value[i];                                                                       \
        }                                                                                                      \
        return fmi2OK;                                                                                         \
    }
#define SAME(x) (x)
ACCESS(Real, reals, N_REALS, SAME)
ACCESS(Integer, integers, N_INTEGERS, SAME)

FMI2_Export fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[]) {
    (void)c, (void)vr, (void)v;
    return n ? fmi2Error : fmi2OK;
}
FMI2_Export fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[]) {
    (void)c, (void)vr, (void)v;
    return n ? fmi2Error : fmi2OK;
}
FMI2_Export fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[]) {
    (void)c, (void)vr, (void)v;
    return n ? fmi2Error : fmi2OK;
}
FMI2_Export fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[]) {
    (void)c, (void)vr, (void)v;
    return n ? fmi2Error : fmi2OK;
}

FMI2_Export fmi2Status fmi2DoStep(fmi2Component component, fmi2Real t, fmi2Real h, fmi2Boolean no_prior) {
    Instance *c = component;
    (void)no_prior;
    if (t + h >= c->reals[FAULT_TIME]) {
        fmi2Status status = misbehave(c);
        if (status != fmi2OK) return status;
    }
    c->reals[Y] = t + h;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2CancelStep(fmi2Component c) { (void)c; return fmi2Error; }

#define UNSUPPORTED(signature)                                                                                 \
    FMI2_Export fmi2Status signature { return fmi2Error; }
UNSUPPORTED(fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s))
UNSUPPORTED(fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s))
UNSUPPORTED(fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s))
UNSUPPORTED(fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *n))
UNSUPPORTED(fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n))
UNSUPPORTED(fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n, fmi2FMUstate *s))
UNSUPPORTED(fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                         const fmi2ValueReference z[], size_t nz, const fmi2Real du[],
                                         fmi2Real dz[]))
UNSUPPORTED(fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                        const fmi2Integer order[], const fmi2Real value[]))
UNSUPPORTED(fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                         const fmi2Integer order[], fmi2Real value[]))
UNSUPPORTED(fmi2GetStatus(fmi2Component c, const fmi2StatusKind k, fmi2Status *v))
UNSUPPORTED(fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind k, fmi2Real *v))
UNSUPPORTED(fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind k, fmi2Integer *v))
UNSUPPORTED(fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind k, fmi2Boolean *v))
UNSUPPORTED(fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind k, fmi2String *v))
