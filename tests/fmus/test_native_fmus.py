"""FMUs with their compiled twins (the default build) against the pure-Python build.

Where the build finds no C compiler the FMUs carry no ``lib*.so`` and run in Python; both builds
must give the same co-simulation bit for bit, and both must be real (the native build carries its
libraries, the pure build none). The compiled models are stepped by their FMUs' entry points
without entering Python (``AdapterSlave.offer_native``): the Python calls of
the FMUs' code are counted with ``sys.setprofile``, which sees the calls pythonfmu makes into
Python on this thread.
"""
from __future__ import annotations

import contextlib
import math
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi3 import FMU3Slave

from fmi_harness import Instance
from external import skip_without_compiler
from fmus.packaging import build_all
from fmus.packaging.native import compiler, native_supported
from orchestration.dualarm.closed_loop import closed_loop
from orchestration.dualarm.settings import parse_settings
from orchestration.master import simulate

NATIVE = {"DualArmPlant": {"resources/plant/libnative.so"},
          "MimoFsmcController": {"resources/controller/libnative.so"},
          "LoadTrajectory": {"resources/controller/libtrajectory_native.so"}}


@pytest.fixture(scope="module")
def pure_fmu_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("pure_fmus")
    build_all(out, native=False)
    return out


def _libraries(fmu) -> set[str]:
    with zipfile.ZipFile(fmu) as archive:
        return {n for n in archive.namelist() if n.startswith("resources/") and n.endswith(".so")}


def test_the_native_build_carries_its_libraries_and_the_pure_build_none(fmu_dir, pure_fmu_dir):
    if not native_supported() or compiler() is None:
        skip_without_compiler("no C compiler here: every build is pure Python")
    for name, libraries in NATIVE.items():
        assert _libraries(fmu_dir / f"{name}.fmu") == libraries, name
        assert _libraries(pure_fmu_dir / f"{name}.fmu") == set(), name


@pytest.mark.parametrize("controller", ["fsmc", "smc"])
def test_native_and_pure_python_fmus_give_the_same_run_bit_for_bit(fmu_dir, pure_fmu_dir, controller):
    settings = parse_settings(["plant.load_mass_change_time=0.8"])   # the load change inside the run
    runs = [simulate(closed_loop(d, controller, settings), 1.2, step=1e-3, progress=False)
            for d in (fmu_dir, pure_fmu_dir)]
    assert runs[0].dtype.names == runs[1].dtype.names and runs[0].size == 1201
    for name in runs[0].dtype.names:
        assert np.array_equal(runs[0][name], runs[1][name]), name


# ----------------------------------------------------------------------------- steps without Python

_TESTS = str(Path(__file__).resolve().parents[1])
_FMU_CODE = ("/fmus/", "/controller/", "/plant/", "/resources/")


@contextlib.contextmanager
def python_calls():
    """The names of the functions of the FMUs' code (the project's packages or an FMU's
    resources) called in the block."""
    calls: list[str] = []

    def profile(frame, event, arg):
        name = frame.f_code.co_filename
        if event == "call" and any(part in name for part in _FMU_CODE) and not name.startswith(_TESTS):
            calls.append(frame.f_code.co_qualname)

    sys.setprofile(profile)
    try:
        yield calls
    finally:
        sys.setprofile(None)


def _controller_inputs(n: int) -> list[float]:
    """theta_ref, omega_ref, theta, omega of the controller at step n: small smooth errors."""
    t = 1e-3 * n
    ref = [0.4 * math.sin(t + i) for i in range(4)] + [0.4 * math.cos(t + i) for i in range(4)]
    return ref + [ref[i] - 0.003 * math.sin(7 * t + i) for i in range(4)] + \
        [ref[4 + i] - 0.05 * math.cos(5 * t + i) for i in range(4)]


#: What each FMU is driven with at step n (Real inputs, Boolean inputs), and parameters that put
#: a phase change inside the runs below: the plant grips the load at step 20 and lets it go at 65.
DRIVES = {
    "LoadTrajectory": (lambda n: ({}, {}), {"t_grasp": 0.03}),
    "MimoFsmcController": (lambda n: (dict(zip(
        [f"{v}[{i}]" for v in ("theta_ref", "omega_ref", "theta", "omega") for i in range(1, 5)],
        _controller_inputs(n))), {}), {}),
    "DualArmPlant": (lambda n: ({f"u[{i}]": 2.0 * math.sin(0.1 * n + i) for i in range(1, 5)},
                                {"grip": 20 <= n < 65}),
                     {"load_mass_change_time": 0.05, "load_mass_initial": 0.5, "load_mass_final": 1.0,
                      "noise_period": 7e-4}),
}


def _drive(fmu: Instance, name: str, steps, first: int = 0) -> list[list]:
    """Set the inputs of step n, read every output, step; the rows read."""
    inputs = DRIVES[name][0]
    rows = []
    for n, h in enumerate(steps, first):
        reals, booleans = inputs(n)
        if reals:
            fmu.fmu.setReal([fmu.vr(k) for k in reals], list(reals.values()))
        if booleans:
            fmu.fmu.setBoolean([fmu.vr(k) for k in booleans], list(booleans.values()))
        rows.append(fmu.outputs())
        fmu.step(h)
    return rows


@pytest.fixture
def native_build():
    if not native_supported() or compiler() is None:
        skip_without_compiler("no C compiler here: every build is pure Python")


