"""One FMU instance's lifecycle: load, instantiate, and terminate and free at the end.

:class:`FmuInstance` owns an instance's fmpy object, its log and the status of its last failed
call; the :class:`~orchestration.master.execution.Execution` drives it.

An FMU is extracted once per process and content (:func:`extracted`), and every instance of it, in this
Execution and the next, loads its binary from there: ``dlopen`` of one path maps the library
once. A library that cannot be unloaded (pythonfmu's, and so the project's FMUs, stay mapped until
the process exits) is then mapped once per FMU file, not once per Execution, and a study that runs
thousands of Executions in one worker does not run out of memory. The folders are removed when the
process exits.
"""

from __future__ import annotations

import atexit
import hashlib
import logging
import os
import shutil
import threading
from pathlib import Path
from typing import Sequence

import fmpy
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave, fmi2Discard, fmi2Fatal, fmi2Terminated

from .fmu_log import FmuLog
from .system import Component
from .timing import Timer

__all__ = ["FmuInstance", "close_all", "extracted"]

logger = logging.getLogger(__name__)

_extractions: dict[str, str] = {}
_extractions_lock = threading.Lock()


def extracted(fmu: str | Path) -> str:
    """The folder where the FMU file ``fmu`` is extracted: once per process and content (the same
    bytes read from another path, as from every reading of an SSP archive, share it), removed
    when the process exits."""
    with open(fmu, "rb") as file:
        digest = hashlib.file_digest(file, "sha256").hexdigest()
    with _extractions_lock:
        folder = _extractions.get(digest)
        if folder is None or not os.path.isdir(folder):
            folder = _extractions[digest] = fmpy.extract(str(fmu))
        return folder


@atexit.register
def _remove_extractions() -> None:
    for folder in _extractions.values():
        shutil.rmtree(folder, ignore_errors=True)

#: Instances that returned fmi2Fatal: never called again (FMI 2.0, 2.1.3), kept alive.
_ABANDONED: list = []


class FmuInstance:
    """One instance of an FMU in a system.

    Attributes
    ----------
    name : str
        The instance name.
    component : Component
        Its FMU and modelDescription.
    fmu : fmpy.fmi2.FMU2Slave or None
        The loaded FMU (None before :meth:`load` and after :meth:`close`).
    log : FmuLog
        Its messages.
    failed_status : int or None
        The fmi2Status of its last failed call (fmi2Discard, fmi2Error, fmi2Fatal).
    initialized : bool
        fmi2ExitInitializationMode succeeded (so fmi2Terminate is allowed).
    timer : Timer
        Time spent in its FMI calls (when the execution times them).
    """

    def __init__(self, component: Component, message_limit: int):
        self.name = component.name
        self.component = component
        self.log = FmuLog(component.name, message_limit)
        self.fmu: FMU2Slave | None = None
        self.failed_status: int | None = None
        self.initialized = False
        self.timer = Timer()
        self._instantiated = False
        self._callbacks = None

    @property
    def messages(self) -> list[str]:
        """Its last log messages."""
        return list(self.log.messages)

    def load(self) -> None:
        """Load the FMU's binary (from :func:`extracted`, unless the FMU is a folder)."""
        md = self.component.model_description
        path = Path(self.component.fmu_path)
        folder = str(path) if path.is_dir() else extracted(path)
        self.fmu = FMU2Slave(guid=md.guid, unzipDirectory=folder,
                             modelIdentifier=md.coSimulation.modelIdentifier, instanceName=self.name)

    def instantiate(self, logging_on: bool) -> None:
        """fmi2Instantiate, with this instance's log callbacks."""
        self._callbacks = self.log.callbacks()  # the FMU keeps a pointer to it: keep it alive
        self.fmu.instantiate(visible=False, callbacks=self._callbacks, loggingOn=logging_on)
        self._instantiated = True

    def asks_to_end(self, exc: FMICallException, function: str | None) -> bool:
        """Whether the failed call ``function`` was a discarded fmi2DoStep by which the FMU asks to
        end the simulation (FMI 2.0, 4.2.3: fmi2GetBooleanStatus(fmi2Terminated) is then true);
        an FMU that does not tell does not ask."""
        if exc.status != fmi2Discard or function != "fmi2DoStep":
            return False
        try:
            return bool(self.fmu.getBooleanStatus(fmi2Terminated))
        except Exception:
            return False

    def close(self) -> None:
        """Terminate (when FMI allows it) and free the instance, unload the library."""
        fmu, self.fmu = self.fmu, None
        if fmu is None:
            return
        if self.failed_status == fmi2Fatal:
            # FMI 2.0, 2.1.3: after fmi2Fatal "it is not possible to call any other function for
            # any of the FMU instances". (pythonfmu 0.7.0 would also release its Python objects a
            # second time in fmi2FreeInstance and corrupt the interpreter.) Keep it loaded.
            logger.warning("instance '%s' returned fmi2Fatal: FMI 2.0 allows no further call, so it is "
                           "neither terminated nor freed", self.name)
            _ABANDONED.append((fmu, self._callbacks))
            self.log.close()
            self._instantiated = self.initialized = False
            return
        try:
            if self.initialized and (self.failed_status is None or self.failed_status <= fmi2Discard):
                fmu.terminate()
        except Exception as exc:
            logger.warning("instance '%s': fmi2Terminate failed: %s", self.name, exc)
        try:
            if self._instantiated:
                fmu.freeInstance()  # fmi2FreeInstance, then unloads the shared library
            else:
                fmu.freeLibrary()
        except Exception as exc:
            logger.warning("instance '%s': freeing failed: %s", self.name, exc)
        finally:
            self._instantiated = self.initialized = False
            self.log.close()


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
