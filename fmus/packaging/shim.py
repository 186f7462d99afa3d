"""The FMU's native entry point: error statuses from Python, and Python for hosts without it.

pythonfmu 0.7.0's export library (C++) has two shortcomings that this small library, compiled
into each FMU as ``binaries/linux64/<modelIdentifier>.so``, makes up for. It exports the 34 FMI
2.0 co-simulation functions and forwards each call to pythonfmu's library, shipped beside it as
``libpythonfmu-export.so``. An FMI 3.0 FMU gets its own shim (``fmi3_shim.c``, see below) in
``binaries/x86_64-linux/``, around pythonfmu3's library under the same file name.

Error statuses
    pythonfmu maps a Python exception in any FMI call to fmi2Fatal (and drops its reference to
    the Python instance), and it has no other way for the Python side to return a status:
    setReal and friends always return fmi2OK, doStep returns fmi2OK or, when ``do_step``
    returns False, fmi2Discard. FMI 2.0 wants fmi2Error for a bad input, and fmi2Fatal means
    "all instances are corrupted": neither is acceptable. So during a call the Python slave may
    call ``fmus_report_status(status)`` (through ctypes, see :mod:`fmus.runtime.status`); the
    forwarder then returns the worse of the two statuses. The reported status lives in a
    thread-local variable: pythonfmu runs the Python code on the calling thread, so the report
    and the call meet.

Hosts without Python (the ecos command line, FMI tools written in C, C++, Java...)
    pythonfmu's library is not linked against libpython: it expects the host to be a Python
    process. Loaded anywhere else, it fails (``undefined symbol: _Py_NoneStruct``) and some
    hosts then crash. Linking it to libpython would not do either: C extension modules (math,
    numpy) need libpython's symbols in the *global* scope, and an embedded interpreter
    started with plain ``Py_Initialize()`` guesses its prefix from the first ``python3`` on the
    ``PATH`` (Debian's, a pyenv shim...), not the environment the FMU was built in. Hence, on
    the first FMI call (once per process) and only if no Python interpreter is running yet:

    1. ``dlopen`` the build interpreter's shared libpython (its absolute path is compiled in)
       with ``RTLD_GLOBAL``;
    2. initialise it with a ``PyConfig`` whose ``executable`` is the build's
       ``sys.executable`` (compiled in, not resolved: a virtual environment's ``pyvenv.cfg``
       is found next to it), so ``sys.prefix``, the standard library and the site-packages
       are those of the build environment, as when that python runs; no signal handlers are
       installed (the host's SIGINT stays the host's), no argv is parsed;
    3. release the GIL (pythonfmu takes it with ``PyGILState_Ensure`` on every call);

    then load pythonfmu's library. In a Python host (fmpy, ecospy, the project's master) none
    of this happens: the host's interpreter is used, as with pythonfmu alone. The interpreter
    started here lives until the process exits (no ``Py_Finalize``). The price: an FMU is bound
    to the Python environment it was built in (see :class:`PythonBinding`, and
    docs/other-tools.md for what a foreign host needs).

Exit of the process, careless hosts
    pythonfmu's library resets its static Python state from an ELF destructor after the C++
    static destructor freed it (a write into freed memory at exit): the shim resets it first,
    from an exit handler. The host gets wrappers of the instances and FMU states, checked on
    every call: a NULL, freed or foreign handle, a wrong GUID, a bad resource URI or an
    unsupported capability gets an error and a message instead of a crash (docs/reliability.md).

FMI 3.0 (``fmi3_shim.c``, around pythonfmu3 0.3.4)
    Read in pythonfmu3's source, its library has the same shortcomings (a Python exception is
    fmi3Fatal, getters and setters otherwise always return fmi3OK; the exit-time reset; no check
    of the instance: NULL crashes; no check of the instantiationToken) and more, all made up for
    here: ``fmi3DoStep`` leaves ``*eventHandlingNeeded`` and ``*earlyReturn`` (and
    ``*terminateSimulation`` unless the Python result has that attribute) uninitialised: the shim
    sets them false first (and ``*lastSuccessfulTime``: t + h after a successful step, else t);
    ``fmi3EnterInitializationMode`` drops its tolerance, start and stop time (the Python slave is
    never told): during that call the slave asks ``fmus_experiment`` for them; its logger is
    called unchecked (a NULL ``logMessage`` would crash): it gets the shim's; the types other
    than Float64, Int32, Int64, UInt64, Boolean and String, clocks, variable dependencies,
    adjoint derivatives and scheduled execution throw a C++ exception through its C interface
    (the host aborts): the shim answers them (fmi3Error and a message), and those of model
    exchange too (the FMUs are co-simulation only). The fast path serves Float64, Int32 and
    Boolean scalars (fmi3Boolean is a one-byte bool, converted from and to the store's ints).

The library is compiled when an FMU is built, with the system C compiler (``$CC``, ``cc`` or
``gcc``), from ``fmi2_shim.c`` or ``fmi3_shim.c`` in fmus/c/shim/, both including ``shim_core.h`` (what
they share: starting Python, loading the real library and the exit fix, the reported status,
the attached values, the wrappers, the reading of resource URIs and modelDescription.xml; all
three are package data); :func:`compile_shim` returns None where there is no compiler, and the
builder then ships pythonfmu's library unchanged (the adapter falls back, see
:mod:`fmus.runtime.slave`; an FMI 3.0 build needs the shim). Without a shared libpython or
Python's headers the shim is compiled without the second part (the FMU then needs a Python
host, as plain pythonfmu). Linux only: pythonfmu's (and pythonfmu3's) Windows DLL is shipped
without a shim.
"""
from __future__ import annotations

