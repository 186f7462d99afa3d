"""The bridge from a Python slave to its FMU's native entry point (the shim, fmus/c/shim/).

Three things pass through it:

- the status an FMI call returns. pythonfmu 0.7.0 maps a Python exception in any FMI call to
  fmi2Fatal and has no other way for the Python side to return a status (setters always return
  fmi2OK). The shim exports ``fmus_report_status(status)`` (report.c): called during an FMI
  call, on its thread, it makes that call return the worse of the two statuses;
- the instance's values (:class:`~fmus.runtime.store.ValueStore`): ``fmus_attach`` hands their
  addresses to the shim (values.c: to the instance being created on the calling thread), which
  then serves the getters and the free inputs' setters itself, and ``fmus_attach_native`` the
  clock and the native model the shim may evaluate and step itself (native.c);
- FMI 3.0 only: the start and stop time of fmi3EnterInitializationMode, which pythonfmu3 does
  not pass to Python; the FMI 3.0 shim (fmus/c/shim/fmi3_shim.c) answers ``fmus_experiment`` with
  them during that call.

The shim is found through the FMU's own binary (already loaded by the host, so ``dlopen``
returns the same handle): ``binaries/linux64/`` in an FMI 2.0 FMU, ``binaries/x86_64-linux/``
in an FMI 3.0 one. Without it (no resources folder, pythonfmu's own binary) both are
absent and the slave does everything in Python.
"""
from __future__ import annotations

import ctypes
import os
import platform
from typing import Callable

from pythonfmu.osutil import get_lib_extension, get_platform

from .store import ValueStore

__all__ = ["REPORT_SYMBOL", "ATTACH_SYMBOL", "ATTACH_NATIVE_SYMBOL", "EXPERIMENT_SYMBOL", "status_reporter",
           "attach_store", "experiment_reader"]

#: The functions the shim exports.
REPORT_SYMBOL = "fmus_report_status"
ATTACH_SYMBOL = "fmus_attach"
ATTACH_NATIVE_SYMBOL = "fmus_attach_native"
EXPERIMENT_SYMBOL = "fmus_experiment"
#: The binaries/ folders an FMU's shim may be in: FMI 2.0's platform name, then FMI 3.0's.
_PLATFORMS = (get_platform(), f"{platform.machine().lower().replace('amd64', 'x86_64')}-linux")

#: The shim by (resources folder, model identifier): found once for the instances of an FMU (pythonfmu
#: makes a new one at every reset).
_shims: dict[tuple[str, str], ctypes.CDLL | None] = {}


def _shim(resources: str | None, model_identifier: str) -> ctypes.CDLL | None:
    """The FMU's shim for the FMU whose resources folder is ``resources``, or None."""
    if not resources:
        return None
    key = (resources, model_identifier)
    if key not in _shims:
        root = os.path.dirname(os.path.normpath(resources))
        libraries = [os.path.join(root, "binaries", folder, f"{model_identifier}.{get_lib_extension()}")
                     for folder in _PLATFORMS]
        library = next((path for path in libraries if os.path.isfile(path)), None)
        shim = None
        if library is not None:
            try:
                shim = ctypes.CDLL(library)
                getattr(shim, REPORT_SYMBOL)
            except (OSError, AttributeError):
                shim = None
        _shims[key] = shim
    return _shims[key]


def status_reporter(resources: str | None, model_identifier: str) -> Callable[[int], None] | None:
    """The shim's report function, or None (then only doStep can fail visibly, see
    :mod:`fmus.runtime.slave`)."""
    shim = _shim(resources, model_identifier)
    if shim is None:
        return None
    function = getattr(shim, REPORT_SYMBOL)
    function.argtypes = (ctypes.c_int,)
    function.restype = None
    return function


def attach_store(resources: str | None, model_identifier: str, store: ValueStore) -> bool:
    """Hand ``store`` to the shim of the instance being created; True if the shim took it (it
    does during its fmi2Instantiate or fmi2Reset only, and a shim of an older build not at all)."""
    shim = _shim(resources, model_identifier)
    attach = getattr(shim, ATTACH_SYMBOL, None) if shim is not None else None
    if attach is None:
        return False
    attach.restype = ctypes.c_int
    if not attach(store.reals, store.ints, store.kinds, store.control, ctypes.c_size_t(len(store))):
        return False
    attach_native = getattr(shim, ATTACH_NATIVE_SYMBOL, None)
    if attach_native is not None:
        attach_native.restype = ctypes.c_int
        attach_native(store.clock, ctypes.byref(store.native))
    return True


def experiment_reader(resources: str | None, model_identifier: str) -> Callable[[], tuple | None] | None:
    """A function that returns ``(start_time, stop_time or None)`` of the fmi3EnterInitializationMode
    call in progress (None outside one), or None if the FMU's shim has no such function (FMI 2.0)."""
    shim = _shim(resources, model_identifier)
    experiment = getattr(shim, EXPERIMENT_SYMBOL, None) if shim is not None else None
    if experiment is None:
        return None
    experiment.restype = ctypes.c_int

    def read() -> tuple | None:
        tolerance_defined, stop_defined = ctypes.c_int(), ctypes.c_int()
        tolerance, start, stop = ctypes.c_double(), ctypes.c_double(), ctypes.c_double()
        if not experiment(ctypes.byref(tolerance_defined), ctypes.byref(tolerance), ctypes.byref(start),
                          ctypes.byref(stop_defined), ctypes.byref(stop)):
            return None
        return start.value, (stop.value if stop_defined.value else None)

    return read
