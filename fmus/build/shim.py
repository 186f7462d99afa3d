"""The FMU's native entry point: error statuses from Python, and Python for hosts without it.

pythonfmu 0.7.0's export library (C++) has two shortcomings that this small library, compiled
into each FMU as ``binaries/linux64/<modelIdentifier>.so``, makes up for. It exports the 34 FMI
2.0 co-simulation functions and forwards each call to pythonfmu's library, shipped beside it as
``libpythonfmu-export.so``.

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

The library is compiled when an FMU is built, with the system C compiler (``$CC``, ``cc`` or
``gcc``), from ``shim.c`` beside this module (package data); :func:`compile_shim` returns None
where there is no compiler, and the builder then ships pythonfmu's library unchanged (the
adapter falls back, see :mod:`fmus.runtime.slave`). Without a shared libpython or Python's
headers the shim is compiled without the second part (the FMU then needs a Python host, as
plain pythonfmu). Linux only: pythonfmu's Windows DLL is shipped without a shim.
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

__all__ = ["SHIM_SOURCE", "REAL_LIBRARY_NAME", "PythonBinding", "python_binding", "compile_shim"]

logger = logging.getLogger(__name__)

#: The C source of the shim (package data).
SHIM_SOURCE = Path(__file__).with_name("shim.c")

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
def compile_shim(binding: PythonBinding | None | Literal["auto"] = "auto") -> bytes | None:
    """The shim compiled for this machine, or None if it is unsupported or there is no compiler.

    Parameters
    ----------
    binding
        The Python the shim starts in a host without one: ``"auto"`` (default) the running
        interpreter (:func:`python_binding`; None if it cannot be bound), None: none (the
        FMU then needs a Python host, like plain pythonfmu).

    Notes
    -----
    The result is cached for the process (the three FMUs of one build share it). The
    compiler runs in a temporary folder on a relative file name, without debug information,
    so the bytes depend only on the source, the binding and the compiler: two builds with
    one interpreter on one machine give the same library.

    Raises
    ------
    RuntimeError
        If the compiler exists but fails (its messages are in the exception).
    """
    if not native_supported() or compiler() is None:
        return None
    if binding == "auto":
        binding = python_binding()
    defines = [f"-DFMUS_REAL_LIBRARY={_c_string(REAL_LIBRARY_NAME)}"]
    if binding is not None:
        defines += [*(f"-I{folder}" for folder in binding.include),
                    f"-DFMUS_LIBPYTHON={_c_string(binding.libpython)}",
                    f"-DFMUS_PYEXE={_c_string(binding.executable)}"]
    return compile_library(SHIM_SOURCE, defines=defines, libraries=("-ldl", "-lpthread"),
                           what="the status shim")
