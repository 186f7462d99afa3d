"""The shared base of the FMU adapters: variables from a table, checks at the FMI boundary.

A concrete FMU is a thin subclass of :class:`AdapterSlave` that declares its interface as a
table of :class:`fmus.variables.Variable` and delegates to a plain library (plant/,
controller/) through five hooks (six with tunable parameters). The base does everything FMI:
registering the variables, fast getters and setters, validation, time bookkeeping, the FMU
state, the log, and the modelDescription.xml (units, ModelStructure, capability flags; see
:meth:`AdapterSlave.to_xml`).

The contract for a concrete FMU
-------------------------------
Class attributes:

``variables``
    The table: a sequence of :class:`~fmus.variables.Variable` (vectors from
    :func:`~fmus.variables.vector` may be nested). Value references are the positions in the
    flattened table, 0-based. Defining ``variables`` makes the class a concrete FMU: the table
    and the hooks are checked when the class is created.
``description``
    One sentence for the modelDescription (optional but expected); ``author``, ``version``,
    ``license``, ``copyright`` likewise.
``model_identifier``
    Optional; defaults to the class name. It names the binary and the ``.fmu`` file.
``discard_on``
    Optional tuple of exception types that, raised by :meth:`advance`, end the step with
    fmi2Discard instead of fmi2Error (for example a force solve that did not converge:
    the master may restore a saved state and retry with a smaller step). Raising
    :class:`StepDiscarded` does the same.

Hooks (the base calls them; each may raise, see *Errors* below):

``setup_model(self) -> None``
    Build the library objects from the parameter values (read them with :meth:`get` and
    :meth:`get_vector`). Called once the parameters are known: when an output is read in
    Initialization Mode, and at ``fmi2ExitInitializationMode``; again if a parameter changed
    in between, so it must build everything afresh (idempotent).
``compute_outputs(self) -> None``
    Write every output for the current time, model state and inputs with :meth:`set` /
    :meth:`set_vector` (or straight into :attr:`values` by value reference). Called after
    :meth:`setup_model`, after every :meth:`advance` (or, with the class attribute
    ``outputs_after_step = False``, when an output is first read after the step), after
    :meth:`parameters_changed`, and before an output is read if an input it depends on
    (``depends_on``) changed since.
``advance(self, t: float, h: float) -> None``
    Advance the model from ``t`` to ``t + h`` with the current inputs held (read them from
    :attr:`values`; do not rely on :meth:`compute_outputs` having run since they changed).
    ``t`` is the FMU's own exact time (:attr:`time`); the library must not keep a clock of its
    own that could drift from it. ``h`` varies from step to step if the master varies it.
``get_model_state(self) -> object``
    The library's complete state (everything that influences later outputs: state vector,
    filter memory, random generator state, cached results...). Called only once
    :meth:`setup_model` has run. The base deep-copies what it gets, and stores it with its own
    part (time, all variable values, flags).
``set_model_state(self, state) -> None``
    Restore a state returned by :meth:`get_model_state` (the base passes a private deep copy).
    The base has already restored :attr:`values` and the time, and has called
    :meth:`setup_model` just before, so the library objects reflect the restored parameter
    values (a parameter may have changed since the state was saved).
    A get/step/set/step sequence must reproduce the outputs bit for bit.
``parameters_changed(self, names: tuple[str, ...]) -> None``
    Required only if the table has ``tunable`` parameters: apply the new values (already in
    :attr:`values`) between two steps. A table that declares a tunable parameter without
    this hook is rejected: tunable means the FMU really applies a change mid-run.

Helpers for the hooks: :meth:`get`, :meth:`get_vector`, :meth:`set`, :meth:`set_vector`,
:attr:`values` (the flat list, by value reference, for hot paths), :meth:`ref` and
:meth:`refs` (value references, resolve them once at class or setup level), :attr:`time`,
:attr:`start_time`, :attr:`stop_time`.

Errors
------
Nothing that reaches the FMI boundary raises: pythonfmu 0.7.0 turns every Python exception
into fmi2Fatal and drops its own reference to the instance. Instead a problem is logged with
its status (a message naming the variable, the value and the time) and *reported*: the FMU's
binary built by :mod:`fmus.builder` is a small shim around pythonfmu's that returns the
reported status (fmi2Error, fmi2Discard) from the very FMI call that caused it. Without the
shim (``build_fmu(status_shim=False)``, or a platform without a C compiler) only doStep can
fail visibly: the setters then return fmi2OK but reject the value and put the instance into
the error state, so the next doStep returns fmi2Discard with the message.

Once an error has been reported, the instance is in the error state (FMI 2.0, section 2.1.3):
every later doStep fails until fmi2SetFMUstate restores a state saved before, or fmi2Reset.
A discarded step leaves the time where it was, and the instance in the error state too (the
library may have advanced part of the way). An exception in a hook is an error (or a
discard, see ``discard_on``), logged with its message (and its traceback, unless it is a
ValueError or a discard: those name what was wrong); an output that is NaN or infinite,
or not a float, after a hook is an error too.

pythonfmu passes log messages to the master only if it instantiated the FMU with
``loggingOn=fmi2True`` (fmpy: ``instantiate(loggingOn=True)``, ``simulate_fmu(debug_logging=True)``):
a master that wants the messages must ask for them.
"""
from __future__ import annotations

