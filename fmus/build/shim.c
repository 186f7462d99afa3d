/* fmus shim: the native entry point of an FMU built by fmus.build.
 *
 * Forwards the FMI 2.0 co-simulation API to pythonfmu's export library (FMUS_REAL_LIBRARY, beside
 * this library in binaries/<platform>/), returns the worst status that the Python slave reported
 * during the call (fmus_report_status), answers the getters and the free inputs' setters from the
 * slave's values without entering Python (fmus_attach), and, in a process without Python, first
 * starts the interpreter the FMU was built with (FMUS_LIBPYTHON, FMUS_PYEXE). Compiled by
 * fmus/build/shim.py when an FMU is built; the -D definitions above come from there. See that
 * module's docstring. */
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

enum { fmi2OK = 0, fmi2Warning = 1, fmi2Error = 3, fmi2Fatal = 4 };
enum { fmi2CoSimulation = 1 };
enum { fmi2False = 0 };
enum { fmi2Terminated = 3 };   /* fmi2StatusKind */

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

/* pythonfmu's library keeps its Python state in a static std::shared_ptr and resets it from an ELF
 * destructor (finalizePythonInterpreter, run by _dl_fini). At exit the C++ static destructor has
 * run before that (exit handlers come before _dl_fini), so the reset releases a freed control
 * block: a write into freed memory that corrupts the heap (glibc aborts in a later free). An exit
 * handler registered after the library is loaded runs before its static destructors: resetting the
 * state there leaves both later steps an empty pointer. It also runs when this library is unloaded. */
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
 * call with a freed or foreign handle returns fmi2Error instead of crashing: one comparison per
 * call. Freed wrappers are marked dead and kept for reuse (never returned to malloc), so reading
 * a stale handle's magic is always safe; a stale handle reused by a later instance is not
 * detected (FMI 2.0 leaves such calls undefined). */
#define LIVE_INSTANCE 0x494d5546u   /* "FUMI" */
#define LIVE_STATE 0x53554d46u      /* "FMUS" */
#define DEAD 0u

typedef struct State {
    unsigned magic;
    struct Instance *owner;
    fmi2FMUstate real;
    struct State *next;             /* the owner's next live state, or the next free wrapper */
} State;

/* The Python slave's values (fmus/runtime/store.py), attached while it is created: the shim
 * answers a getter from them while control[FRESH] is 1 and every value reference is of the type,
 * and stores a setter's values while control[SETTABLE] is 1 and every one is a free input of
 * the type (and finite); any other call goes to Python, which checks it and says what is wrong. */
enum { KIND_REAL = 1, KIND_INTEGER = 2, KIND_BOOLEAN = 4, KIND_FREE_INPUT = 8, KIND_FEEDTHROUGH = 16 };
enum { FRESH = 0, SETTABLE = 1 };

typedef struct {
    double *reals;
    int *ints;                      /* Integer and Boolean values */
    const unsigned char *kinds;
    int *control;
    size_t n;
} Values;

typedef struct Instance {
    unsigned magic;
    fmi2Component real;
    Values values;                  /* values.n == 0: none attached, everything goes to Python */
    State *states;                  /* live states taken from this instance */
    fmi2CallbackFunctions functions;
    char name[256];
    int can_get_and_set_state, can_serialize_state;   /* as modelDescription.xml declares */
    struct Instance *next_free;
} Instance;

static pthread_mutex_t registry = PTHREAD_MUTEX_INITIALIZER;
static Instance *free_instances;
static State *free_states;

/* The instance whose Python slave is being created (in fmi2Instantiate and fmi2Reset, one at a
 * time): the one fmus_attach attaches to. */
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

static void vlog_to(const fmi2CallbackFunctions *functions, const char *name, fmi2Status status,
                    const char *format, va_list args)
{
    char text[2048], escaped[4096];
    size_t i, j = 0;
    vsnprintf(text, sizeof text, format, args);
    if (!functions || !functions->logger) {
        fprintf(stderr, "%s\n", text);
        return;
    }
    for (i = 0; text[i] && j + 2 < sizeof escaped; i++) {  /* the host takes it as a format */
        if (text[i] == '%')
            escaped[j++] = '%';
        escaped[j++] = text[i];
    }
    escaped[j] = '\0';
    functions->logger(functions->componentEnvironment, name, status,
                      status == fmi2Error ? "logStatusError" : "logStatusFatal", escaped);
}

