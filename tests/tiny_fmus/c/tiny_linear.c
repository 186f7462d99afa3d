/* tiny_linear.c: a first-order linear element as an FMI 2.0 co-simulation FMU, in plain C.

       x' = a x + b u,    y = c x + d u,    x(t0) = x0

   fmi2DoStep holds u over the step and integrates exactly (zero-order hold):

       x(t+h) = e^(a h) x(t) + (e^(a h) - 1)/a b u        (x(t) + h b u when a == 0)

   A step past the stop time of fmi2SetupExperiment (if defined) is an error (as FMUs may
   enforce it). A step that would pass the parameter stop_at ends at stop_at and returns fmi2Discard; then
   fmi2Terminated is true and fmi2LastSuccessfulTime is stop_at: this is how a co-simulation
   FMU asks to end the simulation (FMI 2.0, section 4.2.3). The FMU state (a copy of State) can
   be got, set and serialized, so that a master can roll steps back.

   tests/tiny_fmus/c_fmu.py compiles it and writes the matching modelDescription.xml:

       gcc -shared -fPIC -O2 -Wall -fvisibility=hidden -I<fmpy>/c-code \
           -DMODEL_GUID='"{...}"' tiny_linear.c -o TinyLinear.so -lm

   A binary FMU exports the fmi2 functions without prefix (FMI2_FUNCTION_PREFIX undefined).
   The modelDescription declares only CoSimulation: no model exchange function is defined.
   Errors are always logged, other messages only when logging is on. */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include "fmi2Functions.h"

#ifndef MODEL_GUID
#error "define MODEL_GUID, the guid of modelDescription.xml: -DMODEL_GUID='\"{...}\"'"
#endif

/* The value references, in the order of the ModelVariables of modelDescription.xml. */
enum { A, B, C, D, X0, STOP_AT, U, Y, X, N_VARIABLES };
static const char *const NAMES[N_VARIABLES] = {"a", "b", "c", "d", "x0", "stop_at", "u", "y", "x"};
static const fmi2Real START[N_VARIABLES] = {-1.0, 1.0, 1.0, 0.0, 0.0, 1e300, 0.0, 0.0, 0.0};

/* The states of the FMI 2.0 co-simulation state machine (section 4.2.4). */
typedef enum { INSTANTIATED, INITIALIZATION_MODE, STEP_COMPLETE, STEP_FAILED, TERMINATED, ERROR } Phase;
static const char *const PHASES[] = {"instantiated", "initialization mode", "step complete",
                                     "step failed", "terminated", "error"};
#define IN(phase) (1u << (phase))
#define ANY_PHASE (~0u)

/* Everything fmi2GetFMUstate saves. */
typedef struct {
    fmi2Real v[N_VARIABLES]; /* by value reference (y is computed when read) */
    fmi2Real time;
    fmi2Boolean terminated;  /* the FMU asked to end the simulation */
    Phase phase;
} State;

typedef struct {
    State s;
    char *name;
    fmi2CallbackFunctions cb;
    fmi2Boolean logging_on;
    fmi2Real stop_time;      /* from fmi2SetupExperiment: a step past it is an error */
} Instance;

static void logv(const Instance *c, fmi2Status status, const char *format, va_list args) {
    char message[512];
    if (status == fmi2OK && !c->logging_on) return;
    vsnprintf(message, sizeof message, format, args);
    c->cb.logger(c->cb.componentEnvironment, c->name, status,
                 status == fmi2OK ? "logAll" : "logStatusError", "%s", message);
}

static void message(const Instance *c, fmi2Status status, const char *format, ...) {
    va_list args;
    va_start(args, format);
    logv(c, status, format, args);
    va_end(args);
}

/* Log an error; the instance is then in the error state. */
static fmi2Status fail(Instance *c, const char *format, ...) {
    va_list args;
    va_start(args, format);
    logv(c, fmi2Error, format, args);
    va_end(args);
    c->s.phase = ERROR;
    return fmi2Error;
}

static int allowed(Instance *c, const char *function, unsigned phases) {
    if (phases & IN(c->s.phase)) return 1;
    fail(c, "%s is not allowed in the %s state", function, PHASES[c->s.phase]);
    return 0;
}

/* The first line of every function taking an instance. */
#define ENTER(phases)                                                  \
    Instance *c = (Instance *)comp;                                    \
    if (c == NULL || !allowed(c, __func__, (phases))) return fmi2Error

#define TOLERANCE(t) (1e-9 * fmax(1.0, fabs(t)))

