"""The values exchanged at a communication point, and the compiled FMI calls that move them.

Every variable an execution reads (connected outputs and observed variables) has a slot in one
numpy array per storage (:class:`Signals`; the storages are the C representations of
:data:`~.fmi.STORAGES`, shared by FMI 2.0 and 3.0 where they are the same). Each batch of an
algorithm's exchange (:class:`~orchestration.master.network.Transfer`) is compiled once into one
get or set call per type (``fmi2GetReal``, ``fmi3SetInt8``: the names from the instance's
:class:`~.fmi.FmiVersion`) on preallocated ctypes/numpy buffers, reading straight into (or
setting straight from) the arrays where the slots are contiguous, so a step does no
per-variable Python work. An input driven by an output of another storage (a mixed
connection, say an FMI 2.0 Integer into an FMI 3.0 Int64) is set from a buffer its values are
converted into. Observers read values through a :class:`Reader`, never the layout.

The steps are compiled here too (:func:`compile_do_steps`): ``fmi2DoStep``, or ``fmi3DoStep``
with its outputs checked after every call.

Each compiled call goes straight to the FMU's function, through a ctypes function pointer of its
own (from fmpy's loaded library) called with arguments of the C types of its prototype, and
raises fmpy's ``FMICallException`` for a status worse than warning as fmpy's wrapper does;
fmpy's wrapper, which converts every argument on every call and looks the function up by name,
cost about two thirds of a fast call (1.3 us against 0.4 us into a getter that does no work).
(fmpy's log of FMI calls, its ``fmiCallLogger``, which the master never sets, sees none of them.)
"""

from __future__ import annotations

from ctypes import POINTER, c_char_p, c_double, c_int, c_size_t, c_uint, c_uint8, c_void_p, cast, string_at
from functools import partial
from typing import Any, Callable, Iterable, Mapping, Sequence

import numpy as np
from fmpy.fmi1 import FMICallException

from .calls import CONVERT, DO_STEP2, DO_STEP3, GATHER, GET, SCATTER, SET, NativeCall
from .errors import CosimulationError
from .fmi import FLOAT64, STORAGES, StepResults
from .loops import Loop, LoopSettings, LoopSolver
from .network import Transfer
from .posted import Settle, pipelined
from .refs import RefLike, VariableRef
from .timing import timed as timed_call

__all__ = ["Signals", "Reader", "compile_transfers", "compile_do_steps"]


def _array(storage: str, n: int) -> np.ndarray:
    dtype = STORAGES[storage].dtype
    if dtype is not object:
        return np.zeros(n, dtype=dtype)
    return np.full(n, b"" if storage == "bytes" else "", dtype=object)


class Signals:
    """The values read at the last communication point, one numpy array per storage.

    ``"float64"`` (FMI 2.0 Reals, FMI 3.0 Float64s), ``"int32"`` (FMI 2.0 Integers and
    Enumerations, FMI 3.0 Int32s), ``"bool32"`` (FMI 2.0 Booleans: int32 0/1), ``"bool"`` (FMI
    3.0 Booleans), ``"str"`` (object), ``"bytes"`` (FMI 3.0 Binaries, object), and one per other
    FMI 3.0 type (``"float32"``, ``"int64"``: also FMI 3.0 Enumerations, ...). Only the storages
    used have an array, ``"float64"`` always.

    Parameters
    ----------
    variables : mapping
        Each variable read -> (its FMI type, its storage), in slot order.
    """

    def __init__(self, variables: Mapping[VariableRef, tuple[str, str]]):
        self._slots: dict[VariableRef, tuple[str, int]] = {}
        self._types = {ref: kind for ref, (kind, _) in variables.items()}
        counts = {FLOAT64: 0}
        for ref, (_, storage) in variables.items():
            self._slots[ref] = (storage, counts.get(storage, 0))
            counts[storage] = counts.get(storage, 0) + 1
        self.arrays: dict[str, np.ndarray] = {s: _array(s, n) for s, n in counts.items()}

    @classmethod
    def in_read_order(cls, schedule: Sequence, reads: Iterable[VariableRef], system) -> "Signals":
        """The values of ``reads`` with their slots in the order ``schedule`` (transfers and loops)
        reads them, so each read batch fills a contiguous range and is read straight into it."""
        gets = [t for item in schedule for t in (item.transfers if isinstance(item, Loop) else (item,))
                if t.kind == "get"]
        ordered = [VariableRef(t.instance, n) for t in gets for n in t.names]
        return cls({ref: (system.variable(ref).type, system.component(ref.instance).storage(ref.name))
                    for ref in [*ordered, *reads]})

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
        """The current value of a read variable, as a Python float, int, bool, str or bytes."""
        storage, index = self.slot(ref)
        value = self.arrays[storage][index]
        if STORAGES[storage].boolean:
            return bool(value)
        return value if STORAGES[storage].dtype is object else value.item()

    def reader(self, refs: Sequence[RefLike]) -> "Reader":
        """A fast reader of ``refs`` (each one read by this execution)."""
        return Reader(self, [VariableRef.parse(r) for r in refs])