static void log_to(const fmi2CallbackFunctions *functions, const char *name, fmi2Status status,
                   const char *format, ...)
{
    va_list args;
    va_start(args, format);
    vlog_to(functions, name, status, format, args);
    va_end(args);
}

static fmi2Status refuse(Instance *instance, const char *format, ...)
{
    va_list args;
    va_start(args, format);
    vlog_to(&instance->functions, instance->name, fmi2Error, format, args);
    va_end(args);
    return fmi2Error;
}

static fmi2Status unsupported(Instance *instance, const char *function, const char *capability)
{
    return refuse(instance, "%s: this FMU does not support it (%s is not \"true\" in its "
                  "modelDescription.xml)", function, capability);
}

static int live(const Instance *instance)
{
    return instance && instance->magic == LIVE_INSTANCE;
}

static fmi2Status not_an_instance(const char *function, const Instance *instance)
{
    fprintf(stderr, "fmus shim: %s called with %s\n", function,
            instance ? "an instance that was freed (or is no instance of this FMU)" : "no instance (NULL)");
    return fmi2Error;
}

static State *new_state(Instance *owner, fmi2FMUstate real_state)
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
static State *checked_state(Instance *instance, const char *function, fmi2FMUstate handle)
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

/* pythonfmu's fmi2FreeFMUstate on a state it returned. */
static void free_real_state(Instance *instance, fmi2FMUstate real_state)
{
    static fmi2Status (*f)(fmi2Component, fmi2FMUstate *);
    if (!f)
        f = (fmi2Status (*)(fmi2Component, fmi2FMUstate *))resolve("fmi2FreeFMUstate");
    if (f && real_state)
        f(instance->real, &real_state);
}

/* ---------------------------------------------------------------- fmi2Instantiate's checks */

