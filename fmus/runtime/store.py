"""The variable values of one FMU instance, in memory its native entry point reads and writes.

Real values live in a C ``double`` array, Integer and Boolean values in a C ``int`` array (FMI's
fmi2Integer and fmi2Boolean), both indexed by value reference. The shim (fmus/build/shim.c)
answers fmi2GetReal/Integer/Boolean from these arrays while the outputs are up to date, and
stores values of free inputs (no bounds) itself, without entering Python; everything else (a
stale output, a wrong value reference, a bad value, a parameter) goes to the Python slave as
before. What the shim may do is in :attr:`ValueStore.kinds` (per value reference) and
:attr:`ValueStore.control`; :mod:`fmus.runtime.status` hands both to the shim.
"""
from __future__ import annotations

import ctypes
from typing import Any

from .table import VariableTable
from .variables import BOOLEAN, INTEGER, REAL

__all__ = ["ValueStore", "KIND_REAL", "KIND_INTEGER", "KIND_BOOLEAN", "KIND_FREE_INPUT", "KIND_FEEDTHROUGH"]

#: Bits of :attr:`ValueStore.kinds` (the same in shim.c).
KIND_REAL, KIND_INTEGER, KIND_BOOLEAN, KIND_FREE_INPUT, KIND_FEEDTHROUGH = 1, 2, 4, 8, 16
_KIND = {REAL: KIND_REAL, INTEGER: KIND_INTEGER, BOOLEAN: KIND_BOOLEAN}
#: Slots of :attr:`ValueStore.control`.
FRESH, SETTABLE = 0, 1


class ValueStore:
    """All variable values of an instance of the FMU class of ``table``, at their starts.

    Attributes
    ----------
    reals, ints : ctypes arrays
        The Real values, the Integer and Boolean values (0 or 1), by value reference. The hot
        paths of the adapters read and write slices of them directly.
    kinds : ctypes array of unsigned char
        Per value reference: its type bit, and whether it is a free input and a feedthrough one.
    control : ctypes array of 2 int
        ``[FRESH]``: 1 while the outputs are up to date (the shim may answer getters);
        ``[SETTABLE]``: 1 while free inputs may be set (the shim may store them).
    """

    __slots__ = ("reals", "ints", "kinds", "control", "_types")

    def __init__(self, table: VariableTable):
        n = max(1, len(table))
        self.reals = (ctypes.c_double * n)()
        self.ints = (ctypes.c_int * n)()
        self.kinds = (ctypes.c_ubyte * n)()
        self.control = (ctypes.c_int * 2)(0, 1)
        self._types = tuple(v.type for v in table)
        for vr, v in enumerate(table):
            self.kinds[vr] = (_KIND[v.type] | (KIND_FREE_INPUT if vr in table.free_inputs[v.type] else 0)
                              | (KIND_FEEDTHROUGH if vr in table.feedthrough else 0))
        for vr, x in enumerate(table.start_values):
            self[vr] = x

    def __len__(self) -> int:
        return len(self._types)

    def __getitem__(self, vr: int) -> Any:
        kind = self._types[vr]
        if kind == REAL:
            return self.reals[vr]
        return bool(self.ints[vr]) if kind == BOOLEAN else self.ints[vr]

    def __setitem__(self, vr: int, x: Any) -> None:
        if self._types[vr] == REAL:
            self.reals[vr] = x
        else:
            self.ints[vr] = x

    def snapshot(self) -> tuple[bytes, bytes]:
        """A copy of every value (for an FMU state)."""
        return bytes(self.reals), bytes(self.ints)

    def restore(self, snapshot: tuple[bytes, bytes]) -> None:
        """Put the values of :meth:`snapshot` back, in place (the shim keeps the addresses)."""
        reals, ints = snapshot
        ctypes.memmove(self.reals, reals, len(reals))
        ctypes.memmove(self.ints, ints, len(ints))
