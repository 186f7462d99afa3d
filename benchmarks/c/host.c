/* The benchmark's FMI host in C: what setting up and stepping FMUs costs in a tool that is not a
 * Python process, with no Python of its own in the way (bench_cosim.py compiles it and runs it).
 *
 *   host FMI ROUNDS STEPS H  NAME LIBRARY TOKEN RESOURCES  [NAME LIBRARY TOKEN RESOURCES ...]
 *
 * For each FMU in turn: load its binary (dlopen, and dlsym of the FMI functions used here); then
 * for each in turn: instantiate it (fmi2Instantiate / fmi3InstantiateCoSimulation) and initialize
 * it (fmi2SetupExperiment, fmi2EnterInitializationMode, fmi2ExitInitializationMode; FMI 3.0:
 * fmi3EnterInitializationMode, fmi3ExitInitializationMode), its inputs at their start values.
 * Then ROUNDS rounds of terminating and freeing all of them and instantiating and initializing
 * them again; then, with the last round's instances, STEPS doSteps of H of each FMU alone. Prints,
 * in seconds, one line a figure:
 *
 *   load NAME S            dlopen and dlsym
 *   instantiate NAME S     the process's first instantiation of it
 *   initialize NAME S      its first initialization
 *   again NAME S           instantiate through exitInitializationMode, the median of the ROUNDS
 *   all S S                the same of all the FMUs together: the median and the fastest round
 *   step NAME S            one doStep, the median of STEPS
 *
 * RESOURCES is the resource location to pass (a pythonfmu FMU reads its resources; FMI 2.0 a
 * file: URI, FMI 3.0 a path ending in a slash), or "-" (a standalone FMU reads none). Exit status 0,
 * or 1 with a line saying which call failed. */
#define _POSIX_C_SOURCE 200112L     /* clock_gettime */
#include "fmi2Functions.h"
#include "fmi3Functions.h"

#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#define MOST 8

typedef struct {
    const char *name, *library, *token, *resources;
    void *handle, *instance;
    fmi2InstantiateTYPE *instantiate2;
    fmi2SetupExperimentTYPE *setup2;
    fmi2EnterInitializationModeTYPE *enter2;
    fmi2ExitInitializationModeTYPE *exit2;
    fmi2DoStepTYPE *step2;
    fmi2TerminateTYPE *terminate2;
    fmi2FreeInstanceTYPE *free2;
    fmi3InstantiateCoSimulationTYPE *instantiate3;
    fmi3EnterInitializationModeTYPE *enter3;
    fmi3ExitInitializationModeTYPE *exit3;
    fmi3DoStepTYPE *step3;
    fmi3TerminateTYPE *terminate3;
    fmi3FreeInstanceTYPE *free3;
} Fmu;

static int fmi;

static void fail(const char *what, const char *name)
{
    printf("FAILED: %s (%s)\n", what, name);
    exit(1);
}

