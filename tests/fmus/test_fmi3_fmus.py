"""The project's FMUs built as FMI 3.0 co-simulation FMUs (``build_all(..., fmi=3)``).

The same adapters and tables as the FMI 2.0 FMUs, so the FMI 2.0 FMUs are the oracle: the same
variable names, value references, units and dependencies in both descriptions; the same numbers
from ``fmpy.simulate_fmu``, bit for bit; the same statuses and messages for bad input (with
FMI 3.0's call names); the start time of fmi3EnterInitializationMode reaches the FMU; the
FMU state restores bit for bit. The closed loop of FMI 3.0 and of mixed FMUs through the master
is in tests/orchestration/dualarm/test_fmu_kinds.py.
"""
from __future__ import annotations

import ctypes
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi1 import FMICallException
from fmpy.fmi3 import FMU3Slave, fmi3Error, fmi3LogMessageCallback, fmi3OK
from fmpy.validation import validate_fmu

from fmus.packaging import FMUS

JOINTS = (1, 2, 3, 4)


@pytest.fixture(scope="session")
def fmi2_fmus(fmu_dir) -> dict[str, Path]:
    return {name: fmu_dir / f"{name}.fmu" for name in FMUS}


class Instance3:
    """One FMI 3.0 instance through fmpy's FMU3Slave, every log message kept."""

    def __init__(self, fmu: Path, name: str = "instance"):
        self.description = read_model_description(str(fmu))
        self.variables = {v.name: v for v in self.description.modelVariables}
        self.messages: list[tuple[int, str]] = []
        self._callback = fmi3LogMessageCallback(self._log)
        self.fmu = FMU3Slave(guid=self.description.guid, unzipDirectory=extract(str(fmu)),
                             modelIdentifier=self.description.coSimulation.modelIdentifier,
                             instanceName=name)
        self.fmu.instantiate(loggingOn=True, logMessage=self._callback)
        self.time = 0.0

    def _log(self, environment, status, category, message):
        self.messages.append((status, message.decode()))

    def start(self, start_time: float = 0.0, **parameters) -> "Instance3":
        self.fmu.enterInitializationMode(startTime=start_time)
        for name, value in parameters.items():
            self.set(name, value)
        self.fmu.exitInitializationMode()
        self.time = start_time
        return self

    def _typed(self, name: str, kind: str):
        variable = self.variables[name]
        return getattr(self.fmu, f"{kind}{variable.type}"), variable.valueReference

    def set(self, name: str, value) -> None:
        setter, vr = self._typed(name, "set")
        setter([vr], [value])

    def get(self, name: str):
        getter, vr = self._typed(name, "get")
        return getter([vr])[0]

    def step(self, h: float) -> None:
        self.fmu.doStep(currentCommunicationPoint=self.time, communicationStepSize=h)
        self.time += h

    def errors(self) -> str:
        return "\n".join(text for status, text in self.messages if status >= fmi3Error)

    def close(self) -> None:
        self.fmu.terminate()
        self.fmu.freeInstance()


def _contract(fmu: Path) -> dict:
    """name -> (value reference, causality, variability, type, unit, start) of every variable but
    FMI 3.0's independent time, and output name -> the names it depends on."""
    md = read_model_description(str(fmu))
    kinds = {"Real": "Float64", "Integer": "Int32"}
    variables = {v.name: (v.valueReference, v.causality, v.variability, kinds.get(v.type, v.type),
                          v.unit, v.start) for v in md.modelVariables if v.causality != "independent"}
    dependencies = {u.variable.name: sorted(d.name for d in u.dependencies) for u in md.outputs}
    return {"variables": variables, "dependencies": dependencies}


@pytest.mark.parametrize("name", FMUS)
def test_an_fmi3_fmu_validates_and_has_the_fmi2_contract(fmi3_fmus, fmi2_fmus, name):
    assert validate_fmu(str(fmi3_fmus[name])) == []
    md = read_model_description(str(fmi3_fmus[name]))
    assert md.fmiVersion == "3.0" and md.coSimulation.canGetAndSetFMUstate
    assert [v.name for v in md.modelVariables if v.causality == "independent"] == ["time"]
    assert _contract(fmi3_fmus[name]) == _contract(fmi2_fmus[name])