static int hex_digit(char c)
{
    if (c >= '0' && c <= '9') return c - '0';
    if (c >= 'a' && c <= 'f') return c - 'a' + 10;
    if (c >= 'A' && c <= 'F') return c - 'A' + 10;
    return -1;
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
    /* pythonfmu reads "%20" and "file://" in the path it is given as URI syntax */
    if (strstr(path, "%20") || strstr(path, "file://")) {
        *why = "its path contains \"%20\" or \"file://\", which pythonfmu would misread";
        return NULL;
    }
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

/* What fmi2Instantiate checks against: the FMU's GUID and its CoSimulation capabilities. */
typedef struct {
    char guid[256];
    int can_get_and_set_state, can_serialize_state;
} Description;

/* The description in modelDescription.xml beside binaries/ (or, for a host that moved the binary,
 * beside `resources`); 0 if there is none. */
static int read_description(const char *resources, Description *description)
{
    char file[4200], flag[16];
    char *text = read_text(model_description);
    if (!text) {
        snprintf(file, sizeof file, "%s/../modelDescription.xml", resources);
        text = read_text(file);
    }
    if (!text)
        return 0;
    if (!xml_attribute(text, "fmiModelDescription", "guid", description->guid, sizeof description->guid))
        description->guid[0] = '\0';
    description->can_get_and_set_state =
        xml_attribute(text, "CoSimulation", "canGetAndSetFMUstate", flag, sizeof flag) && !strcmp(flag, "true");
    description->can_serialize_state =
        xml_attribute(text, "CoSimulation", "canSerializeFMUstate", flag, sizeof flag) && !strcmp(flag, "true");
    free(text);
    return 1;
}

/* NULL if this FMU may be instantiated so, else why not (in `why`). `resources` gets the path,
 * `description` what modelDescription.xml declares (all capabilities, if it cannot be read). */
static const char *instantiation_problem(fmi2Type fmuType, fmi2String fmuGUID, fmi2String location,
                                         char *resources, size_t size, Description *description,
                                         char *why, size_t why_size)
{
    struct stat info;
    char file[4200];
    const char *problem;
    if (fmuType != fmi2CoSimulation) {
        snprintf(why, why_size, "fmuType %d: this FMU supports co-simulation (fmi2CoSimulation = 1) "
                 "only", fmuType);
        return why;
    }
    if (!location || !*location) {
        snprintf(why, why_size, "fmuResourceLocation is %s: this FMU needs the URI of its resources "
                 "folder", location ? "empty" : "NULL");
        return why;
    }
    if (!local_path(location, resources, size, &problem)) {
        snprintf(why, why_size, "fmuResourceLocation \"%s\" is not a local file URI "
                 "(file:///path, file:/path or file://localhost/path): %s", location, problem);
        return why;
    }
    if (stat(resources, &info) != 0 || !S_ISDIR(info.st_mode)) {
        snprintf(why, why_size, "fmuResourceLocation \"%s\": %s is not a folder", location, resources);
        return why;
    }
    snprintf(file, sizeof file, "%s/slavemodule.txt", resources);
    if (access(file, R_OK) != 0) {
        snprintf(why, why_size, "fmuResourceLocation \"%s\": %s has no slavemodule.txt, so it is not "
                 "this FMU's resources folder", location, resources);
        return why;
    }
    if (!read_description(resources, description)) {   /* nothing to check against */
        description->guid[0] = '\0';
        description->can_get_and_set_state = description->can_serialize_state = 1;
        return NULL;
    }
    if (description->guid[0] && (!fmuGUID || strcmp(fmuGUID, description->guid) != 0)) {
        snprintf(why, why_size, "fmuGUID \"%s\" is not this FMU's GUID \"%s\" (modelDescription.xml)",
                 fmuGUID ? fmuGUID : "(NULL)", description->guid);
        return why;
    }
    return NULL;
}

/* ---------------------------------------------------------------- the FMI functions */

/* Call `call` (which assigns `status`) with the reported status merged into its result. */
#define WITH_REPORTED(status, call)                                            \
    do {                                                                       \
        int outer = reported;                                                  \
        reported = fmi2OK;                                                     \
        call;                                                                  \
        if (reported > status && status < fmi2Fatal)                           \
            status = reported;                                                 \
        reported = outer;                                                      \
    } while (0)

/* The real function `name` (resolved once), or return fmi2Fatal. */
#define REAL(name, f, params)                                                  \
    static fmi2Status (*f) params;                                             \
    if (!f)                                                                    \
        f = (fmi2Status (*) params)resolve(#name);                             \
    if (!f)                                                                    \
        return fmi2Fatal

#define FORWARD(name, params, args)                                            \
    EXPORT fmi2Status name params                                              \
    {                                                                          \
        Instance *instance = c;                                                \
        fmi2Status status;                                                     \
        REAL(name, f, params);                                                 \
        if (!live(instance))                                                   \
            return not_an_instance(#name, instance);                           \
        c = instance->real;                                                    \
        WITH_REPORTED(status, status = f args);                                \
        return status;                                                         \
    }

/* Return the refusal unless `instance` is live and declares `capability` true (held in `flag`). */
#define ADMIT(name, flag, capability)                                          \
    if (!live(instance))                                                       \
        return not_an_instance(#name, instance);                               \
    if (!instance->flag)                                                       \
        return unsupported(instance, #name, capability)

EXPORT const char *fmi2GetTypesPlatform(void) { return "default"; }
EXPORT const char *fmi2GetVersion(void) { return "2.0"; }

EXPORT fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType,
                                     fmi2String fmuGUID, fmi2String fmuResourceLocation,
                                     const fmi2CallbackFunctions *functions,
                                     fmi2Boolean visible, fmi2Boolean loggingOn)
{
    typedef fmi2Component (*instantiate_t)(fmi2String, fmi2Type, fmi2String, fmi2String,
                                           const fmi2CallbackFunctions *, fmi2Boolean, fmi2Boolean);
    static instantiate_t f;
    char resources[4096], why[8192];
    Description description;
    const char *name = instanceName ? instanceName : "";
    Instance *instance;
    fmi2Component component;
    if (!f)
        f = (instantiate_t)resolve("fmi2Instantiate");
    if (!f) {
        log_to(functions, name, fmi2Fatal, "%s",
               load_error[0] ? load_error : "fmus shim: fmi2Instantiate not found");
        return NULL;
    }
    if (!functions || !functions->logger || !instanceName) {
        log_to(functions, name, fmi2Error, "fmi2Instantiate: %s is NULL (FMI 2.0 requires it)",
               !instanceName ? "instanceName" : !functions ? "functions" : "functions->logger");
        return NULL;
    }
    if (instantiation_problem(fmuType, fmuGUID, fmuResourceLocation, resources, sizeof resources,
                              &description, why, sizeof why)) {
        log_to(functions, name, fmi2Error, "fmi2Instantiate of '%s': %s", name, why);
        return NULL;
    }
    pthread_mutex_lock(&registry);
    instance = free_instances;
    if (instance)
        free_instances = instance->next_free;
    pthread_mutex_unlock(&registry);
    if (!instance && !(instance = malloc(sizeof *instance))) {
        log_to(functions, name, fmi2Error, "fmi2Instantiate: out of memory");
        return NULL;
    }
    instance->functions = *functions;
    snprintf(instance->name, sizeof instance->name, "%s", name);
    instance->states = NULL;
    instance->can_get_and_set_state = description.can_get_and_set_state;
    instance->can_serialize_state = description.can_serialize_state;
    /* pythonfmu's logger keeps the pointer it is given: give it our copy */
    ATTACHING(instance, component = f(instanceName, fmuType, fmuGUID, resources, &instance->functions,
                                      visible, loggingOn));
    if (!component) {
        pthread_mutex_lock(&registry);
        instance->next_free = free_instances;
        free_instances = instance;
        pthread_mutex_unlock(&registry);
        return NULL;
    }
    instance->real = component;
    instance->magic = LIVE_INSTANCE;
    return instance;
}

EXPORT void fmi2FreeInstance(fmi2Component c)
{
    static void (*f)(fmi2Component);
    Instance *instance = c;
    if (!c)
        return;
    if (!live(instance)) {
        not_an_instance("fmi2FreeInstance", instance);
        return;
    }
    if (!f)
        f = (void (*)(fmi2Component))resolve("fmi2FreeInstance");
    while (instance->states) {      /* the states the host did not free */
        free_real_state(instance, instance->states->real);
        unlink_state(instance->states);
    }
    instance->magic = DEAD;
    instance->values.n = 0;
    if (f)
        f(instance->real);
    pthread_mutex_lock(&registry);
    instance->next_free = free_instances;
    free_instances = instance;
    pthread_mutex_unlock(&registry);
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

EXPORT fmi2Status fmi2Reset(fmi2Component c)
{
    Instance *instance = c;
    fmi2Status status;
    REAL(fmi2Reset, f, (fmi2Component));
    if (!live(instance))
        return not_an_instance("fmi2Reset", instance);
    /* pythonfmu creates a new Python slave: attach its values */
    ATTACHING(instance, WITH_REPORTED(status, status = f(instance->real)));
    return status;
}

/* The getters and setters: answered here where the attached values allow (see Values), else
 * forwarded to Python. `array` is the values array of the type, `kind` its bit. */
#define FAST_GET(name, type, array, kind)                                      \
    EXPORT fmi2Status name(fmi2Component c, const fmi2ValueReference vr[], size_t n, type v[]) \
    {                                                                          \
        Instance *instance = c;                                                \
        fmi2Status status;                                                     \
        REAL(name, f, (fmi2Component, const fmi2ValueReference[], size_t, type[])); \
        if (!live(instance))                                                   \
            return not_an_instance(#name, instance);                           \
        if (instance->values.n && instance->values.control[FRESH] && (vr || !n) && (v || !n)) { \
            const Values *x = &instance->values;                               \
            size_t i;                                                          \
            for (i = 0; i < n && vr[i] < x->n && (x->kinds[vr[i]] & (kind)); i++) \
                ;                                                              \
            if (i == n) {                                                      \
                for (i = 0; i < n; i++)                                        \
                    v[i] = x->array[vr[i]];                                    \
                return fmi2OK;                                                 \
            }                                                                  \
        }                                                                      \
        WITH_REPORTED(status, status = f(instance->real, vr, n, v));           \
        return status;                                                         \
    }

/* `valid(x)`: a value this setter may store unchecked; `stored(x)`: what it stores. */
#define FAST_SET(name, type, array, kind, valid, stored)                       \
    EXPORT fmi2Status name(fmi2Component c, const fmi2ValueReference vr[], size_t n, const type v[]) \
    {                                                                          \
        Instance *instance = c;                                                \
        fmi2Status status;                                                     \
        REAL(name, f, (fmi2Component, const fmi2ValueReference[], size_t, const type[])); \
        if (!live(instance))                                                   \
            return not_an_instance(#name, instance);                           \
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
                return fmi2OK;                                                 \
            }                                                                  \
        }                                                                      \
        WITH_REPORTED(status, status = f(instance->real, vr, n, v));           \
        return status;                                                         \
    }

#define ANY(x) 1
#define SAME(x) (x)
#define TRUTH(x) ((x) != 0)

FAST_GET(fmi2GetReal, fmi2Real, reals, KIND_REAL)
FAST_GET(fmi2GetInteger, fmi2Integer, ints, KIND_INTEGER)
FAST_GET(fmi2GetBoolean, fmi2Boolean, ints, KIND_BOOLEAN)
FAST_SET(fmi2SetReal, fmi2Real, reals, KIND_REAL, isfinite, SAME)
FAST_SET(fmi2SetInteger, fmi2Integer, ints, KIND_INTEGER, ANY, SAME)
FAST_SET(fmi2SetBoolean, fmi2Boolean, ints, KIND_BOOLEAN, ANY, TRUTH)
FORWARD(fmi2GetString,
        (fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[]),
        (c, vr, n, v))
FORWARD(fmi2SetString,
        (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[]),
        (c, vr, n, v))

/* A failed fmi2GetFMUstate or fmi2DeSerializeFMUstate: free what pythonfmu returned anyway. */
static fmi2Status discard_taken(Instance *instance, fmi2FMUstate taken, fmi2Status status)
{
    free_real_state(instance, taken);
    return status;
}

/* fmi2GetFMUstate and fmi2DeSerializeFMUstate: a new state in *s, or the state *s overwritten (FMI
 * 2.0 lets the host pass one to reuse; pythonfmu would leak it). */
static fmi2Status store_state(Instance *instance, const char *function, fmi2FMUstate *s,
                              fmi2FMUstate taken)
{
    State *state = *s;
    if (state) {
        free_real_state(instance, state->real);
        state->real = taken;
        return fmi2OK;
    }
    if (!(state = new_state(instance, taken))) {
        free_real_state(instance, taken);
        return refuse(instance, "%s: out of memory", function);
    }
    *s = state;
    return fmi2OK;
}

EXPORT fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s)
{
    Instance *instance = c;
    fmi2FMUstate taken = NULL;
    fmi2Status status;
    REAL(fmi2GetFMUstate, f, (fmi2Component, fmi2FMUstate *));
    ADMIT(fmi2GetFMUstate, can_get_and_set_state, "canGetAndSetFMUstate");
    if (!s)
        return refuse(instance, "fmi2GetFMUstate: the pointer to the FMU state is NULL");
    if (*s && !checked_state(instance, "fmi2GetFMUstate", *s))
        return fmi2Error;
    WITH_REPORTED(status, status = f(instance->real, &taken));
    if (status > fmi2Warning)
        return discard_taken(instance, taken, status);
    if (!taken)
        return refuse(instance, "fmi2GetFMUstate: pythonfmu returned no state");
    return store_state(instance, "fmi2GetFMUstate", s, taken) == fmi2OK ? status : fmi2Error;
}

EXPORT fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s)
{
    Instance *instance = c;
    State *state;
    fmi2Status status;
    REAL(fmi2SetFMUstate, f, (fmi2Component, fmi2FMUstate));
    ADMIT(fmi2SetFMUstate, can_get_and_set_state, "canGetAndSetFMUstate");
    if (!(state = checked_state(instance, "fmi2SetFMUstate", s)))
        return fmi2Error;
    WITH_REPORTED(status, status = f(instance->real, state->real));
    return status;
}

EXPORT fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s)
{
    Instance *instance = c;
    State *state;
    fmi2Status status;
    REAL(fmi2FreeFMUstate, f, (fmi2Component, fmi2FMUstate *));
    ADMIT(fmi2FreeFMUstate, can_get_and_set_state, "canGetAndSetFMUstate");
    if (!s || !*s)
        return fmi2OK;      /* FMI 2.0: freeing a NULL state does nothing */
    if (!(state = checked_state(instance, "fmi2FreeFMUstate", *s)))
        return fmi2Error;
    WITH_REPORTED(status, status = f(instance->real, &state->real));
    unlink_state(state);
    *s = NULL;
    return status;
}

EXPORT fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *n)
{
    Instance *instance = c;
    State *state;
    fmi2Status status;
    REAL(fmi2SerializedFMUstateSize, f, (fmi2Component, fmi2FMUstate, size_t *));
    ADMIT(fmi2SerializedFMUstateSize, can_serialize_state, "canSerializeFMUstate");
    if (!(state = checked_state(instance, "fmi2SerializedFMUstateSize", s)))
        return fmi2Error;
    WITH_REPORTED(status, status = f(instance->real, state->real, n));
    return status;
}

EXPORT fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n)
{
    Instance *instance = c;
    State *state;
    fmi2Status status;
    REAL(fmi2SerializeFMUstate, f, (fmi2Component, fmi2FMUstate, fmi2Byte[], size_t));
    ADMIT(fmi2SerializeFMUstate, can_serialize_state, "canSerializeFMUstate");
    if (!(state = checked_state(instance, "fmi2SerializeFMUstate", s)))
        return fmi2Error;
    WITH_REPORTED(status, status = f(instance->real, state->real, b, n));
    return status;
}

