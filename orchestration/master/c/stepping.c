/* The master's compiled stepping loop: a stretch of fixed communication steps, the twin of the
   Python loop of orchestration/master/execution.py (Execution._advance), which it equals bit for
   bit. orchestration/master/compiled.py builds its plan from the Python loop's compiled calls
   (the same FMI functions, instances, value references and buffers) and handles everything else.

   One step: every FMU's doStep from t_k (in the plan's order), t_{k+1} = t0 + (k+1) h (computed,
   never accumulated), the exchange's gets and sets in their order, then one row of the recorder
   (the time, then each group of columns: a copy of a signals array, whole or gathered).

   cloop_run returns at the stop, when the recorder's chunk is full, after slice_ns of wall time
   (Python checks for signals and tells its observers), after a step in which an FMI 3.0 FMU asked
   to end the simulation (terminateSimulation with a completed step), and at the first call whose
   status is worse than warning or fmi3DoStep asking for event mode or returning early: the caller
   makes the same decisions as the Python loop from the action's index and the status. */

#include <linux/futex.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>
#include <sys/syscall.h>
#include <time.h>
#include <unistd.h>

enum { GET = 0, SET = 1, DO_STEP2 = 2, DO_STEP3 = 3 };
/* How values move between a call's buffer and its signals array (exchange.py's _compile_call). */
enum { DIRECT = 0, SCATTER = 1, GATHER = 2, CONVERT = 3 };
/* The C types of the storages (fmi.py's STORAGES): the values of a converted set. */
enum { F64, F32, I8, U8, I16, U16, I32, U32, I64, U64, BOOL };
enum { STOPPED = 0, FULL = 1, SLICE = 2, ENDING = 3, FAILED = 4, REFUSED = 5 };
#define WARNING 1

typedef int (*Access2)(void *, const uint32_t *, size_t, void *);
typedef int (*Access3)(void *, const uint32_t *, size_t, void *, size_t);
typedef int (*DoStep2)(void *, double, double, int);
typedef int (*DoStep3)(void *, double, double, bool, bool *, bool *, bool *, double *);

typedef struct {
    int32_t kind, move;
    int32_t counts;        /* the call takes nValues (FMI 3.0) */
    int32_t timer;         /* the instance's index among the timers */
    void *function, *instance;
    const uint32_t *vrs;
    int64_t n;
    void *buffer;          /* what the call reads or writes */
    void *array;           /* SCATTER, GATHER, CONVERT: the signals array of the slots */
    const int64_t *index;  /* its slots */
    int32_t buffer_type, array_type, itemsize, unused;
    bool *event, *terminate, *early;  /* fmi3DoStep's outputs */
    double *last;
} Action;

typedef struct {           /* one group of a recorder's columns: a row is a copy of live */
    const char *live;
    const int64_t *index;  /* the slots copied; NULL: the whole array */
    int64_t count, itemsize;
    char *rows;            /* row 0 of the recorder's buffer of this group */
} Columns;

typedef struct {
    const Action *actions; /* the doSteps, then the exchange */
    int64_t steps, exchange;
    const Columns *columns;
    int64_t groups;
    double *time;          /* the recorder's time column; NULL: nothing recorded */
} Plan;

typedef struct {
    int64_t k, stop_step;  /* k: in, the steps done; out, after the stretch */
    double t0, h;
    int64_t slice_ns;
    int64_t row, rows;     /* the recorder's next row, and its chunk's rows */
    int32_t action, status;/* FAILED, REFUSED: the action (its index) and its status */
    uint8_t *ended;        /* per doStep: its FMU asked to end the simulation (ENDING) */
    double *seconds;       /* per timer: seconds in FMI calls; NULL: not timed */
    int64_t *calls;
    const uint8_t *owner;  /* cloop_run_parallel: per timer, the thread that calls its instance (0 or 1) */
} Run;

static int64_t now_ns(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (int64_t)ts.tv_sec * 1000000000 + ts.tv_nsec;
}

/* One value of type ``type`` at ``p``, into ``out`` of type ``to`` (numpy's cast for the types a
   connection allows: floats to floats, integers to integers that hold them, Booleans to Booleans). */
