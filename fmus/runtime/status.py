"""The bridge from a Python slave to the status its FMI call returns.

pythonfmu 0.7.0 maps a Python exception in any FMI call to fmi2Fatal and has no other way for
the Python side to return a status (setters always return fmi2OK). The FMU's native entry point
built by :mod:`fmus.build.shim` exports ``fmus_report_status(status)``: called during an FMI
call, it makes that call return the worse of the two statuses. This module finds that function
for an instance, through the FMU's own binary (already loaded by the host, so ``dlopen``
returns the same handle).
"""
from __future__ import annotations

import ctypes
import os
from typing import Callable

from pythonfmu.osutil import get_lib_extension, get_platform

__all__ = ["REPORT_SYMBOL", "status_reporter"]

#: The function the shim exports.
REPORT_SYMBOL = "fmus_report_status"

_reporters: dict[str, Callable[[int], None] | None] = {}


def status_reporter(resources: str | None, model_identifier: str) -> Callable[[int], None] | None:
    """The shim's report function for the FMU whose resources folder is ``resources``, or None
    (no resources folder, or pythonfmu's own binary without the shim: then only doStep can
    fail visibly, see :mod:`fmus.runtime.slave`)."""
    if not resources:
        return None
    library = os.path.join(os.path.dirname(os.path.normpath(resources)), "binaries",
                           get_platform(), f"{model_identifier}.{get_lib_extension()}")
    if library not in _reporters:
        function = None
        if os.path.isfile(library):
            try:
                function = getattr(ctypes.CDLL(library), REPORT_SYMBOL)
                function.argtypes = (ctypes.c_int,)
                function.restype = None
            except (OSError, AttributeError):
                function = None
        _reporters[library] = function
    return _reporters[library]