class Reader:
    """Copies the current values of fixed variables into rows of an observer's buffers.

    The buffers are one 2-D array per storage type used (:meth:`allocate`); :meth:`read_into`
    fills one row per call; :meth:`column` gives back one variable's values.
    """

    def __init__(self, signals: Signals, refs: Sequence[VariableRef]):
        self.signals = signals
        self.refs = tuple(refs)
        self.types = tuple(signals.type_of(r) for r in self.refs)
        groups: dict[str, list[int]] = {}
        self._where: list[tuple[int, int]] = []   # variable j -> (group, its column in the group's buffer)
        for ref in self.refs:
            storage, index = signals.slot(ref)
            members = groups.setdefault(storage, [])
            self._where.append((list(groups).index(storage), len(members)))
            members.append(index)
        self._storages = tuple(groups)
        # (live array, the slots read; None where at least half of the array is read: it is copied
        # whole, which costs less than a gather (0.4 us against 1.1 for 66 values), and the
        # columns are picked out of the copies at the end)
        whole = [2 * len(groups[s]) >= signals.arrays[s].size for s in groups]
        self._sources = tuple((signals.arrays[s], None if w else np.asarray(groups[s], dtype=np.intp))
                              for s, w in zip(groups, whole))
        self._where = [(group, groups[self._storages[group]][position] if whole[group] else position)
                       for group, position in self._where]

    @property
    def sources(self) -> tuple[tuple[np.ndarray, np.ndarray | None], ...]:
        """Per buffer: (the live Signals array a row copies, the slots it copies; None: all of it)."""
        return self._sources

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
        return values != 0 if STORAGES[self._storages[group]].boolean else values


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


_WARNING = 1


def _fmi(instance, function: str, timed: bool) -> Callable:
    """The FMI function ``function`` of the instance, to be called with the C types of its
    prototype (ctypes instances, arrays and pointers): raises ``FMICallException`` for a status
    worse than warning (see the module docstring)."""
    dll = instance.fmu.dll
    raw = dll._FuncPtr((function, dll))   # no argument types: the arguments are C-typed
    raw.restype = c_int

    def call(*args):
        status = raw(*args)
        if status > _WARNING:
            raise FMICallException(function=function, status=status)
        return status

    call = timed_call(call, instance.timer) if timed else call
    call.address = cast(raw, c_void_p).value   # for the compiled loop
    return call


