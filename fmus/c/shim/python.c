/* fmus shim: a Python for a host that runs none.
 *
 * pythonfmu's library is not linked against libpython: it expects the host to be a Python
 * process. In a host without one (a C or C++ FMI tool) the shim starts an interpreter on the
 * first FMI call, before it loads that library (real.c):
 *   1. the interpreter: $FMUS_PYTHON if set (an absolute path), else the build's
 *      (FMUS_BUILD_PYTHON, compiled in, not resolved: a virtual environment's bin/python keeps
 *      its pyvenv.cfg);
 *   2. its shared libpython: $FMUS_LIBPYTHON if set; else for $FMUS_PYTHON that of its base
 *      installation (the `home` of its pyvenv.cfg, or two folders above the resolved
 *      interpreter): <prefix>/lib/<soname> or <prefix>/lib/<multiarch>/<soname> (Debian's
 *      layout), with the build's soname; else the build's (FMUS_BUILD_LIBPYTHON). It is loaded
 *      with RTLD_GLOBAL: extension modules (math, numpy) need its symbols in the global scope;
 *   3. it must be the build's Python version: PyConfig's layout is that of the build's headers;
 *   4. it is initialised with a PyConfig whose executable is that interpreter, so sys.prefix, the
 *      standard library and the site-packages are those of its environment, as when it runs; no
 *      signal handlers (the host's stay the host's), no argv;
 *   5. the GIL is released (pythonfmu takes it on every call).
 * The interpreter lives until the process exits (no Py_Finalize). In a Python host (fmpy, the
 * project's master) none of this happens: the host's interpreter is used. Every failure is a
 * message naming what was wrong.
 *
 * Built without a Python to start (no shared libpython or no Python.h at build time:
 * FMUS_BUILD_PYTHON undefined), the shim needs a Python host and says so in any other. */
#ifdef FMUS_BUILD_PYTHON
#define PY_SSIZE_T_CLEAN
#include <Python.h>   /* first, as Python asks; for PyConfig's layout only: nothing is linked */
#endif
#ifndef _GNU_SOURCE   /* pyconfig.h defines it */
#define _GNU_SOURCE
#endif
#include <dlfcn.h>
#include <limits.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "python.h"

typedef int (*is_initialized_t)(void);

#ifndef FMUS_BUILD_PYTHON

int start_python(char *why, size_t size)
{
    if (dlsym(RTLD_DEFAULT, "Py_IsInitialized"))
        return 0;                               /* a Python host (pythonfmu starts it if need be) */
    snprintf(why, size, "fmus shim: this FMU needs a Python host: it was built without a Python it "
             "could start (no shared libpython or no Python.h in the build's Python, see "
             "docs/other-tools.md)");
    return -1;
}

#else

#ifndef FMUS_BUILD_LIBPYTHON
#error "FMUS_BUILD_LIBPYTHON (the build's shared libpython) must be defined with FMUS_BUILD_PYTHON"
#endif

/* The Python to start and where its choice came from (for the messages). */
typedef struct {
    char executable[PATH_MAX];
    char libpython[PATH_MAX];
    const char *origin;             /* "FMUS_PYTHON=...", "FMUS_LIBPYTHON=..." or "the build's Python" */
    int from_build;                 /* neither variable is set */
    char origin_text[PATH_MAX + 32];
} Choice;

static int is_file(const char *path)
{
    struct stat info;
    return stat(path, &info) == 0 && S_ISREG(info.st_mode);
}

/* `path` without its last component (in place); 0 if it has none. */
static int drop_last(char *path)
{
    char *slash = strrchr(path, '/');
    if (!slash || slash == path)
        return 0;
    *slash = '\0';
    return 1;
}

/* The value of `home` in the pyvenv.cfg `file` (PEP 405), or 0. */
static int venv_home(const char *file, char *home, size_t size)
{
    char line[PATH_MAX + 64];
    int found = 0;
    FILE *stream = fopen(file, "r");
    if (!stream)
        return 0;
    while (!found && fgets(line, sizeof line, stream)) {
        char *p = line, *value, *end;
        while (*p == ' ' || *p == '\t')
            p++;
        if (strncmp(p, "home", 4) != 0)
            continue;
        p += 4;
        while (*p == ' ' || *p == '\t')
            p++;
        if (*p != '=')
            continue;
        value = p + 1;
        while (*value == ' ' || *value == '\t')
            value++;
        end = value + strlen(value);
        while (end > value && (end[-1] == '\n' || end[-1] == '\r' || end[-1] == ' ' || end[-1] == '\t'))
            end--;
        if (end > value && (size_t)(end - value) < size) {
            memcpy(home, value, (size_t)(end - value));
            home[end - value] = '\0';
            found = 1;
        }
    }
    fclose(stream);
    return found;
}

/* The prefix of the base installation of the interpreter `executable`: the folder above the
 * `home` of a virtual environment's pyvenv.cfg (beside the interpreter or one folder up), else two
 * folders above the resolved interpreter (<prefix>/bin/python3.X). 0 if there is none. */
