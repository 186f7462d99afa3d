/* fmus shim: the Python slave's values, attached to its instance, and what the shim does with them
 * without entering Python (values.c: the attachment and the fast getters and setters; native.c:
 * the native model's evaluation and steps).
 *
 * The slave's values (fmus/runtime/store.py) are attached while it is created: the shim answers
 * a getter from them while control[FRESH] is 1 and every value reference is of the type, and
 * stores a setter's values while control[SETTABLE] is 1 and every one is a free input of the type
 * (and finite); any other call goes to Python, which checks it and says what is wrong. */
#ifndef FMUS_SHIM_VALUES_H
#define FMUS_SHIM_VALUES_H

#include <stdbool.h>
#include <stddef.h>

#include "platform.h"

enum { KIND_REAL = 1, KIND_INTEGER = 2, KIND_BOOLEAN = 4, KIND_FREE_INPUT = 8, KIND_FEEDTHROUGH = 16 };
enum { FRESH = 0, SETTABLE = 1, STEPPABLE = 2 };

/* A model the shim evaluates and steps without Python (fmus/runtime/store.py, NativeModel), while
 * control[STEPPABLE] is 1 (Step mode, no error, the model set up). `evaluate` writes the n_out
 * values at time t from the n_in inputs (in_vr: Real, or Boolean as 0.0 or 1.0); `advance`
 * (NULL: the model has no state) moves the model's state from t to t + h with the inputs held:
 * with outputs_after_step 0 from the values at t (the shim evaluates them first), with 1 it leaves
 * the values at `end` in `out` and keeps its new state only where they are all finite. `end` is
 * the FMU's time after the step, as its clock keeps it (base + count * h: not always t + h). Either
 * returns non-zero to leave the call to Python, and then has changed nothing. out[i] is the value
 * of the output out_vr[i] (Real, or Boolean as 0 or 1); NO_OUTPUT: a value that is no output.
 * The shim steps it only while every in_vr and out_vr is a value reference of the attached values
 * (native.c checks them before each use): another offer is left to Python. */
#define NO_OUTPUT 0xffffffffu
typedef struct {
    int (*evaluate)(void *model, double t, const double *in, double *out);
    int (*advance)(void *model, double t, double h, double end, const double *in, double *out);
    void *model;
    const unsigned *in_vr, *out_vr;
    size_t n_in, n_out;
    double *in, *out;               /* n_in and n_out values */
    int outputs_after_step;         /* 1: evaluated at the end of a step; 0: at the next read */
    double time_tolerance;          /* a step's start may differ from the FMU's time by this much,
                                       relative (AdapterSlave.time_tolerance) */
} NativeModel;

/* The FMU's time, kept as fmus/runtime/clock.py keeps it: time = base + count * step. */
enum { TIME = 0, BASE = 1, STEP = 2, COUNT = 3 };

typedef struct {
    double *reals;
    int *ints;                      /* Integer and Boolean values */
    const unsigned char *kinds;
    int *control;
    size_t n;
    double *clock;                  /* NULL: no native model (fmus_attach_native not called) */
    const NativeModel *native;
} Values;

/* The slave's side (fmus/runtime/status.py, through ctypes), during its creation on this thread:
 * its values, then its clock and the model the shim may evaluate and step. 1 if attached. */
FMUS_EXPORT int fmus_attach(double *reals, int *ints, const unsigned char *kinds, int *control, size_t n);
FMUS_EXPORT int fmus_attach_native(double *clock, const NativeModel *native);

/* The values being attached on this thread (the instance being created), or NULL. */
extern FMUS_THREAD_LOCAL Values *shim_attaching;

/* Create the Python slave by `call` (in instantiation and reset), attaching its values to
 * `values`. Thread-local: instantiations on several threads proceed side by side, and no lock is
 * held while Python runs (the GIL is the only one). */
#define ATTACHING(values, call)                                                \
    do {                                                                       \
        Values *outer_ = shim_attaching;                                       \
        (values)->n = 0;                                                       \
        shim_attaching = (values);                                             \
        call;                                                                  \
        shim_attaching = outer_;                                               \
    } while (0)

/* The fast paths: answer the getter or store the setter's values and return 1 where the attached
 * values allow, else 0 (then Python answers). `kind` is KIND_INTEGER or KIND_BOOLEAN for the ints;
 * a Boolean setter stores 0 or 1. */
int fast_get_reals(Values *x, const unsigned vr[], size_t n, double v[]);
int fast_get_ints(Values *x, int kind, const unsigned vr[], size_t n, int v[]);
int fast_get_bools(Values *x, const unsigned vr[], size_t n, bool v[]);
int fast_set_reals(Values *x, const unsigned vr[], size_t n, const double v[]);
int fast_set_ints(Values *x, int kind, const unsigned vr[], size_t n, const int v[]);
int fast_set_bools(Values *x, const unsigned vr[], size_t n, const bool v[]);

/* native.c: bring stale outputs up to date without Python where the model allows (1 if done), and
 * doStep from `point` by `h` (1 if done, 0 to leave the call to Python, nothing changed). */
int native_refresh(const Values *x);
int native_step(const Values *x, double point, double h);

#endif /* FMUS_SHIM_VALUES_H */
