/* fmus standalone: one instance of a standalone FMU, as fmus/runtime/slave.py's AdapterSlave is
 * one, and its life cycle.
 *
 * The instance holds what the adapter base holds: the values by value reference, the phase
 * (FMI's state machine), the exact clock (fmus/runtime/clock.py), the flags dirty, needs_setup
 * and model_ready, the error state (the first error's message, until an FMU state is set or the
 * instance reset), and the model's memory. Everything an FMU state copies is in Snapshot (the
 * phase is not: fmus/runtime/snapshot.py does not keep it either).
 *
 * The units of the layer each own one concept: this one the instance and its phases, the model's
 * set-up and the refresh of the outputs; access.c the getters and setters; step.c doStep; state.c
 * FMU states and their bytes, state_calls.c the FMI functions on them; rules.c the parameter
 * rules; log.c the messages; fmi2.c and fmi3.c (+ fmi3_values.c) the FMI functions of each
 * version, on these units. Every failure goes through fmus_fail, which logs the message
 * as the adapter base does, enters the error state and raises the status the FMI call returns
 * (Instance.reported, the shim's fmus_report_status).
 */
#ifndef FMUS_STANDALONE_INSTANCE_H
#define FMUS_STANDALONE_INSTANCE_H

#include <stddef.h>

#include "../common/registry.h"
#include "model.h"
#include "../common/platform.h"

FMUS_INTERNAL_BEGIN

/* The phases (fmus/runtime/phases.py) */
enum { FMUS_INSTANTIATED, FMUS_INITIALIZATION, FMUS_STEP, FMUS_TERMINATED };

/* Room for one message, and for the error state's */
#define FMUS_TEXT_SIZE 4096
#define FMUS_ERROR_SIZE 2048

/* The FMU's time as fmus/runtime/clock.py keeps it: time = base + count * step */
typedef struct {
    double time, base, step, count;
} Clock;

/* What an FMU state is made of (the Python runtime's Snapshot). */
typedef struct {
    Clock clock;
    double start_time;
    int dirty;                      /* the outputs must be recomputed before they are read */
    int needs_setup;                /* the model must be set up (again) before it is used */
    int model_ready;                /* the model has been set up */
    int has_error;                  /* the error state, with the first error's message: */
    char error[FMUS_ERROR_SIZE];
    double *reals;                  /* the values by value reference: Real ones */
    int *ints;                      /* Integer and Boolean ones (0 or 1) */
    unsigned char *model;           /* the model's memory */
} Snapshot;

struct State;
struct Instance;

/* How the FMI version's file hands a message to the host (text as it is to be given). */
typedef void (*Emit)(const struct Instance *instance, int status, const char *category, const char *text);

typedef struct Instance {
    const FmuTable *table;
    FmusHandle *handle;             /* the host's handle of this instance */
    int version;                    /* 2: FMI 2.0, 3: FMI 3.0 */
    char *name;                     /* instanceName */
    Emit emit;
    void (*logger)(void);           /* the host's logger, of the version's type, and its first */
    void *environment;              /* argument (fmi2ComponentEnvironment, fmi3InstanceEnvironment) */
    int logging_on;                 /* loggingOn, or fmiXSetDebugLogging's */
    int all_categories;             /* no categories given: every one is logged */
    unsigned char *category_on;     /* by log category of the table, then "cppfmu" and "" */
    int reported;                   /* the worst status reported during the current FMI call */
    int phase;
    double stop_time;
    int stop_defined;
    double last_successful_time;    /* FMI 2.0's fmi2LastSuccessfulTime (NaN before a step) */
    Snapshot now;                   /* the instance's own state */
    double *parameters, *in, *out;  /* scratch: the model's arguments */
    unsigned char *model_copy;      /* scratch: the model's memory before a set-up that may fail, */
    double *saved_reals;            /* and the values before a set of tunable parameters */
    int *saved_ints;
    struct State *states;           /* the FMU states taken from this instance and not freed */
} Instance;

