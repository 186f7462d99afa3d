/* A small FMI host in C for the standalone FMUs' tests: Linux (gcc) and Windows (mingw-w64, run
 * under wine), FMI 2.0 and 3.0, loading the FMU's binary at run time as any importing tool does.
 *
 *   host run FMI LIBRARY TOKEN STEPS H VR=VALUE... -- OUT_VR...
 *       Instantiate, set the inputs VR=VALUE (Real) in Initialization Mode, take STEPS steps of H
 *       and print the Real outputs OUT_VR after each, one line a step, as the 16 hex digits of
 *       each double's bits (exact, and the same text on both platforms).
 *   host threads FMI LIBRARY TOKEN THREADS ROUNDS
 *       THREADS threads at once each instantiate, initialize, step and free an instance ROUNDS
 *       times; "ok" if every call succeeded.
 *   host time FMI LIBRARY TOKEN ROUNDS STEPS H [RESOURCES]
 *       The seconds of loading the library, of the first instantiation and initialization, the
 *       median of ROUNDS more, and of a doStep of H (the median of STEPS), on one line. RESOURCES:
 *       the resource location to pass (an FMU that reads its resources: a pythonfmu one).
 *   host tour FMI LIBRARY TOKEN IN_VR OUT_VR
 *       A careless host's calls (wrong references, an output set, the error state, FMU states left
 *       unfreed, serialization into a fresh instance, reset, terminate, freed handles): for
 *       valgrind; "ok" if every answer was the expected one.
 *
 * Exit status 0 on success, 1 if a call did not answer as expected (the line says which). */
#ifndef _WIN32
#define _POSIX_C_SOURCE 200112L     /* clock_gettime */
#endif
#include "fmi2Functions.h"
#include "fmi3Functions.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#ifdef _WIN32
#include <windows.h>
typedef HMODULE Library;
#define OPEN(path) LoadLibraryA(path)
#define SYMBOL(library, name) ((void (*)(void))GetProcAddress(library, name))
typedef HANDLE Thread;
#else
#include <dlfcn.h>
#include <pthread.h>
typedef void *Library;
#define OPEN(path) dlopen(path, RTLD_NOW | RTLD_LOCAL)
typedef pthread_t Thread;
/* dlsym's object pointer as a function pointer: POSIX guarantees it, ISO C does not say */
static void (*SYMBOL(void *library, const char *name))(void)
{
    void (*f)(void);
    void *p = dlsym(library, name);
    memcpy(&f, &p, sizeof f);
    return f;
}
#endif

static Library library;
static int fmi;
static const char *token;
static const char *resources = NULL;    /* NULL: the standalone FMUs read none */

/* An FMI function of the library by its name, or exit. */
static void (*function(const char *name))(void)
{
    void (*f)(void) = SYMBOL(library, name);
    if (!f) {
        printf("FAILED: %s is not exported\n", name);
        exit(1);
    }
    return f;
}
#define F(type, name) ((type)function(#name))

static void check(int holds, const char *what)
{
    if (!holds) {
        printf("FAILED: %s\n", what);
        exit(1);
    }
}

static void logger2(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                    fmi2String message, ...)
{
    (void)env, (void)name, (void)status, (void)category, (void)message;
}

static void logger3(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category, fmi3String message)
{
    (void)env, (void)status, (void)category, (void)message;
}

static const fmi2CallbackFunctions callbacks = {logger2, calloc, free, NULL, NULL};

/* ---------------------------------------------------------------- the calls of either version */

static void *instantiate(const char *name)
{
    if (fmi == 2)
        return F(fmi2InstantiateTYPE *, fmi2Instantiate)(name, fmi2CoSimulation, token,
                                                         resources ? resources : "file:///nowhere", &callbacks,
                                                         fmi2False, fmi2True);
    return F(fmi3InstantiateCoSimulationTYPE *, fmi3InstantiateCoSimulation)(
        name, token, resources ? resources : "/nowhere/", fmi3False, fmi3True, fmi3False, fmi3False, NULL, 0, NULL,
        logger3, NULL);
}

