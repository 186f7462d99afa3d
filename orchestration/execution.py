"""The co-simulation master: load FMI 2.0 co-simulation FMUs with fmpy, initialize, step.

An :class:`Execution` owns the FMU instances of a :class:`~orchestration.system.System`. It

1. extracts and loads every FMU (``fmpy.fmi2.FMU2Slave``, one extraction per instance), with
   a logger callback per instance that collects the FMU's messages;
2. initializes: instantiate, setup experiment, apply the start values, enter initialization
   mode, propagate the initial outputs in dependency order, exit initialization mode;
3. at every communication point t_k = t0 + k*h (computed, never accumulated) runs the
   algorithm's data exchange, tells the observers, and steps every FMU from t_k to t_k + h.

Performance: value references are resolved once; each batch of the exchange is compiled into
one ``fmi2Get*``/``fmi2Set*`` call per type on preallocated ctypes/numpy buffers (the values of
all read variables live in one numpy array per type, :class:`Signals`), so a step does no
per-variable Python work. With ``timing=True`` the time spent inside FMU calls is accumulated
per instance (:meth:`Execution.timing`).

Faults: an FMU call returning discard, error or fatal raises
:class:`~orchestration.errors.CosimulationError` (instance, FMI function, time, log messages).
Whatever ends a run (a fault, an observer's error, ``KeyboardInterrupt``), the observers are
told (a recorder with a path writes its rows), then every instance is terminated (where FMI
allows it: not after error or fatal) and freed. The one exception is an FMU that returned
fmi2Fatal: FMI 2.0 allows no further call to any of its instances, not even
fmi2FreeInstance, so they are left loaded (and a warning says so).
"""

from __future__ import annotations

import collections
import contextlib
import itertools
import logging
import math
import shutil
import signal
import threading
import time as _time
import weakref
from ctypes import POINTER, byref, c_char_p, c_double, c_int, c_uint, cast
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import Any, Callable, Iterable, Sequence

import numpy as np
import fmpy
from fmpy import calloc, free
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
    fmi2True,
)

from .algorithms import Algorithm, Network, Transfer, make_algorithm
from .errors import CosimulationError, OrchestrationError
from .observers import Observer, ProgressObserver, TimeSeriesRecorder
from .system import RefLike, System, VariableRef

logger = logging.getLogger(__name__)
fmu_logger = logging.getLogger(__name__ + ".fmu")

#: FMI type -> storage of its values (Enumerations use the Integer functions).
STORAGE = {
    "Real": "Real", "Integer": "Integer", "Enumeration": "Integer", "Boolean": "Boolean", "String": "String",
}
_NUMPY = {"Real": np.float64, "Integer": np.int32, "Boolean": np.int32}
_CTYPE = {"Real": c_double, "Integer": c_int, "Boolean": c_int}
_STATUS_LEVEL = {0: logging.DEBUG, 1: logging.WARNING, 2: logging.WARNING, 3: logging.ERROR, 4: logging.ERROR}
_STATUS_NAME = {0: "ok", 1: "warning", 2: "discard", 3: "error", 4: "fatal", 5: "pending"}


class Signals:
    """The values exchanged at the last communication point, one numpy array per type.

    Every variable the execution reads (connected outputs and observed variables) has a slot
    in the array of its storage type (``"Real"`` float64, ``"Integer"`` int32 (also
    Enumerations), ``"Boolean"`` int32 0/1, ``"String"`` object). Observers look up slots once
    and then read the arrays directly.
    """

    def __init__(self, system: System, refs: Iterable[VariableRef]):
        self._slots: dict[VariableRef, tuple[str, int]] = {}
        counts = dict.fromkeys(("Real", "Integer", "Boolean", "String"), 0)
        for ref in refs:
            if ref in self._slots:
                continue
            storage = STORAGE[system.variable(ref).type]
            self._slots[ref] = (storage, counts[storage])
            counts[storage] += 1
        self.arrays: dict[str, np.ndarray] = {
            s: (np.zeros(n, dtype=_NUMPY[s]) if s in _NUMPY else np.full(n, "", dtype=object))
            for s, n in counts.items()
        }

    def __contains__(self, ref: RefLike) -> bool:
        return VariableRef.parse(ref) in self._slots

    def slot(self, ref: RefLike) -> tuple[str, int]:
        """``(storage, index)`` of a read variable."""
        ref = VariableRef.parse(ref)
        try:
            return self._slots[ref]
        except KeyError:
            raise KeyError(f"{ref} is not read by this execution (record it with an observer)") from None

    def value(self, ref: RefLike) -> Any:
        """The current value of a read variable, as a Python float, int, bool or str."""
        storage, index = self.slot(ref)
        value = self.arrays[storage][index]
        if storage == "Boolean":
            return bool(value)
        return value if storage == "String" else value.item()