static void reset_state(State *s) {
    memcpy(s->v, START, sizeof s->v);
    s->time = 0.0;
    s->terminated = fmi2False;
    s->phase = INSTANTIATED;
}

static fmi2Real current(const State *s, fmi2ValueReference vr) {
    fmi2Real x = s->phase == INITIALIZATION_MODE ? s->v[X0] : s->v[X];
    return vr == X ? x : vr == Y ? s->v[C] * x + s->v[D] * s->v[U] : s->v[vr];
}

/* ---------------------------------------------------------------- life cycle */
const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String resources,
                              const fmi2CallbackFunctions *cb, fmi2Boolean visible, fmi2Boolean logging_on) {
    const char *problem = NULL;
    Instance *c;
    (void)resources, (void)visible;
    if (cb == NULL || cb->logger == NULL || cb->allocateMemory == NULL || cb->freeMemory == NULL) return NULL;
    if (name == NULL || name[0] == '\0') problem = "fmi2Instantiate: missing instance name";
    else if (type != fmi2CoSimulation) problem = "fmi2Instantiate: this FMU supports co-simulation only";
    else if (guid == NULL || strcmp(guid, MODEL_GUID) != 0)
        problem = "fmi2Instantiate: wrong GUID, expected " MODEL_GUID;
    if (problem != NULL) {
        cb->logger(cb->componentEnvironment, name ? name : "?", fmi2Error, "logStatusError", "%s", problem);
        return NULL;
    }
    c = cb->allocateMemory(1, sizeof *c);
    if (c == NULL || (c->name = cb->allocateMemory(strlen(name) + 1, 1)) == NULL) {
        if (c != NULL) cb->freeMemory(c);
        return NULL;
    }
    strcpy(c->name, name);
    c->cb = *cb;
    c->logging_on = logging_on;
    c->stop_time = INFINITY;
    reset_state(&c->s);
    message(c, fmi2OK, "fmi2Instantiate: GUID %s", guid);
    return c;
}

void fmi2FreeInstance(fmi2Component comp) {
    Instance *c = (Instance *)comp;
    if (c == NULL) return;
    message(c, fmi2OK, "fmi2FreeInstance");
    c->cb.freeMemory(c->name);
    c->cb.freeMemory(c);
}

fmi2Status fmi2SetDebugLogging(fmi2Component comp, fmi2Boolean logging_on, size_t n, const fmi2String categories[]) {
    ENTER(ANY_PHASE);
    (void)n, (void)categories;
    c->logging_on = logging_on;
    return fmi2OK;
}

fmi2Status fmi2SetupExperiment(fmi2Component comp, fmi2Boolean tolerance_defined, fmi2Real tolerance,
                               fmi2Real start_time, fmi2Boolean stop_time_defined, fmi2Real stop_time) {
    ENTER(IN(INSTANTIATED));
    (void)tolerance_defined, (void)tolerance;
    c->s.time = start_time;
    c->stop_time = stop_time_defined ? stop_time : INFINITY;
    message(c, fmi2OK, "fmi2SetupExperiment: start time %g", start_time);
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component comp) {
    ENTER(IN(INSTANTIATED));
    c->s.phase = INITIALIZATION_MODE;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component comp) {
    ENTER(IN(INITIALIZATION_MODE));
    c->s.v[X] = c->s.v[X0];
    c->s.phase = STEP_COMPLETE;
    message(c, fmi2OK, "fmi2ExitInitializationMode: x = %g at t = %g", c->s.v[X], c->s.time);
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component comp) {
    ENTER(IN(STEP_COMPLETE) | IN(STEP_FAILED));
    c->s.phase = TERMINATED;
    message(c, fmi2OK, "fmi2Terminate at t = %g", c->s.time);
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component comp) {
    ENTER(ANY_PHASE);
    reset_state(&c->s);
    return fmi2OK;
}

/* ---------------------------------------------------------------- variables */
#define READABLE (IN(INITIALIZATION_MODE) | IN(STEP_COMPLETE) | IN(STEP_FAILED) | IN(TERMINATED) | IN(ERROR))
#define WRITABLE (IN(INSTANTIATED) | IN(INITIALIZATION_MODE) | IN(STEP_COMPLETE))

