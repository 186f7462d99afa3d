"""The compiled stepping loop: stretches of fixed communication steps run in C, the Python loop's twin.

:class:`CompiledLoop` hands ``c/stepping.c`` (compiled on first use, :mod:`.native`) the plan of
the calls the Python loop makes: each compiled action of :mod:`.exchange` (doSteps, gets, sets)
carries a :class:`~.calls.NativeCall` saying which FMI function it calls, on which instance, with which
value references and buffers, and how its values move to and from the
:class:`~.exchange.Signals` arrays (copied, scattered, gathered or converted as numpy casts
them). The C makes the same calls on the same memory in the same order, computes the same t_k =
t0 + k h, and fills the rows of the :class:`~.recorders.TimeSeriesRecorder` it was given as the
recorder's :class:`~.exchange.Reader` would; so its numbers are the Python loop's bit for bit.

A stretch returns to Python at the stop, when the recorder's chunk is full (``room()``, then
``filled(rows, last_step, last_time)``), every :data:`SLICE` of wall time (the run checks for
Ctrl-C and SIGTERM and tells its other observers, :attr:`CompiledLoop.checkpoints`), after a step
in which an FMI 3.0 FMU asked to end the simulation, and at a failed call, which
:meth:`CompiledLoop.run` raises as the Python call would (``FMICallException``, or the
:class:`~.errors.CosimulationError` of an fmi3DoStep asking for event mode or returning early),
:attr:`CompiledLoop.failed` the action, so that the run makes the same decisions.

:func:`compile_loop` builds it where it does everything the Python loop would, and otherwise says
why not (:class:`Unsupported`): an algebraic loop (its solver is Python), a String or Binary
exchanged or recorded (Python objects), an observer that must be told of every communication
point (:attr:`.observers.Observer.every_step`), a second recorder, or no C compiler.
"""

from __future__ import annotations

import ctypes
import functools
import logging
from ctypes import POINTER, Structure, addressof, c_double, c_int32, c_int64, c_uint8, c_void_p
from typing import Any, Callable, Sequence

import numpy as np
from fmpy.fmi1 import FMICallException

from . import native
from .calls import DIRECT, NativeCall
from .observers import Observer, needs_every_point
from .recorders import TimeSeriesRecorder

__all__ = ["CompiledLoop", "Unsupported", "compile_loop"]

#: c/stepping.c's codes that ask for more than going on (0, 1, 2: the stop, a full chunk, a slice's end).
ENDING, FAILED, REFUSED = 3, 4, 5
#: Wall time between two returns to Python (signals, checkpoints).
SLICE = 0.005
#: Two threads: the steps of the first stretch, on one thread, whose calls' times balance the FMUs.
BALANCE_STEPS = 100

logger = logging.getLogger(__name__)
_TYPES = {np.dtype(t): code for code, t in enumerate(
    (np.float64, np.float32, np.int8, np.uint8, np.int16, np.uint16, np.int32, np.uint32, np.int64, np.uint64,
     np.bool_))}


class Unsupported(Exception):
    """Why the compiled loop cannot run an execution (the Python loop does)."""


class _Action(Structure):
    _fields_ = [("kind", c_int32), ("move", c_int32), ("counts", c_int32), ("timer", c_int32),
                ("function", c_void_p), ("instance", c_void_p), ("vrs", c_void_p), ("n", c_int64),
                ("buffer", c_void_p), ("array", c_void_p), ("index", c_void_p),
                ("buffer_type", c_int32), ("array_type", c_int32), ("itemsize", c_int32), ("unused", c_int32),
                ("event", c_void_p), ("terminate", c_void_p), ("early", c_void_p), ("last", c_void_p)]


class _Columns(Structure):
    _fields_ = [("live", c_void_p), ("index", c_void_p), ("count", c_int64), ("itemsize", c_int64),
                ("rows", c_void_p)]


class _Plan(Structure):
    _fields_ = [("actions", POINTER(_Action)), ("steps", c_int64), ("exchange", c_int64),
                ("columns", POINTER(_Columns)), ("groups", c_int64), ("time", c_void_p)]


class _Run(Structure):
    _fields_ = [("k", c_int64), ("stop_step", c_int64), ("t0", c_double), ("h", c_double), ("slice_ns", c_int64),
                ("row", c_int64), ("rows", c_int64), ("action", c_int32), ("status", c_int32),
                ("ended", POINTER(c_uint8)), ("seconds", POINTER(c_double)), ("calls", POINTER(c_int64)),
                ("owner", POINTER(c_uint8))]


@functools.cache
def _library() -> ctypes.CDLL:
    library = native.load("stepping")   # NativeUnavailable says why not
    library.cloop_run.argtypes = [POINTER(_Plan), POINTER(_Run)]
    library.cloop_run.restype = c_int32
    library.cloop_run_parallel.argtypes = [POINTER(_Plan), POINTER(_Run), c_int64]
    library.cloop_run_parallel.restype = c_int32
    library.cloop_timing_cost.argtypes = [c_int64]
    library.cloop_timing_cost.restype = c_double
    return library