@dataclass
class TimingReport:
    """Where the time of the runs went (``Execution(..., timing=True)``).

    Attributes
    ----------
    steps : int
        Communication steps done by ``run``.
    wall : float
        Seconds spent in ``run`` (stepping, exchange, observers).
    fmu : dict
        Instance -> seconds inside its FMI calls (doStep, get, set; fmpy's thin call layer
        included).
    calls : dict
        Instance -> number of FMI calls timed.
    """

    steps: int
    wall: float
    fmu: dict[str, float]
    calls: dict[str, int]

    @property
    def master(self) -> float:
        """Seconds the master spent outside FMU calls (exchange bookkeeping, observers)."""
        return self.wall - sum(self.fmu.values())

    def per_step_us(self, seconds: float) -> float:
        return 1e6 * seconds / self.steps if self.steps else math.nan

    def __str__(self) -> str:
        lines = [f"{'':20s} {'seconds':>10s} {'share':>7s} {'us/step':>10s} {'calls/step':>11s}"]
        wall = self.wall or math.nan
        for name, seconds in self.fmu.items():
            calls = self.calls[name] / self.steps if self.steps else math.nan
            lines.append(
                f"{name:20s} {seconds:10.4f} {100 * seconds / wall:6.1f}% "
                f"{self.per_step_us(seconds):10.2f} {calls:11.1f}"
            )
        lines.append(
            f"{'master (own time)':20s} {self.master:10.4f} {100 * self.master / wall:6.1f}% "
            f"{self.per_step_us(self.master):10.2f}"
        )
        lines.append(f"{'total':20s} {self.wall:10.4f} {100.0:6.1f}% {self.per_step_us(self.wall):10.2f}")
        return "\n".join(lines)


class _Timer:
    """Accumulates seconds and calls spent in an instance's FMI calls."""

    __slots__ = ("seconds", "calls")

    def __init__(self):
        self.reset()

    def reset(self) -> None:
        self.seconds = 0.0
        self.calls = 0


def _timed(function: Callable, timer: _Timer) -> Callable:
    clock = _time.perf_counter

    def call(*args):
        start = clock()
        try:
            return function(*args)
        finally:
            timer.seconds += clock() - start
            timer.calls += 1

    return call


def _pointer(array: np.ndarray, offset: int, ctype) -> Any:
    """A ctypes pointer to ``array[offset]`` (the array must outlive the pointer)."""
    return cast(array.ctypes.data + offset * array.itemsize, POINTER(ctype))


def _tag(action: Callable, instance: str, function: str) -> Callable:
    """Label a compiled action with its instance and FMI function, for error reports."""
    action.instance = instance
    action.function = function
    return action


def _contiguous(slots: Sequence[int]) -> bool:
    return all(b == a + 1 for a, b in zip(slots, slots[1:]))


# fmpy's logger proxy (which formats the variadic message in C) forwards to ONE global Python
# callback, so the instances cannot each have their own: a single dispatcher routes every
# message by the componentEnvironment given to fmi2Instantiate.
_LOG_TARGETS: "weakref.WeakValueDictionary[int, _Instance]" = weakref.WeakValueDictionary()
_ENVIRONMENTS = itertools.count(1)


def _dispatch_log(environment, instance_name, status, category, message) -> None:
    try:  # never let an exception cross the C boundary
        instance = _LOG_TARGETS.get(environment or 0)
        if instance is not None:
            instance.log(status, category, message)
        else:
            name = instance_name.decode("utf-8", "replace") if instance_name else "?"
            text = message.decode("utf-8", "replace") if message else ""
            level = _STATUS_LEVEL.get(status, logging.ERROR)
            fmu_logger.log(level, "%s: [%s] %s", name, _STATUS_NAME.get(status, status), text)
    except Exception:
        pass