import copy
import ctypes
import hashlib
import math
import os
import traceback
import uuid
from dataclasses import dataclass
from typing import Any, ClassVar, Sequence
from xml.etree.ElementTree import Element, SubElement, tostring

from pythonfmu import __version__ as _PYTHONFMU_VERSION
from pythonfmu.default_experiment import DefaultExperiment
from pythonfmu.enums import Fmi2Status
from pythonfmu.fmi2slave import Fmi2Slave
from pythonfmu.osutil import get_lib_extension, get_platform

from .variables import (BASE_UNITS, BOOLEAN, EXACT, FIXED, INPUT, INTEGER, OUTPUT, PARAMETER, REAL,
                        TUNABLE, Variable, base_unit, check_table, flatten)

__all__ = ["AdapterSlave", "StepDiscarded", "REPORT_SYMBOL"]

#: The function that the status shim exports (see fmus/status_shim.py).
REPORT_SYMBOL = "fmus_report_status"

_DISCARD, _ERROR = 2, 3  # fmi2Status values
_INSTANTIATED, _INITIALIZATION, _STEP, _TERMINATED = "Instantiated", "Initialization", "Step", "Terminated"
_HOOKS = ("setup_model", "compute_outputs", "advance", "get_model_state", "set_model_state")
_FMI_TYPES = {REAL: "Real", INTEGER: "Integer", BOOLEAN: "Boolean"}


class StepDiscarded(Exception):
    """Raised by :meth:`AdapterSlave.advance` to end the step with fmi2Discard."""


@dataclass(frozen=True)
class _Snapshot:
    """A complete FMU state (what fmi2GetFMUstate hands to the master)."""

    model_identifier: str
    time: float
    t_base: float
    h: float
    k: int
    start_time: float
    values: tuple
    dirty: bool
    needs_setup: bool
    model_ready: bool
    error: str | None
    model: Any


_reporters: dict[str, Any] = {}


def _status_reporter(resources: str | None, model_identifier: str):
    """The shim's report function for the FMU whose resources folder is ``resources``, or None."""
    if not resources:
        return None
    library = os.path.join(os.path.dirname(os.path.normpath(resources)), "binaries",
                           get_platform(), f"{model_identifier}.{get_lib_extension()}")
    if library not in _reporters:
        function = None
        if os.path.isfile(library):
            try:
                # The master has loaded this library already: dlopen returns the same handle.
                function = getattr(ctypes.CDLL(library), REPORT_SYMBOL)
                function.argtypes = (ctypes.c_int,)
                function.restype = None
            except (OSError, AttributeError):
                function = None  # pythonfmu's own binary (no shim): fall back, see module doc
        _reporters[library] = function
    return _reporters[library]


def _real(x: float) -> str:
    """A double as text that reads back bit for bit."""
    return repr(float(x))