def _compile_call(instance, kind: str, storage: str, vrs: Sequence[int], slots: Sequence[int],
                  values: np.ndarray, timed: bool) -> Callable:
    """One get (``kind`` "get": the values of ``vrs`` into ``slots`` of ``values``) or set ("set":
    the values in ``slots`` of ``values`` to ``vrs``) of ``storage`` in the instance's FMI
    version, on preallocated buffers; straight from or into ``values`` when the slots are one
    range of the same C type. A set from ``values`` of another storage (a mixed connection)
    converts them as numpy casts (a Float64 to a Float32 rounds to nearest)."""
    fmi = instance.fmi
    function = (fmi.get if kind == "get" else fmi.set)(storage)
    if instance.isolated:   # in the FMU's process
        call = instance.fmu.compiled_transfer(kind, function, storage, vrs, slots, values)
        return timed_call(call, instance.timer) if timed else call
    n = c_size_t(len(vrs))
    c_vrs = (c_uint * len(vrs))(*vrs)
    call = _fmi(instance, function, timed)
    component = c_void_p(instance.fmu.component)
    count = (n,) if fmi.counts_values else ()  # FMI 3.0: nValues, = nValueReferences for scalars
    if storage == "str":
        texts = (c_char_p * len(vrs))()
        invoke = partial(call, component, c_vrs, n, texts, *count)

        def get_strings():
            invoke()
            for slot, text in zip(slots, texts):
                values[slot] = (text or b"").decode("utf-8")

        def set_strings():
            texts[:] = [values[slot].encode("utf-8") for slot in slots]
            invoke()

        return get_strings if kind == "get" else set_strings
    if storage == "bytes":
        return _compile_binary(kind, partial(call, component, c_vrs, n), n, slots, values)
    ctype, dtype = STORAGES[storage].ctype, STORAGES[storage].dtype
    address = getattr(call, "address", None)   # None: not a call of the FMU's function (a test's)
    native = partial(NativeCall, GET if kind == "get" else SET, address, component.value, c_vrs,
                     counts=fmi.counts_values) if address else lambda *args, **kwargs: None
    if values.dtype == dtype and _contiguous(slots):
        pointer = _pointer(values, slots[0], ctype)
        return _native(partial(call, component, c_vrs, n, pointer, *count), native(cast(pointer, c_void_p).value))
    buffer = np.zeros(len(vrs), dtype=dtype)
    invoke = partial(call, component, c_vrs, n, _pointer(buffer, 0, ctype), *count)
    index = np.asarray(slots, dtype=np.intp)
    move = SCATTER if kind == "get" else GATHER if values.dtype == dtype else CONVERT
    plan = native(buffer.ctypes.data, move=move, array=values, index=index, buffer_dtype=dtype)
    take = values.take   # the method: np.take's dispatch costs more than the gather (1.8 us against 0.7)

    def get_scattered():
        invoke()
        values[index] = buffer

    def set_gathered():
        take(index, out=buffer)
        invoke()

    def set_converted():
        buffer[...] = values[index]
        invoke()

    if kind == "get":
        return _native(get_scattered, plan)
    return _native(set_gathered if values.dtype == dtype else set_converted, plan)


def _native(action: Callable, plan: NativeCall) -> Callable:
    """``action``, with the plan of its call for the compiled loop (:mod:`.compiled`)."""
    action.native = plan
    return action


def _compile_binary(kind: str, call: Callable, n: c_size_t, slots: Sequence[int], values: np.ndarray) -> Callable:
    """fmi3GetBinary / fmi3SetBinary (``call`` bound up to the number of value references ``n``):
    sizes and pointers for the values in ``slots``, as bytes."""
    sizes = (c_size_t * n.value)()
    pointers = (POINTER(c_uint8) * n.value)()

    def get_binaries():
        call(sizes, pointers, n)
        for slot, size, pointer in zip(slots, sizes, pointers):
            values[slot] = string_at(pointer, size) if pointer else b""

    def set_binaries():
        held = [(c_uint8 * len(values[slot])).from_buffer_copy(values[slot]) for slot in slots]
        for i, data in enumerate(held):   # kept alive by ``held`` during the call
            sizes[i], pointers[i] = len(data), cast(data, POINTER(c_uint8))
        call(sizes, pointers, n)

    return get_binaries if kind == "get" else set_binaries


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
            actions.append(LoopSolver(transfer, calls, signals.arrays[FLOAT64], slots, loops))
            continue
        instance = instances[transfer.instance]
        fmi = instance.fmi
        # one call per storage (per FMI function); a set also per storage of the sources
        groups: dict[tuple[str, str], list] = {}
        for name in transfer.names:
            variable, ref = instance.component.variables[name], VariableRef(instance.name, name)
            storage = fmi.storage(variable)
            held = storage if transfer.kind == "get" else signals.slot(sources[ref])[0]
            groups.setdefault((storage, held), []).append(variable)
        for (storage, held), members in groups.items():
            if transfer.kind == "get":  # each read variable into its own slot
                pairs = [(signals.slot(VariableRef(instance.name, v.name))[1], v.valueReference) for v in members]
            else:  # each input from the slot of its source, by slot: one batch's sources are one range
                pairs = sorted((signals.slot(sources[VariableRef(instance.name, v.name)])[1], v.valueReference)
                               for v in members)
            action = _compile_call(instance, transfer.kind, storage, [vr for _, vr in pairs],
                                   [slot for slot, _ in pairs], signals.arrays[held], timed)
            actions.append(_tag(action, instance.name, (fmi.get if transfer.kind == "get" else fmi.set)(storage)))
    return pipelined(actions)


