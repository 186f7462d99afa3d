"""One FMU instance's lifecycle: load, instantiate, and terminate and free at the end.

:class:`FmuInstance` owns an instance's fmpy object (``FMU2Slave`` or ``FMU3Slave``), its log
and the status of its last failed call; the :class:`~orchestration.master.execution.Execution`
drives it. What differs between FMI 2.0 and 3.0 comes from the component's
:class:`~.fmi.FmiVersion` (:attr:`FmuInstance.fmi`).

An FMU is extracted once per process and content (:func:`extracted`), and every instance of it, in this
Execution and the next, loads its binary from there: ``dlopen`` of one path maps the library
once. A library that cannot be unloaded (pythonfmu's, and so the project's FMUs, stay mapped until
the process exits) is then mapped once per FMU file, not once per Execution, and a study that runs
thousands of Executions in one worker does not run out of memory. The folders are removed when the
process exits; each names its owner's pid, so that the next process removes those of a process that
died (:func:`~.archives.owned_folder`).

An :attr:`~FmuInstance.isolated` instance's fmpy object is in a process of its own
(:class:`~.proxy.FmuProxy`, which has the same interface); :func:`isolated_instances` says which.
"""

from __future__ import annotations

import atexit
import logging
import math
import os
import shutil
import threading
from pathlib import Path
from typing import Any, Callable, Collection, Sequence

from fmpy.fmi1 import FMICallException

from .archives import extract
from .errors import CosimulationError, OrchestrationError
from .fmi import DISCARD, FATAL, FmiVersion, StepResults
from .fmu_files import file_digest
from .fmu_log import FmuLog
from .proxy import FmuProxy, ProcessFault
from .system import Component, System
from .timing import Timer

__all__ = ["FmuInstance", "Instances", "close_all", "extracted", "isolated_instances"]

logger = logging.getLogger(__name__)

_extractions: dict[str, str] = {}
_extractions_lock = threading.Lock()


def extracted(fmu: str | Path) -> str:
    """The folder where the FMU file ``fmu`` is extracted: once per process and content (the same
    bytes read from another path, as from every reading of an SSP archive, share it), removed
    when the process exits (or, if it dies, by the next one: :func:`~.archives.owned_folder`)."""
    digest = file_digest(fmu)
    with _extractions_lock:
        folder = _extractions.get(digest)
        if folder is None or not os.path.isdir(folder):
            folder = _extractions[digest] = extract(fmu)
        return folder


@atexit.register
def _remove_extractions() -> None:
    for folder in _extractions.values():
        shutil.rmtree(folder, ignore_errors=True)

#: Instances that returned fatal: never called again (FMI 2.0, 2.1.3; FMI 3.0, 2.2.3), kept alive.
_ABANDONED: list = []


