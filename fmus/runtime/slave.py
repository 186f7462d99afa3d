"""The base of the FMU adapters: FMI 2.0 and 3.0 co-simulation semantics over a variable table.

A concrete FMU is a thin subclass of :class:`AdapterSlave` that declares its interface as a
table of :class:`~fmus.runtime.variables.Variable` and delegates to a plain library (plant/,
controller/) through five hooks (six with tunable parameters). The base does everything FMI:
the typed getters and setters (one path for every type), validation, time bookkeeping, the
FMU state, the log, and the modelDescription.xml (:mod:`fmus.runtime.model_description`).
The same class serves an FMI 2.0 build (pythonfmu's export library) and an FMI 3.0 build
(pythonfmu3's): :mod:`fmus.runtime.versions` holds what differs.

A concrete FMU sets the class attribute ``variables`` (its table; value references are the
positions in the flattened table) and optionally ``description``, ``author``, ``version``,
``model_identifier`` (default: the class name), ``discard_on`` (exception types of ``advance``
that end the step with fmi2Discard instead of fmi2Error), ``model_errors`` (the library's other
exception types that are its verdict on the values, not a bug: logged like a ValueError, without a
traceback) and ``outputs_after_step = False`` (for feedthrough FMUs: outputs computed at the first
read after a step, not after the step). It implements the hooks

``setup_model()``            build the library objects from the parameter values;
``compute_outputs()``        write every output for the current time, state and inputs;
``advance(t, h)``            advance the model from the FMU's exact time ``t`` to ``t + h``;
``get_model_state()``        the library's complete state (deep-copied by the base);
``set_model_state(state)``   restore it (``setup_model`` has just run);
``parameters_changed(names)``  only with tunable parameters: apply them between two steps.

docs/fmus.md (*Writing an FMU on the adapter base*) gives the full contract: when each hook runs
and what it may rely on.

Nothing that reaches the FMI boundary raises: pythonfmu 0.7.0 would turn the exception into
fmi2Fatal. A problem is logged with a message naming the variable, the value and the time, and
reported through the status bridge (:mod:`fmus.runtime.status`), so the FMI call that caused it
returns fmi2Error or fmi2Discard; the instance is then in the error state (FMI 2.0, section
2.1.3) until fmi2SetFMUstate or fmi2Reset. pythonfmu passes log messages to the master only if it
instantiated the FMU with ``loggingOn=fmi2True``.
"""
from __future__ import annotations

import math
import traceback
from typing import Any, ClassVar, Sequence
from xml.etree.ElementTree import Element

from pythonfmu.default_experiment import DefaultExperiment
from pythonfmu.enums import Fmi2Status
from pythonfmu.fmi2slave import Fmi2Slave

from .access import VariableAccess
from .c_model import CModel
from .clock import Clock
from .model_description import model_description
from .phases import INITIALIZATION, INSTANTIATED, STEP, TERMINATED
from .snapshot import Snapshot
from .status import attach_store, status_reporter
from .store import FRESH, NO_OUTPUT, SETTABLE, STEPPABLE, TIME, ValueStore
from .table import VariableTable, all_finite
from .versions import FmiVersions

__all__ = ["AdapterSlave", "StepDiscarded"]

_DISCARD, _ERROR = Fmi2Status.discard.value, Fmi2Status.error.value
_HOOKS = ("setup_model", "compute_outputs", "advance", "get_model_state", "set_model_state")


class StepDiscarded(Exception):
    """Raised by :meth:`AdapterSlave.advance` to end the step with fmi2Discard."""


