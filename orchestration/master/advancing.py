"""How an :class:`~.execution.Execution` advances: the compiled loop, its readable twin in Python,
and error-controlled steps; and how a run ends that an FMU ends.

:class:`Stepping` is a part of :class:`~.execution.Execution` (its base): it works on the
Execution's instances, calls, observers and clock, and knows no FMU but through them.

- :meth:`Stepping._advance_compiled`: stretches of fixed steps in C (:mod:`.compiled`);
- :meth:`Stepping._advance_python`: the same steps in Python, bit for bit (the fallback and the
  readable twin);
- :meth:`Stepping._advance_controlled`: error-controlled steps (:mod:`.stepping`).

In each, ``interrupted`` becomes non-empty on Ctrl-C or SIGTERM
(:func:`~.interrupt.deferred_interrupt`): the loop stops at the communication point it has
reached, between FMU calls.
"""
from __future__ import annotations

import logging
import math

from fmpy.fmi1 import FMICallException

from .compiled import CompiledLoop, Unsupported, compile_loop
from .errors import AlgebraicLoopError, OrchestrationError
from .instance import FmuInstance
from .interrupt import Interrupted
from .native import NativeUnavailable

__all__ = ["Stepping"]

logger = logging.getLogger("orchestration.master.execution")


class Stepping:
    """The steps of an Execution (its base class; see the module)."""

    def _step_index(self, stop: float) -> int:
        """k of the last communication point t0 + k*h <= ``stop`` (within 1e-9 h; a stop off the grid
        is warned of)."""
        ratio = (stop - self.start) / self.step_size
        n = round(ratio)
        if abs(ratio - n) <= 1e-9 * max(1.0, abs(ratio)):
            return int(n)
        n = math.floor(ratio)
        logger.warning("stop=%r is not t0 + k*h; the run ends at the last communication point %r",
                       stop, self.start + n * self.step_size)
        return int(n)

    def _compile_loop(self, instances: list[FmuInstance]) -> CompiledLoop | None:
        """The compiled loop, if ``loop`` allows it and it does all the Python loop would."""
        if self.loop == "python" or self.stepper is not None:
            return None
        try:
            isolated = [i.name for i in instances if i.isolated]
            if isolated:
                raise Unsupported(f"instance '{isolated[0]}' runs in a process of its own (isolate): its calls are "
                                  "messages to that process, not calls of the FMU's functions")
            return compile_loop(self._do_steps, self._exchange, self.observers, instances, self.timing_enabled,
                                self.threads)
        except (Unsupported, NativeUnavailable) as exc:
            if self.loop == "compiled":
                raise OrchestrationError(f"the compiled loop cannot run this execution: {exc}") from None
            logger.debug("the Python loop steps this execution: %s", exc)
            return None

    def _advance(self, stop_step: int, interrupted: list) -> None:
        if self.compiled is None:
            self._advance_python(stop_step, interrupted)
        else:
            self._advance_compiled(stop_step, interrupted)

    def _advance_compiled(self, stop_step: int, interrupted: list) -> None:
        """The Python loop's twin (:meth:`_advance_python`): stretches of steps in C
        (:class:`~.compiled.CompiledLoop`), the signal check, the checkpoint observers and the
        decisions on failures and ends here, as there. A recorder without room is given a Python
        step (which makes room as the recorder does)."""
        t0, h = self.start, self.step_size
        compiled, ending = self.compiled, self._ending
        notify = [o.communication_point for o in compiled.checkpoints]
        k = self._k
        t = t0 + k * h
        try:
            while k < stop_step and not ending:
                if interrupted:
                    raise Interrupted(interrupted[0])
                if compiled.room() == 0:
                    self._advance_python(k + 1, interrupted)
                    k = self._k
                    t = t0 + k * h
                    continue
                try:
                    compiled.run(k, stop_step, t0, h, ending)
                finally:
                    k = self._k = compiled.k
                t = t0 + k * h
                for callback in notify:
                    callback(k, t)
        except FMICallException as exc:
            t = t0 + k * h
            if not self._ended_by_fmu(compiled.failed, exc, t):
                raise self._instances.fault(compiled.failed, exc, t) from exc
        if ending and self.ended_by is None:
            self._ended(ending[0], t, completed=True)

    def _advance_python(self, stop_step: int, interrupted: list) -> None:
        """The hot loop: step every FMU, exchange, notify; FMI failures become CosimulationError.

        ``interrupted`` becomes non-empty on Ctrl-C or SIGTERM (see :func:`~.interrupt.deferred_interrupt`):
        the loop then stops at the communication point it has reached, between FMU calls.
        """
        t0, h = self.start, self.step_size
        do_steps, exchange, ending = self._do_steps, self._exchange, self._ending
        notify = [o.communication_point for o in self.observers]
        k = self._k
        t = t0 + k * h
        action = None
        try:
            while k < stop_step and not ending:
                if interrupted:
                    raise Interrupted(interrupted[0])
                for action in do_steps:
                    action(t, h, True)
                k += 1
                t = t0 + k * h
                for action in exchange:
                    action()
                self._k = k
                for callback in notify:
                    callback(k, t)
            action = self._settle   # the sets of the last exchange, posted to isolated FMUs
            action()
        except FMICallException as exc:
            self._k = k
            if not self._ended_by_fmu(action, exc, t):
                raise self._instances.fault(action, exc, t) from exc
        except AlgebraicLoopError as exc:
            raise exc.at(t) from None
        finally:
            self._k = k
        if ending and self.ended_by is None:  # (an FMU that discarded the step ended the run before it)
            self._ended(ending[0], t, completed=True)

    def _advance_controlled(self, stop_time: float, interrupted: list) -> None:
        """Error-controlled steps up to ``stop_time`` (see :class:`~.stepping.StepController`)."""
        notify = [o.communication_point for o in self.observers]
        stepper = self.stepper
        while stepper.time < stop_time:
            if interrupted:
                raise Interrupted(interrupted[0])
            t = stepper.time
            try:
                stepper.step(stop_time)
            except FMICallException as exc:
                action = stepper.failed_action
                if self._ended_by_fmu(action, exc, t):
                    return
                raise self._instances.fault(action, exc, t) from exc
            except AlgebraicLoopError as exc:
                raise exc.at(t) from None
            self._k += 1
            for callback in notify:
                callback(self._k, stepper.time)
            if self._ending:
                self._ended(self._ending[0], stepper.time, completed=True)
                break
        try:
            self._settle()   # the sets of the last exchange, posted to isolated FMUs
        except FMICallException as exc:
            raise self._instances.fault(self._settle, exc, stepper.time) from exc

    def _ended_by_fmu(self, action, exc: FMICallException, t: float) -> bool:
        """True if ``exc`` is a discarded step of an FMU that asks to end the simulation (FMI 2.0,
        4.2.3: fmi2GetBooleanStatus(fmi2Terminated); FMI 3.0: terminateSimulation); the run then
        ends at ``t``."""
        instance = self._instances.get(getattr(action, "instance", None))
        if instance is None or not instance.asks_to_end(exc, getattr(action, "function", None)):
            return False
        self._ended(instance.name, t, completed=False)
        return True

    def _ended(self, name: str, t: float, completed: bool) -> None:
        """Instance ``name`` ended the simulation, the run at ``t``: after its step (``completed``) or before."""
        self.ended_by = name
        if completed:
            logger.info("instance '%s' ended the simulation with its step to t=%r; the run ends there", name, t)
        else:
            logger.info("instance '%s' ended the simulation in its step from t=%r; the run ends there", name, t)
