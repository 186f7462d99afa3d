"""One instance of a project FMU of either FMI version through fmpy, for the fault cases.

:class:`Slave` drives an FMI 2.0 FMU (``NAME.fmu``, fmpy's FMU2Slave) or an FMI 3.0 one
(``NAME-fmi3.fmu``, FMU3Slave) with the same methods and keeps every log message, so one case
runs against both versions. :func:`named` turns an expected message written with FMI 2.0's call
names into the version's (``setReal`` -> ``setFloat64``...): the FMUs say the same, in the
version's words.
"""
from __future__ import annotations

import ctypes
import re
from ctypes import byref
from pathlib import Path

from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (FMU2Slave, calloc, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, free)
from fmpy.fmi3 import FMU3Slave, fmi3LogMessageCallback
from fmpy.logging import addLoggerProxy

from fmus.packaging.builder import fmu_file_name

OK, WARNING, DISCARD, ERROR, FATAL = range(5)
PLANT, CONTROLLER, TRAJECTORY = "DualArmPlant", "MimoFsmcController", "LoadTrajectory"
#: FMI 2.0's name of a call or type in a message -> FMI 3.0's.
FMI3_NAMES = {"setReal": "setFloat64", "getReal": "getFloat64", "setInteger": "setInt32",
              "getInteger": "getInt32", "getFMUstate": "getFMUState", "setFMUstate": "setFMUState",
              "fmi2": "fmi3", "FMI 2.0": "FMI 3.0"}


def named(text: str, fmi: int) -> str:
    """``text`` (FMI 2.0's call names) in the words of FMI ``fmi``."""
    if fmi == 2:
        return text
    return re.sub("|".join(map(re.escape, FMI3_NAMES)), lambda m: FMI3_NAMES[m.group(0)], text)


def fmu_file(fmu_dir: Path, name: str, fmi: int) -> Path:
    return Path(fmu_dir) / fmu_file_name(name, fmi)


def status_of(call, *args) -> int:
    """The status of an fmpy call (fmpy raises for anything worse than a warning)."""
    try:
        call(*args)
    except FMICallException as e:
        return e.status
    return OK


class Slave:
    """One instance of ``fmu`` (FMI version ``fmi``), every log message kept."""

    def __init__(self, fmu: Path, fmi: int, unzip_dir: str | None = None, name: str = "instance"):
        self.version = fmi
        self.description = read_model_description(str(fmu))
        self.variables = {v.name: v for v in self.description.modelVariables}
        self.messages: list[tuple[int, str]] = []
        options = dict(guid=self.description.guid, unzipDirectory=unzip_dir or extract(str(fmu)),
                       modelIdentifier=self.description.coSimulation.modelIdentifier, instanceName=name)
        if fmi == 2:
            self._callbacks = fmi2CallbackFunctions()
            self._callbacks.logger = fmi2CallbackLoggerTYPE(self._log2)
            self._callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
            self._callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
            addLoggerProxy(byref(self._callbacks))
            self.fmu = FMU2Slave(**options)
            self.fmu.instantiate(loggingOn=True, callbacks=self._callbacks)
        else:
            self._callbacks = fmi3LogMessageCallback(self._log3)
            self.fmu = FMU3Slave(**options)
            self.fmu.instantiate(loggingOn=True, logMessage=self._callbacks)
        self.time = 0.0

    def _log2(self, environment, instance, status, category, message):
        self.messages.append((status, message.decode()))

    def _log3(self, environment, status, category, message):
        self.messages.append((status, message.decode()))

    def log_text(self, at_least: int = ERROR) -> str:
        return "\n".join(text for status, text in self.messages if status >= at_least)

    # ------------------------------------------------------------------ life cycle

    def enter_initialization(self, start_time: float = 0.0) -> None:
        if self.version == 2:
            self.fmu.setupExperiment(startTime=start_time)
            self.fmu.enterInitializationMode()
        else:
            self.fmu.enterInitializationMode(startTime=start_time)
        self.time = start_time

    def start(self, parameters: dict | None = None, start_time: float = 0.0) -> "Slave":
        self.enter_initialization(start_time)
        for name, value in (parameters or {}).items():
            self.set(name, value)
        self.fmu.exitInitializationMode()
        return self

    def close(self) -> None:
        self.fmu.terminate()
        self.fmu.freeInstance()

    # ------------------------------------------------------------------ values

    def _call(self, kind: str, name: str):
        variable = self.variables[name]
        return getattr(self.fmu, kind + variable.type), variable.valueReference

    def set(self, name: str, value) -> None:
        setter, vr = self._call("set", name)
        setter([vr], [value])

    def get(self, name: str):
        getter, vr = self._call("get", name)
        value = getter([vr])[0]
        return bool(value) if self.variables[name].type == "Boolean" else value

    def outputs(self) -> list:
        """Every output (floats as exact hex strings, for bitwise comparison)."""
        values = [self.get(v.name) for v in self.description.modelVariables if v.causality == "output"]
        return [value.hex() if isinstance(value, float) else value for value in values]

    # ------------------------------------------------------------------ steps and states

    def do_step(self, t: float, h: float) -> None:
        self.fmu.doStep(t, h)

    def step(self, h: float) -> None:
        self.fmu.doStep(self.time, h)
        self.time += h

    def raw_step(self, t: float, h: float) -> tuple[int, list[bool], float]:
        """FMI 3.0's fmi3DoStep without fmpy's check: (status, the three flags, lastSuccessfulTime)."""
        flags, last = [ctypes.c_bool(True) for _ in range(3)], ctypes.c_double(-7.0)
        status = self.fmu.dll.fmi3DoStep(self.fmu.component, t, h, True, *map(byref, flags), byref(last))
        return status, [f.value for f in flags], last.value

    def get_state(self):
        return self.fmu.getFMUstate() if self.version == 2 else self.fmu.getFMUState()

    def set_state(self, state) -> None:
        if self.version == 2:
            self.fmu.setFMUstate(state)
        else:
            self.fmu.setFMUState(state)

    def free_state(self, state) -> None:
        if self.version == 2:
            self.fmu.freeFMUstate(state)
        else:
            self.fmu.freeFMUState(state)
