/* fmus shim core: what the FMI 2.0 shim (fmi2_shim.c) and the FMI 3.0 shim (fmi3_shim.c) share.
 *
 * Included by exactly one of them (each is compiled on its own into an FMU's binary, see
 * fmus/packaging/shim.py): starting the build's Python in a host without one, loading the real
 * library (pythonfmu's or pythonfmu3's, FMUS_REAL_LIBRARY beside this library) and the fix of its
 * abort at exit, the status the Python slave reports (fmus_report_status) and its merge into the
 * result of a call, the slave's values (fmus_attach) and the fast getters and setters over them,
 * the instance and FMU state wrappers with their registry, the FMU state functions, and the
 * reading of resource URIs and of modelDescription.xml.
 *
 * The including file defines, before including it (it needs no header for them):
 *   Status                  its fmiXStatus (an int or an enum: OK .. Fatal are 0 .. 4 in both)
 *   Host                    what the host gave at instantiation, kept in every Instance (its
 *                           logger, for the messages of the shim)
 *   FMUS_FREE_STATE         the real library's function that frees an FMU state, as a string
 *   FMUS_TOKEN              the attribute of <fmiModelDescription> with the token or GUID
 *   FMUS_CAN_GET_AND_SET, FMUS_CAN_SERIALIZE
 *                           the capability attributes of <CoSimulation>
 *   FMUS_HAS_EVENT_MODE     optional: a further flag of <CoSimulation> (FMI 3.0's hasEventMode)
 *   FMUS_STRUCTURAL_PARAMETER
 *                           optional: a causality whose variables the description notes
 *                           (FMI 3.0's "structuralParameter", for fmi3EnterConfigurationMode)
 * and defines after it the logger hook declared below:
 *   static void host_log(const Host *host, const char *name, int status, const char *text);
 */
#ifndef FMUS_SHIM_CORE_H
#define FMUS_SHIM_CORE_H

#ifdef FMUS_LIBPYTHON
#define PY_SSIZE_T_CLEAN
#include <Python.h>   /* first, as Python asks; for PyConfig's layout only: nothing is linked */
#endif
#ifndef _GNU_SOURCE     /* pyconfig.h defines it */
#define _GNU_SOURCE
#endif
#include <dlfcn.h>
#include <math.h>
#include <pthread.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/stat.h>
#include <unistd.h>

#ifndef FMUS_REAL_LIBRARY
#error "FMUS_REAL_LIBRARY (the file name of pythonfmu's export library) must be defined"
#endif

#define EXPORT __attribute__((visibility("default")))

/* The statuses, the same numbers in FMI 2.0 and 3.0 (ints: Status may be an enum) */
#define FMUS_OK 0
#define FMUS_WARNING 1
#define FMUS_ERROR 3
#define FMUS_FATAL 4

static __thread int reported;   /* worst status reported by Python during the current call */
static void *real;              /* pythonfmu's export library */
static char load_error[2048];
static char model_description[4096];   /* the FMU's modelDescription.xml, from this file's place */
static pthread_once_t load_once = PTHREAD_ONCE_INIT;

EXPORT void fmus_report_status(int status)
{
    if (status > reported)
        reported = status;
}

/* ---------------------------------------------------------------- Python and the real library */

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

/* pythonfmu's library (pythonfmu3's alike) keeps its Python state in a static std::shared_ptr and
 * resets it from an ELF destructor (finalizePythonInterpreter, run by _dl_fini). At exit the C++
 * static destructor has run before that (exit handlers come before _dl_fini), so the reset releases
 * a freed control block: a write into freed memory that corrupts the heap (glibc aborts in a later
 * free). An exit handler registered after the library is loaded runs before its static destructors:
 * resetting the state there leaves both later steps an empty pointer. It also runs when this
 * library is unloaded. */
static void (*finalize_real)(void);

static void release_python_state(void)
{
    finalize_real();
}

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
    /* binaries/<platform>/<id>.so -> the FMU's root */
    snprintf(model_description, sizeof model_description, "%.*s../../modelDescription.xml",
             (int)n, info.dli_fname);
    real = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!real) {
        snprintf(load_error, sizeof load_error, "fmus shim: %s", dlerror());
        return;
    }
    finalize_real = (void (*)(void))dlsym(real, "finalizePythonInterpreter");
    if (finalize_real)
        atexit(release_python_state);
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