@pytest.mark.parametrize("name", list(DRIVES))
def test_compiled_models_are_stepped_and_read_without_python(fmu_dir, native_build, name):
    fmu = Instance(fmu_dir / f"{name}.fmu").start(DRIVES[name][1])
    _drive(fmu, name, [1e-3] * 3)
    with python_calls() as calls:
        _drive(fmu, name, [1e-3] * 60 + [5e-4] * 10, first=3)
    assert calls == []
    assert fmu.log_text(at_least=1) == ""
    fmu.close()


@pytest.mark.parametrize("name", list(DRIVES))
def test_the_count_sees_python_where_it_runs(pure_fmu_dir, name):
    """A pure build has no C: its doSteps enter Python."""
    fmu = Instance(pure_fmu_dir / f"{name}.fmu").start()
    with python_calls() as calls:
        fmu.step(1e-3)
    assert "AdapterSlave.do_step" in calls
    fmu.close()


@pytest.mark.parametrize("name", list(DRIVES))
def test_steps_in_c_and_in_python_give_the_same_outputs_bit_for_bit(fmu_dir, pure_fmu_dir, name):
    """Step sizes that change, points a host accumulates (within the FMU's tolerance of its
    time, not equal to it), phase changes, a state restored, a tunable parameter changed: the FMU
    that steps in C reads as the one that steps in Python."""
    steps = [1e-3, 1e-3, 5e-4, 2.5e-3, 2.5e-3, 1e-3, 5e-4, 5e-4, 1e-3, 3e-3] * 9
    runs = []
    for folder in (fmu_dir, pure_fmu_dir):
        fmu = Instance(folder / f"{name}.fmu").start(DRIVES[name][1])
        rows = _drive(fmu, name, steps[:30])
        saved, time = fmu.fmu.getFMUstate(), fmu.time
        rows += _drive(fmu, name, steps[30:50], first=30)
        fmu.fmu.setFMUstate(saved)
        fmu.time = time
        rows += _drive(fmu, name, steps[30:50], first=30)
        if name == "MimoFsmcController":
            fmu.set("T_filter", 0.02)
        rows += _drive(fmu, name, steps[50:], first=50)
        fmu.fmu.freeFMUstate(saved)
        assert fmu.log_text(at_least=1) == ""
        fmu.close()
        runs.append(rows)
    assert runs[0] == runs[1]
    assert runs[0][30:50] == runs[0][50:70] and len({tuple(row) for row in runs[0]}) > 80   # it moved


def test_the_plant_outputs_after_a_step_are_those_at_the_fmus_time(fmu_dir, pure_fmu_dir, native_build):
    """The FMU's time after step k + 1 is (k + 1) h, which is not always k h + h: the outputs
    (here the load mass, with the change at that very time) are taken at the FMU's time, as in
    Python, not at the end of the integration."""
    h, k = 1e-3, 1000
    assert k * h + h < (k + 1) * h   # 1.001 < 1.0010000000000001
    rows = []
    for folder in (fmu_dir, pure_fmu_dir):
        fmu = Instance(folder / "DualArmPlant.fmu").start({"load_mass_change_time": (k + 1) * h, "noise_std": 0.0})
        fmu.set("grip", True)
        for n in range(k + 1):
            fmu.fmu.doStep(n * h, h)
        rows.append((fmu.get("load_mass"), fmu.outputs()))
        fmu.close()
    assert rows[0] == rows[1] and rows[0][0] == 2.0   # load_mass_final


def test_a_plant_step_over_many_noise_rows_is_taken_in_c(fmu_dir, pure_fmu_dir, native_build):
    """1000 noise rows a step (rows 4096 and 8192 among them, where the Python memo starts a new
    chunk): the C computes every row itself, the same as Python's, and never leaves a step to it."""
    runs, python_steps = [], []
    for folder in (fmu_dir, pure_fmu_dir):
        fmu = Instance(folder / "DualArmPlant.fmu").start({"noise_period": 1e-6})
        with python_calls() as calls:
            runs.append(_drive(fmu, "DualArmPlant", [1e-3] * 10))
        python_steps.append(calls.count("AdapterSlave.do_step"))
        assert fmu.log_text(at_least=1) == ""
        fmu.close()
    assert runs[0] == runs[1]
    assert python_steps == [0, 10]


def test_an_fmi3_controller_is_stepped_and_read_without_python(fmi3_fmus, native_build):
    fmu_file = fmi3_fmus["MimoFsmcController"]
    description = read_model_description(str(fmu_file))
    refs = {v.name: v.valueReference for v in description.modelVariables}
    fmu = FMU3Slave(guid=description.guid, unzipDirectory=extract(str(fmu_file)),
                    modelIdentifier=description.coSimulation.modelIdentifier, instanceName="c")
    fmu.instantiate()
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    inputs = [refs[f"{v}[{i}]"] for v in ("theta_ref", "omega_ref", "theta", "omega") for i in range(1, 5)]
    u = [refs[f"u[{i}]"] for i in range(1, 5)]
    with python_calls() as calls:
        for n in range(50):
            fmu.setFloat64(inputs, _controller_inputs(n))
            fmu.getFloat64(u)
            fmu.doStep(currentCommunicationPoint=n * 1e-3, communicationStepSize=1e-3)
    assert calls == []
    assert fmu.getFloat64([refs["u_eq[1]"]])[0] != 0.0   # the filter moved
    fmu.terminate()
    fmu.freeInstance()