static int base_prefix(const char *executable, char *prefix, size_t size)
{
    char folder[PATH_MAX], file[PATH_MAX + 16], resolved[PATH_MAX];
    int up;
    snprintf(folder, sizeof folder, "%s", executable);
    for (up = 0; up < 2 && drop_last(folder); up++) {
        snprintf(file, sizeof file, "%s/pyvenv.cfg", folder);
        if (venv_home(file, prefix, size))
            return drop_last(prefix);
    }
    if (!realpath(executable, resolved) || !drop_last(resolved) || !drop_last(resolved) ||
        strlen(resolved) >= size)
        return 0;
    strcpy(prefix, resolved);
    return 1;
}

/* The shared library of FMUS_PYTHON's installation (see the top of this file), or -1 and why. */
static int libpython_of(Choice *choice, char *why, size_t size)
{
    const char *soname = strrchr(FMUS_BUILD_LIBPYTHON, '/') ? strrchr(FMUS_BUILD_LIBPYTHON, '/') + 1
                                                             : FMUS_BUILD_LIBPYTHON;
    char prefix[PATH_MAX];
    if (!base_prefix(choice->executable, prefix, sizeof prefix)) {
        snprintf(why, size, "fmus shim: %s: cannot tell its installation (no pyvenv.cfg with a home, "
                 "and not <prefix>/bin/python): set %s to its shared libpython", choice->origin,
                 FMUS_LIBPYTHON_VARIABLE);
        return -1;
    }
    if (snprintf(choice->libpython, sizeof choice->libpython, "%s/lib/%s", prefix, soname) <
            (int)sizeof choice->libpython && is_file(choice->libpython))
        return 0;
#ifdef FMUS_MULTIARCH
    if (snprintf(choice->libpython, sizeof choice->libpython, "%s/lib/%s/%s", prefix, FMUS_MULTIARCH,
                 soname) < (int)sizeof choice->libpython && is_file(choice->libpython))
        return 0;
#endif
    snprintf(why, size, "fmus shim: %s: its installation %s has no %s in lib/: it must be a Python "
             "%d.%d built with --enable-shared (or set %s to its shared libpython, see "
             "docs/other-tools.md)", choice->origin, prefix, soname, PY_MAJOR_VERSION, PY_MINOR_VERSION,
             FMUS_LIBPYTHON_VARIABLE);
    return -1;
}

/* The interpreter and the libpython to start: from the environment variables, else the build's. */
static int choose(Choice *choice, char *why, size_t size)
{
    const char *python = getenv(FMUS_PYTHON_VARIABLE), *libpython = getenv(FMUS_LIBPYTHON_VARIABLE);
    if (python && *python) {
        snprintf(choice->origin_text, sizeof choice->origin_text, "%s=%s", FMUS_PYTHON_VARIABLE, python);
        choice->origin = choice->origin_text;
        choice->from_build = 0;
        if (python[0] != '/' || strlen(python) >= sizeof choice->executable) {
            snprintf(why, size, "fmus shim: %s is not an absolute path (it names the Python this FMU "
                     "starts, see docs/other-tools.md)", choice->origin);
            return -1;
        }
        if (access(python, X_OK) != 0) {
            snprintf(why, size, "fmus shim: %s is not an executable (it names the Python this FMU "
                     "starts, see docs/other-tools.md)", choice->origin);
            return -1;
        }
        strcpy(choice->executable, python);
    } else {
        choice->origin = "the build's Python";
        choice->from_build = 1;
        if (access(FMUS_BUILD_PYTHON, X_OK) != 0) {
            snprintf(why, size, "fmus shim: the Python environment this FMU was built with is gone: %s "
                     "is not an executable (set %s to a Python %d.%d with the project's packages, see "
                     "docs/other-tools.md)", FMUS_BUILD_PYTHON, FMUS_PYTHON_VARIABLE, PY_MAJOR_VERSION,
                     PY_MINOR_VERSION);
            return -1;
        }
        snprintf(choice->executable, sizeof choice->executable, "%s", FMUS_BUILD_PYTHON);
    }
    if (libpython && *libpython) {
        snprintf(choice->libpython, sizeof choice->libpython, "%s", libpython);
        snprintf(choice->origin_text, sizeof choice->origin_text, "%s=%s", FMUS_LIBPYTHON_VARIABLE, libpython);
        choice->origin = choice->origin_text;
        choice->from_build = 0;
        return 0;
    }
    if (python && *python)
        return libpython_of(choice, why, size);
    snprintf(choice->libpython, sizeof choice->libpython, "%s", FMUS_BUILD_LIBPYTHON);
    return 0;
}

/* PYTHONHOME, if set, must be the prefix of the Python started: another Python's standard library
 * fails that interpreter, at its start or when the slave imports. 0, or -1 and why. */