/* ---------------------------------------------------------------- instances and FMU states
 * The host gets an Instance (and FMU states wrapped in a State), not pythonfmu's pointer, so a
 * call with a freed or foreign handle returns an error instead of crashing: one comparison per
 * call. Freed wrappers are marked dead and kept for reuse (never returned to malloc), so reading
 * a stale handle's magic is always safe; a stale handle reused by a later instance is not
 * detected (FMI leaves such calls undefined). */
#define LIVE_INSTANCE 0x494d5546u   /* "FUMI" */
#define LIVE_STATE 0x53554d46u      /* "FMUS" */
#define DEAD 0u

typedef struct State {
    unsigned magic;
    struct Instance *owner;
    void *real;
    struct State *next;             /* the owner's next live state, or the next free wrapper */
} State;

/* The Python slave's values (fmus/runtime/store.py), attached while it is created: the shim
 * answers a getter from them while control[FRESH] is 1 and every value reference is of the type,
 * and stores a setter's values while control[SETTABLE] is 1 and every one is a free input of
 * the type (and finite); any other call goes to Python, which checks it and says what is wrong. */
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
 * of the output out_vr[i] (Real, or Boolean as 0 or 1); NO_OUTPUT: a value that is no output. */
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

typedef struct Instance {
    unsigned magic;
    void *real;
    Values values;                  /* values.n == 0: none attached, everything goes to Python */
    State *states;                  /* live states taken from this instance */
    Host host;
    char name[256];
    int can_get_and_set_state, can_serialize_state;   /* as modelDescription.xml declares */
    struct Instance *next_free;
} Instance;

static pthread_mutex_t registry = PTHREAD_MUTEX_INITIALIZER;
static Instance *free_instances;
static State *free_states;

/* The instance whose Python slave is being created (in instantiation and reset, one at a time):
 * the one fmus_attach attaches to. */
static pthread_mutex_t attaching_lock = PTHREAD_MUTEX_INITIALIZER;
static Instance *attaching;

EXPORT int fmus_attach(double *reals, int *ints, const unsigned char *kinds, int *control, size_t n)
{
    if (!attaching || !reals || !ints || !kinds || !control)
        return 0;
    attaching->values.reals = reals;
    attaching->values.ints = ints;
    attaching->values.kinds = kinds;
    attaching->values.control = control;
    attaching->values.n = n;
    attaching->values.clock = NULL;
    attaching->values.native = NULL;
    return 1;
}

/* After fmus_attach: the slave's clock and the model the shim may evaluate and step itself. */
EXPORT int fmus_attach_native(double *clock, const NativeModel *native)
{
    if (!attaching || !attaching->values.n || !clock || !native)
        return 0;
    attaching->values.clock = clock;
    attaching->values.native = native;
    return 1;
}

/* Create the Python slave of `instance` by `call`, attaching its values. */
#define ATTACHING(instance, call)                                              \
    do {                                                                       \
        pthread_mutex_lock(&attaching_lock);                                   \
        (instance)->values.n = 0;                                              \
        attaching = (instance);                                                \
        call;                                                                  \
        attaching = NULL;                                                      \
        pthread_mutex_unlock(&attaching_lock);                                 \
    } while (0)

/* The logger hook of the including file: `text` to the host's logger in `host` (may be NULL). */
static void host_log(const Host *host, const char *name, int status, const char *text);

static void vlog_to(const Host *host, const char *name, int status, const char *format, va_list args)
{
    char text[2048];
    vsnprintf(text, sizeof text, format, args);
    host_log(host, name, status, text);
}

static void log_to(const Host *host, const char *name, int status, const char *format, ...)
{
    va_list args;
    va_start(args, format);
    vlog_to(host, name, status, format, args);
    va_end(args);
}

static Status refuse(Instance *instance, const char *format, ...)
{
    va_list args;
    va_start(args, format);
    vlog_to(&instance->host, instance->name, FMUS_ERROR, format, args);
    va_end(args);
    return FMUS_ERROR;
}