@functools.cache
def _timing_cost() -> float:
    return _library().cloop_timing_cost(20000)


def _action(call: NativeCall, timer: int) -> _Action:
    action = _Action(kind=call.kind, move=call.move, counts=int(call.counts), timer=timer, function=call.function,
                     instance=call.instance, buffer=call.buffer)
    if call.vrs is not None:
        action.vrs, action.n = addressof(call.vrs), len(call.vrs)
    if call.move != DIRECT:
        action.array, action.index = call.array.ctypes.data, call.index.ctypes.data
        action.buffer_type, action.array_type = _TYPES[np.dtype(call.buffer_dtype)], _TYPES[call.array.dtype]
        action.itemsize = np.dtype(call.buffer_dtype).itemsize
    if call.results is not None:
        results = call.results
        action.event = addressof(results.event_handling_needed)
        action.terminate = addressof(results.terminate_simulation)
        action.early, action.last = addressof(results.early_return), addressof(results.last_successful_time)
    return action


def compile_loop(do_steps: Sequence[Callable], exchange: Sequence[Callable], observers: Sequence[Observer],
                 instances: Sequence[Any], timed: bool, threads: int = 1) -> "CompiledLoop":
    """The compiled twin of the Python loop over these compiled actions and observers; with
    ``threads=2`` and two instances or more, two threads make the doSteps, and where the exchange
    is Jacobi's (every get before every set) its gets and sets too (:class:`CompiledLoop`).

    Raises
    ------
    Unsupported
        If it would not do all the Python loop does (the message says why).
    """
    for action in [*do_steps, *exchange]:
        if getattr(action, "native", None) is None:
            if not hasattr(action, "function"):
                raise Unsupported("the exchange solves an algebraic loop (its solver is Python)")
            raise Unsupported(f"{action.function} of instance '{action.instance}' has no compiled twin (it moves "
                              "Strings or Binaries, which are Python objects, or it is not the FMU's function)")
    recorders = [o for o in observers if isinstance(o, TimeSeriesRecorder)
                 and type(o).communication_point is TimeSeriesRecorder.communication_point]
    every = [o for o in observers if o not in recorders and needs_every_point(o)]
    if every:
        raise Unsupported(f"observer {every[0]!r} is told of every communication point (every_step)")
    if len(recorders) > 1:
        raise Unsupported("more than one recorder")
    recorder = recorders[0] if recorders else None
    if recorder is not None:
        for live, _ in recorder.reader.sources:
            if live.dtype == object:
                raise Unsupported("the recorder records Strings or Binaries, which are Python objects")
    library = _library()
    kinds = [action.native.kind for action in exchange]
    jacobi = kinds == sorted(kinds)   # every GET (0) before every SET (1)
    if threads > 1 and len(instances) < 2:
        logger.debug("one thread steps the FMUs: there is one")
    gets = None if threads < 2 or len(instances) < 2 else kinds.count(0) if jacobi else -1
    return CompiledLoop(library, list(do_steps), list(exchange), recorder,
                        [o for o in observers if o is not recorder], list(instances), timed, gets)