/* The handles of this library's instances and FMU states (the only global state). */
extern FmusRegistry fmus_handles;

/* A new instance of `table` for FMI `version` in its Instantiated state, with its handle, or
 * NULL (out of memory). */
Instance *fmus_instance_new(const FmuTable *table, int version, const char *name, int logging_on, Emit emit,
                            void (*logger)(void), void *environment);
/* Free the instance, its handle and the FMU states left. */
void fmus_instance_free(Instance *instance);

/* The calls of both FMI versions on a host's handle `c`. */
/* The live instance of the handle, or NULL. */
Instance *fmus_instance_of(const void *c);
/* The instance of the handle for the FMI call `function`, its reported status cleared; NULL if
 * the handle is no live instance (said on stderr, naming the call, which returns an error). */
Instance *fmus_enter(const void *c, const char *function);
/* The start of the FMI call `name` on the handle `c`: its `instance`, or return `error`; _AS: of
 * the call whose name is the string `function`. */
#define FMUS_ENTER(name, error) FMUS_ENTER_AS(#name, error)
#define FMUS_ENTER_AS(function, error)                                         \
    Instance *instance = fmus_enter(c, function);                              \
    if (!instance)                                                             \
        return error
/* The call's own status merged with the worst the layer reported during it. */
int fmus_leave(const Instance *instance, int status);
/* fmiXFreeInstance `function`: nothing for NULL, the refusal on stderr for a handle that is no
 * live instance, else the instance freed. */
void fmus_instance_release(const void *c, const char *function);
/* The Instantiated state again with the start values, as a new instance (fmiXReset). */
void fmus_instance_reset(Instance *instance);

/* The phases: setupExperiment (FMI 3.0: the times of enterInitializationMode), `call` in the
 * message of a start that is not finite; enter and exit Initialization Mode, terminate. */
void fmus_setup_experiment(Instance *instance, const char *call, double start, int stop_defined, double stop);
void fmus_enter_initialization(Instance *instance);
void fmus_exit_initialization(Instance *instance);
void fmus_terminate(Instance *instance);

/* Bring the outputs up to date (set-up if needed, evaluate, checks), as AdapterSlave._refresh. */
void fmus_refresh(Instance *instance);
/* Set the model up from the parameter values (the rules checked first): 1 on success, else 0
 * and the exception's text ("ValueError: ...") in `why`. keep_state as <p>_setup's. */
int fmus_setup_model(Instance *instance, int keep_state, char *why, size_t size);
/* The model's inputs from the values into instance->in. */
void fmus_gather(Instance *instance);
/* instance->out into the outputs: -1 if every Real output is finite, else the value reference of
 * the first that is not (AdapterSlave._check_outputs), which fmus_fail_output reports for `call`
 * at time t. */
long fmus_publish(Instance *instance);
void fmus_fail_output(Instance *instance, const char *call, long vr, double t);
/* The exception text of the model's failure `code` at t (h: 0 after evaluate or setup); its
 * status, FMUS_DISCARD or FMUS_ERROR. */
int fmus_explain(Instance *instance, int code, double t, double h, char *text, size_t size);

/* The failure `message` of an FMI call with `status`: logged as the adapter base logs it, the
 * error state entered (if not yet in it), the status reported. */
void fmus_fail(Instance *instance, int status, const char *message);
/* fmus_fail with "<what> failed at t=<t>: <exception text>" (AdapterSlave._fail_hook). */
void fmus_fail_hook(Instance *instance, int status, const char *what, double t, const char *exception);

/* The phase's name in messages ("Step" in "not allowed in Step Mode"). */
const char *fmus_phase_name(int phase);
/* The value of variable vr as a double (Integer and Boolean ones too). */
double fmus_value(const Snapshot *s, const FmuTable *table, unsigned vr);

FMUS_INTERNAL_END

#endif /* FMUS_STANDALONE_INSTANCE_H */