static double now(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

/* dlsym's object pointer as a function pointer: POSIX guarantees it, ISO C does not say */
static void (*symbol(Fmu *fmu, const char *name))(void)
{
    void (*f)(void);
    void *p = dlsym(fmu->handle, name);
    if (!p)
        fail(name, fmu->name);
    memcpy(&f, &p, sizeof f);
    return f;
}

static void load(Fmu *fmu)
{
    if (!(fmu->handle = dlopen(fmu->library, RTLD_NOW | RTLD_LOCAL)))
        fail(dlerror(), fmu->name);
    if (fmi == 2) {
        fmu->instantiate2 = (fmi2InstantiateTYPE *)symbol(fmu, "fmi2Instantiate");
        fmu->setup2 = (fmi2SetupExperimentTYPE *)symbol(fmu, "fmi2SetupExperiment");
        fmu->enter2 = (fmi2EnterInitializationModeTYPE *)symbol(fmu, "fmi2EnterInitializationMode");
        fmu->exit2 = (fmi2ExitInitializationModeTYPE *)symbol(fmu, "fmi2ExitInitializationMode");
        fmu->step2 = (fmi2DoStepTYPE *)symbol(fmu, "fmi2DoStep");
        fmu->terminate2 = (fmi2TerminateTYPE *)symbol(fmu, "fmi2Terminate");
        fmu->free2 = (fmi2FreeInstanceTYPE *)symbol(fmu, "fmi2FreeInstance");
    } else {
        fmu->instantiate3 = (fmi3InstantiateCoSimulationTYPE *)symbol(fmu, "fmi3InstantiateCoSimulation");
        fmu->enter3 = (fmi3EnterInitializationModeTYPE *)symbol(fmu, "fmi3EnterInitializationMode");
        fmu->exit3 = (fmi3ExitInitializationModeTYPE *)symbol(fmu, "fmi3ExitInitializationMode");
        fmu->step3 = (fmi3DoStepTYPE *)symbol(fmu, "fmi3DoStep");
        fmu->terminate3 = (fmi3TerminateTYPE *)symbol(fmu, "fmi3Terminate");
        fmu->free3 = (fmi3FreeInstanceTYPE *)symbol(fmu, "fmi3FreeInstance");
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

static void instantiate(Fmu *fmu)
{
    if (fmi == 2)
        fmu->instance = fmu->instantiate2(fmu->name, fmi2CoSimulation, fmu->token,
                                          fmu->resources ? fmu->resources : "file:///nowhere", &callbacks,
                                          fmi2False, fmi2False);
    else
        fmu->instance = fmu->instantiate3(fmu->name, fmu->token, fmu->resources ? fmu->resources : "/nowhere/",
                                          fmi3False, fmi3False, fmi3False, fmi3False, NULL, 0, NULL, logger3, NULL);
    if (!fmu->instance)
        fail("instantiate", fmu->name);
}

static void initialize(Fmu *fmu)
{
    int status;
    if (fmi == 2) {
        status = fmu->setup2(fmu->instance, fmi2False, 0.0, 0.0, fmi2False, 0.0);
        status |= fmu->enter2(fmu->instance);
        status |= fmu->exit2(fmu->instance);
    } else {
        status = fmu->enter3(fmu->instance, fmi3False, 0.0, 0.0, fmi3False, 0.0);
        status |= fmu->exit3(fmu->instance);
    }
    if (status)
        fail("initialize", fmu->name);
}

static void step(Fmu *fmu, double t, double h)
{
    fmi3Boolean event, terminate, early;
    fmi3Float64 last;
    int status = fmi == 2 ? fmu->step2(fmu->instance, t, h, fmi2True)
                          : fmu->step3(fmu->instance, t, h, fmi3True, &event, &terminate, &early, &last);
    if (status)
        fail("doStep", fmu->name);
}

static void release(Fmu *fmu)
{
    if (fmi == 2) {
        fmu->terminate2(fmu->instance);
        fmu->free2(fmu->instance);
    } else {
        fmu->terminate3(fmu->instance);
        fmu->free3(fmu->instance);
    }
    fmu->instance = NULL;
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

int main(int argc, char **argv)
{
    Fmu fmus[MOST];
    int n = (argc - 5) / 4, rounds, steps, i, k;
    double h, t0, *again[MOST], *all, *times;
    if (argc < 9 || (argc - 5) % 4 != 0 || n > MOST) {
        fprintf(stderr, "usage: host FMI ROUNDS STEPS H NAME LIBRARY TOKEN RESOURCES ... (at most %d FMUs)\n", MOST);
        return 2;
    }
    fmi = atoi(argv[1]);
    rounds = atoi(argv[2]);
    steps = atoi(argv[3]);
    h = strtod(argv[4], NULL);
    if ((fmi != 2 && fmi != 3) || rounds < 1 || steps < 1 || !(h > 0.0)) {
        fprintf(stderr, "host: FMI 2 or 3, at least one round and one step, H > 0\n");
        return 2;
    }
    memset(fmus, 0, sizeof fmus);
    for (i = 0; i < n; i++) {
        char **a = argv + 5 + 4 * i;
        fmus[i].name = a[0], fmus[i].library = a[1], fmus[i].token = a[2];
        fmus[i].resources = strcmp(a[3], "-") ? a[3] : NULL;
    }
    all = malloc(sizeof *all * (size_t)rounds);
    times = malloc(sizeof *times * (size_t)steps);
    for (i = 0; i < n; i++)
        again[i] = malloc(sizeof **again * (size_t)rounds);
    if (!all || !times)
        fail("memory", "host");
    for (i = 0; i < n; i++) {
        if (!again[i])
            fail("memory", "host");
        t0 = now();
        load(&fmus[i]);
        printf("load %s %.9f\n", fmus[i].name, now() - t0);
    }
    for (i = 0; i < n; i++) {
        double t1;
        t0 = now();
        instantiate(&fmus[i]);
        t1 = now();
        initialize(&fmus[i]);
        printf("instantiate %s %.9f\ninitialize %s %.9f\n", fmus[i].name, t1 - t0, fmus[i].name, now() - t1);
    }
    for (k = 0; k < rounds; k++) {
        all[k] = 0.0;
        for (i = 0; i < n; i++)
            release(&fmus[i]);
        for (i = 0; i < n; i++) {
            t0 = now();
            instantiate(&fmus[i]);
            initialize(&fmus[i]);
            again[i][k] = now() - t0;
            all[k] += again[i][k];
        }
    }
    for (i = 0; i < n; i++)
        printf("again %s %.9f\n", fmus[i].name, median(again[i], rounds));
    t0 = median(all, rounds);
    printf("all %.9f %.9f\n", t0, all[0]);      /* sorted by median(): all[0] is the fastest */
    for (i = 0; i < n; i++) {
        for (k = 0; k < steps; k++) {
            t0 = now();
            step(&fmus[i], k * h, h);
            times[k] = now() - t0;
        }
        printf("step %s %.9f\n", fmus[i].name, median(times, steps));
        release(&fmus[i]);
        free(again[i]);
    }
    free(all);
    free(times);
    return 0;
}
