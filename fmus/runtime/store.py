"""The variable values of one FMU instance, in memory its native entry point reads and writes.

Real values live in a C ``double`` array, Integer and Boolean values in a C ``int`` array (FMI's
fmi2Integer and fmi2Boolean), both indexed by value reference. The shim (fmus/c/shim/values.c)
answers fmi2GetReal/Integer/Boolean from these arrays while the outputs are up to date, and
stores values of free inputs (no bounds) itself, without entering Python; everything else (a
stale output, a wrong value reference, a bad value, a parameter) goes to the Python slave as
before. What the shim may do is in :attr:`ValueStore.kinds` (per value reference) and
:attr:`ValueStore.control`; :mod:`fmus.runtime.status` hands both to the shim.

An adapter whose model has a C twin may also offer it (:meth:`ValueStore.offer`): while
``control[STEPPABLE]`` is 1 the shim then evaluates the outputs and takes doStep itself, keeping
the FMU's time in :attr:`ValueStore.clock`, and leaves to Python whatever that model declines.
The model's state is then in C memory too (:class:`PackedState`).
"""
from __future__ import annotations

import ctypes
import weakref
from typing import Any

from .table import VariableTable
from .variables import BOOLEAN, INTEGER, REAL

__all__ = ["ValueStore", "NativeModel", "PackedState", "KIND_REAL", "KIND_INTEGER", "KIND_BOOLEAN", "KIND_FREE_INPUT",
           "KIND_FEEDTHROUGH", "NO_OUTPUT"]

#: Bits of :attr:`ValueStore.kinds` (the same in fmus/c/shim/values.h).
KIND_REAL, KIND_INTEGER, KIND_BOOLEAN, KIND_FREE_INPUT, KIND_FEEDTHROUGH = 1, 2, 4, 8, 16
_KIND = {REAL: KIND_REAL, INTEGER: KIND_INTEGER, BOOLEAN: KIND_BOOLEAN}
#: Slots of :attr:`ValueStore.control`.
FRESH, SETTABLE, STEPPABLE = 0, 1, 2
#: Slots of :attr:`ValueStore.clock` (a :class:`~fmus.runtime.clock.Clock`: time, t_base, h, k).
TIME = 0
#: A value of a native model that is no output (fmus/c/shim/values.h's NO_OUTPUT).
NO_OUTPUT = 0xFFFFFFFF


class NativeModel(ctypes.Structure):
    """fmus/c/shim/values.h's NativeModel: a model in C that the shim evaluates and steps (see there)."""

    _fields_ = [("evaluate", ctypes.c_void_p), ("advance", ctypes.c_void_p), ("model", ctypes.c_void_p),
                ("in_vr", ctypes.POINTER(ctypes.c_uint)), ("out_vr", ctypes.POINTER(ctypes.c_uint)),
                ("n_in", ctypes.c_size_t), ("n_out", ctypes.c_size_t),
                ("inputs", ctypes.POINTER(ctypes.c_double)), ("outputs", ctypes.POINTER(ctypes.c_double)),
                ("outputs_after_step", ctypes.c_int), ("time_tolerance", ctypes.c_double)]