static int initialize(void *c, size_t n, const unsigned *vr, const double *values)
{
    int status;
    if (fmi == 2) {
        status = F(fmi2SetupExperimentTYPE *, fmi2SetupExperiment)(c, fmi2False, 0.0, 0.0, fmi2False, 0.0);
        status |= F(fmi2EnterInitializationModeTYPE *, fmi2EnterInitializationMode)(c);
        status |= n ? F(fmi2SetRealTYPE *, fmi2SetReal)(c, vr, n, values) : 0;
        return status | F(fmi2ExitInitializationModeTYPE *, fmi2ExitInitializationMode)(c);
    }
    status = F(fmi3EnterInitializationModeTYPE *, fmi3EnterInitializationMode)(c, fmi3False, 0.0, 0.0, fmi3False, 0.0);
    status |= n ? F(fmi3SetFloat64TYPE *, fmi3SetFloat64)(c, vr, n, values, n) : 0;
    return status | F(fmi3ExitInitializationModeTYPE *, fmi3ExitInitializationMode)(c);
}

static int step(void *c, double t, double h)
{
    fmi3Boolean event, terminate, early;
    fmi3Float64 last;
    if (fmi == 2)
        return F(fmi2DoStepTYPE *, fmi2DoStep)(c, t, h, fmi2True);
    return F(fmi3DoStepTYPE *, fmi3DoStep)(c, t, h, fmi3True, &event, &terminate, &early, &last);
}

static int get_reals(void *c, const unsigned *vr, size_t n, double *values)
{
    if (fmi == 2)
        return F(fmi2GetRealTYPE *, fmi2GetReal)(c, vr, n, values);
    return F(fmi3GetFloat64TYPE *, fmi3GetFloat64)(c, vr, n, values, n);
}

static int set_reals(void *c, const unsigned *vr, size_t n, const double *values)
{
    if (fmi == 2)
        return F(fmi2SetRealTYPE *, fmi2SetReal)(c, vr, n, values);
    return F(fmi3SetFloat64TYPE *, fmi3SetFloat64)(c, vr, n, values, n);
}

static void free_instance(void *c)
{
    if (fmi == 2)
        F(fmi2FreeInstanceTYPE *, fmi2FreeInstance)(c);
    else
        F(fmi3FreeInstanceTYPE *, fmi3FreeInstance)(c);
}

static int get_state(void *c, void **s)
{
    return fmi == 2 ? F(fmi2GetFMUstateTYPE *, fmi2GetFMUstate)(c, s) : F(fmi3GetFMUStateTYPE *, fmi3GetFMUState)(c, s);
}

static int set_state(void *c, void *s)
{
    return fmi == 2 ? F(fmi2SetFMUstateTYPE *, fmi2SetFMUstate)(c, s) : F(fmi3SetFMUStateTYPE *, fmi3SetFMUState)(c, s);
}

static int free_state(void *c, void **s)
{
    return fmi == 2 ? F(fmi2FreeFMUstateTYPE *, fmi2FreeFMUstate)(c, s)
                    : F(fmi3FreeFMUStateTYPE *, fmi3FreeFMUState)(c, s);
}

static int serialized_size(void *c, void *s, size_t *n)
{
    return fmi == 2 ? F(fmi2SerializedFMUstateSizeTYPE *, fmi2SerializedFMUstateSize)(c, s, n)
                    : F(fmi3SerializedFMUStateSizeTYPE *, fmi3SerializedFMUStateSize)(c, s, n);
}

static int serialize(void *c, void *s, unsigned char *bytes, size_t n)
{
    return fmi == 2 ? F(fmi2SerializeFMUstateTYPE *, fmi2SerializeFMUstate)(c, s, (fmi2Byte *)bytes, n)
                    : F(fmi3SerializeFMUStateTYPE *, fmi3SerializeFMUState)(c, s, bytes, n);
}

static int deserialize(void *c, const unsigned char *bytes, size_t n, void **s)
{
    return fmi == 2 ? F(fmi2DeSerializeFMUstateTYPE *, fmi2DeSerializeFMUstate)(c, (const fmi2Byte *)bytes, n, s)
                    : F(fmi3DeserializeFMUStateTYPE *, fmi3DeserializeFMUState)(c, bytes, n, s);
}

static int simple(void *c, const char *name2, const char *name3)
{
    typedef int call(void *);
    return ((call *)function(fmi == 2 ? name2 : name3))(c);
}

/* ---------------------------------------------------------------- the commands */

