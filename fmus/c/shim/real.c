/* fmus shim: loading the real library once, and the fix of its abort at exit.
 *
 * On the first instantiation (not in dlopen: Python may dlopen), once per process under a
 * pthread_once: a Python is made to run (python.c), the real library is loaded from beside this
 * library's own file, and every function the version forwards to is resolved (resolve_real) into
 * its table, which is never written again: the FMI functions read it without a lock. */
#ifndef _GNU_SOURCE
#define _GNU_SOURCE     /* dladdr */
#endif
#include <dlfcn.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "python.h"
#include "real.h"

#ifndef FMUS_REAL_LIBRARY
#error "FMUS_REAL_LIBRARY (the file name of pythonfmu's export library) must be defined"
#endif

static void *library;
static int ready;
static char error[8192];   /* holds a path (4096) and more */
static pthread_once_t load_once = PTHREAD_ONCE_INIT;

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
    const char *slash, *missing;
    size_t n;
    if (start_python(error, sizeof error) != 0)
        return;
    if (!dladdr((void *)&real_ready, &info) || !info.dli_fname) {
        snprintf(error, sizeof error, "fmus shim: cannot locate its own file");
        return;
    }
    slash = strrchr(info.dli_fname, '/');
    n = slash ? (size_t)(slash - info.dli_fname) + 1 : 0;
    if (n + sizeof FMUS_REAL_LIBRARY >= sizeof path) {
        snprintf(error, sizeof error, "fmus shim: the path of its folder is too long: %s", info.dli_fname);
        return;
    }
    memcpy(path, info.dli_fname, n);
    strcpy(path + n, FMUS_REAL_LIBRARY);
    if (!(library = dlopen(path, RTLD_NOW | RTLD_LOCAL))) {
        snprintf(error, sizeof error, "fmus shim: %s", dlerror());
        return;
    }
    if ((missing = resolve_real(library)) != NULL) {
        snprintf(error, sizeof error, "fmus shim: %s has no function %s", path, missing);
        return;
    }
    finalize_real = (void (*)(void))dlsym(library, "finalizePythonInterpreter");
    if (finalize_real)
        atexit(release_python_state);
    ready = 1;
}

static void load_real(void)
{
    load();
    if (!ready)     /* also on stderr: some hosts show FMU messages only when debugging */
        fprintf(stderr, "%s\n", error);
}

int real_ready(void)
{
    pthread_once(&load_once, load_real);
    return ready;
}

const char *real_error(void)
{
    return error;
}

__attribute__((destructor)) static void unload_real(void)
{
    if (library)
        dlclose(library);
}
