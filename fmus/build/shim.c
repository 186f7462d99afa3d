/* fmus shim: the native entry point of an FMU built by fmus.build.
 *
 * Forwards the FMI 2.0 co-simulation API to pythonfmu's export library (FMUS_REAL_LIBRARY, beside
 * this library in binaries/<platform>/), returns the worst status that the Python slave reported
 * during the call (fmus_report_status), and, in a process without Python, first starts the
 * interpreter the FMU was built with (FMUS_LIBPYTHON, FMUS_PYEXE). Compiled by fmus/build/shim.py
 * when an FMU is built; the -D definitions above come from there. See that module's docstring. */
#ifdef FMUS_LIBPYTHON
#define PY_SSIZE_T_CLEAN
#include <Python.h>   /* first, as Python asks; for PyConfig's layout only: nothing is linked */
#endif
#ifndef _GNU_SOURCE     /* pyconfig.h defines it */
#define _GNU_SOURCE
#endif
#include <dlfcn.h>
#include <pthread.h>
#include <stddef.h>
#include <stdio.h>
#include <string.h>
#include <unistd.h>

#ifndef FMUS_REAL_LIBRARY
#error "FMUS_REAL_LIBRARY (the file name of pythonfmu's export library) must be defined"
#endif

#define EXPORT __attribute__((visibility("default")))

typedef void *fmi2Component;
typedef void *fmi2ComponentEnvironment;
typedef void *fmi2FMUstate;
typedef unsigned int fmi2ValueReference;
typedef double fmi2Real;
typedef int fmi2Integer;
typedef int fmi2Boolean;
typedef char fmi2Char;
typedef const fmi2Char *fmi2String;
typedef char fmi2Byte;
typedef int fmi2Status;      /* fmi2OK .. fmi2Pending = 0 .. 5 */
typedef int fmi2Type;
typedef int fmi2StatusKind;
typedef void (*fmi2CallbackLogger)(fmi2ComponentEnvironment, fmi2String, fmi2Status,
                                   fmi2String, fmi2String, ...);
typedef struct {
    fmi2CallbackLogger logger;
    void *allocateMemory;
    void *freeMemory;
    void *stepFinished;
    fmi2ComponentEnvironment componentEnvironment;
} fmi2CallbackFunctions;

enum { fmi2OK = 0, fmi2Fatal = 4 };

static __thread int reported;   /* worst status reported by Python during the current call */
static void *real;              /* pythonfmu's export library */
static char load_error[2048];
static pthread_once_t load_once = PTHREAD_ONCE_INIT;

EXPORT void fmus_report_status(int status)
{
    if (status > reported)
        reported = status;
}