_LOGGER = fmi2CallbackLoggerTYPE(_dispatch_log)
FMI2_FATAL = 4
_ABANDONED: list = []  # instances that returned fmi2Fatal: never called again, kept alive


class _Instance:
    """One FMU instance: its fmpy object, extraction directory, log messages and FMI state."""

    def __init__(self, component, message_limit: int):
        self.name = component.name
        self.component = component
        self.messages: collections.deque[str] = collections.deque(maxlen=message_limit)
        self.fmu: FMU2Slave | None = None
        self.unzipdir: str | None = None
        self.owns_unzipdir = False
        self.instantiated = False
        self.initialized = False  # exitInitializationMode succeeded: fmi2Terminate is allowed
        self.failed_status: int | None = None
        self.timer = _Timer()
        self.callbacks = None
        self.environment = next(_ENVIRONMENTS)

    def log(self, status: int, category: bytes | None, message: bytes | None) -> None:
        text = message.decode("utf-8", "replace") if message else ""
        cat = category.decode("utf-8", "replace") if category else ""
        label = _STATUS_NAME.get(status, str(status))
        self.messages.append(f"[{label}] {cat + ': ' if cat else ''}{text}")
        fmu_logger.log(_STATUS_LEVEL.get(status, logging.ERROR), "%s: [%s] %s", self.name, label, text)

    def load(self) -> None:
        md = self.component.model_description
        path = Path(self.component.fmu_path)
        if path.is_dir():
            self.unzipdir = str(path)
        else:
            self.unzipdir = fmpy.extract(str(path))
            self.owns_unzipdir = True
        self.fmu = FMU2Slave(
            guid=md.guid,
            unzipDirectory=self.unzipdir,
            modelIdentifier=md.coSimulation.modelIdentifier,
            instanceName=self.name,
        )

    def instantiate(self, logging_on: bool) -> None:
        callbacks = fmi2CallbackFunctions()
        callbacks.logger = _LOGGER
        callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        callbacks.componentEnvironment = self.environment  # routes the FMU's messages here
        _LOG_TARGETS[self.environment] = self
        try:
            from fmpy.logging import addLoggerProxy  # formats the variadic message in C

            addLoggerProxy(byref(callbacks))
        except Exception as exc:  # pragma: no cover - platform without the proxy
            logger.warning("fmpy's logger proxy is unavailable (%s): FMU messages are not formatted", exc)
        self.callbacks = callbacks  # the FMU keeps a pointer to it: keep it alive
        self.fmu.instantiate(visible=False, callbacks=callbacks, loggingOn=logging_on)
        self.instantiated = True

    def close(self) -> None:
        """Terminate (when FMI allows it) and free the instance, unload the library, clean up."""
        fmu, self.fmu = self.fmu, None
        if fmu is None:
            self._remove_unzipdir()
            return
        if self.failed_status == FMI2_FATAL:
            # FMI 2.0, 2.1.3: after fmi2Fatal "it is not possible to call any other function for
            # any of the FMU instances". (pythonfmu 0.7.0 would also release its Python objects a
            # second time in fmi2FreeInstance and corrupt the interpreter.) Keep it loaded.
            logger.warning(
                "instance '%s' returned fmi2Fatal: FMI 2.0 allows no further call, so it is "
                "neither terminated nor freed", self.name,
            )
            _ABANDONED.append((fmu, self.callbacks))
            _LOG_TARGETS.pop(self.environment, None)
            self.instantiated = self.initialized = False
            self._remove_unzipdir()
            return
        try:
            if self.initialized and (self.failed_status is None or self.failed_status <= 2):
                fmu.terminate()
        except Exception as exc:
            logger.warning("instance '%s': fmi2Terminate failed: %s", self.name, exc)
        try:
            if self.instantiated:
                fmu.freeInstance()  # fmi2FreeInstance, then unloads the shared library
            else:
                fmu.freeLibrary()
        except Exception as exc:
            logger.warning("instance '%s': freeing failed: %s", self.name, exc)
        finally:
            self.instantiated = self.initialized = False
            _LOG_TARGETS.pop(self.environment, None)
            self._remove_unzipdir()

    def _remove_unzipdir(self) -> None:
        if self.owns_unzipdir and self.unzipdir:
            shutil.rmtree(self.unzipdir, ignore_errors=True)
            self.unzipdir = None


