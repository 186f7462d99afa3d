"""The pythonfmu FMUs' native entry point (the shim): statuses from Python, the values served
without Python, the models stepped in C, and a Python for hosts without one.

pythonfmu 0.7.0's export library (C++) and pythonfmu3 0.3.4's have shortcomings that this small
library, compiled into each FMU as ``binaries/linux64/<modelIdentifier>.so`` (FMI 3.0:
``binaries/x86_64-linux/``), makes up for. It exports the FMI functions and forwards each call to
pythonfmu's library, shipped beside it as ``libpythonfmu-export.so``. Its C is in fmus/c/shim/,
one concept a compilation unit (package data of ``fmus``):

``fmi2_shim.c``, ``fmi3_shim.c`` (+ ``fmi3_refused.c``, ``fmi3_values.c``)
    the FMI functions of each version, compiled against the standard's headers
    (:func:`fmus.packaging.native.fmi_headers`);
``report.c``
    the statuses. pythonfmu maps a Python exception in any FMI call to fmi2Fatal, setters always
    return fmi2OK; so during a call the Python slave may call ``fmus_report_status(status)``
    (through ctypes, :mod:`fmus.runtime.status`), and the call returns the worse of the two. The
    report is thread-local: pythonfmu runs Python on the calling thread;
``values.c``, ``native.c``
    the slave's values (:class:`fmus.runtime.store.ValueStore`), attached while it is created
    (``fmus_attach``, on the instantiating thread: several threads instantiate side by side): the
    getters and the free inputs' setters are answered from them, and an offered C model is
    evaluated and stepped without entering Python (its value references checked against the
    attached values before each use);
``python.c``
    a Python for a host that runs none (the ecos command line, FMI tools in C, C++, Java):
    pythonfmu's library is not linked against libpython. On the first instantiation, once per
    process and only if no interpreter runs yet, the shim loads a shared libpython with
    ``RTLD_GLOBAL`` (extension modules need its symbols) and starts it with a ``PyConfig`` whose
    ``executable`` is that of an environment, so ``sys.prefix`` and the site-packages are that
    environment's (a plainly embedded interpreter guesses its prefix from the first ``python3`` on
    the ``PATH``); no signal handlers, no argv; then releases the GIL. The interpreter is the
    build's (:class:`PythonBinding`, compiled in), or the one the environment variable
    ``FMUS_PYTHON`` names at load time (its libpython found from its layout, or named by
    ``FMUS_LIBPYTHON``): see docs/other-tools.md. Every failure to start it is a message, on
    stderr and to the host's logger. In a Python host (fmpy, ecospy, the project's master) the
    host's interpreter is used;
``real.c``
    the real library, loaded once (a ``pthread_once``, on the first instantiation) with every
    function the shim forwards to resolved then; and the fix of its abort at exit (pythonfmu resets
    its static Python state from an ELF destructor after the C++ static destructor freed it: the
    shim resets it first, from an exit handler);
``wrappers.c``, ``states.c``, ``log.c``, ``uri.c``
    the host gets handles of the instances and FMU states (fmus/c/common/registry.h, shared with
    the standalone runtime, as are the platform layer and the statuses), checked on every call: a
    NULL, freed or foreign handle, a wrong token, a bad resource URI or an unsupported capability gets an error
    and a message instead of a crash (docs/reliability.md). The token and the capabilities are those
    of the FMU's modelDescription.xml, compiled in (:class:`Declared`): nothing is read from the
    unzipped FMU but its resources.

FMI 3.0 (``fmi3_shim.c``, around pythonfmu3 0.3.4) makes up for more: ``fmi3DoStep`` leaves
``*eventHandlingNeeded`` and ``*earlyReturn`` (and ``*terminateSimulation`` unless the Python
result has that attribute) uninitialised: the shim sets them false first (and
``*lastSuccessfulTime``: t + h after a successful step, else t); ``fmi3EnterInitializationMode``
drops its tolerance, start and stop time: during that call the slave asks ``fmus_experiment`` for
them; its logger is called unchecked (a NULL ``logMessage`` would crash): it gets the shim's; the
types other than Float64, Int32, Int64, UInt64, Boolean and String, clocks, variable dependencies,
adjoint derivatives and scheduled execution throw a C++ exception through its C interface (the host
aborts): the shim answers them (fmi3Error and a message), and those of model exchange too.

The library is compiled when an FMU is built, with the system C compiler (``$CC``, ``cc`` or
``gcc``, :func:`fmus.packaging.native.compile_library`): :func:`compile_shim` returns None where
there is no compiler, and the builder then ships pythonfmu's library unchanged (the adapter falls
back, see :mod:`fmus.runtime.slave`; an FMI 3.0 build needs the shim). Without a shared libpython
or Python's headers the shim is compiled without a Python to start (the FMU then needs a Python
host, and says so in any other). Linux only: pythonfmu's Windows DLL is shipped without a shim.
"""
from __future__ import annotations

