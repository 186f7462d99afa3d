"""Error-controlled communication steps: step doubling with FMU state rollback.

From a communication point t, the :class:`StepController` saves every FMU's state
(``fmi2GetFMUstate``, ``fmi3GetFMUState``) and the exchanged values, advances the whole system
by one step of h (every FMU's doStep, then the algorithm's exchange), rolls back
(``fmi2SetFMUstate``, ``fmi3SetFMUState``, the exchange at t done again), and advances by two
steps of h/2. The difference of the two results on the connected Real outputs (FMI 2.0 Reals,
FMI 3.0 Float64s) estimates the local error of the
step of h (Richardson; a co-simulation step with its inputs held is first-order accurate, so
that error is of order h^2). It is controlled per unit of simulated time (error per unit step),
so that the errors of all the steps of a run add up to about ``tolerance`` per second:

    err = max_i |y_half,i - y_full,i| / (tolerance * (1 + |y_half,i|) * h / 1 s)

``err <= 1`` accepts the two half steps (the more accurate result, already in the FMUs); else
the step is rolled back and retried with a smaller h. Either way the next h is
``h * min(4, max(0.2, 0.9 / err))`` within ``[min_step, max_step]`` (the standard controller
for an error per unit step of order h, as in the error-controlled masters of PyFMI and
libcosim's ECCO). An FMU that discards a step (and does not ask to end the simulation) makes
it rejected like a too large error. An FMI 3.0 FMU that asks to end the simulation after a
completed step (terminateSimulation with status OK) does so at the end of the accepted step (a
request made in a step that is rolled back is void; one made at the end of the first half step
ends the step there). Each accepted step costs three steps of the system.

Outputs declared ``variability="discrete"`` (piecewise constant: they change only at events)
are not compared. An output that is held over each step and resampled at the next, as a
sampled-data controller's is, but declared continuous, makes an error of the step's own order
(per unit step, one that does not shrink with h): the step is then refused as soon as shrinking
it 16 times has not divided the error by 4 (it would by 16), naming the output, rather than shrunk
to ``min_step``.
"""

from __future__ import annotations

import contextlib
import math
from typing import Callable, Iterable, Sequence

import numpy as np
from fmpy.fmi1 import FMICallException

from .errors import OrchestrationError
from .fmi import DISCARD, FLOAT64

__all__ = ["StepController"]

SAFETY, GROWTH, SHRINKAGE = 0.9, 4.0, 0.2