static int home_problem(const Choice *choice, char *why, size_t size)
{
    const char *home = getenv("PYTHONHOME");
    char prefix[PATH_MAX], wanted[PATH_MAX], first[PATH_MAX], given[PATH_MAX];
    size_t n;
    if (!home || !*home)
        return 0;
    if (!base_prefix(choice->executable, prefix, sizeof prefix) || !realpath(prefix, wanted))
        return 0;                       /* nothing to compare with: Python says what is wrong */
    n = strcspn(home, ":");             /* PYTHONHOME is prefix[:exec_prefix] */
    if (n < sizeof first) {
        memcpy(first, home, n);
        first[n] = '\0';
        if (realpath(first, given) && strcmp(given, wanted) == 0)
            return 0;
    }
    snprintf(why, size, "fmus shim: PYTHONHOME=%s is not the installation of the Python this FMU starts "
             "(%s, installed in %s): unset it, or set it to that folder", home, choice->executable, wanted);
    return -1;
}

/* Initialise the Python `python` (a dlopen handle) as `choice` says and release the GIL. */
static int initialize(void *python, const Choice *choice, char *why, size_t size)
{
    typedef void (*config_init_t)(PyConfig *);
    typedef PyStatus (*config_set_t)(PyConfig *, wchar_t **, const char *);
    typedef PyStatus (*initialize_t)(const PyConfig *);
    typedef void (*config_clear_t)(PyConfig *);
    typedef int (*status_exception_t)(PyStatus);
    typedef PyThreadState *(*save_thread_t)(void);
    config_init_t config_init = (config_init_t)dlsym(python, "PyConfig_InitPythonConfig");
    config_set_t config_set = (config_set_t)dlsym(python, "PyConfig_SetBytesString");
    initialize_t initialize_from = (initialize_t)dlsym(python, "Py_InitializeFromConfig");
    config_clear_t config_clear = (config_clear_t)dlsym(python, "PyConfig_Clear");
    status_exception_t failed = (status_exception_t)dlsym(python, "PyStatus_Exception");
    save_thread_t save_thread = (save_thread_t)dlsym(python, "PyEval_SaveThread");
    PyConfig config;
    PyStatus status;
    if (!config_init || !config_set || !initialize_from || !config_clear || !failed || !save_thread) {
        snprintf(why, size, "fmus shim: %s (%s) lacks the PyConfig API", choice->libpython, choice->origin);
        return -1;
    }
    config_init(&config);
    config.install_signal_handlers = 0;
    config.parse_argv = 0;
    status = config_set(&config, &config.program_name, choice->executable);
    if (!failed(status))
        status = config_set(&config, &config.executable, choice->executable);
    if (!failed(status))
        status = initialize_from(&config);
    config_clear(&config);
    if (failed(status)) {
        snprintf(why, size, "fmus shim: starting Python (%s, %s) failed: %s%s%s", choice->executable,
                 choice->origin, status.func ? status.func : "", status.func ? ": " : "",
                 status.err_msg ? status.err_msg : "");
        return -1;
    }
    save_thread();
    return 0;
}

int start_python(char *why, size_t size)
{
    typedef const char *(*get_version_t)(void);
    char version[16];
    Choice choice;
    void *python;
    is_initialized_t is_initialized = (is_initialized_t)dlsym(RTLD_DEFAULT, "Py_IsInitialized");
    get_version_t get_version;

    if (is_initialized && is_initialized())
        return 0;                               /* a Python host: use its interpreter */
    if (is_initialized)                         /* a libpython the host loaded, not started */
        return 0;                               /* pythonfmu starts it, as ever */
    if (choose(&choice, why, size) != 0 || home_problem(&choice, why, size) != 0)
        return -1;
    if (!(python = dlopen(choice.libpython, RTLD_NOW | RTLD_GLOBAL))) {
        if (choice.from_build)
            snprintf(why, size, "fmus shim: cannot load the Python library this FMU was built with: %s "
                     "(the FMU needs that Python installation, or %s, see docs/other-tools.md)",
                     dlerror(), FMUS_PYTHON_VARIABLE);
        else
            snprintf(why, size, "fmus shim: cannot load the Python library %s (%s): %s", choice.libpython,
                     choice.origin, dlerror());
        return -1;
    }
    /* PyConfig's layout is that of the build's headers: only start that Python version */
    get_version = (get_version_t)dlsym(python, "Py_GetVersion");
    snprintf(version, sizeof version, "%d.%d.", PY_MAJOR_VERSION, PY_MINOR_VERSION);
    if (!get_version || strncmp(get_version(), version, strlen(version)) != 0) {
        const char *found = get_version ? get_version() : "of no version (no Py_GetVersion)";
        snprintf(why, size, "fmus shim: %s (%s) is Python %.*s, but this FMU was built for Python %d.%d "
                 "(see docs/other-tools.md)", choice.libpython, choice.origin,
                 (int)strcspn(found, " "), found, PY_MAJOR_VERSION, PY_MINOR_VERSION);
        return -1;
    }
    is_initialized = (is_initialized_t)dlsym(python, "Py_IsInitialized");
    if (is_initialized && is_initialized())
        return 0;
    return initialize(python, &choice, why, size);
}

#endif /* FMUS_BUILD_PYTHON */