static int run(int argc, char **argv)
{
    unsigned in[64], out[64];
    double values[64], got[64];
    size_t n_in = 0, n_out = 0, i;
    int steps = atoi(argv[0]), k;
    double h = strtod(argv[1], NULL);
    void *c;
    for (i = 2; i < (size_t)argc && strcmp(argv[i], "--") != 0 && n_in < 64; i++) {
        in[n_in] = (unsigned)strtoul(argv[i], NULL, 10);
        values[n_in++] = strtod(strchr(argv[i], '=') + 1, NULL);
    }
    for (i++; i < (size_t)argc && n_out < 64; i++)
        out[n_out++] = (unsigned)strtoul(argv[i], NULL, 10);
    check((c = instantiate("host")) != NULL, "instantiate");
    check(initialize(c, n_in, in, values) == 0, "initialize");
    for (k = 0; k < steps; k++) {
        check(step(c, k * h, h) == 0, "doStep");
        check(get_reals(c, out, n_out, got) == 0, "get the outputs");
        for (i = 0; i < n_out; i++) {
            unsigned long long bits;
            memcpy(&bits, &got[i], sizeof bits);
            printf("%s%016llx", i ? " " : "", bits);
        }
        printf("\n");
    }
    free_instance(c);
    return 0;
}

static double now(void)
{
#ifdef _WIN32
    LARGE_INTEGER count, frequency;
    QueryPerformanceCounter(&count);
    QueryPerformanceFrequency(&frequency);
    return (double)count.QuadPart / (double)frequency.QuadPart;
#else
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
#endif
}

