"""The co-simulation master: load FMI 2.0 and 3.0 co-simulation FMUs with fmpy, initialize, step.

An :class:`Execution` loads every FMU of a :class:`~orchestration.master.system.System`
(:mod:`.instance`), initializes them (instantiate, setup experiment (FMI 2.0), start values,
initialization mode with the initial outputs propagated in dependency order), and at every
communication point t_k = t0 + k*h (computed, never accumulated) runs the algorithm's data
exchange (compiled once, :mod:`.exchange`; algebraic loops solved, :mod:`.loops`), tells the
observers and steps every FMU. Fixed steps run in C (:mod:`.compiled`) where that loop does all
the Python loop (:meth:`.advancing.Stepping._advance_python`, its readable twin) would, the same numbers
bit for bit. With a ``tolerance``, the communication step is error-controlled instead
(:mod:`.stepping`).

An FMU may end the simulation itself: a ``fmi2DoStep`` that returns fmi2Discard while
``fmi2GetBooleanStatus(fmi2Terminated)`` is true, or a discarded ``fmi3DoStep`` with
``terminateSimulation``, ends the run cleanly at the communication point before that step; an
``fmi3DoStep`` that completes with ``terminateSimulation`` ends it at the point after that step
(:attr:`Execution.ended_by` names the instance).

Faults: an FMU call returning discard, error or fatal raises
:class:`~orchestration.master.errors.CosimulationError` (instance, FMI function, time, log
messages), and so does an ``fmi3DoStep`` asking for event mode or returning early, which the
master does not use. Whatever ends a run, the observers are told (a recorder with a path finishes
its file; a signal meanwhile waits until they all are), then every instance is terminated (where FMI allows it) and freed, except after a
fatal status, when FMI allows no further call at all (see :meth:`.instance.FmuInstance.close`).
"""

from __future__ import annotations

import logging
import math
import time as _time
import weakref
from typing import Any, Callable, Collection, Mapping, Sequence

from fmpy.fmi1 import FMICallException

from .advancing import Stepping
from .algorithms import Algorithm, make_algorithm
from .compiled import CompiledLoop
from .errors import AlgebraicLoopError, OrchestrationError
from .exchange import Signals, compile_do_steps, compile_transfers
from .instance import FmuInstance, Instances, close_all, isolated_instances
from .interrupt import deferred_interrupt
from .loops import LoopSettings, LoopSolver, log_loop_statistics, loop_statistics, refuse_uniterable
from .network import Network, warn_unconnected
from .observers import Observer, RunInfo, observed_variables, tell_finished
from .posted import Settle, prefetch
from .refs import RefLike
from .stepping import StepController
from .system import System
from .timing import TimingReport, cost_per_call

__all__ = ["Execution"]

logger = logging.getLogger(__name__)