static void convert(const char *p, int type, char *out, int to) {
    double f = 0;
    int64_t i = 0;
    uint64_t u = 0;
    int floating = 0, unsigned_ = 0;
    switch (type) {
    case F64: f = *(const double *)p; floating = 1; break;
    case F32: f = *(const float *)p; floating = 1; break;
    case I8: i = *(const int8_t *)p; break;
    case U8: i = *(const uint8_t *)p; break;
    case I16: i = *(const int16_t *)p; break;
    case U16: i = *(const uint16_t *)p; break;
    case I32: i = *(const int32_t *)p; break;
    case U32: i = *(const uint32_t *)p; break;
    case I64: i = *(const int64_t *)p; break;
    case U64: u = *(const uint64_t *)p; unsigned_ = 1; break;
    case BOOL: i = *(const bool *)p; break;
    }
    if (unsigned_) i = (int64_t)u;
    switch (to) {
    case F64: *(double *)out = floating ? f : (double)i; break;
    case F32: *(float *)out = floating ? (float)f : (float)i; break;
    case I8: *(int8_t *)out = (int8_t)i; break;
    case U8: *(uint8_t *)out = (uint8_t)i; break;
    case I16: *(int16_t *)out = (int16_t)i; break;
    case U16: *(uint16_t *)out = (uint16_t)i; break;
    case I32: *(int32_t *)out = (int32_t)i; break;
    case U32: *(uint32_t *)out = (uint32_t)i; break;
    case I64: *(int64_t *)out = i; break;
    case U64: *(uint64_t *)out = unsigned_ ? u : (uint64_t)i; break;
    case BOOL: *(bool *)out = floating ? f != 0 : i != 0; break;
    }
}

static void move_in(const Action *a) {  /* before a set: the buffer from the array */
    int64_t size = a->itemsize;
    char *buffer = a->buffer;
    const char *array = a->array;
    if (a->move == GATHER) {
        for (int64_t j = 0; j < a->n; j++) memcpy(buffer + j * size, array + a->index[j] * size, (size_t)size);
    } else if (a->move == CONVERT) {
        static const int64_t SIZES[] = {8, 4, 1, 1, 2, 2, 4, 4, 8, 8, sizeof(bool)};
        int64_t from = SIZES[a->array_type];
        for (int64_t j = 0; j < a->n; j++)
            convert(array + a->index[j] * from, a->array_type, buffer + j * size, a->buffer_type);
    }
}

static void move_out(const Action *a) {  /* after a get: the array from the buffer */
    int64_t size = a->itemsize;
    const char *buffer = a->buffer;
    char *array = a->array;
    for (int64_t j = 0; j < a->n; j++) memcpy(array + a->index[j] * size, buffer + j * size, (size_t)size);
}

static int call(const Action *a, double t, double h) {
    switch (a->kind) {
    case DO_STEP2:
        return ((DoStep2)a->function)(a->instance, t, h, 1);
    case DO_STEP3:
        return ((DoStep3)a->function)(a->instance, t, h, true, a->event, a->terminate, a->early, a->last);
    default:
        if (a->counts) return ((Access3)a->function)(a->instance, a->vrs, (size_t)a->n, a->buffer, (size_t)a->n);
        return ((Access2)a->function)(a->instance, a->vrs, (size_t)a->n, a->buffer);
    }
}

static int timed_call(const Action *a, double t, double h, Run *run) {
    if (run->seconds == NULL) return call(a, t, h);
    int64_t start = now_ns();
    int status = call(a, t, h);
    run->seconds[a->timer] += (double)(now_ns() - start) * 1e-9;
    run->calls[a->timer] += 1;
    return status;
}

static void record(const Plan *plan, Run *run, double t) {
    int64_t row = run->row;
    plan->time[row] = t;
    for (int64_t g = 0; g < plan->groups; g++) {
        const Columns *c = &plan->columns[g];
        char *out = c->rows + row * c->count * c->itemsize;
        if (c->index == NULL) {
            memcpy(out, c->live, (size_t)(c->count * c->itemsize));
        } else {
            for (int64_t j = 0; j < c->count; j++)
                memcpy(out + j * c->itemsize, c->live + c->index[j] * c->itemsize, (size_t)c->itemsize);
        }
    }
    run->row = row + 1;
}

/* The actions [from, to) (of ``self``'s instances, if ``owner``): 0, or the code of the first
   failure (FAILED, REFUSED), its index and status in *action and *status. */