static int by_value(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static double median(double *x, int n)
{
    qsort(x, (size_t)n, sizeof *x, by_value);
    return x[n / 2];
}

static double loaded;                       /* the seconds dlopen took */

static int timing(int argc, char **argv)
{
    int n = atoi(argv[0]), steps = atoi(argv[1]), k;
    double h = strtod(argv[2], NULL), first = 0.0, *times;
    if (argc > 3)
        resources = argv[3];
    check(n > 0 && steps > 0 && (times = malloc(sizeof *times * (size_t)(n > steps ? n : steps))) != NULL, "rounds");
    for (k = -1; k < n; k++) {
        double start = now();
        void *c = instantiate("timed");
        check(c != NULL && initialize(c, 0, NULL, NULL) == 0, "instantiate and initialize");
        if (k < 0)
            first = now() - start;
        else
            times[k] = now() - start;
        if (k == n - 1) {
            double instantiated = median(times, n);
            int j;
            for (j = 0; j < steps; j++) {
                double t0 = now();
                check(step(c, j * h, h) == 0, "doStep");
                times[j] = now() - t0;
            }
            printf("%.9f %.9f %.9f %.9f\n", loaded, first, instantiated, median(times, steps));
        }
        free_instance(c);
    }
    return 0;
}

static int rounds;

static int churn(void)
{
    int r, k;
    for (r = 0; r < rounds; r++) {
        void *c = instantiate("thread");
        if (!c || initialize(c, 0, NULL, NULL) != 0)
            return 1;
        for (k = 0; k < 3; k++)
            if (step(c, k * 0.01, 0.01) != 0)
                return 1;
        free_instance(c);
    }
    return 0;
}

#ifdef _WIN32
static DWORD WINAPI churn_thread(LPVOID unused) { (void)unused; return (DWORD)churn(); }
#else
static void *churn_thread(void *unused) { (void)unused; return churn() ? (void *)1 : NULL; }
#endif

static int threads(int argc, char **argv)
{
    int n = atoi(argv[0]), i, failed = 0;
    Thread all[64];
    (void)argc;
    rounds = atoi(argv[1]);
    check(n > 0 && n <= 64, "1 to 64 threads");
    for (i = 0; i < n; i++) {
#ifdef _WIN32
        all[i] = CreateThread(NULL, 0, churn_thread, NULL, 0, NULL);
#else
        pthread_create(&all[i], NULL, churn_thread, NULL);
#endif
    }
    for (i = 0; i < n; i++) {
#ifdef _WIN32
        DWORD code = 1;
        WaitForSingleObject(all[i], INFINITE);
        GetExitCodeThread(all[i], &code);
        CloseHandle(all[i]);
        failed |= code != 0;
#else
        void *code = NULL;
        pthread_join(all[i], &code);
        failed |= code != NULL;
#endif
    }
    check(!failed, "every thread's instances");
    printf("ok\n");
    return 0;
}

static int tour(int argc, char **argv)
{
    unsigned in = (unsigned)strtoul(argv[0], NULL, 10), out = (unsigned)strtoul(argv[1], NULL, 10);
    unsigned wrong[2] = {99999, 0xffffffffu};
    double one = 1.0, x, y, values[2];
    void *c = instantiate("tour"), *d, *s = NULL, *t = NULL, *fresh = NULL;
    unsigned char *bytes;
    size_t n = 0;
    int k;
    (void)argc;
    check(c != NULL, "instantiate");
    check(get_reals(c, &out, 1, &x) == 0, "a read in Instantiated mode");
    check(initialize(c, 1, &in, &one) == 0, "initialize");
    check(get_state(c, &s) == 0 && get_state(c, &t) == 0, "two states");
    for (k = 0; k < 5; k++)
        check(step(c, k * 0.1, 0.1) == 0, "doStep");
    check(get_reals(c, wrong, 2, values) == 3, "wrong value references are an error");
    check(set_reals(c, &out, 1, &one) == 3, "an output cannot be set");
    check(step(c, 0.5, 0.1) == 3, "the error state refuses a step");
    check(set_state(c, s) == 0 && step(c, 0.0, 0.1) == 0, "a state clears the error state");
    check(get_state(c, &s) == 0, "a state overwritten");
    check(serialized_size(c, s, &n) == 0 && n > 0 && (bytes = malloc(n)) != NULL, "the serialized size");
    check(serialize(c, s, bytes, n - 1) == 3, "a buffer too small is refused");
    check(serialize(c, s, bytes, n) == 0, "serialize");
    check(get_reals(c, &out, 1, &x) == 0, "the output at the state");
    check((d = instantiate("fresh")) != NULL, "a fresh instance");
    check(deserialize(d, bytes, n - 3, &fresh) == 3 && fresh == NULL, "truncated bytes are refused");
    bytes[0] ^= 0xff;
    check(deserialize(d, bytes, n, &fresh) == 3 && fresh == NULL, "foreign bytes are refused");
    bytes[0] ^= 0xff;
    check(deserialize(d, bytes, n, &fresh) == 0 && initialize(d, 0, NULL, NULL) == 0 && set_state(d, fresh) == 0,
          "the bytes restore the state in a fresh instance");
    check(get_reals(d, &out, 1, &y) == 0 && memcmp(&x, &y, sizeof x) == 0, "the same output there");
    free(bytes);
    check(free_state(c, &s) == 0 && s == NULL && free_state(c, &s) == 0, "free a state (and NULL)");
    check(simple(c, "fmi2Terminate", "fmi3Terminate") == 0, "terminate");
    check(set_reals(c, &in, 1, &one) == 3, "no set after terminate");
    check(simple(c, "fmi2Reset", "fmi3Reset") == 0 && initialize(c, 1, &in, &one) == 0, "reset and initialize");
    check(step(c, 0.0, 0.1) == 0, "a step after reset");
    free_instance(c);                         /* with t left: freed with it */
    free_instance(d);                         /* with fresh left */
    check(step(c, 0.0, 0.1) == 3, "a freed instance is refused");
    free_instance(c);
    check(step(NULL, 0.0, 0.1) == 3, "no instance is refused");
    return 0;
}

int main(int argc, char **argv)
{
    if (argc < 5) {
        fprintf(stderr, "usage: host run|threads|tour FMI LIBRARY TOKEN ...\n");
        return 2;
    }
    fmi = atoi(argv[2]);
    token = argv[4];
    loaded = now();
    check((library = OPEN(argv[3])) != NULL, "load the FMU's binary");
    loaded = now() - loaded;
    if (!strcmp(argv[1], "run"))
        return run(argc - 5, argv + 5);
    if (!strcmp(argv[1], "threads"))
        return threads(argc - 5, argv + 5);
    if (!strcmp(argv[1], "time") && argc >= 8)
        return timing(argc - 5, argv + 5);
    if (!strcmp(argv[1], "tour") && argc >= 7) {
        int status = tour(argc - 5, argv + 5);
        printf("ok\n");
        return status;
    }
    fprintf(stderr, "host: unknown command %s\n", argv[1]);
    return 2;
}