import functools
import logging
import os
import sys
import sysconfig
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

from .native import compile_library, compiler, fmi_headers, native_supported

__all__ = ["SHIM_FOLDER", "COMMON_FOLDER", "COMMON_FILES", "CORE_UNITS", "VERSION_UNITS", "REAL_LIBRARY_NAME", "PYTHON_VARIABLE",
           "LIBPYTHON_VARIABLE", "Declared", "PythonBinding", "canonical_python", "python_binding",
           "shim_sources", "compile_shim"]

logger = logging.getLogger(__name__)

#: The folder of the shims' C (package data of ``fmus``: fmus/c/shim/).
SHIM_FOLDER = Path(__file__).resolve().parents[1] / "c" / "shim"
#: The C both FMU runtimes share (fmus/c/common/): the platform layer, the registry of handles, the
#: statuses, the FMI 3.0 functions both refuse.
COMMON_FOLDER = SHIM_FOLDER.parent / "common"
#: What the shim takes of it: {unit or header: whether it is a compilation unit}.
COMMON_FILES = {"platform.h": False, "registry.h": False, "registry.c": True, "status.h": False,
                "fmi3_unsupported.h": False}
#: The compilation units both versions are made of.
CORE_UNITS = ("log.c", "native.c", "python.c", "real.c", "report.c", "states.c", "uri.c", "values.c",
              "wrappers.c")
#: The FMI version -> its own units (the FMI functions).
VERSION_UNITS = {2: ("fmi2_shim.c",), 3: ("fmi3_shim.c", "fmi3_refused.c", "fmi3_values.c")}
#: The standard's headers each version's units include (from :func:`~fmus.packaging.native.fmi_headers`).
_FMI_HEADERS = ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h", "fmi3Functions.h",
                "fmi3FunctionTypes.h", "fmi3PlatformTypes.h")

#: File name of pythonfmu's export library inside binaries/<platform>/ when the shim is used.
REAL_LIBRARY_NAME = "libpythonfmu-export.so"
#: The environment variables the shim reads at load time (python.c): the Python to start instead
#: of the build's, and its shared libpython (optional: found from the interpreter's layout).
PYTHON_VARIABLE = "FMUS_PYTHON"
LIBPYTHON_VARIABLE = "FMUS_LIBPYTHON"


@dataclass(frozen=True)
class Declared:
    """What an FMU's modelDescription.xml declares that its shim checks, compiled into it.

    Attributes
    ----------
    fmi : int
        The FMI version, 2 or 3.
    token : str
        The ``guid`` (FMI 2.0) or ``instantiationToken`` (FMI 3.0) instantiation checks.
    can_get_and_set_state, can_serialize_state : bool
        ``canGetAndSetFMUstate`` and ``canSerializeFMUstate`` of ``<CoSimulation>`` (FMI 3.0:
        ``...FMUState``): the FMU state functions are refused without them.
    has_event_mode : bool
        FMI 3.0's ``hasEventMode``: ``eventModeUsed`` is refused without it.
    has_structural_parameters : bool
        FMI 3.0: a variable has causality ``structuralParameter`` (configuration mode is refused
        otherwise).
    """

    fmi: int
    token: str
    can_get_and_set_state: bool
    can_serialize_state: bool
    has_event_mode: bool = False
    has_structural_parameters: bool = False

    @classmethod
    def of(cls, model_description: bytes | str) -> Declared:
        """What the modelDescription.xml ``model_description`` (its text) declares.

        Raises
        ------
        ValueError
            If it is no FMI 2.0 or 3.0 co-simulation description with a token.
        """
        root = ET.fromstring(model_description)
        version = root.get("fmiVersion", "")
        fmi = 3 if version.startswith("3.") else 2 if version == "2.0" else None
        cosimulation = root.find("CoSimulation")
        token = root.get("guid" if fmi == 2 else "instantiationToken")
        if fmi is None or cosimulation is None or not token:
            raise ValueError(f"not an FMI 2.0 or 3.0 co-simulation modelDescription with a token "
                             f"(fmiVersion={version!r}, CoSimulation {'missing' if cosimulation is None else 'found'}, "
                             f"token {token!r})")
        state = "FMUstate" if fmi == 2 else "FMUState"

        def flag(name: str) -> bool:
            return cosimulation.get(name) == "true"

        variables = root.find("ModelVariables")
        structural = fmi == 3 and variables is not None and any(
            v.get("causality") == "structuralParameter" for v in variables)
        return cls(fmi, token, flag(f"canGetAndSet{state}"), flag(f"canSerialize{state}"),
                   fmi == 3 and flag("hasEventMode"), structural)

    def defines(self) -> tuple[str, ...]:
        """The -D definitions of the version's unit (fmi2_shim.c, fmi3_shim.c)."""
        defines = [f"-DFMUS_TOKEN={_c_string(self.token)}",
                   f"-DFMUS_CAN_GET_AND_SET_STATE={int(self.can_get_and_set_state)}",
                   f"-DFMUS_CAN_SERIALIZE_STATE={int(self.can_serialize_state)}"]
        if self.fmi == 3:
            defines += [f"-DFMUS_HAS_EVENT_MODE={int(self.has_event_mode)}",
                        f"-DFMUS_HAS_STRUCTURAL_PARAMETERS={int(self.has_structural_parameters)}"]
        return tuple(defines)