@contextlib.contextmanager
def _deferred_interrupt():
    """Turn the first Ctrl-C into a flag that the run loop checks at each communication point.

    A KeyboardInterrupt raised while an FMU runs Python code (pythonfmu) would surface inside
    the FMU, which then returns fmi2Fatal and may not even be freed. So, in the main thread
    and only if SIGINT has Python's default handler, the first Ctrl-C just sets the flag (the
    run stops cleanly at the next communication point); a second one interrupts at once.
    """
    interrupted: list[bool] = []
    use = threading.current_thread() is threading.main_thread() and (
        signal.getsignal(signal.SIGINT) is signal.default_int_handler
    )
    if not use:
        yield interrupted
        return

    def handler(signum, frame):
        if interrupted:
            raise KeyboardInterrupt
        interrupted.append(True)
        logger.warning("interrupted: stopping at the next communication point (Ctrl-C again to stop now)")

    signal.signal(signal.SIGINT, handler)
    try:
        yield interrupted
        if interrupted:  # during initialization or the last step
            raise KeyboardInterrupt
    finally:
        signal.signal(signal.SIGINT, signal.default_int_handler)


def _close_all(instances: Sequence[_Instance]) -> None:
    """Close every instance, even if closing one is interrupted (the first interrupt is re-raised)."""
    interrupt = None
    for instance in reversed(instances):
        try:
            instance.close()
        except BaseException as exc:  # KeyboardInterrupt while freeing: free the others first
            interrupt = interrupt or exc
    if interrupt is not None:
        raise interrupt


_GET = {"Real": "fmi2GetReal", "Integer": "fmi2GetInteger", "Boolean": "fmi2GetBoolean", "String": "fmi2GetString"}
_SET = {"Real": "fmi2SetReal", "Integer": "fmi2SetInteger", "Boolean": "fmi2SetBoolean", "String": "fmi2SetString"}