static int actions(const Plan *plan, Run *run, int64_t from, int64_t to, double t, const uint8_t *owner, int self,
                   int *ending, int32_t *action, int32_t *status) {
    for (int64_t i = from; i < to; i++) {
        const Action *a = &plan->actions[i];
        if (owner != NULL && owner[a->timer] != self) continue;
        if (a->kind == SET) move_in(a);
        int result = timed_call(a, t, run->h, run);
        if (result > WARNING) {
            *action = (int32_t)i, *status = result;
            return FAILED;
        }
        if (a->kind == GET && a->move == SCATTER) move_out(a);
        if (a->kind == DO_STEP3) {
            if (*a->event || *a->early) {
                *action = (int32_t)i, *status = result;
                return REFUSED;
            }
            if (*a->terminate) run->ended[i] = 1, *ending = 1;
        }
    }
    return 0;
}

int cloop_run(const Plan *plan, Run *run) {
    const double t0 = run->t0, h = run->h;
    const int64_t deadline = now_ns() + run->slice_ns;
    int64_t k = run->k;
    double t = t0 + (double)k * h;
    int code = STOPPED;
    while (k < run->stop_step) {
        if (plan->time != NULL && run->row >= run->rows) {
            code = FULL;
            break;
        }
        int ending = 0;
        code = actions(plan, run, 0, plan->steps, t, NULL, 0, &ending, &run->action, &run->status);
        if (code) goto out;
        k += 1;
        t = t0 + (double)k * h;
        code = actions(plan, run, plan->steps, plan->steps + plan->exchange, t, NULL, 0, &ending, &run->action,
                       &run->status);
        if (code) goto out;
        if (plan->time != NULL) record(plan, run, t);
        if (ending) {
            code = ENDING;
            break;
        }
        if (now_ns() >= deadline) {
            code = SLICE;
            break;
        }
    }
out:
    run->k = k;
    return code;
}

/* ---------------------------------------------------------------- two threads

   A step's doSteps are independent (no value is exchanged between them), and so are, in Jacobi's
   exchange, which reads every output and then sets every input, its gets and its sets: two
   threads each call their own instances (run->owner) in each of a step's three phases (doSteps,
   gets, sets) and meet at a barrier after every phase; any other exchange (Gauss-Seidel's, in the
   feedthrough graph's order) is made by the main thread alone, the second and last phase. After the
   doSteps and the gets every call of the phase before is done, so a get sees its FMU stepped and a
   set the values of every get; the recorder's row is written by the main thread after the sets,
   while the worker steps its FMUs on (a doStep touches no signal). Both threads stop at the first failure in the
   plan's order, as the loop above would: a phase with a failure ends the stretch after it, and
   the failure reported is the one of the lowest action index (the other thread may have made the
   calls of its instances that come after it in that phase, which the loop above would not). */

typedef struct {
    atomic_int count, sense, sleeping;
} Barrier;

/* Two threads meet: the first to arrive spins a while (some 10 us), then sleeps on a futex
   (a loaded machine may not run the other thread soon); the second flips the sense and wakes it if
   a thread sleeps. Either the second sees ``sleeping`` or the first sees the new sense (both
   sequentially consistent), so no wake-up is lost. */
static void meet(Barrier *b, int *sense) {
    int mine = !*sense;
    *sense = mine;
    if (atomic_fetch_add(&b->count, 1) == 1) {
        atomic_store(&b->count, 0);
        atomic_store(&b->sense, mine);
        if (atomic_load(&b->sleeping)) syscall(SYS_futex, (int *)&b->sense, FUTEX_WAKE_PRIVATE, 1, NULL, NULL, 0);
        return;
    }
    for (unsigned spins = 0; atomic_load(&b->sense) != mine; spins++) {
        if (spins < 20000) continue;
        atomic_fetch_add(&b->sleeping, 1);   /* a count, not a flag: this thread's own, late decrement */
        if (atomic_load(&b->sense) != mine)  /* must not undo the other's increment at the next barrier */
            syscall(SYS_futex, (int *)&b->sense, FUTEX_WAIT_PRIVATE, !mine, NULL, NULL, 0);
        atomic_fetch_sub(&b->sleeping, 1);
    }
}

typedef struct {
    const Plan *plan;
    Run *run;
    int64_t gets;          /* the exchange's gets, before its sets; -1: the main thread makes the exchange */
    int64_t deadline;
    Barrier barrier;
    int64_t k;             /* the steps done */
    atomic_int more;       /* the main thread's verdict before the sets' barrier: another step follows */
    /* per phase (two in turn: a thread is at most one phase ahead of the other) and thread: the
       first failure of its calls */
    int code[2][2];
    int32_t action[2][2], status[2][2];
    int ending[2];
} Shared;

