"""The values exchanged at a communication point, and the compiled FMI calls that move them.

Every variable an execution reads (connected outputs and observed variables) has a slot in one
numpy array per storage type (:class:`Signals`). Each batch of an algorithm's exchange
(:class:`~orchestration.master.network.Transfer`) is compiled once into one ``fmi2Get*`` or
``fmi2Set*`` call per type on preallocated ctypes/numpy buffers, reading straight into (or
setting straight from) the arrays where the slots are contiguous, so a step does no
per-variable Python work. Observers read values through a :class:`Reader`, never the layout.
"""

from __future__ import annotations

from ctypes import POINTER, c_char_p, c_double, c_int, c_uint, cast
from functools import partial
from typing import Any, Callable, Iterable, Mapping, Sequence

import numpy as np

from .loops import Loop, LoopSettings, LoopSolver
from .network import Transfer
from .refs import RefLike, VariableRef
from .timing import timed as timed_call

__all__ = ["STORAGE", "Signals", "Reader", "compile_transfers", "compile_do_steps"]

#: FMI type -> storage of its values (Enumerations use the Integer functions).
STORAGE = {"Real": "Real", "Integer": "Integer", "Enumeration": "Integer", "Boolean": "Boolean", "String": "String"}
GET = {"Real": "fmi2GetReal", "Integer": "fmi2GetInteger", "Boolean": "fmi2GetBoolean", "String": "fmi2GetString"}
SET = {"Real": "fmi2SetReal", "Integer": "fmi2SetInteger", "Boolean": "fmi2SetBoolean", "String": "fmi2SetString"}
_NUMPY = {"Real": np.float64, "Integer": np.int32, "Boolean": np.int32}
_CTYPE = {"Real": c_double, "Integer": c_int, "Boolean": c_int}


class Signals:
    """The values read at the last communication point, one numpy array per storage type.

    ``"Real"`` float64, ``"Integer"`` int32 (also Enumerations), ``"Boolean"`` int32 0/1,
    ``"String"`` object.

    Parameters
    ----------
    types : mapping
        Each variable read -> its FMI type, in slot order.
    """

    def __init__(self, types: Mapping[VariableRef, str]):
        self._slots: dict[VariableRef, tuple[str, int]] = {}
        self._types = dict(types)
        counts = dict.fromkeys(("Real", "Integer", "Boolean", "String"), 0)
        for ref, kind in types.items():
            storage = STORAGE[kind]
            self._slots[ref] = (storage, counts[storage])
            counts[storage] += 1
        self.arrays: dict[str, np.ndarray] = {
            s: (np.zeros(n, dtype=_NUMPY[s]) if s in _NUMPY else np.full(n, "", dtype=object))
            for s, n in counts.items()
        }

    @classmethod
    def in_read_order(cls, schedule: Sequence, reads: Iterable[VariableRef], system) -> "Signals":
        """The values of ``reads`` with their slots in the order ``schedule`` (transfers and loops)
        reads them, so each read batch fills a contiguous range and is read straight into it."""
        gets = [t for item in schedule for t in (item.transfers if isinstance(item, Loop) else (item,))
                if t.kind == "get"]
        ordered = [VariableRef(t.instance, n) for t in gets for n in t.names]
        return cls({ref: system.variable(ref).type for ref in [*ordered, *reads]})

    def __contains__(self, ref: RefLike) -> bool:
        return VariableRef.parse(ref) in self._slots

    def slot(self, ref: RefLike) -> tuple[str, int]:
        """``(storage, index)`` of a read variable."""
        ref = VariableRef.parse(ref)
        try:
            return self._slots[ref]
        except KeyError:
            raise KeyError(f"{ref} is not read by this execution (record it with an observer)") from None

    def type_of(self, ref: RefLike) -> str:
        """The FMI type of a read variable."""
        self.slot(ref)  # KeyError naming it if it is not read
        return self._types[VariableRef.parse(ref)]

    def value(self, ref: RefLike) -> Any:
        """The current value of a read variable, as a Python float, int, bool or str."""
        storage, index = self.slot(ref)
        value = self.arrays[storage][index]
        if storage == "Boolean":
            return bool(value)
        return value if storage == "String" else value.item()

    def reader(self, refs: Sequence[RefLike]) -> "Reader":
        """A fast reader of ``refs`` (each one read by this execution)."""
        return Reader(self, [VariableRef.parse(r) for r in refs])


class Reader:
    """Copies the current values of fixed variables into rows of an observer's buffers.

    The buffers are one 2-D array per storage type used (:meth:`allocate`); :meth:`read_into`
    fills one row per call; :meth:`column` gives back one variable's values.
    """

    def __init__(self, signals: Signals, refs: Sequence[VariableRef]):
        self.refs = tuple(refs)
        self.types = tuple(signals.type_of(r) for r in self.refs)
        groups: dict[str, list[int]] = {}
        self._where: list[tuple[int, int]] = []   # column j -> (group, position in the group)
        for ref in self.refs:
            storage, index = signals.slot(ref)
            members = groups.setdefault(storage, [])
            self._where.append((list(groups).index(storage), len(members)))
            members.append(index)
        self._storages = tuple(groups)
        # (live array, the slots read; None where they are the whole array in order: one copy)
        self._sources = tuple((signals.arrays[s], None if groups[s] == list(range(signals.arrays[s].size))
                               else np.asarray(groups[s], dtype=np.intp)) for s in groups)

    def allocate(self, rows: int) -> list[np.ndarray]:
        """Empty buffers for ``rows`` rows."""
        return [np.empty((rows, live.size if index is None else index.size), dtype=live.dtype)
                for live, index in self._sources]

    def read_into(self, buffers: Sequence[np.ndarray], row: int) -> None:
        """Copy the current values into row ``row`` of ``buffers``."""
        for (live, index), buffer in zip(self._sources, buffers):
            if index is None:
                buffer[row] = live
            else:
                live.take(index, out=buffer[row])

    def column(self, buffers: Sequence[np.ndarray], j: int, rows: int) -> np.ndarray:
        """The first ``rows`` values of variable ``j`` (Booleans as bool)."""
        group, position = self._where[j]
        values = buffers[group][:rows, position]
        return values != 0 if self._storages[group] == "Boolean" else values