class AdapterSlave(Fmi2Slave):
    """Base class of the FMU adapters (see the module docstring for the contract)."""

    variables: ClassVar[Sequence] = ()
    description: ClassVar[str | None] = None
    author: ClassVar[str | None] = None
    version: ClassVar[str | None] = None
    license: ClassVar[str | None] = None
    copyright: ClassVar[str | None] = None
    model_identifier: ClassVar[str] = ""
    default_experiment: ClassVar[DefaultExperiment] = DefaultExperiment(
        start_time=0.0, stop_time=6.0, step_size=1e-3)
    discard_on: ClassVar[tuple[type[BaseException], ...]] = ()
    #: Relative tolerance of the check that doStep's currentCommunicationPoint is the FMU's time.
    time_tolerance: ClassVar[float] = 1e-9
    #: False: doStep leaves the outputs to be computed when they are first read. For an FMU
    #: whose outputs depend on its inputs, which a master sets anew before reading them, the
    #: computation right after the step would be thrown away. ``advance`` must then itself
    #: detect what would make the step fail (the outputs' checks run at the read).
    outputs_after_step: ClassVar[bool] = True

    # Filled from the table by __init_subclass__.
    _table: ClassVar[tuple[Variable, ...] | None] = None

    # ------------------------------------------------------------------ class set-up

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        if "variables" not in cls.__dict__:
            return  # an intermediate base class, not an FMU
        missing = [h for h in _HOOKS if getattr(cls, h) is getattr(AdapterSlave, h)]
        if missing:
            raise TypeError(f"{cls.__name__} must implement the hooks {', '.join(missing)}")
        if "model_identifier" not in cls.__dict__:
            cls.model_identifier = cls.__name__
        if not cls.model_identifier.isidentifier():
            raise TypeError(f"{cls.__name__}: model_identifier {cls.model_identifier!r} must be an "
                            f"identifier (it names the binary and a Python module)")
        cls._compile_table(flatten(cls.variables))
        if cls._tunable and cls.parameters_changed is AdapterSlave.parameters_changed:
            raise TypeError(f"{cls.__name__} declares tunable parameters "
                            f"({', '.join(cls._table[vr].name for vr in sorted(cls._tunable))}) "
                            f"but does not implement parameters_changed")
        cls._discard_types = tuple(cls.discard_on) + (StepDiscarded,)

    @classmethod
    def _compile_table(cls, table: tuple[Variable, ...]) -> None:
        """Precompute everything the hot paths need, once per class."""
        check_table(table)
        cls._table = table
        cls._vr_by_name = {v.name: vr for vr, v in enumerate(table)}
        vectors: dict[str, list[tuple[int, int]]] = {}
        for vr, v in enumerate(table):
            if v.base_name != v.name:
                vectors.setdefault(v.base_name, []).append((int(v.name[len(v.base_name) + 1:-1]), vr))
        cls._vectors = {base: tuple(vr for _, vr in sorted(items)) for base, items in vectors.items()}
        defaults = {REAL: 0.0, INTEGER: 0, BOOLEAN: False}
        cls._start_values = tuple(defaults[v.type] if v.start is None else v.start for v in table)

        def vrs(predicate) -> frozenset[int]:
            return frozenset(vr for vr, v in enumerate(table) if predicate(v))

        cls._vrs_of_type = {t: vrs(lambda v, t=t: v.type == t) for t in (REAL, INTEGER, BOOLEAN)}
        cls._reals, cls._integers, cls._booleans = (cls._vrs_of_type[t] for t in (REAL, INTEGER, BOOLEAN))
        # Inputs without bounds take the fast path of the setters.
        free = {t: vrs(lambda v, t=t: v.type == t and v.causality == INPUT and v.min is None
                       and v.max is None) for t in (REAL, INTEGER, BOOLEAN)}
        cls._free_reals, cls._free_integers, cls._free_booleans = (free[t] for t in (REAL, INTEGER, BOOLEAN))
        cls._feedthrough = frozenset(cls._vr_by_name[d] for v in table for d in (v.depends_on or ()))
        cls._real_outputs = tuple(sorted(vrs(lambda v: v.type == REAL and v.causality == OUTPUT)))
        cls._tunable = vrs(lambda v: v.causality == PARAMETER and v.variability == TUNABLE)

    @classmethod
    def ref(cls, name: str) -> int:
        """The value reference of the variable ``name`` (e.g. ``"theta[2]"``)."""
        try:
            return cls._vr_by_name[name]
        except KeyError:
            raise KeyError(f"{cls.__name__} has no variable {name!r}") from None

    @classmethod
    def refs(cls, base: str) -> tuple[int, ...]:
        """The value references of the vector ``base[1]`` .. ``base[n]``, in index order."""
        try:
            return cls._vectors[base]
        except KeyError:
            raise KeyError(f"{cls.__name__} has no vector {base!r}") from None

    # ------------------------------------------------------------------ instance

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        cls = type(self)
        if cls._table is None:
            raise TypeError(f"{cls.__name__} has no variable table: it is not a concrete FMU")
        self.modelName = cls.model_identifier
        #: All variable values, indexed by value reference.
        self.values: list = list(cls._start_values)
        self.start_time = 0.0
        self.stop_time: float | None = None
        self._phase = _INSTANTIATED
        self._time = 0.0
        # Time bookkeeping: t = t_base + k * h while the step size h stays the same, so the
        # FMU's time equals a master's start + n * step bit for bit; a new h starts a new base.
        self._t_base = 0.0
        self._h = 0.0
        self._k = 0
        self._dirty = True          # outputs must be recomputed before they are read
        self._needs_setup = True    # setup_model must run (again) before the model is used
        self._model_ready = False   # setup_model has run
        self._error: str | None = None
        self._report = _status_reporter(self.resources, cls.model_identifier)

    @property
    def time(self) -> float:
        """The FMU's current time (exact bookkeeping, see :meth:`do_step`)."""
        return self._time

    # Helpers for the hooks ------------------------------------------------

    def get(self, name: str):
        """The current value of the variable ``name``."""
        return self.values[self._vr_by_name[name]]

    def get_vector(self, base: str) -> list:
        """The current values of ``base[1]`` .. ``base[n]``."""
        values = self.values
        return [values[vr] for vr in self._vectors[base]]

    def set(self, name: str, value) -> None:
        """Write the output ``name`` (hooks only; the base checks outputs after the hook)."""
        self.values[self._vr_by_name[name]] = value

    def set_vector(self, base: str, values: Sequence) -> None:
        """Write the outputs ``base[1]`` .. ``base[n]`` from a sequence of n values."""
        store = self.values
        vrs = self._vectors[base]
        if len(values) != len(vrs):
            raise ValueError(f"{base}: {len(values)} values for {len(vrs)} elements")
        for vr, value in zip(vrs, values):
            store[vr] = value

    # Hooks (see the module docstring) ----------------------------------------

    def setup_model(self) -> None:
        raise NotImplementedError

    def compute_outputs(self) -> None:
        raise NotImplementedError

    def advance(self, t: float, h: float) -> None:
        raise NotImplementedError

    def get_model_state(self) -> Any:
        raise NotImplementedError

    def set_model_state(self, state: Any) -> None:
        raise NotImplementedError

    def parameters_changed(self, names: tuple[str, ...]) -> None:
        raise NotImplementedError

    # ------------------------------------------------------------------ errors and log

    def _fail(self, status: int, message: str, detail: str | None = None) -> None:
        """Log ``message`` with ``status``, report the status to the shim, enter the error state."""
        text = f"{self.modelName} {self.instance_name!r}: {message}"
        if detail:
            text += "\n" + detail
        # The master's logger takes the message as a printf format string.
        self.log(text.replace("%", "%%"), Fmi2Status(status))
        if self._report is not None:
            self._report(status)
        if self._error is None:
            self._error = message

    def _fail_hook(self, status: int, what: str, exc: BaseException) -> None:
        # A ValueError (a bad value, named by its message) or a discard is the model's own
        # verdict: the message says it all. Anything else may be a bug: add the traceback.
        expected = isinstance(exc, (ValueError, *self._discard_types))
        detail = None if expected else "".join(
            traceback.format_exception(type(exc), exc, exc.__traceback__)).rstrip()
        self._fail(status, f"{what} failed at t={self._time!r}: {type(exc).__name__}: {exc}", detail)

    def _check_outputs(self, what) -> bool:
        """True if every Real output is a finite float; otherwise report the first that is not.

        ``what`` names the call for the message: a string, or a function that makes it (so
        that the hot path formats nothing).
        """
        values = self.values
        outputs = self._real_outputs
        try:
            total = sum([values[vr] for vr in outputs])
            if total - total == 0.0:
                return True
        except TypeError:
            pass
        for vr in outputs:
            x = values[vr]
            if isinstance(x, bool) or not isinstance(x, (int, float)):
                problem = f"is not a float but {type(x).__name__}"
            elif not math.isfinite(x):
                problem = "is not a finite number"
            else:
                continue
            what = what() if callable(what) else what
            self._fail(_ERROR, f"{what}: output {self._table[vr].name} = {x!r} at t={self._time!r} {problem}")
            return False
        return True  # the sum overflowed, the values are fine

    # ------------------------------------------------------------------ model set-up

    def _refresh(self) -> None:
        """Bring the outputs up to date (set-up if needed, compute_outputs, checks)."""
        if self._phase == _INSTANTIATED or self._error is not None:
            return
        try:
            if self._needs_setup:
                self._setup()
            self.compute_outputs()
        except Exception as exc:
            self._fail_hook(_ERROR, "setup_model/compute_outputs", exc)
            return
        if self._check_outputs("compute_outputs"):
            self._dirty = False

    def _setup(self) -> None:
        self._model_ready = False
        self.setup_model()
        self._needs_setup = False
        self._model_ready = True

    # ------------------------------------------------------------------ FMI: life cycle

    def setup_experiment(self, start_time: float, stop_time: float | None = None,
                         tolerance: float | None = None) -> None:
        try:
            if not math.isfinite(start_time):
                self._fail(_ERROR, f"setupExperiment: startTime = {start_time!r} is not finite")
                return
            self.start_time = self._time = self._t_base = float(start_time)
            self._h, self._k = 0.0, 0
            self.stop_time = stop_time
        except Exception as exc:
            self._fail_hook(_ERROR, "setupExperiment", exc)

    def enter_initialization_mode(self) -> None:
        self._phase = _INITIALIZATION
        self._dirty = True

    def exit_initialization_mode(self) -> None:
        self._phase = _STEP
        if self._error is not None:
            self._fail(_ERROR, f"exitInitializationMode at t={self._time!r}: the instance is in "
                               f"the error state ({self._error})")
            return
        self._dirty = True
        self._refresh()

    def terminate(self) -> None:
        self._phase = _TERMINATED

    # ------------------------------------------------------------------ FMI: doStep

    def do_step(self, current_time: float, step_size: float) -> bool:
        try:
            return self._do_step(current_time, step_size)
        except Exception as exc:  # a bug in the base: still no exception across FMI
            self._fail_hook(_ERROR, "doStep", exc)
            return False

    def _do_step(self, current_time: float, h: float) -> bool:
        t = self._time
        if self._error is not None:
            return self._step_failed(current_time, h, f"refused at t={t!r}: the instance is in the "
                                                      f"error state ({self._error})")
        if self._phase != _STEP:
            return self._step_failed(current_time, h, f"at t={t!r}: not allowed in {self._phase} Mode")
        if not (0.0 < h < math.inf):
            return self._step_failed(current_time, h, f"at t={t!r}: communicationStepSize = {h!r} "
                                                      f"must be positive and finite")
        if current_time != t and not abs(current_time - t) <= self.time_tolerance * max(1.0, abs(t)):
            return self._step_failed(current_time, h, f": currentCommunicationPoint = {current_time!r} "
                                                      f"is not the FMU's time t={t!r}")
        if h == self._h:
            base, k = self._t_base, self._k + 1
        else:
            base, k = t, 1
        t_end = base + k * h
        if not t_end > t:
            return self._step_failed(current_time, h, f"at t={t!r}: communicationStepSize = {h!r} "
                                                      f"is too small to advance the time")
        if self._needs_setup:  # only after restoring a state saved before initialization
            self._refresh()
            if self._error is not None:
                return False
        try:
            self.advance(t, h)
            self._time = t_end  # compute_outputs sees the time at the end of the step
            if not self.outputs_after_step:
                self._t_base, self._h, self._k = base, h, k
                self._dirty = True
                return True
            self.compute_outputs()
        except self._discard_types as exc:
            self._time = t
            self._fail_hook(_DISCARD, self._step_call(current_time, h), exc)
            return False
        except Exception as exc:
            self._time = t
            self._fail_hook(_ERROR, self._step_call(current_time, h), exc)
            return False
        self._t_base, self._h, self._k = base, h, k
        if not self._check_outputs(lambda: self._step_call(current_time, h)):
            return False
        self._dirty = False
        return True

    @staticmethod
    def _step_call(current_time: float, h: float) -> str:
        return f"doStep(currentCommunicationPoint={current_time!r}, communicationStepSize={h!r})"

    def _step_failed(self, current_time: float, h: float, problem: str) -> bool:
        separator = "" if problem.startswith(":") else " "
        self._fail(_ERROR, f"{self._step_call(current_time, h)}{separator}{problem}")
        return False

    # ------------------------------------------------------------------ FMI: getters

    def get_real(self, vrs: list[int]) -> list[float]:
        if self._dirty:
            self._refresh()
        if self._reals.issuperset(vrs):
            values = self.values
            return [values[vr] for vr in vrs]
        return self._bad_get("getReal", vrs, REAL, 0.0)

    def get_integer(self, vrs: list[int]) -> list[int]:
        if self._dirty:
            self._refresh()
        if self._integers.issuperset(vrs):
            values = self.values
            return [values[vr] for vr in vrs]
        return self._bad_get("getInteger", vrs, INTEGER, 0)

    def get_boolean(self, vrs: list[int]) -> list[bool]:
        if self._dirty:
            self._refresh()
        if self._booleans.issuperset(vrs):
            values = self.values
            return [values[vr] for vr in vrs]
        return self._bad_get("getBoolean", vrs, BOOLEAN, False)

    def get_string(self, vrs: list[int]) -> list[str]:
        if vrs:
            self._fail(_ERROR, f"getString: value references {list(vrs)} at t={self._time!r}: "
                               f"this FMU has no String variables")
        return [""] * len(vrs)

    def _bad_get(self, call: str, vrs, type_: str, default) -> list:
        """The answer to a get with a wrong value reference: an error, and a list of the right length."""
        try:
            self._fail(_ERROR, f"{call} at t={self._time!r}: " + "; ".join(
                self._describe_wrong_ref(vr, type_) for vr in vrs
                if vr not in self._vrs_of_type[type_]))
        except Exception as exc:
            self._fail_hook(_ERROR, call, exc)
        values = self.values
        return [values[vr] if vr in self._vrs_of_type[type_] else default for vr in vrs]

    def _describe_wrong_ref(self, vr, type_: str) -> str:
        if isinstance(vr, int) and 0 <= vr < len(self._table):
            v = self._table[vr]
            return f"value reference {vr} ({v.name}) is {v.type}, not {type_}"
        return f"value reference {vr!r} does not exist"

    # ------------------------------------------------------------------ FMI: setters

    def set_real(self, vrs: list[int], values: list[float]) -> None:
        if self._free_reals.issuperset(vrs):
            try:
                total = sum(values)
            except TypeError:
                total = math.nan
            if total - total == 0.0:  # all finite (inf - inf and nan - nan are nan)
                store = self.values
                for vr, x in zip(vrs, values):
                    store[vr] = x
                if not self._dirty and not self._feedthrough.isdisjoint(vrs):
                    self._dirty = True
                return
        self._set_checked("setReal", vrs, values, REAL)

    def set_integer(self, vrs: list[int], values: list[int]) -> None:
        if self._free_integers.issuperset(vrs):
            store = self.values
            for vr, x in zip(vrs, values):
                store[vr] = x
            if not self._dirty and not self._feedthrough.isdisjoint(vrs):
                self._dirty = True
            return
        self._set_checked("setInteger", vrs, values, INTEGER)

    def set_boolean(self, vrs: list[int], values: list[bool]) -> None:
        if self._free_booleans.issuperset(vrs):
            store = self.values
            for vr, x in zip(vrs, values):
                store[vr] = bool(x)
            if not self._dirty and not self._feedthrough.isdisjoint(vrs):
                self._dirty = True
            return
        self._set_checked("setBoolean", vrs, values, BOOLEAN)

    def set_string(self, vrs: list[int], values: list[str]) -> None:
        if vrs:
            self._fail(_ERROR, f"setString: value references {list(vrs)} at t={self._time!r}: "
                               f"this FMU has no String variables")

    def _set_checked(self, call: str, vrs, values, type_: str) -> None:
        """The general setter: validate every value, then apply all of them or none."""
        try:
            problems, changes = self._validate(vrs, values, type_)
            if problems:
                for problem in problems:
                    self._fail(_ERROR, f"{call} at t={self._time!r}: {problem}")
                return
            self._apply(call, changes)
        except Exception as exc:
            self._fail_hook(_ERROR, call, exc)

    def _validate(self, vrs, values, type_: str):
        problems: list[str] = []
        changes: list[tuple[int, Any]] = []
        of_type = self._vrs_of_type[type_]
        if len(vrs) != len(values):
            return [f"{len(vrs)} value references but {len(values)} values"], changes
        for vr, x in zip(vrs, values):
            if vr not in of_type:
                problems.append(self._describe_wrong_ref(vr, type_))
                continue
            v = self._table[vr]
            if v.causality == OUTPUT:
                problems.append(f"output {v.name} cannot be set (value {x!r} rejected)")
                continue
            if v.causality == PARAMETER and v.variability == FIXED and self._phase in (_STEP, _TERMINATED):
                problems.append(f"fixed parameter {v.name} cannot be changed after initialization "
                                f"(value {x!r} rejected)")
                continue
            if type_ == REAL:
                x = float(x)
                if not math.isfinite(x):
                    problems.append(f"{v.causality} {v.name} = {x!r} rejected: not a finite number")
                    continue
            elif type_ == INTEGER:
                x = int(x)
            else:
                x = bool(x)
            if not v.within_bounds(x):
                problems.append(f"{v.causality} {v.name} = {x!r} rejected: outside "
                                f"[{v.min!r}, {v.max!r}]")
                continue
            changes.append((vr, x))
        return problems, changes

    def _apply(self, call: str, changes: list[tuple[int, Any]]) -> None:
        store = self.values
        tunable_changed = []
        old = []
        for vr, x in changes:
            v = self._table[vr]
            old.append((vr, store[vr]))
            store[vr] = x
            if v.causality == PARAMETER:
                if self._phase in (_INSTANTIATED, _INITIALIZATION):
                    self._needs_setup = True
                    self._dirty = True
                else:
                    tunable_changed.append(v.name)
            elif vr in self._feedthrough:
                self._dirty = True
        if tunable_changed:
            names = tuple(dict.fromkeys(tunable_changed))
            try:
                self.parameters_changed(names)
            except Exception as exc:
                for vr, x in reversed(old):
                    store[vr] = x
                self._fail_hook(_ERROR, f"{call}: parameters_changed({', '.join(names)})", exc)
                return
            self._dirty = True

    # ------------------------------------------------------------------ FMI: FMU state

    def _get_fmu_state(self) -> _Snapshot | None:
        try:
            model = copy.deepcopy(self.get_model_state()) if self._model_ready else None
            return _Snapshot(
                model_identifier=self.model_identifier, time=self._time, t_base=self._t_base,
                h=self._h, k=self._k, start_time=self.start_time, values=tuple(self.values),
                dirty=self._dirty, needs_setup=self._needs_setup, model_ready=self._model_ready,
                error=self._error, model=model)
        except Exception as exc:
            self._fail_hook(_ERROR, "getFMUstate", exc)
            return None

    def _set_fmu_state(self, state: _Snapshot) -> None:
        try:
            if not isinstance(state, _Snapshot) or state.model_identifier != self.model_identifier:
                self._fail(_ERROR, f"setFMUstate at t={self._time!r}: not a state of "
                                   f"{self.model_identifier} ({type(state).__name__})")
                return
            self.values = list(state.values)
            self._time, self._t_base, self._h, self._k = state.time, state.t_base, state.h, state.k
            self.start_time = state.start_time
            self._dirty, self._needs_setup = state.dirty, state.needs_setup
            self._model_ready, self._error = state.model_ready, state.error
            if state.model_ready:
                # Rebuild the library objects from the restored parameter values (a parameter
                # may have changed since the state was saved), then restore their state.
                self.setup_model()
                self.set_model_state(copy.deepcopy(state.model))
            elif self._phase in (_INITIALIZATION, _STEP):
                self._needs_setup = self._dirty = True
                self._refresh()
        except Exception as exc:
            self._fail_hook(_ERROR, "setFMUstate", exc)

    # ------------------------------------------------------------------ modelDescription.xml

    def to_xml(self, model_options: dict | None = None) -> Element:
        """The complete modelDescription.xml as an element tree.

        Units with their SI base units, legal causality/variability/initial, the true
        dependencies of every output (``depends_on``), InitialUnknowns, the default experiment
        and the capability flags this base implements. ``model_options`` is ignored: the flags
        follow from the implementation, not from build options. The GUID is a hash of the
        rest of the description, so an unchanged interface gives the same file.
        """
        cls = type(self)
        table = cls._table
        attrib = {"fmiVersion": "2.0", "modelName": cls.model_identifier, "guid": ""}
        for key in ("description", "author", "version", "copyright", "license"):
            value = getattr(cls, key, None)
            if value:
                attrib[key] = " ".join(str(value).split())
        attrib["generationTool"] = f"fmus.adapter on PythonFMU {_PYTHONFMU_VERSION}"
        attrib["variableNamingConvention"] = "structured"
        root = Element("fmiModelDescription", attrib)

        SubElement(root, "CoSimulation", {
            "modelIdentifier": cls.model_identifier,
            "needsExecutionTool": "true",  # a Python interpreter with the requirements
            "canHandleVariableCommunicationStepSize": "true",
            "canInterpolateInputs": "false",
            "maxOutputDerivativeOrder": "0",
            "canRunAsynchronuously": "false",
            "canBeInstantiatedOnlyOncePerProcess": "false",
            "canNotUseMemoryManagementFunctions": "true",
            "canGetAndSetFMUstate": "true",
            "canSerializeFMUstate": "false",
            "providesDirectionalDerivative": "false",
        })

        units = sorted({v.unit for v in table if v.type == REAL})
        if units:
            definitions = SubElement(root, "UnitDefinitions")
            for unit in units:
                node = SubElement(definitions, "Unit", {"name": unit})
                exponents = base_unit(unit)
                SubElement(node, "BaseUnit", {b: str(exponents[b]) for b in BASE_UNITS if b in exponents})

        if self.log_categories:
            categories = SubElement(root, "LogCategories")
            for name, text in self.log_categories.items():
                SubElement(categories, "Category", {"name": name, "description": text})

        experiment = cls.default_experiment
        if experiment is not None:
            attrib = {}
            for key, value in (("startTime", experiment.start_time), ("stopTime", experiment.stop_time),
                               ("tolerance", experiment.tolerance), ("stepSize", experiment.step_size)):
                if value is not None:
                    attrib[key] = _real(value)
            SubElement(root, "DefaultExperiment", attrib)

        model_variables = SubElement(root, "ModelVariables")
        for vr, v in enumerate(table):
            attrib = {"name": v.name, "valueReference": str(vr), "description": v.description,
                      "causality": v.causality, "variability": v.variability}
            if v.causality != INPUT:
                attrib["initial"] = v.initial
            node = SubElement(model_variables, "ScalarVariable", attrib)
            typed = {}
            if v.type == REAL:
                typed["unit"] = v.unit
            for key in ("min", "max", "start"):
                value = getattr(v, key)
                if value is not None:
                    typed[key] = (_real(value) if v.type == REAL else
                                  str(value).lower() if v.type == BOOLEAN else str(int(value)))
            SubElement(node, _FMI_TYPES[v.type], typed)

        structure = SubElement(root, "ModelStructure")
        index = {v.name: vr + 1 for vr, v in enumerate(table)}  # ModelStructure indices are 1-based
        outputs = [v for v in table if v.causality == OUTPUT]
        parameters = [index[v.name] for v in table if v.causality == PARAMETER and v.initial == EXACT]
        if outputs:
            node = SubElement(structure, "Outputs")
            for v in outputs:
                deps = sorted(index[d] for d in v.depends_on)
                SubElement(node, "Unknown", {"index": str(index[v.name]),
                                             "dependencies": " ".join(map(str, deps))})
            initial_unknowns = [v for v in outputs if v.initial != EXACT]
            if initial_unknowns:
                node = SubElement(structure, "InitialUnknowns")
                for v in initial_unknowns:
                    # In Initialization Mode an output may depend on every parameter and on the
                    # inputs it depends on directly (never on the other inputs).
                    deps = sorted(set(parameters) | {index[d] for d in v.depends_on})
                    SubElement(node, "Unknown", {"index": str(index[v.name]),
                                                 "dependencies": " ".join(map(str, deps))})

        digest = hashlib.sha256(tostring(root, encoding="utf-8")).digest()
        root.set("guid", "{" + str(uuid.UUID(bytes=digest[:16], version=5)) + "}")
        return root