class FmuInstance:
    """One instance of an FMU in a system.

    Attributes
    ----------
    name : str
        The instance name.
    component : Component
        Its FMU and modelDescription.
    fmi : FmiVersion
        Its FMI version's table.
    fmu : fmpy.fmi2.FMU2Slave, fmpy.fmi3.FMU3Slave or None
        The loaded FMU (None before :meth:`load` and after :meth:`close`).
    log : FmuLog
        Its messages.
    failed_status : int or None
        The status of its last failed call (discard, error, fatal).
    initialized : bool
        The exit from initialization mode succeeded (so terminating is allowed).
    timer : Timer
        Time spent in its FMI calls (when the execution times them).
    step_results : StepResults or None
        The outputs of its last fmi3DoStep (FMI 3.0, once its steps are compiled).
    get_state, set_state, free_state : callable
        fmpy's methods that get, set and free an FMU state (after :meth:`load`).
    isolated : bool
        Its FMU runs in a process of its own (``fmu`` is then a :class:`~.proxy.FmuProxy`).
    step_timeout : float or None
        With ``isolated``: the seconds a doStep may take before its process is killed.
    """

    def __init__(self, component: Component, message_limit: int, isolated: bool = False,
                 step_timeout: float | None = None):
        self.name = component.name
        self.component = component
        self.fmi: FmiVersion = component.fmi
        self.log = FmuLog(component.name, message_limit)
        self.fmu = None
        self.step_results: StepResults | None = None
        self.failed_status: int | None = None
        self.initialized = False
        self.timer = Timer()
        self.isolated = isolated
        self.step_timeout = step_timeout
        self._instantiated = False
        self._callbacks = None

    @property
    def messages(self) -> list[str]:
        """Its last log messages."""
        return list(self.log.messages)

    def load(self) -> None:
        """Load the FMU's binary (from :func:`extracted`, unless the FMU is a folder), in a
        process of its own if the instance is :attr:`isolated`."""
        md = self.component.model_description
        path = Path(self.component.fmu_path)
        folder = str(path) if path.is_dir() else extracted(path)
        identifier = md.coSimulation.modelIdentifier
        if self.isolated:   # the child loads it while the others start: see loaded()
            self.fmu = FmuProxy(self.fmi, md.guid, folder, identifier, self.name, self.log, self.step_timeout)
        else:
            self.fmu = self.fmi.slave(guid=md.guid, unzipDirectory=folder, modelIdentifier=identifier,
                                      instanceName=self.name)
        self.get_state, self.set_state, self.free_state = (getattr(self.fmu, m) for m in self.fmi.state_methods)

    def loaded(self) -> None:
        """Wait until the FMU is loaded (an isolated one loads in its process after :meth:`load`)."""
        if self.isolated:
            self.fmu.loaded()

    def instantiate(self, logging_on: bool) -> None:
        """fmi2Instantiate or fmi3InstantiateCoSimulation, with this instance's log callbacks."""
        if self.isolated:
            self.fmu.instantiate_logged(logging_on)
        else:  # the FMU keeps a pointer to the callbacks: keep them alive
            self._callbacks = self.fmi.instantiate(self.fmu, self.log, logging_on)
        self._instantiated = True

    @property
    def instantiated(self) -> bool:
        """Its instance exists (instantiated and not freed)."""
        return self._instantiated and self.fmu is not None

    def reset(self) -> None:
        """fmi2Reset or fmi3Reset: the instance as just instantiated (its library, its instance and
        its log callbacks kept), its messages forgotten."""
        self.fmu.reset()
        self.initialized = False
        self.log.messages.clear()

    def setup_experiment(self, start: float, stop: float | None) -> None:
        """fmi2SetupExperiment(start, stop) (FMI 2.0; nothing in FMI 3.0, which takes them in
        :meth:`enter_initialization_mode`); ``stop`` None: not defined."""
        if self.fmi.setup_experiment is not None:
            self.fmi.setup_experiment(self.fmu, start, stop)

    def enter_initialization_mode(self, start: float, stop: float | None) -> None:
        """fmi2EnterInitializationMode, or fmi3EnterInitializationMode(start, stop)."""
        self.fmi.enter_initialization_mode(self.fmu, start, stop)

    def asks_to_end(self, exc: FMICallException, function: str | None) -> bool:
        """Whether the failed call ``function`` was a discarded step by which the FMU asks to end
        the simulation (FMI 2.0, 4.2.3: fmi2GetBooleanStatus(fmi2Terminated) is then true; FMI
        3.0: fmi3DoStep's terminateSimulation); an FMU that does not tell does not ask."""
        if exc.status != DISCARD or function != self.fmi.do_step:
            return False
        try:
            return self.fmi.asks_to_end(self.fmu, self.step_results)
        except Exception:
            return False

    def close(self) -> None:
        """Terminate (when FMI allows it) and free the instance, unload the library."""
        fmu, self.fmu = self.fmu, None
        if fmu is None:
            return
        if self.isolated and (self.failed_status == FATAL or not fmu.alive):
            fmu.kill()   # its process may be gone, or in the middle of a call: no FMI call is safe
            self._instantiated = self.initialized = False
            self.log.close()
            return
        if self.failed_status == FATAL:
            # FMI 2.0, 2.1.3: after fmi2Fatal "it is not possible to call any other function for
            # any of the FMU instances" (FMI 3.0 alike). (pythonfmu 0.7.0 would also release its
            # Python objects a second time in fmi2FreeInstance and corrupt the interpreter.) Keep it loaded.
            logger.warning("instance '%s' returned fmi%sFatal: %s allows no further call, so it is "
                           "neither terminated nor freed", self.name, self.fmi.version[0], self.fmi.name)
            _ABANDONED.append((fmu, self._callbacks))
            self.log.close()
            self._instantiated = self.initialized = False
            return
        try:
            if self.initialized and (self.failed_status is None or self.failed_status <= DISCARD):
                fmu.terminate()
        except Exception as exc:
            logger.warning("instance '%s': fmi%sTerminate failed: %s", self.name, self.fmi.version[0], exc)
        try:
            if self._instantiated:
                fmu.freeInstance()  # fmi2FreeInstance / fmi3FreeInstance, then unloads the shared library
            else:
                fmu.freeLibrary()
        except Exception as exc:
            logger.warning("instance '%s': freeing failed: %s", self.name, exc)
        finally:
            self._instantiated = self.initialized = False
            self.log.close()
            if self.isolated:
                fmu.close()