class ValueStore:
    """All variable values of an instance of the FMU class of ``table``, at their starts.

    Attributes
    ----------
    reals, ints : ctypes arrays
        The Real values, the Integer and Boolean values (0 or 1), by value reference. The hot
        paths of the adapters read and write slices of them directly.
    kinds : ctypes array of unsigned char
        Per value reference: its type bit, and whether it is a free input and a feedthrough one.
    control : ctypes array of 3 int
        ``[FRESH]``: 1 while the outputs are up to date (the shim may answer getters);
        ``[SETTABLE]``: 1 while free inputs may be set (the shim may store them);
        ``[STEPPABLE]``: 1 while the shim may evaluate and step the offered model.
    clock : ctypes array of 4 double
        The FMU's :class:`~fmus.runtime.clock.Clock` (``[TIME]`` its time), which the shim
        advances when it takes a step.
    native : NativeModel
        The offered model (``evaluate`` NULL: none).
    """

    __slots__ = ("reals", "ints", "kinds", "control", "clock", "native", "_types", "_offered")

    def __init__(self, table: VariableTable):
        n = max(1, len(table))
        kinds, reals, ints, self._types = _first_store(table)
        self.reals = (ctypes.c_double * n).from_buffer_copy(reals)
        self.ints = (ctypes.c_int * n).from_buffer_copy(ints)
        self.kinds = (ctypes.c_ubyte * n).from_buffer_copy(kinds)
        self.control = (ctypes.c_int * 3)(0, 1, 0)
        self.clock = (ctypes.c_double * 4)()
        self.native = NativeModel()
        self._offered = None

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

    @property
    def offered(self) -> bool:
        """A native model is offered (the shim evaluates and steps it while STEPPABLE)."""
        return self._offered is not None

    def offer(self, evaluate: int, advance: int | None, model: Any, address: int, inputs: list[int],
              outputs: list[int], outputs_after_step: bool, time_tolerance: float) -> None:
        """Offer the shim a model in C: the addresses of its ``evaluate`` and ``advance``
        functions (None: no state), ``model`` the object that owns the memory at ``address``
        (kept alive while offered), the value references of its inputs (Real or Boolean) and of
        its values (``NO_OUTPUT`` where a value is no output), when the outputs are evaluated, how
        far a step's start may be from the FMU's time (relative); see fmus/c/shim/values.h."""
        in_vr = (ctypes.c_uint * max(1, len(inputs)))(*inputs)
        out_vr = (ctypes.c_uint * max(1, len(outputs)))(*outputs)
        buffers = (ctypes.c_double * max(1, len(inputs)))(), (ctypes.c_double * max(1, len(outputs)))()
        native = self.native   # in place: the shim holds its address
        native.evaluate, native.advance, native.model = evaluate, advance, address
        native.in_vr, native.out_vr = in_vr, out_vr
        native.n_in, native.n_out = len(inputs), len(outputs)
        native.inputs, native.outputs = (ctypes.cast(b, ctypes.POINTER(ctypes.c_double)) for b in buffers)
        native.outputs_after_step = int(outputs_after_step)
        native.time_tolerance = time_tolerance
        self._offered = (model, in_vr, out_vr, buffers)   # after the fields: the old memory may go now


_first_stores: "weakref.WeakKeyDictionary[VariableTable, tuple]" = weakref.WeakKeyDictionary()


def _first_store(table: VariableTable) -> tuple[bytes, bytes, bytes, tuple[str, ...]]:
    """The kinds, the Real and the Integer/Boolean values of a new store of ``table`` (its start
    values), and the type of each variable: made once per table (an FMU class's), copied for each
    instance (pythonfmu makes a new one at every reset)."""
    first = _first_stores.get(table)
    if first is None:
        n = max(1, len(table))
        kinds, reals, ints = (ctypes.c_ubyte * n)(), (ctypes.c_double * n)(), (ctypes.c_int * n)()
        for vr, v in enumerate(table):
            kinds[vr] = (_KIND[v.type] | (KIND_FREE_INPUT if vr in table.free_inputs[v.type] else 0)
                         | (KIND_FEEDTHROUGH if vr in table.feedthrough else 0))
        for vr, (v, x) in enumerate(zip(table, table.start_values)):
            if v.type == REAL:
                reals[vr] = x
            else:
                ints[vr] = x
        first = _first_stores[table] = (bytes(kinds), bytes(reals), bytes(ints), tuple(v.type for v in table))
    return first


class PackedState:
    """An adapter's model state kept in C memory, where its compiled step reads and writes it.

    ``state = PackedState(PlantState)`` in the adapter class makes ``self.state`` a value of that
    class read from the ctypes array ``self._state`` and written into it. An adapter with a C model
    points ``self._state`` at the state in the model's struct (``NativePlant.state``) before it
    writes the state, so both runtimes step that memory; without one the array is made at the
    first write. The class gives the floats with ``pack()`` and takes them back with
    ``unpack(floats)``.
    """

    def __init__(self, kind: type):
        self.kind = kind

    def __get__(self, slave, owner=None):
        if slave is None:
            return self
        return self.kind.unpack(slave._state)

    def __set__(self, slave, state) -> None:
        values = state.pack()
        memory = slave.__dict__.get("_state")
        if memory is None or len(memory) != len(values):
            memory = slave._state = (ctypes.c_double * len(values))()
        memory[:] = values