static Status unsupported(Instance *instance, const char *function, const char *capability)
{
    return refuse(instance, "%s: this FMU does not support it (%s is not \"true\" in its "
                  "modelDescription.xml)", function, capability);
}

static int live(const Instance *instance)
{
    return instance && instance->magic == LIVE_INSTANCE;
}

static Status not_an_instance(const char *function, const Instance *instance)
{
    fprintf(stderr, "fmus shim: %s called with %s\n", function,
            instance ? "an instance that was freed (or is no instance of this FMU)" : "no instance (NULL)");
    return FMUS_ERROR;
}

/* Keep the wrapper of a freed (or never created) instance for the next one. */
static void recycle_instance(Instance *instance)
{
    pthread_mutex_lock(&registry);
    instance->next_free = free_instances;
    free_instances = instance;
    pthread_mutex_unlock(&registry);
}

static State *new_state(Instance *owner, void *real_state)
{
    State *state;
    pthread_mutex_lock(&registry);
    state = free_states;
    if (state)
        free_states = state->next;
    pthread_mutex_unlock(&registry);
    if (!state && !(state = malloc(sizeof *state)))
        return NULL;
    state->owner = owner;
    state->real = real_state;
    state->next = owner->states;
    owner->states = state;
    state->magic = LIVE_STATE;
    return state;
}

static void unlink_state(State *state)
{
    State **link = &state->owner->states;
    while (*link && *link != state)
        link = &(*link)->next;
    if (*link)
        *link = state->next;
    state->magic = DEAD;
    pthread_mutex_lock(&registry);
    state->next = free_states;
    free_states = state;
    pthread_mutex_unlock(&registry);
}

/* The state argument of a call on `instance`: a live state of this FMU, or NULL (refused, logged). */
static State *checked_state(Instance *instance, const char *function, void *handle)
{
    State *state = handle;
    if (!state) {
        refuse(instance, "%s: the FMU state is NULL", function);
        return NULL;
    }
    if (state->magic != LIVE_STATE) {
        refuse(instance, "%s: the FMU state was freed (or is no FMU state of this FMU)", function);
        return NULL;
    }
    return state;
}

/* The real library's FreeFMUstate on a state it returned. */
static void free_real_state(Instance *instance, void *real_state)
{
    static Status (*f)(void *, void **);
    if (!f)
        f = (Status (*)(void *, void **))resolve(FMUS_FREE_STATE);
    if (f && real_state)
        f(instance->real, &real_state);
}

/* The instance's free function `f` (the real library's, or NULL), with the states the host did not
 * free; `c` a handle the host passed to `function`. */
static void free_instance(void *c, const char *function, void (*f)(void *))
{
    Instance *instance = c;
    if (!c)
        return;
    if (!live(instance)) {
        not_an_instance(function, instance);
        return;
    }
    while (instance->states) {      /* the states the host did not free */
        free_real_state(instance, instance->states->real);
        unlink_state(instance->states);
    }
    instance->magic = DEAD;
    instance->values.n = 0;
    if (f)
        f(instance->real);
    recycle_instance(instance);
}

/* ---------------------------------------------------------------- resources and modelDescription */

static int hex_digit(char c)
{
    if (c >= '0' && c <= '9') return c - '0';
    if (c >= 'a' && c <= 'f') return c - 'a' + 10;
    if (c >= 'A' && c <= 'F') return c - 'A' + 10;
    return -1;
}

/* NULL if pythonfmu reads the local path `path` as given, else why not. */
static const char *misread_by_pythonfmu(const char *path)
{
    /* pythonfmu reads "%20" and "file://" in the path it is given as URI syntax */
    if (strstr(path, "%20") || strstr(path, "file://"))
        return "its path contains \"%20\" or \"file://\", which pythonfmu would misread";
    return NULL;
}

/* The local path of a file URI (RFC 8089: file:///p, file:/p, file://localhost/p, percent-encoded
 * octets decoded), without a trailing slash. NULL and `why` set if `uri` is none. */