/* Phase ``p``'s actions [from, to): of thread ``self``'s instances, or (``alone``) all of them by
   the main thread; then, both threads, its failure of the lowest action index, or 0. */
static int phase(Shared *s, int self, int64_t p, int64_t from, int64_t to, int alone, double t, int *sense) {
    int slot = (int)(p & 1), pick = -1;
    if (alone && self != 0) from = to;
    s->code[slot][self] = actions(s->plan, s->run, from, to, t, alone ? NULL : s->run->owner, self, &s->ending[self],
                                  &s->action[slot][self], &s->status[slot][self]);
    meet(&s->barrier, sense);
    for (int i = 0; i < 2; i++)
        if (s->code[slot][i] && (pick < 0 || s->action[slot][i] < s->action[slot][pick])) pick = i;
    if (pick < 0) return 0;
    if (self == 0) s->run->action = s->action[slot][pick], s->run->status = s->status[slot][pick];
    return s->code[slot][pick];
}

/* Whether another step follows this one (k -> k + 1), the main thread's verdict before the step's
   last barrier: the worker reads it after that barrier. */
static void verdict(Shared *s, int64_t k) {
    const Run *run = s->run;
    int room = s->plan->time == NULL || run->row + 1 < run->rows;
    atomic_store(&s->more, k + 1 < run->stop_step && room && !s->ending[0] && !s->ending[1] &&
                           now_ns() < s->deadline);
}

static int phases(Shared *s, int self) {
    const Plan *plan = s->plan;
    Run *run = s->run;
    const int split = s->gets >= 0;   /* Jacobi's exchange: its gets, then its sets, by both threads */
    const int64_t end = plan->steps + plan->exchange, sets = split ? plan->steps + s->gets : end;
    const double t0 = run->t0, h = run->h;
    int sense = 0, code;
    int64_t p = 0;
    for (int64_t k = run->k;; k++) {
        double t = t0 + (double)k * h, next = t0 + (double)(k + 1) * h;
        if ((code = phase(s, self, p++, 0, plan->steps, 0, t, &sense))) return code;
        if (self == 0) s->k = k + 1;
        if (self == 0 && !split) verdict(s, k);
        if ((code = phase(s, self, p++, plan->steps, sets, !split, next, &sense))) return code;
        if (split) {   /* the sets, by both */
            if (self == 0) verdict(s, k);
            if ((code = phase(s, self, p++, sets, end, 0, next, &sense))) return code;
        }
        if (self == 0 && plan->time != NULL) record(plan, run, next);
        if (!atomic_load(&s->more)) return 0;
    }
}

static void *worker(void *shared) {
    phases(shared, 1);
    return NULL;
}

/* cloop_run on two threads (run->owner); ``gets``: the exchange's gets, which come before its sets
   (Jacobi's), or -1: the exchange is made by the main thread alone. */
int cloop_run_parallel(const Plan *plan, Run *run, int64_t gets) {
    if (run->k >= run->stop_step) return STOPPED;
    if (plan->time != NULL && run->row >= run->rows) return FULL;
    static Shared zero;
    Shared s = zero;
    s.plan = plan, s.run = run, s.gets = gets, s.k = run->k, s.deadline = now_ns() + run->slice_ns;
    pthread_t thread;
    if (pthread_create(&thread, NULL, worker, &s) != 0) return cloop_run(plan, run);   /* one thread, then */
    int code = phases(&s, 0);
    pthread_join(thread, NULL);
    run->k = s.k;
    if (code) return code;
    return s.ending[0] || s.ending[1] ? ENDING : SLICE;
}

/* Seconds that timing one call adds outside the interval it measures (timing.py's cost_per_call
   for this loop's clock): the best of 5 rounds of ``calls`` empty timed intervals. */
double cloop_timing_cost(int64_t calls) {
    double best = 1.0;
    for (int round = 0; round < 5; round++) {
        double inside = 0;
        int64_t start = now_ns();
        for (int64_t i = 0; i < calls; i++) {
            int64_t a = now_ns();
            inside += (double)(now_ns() - a) * 1e-9;
        }
        double outside = ((double)(now_ns() - start) * 1e-9 - inside) / (double)calls;
        if (outside < best) best = outside;
    }
    return best > 0 ? best : 0;
}