@dataclass(frozen=True)
class PythonBinding:
    """The Python environment a shim starts in a host that runs no Python (unless ``FMUS_PYTHON``
    names another at load time).

    Attributes
    ----------
    libpython : str
        Absolute path of the shared libpython (``LIBDIR/INSTSONAME``), e.g.
        ``/root/.pyenv/versions/3.11.7/lib/libpython3.11.so.1.0``; its file name is also the one
        the shim looks for beside an ``FMUS_PYTHON``.
    executable : str
        Absolute path of the interpreter whose environment the FMU uses (:func:`canonical_python`:
        not resolved, so a virtual environment's ``bin/python3.X`` keeps its ``pyvenv.cfg`` and
        site-packages).
    include : tuple of str
        Python's header folders (for ``PyConfig``'s layout; nothing is linked).
    multiarch : str
        The platform's multiarch folder name (``x86_64-linux-gnu``), where Debian's Pythons keep
        their libpython (``<prefix>/lib/<multiarch>/``); empty if the Python has none.
    """

    libpython: str
    executable: str
    include: tuple[str, ...]
    multiarch: str = ""


def canonical_python() -> str:
    """The running interpreter, named the same however it was started: the first of
    ``sys.prefix/bin/python3.X``, ``python3``, ``python`` that exists, else ``sys.executable``.

    ``python -m ...`` runs ``.venv/bin/python``, a console script ``.venv/bin/python3``: the same
    environment, which so gives the same FMUs. Not resolved into the base interpreter: a virtual
    environment's interpreter keeps its ``pyvenv.cfg``.
    """
    folder = Path(sys.prefix, "bin")
    for name in (f"python{sys.version_info[0]}.{sys.version_info[1]}", f"python{sys.version_info[0]}", "python"):
        candidate = folder / name
        if os.path.isfile(candidate) and os.access(candidate, os.X_OK):
            return str(candidate)
    return sys.executable


def python_binding() -> PythonBinding | None:
    """The binding to the running interpreter, or None (with the reason logged) if it cannot be.

    It needs a Python built with ``--enable-shared`` (a libpython ``.so`` to load), its
    headers (``Python.h``) and an absolute interpreter path.
    """
    libdir, soname = sysconfig.get_config_var("LIBDIR"), sysconfig.get_config_var("INSTSONAME")
    paths = sysconfig.get_paths()
    include = tuple(dict.fromkeys(p for p in (paths.get("include"), paths.get("platinclude")) if p))
    executable = canonical_python()
    why = None
    if not sysconfig.get_config_var("Py_ENABLE_SHARED") or not libdir or not soname:
        why = "this Python was built without --enable-shared (no libpython .so)"
    elif not Path(libdir, soname).is_file():
        why = f"{Path(libdir, soname)} does not exist"
    elif not any(Path(folder, "Python.h").is_file() for folder in include):
        why = f"Python's headers (Python.h) are not installed in {', '.join(include) or '?'}"
    elif not executable or not os.path.isabs(executable):
        why = f"the interpreter's path is not absolute ({executable!r})"
    if why is not None:
        logger.warning("the FMUs will need a Python host (they cannot start Python themselves): %s", why)
        return None
    return PythonBinding(str(Path(libdir, soname)), executable, include,
                         sysconfig.get_config_var("MULTIARCH") or "")