def compile_do_steps(instances: Iterable[Any], timed: bool, ended: list | None = None) -> list[Callable]:
    """``action(t, h, noSetFMUStatePriorToCurrentPoint)``, one per instance: fmi2DoStep, or
    fmi3DoStep with its outputs checked (:func:`_checked_step`; an FMU that asks to end the
    simulation after a completed step is appended to ``ended``); then, if some FMUs are
    isolated, their :class:`Settle` (an isolated FMI 2.0 doStep is posted: it returns at once)."""
    instances = list(instances)
    actions = []
    for instance in instances:
        fmi = instance.fmi
        if fmi.step_results:
            instance.step_results = StepResults()
        action = step = _do_step(instance, timed)
        address = getattr(step, "address", None)   # None: an isolated FMU's (in its process) or a test's
        if fmi.step_results:
            action = _checked_step(instance, action, [] if ended is None else ended)
        if address is None:
            action.native = None
        elif fmi.step_results:
            results = instance.step_results
            action.native = NativeCall(DO_STEP3, address, instance.fmu.component, results=results,
                                       refusal=partial(step_refused, instance, results=results))
        else:
            action.native = NativeCall(DO_STEP2, address, instance.fmu.component)
        actions.append(_tag(action, instance.name, fmi.do_step))
    settle = Settle(instances, timed)
    return [*actions, settle] if settle else actions


def _do_step(instance, timed: bool) -> Callable:
    """``do_step(t, h, noSetFMUStatePriorToCurrentPoint, *outputs)``: the instance's doStep, its
    arguments put into C-typed objects made once (``outputs``: fmi3DoStep's four pointers); an
    isolated instance's in its process, into its ``step_results``."""
    if instance.isolated:
        step = instance.fmu.compiled_do_step(instance.fmi.do_step, instance.step_results)
        step = timed_call(step, instance.timer) if timed else step
        return lambda t, h, no_set_prior, *outputs: step(t, h, no_set_prior)
    call = _fmi(instance, instance.fmi.do_step, timed)
    component = c_void_p(instance.fmu.component)
    boolean = STORAGES[instance.fmi.storages["Boolean"]].ctype   # fmi2Boolean or fmi3Boolean
    flags = boolean(False), boolean(True)
    point, size = c_double(), c_double()

    def do_step(t, h, no_set_prior, *outputs):
        point.value, size.value = t, h
        call(component, point, size, flags[no_set_prior], *outputs)

    do_step.address = getattr(call, "address", None)
    return do_step


def _checked_step(instance, call: Callable, ended: list) -> Callable:
    """fmi3DoStep into the instance's :class:`~.fmi.StepResults`, then: ``terminateSimulation``
    after a completed step appends the instance's name to ``ended`` (the run ends at the
    communication point the step reached); ``eventHandlingNeeded`` or ``earlyReturn`` raise
    :class:`CosimulationError`, the master using neither event mode nor early return (it
    instantiates with eventModeUsed = earlyReturnAllowed = false). A discarded step raises in
    ``call`` (fmpy), the results kept for :meth:`~.instance.FmuInstance.asks_to_end`."""
    results = instance.step_results
    outputs = results.references()
    event, terminate, early = results.event_handling_needed, results.terminate_simulation, results.early_return
    name = instance.name

    def do_step(t, h, no_set_prior):
        call(t, h, no_set_prior, *outputs)
        if event.value or early.value:
            raise step_refused(instance, t, results)
        if terminate.value:
            ended.append(name)

    return do_step


def step_refused(instance, t: float, results: StepResults) -> CosimulationError:
    """The error of an fmi3DoStep from ``t`` that asked for event mode or returned early."""
    if results.event_handling_needed.value:
        detail = ("eventHandlingNeeded = true, but the master does not support event mode (it instantiates "
                  "FMI 3.0 FMUs with eventModeUsed = false)")
    else:
        detail = (f"earlyReturn = true (lastSuccessfulTime = {results.last_successful_time.value!r}), but the master "
                  "does not support early return (it instantiates FMI 3.0 FMUs with earlyReturnAllowed = false)")
    return CosimulationError(instance.name, instance.fmi.do_step, t, instance.messages, detail=detail)