#ifdef FMUS_LIBPYTHON
/* Start the build's Python if the process runs none. 0 on success (or nothing to do). */
static int start_python(void)
{
    typedef int (*is_initialized_t)(void);
    typedef const char *(*get_version_t)(void);
    typedef void (*config_init_t)(PyConfig *);
    typedef PyStatus (*config_set_t)(PyConfig *, wchar_t **, const char *);
    typedef PyStatus (*initialize_t)(const PyConfig *);
    typedef void (*config_clear_t)(PyConfig *);
    typedef int (*status_exception_t)(PyStatus);
    typedef PyThreadState *(*save_thread_t)(void);
    char version[16];
    void *python = RTLD_DEFAULT;
    is_initialized_t is_initialized = (is_initialized_t)dlsym(RTLD_DEFAULT, "Py_IsInitialized");
    get_version_t get_version;

    if (is_initialized && is_initialized())
        return 0;                               /* a Python host: use its interpreter */
    if (!is_initialized) {                      /* no libpython in the global scope */
        python = dlopen(FMUS_LIBPYTHON, RTLD_NOW | RTLD_GLOBAL);
        if (!python) {
            snprintf(load_error, sizeof load_error,
                     "fmus shim: cannot load the Python library this FMU was built with: %s "
                     "(the FMU needs that Python installation, see docs/other-tools.md)", dlerror());
            return -1;
        }
        is_initialized = (is_initialized_t)dlsym(python, "Py_IsInitialized");
        if (is_initialized && is_initialized())
            return 0;
    }
    /* PyConfig's layout is that of the build's headers: only initialise that Python version */
    get_version = (get_version_t)dlsym(python, "Py_GetVersion");
    snprintf(version, sizeof version, "%d.%d.", PY_MAJOR_VERSION, PY_MINOR_VERSION);
    if (!get_version || strncmp(get_version(), version, strlen(version)) != 0)
        return 0;                               /* another Python: pythonfmu starts it, as ever */
    if (access(FMUS_PYEXE, X_OK) != 0) {
        snprintf(load_error, sizeof load_error,
                 "fmus shim: the Python environment this FMU was built with is gone: %s is not an "
                 "executable (see docs/other-tools.md)", FMUS_PYEXE);
        return -1;
    }
    {
        config_init_t config_init = (config_init_t)dlsym(python, "PyConfig_InitPythonConfig");
        config_set_t config_set = (config_set_t)dlsym(python, "PyConfig_SetBytesString");
        initialize_t initialize = (initialize_t)dlsym(python, "Py_InitializeFromConfig");
        config_clear_t config_clear = (config_clear_t)dlsym(python, "PyConfig_Clear");
        status_exception_t failed = (status_exception_t)dlsym(python, "PyStatus_Exception");
        save_thread_t save_thread = (save_thread_t)dlsym(python, "PyEval_SaveThread");
        PyConfig config;
        PyStatus status;
        if (!config_init || !config_set || !initialize || !config_clear || !failed || !save_thread) {
            snprintf(load_error, sizeof load_error, "fmus shim: %s lacks the PyConfig API",
                     FMUS_LIBPYTHON);
            return -1;
        }
        config_init(&config);
        config.install_signal_handlers = 0;     /* the host's signals stay the host's */
        config.parse_argv = 0;
        status = config_set(&config, &config.program_name, FMUS_PYEXE);
        if (!failed(status))
            status = config_set(&config, &config.executable, FMUS_PYEXE);
        if (!failed(status))
            status = initialize(&config);
        config_clear(&config);
        if (failed(status)) {
            snprintf(load_error, sizeof load_error, "fmus shim: starting Python (%s) failed: %s%s%s",
                     FMUS_PYEXE, status.func ? status.func : "", status.func ? ": " : "",
                     status.err_msg ? status.err_msg : "");
            return -1;
        }
        save_thread();                          /* pythonfmu takes the GIL on every call */
    }
    return 0;
}
#endif

static void load(void)
{
    Dl_info info;
    char path[4096];
    const char *slash;
    size_t n;
#ifdef FMUS_LIBPYTHON
    if (start_python() != 0)
        return;
#endif
    if (!dladdr((void *)&fmus_report_status, &info) || !info.dli_fname) {
        snprintf(load_error, sizeof load_error, "fmus shim: cannot locate its own file");
        return;
    }
    slash = strrchr(info.dli_fname, '/');
    n = slash ? (size_t)(slash - info.dli_fname) + 1 : 0;
    if (n + sizeof FMUS_REAL_LIBRARY >= sizeof path) {
        snprintf(load_error, sizeof load_error, "fmus shim: path too long");
        return;
    }
    memcpy(path, info.dli_fname, n);
    strcpy(path + n, FMUS_REAL_LIBRARY);
    real = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!real)
        snprintf(load_error, sizeof load_error, "fmus shim: %s", dlerror());
}

static void load_real(void)
{
    load();
    if (!real)  /* also on stderr: some hosts show FMU messages only when debugging */
        fprintf(stderr, "%s\n", load_error);
}

__attribute__((destructor)) static void unload_real(void)
{
    if (real)
        dlclose(real);
}

static void *resolve(const char *name)
{
    pthread_once(&load_once, load_real);  /* on the first call, not in dlopen: Python may dlopen */
    return real ? dlsym(real, name) : NULL;
}

#define FORWARD(name, params, args)                                            \
    EXPORT fmi2Status name params                                              \
    {                                                                          \
        static fmi2Status (*f) params;                                         \
        int outer = reported;                                                  \
        fmi2Status status;                                                     \
        if (!f)                                                                \
            f = (fmi2Status (*) params)resolve(#name);                         \
        if (!f)                                                                \
            return fmi2Fatal;                                                  \
        reported = fmi2OK;                                                     \
        status = f args;                                                       \
        if (reported > status && status < fmi2Fatal)                           \
            status = reported;                                                 \
        reported = outer;                                                      \
        return status;                                                         \
    }

EXPORT const char *fmi2GetTypesPlatform(void) { return "default"; }
EXPORT const char *fmi2GetVersion(void) { return "2.0"; }

EXPORT fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType,
                                     fmi2String fmuGUID, fmi2String fmuResourceLocation,
                                     const fmi2CallbackFunctions *functions,
                                     fmi2Boolean visible, fmi2Boolean loggingOn)
{
    static fmi2Component (*f)(fmi2String, fmi2Type, fmi2String, fmi2String,
                              const fmi2CallbackFunctions *, fmi2Boolean, fmi2Boolean);
    if (!f)
        f = (fmi2Component (*)(fmi2String, fmi2Type, fmi2String, fmi2String,
                               const fmi2CallbackFunctions *, fmi2Boolean, fmi2Boolean))
            resolve("fmi2Instantiate");
    if (!f) {
        const char *why = load_error[0] ? load_error : "fmus shim: fmi2Instantiate not found";
        if (functions && functions->logger)
            functions->logger(functions->componentEnvironment, instanceName, fmi2Fatal,
                              "logStatusFatal", "%s", why);
        return NULL;
    }
    return f(instanceName, fmuType, fmuGUID, fmuResourceLocation, functions, visible, loggingOn);
}