EXPORT fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n,
                                          fmi2FMUstate *s)
{
    Instance *instance = c;
    fmi2FMUstate taken = NULL;
    fmi2Status status;
    REAL(fmi2DeSerializeFMUstate, f, (fmi2Component, const fmi2Byte[], size_t, fmi2FMUstate *));
    ADMIT(fmi2DeSerializeFMUstate, can_serialize_state, "canSerializeFMUstate");
    if (!s)
        return refuse(instance, "fmi2DeSerializeFMUstate: the pointer to the FMU state is NULL");
    if (*s && !checked_state(instance, "fmi2DeSerializeFMUstate", *s))
        return fmi2Error;
    WITH_REPORTED(status, status = f(instance->real, b, n, &taken));
    if (status > fmi2Warning)
        return discard_taken(instance, taken, status);
    if (!taken)
        return refuse(instance, "fmi2DeSerializeFMUstate: pythonfmu returned no state");
    return store_state(instance, "fmi2DeSerializeFMUstate", s, taken) == fmi2OK ? status : fmi2Error;
}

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

/* pythonfmu answers fmi2Terminated with true after any discarded step, which tells a master
   that the FMU asks to end the simulation (FMI 2.0, 4.2.3). These FMUs never ask that: a
   discarded step is a step they could not compute, and a master may retry it or stop. */
EXPORT fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind k, fmi2Boolean *v)
{
    Instance *instance = c;
    fmi2Status status;
    REAL(fmi2GetBooleanStatus, f, (fmi2Component, const fmi2StatusKind, fmi2Boolean *));
    if (!live(instance))
        return not_an_instance("fmi2GetBooleanStatus", instance);
    if (k == fmi2Terminated) {
        if (!v)
            return refuse(instance, "fmi2GetBooleanStatus: the pointer to the value is NULL");
        *v = fmi2False;
        return fmi2OK;
    }
    WITH_REPORTED(status, status = f(instance->real, k, v));
    return status;
}
FORWARD(fmi2GetStringStatus, (fmi2Component c, const fmi2StatusKind k, fmi2String *v), (c, k, v))