fmi2Status fmi2GetReal(fmi2Component comp, const fmi2ValueReference vr[], size_t n, fmi2Real value[]) {
    ENTER(READABLE);
    for (size_t i = 0; i < n; i++) {
        if (vr[i] >= N_VARIABLES) return fail(c, "fmi2GetReal: unknown value reference %u", vr[i]);
        value[i] = current(&c->s, vr[i]);
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component comp, const fmi2ValueReference vr[], size_t n, const fmi2Real value[]) {
    ENTER(WRITABLE);
    for (size_t i = 0; i < n; i++) {
        if (vr[i] >= N_VARIABLES) return fail(c, "fmi2SetReal: unknown value reference %u", vr[i]);
        if (vr[i] == X || vr[i] == Y) return fail(c, "fmi2SetReal: %s is an output", NAMES[vr[i]]);
        if (vr[i] != U && c->s.phase == STEP_COMPLETE)
            return fail(c, "fmi2SetReal: %s is a fixed parameter, set before fmi2ExitInitializationMode", NAMES[vr[i]]);
        c->s.v[vr[i]] = value[i];
    }
    return fmi2OK;
}

/* The FMU has Real variables only. */
static fmi2Status no_variable(Instance *c, const char *function, const fmi2ValueReference vr[], size_t n) {
    return n == 0 ? fmi2OK : fail(c, "%s: unknown value reference %u (the FMU has only Reals)", function, vr[0]);
}

fmi2Status fmi2GetInteger(fmi2Component comp, const fmi2ValueReference vr[], size_t n, fmi2Integer value[]) {
    ENTER(READABLE);
    (void)value;
    return no_variable(c, __func__, vr, n);
}

fmi2Status fmi2GetBoolean(fmi2Component comp, const fmi2ValueReference vr[], size_t n, fmi2Boolean value[]) {
    ENTER(READABLE);
    (void)value;
    return no_variable(c, __func__, vr, n);
}

fmi2Status fmi2GetString(fmi2Component comp, const fmi2ValueReference vr[], size_t n, fmi2String value[]) {
    ENTER(READABLE);
    (void)value;
    return no_variable(c, __func__, vr, n);
}

fmi2Status fmi2SetInteger(fmi2Component comp, const fmi2ValueReference vr[], size_t n, const fmi2Integer value[]) {
    ENTER(WRITABLE);
    (void)value;
    return no_variable(c, __func__, vr, n);
}

fmi2Status fmi2SetBoolean(fmi2Component comp, const fmi2ValueReference vr[], size_t n, const fmi2Boolean value[]) {
    ENTER(WRITABLE);
    (void)value;
    return no_variable(c, __func__, vr, n);
}

fmi2Status fmi2SetString(fmi2Component comp, const fmi2ValueReference vr[], size_t n, const fmi2String value[]) {
    ENTER(WRITABLE);
    (void)value;
    return no_variable(c, __func__, vr, n);
}

/* ---------------------------------------------------------------- FMU state */
fmi2Status fmi2GetFMUstate(fmi2Component comp, fmi2FMUstate *state) {
    ENTER(ANY_PHASE);
    if (*state == NULL && (*state = c->cb.allocateMemory(1, sizeof(State))) == NULL)
        return fail(c, "fmi2GetFMUstate: out of memory");
    memcpy(*state, &c->s, sizeof(State));
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component comp, fmi2FMUstate state) {
    ENTER(ANY_PHASE);
    if (state == NULL) return fail(c, "fmi2SetFMUstate: no state");
    memcpy(&c->s, state, sizeof(State));
    return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component comp, fmi2FMUstate *state) {
    ENTER(ANY_PHASE);
    c->cb.freeMemory(*state);
    *state = NULL;
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component comp, fmi2FMUstate state, size_t *size) {
    ENTER(ANY_PHASE);
    (void)state;
    *size = sizeof(State);
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component comp, fmi2FMUstate state, fmi2Byte bytes[], size_t size) {
    ENTER(ANY_PHASE);
    if (state == NULL || size < sizeof(State)) return fail(c, "fmi2SerializeFMUstate: no state or buffer too small");
    memcpy(bytes, state, sizeof(State));
    return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component comp, const fmi2Byte bytes[], size_t size, fmi2FMUstate *state) {
    ENTER(ANY_PHASE);
    if (size != sizeof(State)) return fail(c, "fmi2DeSerializeFMUstate: %zu bytes, expected %zu", size, sizeof(State));
    if (*state == NULL && (*state = c->cb.allocateMemory(1, sizeof(State))) == NULL)
        return fail(c, "fmi2DeSerializeFMUstate: out of memory");
    memcpy(*state, bytes, sizeof(State));
    return fmi2OK;
}

/* ---------------------------------------------------------------- co-simulation */
fmi2Status fmi2DoStep(fmi2Component comp, fmi2Real t, fmi2Real h, fmi2Boolean no_set_state_prior) {
    ENTER(IN(STEP_COMPLETE));
    State *s = &c->s;
    fmi2Real a = s->v[A], stop_at = s->v[STOP_AT];
    fmi2Boolean stop;
    (void)no_set_state_prior;
    if (!(h > 0.0)) return fail(c, "fmi2DoStep: the step size %g is not > 0", h);
    if (fabs(t - s->time) > TOLERANCE(t))
        return fail(c, "fmi2DoStep: the communication point %.17g is not the FMU's time %.17g", t, s->time);
    if (t + h > c->stop_time + TOLERANCE(c->stop_time))
        return fail(c, "fmi2DoStep: a step to %g passes the stop time %g of fmi2SetupExperiment", t + h, c->stop_time);
    stop = t + h > stop_at + TOLERANCE(stop_at);
    if (stop) h = fmax(stop_at - t, 0.0);
    s->v[X] = exp(a * h) * s->v[X] + (a == 0.0 ? h : expm1(a * h) / a) * s->v[B] * s->v[U];
    if (!stop) {
        s->time = t + h;
        return fmi2OK;
    }
    s->time = stop_at;
    s->terminated = fmi2True;
    s->phase = STEP_FAILED;
    message(c, fmi2Discard, "fmi2DoStep: stop_at = %g reached, the FMU requests the end of the simulation", stop_at);
    return fmi2Discard;
}

fmi2Status fmi2GetRealStatus(fmi2Component comp, const fmi2StatusKind kind, fmi2Real *value) {
    ENTER(IN(STEP_COMPLETE) | IN(STEP_FAILED) | IN(TERMINATED));
    if (kind != fmi2LastSuccessfulTime) return fmi2Discard;
    *value = c->s.time;
    return fmi2OK;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component comp, const fmi2StatusKind kind, fmi2Boolean *value) {
    ENTER(IN(STEP_COMPLETE) | IN(STEP_FAILED) | IN(TERMINATED));
    if (kind != fmi2Terminated) return fmi2Discard;
    *value = c->s.terminated;
    return fmi2OK;
}

/* The steps are synchronous: no status is pending. */
fmi2Status fmi2GetStatus(fmi2Component comp, const fmi2StatusKind kind, fmi2Status *value) {
    ENTER(IN(STEP_COMPLETE) | IN(STEP_FAILED) | IN(TERMINATED));
    (void)kind, (void)value;
    return fmi2Discard;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component comp, const fmi2StatusKind kind, fmi2Integer *value) {
    ENTER(IN(STEP_COMPLETE) | IN(STEP_FAILED) | IN(TERMINATED));
    (void)kind, (void)value;
    return fmi2Discard;
}

fmi2Status fmi2GetStringStatus(fmi2Component comp, const fmi2StatusKind kind, fmi2String *value) {
    ENTER(IN(STEP_COMPLETE) | IN(STEP_FAILED) | IN(TERMINATED));
    (void)kind, (void)value;
    return fmi2Discard;
}

/* ---------------------------------------------------------------- not provided
   (modelDescription: no directional derivatives, canInterpolateInputs="false",
   maxOutputDerivativeOrder="0", canRunAsynchronuously="false") */
#define NOT_PROVIDED                                                 \
    ENTER(ANY_PHASE);                                                \
    return fail(c, "%s is not provided by this FMU", __func__)

fmi2Status fmi2GetDirectionalDerivative(fmi2Component comp, const fmi2ValueReference unknowns[], size_t n_unknowns,
                                        const fmi2ValueReference knowns[], size_t n_knowns,
                                        const fmi2Real dv_known[], fmi2Real dv_unknown[]) {
    (void)unknowns, (void)n_unknowns, (void)knowns, (void)n_knowns, (void)dv_known, (void)dv_unknown;
    NOT_PROVIDED;
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component comp, const fmi2ValueReference vr[], size_t n,
                                       const fmi2Integer order[], const fmi2Real value[]) {
    (void)vr, (void)n, (void)order, (void)value;
    NOT_PROVIDED;
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component comp, const fmi2ValueReference vr[], size_t n,
                                        const fmi2Integer order[], fmi2Real value[]) {
    (void)vr, (void)n, (void)order, (void)value;
    NOT_PROVIDED;
}

fmi2Status fmi2CancelStep(fmi2Component comp) { NOT_PROVIDED; }