def _pointer(array: np.ndarray, offset: int, ctype) -> Any:
    """A ctypes pointer to ``array[offset]`` (the array must outlive the pointer)."""
    return cast(array.ctypes.data + offset * array.itemsize, POINTER(ctype))


def _contiguous(slots: Sequence[int]) -> bool:
    return all(b == a + 1 for a, b in zip(slots, slots[1:]))


def _tag(action: Callable, instance: str, function: str) -> Callable:
    """Label a compiled action with its instance and FMI function, for error reports."""
    action.instance = instance
    action.function = function
    return action


def _fmi(instance, function: str, timed: bool) -> Callable:
    call = getattr(instance.fmu, function)
    return timed_call(call, instance.timer) if timed else call


def _compile_call(instance, kind: str, storage: str, vrs: Sequence[int], slots: Sequence[int],
                  signals: Signals, timed: bool) -> Callable:
    """One fmi2Get* (``kind`` "get": values of ``vrs`` into ``slots``) or fmi2Set* ("set": the
    values in ``slots`` to ``vrs``) on preallocated buffers; straight from or into the value
    array when the slots are one range."""
    values = signals.arrays[storage]
    n = len(vrs)
    c_vrs = (c_uint * n)(*vrs)
    call = _fmi(instance, (GET if kind == "get" else SET)[storage], timed)
    component = instance.fmu.component
    if storage == "String":
        texts = (c_char_p * n)()

        def get_strings():
            call(component, c_vrs, n, texts)
            for slot, text in zip(slots, texts):
                values[slot] = (text or b"").decode("utf-8")

        def set_strings():
            texts[:] = [values[slot].encode("utf-8") for slot in slots]
            call(component, c_vrs, n, texts)

        return get_strings if kind == "get" else set_strings
    if _contiguous(slots):
        return partial(call, component, c_vrs, n, _pointer(values, slots[0], _CTYPE[storage]))
    buffer = np.zeros(n, dtype=values.dtype)
    pointer = _pointer(buffer, 0, _CTYPE[storage])
    index = np.asarray(slots, dtype=np.intp)
    take = np.take

    def get_scattered():
        call(component, c_vrs, n, pointer)
        values[index] = buffer

    def set_gathered():
        take(values, index, out=buffer)
        call(component, c_vrs, n, pointer)

    return get_scattered if kind == "get" else set_gathered


def compile_transfers(transfers: Iterable[Transfer | Loop], instances: Mapping[str, Any], signals: Signals,
                      sources: Mapping[VariableRef, VariableRef], timed: bool,
                      loops: LoopSettings = LoopSettings()) -> list[Callable]:
    """Argument-less callables, one FMI call per transfer and type, and one
    :class:`~.loops.LoopSolver` per loop (solved with ``loops``); each is tagged with its
    ``instance`` and FMI ``function`` (for error reports). ``sources`` maps each connected input
    to the output driving it."""
    actions: list[Callable] = []
    for transfer in transfers:
        if isinstance(transfer, Loop):
            calls = compile_transfers(transfer.transfers, instances, signals, sources, timed)
            slots = [signals.slot(sources[ref])[1] for ref in transfer.torn]
            actions.append(LoopSolver(transfer, calls, signals.arrays["Real"], slots, loops))
            continue
        instance = instances[transfer.instance]
        by_storage: dict[str, list] = {}
        for name in transfer.names:
            variable = instance.component.variables[name]
            by_storage.setdefault(STORAGE[variable.type], []).append(variable)
        for storage, members in by_storage.items():
            if transfer.kind == "get":  # each read variable into its own slot
                pairs = [(signals.slot(VariableRef(instance.name, v.name))[1], v.valueReference) for v in members]
            else:  # each input from the slot of its source, by slot: one batch's sources are one range
                pairs = sorted((signals.slot(sources[VariableRef(instance.name, v.name)])[1], v.valueReference)
                               for v in members)
            action = _compile_call(instance, transfer.kind, storage, [vr for _, vr in pairs],
                                   [slot for slot, _ in pairs], signals, timed)
            actions.append(_tag(action, instance.name, (GET if transfer.kind == "get" else SET)[storage]))
    return actions


def compile_do_steps(instances: Iterable[Any], timed: bool) -> list[Callable]:
    """``action(t, h, noSetFMUStatePriorToCurrentPoint)`` = fmi2DoStep, one per instance."""
    return [_tag(partial(_fmi(instance, "fmi2DoStep", timed), instance.fmu.component), instance.name, "fmi2DoStep")
            for instance in instances]
