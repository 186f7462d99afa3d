"""The lag in C (native.c beside this module), stepped through ctypes: the library of the test
adapters' pythonfmu FMUs, the very C their standalone FMUs are made of.

The FMU builder compiles native.c into ``libnative.so`` beside this module (the twin of an
embedded module); :class:`Lag` loads it from there when the first one is made.
"""
from __future__ import annotations

import ctypes
import functools
from pathlib import Path
from typing import Sequence

from . import LagDiverged, LagStateError

__all__ = ["Lag"]

LIBRARY = Path(__file__).with_name("libnative.so")
#: The exception types of the model's explain text ("LagDiverged: ...").
_EXCEPTIONS = {"LagDiverged": LagDiverged, "LagStateError": LagStateError, "ValueError": ValueError}
_VALUES = 4


@functools.lru_cache(maxsize=None)
def _library() -> ctypes.CDLL:
    library = ctypes.CDLL(str(LIBRARY))
    library.lag_size.restype = ctypes.c_size_t
    for name in ("lag_setup", "lag_evaluate", "lag_advance"):
        getattr(library, name).restype = ctypes.c_int
    library.lag_explain.restype = None
    return library


class Lag:
    """One lag's memory (the C struct), set up, evaluated and stepped by the C functions."""

    def __init__(self):
        self.library = _library()
        self.memory = ctypes.create_string_buffer(self.library.lag_size())
        self.out = (ctypes.c_double * _VALUES)()

    def _raise(self, code: int, t: float, h: float, inputs) -> None:
        status, text = ctypes.c_int(), ctypes.create_string_buffer(1024)
        self.library.lag_explain(self.memory, code, ctypes.c_double(t), ctypes.c_double(h), inputs,
                                 ctypes.byref(status), text, ctypes.c_size_t(len(text)))
        name, _, message = text.value.decode().partition(": ")
        raise _EXCEPTIONS[name](message)

    def setup(self, parameters: Sequence[float], keep_state: bool, t: float, inputs: Sequence[float]) -> None:
        flat = (ctypes.c_double * len(parameters))(*parameters)
        code = self.library.lag_setup(self.memory, flat, int(keep_state))
        if code:
            self._raise(code, t, 0.0, (ctypes.c_double * 3)(*inputs))

    def evaluate(self, t: float, inputs: Sequence[float]) -> list[float]:
        arguments = (ctypes.c_double * 3)(*inputs)
        code = self.library.lag_evaluate(self.memory, ctypes.c_double(t), arguments, self.out)
        if code:
            self._raise(code, t, 0.0, arguments)
        return list(self.out)

    def advance(self, t: float, h: float, end: float, inputs: Sequence[float]) -> None:
        arguments = (ctypes.c_double * 3)(*inputs)
        code = self.library.lag_advance(self.memory, ctypes.c_double(t), ctypes.c_double(h), ctypes.c_double(end),
                                        arguments, self.out)
        if code:
            self._raise(code, t, h, arguments)

    def state(self) -> bytes:
        return self.memory.raw

    def restore(self, state: bytes) -> None:
        ctypes.memmove(self.memory, state, len(state))