static const char *local_path(const char *uri, char *path, size_t size, const char **why)
{
    const char *p = uri;
    size_t n = 0;
    if (strncasecmp(p, "file:", 5) != 0) {
        *why = "it is not a file: URI";
        return NULL;
    }
    p += 5;
    if (p[0] == '/' && p[1] == '/') {   /* an authority: empty or localhost */
        p += 2;
        if (strncasecmp(p, "localhost", 9) == 0 && (p[9] == '/' || p[9] == '\0'))
            p += 9;
        else if (*p != '/') {
            *why = "it names a remote host (only local files are supported)";
            return NULL;
        }
    }
    if (*p != '/') {
        *why = "its path is not absolute";
        return NULL;
    }
    for (; *p; p++) {
        char c = *p;
        if (c == '?' || c == '#') {
            *why = "it has a query or a fragment";
            return NULL;
        }
        if (c == '%') {
            int high = hex_digit(p[1]), low = high < 0 ? -1 : hex_digit(p[2]);
            if (low < 0 || (high == 0 && low == 0)) {
                *why = "it has a malformed percent-encoded octet";
                return NULL;
            }
            c = (char)(high * 16 + low);
            p += 2;
        }
        if (n + 1 >= size) {
            *why = "its path is too long";
            return NULL;
        }
        path[n++] = c;
    }
    while (n > 1 && path[n - 1] == '/')
        n--;
    path[n] = '\0';
    if ((*why = misread_by_pythonfmu(path)) != NULL)
        return NULL;
    return path;
}

/* The whole of `file` as a string (free it), or NULL. */
static char *read_text(const char *file)
{
    char *text = NULL;
    long size;
    FILE *stream = fopen(file, "rb");
    if (!stream)
        return NULL;
    if (fseek(stream, 0, SEEK_END) == 0 && (size = ftell(stream)) >= 0 && size < (64L << 20) &&
        fseek(stream, 0, SEEK_SET) == 0 && (text = malloc((size_t)size + 1))) {
        size_t n = fread(text, 1, (size_t)size, stream);
        text[n] = '\0';
    }
    fclose(stream);
    return text;
}

static int xml_space(char c)
{
    return c == ' ' || c == '\t' || c == '\n' || c == '\r';
}

/* The value of the attribute `name` of the first element `element` in the XML `text` (entities
 * are not decoded), or NULL. */
static const char *xml_attribute(const char *text, const char *element, const char *name,
                                 char *value, size_t size)
{
    size_t n = strlen(name), e = strlen(element);
    const char *p = text, *end;
    while ((p = strchr(p, '<')) && !(strncmp(p + 1, element, e) == 0 && xml_space(p[1 + e])))
        p++;
    if (!p || !(end = strchr(p, '>')))
        return NULL;
    for (p = strstr(p, name); p && p < end; p = strstr(p + n, name)) {
        const char *q = p + n, *close;
        char quote;
        if (!xml_space(p[-1]))
            continue;
        while (xml_space(*q)) q++;
        if (*q++ != '=')
            continue;
        while (xml_space(*q)) q++;
        quote = *q++;
        if ((quote != '"' && quote != '\'') || !(close = strchr(q, quote)) || close > end ||
            (size_t)(close - q) >= size)
            return NULL;
        memcpy(value, q, (size_t)(close - q));
        value[close - q] = '\0';
        return value;
    }
    return NULL;
}

/* 1 if the attribute `name` of <CoSimulation> in `text` is "true". */
static int cosimulation_flag(const char *text, const char *name)
{
    char flag[16];
    return xml_attribute(text, "CoSimulation", name, flag, sizeof flag) && !strcmp(flag, "true");
}

/* What instantiation checks against: the FMU's token (GUID) and its CoSimulation capabilities. */
typedef struct {
    char token[256];
    int can_get_and_set_state, can_serialize_state, has_event_mode;
    int has_structural_parameters;  /* a variable of causality FMUS_STRUCTURAL_PARAMETER */
} Description;

/* The description in modelDescription.xml beside binaries/ (or, for a host that moved the binary,
 * beside `resources`); 0 if there is none. */
