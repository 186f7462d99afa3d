"""Exceptions of the co-simulation master.

Every error the master raises derives from :class:`OrchestrationError`, so a caller can catch
the master's problems without catching programming errors. Each exception carries the data
that explains it as attributes (instance, variable references, time, FMU log messages), and a
message that a user can act on.
"""

from __future__ import annotations

from typing import Sequence

from fmpy.fmi2 import fmi2Discard, fmi2Error, fmi2Fatal, fmi2OK, fmi2Pending, fmi2Warning

#: A status (fmi2Status and fmi3Status have the same values) -> its name, as FMI writes it in log messages.
STATUS_NAMES = {fmi2OK: "ok", fmi2Warning: "warning", fmi2Discard: "discard", fmi2Error: "error",
                fmi2Fatal: "fatal", fmi2Pending: "pending"}


class OrchestrationError(Exception):
    """Base class of all errors raised by the co-simulation master."""


class SystemDescriptionError(OrchestrationError, ValueError):
    """A system description is invalid (unknown instance, bad name, bad start value...)."""


class StartValueError(SystemDescriptionError):
    """A start value names an unknown variable, one that may not be set, or has the wrong type."""


class DependencyError(SystemDescriptionError):
    """A dependency statement (:meth:`System.set_dependencies`) names a variable that is not an
    output, an input that is not an input, or an input of another instance."""


class SSPError(SystemDescriptionError):
    """An SSP file (.ssd or .ssp) cannot be read, or uses a feature that is not supported."""


class ArchiveError(SSPError):
    """An FMU or .ssp archive, or an XML file of either, is corrupt, over a limit of
    :mod:`.archives`, or holds what is refused (XML entities, a modelIdentifier that is a path);
    an SSPError, as every SSP input that cannot be read is."""


class InvalidConnectionError(SystemDescriptionError):
    """A connection ``source -> target`` is rejected when it is made.

    Attributes
    ----------
    source, target : VariableRef
        The two ends of the rejected connection (anything that prints as ``instance.variable``).
    reason : str
        Why it was rejected.
    """

    def __init__(self, source, target, reason: str):
        self.source = source
        self.target = target
        self.reason = reason
        super().__init__(f"cannot connect {source} -> {target}: {reason}")


class UnknownVariableError(InvalidConnectionError):
    """One end of a connection names an instance or variable that does not exist."""


class CausalityError(InvalidConnectionError):
    """The source of a connection is not an output, or its target is not an input."""


class TypeMismatchError(InvalidConnectionError):
    """The two ends of a connection have different FMI types (e.g. Integer -> Real)."""


class InputAlreadyConnectedError(InvalidConnectionError):
    """The target input is already driven by another output."""


class AlgebraicLoopError(OrchestrationError):
    """A cycle of direct feedthrough that is refused, or whose solution was not found.

    Attributes
    ----------
    cycle : list of VariableRef
        The variables on the cycle, in data-flow order; the first is repeated at the end.
    time : float or None
        The communication point where solving it failed (None: refused when scheduled).
    residual : float or None
        The largest |G(x) - x| of the last iteration (None: refused when scheduled).
    iterations : int or None
        The evaluations of the loop done before giving up.
    """

    def __init__(self, cycle: Sequence, context: str = "", *, residual: float | None = None,
                 iterations: int | None = None, reason: str = "", time: float | None = None):
        self.cycle = list(cycle)
        self.residual, self.iterations, self.reason, self.time = residual, iterations, reason, time
        self.context = context
        path = " -> ".join(str(ref) for ref in self.cycle)
        where = f" during {context}" if context else ""
        if iterations is None:
            why = f"cannot be solved {reason}" if reason else "cannot be ordered (loops are not solved by this algorithm)"
            text = (f"algebraic loop{where}: the direct-feedthrough cycle {path} {why}: check the FMUs' ModelStructure "
                    "dependencies (or declare the true ones: System.set_feedthrough, set_dependencies), "
                    "break the loop with a non-feedthrough element, or use an algorithm "
                    "that solves loops")
        else:
            when = f" at t={time!r}" if time is not None else ""
            text = (f"algebraic loop {path} not solved{when}{where}: {reason or 'no convergence'}, "
                    f"residual {residual:.3g} after {iterations} iteration(s) (see LoopSettings: method, "
                    "relaxation, tolerances, max_iterations)")
        super().__init__(text)

    def at(self, time: float, context: str = "") -> "AlgebraicLoopError":
        """The same failure, located at communication point ``time``."""
        return AlgebraicLoopError(self.cycle, context or self.context, residual=self.residual,
                                  iterations=self.iterations, reason=self.reason, time=time)


class CosimulationError(OrchestrationError):
    """An FMU call failed (status discard, error or fatal) and stopped the run.

    Attributes
    ----------
    instance : str
        Name of the FMU instance whose call failed.
    function : str
        The FMI function, e.g. ``"fmi2DoStep"``, ``"fmi3GetFloat64"``.
    time : float
        The communication point at which the call was made (the start of the step for
        ``fmi2DoStep`` and ``fmi3DoStep``).
    status : int or None
        The status returned (2 discard, 3 error, 4 fatal), None if not a status failure (an
        fmi3DoStep asking for event mode or returning early: ``detail`` says so).
    messages : list of str
        The instance's last log messages (collected through the FMI logger callback).
    """

    def __init__(
        self,
        instance: str,
        function: str,
        time: float | None,
        messages: Sequence[str] = (),
        status: int | None = None,
        detail: str = "",
    ):
        self.instance = instance
        self.function = function
        self.time = time
        self.status = status
        self.messages = list(messages)
        what = f"status {status} ({STATUS_NAMES.get(status, 'illegal')})" if status is not None else detail
        when = f" at t={time!r}" if time is not None else ""
        text = f"instance '{instance}': {function} failed{when} with {what}"
        if self.messages:
            text += "\nFMU log messages:\n" + "\n".join(f"  {m}" for m in self.messages)
        else:
            text += " (the FMU logged no messages)"
        super().__init__(text)