def _c_string(text: str) -> str:
    """``text`` as a C string literal (for a -D definition)."""
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


def shim_sources(fmi: int) -> dict[str, Path]:
    """The source tree of the FMI ``fmi`` shim: {relative path: file}, the shim's C under
    ``shim/``, what it shares with the standalone runtime under ``common/``, the FMI standard's
    headers under ``fmi/``."""
    if fmi not in VERSION_UNITS:
        raise ValueError(f"fmi={fmi!r}: the shim exists for FMI 2 and 3 only")
    files = {f"shim/{path.name}": path for path in sorted(SHIM_FOLDER.glob("*.h"))}
    files.update({f"shim/{name}": SHIM_FOLDER / name for name in (*VERSION_UNITS[fmi], *CORE_UNITS)})
    files.update({f"common/{name}": COMMON_FOLDER / name for name in COMMON_FILES})
    headers = fmi_headers()
    files.update({f"fmi/{name}": headers / name for name in _FMI_HEADERS})
    return files


def compile_shim(declared: Declared, binding: PythonBinding | None | Literal["auto"] = "auto",
                 warnings: tuple[str, ...] = ("-Wextra",)) -> bytes | None:
    """The shim of the FMU whose modelDescription declares ``declared``, compiled for this
    machine; None if it is unsupported or there is no compiler.

    Parameters
    ----------
    declared
        The token and the capabilities its modelDescription.xml declares (:meth:`Declared.of`),
        compiled in; also the FMI version (``fmi2_shim.c`` around pythonfmu's library, or
        ``fmi3_shim.c`` around pythonfmu3's; the real library's file name is
        :data:`REAL_LIBRARY_NAME` in both).
    binding
        The Python the shim starts in a host without one: ``"auto"`` (default) the running
        interpreter (:func:`python_binding`; None if it cannot be bound), None: none (the
        FMU then needs a Python host, like plain pythonfmu).
    warnings
        Warning flags beyond ``-Wall`` (a test adds ``-Werror``).

    Notes
    -----
    The result is cached for the process, per arguments. The compiler runs in a temporary folder
    on relative file names, without debug information, so the bytes depend only on the sources,
    the declarations, the binding and the compiler: two builds with one environment on one
    machine give the same library.

    Raises
    ------
    RuntimeError
        If the compiler exists but fails (its messages are in the exception).
    """
    if declared.fmi not in VERSION_UNITS:
        raise ValueError(f"fmi={declared.fmi!r}: the shim exists for FMI 2 and 3 only")
    if not native_supported() or compiler() is None:
        return None
    return _compiled(declared, python_binding() if binding == "auto" else binding, tuple(warnings))


@functools.lru_cache(maxsize=None)
def _compiled(declared: Declared, binding: PythonBinding | None, warnings: tuple[str, ...]) -> bytes | None:
    fmi = declared.fmi
    # -flto: the units' small functions (the handle check, the fast getters) inlined across units,
    # as they were in the one unit of before (a getter served by the shim: 11 ns without, 8 with)
    defines = ["-flto", *warnings, f"-DFMUS_REAL_LIBRARY={_c_string(REAL_LIBRARY_NAME)}", *declared.defines()]
    if binding is not None:
        defines += [*(f"-I{folder}" for folder in binding.include),
                    f"-DFMUS_BUILD_LIBPYTHON={_c_string(binding.libpython)}",
                    f"-DFMUS_BUILD_PYTHON={_c_string(binding.executable)}"]
        if binding.multiarch:
            defines.append(f"-DFMUS_MULTIARCH={_c_string(binding.multiarch)}")
    units = [*(f"shim/{unit}" for unit in (*VERSION_UNITS[fmi], *CORE_UNITS)),
             *(f"common/{name}" for name, unit in COMMON_FILES.items() if unit)]
    return compile_library(shim_sources(fmi), units, include=("shim", "common", "fmi"), defines=defines, libraries=("-ldl", "-lpthread"),
                           what=f"the FMI {fmi}.0 shim")


compile_shim.cache_clear = _compiled.cache_clear   # type: ignore[attr-defined]  (as lru_cache's)