class CompiledLoop:
    """Runs stretches of fixed steps in C (see the module docstring); made by :func:`compile_loop`.

    Attributes
    ----------
    recorder : TimeSeriesRecorder or None
        The recorder whose rows the C fills.
    checkpoints : list of Observer
        The other observers, told at the end of every stretch.
    failed : callable or None
        The action whose call failed in the last stretch (its ``instance`` and ``function``).
    k : int
        The steps done when the last stretch returned.
    steps_run, parallel_steps, calls : int
        Steps this loop ran, those of them on two threads, and FMI calls it timed.
    """

    def __init__(self, library, do_steps, exchange, recorder, checkpoints, instances, timed: bool,
                 gets: int | None = None):
        self._library = library
        self.recorder = recorder
        self.checkpoints = checkpoints
        self._actions = [*do_steps, *exchange]
        self._do_steps = do_steps
        self._instances = instances
        timers = {instance.name: i for i, instance in enumerate(instances)}
        self._calls = [action.native for action in self._actions]
        self._structs = (_Action * len(self._actions))(
            *(_action(action.native, timers[action.instance]) for action in self._actions))
        self._plan = _Plan(actions=self._structs, steps=len(do_steps), exchange=len(exchange))
        self._columns = None
        if recorder is not None:
            sources = recorder.reader.sources
            self._columns = (_Columns * len(sources))(*(
                _Columns(live=live.ctypes.data, index=None if index is None else index.ctypes.data,
                         count=live.size if index is None else index.size, itemsize=live.itemsize)
                for live, index in sources))
            self._sources = sources   # the index arrays live as long as the plan
            self._plan.columns, self._plan.groups = self._columns, len(sources)
        self._ended = (c_uint8 * max(len(do_steps), 1))()
        self._timed = timed
        self._seconds = (c_double * len(instances))()
        self._counts = (c_int64 * len(instances))()
        self._run = _Run(slice_ns=int(SLICE * 1e9), ended=self._ended)
        # two threads: the exchange's gets (before its sets; -1: the exchange is not Jacobi's, the
        # main thread makes it), and per instance the thread that calls it, balanced by the time
        # its calls took in the first stretch (on one thread, BALANCE_STEPS)
        self._gets = gets
        self._owner: Any = None
        if timed or gets is not None:
            self._run.seconds, self._run.calls = self._seconds, self._counts
        self.failed: Callable | None = None
        self.k = 0
        self.steps_run = self.parallel_steps = 0
        self.calls = 0

    def timing_cost(self) -> float:
        """Seconds the C's timing adds to a call outside the interval it measures."""
        return _timing_cost()

    def room(self) -> int | None:
        """Rows free in the recorder's chunk (None: no recorder)."""
        return None if self.recorder is None else self.recorder.room()

    def run(self, k: int, stop_step: int, t0: float, h: float, ending: list) -> int:
        """Steps from k up to at most ``stop_step``, for one stretch; returns the steps done then.

        An FMI 3.0 FMU that asks to end the simulation after a completed step is appended to
        ``ending`` (as the Python loop's doStep does). Needs the recorder to have room (``room() > 0``).

        Raises
        ------
        FMICallException
            A call returned discard, error or fatal (:attr:`failed` the action, :attr:`k` the steps done).
        CosimulationError
            An fmi3DoStep asked for event mode or returned early.
        """
        run, plan = self._run, self._plan
        if self._gets is not None and self._owner is None:   # measure the FMUs for the balance over a few steps
            stop_step = min(stop_step, k + BALANCE_STEPS)
        run.k, run.stop_step, run.t0, run.h = k, stop_step, t0, h
        recorder = self.recorder
        first = 0
        if recorder is not None:
            times, buffers, first = recorder.free_rows()
            plan.time = times.ctypes.data
            for columns, buffer in zip(self._columns, buffers):
                columns.rows = buffer.ctypes.data
            run.row, run.rows = first, first + recorder.room()
        self.failed = None
        parallel = self._owner is not None
        try:
            if parallel:
                code = self._library.cloop_run_parallel(ctypes.byref(plan), ctypes.byref(run), self._gets)
            else:
                code = self._library.cloop_run(ctypes.byref(plan), ctypes.byref(run))
                if self._gets is not None:
                    self._balance()
        finally:
            self.k = run.k
            self.steps_run += run.k - k
            if self._owner is not None and parallel:
                self.parallel_steps += run.k - k
            written = run.row - first if recorder is not None else 0
            if written:   # a row a completed step: the last one is of step k + written
                recorder.filled(written, k + written, t0 + (k + written) * h)
            if self._timed:
                self._gather_timing()
            elif self._gets is not None:   # measured for the balance only
                for i in range(len(self._instances)):
                    self._seconds[i], self._counts[i] = 0.0, 0
        if code == ENDING:
            ending.extend(self._do_steps[i].instance for i in range(plan.steps) if self._ended[i])
        elif code == FAILED:
            self.failed = self._actions[run.action]
            raise FMICallException(function=self.failed.function, status=run.status)
        elif code == REFUSED:
            self.failed = self._actions[run.action]
            raise self._calls[run.action].refusal(t0 + run.k * h)
        return run.k

    @property
    def threads(self) -> int:
        """The threads that call the FMUs (2 once the first stretch has balanced them)."""
        return 1 if self._owner is None else 2

    def _balance(self) -> None:
        """Each instance to the thread with less work so far, the costliest first (LPT)."""
        load, owner = [0.0, 0.0], (c_uint8 * len(self._instances))()
        for i in sorted(range(len(self._instances)), key=lambda i: -self._seconds[i]):
            thread = 0 if load[0] <= load[1] else 1
            owner[i] = thread
            load[thread] += self._seconds[i]
        self._owner = self._run.owner = owner
        logger.debug("two threads call the FMUs: %s", ", ".join(
            f"{instance.name} on {'main' if owner[i] == 0 else 'worker'}"
            for i, instance in enumerate(self._instances)))
        if not self._timed:
            self._run.seconds, self._run.calls = None, None

    def _gather_timing(self) -> None:
        for i, instance in enumerate(self._instances):
            instance.timer.seconds += self._seconds[i]
            instance.timer.calls += self._counts[i]
            self.calls += self._counts[i]
            self._seconds[i], self._counts[i] = 0.0, 0