static int read_description(const char *resources, Description *description)
{
    char file[4200];
    char *text = read_text(model_description);
    if (!text) {
        snprintf(file, sizeof file, "%s/../modelDescription.xml", resources);
        text = read_text(file);
    }
    if (!text)
        return 0;
    if (!xml_attribute(text, "fmiModelDescription", FMUS_TOKEN, description->token,
                       sizeof description->token))
        description->token[0] = '\0';
    description->can_get_and_set_state = cosimulation_flag(text, FMUS_CAN_GET_AND_SET);
    description->can_serialize_state = cosimulation_flag(text, FMUS_CAN_SERIALIZE);
#ifdef FMUS_HAS_EVENT_MODE
    description->has_event_mode = cosimulation_flag(text, FMUS_HAS_EVENT_MODE);
#else
    description->has_event_mode = 0;
#endif
#ifdef FMUS_STRUCTURAL_PARAMETER
    description->has_structural_parameters = strstr(text, "\"" FMUS_STRUCTURAL_PARAMETER "\"") ||
                                             strstr(text, "'" FMUS_STRUCTURAL_PARAMETER "'");
#else
    description->has_structural_parameters = 0;
#endif
    free(text);
    return 1;
}

/* NULL if `resources` (the local path of `location`, the argument `argument` of the call) is this
 * FMU's resources folder and `token` (the argument `token_argument`) its token, else why not (in
 * `why`). `description` gets what modelDescription.xml declares (all capabilities, if it cannot be
 * read). */
static const char *resources_problem(const char *argument, const char *location, const char *resources,
                                     const char *token_argument, const char *token_name,
                                     const char *token, Description *description,
                                     char *why, size_t why_size)
{
    struct stat info;
    char file[4200];
    if (stat(resources, &info) != 0 || !S_ISDIR(info.st_mode)) {
        snprintf(why, why_size, "%s \"%s\": %s is not a folder", argument, location, resources);
        return why;
    }
    snprintf(file, sizeof file, "%s/slavemodule.txt", resources);
    if (access(file, R_OK) != 0) {
        snprintf(why, why_size, "%s \"%s\": %s has no slavemodule.txt, so it is not this FMU's "
                 "resources folder", argument, location, resources);
        return why;
    }
    if (!read_description(resources, description)) {   /* nothing to check against */
        description->token[0] = '\0';
        description->can_get_and_set_state = description->can_serialize_state = 1;
        description->has_event_mode = description->has_structural_parameters = 1;
        return NULL;
    }
    if (description->token[0] && (!token || strcmp(token, description->token) != 0)) {
        snprintf(why, why_size, "%s \"%s\" is not this FMU's %s \"%s\" (modelDescription.xml)",
                 token_argument, token ? token : "(NULL)", token_name, description->token);
        return why;
    }
    return NULL;
}

/* A wrapper for a new instance named `name` with the capabilities of `description` (a reused
 * wrapper if any), or NULL (out of memory). Not live until `born`. */
static Instance *new_instance(const Host *host, const char *name, const Description *description)
{
    Instance *instance;
    pthread_mutex_lock(&registry);
    instance = free_instances;
    if (instance)
        free_instances = instance->next_free;
    pthread_mutex_unlock(&registry);
    if (!instance && !(instance = malloc(sizeof *instance)))
        return NULL;
    instance->host = *host;
    snprintf(instance->name, sizeof instance->name, "%s", name);
    instance->states = NULL;
    instance->can_get_and_set_state = description->can_get_and_set_state;
    instance->can_serialize_state = description->can_serialize_state;
    return instance;
}

/* The instance, live around the real library's `component`, or NULL if that is NULL. */
static Instance *born(Instance *instance, void *component)
{
    if (!component) {
        recycle_instance(instance);
        return NULL;
    }
    instance->real = component;
    instance->magic = LIVE_INSTANCE;
    return instance;
}

/* ---------------------------------------------------------------- calls into the real library */

/* Call `call` (which assigns `status`) with the reported status merged into its result. */
#define WITH_REPORTED(status, call)                                            \
    do {                                                                       \
        int outer = reported;                                                  \
        reported = FMUS_OK;                                                    \
        call;                                                                  \
        if (reported > (int)(status) && (int)(status) < FMUS_FATAL)            \
            status = (Status)reported;                                         \
        reported = outer;                                                      \
    } while (0)