class Execution:
    """Run a :class:`~orchestration.system.System` of FMI 2.0 co-simulation FMUs.

    Parameters
    ----------
    system : System
        The instances, start values and connections.
    start : float, optional
        Start time t0 (default 0).
    step : float, optional
        Fixed communication step h > 0 (default 1e-3); t_k = t0 + k*h.
    algorithm : {"gauss-seidel", "jacobi"} or Algorithm, optional
        How values are exchanged at each communication point (default Gauss-Seidel).
    observers : sequence of Observer, optional
        Default: a single :class:`~orchestration.observers.TimeSeriesRecorder` of all outputs.
    timing : bool, optional
        Accumulate the time spent inside each instance's FMI calls (see :meth:`timing`).
    logging_on : bool, optional
        ``loggingOn`` passed to fmi2Instantiate (default True: some FMUs, pythonfmu's among
        them, forward no message at all, errors included, when it is off).
    message_limit : int, optional
        How many recent log messages are kept per instance for error reports.

    Raises
    ------
    AlgebraicLoopError
        If the algorithm cannot order the direct-feedthrough graph (raised here, before any
        FMU is loaded).
    SystemDescriptionError
        If an observer names an unknown variable.

    Notes
    -----
    Use it as a context manager, or call :meth:`close`: the FMUs stay loaded between runs so
    that ``run`` can be called again with a later stop time. A failed run closes them at once.

    Examples
    --------
    >>> with Execution(system, step=1e-3) as execution:      # doctest: +SKIP
    ...     result = execution.run(6.0)
    """

    def __init__(
        self,
        system: System,
        start: float = 0.0,
        step: float = 1e-3,
        algorithm: str | Algorithm = "gauss-seidel",
        observers: Sequence[Observer] | None = None,
        *,
        timing: bool = False,
        logging_on: bool = True,
        message_limit: int = 50,
    ):
        start, step = float(start), float(step)
        if not math.isfinite(start):
            raise ValueError(f"start time must be finite, got {start!r}")
        if not (math.isfinite(step) and step > 0):
            raise ValueError(f"communication step must be finite and > 0, got {step!r}")
        self.system = system
        self.start = start
        self.step_size = step
        self.algorithm = make_algorithm(algorithm)
        self.observers: list[Observer] = list(observers) if observers is not None else [TimeSeriesRecorder()]
        self.timing_enabled = timing
        self.logging_on = logging_on

        observed: list[VariableRef] = []
        for observer in self.observers:
            for ref in observer.variables(system):
                ref = VariableRef.parse(ref)
                system.variable(ref)  # SystemDescriptionError if unknown
                observed.append(ref)
        self.network = Network.from_system(system, observed)
        self._start_values = system.start_values  # a snapshot, like the network
        self.algorithm.setup(self.network)
        self._init_transfers = list(self.algorithm.initialization_transfers())
        self._step_transfers = list(self.algorithm.communication_transfers())
        # slots follow the order of the per-step reads, so each read batch fills a contiguous
        # range of the value array and is read straight into it
        ordered = [VariableRef(t.instance, n) for t in self._step_transfers if t.kind == "get" for n in t.names]
        self.signals = Signals(system, ordered + list(self.network.reads))

        unconnected = system.unconnected_inputs()
        if unconnected:
            logger.warning(
                "%d unconnected input(s) keep their start values: %s",
                len(unconnected),
                ", ".join(map(str, unconnected)),
            )
        self._instances = {c.name: _Instance(c, message_limit) for c in system.components()}
        self._finalizer = weakref.finalize(self, _close_all, list(self._instances.values()))
        self._state = "created"
        self._k = 0
        self._wall = 0.0
        self._steps_run = 0
        self._do_steps: list[Callable] = []
        self._exchange: list[Callable] = []

    # ------------------------------------------------------------------ properties
    @property
    def time(self) -> float:
        """The current communication point t_k = t0 + k*h."""
        return self.start + self._k * self.step_size

    @property
    def step_count(self) -> int:
        """k, the number of communication steps done."""
        return self._k

    @property
    def initialized(self) -> bool:
        return self._state == "initialized"

    @property
    def closed(self) -> bool:
        return self._state == "closed"

    def value(self, ref: RefLike) -> Any:
        """The value of a read variable at the current communication point."""
        return self.signals.value(ref)

    def messages(self, instance: str) -> list[str]:
        """The last log messages of an instance."""
        return list(self._instances[instance].messages)

    def recorder(self) -> TimeSeriesRecorder | None:
        """The first :class:`TimeSeriesRecorder` among the observers, if any."""
        return next((o for o in self.observers if isinstance(o, TimeSeriesRecorder)), None)

    def result(self) -> np.ndarray | None:
        """The structured array of :meth:`recorder` (None without a recorder)."""
        recorder = self.recorder()
        return None if recorder is None else recorder.result()

    # ------------------------------------------------------------------ life cycle
    def __enter__(self) -> "Execution":
        return self

    def __exit__(self, *exc_info) -> None:
        self.close()

    def close(self) -> None:
        """Terminate and free every instance (idempotent)."""
        self._state = "closed"
        self._finalizer()

    def initialize(self, stop: float | None = None) -> None:
        """Load, instantiate and initialize every FMU; exchange and record the values at t0.

        Parameters
        ----------
        stop : float, optional
            Passed to fmi2SetupExperiment as the stop time.

        Raises
        ------
        CosimulationError
            If an FMU call fails; every instance is then freed.
        """
        if self._state != "created":
            raise OrchestrationError(f"cannot initialize an execution that is {self._state}")
        t0 = self.start
        instances = list(self._instances.values())
        try:
            for instance in instances:
                self._guard(instance, "loading the FMU", instance.load)
            for instance in instances:
                self._guard(instance, "fmi2Instantiate", instance.instantiate, self.logging_on)
            for instance in instances:
                fmu = instance.fmu
                self._guard(instance, "fmi2SetupExperiment", fmu.setupExperiment, None, t0, stop)
            self._apply_start_values()
            for instance in instances:
                self._guard(instance, "fmi2EnterInitializationMode", instance.fmu.enterInitializationMode)
            for action in self._compile(self._init_transfers, timed=False):
                self._guard_action(action)
            for instance in instances:
                self._guard(instance, "fmi2ExitInitializationMode", instance.fmu.exitInitializationMode)
                instance.initialized = True
            self._exchange = self._compile(self._step_transfers, timed=self.timing_enabled)
            self._do_steps = self._compile_do_steps(timed=self.timing_enabled)
            for action in self._exchange:
                self._guard_action(action)
            self._state = "initialized"
            for observer in self.observers:
                observer.simulation_initialized(self)
            for observer in self.observers:
                observer.communication_point(0, t0)
            for instance in instances:
                instance.timer.reset()  # time the runs, not the initialization
        except BaseException:
            self.close()
            raise
        logger.info(
            "initialized %d instance(s) at t0=%g with %s, h=%g",
            len(instances), t0, self.algorithm.name, self.step_size,
        )

    def run(self, stop: float) -> np.ndarray | None:
        """Advance to the last communication point t0 + k*h <= stop (within 1e-9 h).

        Initializes first if needed. May be called again with a later ``stop``.

        Parameters
        ----------
        stop : float
            Stop time.

        Returns
        -------
        numpy structured array or None
            :meth:`result`: every recorded communication point so far, t0 included.

        Raises
        ------
        CosimulationError
            An FMU call failed. The observers are told (a recorder with a path writes the
            rows recorded so far) and every instance is freed; likewise for any other
            exception, ``KeyboardInterrupt`` included, which is re-raised.
        """
        if self._state == "closed":
            raise OrchestrationError("the execution is closed")
        stop = float(stop)
        stop_step = self._step_index(stop)
        if stop_step < self._k:
            raise ValueError(f"stop={stop!r} is before the current time {self.time!r}")
        error: BaseException | None = None
        try:
            with _deferred_interrupt() as interrupted:
                if self._state == "created":
                    self.initialize(stop)
                for observer in self.observers:
                    observer.run_started(self, stop_step)
                wall = _time.perf_counter()
                first = self._k
                try:
                    self._advance(stop_step, interrupted)
                finally:
                    self._wall += _time.perf_counter() - wall
                    self._steps_run += self._k - first
        except BaseException as exc:
            error = exc
            raise
        finally:
            self._finish(error)
        return self.result()

    def _finish(self, error: BaseException | None) -> None:
        failure = None
        try:
            for observer in self.observers:
                try:
                    observer.run_finished(self, error)
                except Exception as exc:
                    if error is None and failure is None:
                        failure = exc
                    logger.exception("observer %r failed at the end of the run", observer)
        finally:
            if error is not None or failure is not None:
                self.close()
        if failure is not None:
            raise failure

    def _step_index(self, stop: float) -> int:
        ratio = (stop - self.start) / self.step_size
        n = round(ratio)
        if abs(ratio - n) <= 1e-9 * max(1.0, abs(ratio)):
            return int(n)
        n = math.floor(ratio)
        logger.warning(
            "stop=%r is not t0 + k*h; the run ends at the last communication point %r",
            stop, self.start + n * self.step_size,
        )
        return int(n)

    def _advance(self, stop_step: int, interrupted: list) -> None:
        """The hot loop: step every FMU, exchange, notify; FMI failures become CosimulationError.

        ``interrupted`` becomes non-empty on Ctrl-C (see :func:`_deferred_interrupt`): the
        loop then stops at the communication point it has reached, between FMU calls.
        """
        t0, h = self.start, self.step_size
        do_steps, exchange = self._do_steps, self._exchange
        notify = [o.communication_point for o in self.observers]
        k = self._k
        t = t0 + k * h
        action = None
        try:
            while k < stop_step:
                if interrupted:
                    raise KeyboardInterrupt
                for action in do_steps:
                    action(t, h, fmi2True)
                k += 1
                t = t0 + k * h
                for action in exchange:
                    action()
                self._k = k
                for callback in notify:
                    callback(k, t)
        except FMICallException as exc:
            self._k = k
            raise self._fault(action, exc, t) from exc
        finally:
            self._k = k

    # ------------------------------------------------------------------ faults
    def _failed(self, instance: _Instance, status: int) -> None:
        instance.failed_status = status
        if status == FMI2_FATAL:  # "corrupted for all FMU instances": every instance of that FMU
            guid = instance.component.model_description.guid
            for other in self._instances.values():
                if other.component.model_description.guid == guid:
                    other.failed_status = FMI2_FATAL

    def _fault(self, action, exc: FMICallException, t: float | None) -> CosimulationError:
        name = getattr(action, "instance", "?")
        instance = self._instances.get(name)
        if instance is not None:
            self._failed(instance, exc.status)
        messages = list(instance.messages) if instance is not None else []
        function = exc.function or getattr(action, "function", "?")
        return CosimulationError(name, function, t, messages, status=exc.status)

    def _guard(self, instance: _Instance, function: str, call: Callable, *args) -> Any:
        """Call outside the hot loop, turning a failure into a CosimulationError of ``instance``."""
        try:
            return call(*args)
        except FMICallException as exc:
            self._failed(instance, exc.status)
            raise CosimulationError(
                instance.name, exc.function, self.time, list(instance.messages), status=exc.status
            ) from exc
        except (OrchestrationError, KeyboardInterrupt):
            raise
        except Exception as exc:  # fmpy raises bare Exceptions (instantiate, library loading)
            raise CosimulationError(
                instance.name, function, self.time, list(instance.messages), detail=str(exc)
            ) from exc

    def _guard_action(self, action: Callable) -> None:
        try:
            action()
        except FMICallException as exc:
            raise self._fault(action, exc, self.time) from exc

    # ------------------------------------------------------------------ compilation
    def _apply_start_values(self) -> None:
        grouped: dict[tuple[str, str], tuple[list[int], list[Any]]] = {}
        for ref, value in self._start_values.items():
            variable = self.system.variable(ref)
            vrs, values = grouped.setdefault((ref.instance, STORAGE[variable.type]), ([], []))
            vrs.append(variable.valueReference)
            values.append(value)
        setters = {"Real": "setReal", "Integer": "setInteger", "Boolean": "setBoolean", "String": "setString"}
        for (name, storage), (vrs, values) in grouped.items():
            instance = self._instances[name]
            setter = getattr(instance.fmu, setters[storage])
            self._guard(instance, _SET[storage], setter, vrs, values)

    def _compile(self, transfers: Sequence[Transfer], timed: bool) -> list[Callable]:
        """Turn transfers into argument-less callables: one FMI call per transfer and type."""
        actions: list[Callable] = []
        for transfer in transfers:
            instance = self._instances[transfer.instance]
            by_storage: dict[str, list[tuple[str, Any]]] = {}
            for name in transfer.names:
                variable = instance.component.variables[name]
                by_storage.setdefault(STORAGE[variable.type], []).append((name, variable))
            for storage, members in by_storage.items():
                if transfer.kind == "get":
                    action = self._compile_get(instance, storage, members, timed)
                else:
                    action = self._compile_set(instance, storage, members, timed)
                actions.append(_tag(action, instance.name, (_GET if transfer.kind == "get" else _SET)[storage]))
        return actions

    def _fmi(self, instance: _Instance, function: str, timed: bool) -> Callable:
        call = getattr(instance.fmu, function)
        return _timed(call, instance.timer) if timed else call

    def _compile_get(self, instance: _Instance, storage: str, members, timed: bool) -> Callable:
        values = self.signals.arrays[storage]
        slots = [self.signals.slot(VariableRef(instance.name, name))[1] for name, _ in members]
        n = len(members)
        vrs = (c_uint * n)(*(v.valueReference for _, v in members))
        get = self._fmi(instance, _GET[storage], timed)
        component = instance.fmu.component
        if storage == "String":
            buffer = (c_char_p * n)()

            def get_strings():
                get(component, vrs, n, buffer)
                for slot, text in zip(slots, buffer):
                    values[slot] = (text or b"").decode("utf-8")

            return get_strings
        if _contiguous(slots):  # read straight into the value array
            return partial(get, component, vrs, n, _pointer(values, slots[0], _CTYPE[storage]))
        buffer = np.zeros(n, dtype=values.dtype)
        pointer = _pointer(buffer, 0, _CTYPE[storage])
        index = np.asarray(slots, dtype=np.intp)

        def get_scattered():
            get(component, vrs, n, pointer)
            values[index] = buffer

        return get_scattered

    def _compile_set(self, instance: _Instance, storage: str, members, timed: bool) -> Callable:
        values = self.signals.arrays[storage]
        pairs = []
        for name, variable in members:
            source = self.network.sources[VariableRef(instance.name, name)]
            pairs.append((self.signals.slot(source)[1], variable.valueReference))
        pairs.sort()  # by source slot: sources read in one batch become one contiguous range
        slots = [slot for slot, _ in pairs]
        n = len(pairs)
        vrs = (c_uint * n)(*(vr for _, vr in pairs))
        set_ = self._fmi(instance, _SET[storage], timed)
        component = instance.fmu.component
        if storage == "String":
            buffer = (c_char_p * n)()

            def set_strings():
                buffer[:] = [values[slot].encode("utf-8") for slot in slots]
                set_(component, vrs, n, buffer)

            return set_strings
        if _contiguous(slots):  # set straight from the value array
            return partial(set_, component, vrs, n, _pointer(values, slots[0], _CTYPE[storage]))
        buffer = np.zeros(n, dtype=values.dtype)
        pointer = _pointer(buffer, 0, _CTYPE[storage])
        index = np.asarray(slots, dtype=np.intp)
        take = np.take

        def set_gathered():
            take(values, index, out=buffer)
            set_(component, vrs, n, pointer)

        return set_gathered

    def _compile_do_steps(self, timed: bool) -> list[Callable]:
        actions = []
        for instance in self._instances.values():
            action = partial(self._fmi(instance, "fmi2DoStep", timed), instance.fmu.component)
            actions.append(_tag(action, instance.name, "fmi2DoStep"))
        return actions

    # ------------------------------------------------------------------ timing
    def timing(self) -> TimingReport:
        """Time spent in FMU calls per instance vs the master's own time, over all runs.

        Raises
        ------
        OrchestrationError
            If the execution was not created with ``timing=True``.
        """
        if not self.timing_enabled:
            raise OrchestrationError("timing is off: create the Execution with timing=True")
        return TimingReport(
            steps=self._steps_run,
            wall=self._wall,
            fmu={name: i.timer.seconds for name, i in self._instances.items()},
            calls={name: i.timer.calls for name, i in self._instances.items()},
        )

    def __repr__(self) -> str:
        return (
            f"Execution({self.system!r}, start={self.start}, step={self.step_size}, "
            f"algorithm={self.algorithm.name!r}, t={self.time}, state={self._state!r})"
        )


def simulate(
    system: System,
    stop: float,
    *,
    start: float = 0.0,
    step: float = 1e-3,
    algorithm: str | Algorithm = "gauss-seidel",
    variables: Sequence[RefLike] | None = None,
    result_path=None,
    progress: bool | None = None,
    observers: Sequence[Observer] = (),
) -> np.ndarray:
    """Run ``system`` from ``start`` to ``stop`` and return the recorded result.

    Parameters
    ----------
    system : System
    stop : float
    start, step : float, optional
        t0 and the communication step h.
    algorithm : {"gauss-seidel", "jacobi"} or Algorithm, optional
    variables : sequence of str, optional
        Columns to record (default: all outputs).
    result_path : path-like, optional
        CSV result file, written even if the run fails.
    progress : bool, optional
        Progress bar (default: when stdout is a terminal).
    observers : sequence of Observer, optional
        Further observers.

    Returns
    -------
    numpy structured array
        ``time`` then ``instance.variable`` fields, one row per communication point.
    """
    recorder = TimeSeriesRecorder(variables, path=result_path)
    with Execution(
        system, start, step, algorithm, [recorder, ProgressObserver(enabled=progress), *observers]
    ) as execution:
        execution.run(stop)
    return recorder.result()