class Execution(Stepping):
    """Run a :class:`~orchestration.master.system.System` of FMI 2.0 and 3.0 co-simulation FMUs.

    Parameters
    ----------
    system : System
        The instances, start values and connections.
    start : float, optional
        Start time t0 (default 0).
    step : float, optional
        Fixed communication step h > 0 (default 1e-3); t_k = t0 + k*h. With a ``tolerance``,
        the first step.
    algorithm : {"ordered", "jacobi"} or Algorithm, optional
        How values are exchanged at each communication point (default "ordered"; "gauss-seidel" is
        its old name).
    observers : sequence of Observer, optional
        Who watches the run (a :class:`~orchestration.master.recorders.TimeSeriesRecorder` to
        keep the results); none by default.
    stop : float, optional
        The end of the whole Execution, if known: passed to every FMU in fmi2SetupExperiment
        or fmi3EnterInitializationMode (FMUs may refuse to step past it) and a ``run`` beyond it
        is refused. Default: none (``stopTimeDefined = false``), and ``run`` may be called with
        any later stop.
    tolerance : float, optional
        Error-controlled communication steps (:class:`~.stepping.StepController`): each step
        of h is compared with two of h/2 on the connected Real outputs and accepted if they
        agree within ``tolerance * (1 + |y|) * h / 1 s`` (an error of about ``tolerance`` per
        second of the run); h adapts. Needs every FMU to get and set its state and to handle
        a variable step. Default: none (the fixed step ``step``).
    min_step, max_step : float, optional
        The limits of the error-controlled step (defaults ``step * 1e-6`` and unbounded).
    loops : LoopSettings, optional
        How algebraic loops are solved (default :class:`~.loops.LoopSettings()`).
    timing : bool, optional
        Accumulate the time spent inside each instance's FMI calls (see :meth:`timing`).
    logging_on : bool, optional
        ``loggingOn`` passed to the instantiation (default True: some FMUs, pythonfmu's among
        them, forward no message at all, errors included, when it is off).
    message_limit : int, optional
        How many recent log messages are kept per instance for error reports.
    loop : {"auto", "compiled", "python"}, optional
        Which loop runs fixed steps: ``"auto"`` (default) the compiled loop
        (:mod:`~orchestration.master.compiled`) where it does all the Python loop would (else the
        Python loop, the reason logged at DEBUG), ``"compiled"`` the compiled loop or an
        OrchestrationError saying why not (at initialization), ``"python"`` the Python loop. They
        give the same numbers bit for bit. Error-controlled steps always run in Python.
    threads : {1, 2}, optional
        2: the compiled loop makes the FMUs' doSteps on two threads, and a Jacobi exchange's
        gets and sets too (each FMU always on the same thread, balanced by the time its calls
        took over the first steps), the same numbers bit for bit; the Python loop uses one
        (default 1).
    isolate : bool, str or collection of str, optional
        Run every FMU (True) or the FMUs of these instances each in a process of its own
        (:mod:`.proxy`): a crash, an abort or an exit of the FMU is then a CosimulationError
        that names how its process ended, and the master carries on (it writes the rows and
        cleans up). Default: none (the FMUs are loaded into this process).
    step_timeout : float, optional
        With ``isolate``: the seconds an isolated FMU's doStep may take; a longer one kills its
        process and is a CosimulationError. Default: no limit.

    Raises
    ------
    AlgebraicLoopError
        If the algorithm refuses a loop of the direct-feedthrough graph, or a loop runs through
        variables that are not Real (raised here, before any FMU is loaded).
    SystemDescriptionError
        If an observer names an unknown variable, or one the master cannot read (an FMI 3.0
        array or clock).
    OrchestrationError
        If a ``tolerance`` is given and an FMU cannot get and set its state or vary its step.

    Notes
    -----
    Use it as a context manager, or call :meth:`close`: the FMUs stay loaded between runs so
    that ``run`` can be called again with a later stop time. A failed run closes them at once::

        recorder = TimeSeriesRecorder()
        with Execution(system, step=1e-3, observers=[recorder]) as execution:
            execution.run(6.0)
        result = recorder.result()
    """

    def __init__(
        self,
        system: System,
        start: float = 0.0,
        step: float = 1e-3,
        algorithm: str | Algorithm = "ordered",
        observers: Sequence[Observer] = (),
        *,
        stop: float | None = None,
        tolerance: float | None = None,
        min_step: float | None = None,
        max_step: float | None = None,
        loops: LoopSettings | None = None,
        timing: bool = False,
        logging_on: bool = True,
        message_limit: int = 50,
        loop: str = "auto",
        threads: int = 1,
        isolate: bool | Collection[str] = False,
        step_timeout: float | None = None,
    ):
        start, step = float(start), float(step)
        if not math.isfinite(start):
            raise ValueError(f"start time must be finite, got {start!r}")
        if not (math.isfinite(step) and step > 0):
            raise ValueError(f"communication step must be finite and > 0, got {step!r}")
        if stop is not None:
            stop = float(stop)
            if not (math.isfinite(stop) and stop >= start):
                raise ValueError(f"stop time must be finite and >= the start {start!r}, got {stop!r}")
        if loop not in ("auto", "compiled", "python"):
            raise ValueError(f"loop must be 'auto', 'compiled' or 'python', got {loop!r}")
        if loop == "compiled" and tolerance is not None:
            raise ValueError("loop='compiled' runs fixed steps only; error-controlled steps run in Python")
        if threads not in (1, 2):
            raise ValueError(f"threads must be 1 or 2, got {threads!r}")
        self.loop = loop
        self.threads = threads
        self.system = system
        self.start = start
        self.step_size = step
        self.stop = stop
        self.loops = loops if loops is not None else LoopSettings()
        self._step_control = None if tolerance is None else (tolerance, step, min_step, max_step)
        self._ending: list[str] = []  # the FMI 3.0 instances asking to end after a completed step
        self._new_run()
        self.algorithm = make_algorithm(algorithm)
        self.observers: list[Observer] = list(observers or ())
        self.timing_enabled = timing
        self.logging_on = logging_on

        self.network = Network.from_system(system, observed_variables(self.observers, system))
        self._start_values = self._created_start_values = system.start_values  # a snapshot, like the network
        self.algorithm.setup(self.network)
        self._init_transfers = list(self.algorithm.initialization_transfers())
        self._step_transfers = list(self.algorithm.communication_transfers())
        refuse_uniterable([*self._init_transfers, *self._step_transfers], lambda ref: system.variable(ref).type,
                          self.network.sources)
        self.signals = Signals.in_read_order(self._step_transfers, self.network.reads, system)
        warn_unconnected(system)
        isolated = isolated_instances(system, isolate, step_timeout)
        self._instances = Instances((c.name, FmuInstance(c, message_limit, c.name in isolated, step_timeout))
                                    for c in system.components())
        #: Every FMU is out of process: a signal may stop a run at once, even inside a call.
        self.isolated = bool(isolated) and len(isolated) == len(self._instances)
        if self.stepper is not None:
            self.stepper.check(self._instances.values())
        self._finalizer = weakref.finalize(self, close_all, list(self._instances.values()))
        self._state = "created"
        self._do_steps: list[Callable] = []
        self._settle = Settle((), False)
        self._exchange: list[Callable] = []
        #: The compiled loop, if it runs the steps (after initialization).
        self.compiled: CompiledLoop | None = None
        self._calls: tuple[list, list, list] | None = None

    # ------------------------------------------------------------------ properties
    @property
    def time(self) -> float:
        """The current communication point (t_k = t0 + k*h with a fixed step)."""
        if self.stepper is not None:
            return self.stepper.time if self.stepper.time is not None else self.start
        return self.start + self._k * self.step_size

    @property
    def step_count(self) -> int:
        """k, the number of communication steps done (accepted ones, with error control)."""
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
        return self._instances[instance].messages

    # ------------------------------------------------------------------ life cycle
    def __enter__(self) -> "Execution":
        return self

    def __exit__(self, *exc_info) -> None:
        self.close()

    def close(self) -> None:
        """Terminate and free every instance (idempotent)."""
        self._state = "closed"
        self._finalizer()

    def initialize(self) -> None:
        """Load, instantiate and initialize every FMU; exchange and record the values at t0.

        The Execution's ``stop`` (if any) is the stop time given to fmi2SetupExperiment or
        fmi3EnterInitializationMode.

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
                if instance.fmu is None:
                    self._guard(instance, "loading the FMU", instance.load)
            for instance in instances:
                self._guard(instance, "loading the FMU", instance.loaded)   # (an isolated FMU loads meanwhile)
            for instance in instances:
                if not instance.instantiated:
                    self._guard(instance, instance.fmi.instantiate_function, instance.instantiate, self.logging_on)
            for instance in instances:
                self._guard(instance, "fmi2SetupExperiment", instance.setup_experiment, t0, self.stop)
            self._instances.set_start_values(self.system, self._start_values, t0)
            for instance in instances:
                self._guard(instance, instance.fmi.initialize_function, instance.enter_initialization_mode,
                            t0, self.stop)
            initial, self._exchange, self._do_steps = self._exchange_calls(instances)
            for action in initial:
                self._guard_action(action, "initialization")
            for instance in instances:
                self._guard(instance, instance.fmi.function("ExitInitializationMode"),
                            instance.fmu.exitInitializationMode)
                instance.initialized = True
            self._settle = Settle(instances, self.timing_enabled)
            prefetch(self._do_steps, self._exchange)
            for action in self._exchange:
                self._guard_action(action)
            if self.stepper is not None:
                self.stepper.started(t0, instances, self._do_steps, self._exchange, self.signals, self.network,
                                     self._ending)
            self._state = "initialized"
            for observer in self.observers:
                observer.simulation_initialized(self.signals)
            self.compiled = self._compile_loop(instances)
            for observer in self.observers:
                observer.communication_point(0, t0)
            for instance in instances:
                instance.timer.reset()  # time the runs, not the initialization
        except BaseException:
            self.close()
            raise
        logger.info("initialized %d instance(s) at t0=%g with %s, h=%g",
                    len(instances), t0, self.algorithm.name, self.step_size)

    def reset(self, start_values: Mapping[RefLike, Any] | None = None) -> None:
        """Make the execution new again for another run from t0, its FMUs kept: each instance is
        reset (fmi2Reset, fmi3Reset: its library stays loaded, its instance instantiated), and the
        next :meth:`initialize` (or :meth:`run`) sets it up as the first did (fmi2SetupExperiment,
        the start values, initialization mode, the values at t0 to the observers), so that the run
        gives the numbers of a fresh Execution bit for bit.

        Parameters
        ----------
        start_values : mapping, optional
            The start values of the new run, ``"instance.variable"`` -> value, each checked as
            :meth:`System.set_start` checks it; they replace the previous run's (a variable not
            named starts from its FMU's default). Default: the start values the Execution was
            created with.

        Raises
        ------
        StartValueError
            A start value :meth:`System.set_start` would refuse (the execution is left as it was).
        OrchestrationError
            The execution is closed: a run failed (its FMUs were freed), or :meth:`close` was called.
        CosimulationError
            A reset failed; every instance is then freed.
        """
        if self._state == "closed":
            raise OrchestrationError("cannot reset a closed execution (a failed run closes it): create a new one")
        if start_values is None:
            start_values = self._created_start_values
        else:
            start_values = dict(self.system.coerce_start(ref, value) for ref, value in start_values.items())
        try:
            for instance in self._instances.values():
                if instance.instantiated:
                    self._guard(instance, instance.fmi.function("Reset"), instance.reset)
        except BaseException:
            self.close()
            raise
        self._start_values = start_values
        if any(isinstance(action, LoopSolver) for calls in self._calls or () for action in calls):
            self._calls = None   # a loop's solver keeps what it learnt (its statistics): compiled anew
        self._state = "created"
        self._new_run()

    def _new_run(self) -> None:
        """The run's own state, as before its first step (a new step controller: the last run's
        step adapted to it)."""
        self.stepper = None if self._step_control is None else StepController(*self._step_control)
        #: The instance that ended the simulation (fmi2Terminated after a discarded step, FMI 3.0's
        #: terminateSimulation), if one did.
        self.ended_by: str | None = None
        self._ending.clear()
        self._k = 0
        self._wall = 0.0
        self._steps_run = 0

    def _exchange_calls(self, instances: Sequence[FmuInstance]) -> tuple[list, list, list]:
        """The initialization's transfers, the steps' exchange and doSteps, compiled (once: a
        reset keeps the FMUs' instances and the signals' arrays they are bound to)."""
        if self._calls is None:
            self._calls = (
                compile_transfers(self._init_transfers, self._instances, self.signals, self.network.sources,
                                  timed=False, loops=self.loops),
                compile_transfers(self._step_transfers, self._instances, self.signals, self.network.sources,
                                  timed=self.timing_enabled, loops=self.loops),
                compile_do_steps(instances, timed=self.timing_enabled, ended=self._ending))
        return self._calls

    def run(self, stop: float) -> None:
        """Advance to the last communication point t0 + k*h <= stop (within 1e-9 h).

        Initializes first if needed. May be called again with a later ``stop`` (up to the
        Execution's own ``stop``, if it has one). With error control the run ends exactly at
        ``stop``. The results are the observers' (a
        :class:`~orchestration.master.recorders.TimeSeriesRecorder`). A run that an FMU ends
        (:attr:`ended_by`) returns normally, at the communication point before that FMU's
        discarded step, or after its completed one (FMI 3.0's terminateSimulation).

        Raises
        ------
        OrchestrationError
            ``stop`` beyond the Execution's stop, or the simulation was ended by an FMU.
        CosimulationError
            An FMU call failed. The observers are told (a recorder with a path finishes its
            partial file with the rows recorded so far) and every instance is freed; likewise for any other
            exception, ``KeyboardInterrupt`` included, which is re-raised.
        """
        if self._state == "closed":
            raise OrchestrationError("the execution is closed")
        if self.ended_by is not None:
            raise OrchestrationError(f"the simulation was ended at t={self.time!r} by instance '{self.ended_by}'")
        stop = float(stop)
        if self.stop is not None and stop > self.stop + 1e-9 * self.step_size:
            raise OrchestrationError(
                f"run(stop={stop!r}) is beyond the Execution's stop time {self.stop!r}, which the FMUs were "
                "given (fmi2SetupExperiment, fmi3EnterInitializationMode); create the Execution with a later "
                "stop (or none)")
        if self.stepper is None:
            stop_step = self._step_index(stop)
            if stop_step < self._k:
                raise ValueError(f"stop={stop!r} is before the current time {self.time!r}")
            stop_time = self.start + stop_step * self.step_size
        elif stop < self.time:
            raise ValueError(f"stop={stop!r} is before the current time {self.time!r}")
        else:
            stop_step, stop_time = None, stop
        error: BaseException | None = None
        try:
            with deferred_interrupt(immediate=self.isolated) as interrupted:
                if self._state == "created":
                    self.initialize()
                run = RunInfo(self.start, self.step_size, self._k, stop_step, self.time, stop_time)
                for observer in self.observers:
                    observer.run_started(run)
                wall = _time.perf_counter()
                first = self._k
                try:
                    if self.stepper is None:
                        self._advance(stop_step, interrupted)
                    else:
                        self._advance_controlled(stop_time, interrupted)
                finally:
                    self._wall += _time.perf_counter() - wall
                    self._steps_run += self._k - first
        except BaseException as exc:
            error = exc
            raise
        finally:
            self._finish(error)
        log_loop_statistics(self._exchange)

    def _finish(self, error: BaseException | None) -> None:
        try:
            # a signal waits until every observer is told (a recorder finishes its file); a second stops at once
            with deferred_interrupt():
                failure = tell_finished(self.observers, self._k, self.time, error)
        except BaseException:
            self.close()
            raise
        if error is not None or failure is not None:
            self.close()
        if failure is not None:
            raise failure

    # ------------------------------------------------------------------ faults
    def _guard(self, instance: FmuInstance, function: str, call: Callable, *args) -> Any:
        """Call outside the hot loop, turning a failure into a CosimulationError of ``instance``."""
        return self._instances.guard(instance, function, self.time, call, *args)

    def _guard_action(self, action: Callable, context: str = "") -> None:
        try:
            action()
        except FMICallException as exc:
            raise self._instances.fault(action, exc, self.time) from exc
        except AlgebraicLoopError as exc:
            raise exc.at(self.time, context) from None

    def loop_statistics(self) -> dict[str, tuple[int, float, int]]:
        """Each algebraic loop of the steps -> (solves, mean and most iterations per solve)."""
        return loop_statistics(self._exchange)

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
        calls = {name: i.timer.calls for name, i in self._instances.items()}
        compiled = self.compiled.calls if self.compiled is not None else 0
        instrumentation = (sum(calls.values()) - compiled) * cost_per_call()
        if compiled:
            instrumentation += compiled * self.compiled.timing_cost()
        return TimingReport(steps=self._steps_run, wall=self._wall, calls=calls, loops=self.loop_statistics(),
                            fmu={name: i.timer.seconds for name, i in self._instances.items()},
                            instrumentation=instrumentation)

    def __repr__(self) -> str:
        return (f"Execution({self.system!r}, start={self.start}, step={self.step_size}, "
                f"algorithm={self.algorithm.name!r}, t={self.time}, state={self._state!r})")