/* The real function `name` (resolved once), or return FMUS_FATAL. */
#define REAL(name, f, params)                                                  \
    static Status (*f) params;                                                 \
    if (!f)                                                                    \
        f = (Status (*) params)resolve(#name);                                 \
    if (!f)                                                                    \
        return FMUS_FATAL

/* An FMI function whose first parameter `c` is the instance: checked, refused with the message
 * `...` (a format and its arguments) when `bad`, else forwarded. */
#define FORWARD_UNLESS(name, params, args, bad, ...)                           \
    EXPORT Status name params                                                  \
    {                                                                          \
        Instance *instance = c;                                                \
        Status status;                                                         \
        REAL(name, f, params);                                                 \
        if (!live(instance))                                                   \
            return not_an_instance(#name, instance);                           \
        if (bad)                                                               \
            return refuse(instance, #name ": " __VA_ARGS__);                   \
        c = instance->real;                                                    \
        WITH_REPORTED(status, status = f args);                                \
        return status;                                                         \
    }

/* An FMI function whose first parameter `c` is the instance: checked, then forwarded. */
#define FORWARD(name, params, args) FORWARD_UNLESS(name, params, args, 0, "")

/* Return the refusal unless `instance` is live and declares `capability` true (held in `flag`). */
#define ADMIT(name, flag, capability)                                          \
    if (!live(instance))                                                       \
        return not_an_instance(name, instance);                                \
    if (!instance->flag)                                                       \
        return unsupported(instance, name, capability)

/* The real library's Reset `f`: it creates a new Python slave, whose values are attached. */
static Status reset(void *c, const char *function, Status (*f)(void *))
{
    Instance *instance = c;
    Status status;
    if (!live(instance))
        return not_an_instance(function, instance);
    ATTACHING(instance, WITH_REPORTED(status, status = f(instance->real)));
    return status;
}

/* ---------------------------------------------------------------- the native model */

/* The model's inputs into m->in (a Boolean as 0.0 or 1.0). */
static void native_gather(const Values *x, const NativeModel *m)
{
    size_t i;
    for (i = 0; i < m->n_in; i++) {
        unsigned vr = m->in_vr[i];
        m->in[i] = x->kinds[vr] & KIND_REAL ? x->reals[vr] : (double)(x->ints[vr] != 0);
    }
}

/* The inputs gathered, `evaluate` at `t`: 1 if its values are in m->out and finite. */
static int native_evaluate(const Values *x, const NativeModel *m, double t)
{
    size_t i;
    native_gather(x, m);
    if (m->evaluate(m->model, t, m->in, m->out))
        return 0;
    for (i = 0; i < m->n_out; i++)      /* the Python path refuses a non-finite output */
        if (m->out_vr[i] != NO_OUTPUT && (x->kinds[m->out_vr[i]] & KIND_REAL) && !isfinite(m->out[i]))
            return 0;
    return 1;
}

/* m->out into the outputs; they are up to date. */
static void native_publish(const Values *x, const NativeModel *m)
{
    size_t i;
    for (i = 0; i < m->n_out; i++) {
        unsigned vr = m->out_vr[i];
        if (vr == NO_OUTPUT)
            continue;
        if (x->kinds[vr] & KIND_REAL)
            x->reals[vr] = m->out[i];
        else
            x->ints[vr] = m->out[i] != 0.0;
    }
    x->control[FRESH] = 1;
}

static const NativeModel *native_model(const Values *x)
{
    return x->n && x->clock && x->native && x->control[STEPPABLE] ? x->native : NULL;
}

/* Bring stale outputs up to date without Python where the model allows: 1 if done. */
static int native_refresh(const Values *x)
{
    const NativeModel *m = native_model(x);
    if (!m || !native_evaluate(x, m, x->clock[TIME]))
        return 0;
    native_publish(x, m);
    return 1;
}

/* doStep from `point` by h without Python where the model allows: 1 if done, 0 to leave the call
 * to Python (nothing changed; it checks the call and says what is wrong). As in the slave's
 * do_step, the step starts at the FMU's own time (`point` must be within the tolerance of it) and
 * the time advances as Clock.after does. */
static int native_step(const Values *x, double point, double h)
{
    const NativeModel *m = native_model(x);
    double *clock = x->clock;
    double t, end, base, count;
    if (!m || !(h > 0.0 && h < INFINITY))
        return 0;
    t = clock[TIME];
    if (point != t && !(fabs(point - t) <= m->time_tolerance * (fabs(t) > 1.0 ? fabs(t) : 1.0)))
        return 0;                   /* (no libm call: a host without Python may not load libm) */
    if (h == clock[STEP]) {
        base = clock[BASE];
        count = clock[COUNT] + 1.0;
        end = base + count * h;
    } else {
        base = t;
        count = 1.0;
        end = t + h;
    }
    if (!(end > t))
        return 0;
    if (m->advance && m->outputs_after_step) {   /* it leaves the values at the end in m->out */
        native_gather(x, m);
        if (m->advance(m->model, t, h, end, m->in, m->out))
            return 0;
    } else if (m->advance) {                     /* from the values at t, with the inputs set there */
        if (!native_evaluate(x, m, t) || m->advance(m->model, t, h, end, m->in, m->out))
            return 0;
    } else if (m->outputs_after_step && !native_evaluate(x, m, end)) {
        return 0;
    }
    clock[TIME] = end;
    clock[BASE] = base;
    clock[STEP] = h;
    clock[COUNT] = count;
    if (m->outputs_after_step)
        native_publish(x, m);
    else
        x->control[FRESH] = 0;
    return 1;
}

/* The fast paths (see Values): `helper(instance, vr, n, v)` answers the getter or stores the
 * setter's values and returns 1 where the attached values allow, else 0 (then Python answers).
 * `array` is the values array of the type, `kind` its bit; for a setter `valid(x)`: a value it may
 * store unchecked, `stored(x)`: what it stores. */
#define FAST_GETTER(helper, type, array, kind)                                 \
    static int helper(Instance *instance, const unsigned vr[], size_t n, type v[]) \
    {                                                                          \
        if (instance->values.n && !instance->values.control[FRESH])           \
            native_refresh(&instance->values);                                 \
        if (instance->values.n && instance->values.control[FRESH] && (vr || !n) && (v || !n)) { \
            const Values *x = &instance->values;                               \
            size_t i;                                                          \
            for (i = 0; i < n && vr[i] < x->n && (x->kinds[vr[i]] & (kind)); i++) \
                ;                                                              \
            if (i == n) {                                                      \
                for (i = 0; i < n; i++)                                        \
                    v[i] = x->array[vr[i]];                                    \
                return 1;                                                      \
            }                                                                  \
        }                                                                      \
        return 0;                                                              \
    }

#define FAST_SETTER(helper, type, array, kind, valid, stored)                  \
    static int helper(Instance *instance, const unsigned vr[], size_t n, const type v[]) \
    {                                                                          \
        if (instance->values.n && instance->values.control[SETTABLE] && (vr || !n) && (v || !n)) { \
            const Values *x = &instance->values;                               \
            int feedthrough = 0;                                               \
            size_t i;                                                          \
            for (i = 0; i < n && vr[i] < x->n && (x->kinds[vr[i]] & ((kind) | KIND_FREE_INPUT)) == \
                        ((kind) | KIND_FREE_INPUT) && valid(v[i]); i++)        \
                feedthrough |= x->kinds[vr[i]] & KIND_FEEDTHROUGH;             \
            if (i == n) {                                                      \
                for (i = 0; i < n; i++)                                        \
                    x->array[vr[i]] = stored(v[i]);                            \
                if (feedthrough)                                               \
                    x->control[FRESH] = 0;                                     \
                return 1;                                                      \
            }                                                                  \
        }                                                                      \
        return 0;                                                              \
    }

#define ANY(x) 1
#define SAME(x) (x)
#define TRUTH(x) ((x) != 0)

/* ---------------------------------------------------------------- the FMU state functions
 * Each takes the instance handle `c` the host passed to `function` and the real library's function
 * `f`; the FMI functions only resolve `f` and call them. */

/* A failed GetFMUstate or DeSerializeFMUstate: free what pythonfmu returned anyway. */
static Status discard_taken(Instance *instance, void *taken, Status status)
{
    free_real_state(instance, taken);
    return status;
}

/* GetFMUstate and DeSerializeFMUstate: a new state in *s, or the state *s overwritten (FMI lets the
 * host pass one to reuse; pythonfmu would leak it). */
static Status store_state(Instance *instance, const char *function, void **s, void *taken)
{
    State *state = *s;
    if (state) {
        free_real_state(instance, state->real);
        state->real = taken;
        return FMUS_OK;
    }
    if (!(state = new_state(instance, taken))) {
        free_real_state(instance, taken);
        return refuse(instance, "%s: out of memory", function);
    }
    *s = state;
    return FMUS_OK;
}

/* The end of GetFMUstate and DeSerializeFMUstate: `taken` returned by the real call with `status`. */
static Status keep_taken(Instance *instance, const char *function, void **s, void *taken, Status status)
{
    if ((int)status > FMUS_WARNING)
        return discard_taken(instance, taken, status);
    if (!taken)
        return refuse(instance, "%s: pythonfmu returned no state", function);
    if ((int)store_state(instance, function, s, taken) != FMUS_OK)
        return FMUS_ERROR;
    return status;
}

static Status get_state(void *c, const char *function, Status (*f)(void *, void **), void **s)
{
    Instance *instance = c;
    void *taken = NULL;
    Status status;
    ADMIT(function, can_get_and_set_state, FMUS_CAN_GET_AND_SET);
    if (!s)
        return refuse(instance, "%s: the pointer to the FMU state is NULL", function);
    if (*s && !checked_state(instance, function, *s))
        return FMUS_ERROR;
    WITH_REPORTED(status, status = f(instance->real, &taken));
    return keep_taken(instance, function, s, taken, status);
}

static Status set_state(void *c, const char *function, Status (*f)(void *, void *), void *s)
{
    Instance *instance = c;
    State *state;
    Status status;
    ADMIT(function, can_get_and_set_state, FMUS_CAN_GET_AND_SET);
    if (!(state = checked_state(instance, function, s)))
        return FMUS_ERROR;
    WITH_REPORTED(status, status = f(instance->real, state->real));
    return status;
}

static Status free_state(void *c, const char *function, Status (*f)(void *, void **), void **s)
{
    Instance *instance = c;
    State *state;
    Status status;
    ADMIT(function, can_get_and_set_state, FMUS_CAN_GET_AND_SET);
    if (!s || !*s)
        return FMUS_OK;     /* FMI: freeing a NULL state does nothing */
    if (!(state = checked_state(instance, function, *s)))
        return FMUS_ERROR;
    WITH_REPORTED(status, status = f(instance->real, &state->real));
    unlink_state(state);
    *s = NULL;
    return status;
}

static Status state_size(void *c, const char *function, Status (*f)(void *, void *, size_t *),
                         void *s, size_t *n)
{
    Instance *instance = c;
    State *state;
    Status status;
    ADMIT(function, can_serialize_state, FMUS_CAN_SERIALIZE);
    if (!(state = checked_state(instance, function, s)))
        return FMUS_ERROR;
    WITH_REPORTED(status, status = f(instance->real, state->real, n));
    return status;
}

static Status serialize_state(void *c, const char *function,
                              Status (*f)(void *, void *, void *, size_t), void *s, void *b, size_t n)
{
    Instance *instance = c;
    State *state;
    Status status;
    ADMIT(function, can_serialize_state, FMUS_CAN_SERIALIZE);
    if (!(state = checked_state(instance, function, s)))
        return FMUS_ERROR;
    WITH_REPORTED(status, status = f(instance->real, state->real, b, n));
    return status;
}

static Status deserialize_state(void *c, const char *function,
                                Status (*f)(void *, const void *, size_t, void **),
                                const void *b, size_t n, void **s)
{
    Instance *instance = c;
    void *taken = NULL;
    Status status;
    ADMIT(function, can_serialize_state, FMUS_CAN_SERIALIZE);
    if (!s)
        return refuse(instance, "%s: the pointer to the FMU state is NULL", function);
    if (*s && !checked_state(instance, function, *s))
        return FMUS_ERROR;
    WITH_REPORTED(status, status = f(instance->real, b, n, &taken));
    return keep_taken(instance, function, s, taken, status);
}

#endif /* FMUS_SHIM_CORE_H */