class AdapterSlave(VariableAccess, FmiVersions, Fmi2Slave):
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
    model_errors: ClassVar[tuple[type[BaseException], ...]] = ()
    #: Relative tolerance of the check that doStep's currentCommunicationPoint is the FMU's time.
    time_tolerance: ClassVar[float] = 1e-9
    outputs_after_step: ClassVar[bool] = True
    #: The compiled table (made from ``variables`` when the class is created).
    table: ClassVar[VariableTable | None] = None
    #: The library's parameter dataclass whose fields the parameter variables are (its ``RULES``
    #: are the checks the standalone FMU makes too), or None.
    parameter_class: ClassVar[type | None] = None
    #: The model's C twin (:class:`~fmus.runtime.c_model.CModel`), or None.
    c_model: ClassVar[CModel | None] = None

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
        cls.table = VariableTable(cls.variables)
        if cls.table.tunable and cls.parameters_changed is AdapterSlave.parameters_changed:
            raise TypeError(f"{cls.__name__} declares tunable parameters "
                            f"({', '.join(cls.table[vr].name for vr in sorted(cls.table.tunable))}) "
                            f"but does not implement parameters_changed")
        cls._discard_types = tuple(cls.discard_on) + (StepDiscarded,)
        cls._verdicts = (ValueError, ArithmeticError, *cls.model_errors, *cls._discard_types)
        if cls.c_model is not None:
            cls.c_model.check(cls.table, cls.__name__)

    @classmethod
    def ref(cls, name: str) -> int:
        """The value reference of the variable ``name`` (e.g. ``"theta[2]"``)."""
        try:
            return cls.table.ref(name)
        except KeyError:
            raise KeyError(f"{cls.__name__} has no variable {name!r}") from None

    @classmethod
    def refs(cls, base: str) -> tuple[int, ...]:
        """The value references of the vector ``base[1]`` .. ``base[n]``, in index order."""
        try:
            return cls.table.refs(base)
        except KeyError:
            raise KeyError(f"{cls.__name__} has no vector {base!r}") from None

    # ------------------------------------------------------------------ instance

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        cls = type(self)
        if cls.table is None:
            raise TypeError(f"{cls.__name__} has no variable table: it is not a concrete FMU")
        self.modelName = cls.model_identifier
        #: All variable values, indexed by value reference (served by the shim where it can).
        self.values = ValueStore(cls.table)
        self.start_time = 0.0
        self.stop_time: float | None = None
        self._phase = INSTANTIATED
        self._clock = Clock.start(0.0)   # in the store: the shim advances it when it steps
        self._dirty = True          # outputs must be recomputed before they are read
        self._needs_setup = True    # setup_model must run (again) before the model is used
        self._model_ready = False   # setup_model has run
        self._error: str | None = None
        self._report = status_reporter(self.resources, cls.model_identifier)
        attach_store(self.resources, cls.model_identifier, self.values)
        self.forget_resources_on_path()

    @property
    def _dirty(self) -> bool:
        """The outputs must be recomputed before they are read (the shim serves getters only
        while this is False)."""
        return not self.values.control[FRESH]

    @_dirty.setter
    def _dirty(self, dirty: bool) -> None:
        self.values.control[FRESH] = not dirty

    @property
    def _time(self) -> float:
        """The FMU's time (``_clock.time``, but set alone while a step is computed)."""
        return self.values.clock[TIME]

    @_time.setter
    def _time(self, t: float) -> None:
        self.values.clock[TIME] = t

    @property
    def _clock(self) -> Clock:
        """The FMU's time, kept exactly (see :class:`~fmus.runtime.clock.Clock`)."""
        time, t_base, h, k = self.values.clock
        return Clock(time, t_base, h, int(k))

    @_clock.setter
    def _clock(self, clock: Clock) -> None:
        self.values.clock[:] = (clock.time, clock.t_base, clock.h, float(clock.k))

    @property
    def time(self) -> float:
        """The FMU's current time (exact bookkeeping, see :meth:`do_step`)."""
        return self.values.clock[TIME]

    def to_xml(self, model_options: dict | None = None) -> Element:
        """The modelDescription.xml (``model_options`` is ignored: the capability flags follow
        from the implementation, not from build options)."""
        return model_description(type(self), self.fmi_version)

    # Helpers for the hooks ------------------------------------------------

    def get(self, name: str):
        """The current value of the variable ``name``."""
        return self.values[self.table.ref(name)]

    def get_vector(self, base: str) -> list:
        """The current values of ``base[1]`` .. ``base[n]``."""
        values = self.values
        return [values[vr] for vr in self.table.refs(base)]

    def set(self, name: str, value) -> None:
        """Write the output ``name`` (hooks only; the base checks outputs after the hook)."""
        self.values[self.table.ref(name)] = value

    def offer_native(self, evaluate: int, advance: int | None, model: Any, address: int) -> None:
        """Let the FMU's entry point evaluate and step the model of ``c_model`` in C (from
        ``setup_model`` or ``parameters_changed``): the addresses of its ``evaluate`` and
        ``advance`` functions (None: the model has no state), ``model`` the object that owns its
        memory at ``address``. The C functions must compute what the hooks compute, bit for bit,
        and decline (return non-zero, changing nothing) wherever a hook would raise; see
        fmus/c/standalone/model.h."""
        declared, table = self.c_model, self.table
        if declared is None:
            raise TypeError(f"{type(self).__name__}.offer_native: the class declares no c_model")
        self.values.offer(evaluate, advance, model, address, [table.ref(name) for name in declared.inputs],
                          [NO_OUTPUT if name is None else table.ref(name) for name in declared.outputs],
                          self.outputs_after_step, self.time_tolerance)

    def set_vector(self, base: str, values: Sequence) -> None:
        """Write the outputs ``base[1]`` .. ``base[n]`` from a sequence of n values."""
        store = self.values
        vrs = self.table.refs(base)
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
        self._allow_native()

    def _fail_hook(self, status: int, what: str, exc: BaseException) -> None:
        # A ValueError (a bad value, named by its message), an arithmetic error (a value out of
        # range), a model error or a discard is the model's own verdict: the message says it all.
        # Anything else may be a bug: add the traceback.
        expected = isinstance(exc, self._verdicts)
        detail = None if expected else "".join(
            traceback.format_exception(type(exc), exc, exc.__traceback__)).rstrip()
        self._fail(status, f"{what} failed at t={self._time!r}: {type(exc).__name__}: {exc}", detail)

    def _check_outputs(self, what) -> bool:
        """True if every Real output is a finite float; otherwise report the first that is not.

        ``what`` names the call for the message: a string, or a function that makes it (so
        that the hot path formats nothing).
        """
        values = self.values
        reals = values.reals
        if all(all_finite(reals[block]) for block in self.table.real_output_blocks):
            return True
        bad = self.table.bad_output(values)
        if bad is None:
            return True  # the sum overflowed, the values are fine
        vr, problem = bad
        what = what() if callable(what) else what
        self._fail(_ERROR, f"{what}: output {self.table[vr].name} = {values[vr]!r} at t={self._time!r} {problem}")
        return False

    # ------------------------------------------------------------------ model set-up

    def _refresh(self) -> None:
        """Bring the outputs up to date (set-up if needed, compute_outputs, checks)."""
        if self._phase == INSTANTIATED or self._error is not None:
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
        self._allow_native()

    def _allow_native(self) -> None:
        """Let the shim evaluate and step an offered model while Python has nothing to check:
        in Step mode, without an error, the model set up (called wherever one of them changes)."""
        self.values.control[STEPPABLE] = (self._phase == STEP and self._error is None and self._model_ready
                                          and not self._needs_setup and self.values.offered)

    # ------------------------------------------------------------------ FMI: life cycle

    def setup_experiment(self, start_time: float, stop_time: float | None = None,
                         tolerance: float | None = None) -> None:
        try:
            if not math.isfinite(start_time):
                self._fail(_ERROR, f"setupExperiment: startTime = {start_time!r} is not finite")
                return
            self.start_time = self._time = float(start_time)
            self._clock = Clock.start(self.start_time)
            self.stop_time = stop_time
        except Exception as exc:
            self._fail_hook(_ERROR, "setupExperiment", exc)

    def enter_initialization_mode(self) -> None:
        if self.fmi_version == 3:
            self.experiment_from_host()
        self._phase = INITIALIZATION
        self._dirty = True
        self._allow_native()

    def exit_initialization_mode(self) -> None:
        self._phase = STEP
        if self._error is not None:
            self._fail(_ERROR, f"exitInitializationMode at t={self._time!r}: the instance is in "
                               f"the error state ({self._error})")
            return
        self._dirty = True
        self._refresh()
        self._allow_native()

    def terminate(self) -> None:
        self._phase = TERMINATED
        self.values.control[SETTABLE] = 0   # every set now takes the checked path, which refuses
        self._allow_native()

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
        if self._phase != STEP:
            return self._step_failed(current_time, h, f"at t={t!r}: not allowed in {self._phase} Mode")
        if not (0.0 < h < math.inf):
            return self._step_failed(current_time, h, f"at t={t!r}: communicationStepSize = {h!r} "
                                                      f"must be positive and finite")
        if current_time != t and not abs(current_time - t) <= self.time_tolerance * max(1.0, abs(t)):
            return self._step_failed(current_time, h, f": currentCommunicationPoint = {current_time!r} "
                                                      f"is not the FMU's time t={t!r}")
        clock = self._clock.after(h)
        t_end = clock.time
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
                self._clock = clock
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
        self._clock = clock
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

    # ------------------------------------------------------------------ FMI: FMU state

    def _get_fmu_state(self) -> Snapshot | None:
        try:
            return Snapshot.of(self)
        except Exception as exc:
            self._fail_hook(_ERROR, "getFMUstate", exc)
            return None

    def _set_fmu_state(self, state: Snapshot) -> None:
        try:
            if not isinstance(state, Snapshot) or state.model_identifier != self.model_identifier:
                self._fail(_ERROR, f"setFMUstate at t={self._time!r}: not a state of "
                                   f"{self.model_identifier} ({type(state).__name__})")
                return
            state.restore(self)
            if not state.model_ready and self._phase in (INITIALIZATION, STEP):
                self._needs_setup = self._dirty = True
                self._refresh()
            self._allow_native()
        except Exception as exc:
            self._fail_hook(_ERROR, "setFMUstate", exc)
