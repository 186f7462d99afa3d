"""A small native library that lets a pythonfmu slave return fmi2Error, fmi2Discard, fmi2Warning.

Why: pythonfmu 0.7.0's export library (C++) maps a Python exception in any FMI call to
fmi2Fatal (and drops its reference to the Python instance), and it has no other way for the
Python side to return a status: setReal and friends always return fmi2OK, doStep returns
fmi2OK or, when ``do_step`` returns False, fmi2Discard. FMI 2.0 wants fmi2Error for a bad
input, and fmi2Fatal means "all instances are corrupted": neither is acceptable.

How: this library is the FMU's binary (``binaries/linux64/<modelIdentifier>.so``). It exports
the 34 FMI 2.0 co-simulation functions and forwards each call to pythonfmu's library, shipped
beside it as ``libpythonfmu-export.so``. During the call the Python slave may call
``fmus_report_status(status)`` (through ctypes, see :mod:`fmus.adapter`); the forwarder then
returns the worse of the two statuses. The reported status lives in a thread-local variable:
pythonfmu runs the Python code on the calling thread, so the report and the call meet.

The library is compiled when an FMU is built, with the system C compiler (``$CC``, ``cc`` or
``gcc``) from the source below; :func:`compile_shim` returns None where there is no compiler, and
the builder then ships pythonfmu's library unchanged (the adapter falls back, see
:mod:`fmus.adapter`). Linux only: pythonfmu's Windows DLL is shipped without a shim.
"""
from __future__ import annotations

import functools
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

__all__ = ["SHIM_SOURCE", "REAL_LIBRARY_NAME", "compile_shim", "shim_supported"]

#: File name of pythonfmu's export library inside binaries/<platform>/ when the shim is used.
REAL_LIBRARY_NAME = "libpythonfmu-export.so"

SHIM_SOURCE = r"""
/* fmus status shim: forwards the FMI 2.0 co-simulation API to pythonfmu's export library and
 * returns the worst status that the Python slave reported during the call.
 * Generated into each FMU by fmus/builder.py (source: fmus/status_shim.py). */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <stddef.h>
#include <stdio.h>
#include <string.h>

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
static char load_error[1024];

EXPORT void fmus_report_status(int status)
{
    if (status > reported)
        reported = status;
}

__attribute__((constructor)) static void load_real(void)
{
    Dl_info info;
    char path[4096];
    const char *slash;
    size_t n;
    if (!dladdr((void *)&fmus_report_status, &info) || !info.dli_fname) {
        snprintf(load_error, sizeof load_error, "fmus shim: cannot locate its own file");
        return;
    }
    slash = strrchr(info.dli_fname, '/');
    n = slash ? (size_t)(slash - info.dli_fname) + 1 : 0;
    if (n + sizeof "REAL_LIBRARY_NAME" >= sizeof path) {
        snprintf(load_error, sizeof load_error, "fmus shim: path too long");
        return;
    }
    memcpy(path, info.dli_fname, n);
    strcpy(path + n, "REAL_LIBRARY_NAME");
    real = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!real)
        snprintf(load_error, sizeof load_error, "fmus shim: %s", dlerror());
}

__attribute__((destructor)) static void unload_real(void)
{
    if (real)
        dlclose(real);
}

static void *resolve(const char *name)
{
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
        if (functions && functions->logger)
            functions->logger(functions->componentEnvironment, instanceName, fmi2Fatal,
                              "logStatusFatal", "%s", load_error[0] ? load_error
                              : "fmus shim: fmi2Instantiate not found");
        return NULL;
    }
    return f(instanceName, fmuType, fmuGUID, fmuResourceLocation, functions, visible, loggingOn);
}

EXPORT void fmi2FreeInstance(fmi2Component c)
{
    static void (*f)(fmi2Component);
    if (!f)
        f = (void (*)(fmi2Component))resolve("fmi2FreeInstance");
    if (f)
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
""".replace('"REAL_LIBRARY_NAME"', f'"{REAL_LIBRARY_NAME}"')


def shim_supported() -> bool:
    """True on the platforms the shim is written for (Linux, 64 bit)."""
    return sys.platform.startswith("linux") and sys.maxsize > 2 ** 32


def _compiler() -> str | None:
    return os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc")


@functools.lru_cache(maxsize=None)
def compile_shim() -> bytes | None:
    """The shim compiled for this machine, or None if it is unsupported or there is no compiler.

    The result is cached for the process (the three FMUs of one build share it). The
    compiler runs in a temporary folder on a relative file name, so the bytes depend only on
    the source and the compiler: two builds on one machine give the same library.

    Raises
    ------
    RuntimeError
        If the compiler exists but fails (its messages are in the exception).
    """
    compiler = _compiler()
    if not shim_supported() or compiler is None:
        return None
    with tempfile.TemporaryDirectory(prefix="fmus_shim_") as folder:
        source = Path(folder, "fmus_status_shim.c")
        source.write_text(SHIM_SOURCE, encoding="utf-8")
        command = [*compiler.split(), "-shared", "-fPIC", "-O2", "-fvisibility=hidden", "-Wall",
                   "-o", "fmus_status_shim.so", source.name, "-ldl"]
        try:
            subprocess.run(command, cwd=folder, check=True, capture_output=True, text=True, timeout=120)
        except FileNotFoundError:
            return None  # $CC names no program
        except subprocess.CalledProcessError as e:
            raise RuntimeError(f"compiling the status shim failed ({' '.join(command)}):\n"
                               f"{e.stderr}") from None
        return Path(folder, "fmus_status_shim.so").read_bytes()