EXPORT void fmi2FreeInstance(fmi2Component c)
{
    static void (*f)(fmi2Component);
    if (!f)
        f = (void (*)(fmi2Component))resolve("fmi2FreeInstance");
    if (f && c)
        f(c);
}

FORWARD(fmi2SetDebugLogging,
        (fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cat[]),
        (c, on, n, cat))
FORWARD(fmi2SetupExperiment,
        (fmi2Component c, fmi2Boolean td, fmi2Real tol, fmi2Real t0, fmi2Boolean sd, fmi2Real t1),
        (c, td, tol, t0, sd, t1))
FORWARD(fmi2EnterInitializationMode, (fmi2Component c), (c))
FORWARD(fmi2ExitInitializationMode, (fmi2Component c), (c))
FORWARD(fmi2Terminate, (fmi2Component c), (c))
FORWARD(fmi2Reset, (fmi2Component c), (c))
FORWARD(fmi2GetReal,
        (fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[]),
        (c, vr, n, v))
FORWARD(fmi2GetInteger,
        (fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[]),
        (c, vr, n, v))
FORWARD(fmi2GetBoolean,
        (fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[]),
        (c, vr, n, v))
FORWARD(fmi2GetString,
        (fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[]),
        (c, vr, n, v))
FORWARD(fmi2SetReal,
        (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[]),
        (c, vr, n, v))
FORWARD(fmi2SetInteger,
        (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[]),
        (c, vr, n, v))
FORWARD(fmi2SetBoolean,
        (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[]),
        (c, vr, n, v))
FORWARD(fmi2SetString,
        (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[]),
        (c, vr, n, v))
FORWARD(fmi2GetFMUstate, (fmi2Component c, fmi2FMUstate *s), (c, s))
FORWARD(fmi2SetFMUstate, (fmi2Component c, fmi2FMUstate s), (c, s))
FORWARD(fmi2FreeFMUstate, (fmi2Component c, fmi2FMUstate *s), (c, s))
FORWARD(fmi2SerializedFMUstateSize, (fmi2Component c, fmi2FMUstate s, size_t *n), (c, s, n))
FORWARD(fmi2SerializeFMUstate,
        (fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n),
        (c, s, b, n))
FORWARD(fmi2DeSerializeFMUstate,
        (fmi2Component c, const fmi2Byte b[], size_t n, fmi2FMUstate *s),
        (c, b, n, s))
FORWARD(fmi2GetDirectionalDerivative,
        (fmi2Component c, const fmi2ValueReference u[], size_t nu,
         const fmi2ValueReference z[], size_t nz, const fmi2Real dz[], fmi2Real du[]),
        (c, u, nu, z, nz, dz, du))
FORWARD(fmi2SetRealInputDerivatives,
        (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer order[],
         const fmi2Real v[]),
        (c, vr, n, order, v))
FORWARD(fmi2GetRealOutputDerivatives,
        (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer order[], fmi2Real v[]),
        (c, vr, n, order, v))
FORWARD(fmi2DoStep,
        (fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetPrior),
        (c, t, h, noSetPrior))
FORWARD(fmi2CancelStep, (fmi2Component c), (c))
FORWARD(fmi2GetStatus, (fmi2Component c, const fmi2StatusKind k, fmi2Status *v), (c, k, v))
FORWARD(fmi2GetRealStatus, (fmi2Component c, const fmi2StatusKind k, fmi2Real *v), (c, k, v))
FORWARD(fmi2GetIntegerStatus, (fmi2Component c, const fmi2StatusKind k, fmi2Integer *v), (c, k, v))
FORWARD(fmi2GetBooleanStatus, (fmi2Component c, const fmi2StatusKind k, fmi2Boolean *v), (c, k, v))
FORWARD(fmi2GetStringStatus, (fmi2Component c, const fmi2StatusKind k, fmi2String *v), (c, k, v))