class Instances(dict):
    """An Execution's instances by name, and what a failed call does to them: the failure is
    recorded (after a fatal status, on every instance of that FMU) and reported as a
    :class:`~orchestration.master.errors.CosimulationError`."""

    def failed(self, instance: FmuInstance, status: int) -> None:
        instance.failed_status = status
        if status == FATAL:  # "corrupted for all FMU instances": every instance of that FMU
            guid = instance.component.model_description.guid
            for other in self.values():
                if other.component.model_description.guid == guid:
                    other.failed_status = FATAL

    def fault(self, action, exc: FMICallException, t: float | None) -> CosimulationError:
        """The error of a failed compiled ``action`` (tagged with its instance and function) at ``t``."""
        name = getattr(action, "instance", "?")
        instance = self.get(name)
        if instance is not None:
            self.failed(instance, exc.status)
        messages = instance.messages if instance is not None else []
        return _failure(name, exc.function or getattr(action, "function", "?"), t, messages, exc)

    def guard(self, instance: FmuInstance, function: str, t: float, call: Callable, *args) -> Any:
        """``call(*args)`` of ``instance`` at ``t``, a failure a CosimulationError (``function`` names
        the FMI function where fmpy does not, as when it raises a bare Exception)."""
        try:
            return call(*args)
        except FMICallException as exc:
            self.failed(instance, exc.status)
            raise _failure(instance.name, exc.function, t, instance.messages, exc) from exc
        except (OrchestrationError, KeyboardInterrupt):
            raise
        except Exception as exc:  # fmpy raises bare Exceptions (instantiate, library loading)
            raise CosimulationError(instance.name, function, t, instance.messages, detail=str(exc)) from exc

    def set_start_values(self, system: System, values: dict, t: float) -> None:
        """Set ``values`` (reference -> value) with fmpy's setters, one call per instance and storage."""
        grouped: dict[tuple[str, str], tuple[list[int], list[Any]]] = {}
        for ref, value in values.items():
            variable = system.variable(ref)
            vrs, held = grouped.setdefault((ref.instance, self[ref.instance].fmi.storage(variable)), ([], []))
            vrs.append(variable.valueReference)
            held.append(value)
        for (name, storage), (vrs, held) in grouped.items():
            instance = self[name]
            self.guard(instance, instance.fmi.set(storage), t, getattr(instance.fmu, instance.fmi.setter(storage)),
                       vrs, held)


def isolated_instances(system: System, isolate: bool | str | Collection[str],
                       step_timeout: float | None) -> set[str]:
    """The names of the instances to run out of process: all (True), none (False), those named
    (ValueError for an unknown one, and for a ``step_timeout`` with none or not positive)."""
    names = [c.name for c in system.components()]
    if step_timeout is not None and not (math.isfinite(step_timeout) and step_timeout > 0):
        raise ValueError(f"step_timeout must be finite and > 0, got {step_timeout!r}")
    if isinstance(isolate, bool):
        chosen = set(names) if isolate else set()
    else:
        chosen = {isolate} if isinstance(isolate, str) else set(isolate)
        unknown = sorted(chosen.difference(names))
        if unknown:
            raise ValueError(f"isolate names no instance {', '.join(map(repr, unknown))} of the system "
                             f"(its instances: {', '.join(names)})")
    if step_timeout is not None and not chosen:
        raise ValueError("step_timeout bounds the steps of FMUs out of process: isolate them too")
    return chosen


def _failure(name: str, function: str, t: float | None, messages: list[str],
             exc: FMICallException) -> CosimulationError:
    """The error of a failed call: its status, or how the FMU's process ended (:class:`~.proxy.ProcessFault`)."""
    if isinstance(exc, ProcessFault):
        return CosimulationError(name, function, t, messages, detail=exc.detail)
    return CosimulationError(name, function, t, messages, status=exc.status)


def close_all(instances: Sequence[FmuInstance]) -> None:
    """Close every instance, even if closing one is interrupted (the first interrupt is re-raised)."""
    interrupt = None
    for instance in reversed(instances):
        try:
            instance.close()
        except BaseException as exc:  # KeyboardInterrupt while freeing: free the others first
            interrupt = interrupt or exc
    if interrupt is not None:
        raise interrupt
