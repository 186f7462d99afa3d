"""The three models' C together without Python (tests/fmus/c/models_check.c): compiled as C99 with
every warning an error, the closed loop the same bits as Python's, an FMU state a copy of the
memory, the failures explained into buffers of any size, and nothing valgrind objects to."""
from __future__ import annotations

import shutil
import struct
import subprocess
from pathlib import Path

import pytest

from controller.sampled import ControllerState, SampledController
from controller.sliding_mode import ControllerParameters
from controller.trajectory import Trajectory, TrajectoryParameters
from external import require_or_skip
from fmus.packaging.native import companion_units
from plant.layout import parameter_values
from plant.model import DualArmModel
from plant.parameters import PlantParameters

ROOT = Path(__file__).resolve().parents[2]
HOST = Path(__file__).resolve().parent / "c" / "models_check.c"
STRICT = ("-std=c99", "-Wall", "-Wextra", "-pedantic", "-Werror", "-O2", "-ffp-contract=off", "-g")
SOURCES = ["plant/native.c", "controller/native.c", "controller/trajectory_native.c"]
STEPS = 300
PARAMS = (PlantParameters(load_mass_change_time=0.2), ControllerParameters(), TrajectoryParameters(t_grasp=0.1))


def _tool(name: str) -> str:
    path = shutil.which(name)
    if path is None:
        require_or_skip(f"{name} is not installed (scripts/system-deps.sh installs it)")
    return path


@pytest.fixture(scope="module")
def host(tmp_path_factory) -> Path:
    units = sorted({str(unit) for source in SOURCES for unit in companion_units(ROOT / source)})
    out = tmp_path_factory.mktemp("models_check") / "models_check"
    command = [_tool("gcc"), *STRICT, "-o", str(out), str(HOST), *units, "-lm"]
    result = subprocess.run(command, capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    return out


def _input() -> str:
    return "".join(" ".join(struct.pack(">d", v).hex() for v in parameter_values(p)) + "\n" for p in PARAMS)


def _bits(values) -> str:
    return " ".join(struct.pack(">d", v).hex() for v in values)


def _python_loop() -> list[str]:
    plant_params, controller_params, trajectory_params = PARAMS
    plant, controller = DualArmModel(plant_params), SampledController(controller_params)
    trajectory = Trajectory(trajectory_params)
    state, cstate, h = plant.initial_state(), ControllerState(), 1e-3
    for k in range(STEPS):
        t = k * h
        r = trajectory.evaluate_flat(t)
        flat, _ = controller.output_flat(t, cstate, r[0:4], r[4:8], state.x[0:4], state.x[4:8])
        cstate = controller.advance_flat(t, cstate, flat, h)
        if k == STEPS // 2:
            saved = state
        state = plant.step(t, state, flat[0:4], r[14], h)
    out = plant.output_vector(STEPS * h, state)
    return [f"plant {_bits(state.pack())}", f"controller {_bits(cstate.pack())}", f"outputs {_bits(out)}",
            f"restored {_bits(plant.output_vector((STEPS // 2) * h, saved))}"]


def test_the_closed_loop_in_c_is_pythons_and_the_failures_are_explained(host):
    result = subprocess.run([str(host), str(STEPS)], input=_input(), capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    lines = result.stdout.splitlines()
    assert lines[:4] == _python_loop()
    assert lines[4:] == [
        "3 ValueError: step size must be positive and finite, got -1.0 at t=0.0",
        "3 ValueError: noise interval index must be non-negative, got -1000 (time before 0?)",
        "3 ValueError: e[0] must be finite, got nan",
        "3 ValueError: t must be finite and >= 0, got -1.0",
    ]


def test_valgrind_finds_nothing(host):
    valgrind = _tool("valgrind")
    result = subprocess.run([valgrind, "--error-exitcode=9", "--leak-check=full", "--errors-for-leak-kinds=all",
                             "--quiet", str(host), "40"], input=_input(), capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stderr
    assert result.stderr == ""