@pytest.mark.parametrize("name", FMUS)
def test_an_fmi3_fmu_carries_the_fmi2_modules_and_its_entry(fmi3_fmus, fmi2_fmus, name):
    def modules(fmu):  # the embedded packages' modules, and the top-level modules by prefix
        with zipfile.ZipFile(fmu) as archive:
            names = [n for n in archive.namelist() if n.endswith(".py")]
        return ({n for n in names if n.count("/") > 1},
                sorted(n.split("/")[1].split(name)[0] for n in names if n.count("/") == 1))

    packages3, top3 = modules(fmi3_fmus[name])
    packages2, top2 = modules(fmi2_fmus[name])
    assert packages3 == packages2 and top2 == ["_fmu_"] and top3 == ["_fmu3_", "_fmu_"]
    with zipfile.ZipFile(fmi3_fmus[name]) as archive:
        assert sorted(n for n in archive.namelist() if n.startswith("binaries/")) == [
            f"binaries/x86_64-linux/{name}.so", "binaries/x86_64-linux/libpythonfmu-export.so"]


def _same_columns(a: np.ndarray, b: np.ndarray) -> None:
    assert a.dtype.names == b.dtype.names
    for column in a.dtype.names:
        np.testing.assert_array_equal(a[column], b[column], err_msg=column)


def test_the_fmi3_trajectory_and_plant_alone_equal_their_fmi2_twins_bit_for_bit(fmi3_fmus, fmi2_fmus):
    for name in ("LoadTrajectory", "DualArmPlant"):
        _same_columns(simulate_fmu(str(fmi3_fmus[name])), simulate_fmu(str(fmi2_fmus[name])))


def test_the_fmi3_controller_with_inputs_equals_its_fmi2_twin_bit_for_bit(fmi3_fmus, fmi2_fmus):
    grid = np.linspace(0.0, 2.0, 101)
    columns = [("time", grid)] + [(f"{base}[{i}]", 0.1 * i + 0.3 * np.sin(grid * i + k))
                                  for k, base in enumerate(("theta_ref", "omega_ref", "theta", "omega"))
                                  for i in JOINTS]
    signals = np.rec.fromarrays([values for _, values in columns], names=[n for n, _ in columns])
    outputs = [f"{base}[{i}]" for base in ("u", "sigma", "lambda", "Gamma", "V") for i in JOINTS]
    runs = [simulate_fmu(str(fmus["MimoFsmcController"]), stop_time=2.0, input=signals, output=outputs)
            for fmus in (fmi3_fmus, fmi2_fmus)]
    _same_columns(*runs)
    assert np.ptp(runs[0]["u[1]"]) > 1.0


def test_the_start_time_of_fmi3_initialization_reaches_the_fmu(fmi3_fmus):
    fmu = Instance3(fmi3_fmus["LoadTrajectory"]).start(start_time=2.5)
    assert fmu.get("time") == 2.5
    fmu.step(0.5)
    assert fmu.get("time") == 3.0 and fmu.get("grip")
    fmu.close()


def test_the_fmi3_plant_state_restores_bit_for_bit(fmi3_fmus):
    fmu = Instance3(fmi3_fmus["DualArmPlant"]).start()
    for _ in range(3):
        fmu.step(1e-3)
    state = fmu.fmu.getFMUState()
    first = []
    for _ in range(5):
        fmu.step(1e-3)
        first.append(fmu.get("theta[1]"))
    fmu.fmu.setFMUState(state)
    fmu.time = 3e-3
    again = []
    for _ in range(5):
        fmu.step(1e-3)
        again.append(fmu.get("theta[1]"))
    fmu.fmu.freeFMUState(state)
    assert again == first
    fmu.close()


def test_bad_input_gets_fmi3_error_and_the_message_naming_it(fmi3_fmus):
    fmu = Instance3(fmi3_fmus["DualArmPlant"]).start()
    fmu.step(1e-3)
    with pytest.raises(FMICallException) as failed:
        fmu.set("u[2]", float("nan"))
    assert failed.value.status == fmi3Error
    assert "setFloat64 at t=0.001: input u[2] = nan rejected: not a finite number" in fmu.errors()
    with pytest.raises(FMICallException) as failed:
        fmu.step(1e-3)                # the error state: no garbage step either
    assert failed.value.status == fmi3Error and "in the error state" in fmu.errors()
    fmu.fmu.terminate()
    with pytest.raises(FMICallException):
        fmu.set("u[1]", 1.0)
    assert "after fmi3Terminate: FMI 3.0 allows no set in the Terminated state" in fmu.errors()
    fmu.fmu.freeInstance()


def test_an_fmi3_step_sets_its_flags_false(fmi3_fmus):
    fmu = Instance3(fmi3_fmus["DualArmPlant"]).start()
    flags = [ctypes.c_bool(True) for _ in range(3)]
    last = ctypes.c_double()
    status = fmu.fmu.fmi3DoStep(fmu.fmu.component, 0.0, 1e-3, False, *map(ctypes.byref, flags), ctypes.byref(last))
    assert status == fmi3OK and [f.value for f in flags] == [False, False, False] and last.value == 1e-3
    fmu.close()