import functools
import logging
import os
import sys
import sysconfig
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

from .native import compile_library, compiler, native_supported

__all__ = ["SHIM_FOLDER", "SHIM_SOURCE", "SHIM3_SOURCE", "SHIM_CORE", "SHIM_SOURCES", "REAL_LIBRARY_NAME", "PythonBinding",
           "python_binding", "compile_shim"]

logger = logging.getLogger(__name__)

#: The folder of the shims' C (package data of ``fmus``: fmus/c/shim/).
SHIM_FOLDER = Path(__file__).resolve().parents[1] / "c" / "shim"
#: The C source of the FMI 2.0 shim.
SHIM_SOURCE = SHIM_FOLDER / "fmi2_shim.c"
#: The C source of the FMI 3.0 shim.
SHIM3_SOURCE = SHIM_FOLDER / "fmi3_shim.c"
#: What both include (found through ``-I``: the compiler runs on a copy of the .c).
SHIM_CORE = SHIM_FOLDER / "shim_core.h"
#: The FMI version -> the C source of its shim.
SHIM_SOURCES = {2: SHIM_SOURCE, 3: SHIM3_SOURCE}

#: File name of pythonfmu's export library inside binaries/<platform>/ when the shim is used.
REAL_LIBRARY_NAME = "libpythonfmu-export.so"


@dataclass(frozen=True)
class PythonBinding:
    """The Python environment a shim starts in a host that runs no Python.

    Attributes
    ----------
    libpython : str
        Absolute path of the shared libpython (``LIBDIR/INSTSONAME``), e.g.
        ``/root/.pyenv/versions/3.11.7/lib/libpython3.11.so.1.0``.
    executable : str
        Absolute path of the interpreter whose environment the FMU uses: the build's
        ``sys.executable``, not resolved, so a virtual environment's ``bin/python`` keeps its
        ``pyvenv.cfg`` and site-packages.
    include : tuple of str
        Python's header folders (for ``PyConfig``'s layout; nothing is linked).
    """

    libpython: str
    executable: str
    include: tuple[str, ...]


def python_binding() -> PythonBinding | None:
    """The binding to the running interpreter, or None (with the reason logged) if it cannot be.

    It needs a Python built with ``--enable-shared`` (a libpython ``.so`` to load), its
    headers (``Python.h``) and an absolute ``sys.executable``.
    """
    libdir, soname = sysconfig.get_config_var("LIBDIR"), sysconfig.get_config_var("INSTSONAME")
    paths = sysconfig.get_paths()
    include = tuple(dict.fromkeys(p for p in (paths.get("include"), paths.get("platinclude")) if p))
    why = None
    if not sysconfig.get_config_var("Py_ENABLE_SHARED") or not libdir or not soname:
        why = "this Python was built without --enable-shared (no libpython .so)"
    elif not Path(libdir, soname).is_file():
        why = f"{Path(libdir, soname)} does not exist"
    elif not any(Path(folder, "Python.h").is_file() for folder in include):
        why = f"Python's headers (Python.h) are not installed in {', '.join(include) or '?'}"
    elif not sys.executable or not os.path.isabs(sys.executable):
        why = f"sys.executable is not an absolute path ({sys.executable!r})"
    if why is not None:
        logger.warning("the FMUs will need a Python host (they cannot start Python themselves): %s", why)
        return None
    return PythonBinding(str(Path(libdir, soname)), sys.executable, include)


def _c_string(text: str) -> str:
    """``text`` as a C string literal (for a -D definition)."""
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


@functools.lru_cache(maxsize=None)
def compile_shim(binding: PythonBinding | None | Literal["auto"] = "auto", fmi: int = 2) -> bytes | None:
    """The shim compiled for this machine, or None if it is unsupported or there is no compiler.

    Parameters
    ----------
    binding
        The Python the shim starts in a host without one: ``"auto"`` (default) the running
        interpreter (:func:`python_binding`; None if it cannot be bound), None: none (the
        FMU then needs a Python host, like plain pythonfmu).
    fmi
        The FMI version: 2 (``fmi2_shim.c``, around pythonfmu's library) or 3 (``fmi3_shim.c``, around
        pythonfmu3's). Both include ``shim_core.h``; the real library's file name is
        :data:`REAL_LIBRARY_NAME` in both.

    Notes
    -----
    The result is cached for the process, per arguments (the three FMUs of one build share
    it). The compiler runs in a temporary folder on a relative file name (``shim_core.h`` is
    found through ``-I``), without debug information, so the bytes depend only on the sources,
    the binding and the compiler: two builds with one interpreter on one machine give the same
    library.

    Raises
    ------
    ValueError
        If ``fmi`` is neither 2 nor 3.
    RuntimeError
        If the compiler exists but fails (its messages are in the exception).
    """
    if fmi not in SHIM_SOURCES:
        raise ValueError(f"fmi={fmi!r}: the shim exists for FMI 2 and 3 only")
    if not native_supported() or compiler() is None:
        return None
    if binding == "auto":
        binding = python_binding()
    defines = [f"-I{SHIM_CORE.parent}", f"-DFMUS_REAL_LIBRARY={_c_string(REAL_LIBRARY_NAME)}"]
    if binding is not None:
        defines += [*(f"-I{folder}" for folder in binding.include),
                    f"-DFMUS_LIBPYTHON={_c_string(binding.libpython)}",
                    f"-DFMUS_PYEXE={_c_string(binding.executable)}"]
    return compile_library(SHIM_SOURCES[fmi], defines=defines, libraries=("-ldl", "-lpthread"),
                           what=f"the FMI {fmi}.0 status shim")