class StepController:
    """Step doubling with rollback (see the module docstring); used by an Execution with a tolerance.

    Parameters
    ----------
    tolerance : float
        The accepted error per second of simulated time, relative to ``1 + |y|``.
    step : float
        The first step.
    min_step, max_step : float or None
        Bounds of the step (defaults ``step * 1e-6`` and unbounded).

    Attributes
    ----------
    time : float or None
        The last accepted communication point (None before initialization).
    h : float
        The step the next attempt starts from.
    accepted, rejected, system_steps : int
        Steps accepted and rejected, and steps of the whole system (the doStep of every FMU)
        taken: three per attempt.
    """

    def __init__(self, tolerance: float, step: float, min_step: float | None = None,
                 max_step: float | None = None):
        self.tolerance = _positive("tolerance", tolerance)
        self.min_step = _positive("min_step", step * 1e-6 if min_step is None else min_step)
        self.max_step = math.inf if max_step is None else _positive("max_step", max_step)
        if self.min_step > self.max_step:
            raise ValueError(f"min_step {self.min_step!r} is larger than max_step {self.max_step!r}")
        self.h = min(max(float(step), self.min_step), self.max_step)
        self.time: float | None = None
        self.accepted = self.rejected = self.system_steps = 0
        self.failed_action: Callable | None = None

    @staticmethod
    def check(instances: Iterable) -> None:
        """Refuse FMUs that cannot be rolled back or cannot vary their step."""
        for instance in instances:
            cs = instance.component.model_description.coSimulation
            missing = [flag for flag in ("canGetAndSetFMUstate", "canHandleVariableCommunicationStepSize")
                       if not getattr(cs, flag, False)]
            if missing:
                raise OrchestrationError(
                    f"error-controlled steps need every FMU to roll back and vary its step, but instance "
                    f"'{instance.name}' does not declare {' and '.join(missing)} = true; run it with a fixed "
                    "step (no tolerance)")

    def started(self, t0: float, instances: Sequence, do_steps: Sequence[Callable], exchange: Sequence[Callable],
                signals, network, ended: list | None = None) -> None:
        """Initialization is done: step these FMUs with these compiled calls from ``t0``;
        ``do_steps`` append to ``ended`` the FMUs that ask to end after a completed step."""
        self.time = t0
        self._instances = {instance.name: instance for instance in instances}
        self._states = [(i.get_state, i.set_state, i.free_state) for i in instances]
        self._do_steps, self._exchange = list(do_steps), list(exchange)
        self._ended = ended if ended is not None else []
        self._arrays = signals.arrays
        self._real = signals.arrays[FLOAT64]
        refs = [ref for ref in dict.fromkeys(network.sources.values()) if not self._discrete(ref)]
        compared = [(ref, *signals.slot(ref)) for ref in refs]
        compared = [(ref, index) for ref, storage, index in compared if storage == FLOAT64]
        self._compared_refs = [ref for ref, _ in compared]   # none: every exchanged Real is compared
        self._compared = np.asarray([index for _, index in compared] or range(self._real.size), dtype=np.intp)
        self._worst = 0

    def _discrete(self, ref) -> bool:
        """The output ``ref`` is declared piecewise constant (variability discrete)."""
        variable = self._instances[ref.instance].component.variables.get(ref.name)
        return variable is not None and variable.variability == "discrete"

    def step(self, stop_time: float) -> None:
        """Advance to the next accepted communication point (at most ``stop_time``)."""
        t = self.time
        tried: list[tuple[float, float]] = []   # (h, error) of the rejected attempts from t
        while True:
            remaining = stop_time - t
            final = self.h >= remaining * (1 - 1e-12)
            h = remaining if final else self.h
            states = [get() for get, _, _ in self._states]
            saved = {storage: array.copy() for storage, array in self._arrays.items()}
            try:
                error, halted = self._attempt(t, h, states, saved)
                if error <= 1:
                    self.accepted += 1
                    self.time = halted if halted is not None else stop_time if final else t + h
                    if not final and halted is None:
                        self.h = min(self.max_step, h * _factor(error))
                    return
                self._restore(t, states, saved)
            finally:
                for (_, _, free), state in zip(self._states, states):
                    with contextlib.suppress(Exception):   # a failure to free hides no other error
                        free(state)
            self.rejected += 1
            if math.isfinite(error):
                earlier = next(((h0, e0) for h0, e0 in tried if h <= h0 / 16 and error >= e0 / 4), None)
                if earlier is not None:
                    raise OrchestrationError(self._no_order(t, earlier, h, error))
                tried.append((h, error))
            if h <= self.min_step * (1 + 1e-12):
                raise OrchestrationError(
                    f"error-controlled step at t={t!r}: the error is {error:.3g} times the tolerance "
                    f"{self.tolerance:g} even at the minimum step {self.min_step:g}")
            self.h = max(self.min_step, h * _factor(error))

    def _no_order(self, t: float, first: tuple[float, float], h: float, error: float) -> str:
        worst = self._compared_refs[self._worst] if self._compared_refs else "an exchanged value"
        return (f"error-controlled step at t={t!r}: the error does not shrink with the step as error control needs "
                f"({first[1]:.3g} times the tolerance {self.tolerance:g} at h = {first[0]:g} s, still {error:.3g} at "
                f"h = {h:g} s), most on {worst}: an output held over each step and resampled at the next (a "
                "sampled-data controller's) changes by an amount of the step's own order, which only steps far "
                "below any useful size bring below the tolerance; run it with a fixed "
                "step (no tolerance), or declare such outputs variability=\"discrete\" (they are then not compared)")

    def _attempt(self, t: float, h: float, states, saved) -> tuple[float, float | None]:
        """One step of h, roll back, two of h/2: the error estimate (inf if an FMU discarded),
        and t + h/2 if an FMU asked to end the simulation there (the step is then accepted
        there, without an estimate), else None."""
        try:
            self._advance(t, h)
            full = self._real[self._compared]
            self._restore(t, states, saved)
            self._advance(t, h / 2)
            if self._ended:
                return 0.0, t + h / 2
            self._advance(t + h / 2, h / 2)
        except FMICallException as exc:
            action = self.failed_action
            if exc.status != DISCARD or self._instances[action.instance].asks_to_end(exc, action.function):
                raise
            return math.inf, None   # rejected: rolled back and retried with a smaller step
        half = self._real[self._compared]
        if half.size == 0:
            return 0.0, None
        errors = np.abs(half - full) / (self.tolerance * h * (1 + np.abs(half)))
        self._worst = int(np.argmax(errors))
        return float(errors[self._worst]), None

    def _advance(self, t: float, h: float) -> None:
        for action in self._do_steps:
            try:
                action(t, h, False)
            except FMICallException:
                self.failed_action = action
                raise
        self.system_steps += 1
        self._exchange_values()

    def _exchange_values(self) -> None:
        for action in self._exchange:
            try:
                action()
            except FMICallException:
                self.failed_action = action
                raise

    def _restore(self, t: float, states, saved) -> None:
        """Back to the point t: FMU states (a request to end made since is void), the exchanged
        values, the exchange at t (inputs)."""
        for (_, set_state, _), state in zip(self._states, states):
            set_state(state)
        self._ended.clear()
        for storage, array in self._arrays.items():
            array[...] = saved[storage]
        self._exchange_values()


def _factor(error: float) -> float:
    """The step-size factor for an error per unit step of order h."""
    if error == 0:
        return GROWTH
    if not math.isfinite(error):
        return SHRINKAGE
    return min(GROWTH, max(SHRINKAGE, SAFETY / error))


def _positive(name: str, value: float) -> float:
    value = float(value)
    if not (math.isfinite(value) and value > 0):
        raise ValueError(f"{name} must be finite and > 0, got {value!r}")
    return value
