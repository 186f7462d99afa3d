"""The project's three FMUs (DualArmPlant, MimoFsmcController, LoadTrajectory) through real FMI calls.

Built once per session by ``fmus.packaging.build_all`` (fixture ``project_fmus``, conftest.py) and
driven by fmpy, they are checked against the contract (the variables of docs/fmus.md) and the
plain libraries:

- the modelDescription.xml: ``fmpy validate`` finds nothing; the variables, units, causality,
  variability, ModelStructure (true dependencies, measured too), DefaultExperiment and flags;
- each FMU alone in ``fmpy.simulate_fmu`` equals its library (``Trajectory``, ``DualArmModel``,
  ``SampledController``) driven with the same communication points and inputs, to 1e-12;
- variable communication step sizes, the FMU state (get, step, set, step: bit for bit), several
  instances and all three FMUs in one process (a closed loop, bit for bit against the
  libraries' closed loop), an FMU in a fresh environment without this project;
- bad input at the FMI boundary: the status, and the log text through fmpy's logger callback.
"""
from __future__ import annotations

import json
import math
import re
import subprocess
import sys
import textwrap
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import simulate_fmu
from fmpy.fmi1 import FMICallException
from fmpy.validation import validate_fmu

from controller.sampled import ControllerState, SampledController
from controller.sliding_mode import ControllerParameters
from controller.trajectory import Trajectory, TrajectoryParameters
from fmi_harness import DISCARD, ERROR, OK, Instance, model_description, run_in_fresh_venv, status_of, variables_by_name
from fmus.packaging import docs
from plant.model import DualArmModel
from plant.parameters import PlantParameters

PLANT, CONTROLLER, TRAJECTORY = "DualArmPlant", "MimoFsmcController", "LoadTrajectory"
NAMES = (PLANT, CONTROLLER, TRAJECTORY)
JOINTS = (1, 2, 3, 4)
CONTROLLER_INPUTS = ("theta_ref", "omega_ref", "theta", "omega")
TIGHT = dict(rtol=1e-12, atol=1e-12)

# ----------------------------------------------------------------------------- helpers


def _names_by_index(root: ET.Element) -> dict[str, str]:
    """ModelStructure index (1-based, as text) -> variable name."""
    return {str(i + 1): v.get("name") for i, v in enumerate(root.iter("ScalarVariable"))}


def _type_of(v: ET.Element) -> ET.Element:
    return next(child for child in v if child.tag in ("Real", "Integer", "Boolean", "String", "Enumeration"))


def _unknowns(root: ET.Element, section: str) -> dict[str, set[str]]:
    """ModelStructure/<section>: output name -> names of the variables it depends on."""
    names = _names_by_index(root)
    return {names[u.get("index")]: {names[d] for d in u.get("dependencies").split()}
            for u in root.find(f"ModelStructure/{section}")}


def _arm(i: int) -> tuple[int, int]:
    return (1, 2) if i <= 2 else (3, 4)


def fmu_clock(t0: float, steps) -> list[float]:
    """The FMU's time after each of ``steps``, as the adapter keeps it (fmus/runtime/clock.py):
    ``t = t_base + k * h`` while the step size h stays the same, a new h starts a new base.

    The libraries are driven on this clock, so that a comparison can be bit for bit.
    """
    t, base, previous, k = t0, t0, 0.0, 0
    times = [t0]
    for h in steps:
        if h == previous:
            k += 1
        else:
            base, k = t, 1
        t, previous = base + k * h, h
        times.append(t)
    return times


def _steps(times) -> list[float]:
    """The step sizes between consecutive communication points, as the master computes them."""
    return [float(b) - float(a) for a, b in zip(times[:-1], times[1:])]


def _library_plant(params: PlantParameters, steps, inputs, t0: float = 0.0) -> list[dict]:
    """The plant model on the FMU's clock; ``inputs[n] = (u, grip)`` held over ``steps[n]``."""
    clock = fmu_clock(t0, steps)
    model = DualArmModel(params)
    state = model.initial_state()
    rows = [model.outputs(t0, state).named()]
    for n, ((u, grip), h) in enumerate(zip(inputs, steps)):
        state = model.step(clock[n], state, list(u), bool(grip), h)
        rows.append(model.outputs(clock[n + 1], state).named())
    return rows


def _assert_rows_close(result, expected: list[dict], **tolerance) -> None:
    """``result`` (fmpy's structured array) equals the library's rows, column by column."""
    assert len(result) == len(expected)
    for name in expected[0]:
        got = np.asarray(result[name], dtype=float)
        want = np.array([row[name] for row in expected], dtype=float)
        np.testing.assert_allclose(got, want, err_msg=name, **tolerance)


def _structured(columns: dict[str, np.ndarray]) -> np.ndarray:
    dtype = [(name, np.bool_ if values.dtype == np.bool_ else np.float64) for name, values in columns.items()]
    return np.array(list(zip(*columns.values())), dtype=dtype)


# ----------------------------------------------------------------------------- the contract

# The public contract of the FMUs, written out independently of their tables: name -> (causality, type,
# unit or None where the contract names none).
# "x[4]" stands for x[1] .. x[4].
CONTRACT = {
    PLANT: {
        "u[4]": ("input", "Real", "N.m"), "grip": ("input", "Boolean", None),
        "m[4]": ("parameter", "Real", "kg"), "I[4]": ("parameter", "Real", "kg.m2"),
        "L[4]": ("parameter", "Real", "m"), "k[4]": ("parameter", "Real", "m"),
        "b[4]": ("parameter", "Real", "N.m.s/rad"), "mu": ("parameter", "Real", None),
        "d1": ("parameter", "Real", "m"), "d2": ("parameter", "Real", "m"),
        "g": ("parameter", "Real", "m/s2"), "load_mass_initial": ("parameter", "Real", "kg"),
        "load_mass_final": ("parameter", "Real", "kg"), "load_mass_change_time": ("parameter", "Real", "s"),
        "noise_std": ("parameter", "Real", "N.m"), "noise_period": ("parameter", "Real", "s"),
        "noise_seed": ("parameter", "Integer", None), "theta_start[4]": ("parameter", "Real", "rad"),
        "omega_start[4]": ("parameter", "Real", "rad/s"),
        "theta[4]": ("output", "Real", "rad"), "omega[4]": ("output", "Real", "rad/s"),
        "F[4]": ("output", "Real", "N"), "load_mass": ("output", "Real", "kg"),
        "Td[4]": ("output", "Real", "N.m"),
        **{f"{p}_{a}": ("output", "Real", "m") for p in ("tip1", "tip2", "load") for a in "xy"},
        "grasp_error": ("output", "Real", "m"),
    },
    CONTROLLER: {
        "theta_ref[4]": ("input", "Real", "rad"), "omega_ref[4]": ("input", "Real", "rad/s"),
        "theta[4]": ("input", "Real", "rad"), "omega[4]": ("input", "Real", "rad/s"),
        "fuzzy": ("parameter", "Boolean", None), "lambda_smc": ("parameter", "Real", "1/s"),
        "Gamma_smc": ("parameter", "Real", "1/s"), "T_filter": ("parameter", "Real", "s"),
        "SF_e": ("parameter", "Real", None), "SF_de": ("parameter", "Real", None),
        "lambda_centers[5]": ("parameter", "Real", None), "Gamma_centers[5]": ("parameter", "Real", None),
        "m_nom[4]": ("parameter", "Real", "kg"), "I_nom[4]": ("parameter", "Real", "kg.m2"),
        "L_nom[4]": ("parameter", "Real", "m"), "k_nom[4]": ("parameter", "Real", "m"),
        "u[4]": ("output", "Real", "N.m"), "u_eq[4]": ("output", "Real", "N.m"),
        "sigma[4]": ("output", "Real", None), "lambda[4]": ("output", "Real", None),
        "Gamma[4]": ("output", "Real", None), "e[4]": ("output", "Real", "rad"),
        "V[2]": ("output", "Real", None), "Vdot[2]": ("output", "Real", None),
    },
    TRAJECTORY: {
        **{f"{p}_{w}_{a}": ("parameter", "Real", "m") for p in ("tip1", "tip2")
           for w in ("start", "final") for a in "xy"},
        "circle_x": ("parameter", "Real", "m"), "circle_y": ("parameter", "Real", "m"),
        "circle_r": ("parameter", "Real", "m"), "psi_start": ("parameter", "Real", "rad"),
        "psi_final": ("parameter", "Real", "rad"), "t_grasp": ("parameter", "Real", "s"),
        "d1": ("parameter", "Real", "m"), "d2": ("parameter", "Real", "m"),
        "L[4]": ("parameter", "Real", "m"),
        "theta_ref[4]": ("output", "Real", "rad"), "omega_ref[4]": ("output", "Real", "rad/s"),
        **{f"{p}_{a}_ref": ("output", "Real", "m") for p in ("load", "tip1", "tip2") for a in "xy"},
        "grip": ("output", "Boolean", None),
    },
}

# The SI base units of every unit the FMUs use (FMI 2.0 BaseUnit exponents).
BASE_UNITS = {
    "1": {}, "N.m": {"kg": 1, "m": 2, "s": -2}, "kg": {"kg": 1}, "kg.m2": {"kg": 1, "m": 2},
    "m": {"m": 1}, "N.m.s/rad": {"kg": 1, "m": 2, "s": -1, "rad": -1}, "m/s2": {"m": 1, "s": -2},
    "s": {"s": 1}, "rad": {"rad": 1}, "rad/s": {"rad": 1, "s": -1}, "N": {"kg": 1, "m": 1, "s": -2},
    "1/s": {"s": -1}, "1/rad": {"rad": -1}, "s/rad": {"s": 1, "rad": -1},
    "rad2/s2": {"rad": 2, "s": -2}, "rad2/s3": {"rad": 2, "s": -3},
}


def _expand(spec: str) -> list[str]:
    match = re.fullmatch(r"(\w+)\[(\d+)\]", spec)
    if match is None:
        return [spec]
    return [f"{match.group(1)}[{i}]" for i in range(1, int(match.group(2)) + 1)]


def _outputs(name: str) -> list[str]:
    """The outputs of the FMU ``name`` that docs/fmus.md lists (all of them, see the test)."""
    return [s for spec, (causality, _, _) in CONTRACT[name].items() if causality == "output"
            for s in _expand(spec)]


@pytest.mark.parametrize("name", NAMES)
def test_fmpy_validate_finds_no_problem(project_fmus, name):
    assert validate_fmu(str(project_fmus[name])) == []


def test_the_fmpy_validate_command_passes(project_fmus):
    for name in NAMES:
        result = subprocess.run([sys.executable, "-m", "fmpy.cli", "validate", str(project_fmus[name])],
                                capture_output=True, text=True, timeout=120)
        assert result.returncode == 0, result.stdout + result.stderr
        assert "No problems found" in result.stdout


@pytest.mark.parametrize("name", NAMES)
def test_the_variables_are_those_of_interfaces_md(project_fmus, name):
    variables = variables_by_name(model_description(project_fmus[name]))
    for spec, (causality, type_, unit) in CONTRACT[name].items():
        for scalar in _expand(spec):
            assert scalar in variables, f"{name} lacks {scalar}"
            v = variables[scalar]
            assert (v.get("causality"), _type_of(v).tag) == (causality, type_), scalar
            if unit is not None:
                assert _type_of(v).get("unit") == unit, scalar
    # additions to the contract are allowed, but only as parameters (no extra inputs or outputs)
    declared = {s for spec in CONTRACT[name] for s in _expand(spec)}
    extra = {n: v.get("causality") for n, v in variables.items() if n not in declared}
    assert set(extra.values()) <= {"parameter"}, extra


@pytest.mark.parametrize("name", NAMES)
def test_every_variable_has_a_description_and_every_real_an_si_unit(project_fmus, name):
    root = model_description(project_fmus[name])
    definitions = {}
    for unit in root.iter("Unit"):
        base = unit.find("BaseUnit")
        assert base is not None, unit.get("name")
        definitions[unit.get("name")] = {k: int(v) for k, v in base.attrib.items()}
    for v in root.iter("ScalarVariable"):
        assert v.get("description", "").strip(), v.get("name")
        typed = _type_of(v)
        if typed.tag == "Real":
            assert typed.get("unit") in definitions, v.get("name")
        else:
            assert typed.get("unit") is None
    for unit, exponents in definitions.items():
        assert exponents == BASE_UNITS[unit], unit
    used = {_type_of(v).get("unit") for v in root.iter("ScalarVariable")} - {None}
    assert used == set(definitions)  # no unused definitions either


@pytest.mark.parametrize("name, library_defaults", [
    (PLANT, PlantParameters()), (CONTROLLER, ControllerParameters()), (TRAJECTORY, TrajectoryParameters())])
def test_causality_variability_initial_and_starts_are_legal_and_the_libraries_defaults(
        project_fmus, name, library_defaults):
    tunable_expected = set()
    if name == CONTROLLER:  # everything but the choice of the law
        tunable_expected = {"lambda_smc", "Gamma_smc", "T_filter", "SF_e", "SF_de", "lambda_centers",
                            "Gamma_centers", "m_nom", "I_nom", "L_nom", "k_nom"}
    for v in variables_by_name(model_description(project_fmus[name])).values():
        causality, variability, initial = v.get("causality"), v.get("variability"), v.get("initial")
        typed = _type_of(v)
        base = v.get("name").split("[")[0]
        if causality == "parameter":
            assert initial == "exact" and typed.get("start") is not None
            assert variability == ("tunable" if base in tunable_expected else "fixed"), v.get("name")
            default = getattr(library_defaults, base)
            if isinstance(default, tuple):
                default = default[int(v.get("name")[len(base) + 1:-1]) - 1]
            text = typed.get("start")
            value = {"Real": float, "Integer": int, "Boolean": lambda s: s == "true"}[typed.tag](text)
            assert value == default, v.get("name")
        elif causality == "input":
            assert initial is None and typed.get("start") is not None
            assert variability == ("continuous" if typed.tag == "Real" else "discrete")
        else:
            assert causality == "output"
            assert initial == "calculated" and typed.get("start") is None
            assert variability == ("continuous" if typed.tag == "Real" else "discrete")


def _expected_controller_dependencies() -> dict[str, set[str]]:
    """docs/fmus.md: what each controller output depends on directly."""
    def joint(i):
        return {f"{name}[{i}]" for name in CONTROLLER_INPUTS}

    def arm(i):
        return set().union(*(joint(j) for j in _arm(i)))

    deps = {}
    for i in JOINTS:
        deps[f"u[{i}]"] = arm(i)                       # Eq. 27: M_nom(theta) of the arm, sigma of both joints
        deps[f"u_eq[{i}]"] = set()                     # the filter state
        for name in ("sigma", "lambda", "Gamma"):
            deps[f"{name}[{i}]"] = joint(i)            # Eq. 17, the fuzzy unit per joint
        deps[f"e[{i}]"] = {f"theta_ref[{i}]", f"theta[{i}]"}
    for j in (1, 2):
        deps[f"V[{j}]"] = deps[f"Vdot[{j}]"] = arm(2 * j - 1)
    return deps


@pytest.mark.parametrize("name", NAMES)
def test_model_structure_states_the_true_dependencies(project_fmus, name):
    root = model_description(project_fmus[name])
    variables = variables_by_name(root)
    outputs = [n for n, v in variables.items() if v.get("causality") == "output"]
    listed = _unknowns(root, "Outputs")
    assert list(listed) == outputs  # every output, in index order
    if name == CONTROLLER:
        assert listed == _expected_controller_dependencies()
    else:
        assert all(deps == set() for deps in listed.values())  # no direct feedthrough

    # InitialUnknowns: every calculated output (there are no calculated parameters), in index
    # order; in Initialization Mode each may depend on the exact parameters and on the inputs
    # it depends on directly, on nothing else.
    initial = _unknowns(root, "InitialUnknowns")
    assert list(initial) == [n for n in outputs if variables[n].get("initial") in ("calculated", "approx")]
    parameters = {n for n, v in variables.items() if v.get("causality") == "parameter"}
    for output, deps in initial.items():
        assert deps == parameters | listed[output], output


def test_capability_flags_and_default_experiment(project_fmus):
    for name in NAMES:
        root = model_description(project_fmus[name])
        cs = root.find("CoSimulation").attrib
        assert cs["modelIdentifier"] == name and root.get("modelName") == name
        assert cs["canGetAndSetFMUstate"] == "true"
        assert cs["canHandleVariableCommunicationStepSize"] == "true"
        assert cs["canSerializeFMUstate"] == "false"
        assert cs["canBeInstantiatedOnlyOncePerProcess"] == "false"
        assert cs["canInterpolateInputs"] == "false" and cs["maxOutputDerivativeOrder"] == "0"
        assert cs["needsExecutionTool"] == "true"
        assert cs["providesDirectionalDerivative"] == "false"
        assert root.find("DefaultExperiment").attrib == {"startTime": "0.0", "stopTime": "6.0",
                                                         "stepSize": "0.001"}
        assert root.get("fmiVersion") == "2.0" and root.get("variableNamingConvention") == "structured"
        assert root.get("description")


def _embedded(fmu: Path, package: str) -> set[str]:
    with zipfile.ZipFile(fmu) as archive:
        return {n[len(f"resources/{package}/"):-3] for n in archive.namelist()
                if n.startswith(f"resources/{package}/") and n.endswith(".py")}


def test_each_fmu_carries_exactly_what_it_runs(project_fmus):
    runtime = {"__init__", "runtime/__init__", "runtime/access", "runtime/c_model", "runtime/clock", "runtime/model_description",
               "runtime/parameters", "runtime/phases", "runtime/slave", "runtime/snapshot", "runtime/status",
               "runtime/store", "runtime/table", "runtime/variables", "runtime/versions"}
    fuzzy = {"fuzzy/__init__", "fuzzy/defuzz", "fuzzy/membership", "fuzzy/rules", "fuzzy/unit"}
    expected = {  # name -> (fmus, plant, controller)
        TRAJECTORY: (runtime | {"trajectory_fmu"}, {"__init__", "compiled", "kinematics", "layout", "validate"},
                     {"__init__", "trajectory", "inverse_kinematics", "trajectory_native"}),
        CONTROLLER: (runtime | {"controller_fmu"}, {"__init__", "arm", "compiled", "kinematics", "layout",
                                                    "parameters", "validate"},
                     {"__init__", "native", "sampled", "sliding_mode"} | fuzzy),
        PLANT: (runtime | {"plant_fmu"}, {"__init__", "arm", "compiled", "dynamics", "integrators", "kinematics", "layout",
                                          "model", "native", "noise", "parameters", "segments", "validate"}, set()),
    }
    for name, (fmus, plant, controller) in expected.items():
        assert (_embedded(project_fmus[name], "fmus"), _embedded(project_fmus[name], "plant"),
                _embedded(project_fmus[name], "controller")) == (fmus, plant, controller), name
        with zipfile.ZipFile(project_fmus[name]) as archive:
            requirements = archive.read("resources/requirements.txt").decode().split()
        assert requirements == ([f"numpy=={np.__version__}"] if name == PLANT else []), name


# ----------------------------------------------------------------------------- dependencies, measured


def _controller_inputs(n: int, offset: float = 0.0) -> dict[str, float]:
    """Smooth, small tracking errors (the fuzzy unit unsaturated): a test signal over step n."""
    t = n * 1e-3 + offset
    values = {}
    for i in JOINTS:
        values[f"theta_ref[{i}]"] = 0.4 * math.sin(t + i)
        values[f"omega_ref[{i}]"] = 0.4 * math.cos(t + i)
        values[f"theta[{i}]"] = values[f"theta_ref[{i}]"] - 0.003 * math.sin(7 * t + 2 * i)
        values[f"omega[{i}]"] = values[f"omega_ref[{i}]"] - 0.05 * math.cos(5 * t + i)
    return values


@pytest.mark.parametrize("fuzzy", [True, False])
def test_each_controller_output_changes_with_exactly_its_declared_inputs(project_fmus, fuzzy):
    root = model_description(project_fmus[CONTROLLER])
    declared = _unknowns(root, "Outputs")
    fmu = Instance(project_fmus[CONTROLLER]).start({"fuzzy": fuzzy})
    for n in range(5):
        for key, value in _controller_inputs(n).items():
            fmu.set(key, value)
        fmu.step(1e-3)
    point = _controller_inputs(5)
    for key, value in point.items():
        fmu.set(key, value)
    base = {name: fmu.get(name) for name in declared}
    changed_by = {name: set() for name in declared}
    for key, value in point.items():
        fmu.set(key, value * (1 + 1e-4) + 1e-5)
        for name in declared:
            if fmu.get(name) != base[name]:
                changed_by[name].add(key)
        fmu.set(key, value)
    assert {name: fmu.get(name) for name in declared} == base  # back where it was
    for name in declared:
        if fuzzy:
            assert changed_by[name] == declared[name], name
        else:  # classical SMC: lambda and Gamma are constants, the rest as declared
            expected = set() if name.startswith(("lambda", "Gamma")) else declared[name]
            assert changed_by[name] == expected, name
    assert fmu.log_text(at_least=1) == ""
    fmu.close()


def test_plant_outputs_do_not_follow_its_inputs_until_the_next_step(project_fmus):
    fmu = Instance(project_fmus[PLANT]).start()
    fmu.set("grip", True)
    for _ in range(3):
        fmu.step(1e-3)
    before = fmu.outputs()
    for i in JOINTS:
        fmu.set(f"u[{i}]", 25.0 * i)
    fmu.set("grip", False)
    assert fmu.outputs() == before
    fmu.step(1e-3)
    assert fmu.outputs() != before
    fmu.close()


# ----------------------------------------------------------------------------- against the libraries


def test_the_trajectory_alone_equals_the_library(project_fmus):
    result = simulate_fmu(str(project_fmus[TRAJECTORY]))
    times = result["time"]
    np.testing.assert_allclose(times, np.arange(751) * 0.008, rtol=0, atol=1e-12)
    trajectory = Trajectory(TrajectoryParameters())
    clock = fmu_clock(0.0, _steps(times))
    expected = [trajectory.evaluate(t).named() for t in clock]
    _assert_rows_close(result, expected, **TIGHT)
    assert result["grip"][0] == False and result["grip"][-1] == True  # noqa: E712 (numpy bools)
    # grip switches at t_grasp = 2 s exactly: the outputs after a doStep are those at the new time
    assert times[np.argmax(result["grip"])] == pytest.approx(2.0, abs=1e-12)


def test_the_plant_alone_with_zero_torque_equals_the_library(project_fmus):
    result = simulate_fmu(str(project_fmus[PLANT]))
    times = result["time"]
    np.testing.assert_allclose(times, np.arange(751) * 0.008, rtol=0, atol=1e-12)
    expected = _library_plant(PlantParameters(), _steps(times), [((0.0,) * 4, False)] * (len(times) - 1))
    _assert_rows_close(result, expected, **TIGHT)
    assert np.ptp(result["theta[1]"]) > 1e-6  # the noise moved it
    assert result["load_mass"][-1] == 2.0 and result["load_mass"][0] == 1.0


def test_the_plant_alone_with_an_input_file_equals_the_library(project_fmus):
    # piecewise-constant torques that change at communication points (8 ms apart in the default
    # experiment, see fmpy's simulate_fmu); the load is gripped from t = 2 s on. Open loop, the
    # grip forces push the arms apart; with the default 2 kg after 3 s the force solve then has
    # no solution (the pose of tests/plant/test_dynamics.py), so the load grows to 1.5 kg only.
    edges = [0.0, 1.0, 2.0, 3.504, 6.0]
    levels = [(0.5, -0.3, 0.2, 0.1), (-0.4, 0.6, -0.2, 0.3), (1.5, -1.0, 0.8, -0.6), (-0.7, 0.2, 0.4, 1.1)]
    time, u, grip = [], [], []
    for (a, b), level in zip(zip(edges[:-1], edges[1:]), levels):
        time += [a, b]
        u += [level, level]
        grip += [a >= 2.0, a >= 2.0]
    columns = {"time": np.array(time)}
    for i in JOINTS:
        columns[f"u[{i}]"] = np.array([row[i - 1] for row in u])
    columns["grip"] = np.array(grip, dtype=bool)
    signals = _structured(columns)
    inputs = [f"u[{i}]" for i in JOINTS] + ["grip"]
    parameters = {"load_mass_final": 1.5}
    result = simulate_fmu(str(project_fmus[PLANT]), input=signals, output=_outputs(PLANT) + inputs,
                          start_values=parameters)
    times = result["time"]
    # all the way (fmpy ends a run quietly after a discarded step) on the regular grid
    np.testing.assert_allclose(times, np.arange(751) * 0.008, rtol=0, atol=1e-12)
    # the recorded input at point n + 1 is what fmpy set at point n and held over step n
    applied = [(tuple(float(result[f"u[{i}]"][n + 1]) for i in JOINTS), bool(result["grip"][n + 1]))
               for n in range(len(times) - 1)]
    expected = _library_plant(PlantParameters(**parameters), _steps(times), applied)
    _assert_rows_close(result, expected, **TIGHT)
    # the file's values really reached the plant, with the grip and the load change
    # (fmpy interpolates even between equal values: they come back within rounding)
    assert {tuple(round(x, 12) for x in u) for u, _ in applied} == set(levels)
    held = result["grip"]
    assert not held[times < 2.0 - 1e-9].any() and held[times > 2.0 + 1e-9].all()
    assert (result["F[1]"][times < 2.0 - 1e-9] == 0.0).all() and (result["F[1]"][times > 2.01] > 0.0).all()
    assert result["grasp_error"][-1] > 0.0 and result["load_mass"][-1] == 1.5


def _controller_rows(params: ControllerParameters, steps, recorded, t0: float = 0.0) -> list[dict]:
    """SampledController driven as simulate_fmu drives the FMU (see the test below)."""
    clock = fmu_clock(t0, steps)
    ctl, state = SampledController(params), ControllerState()
    rows = []
    for n, t in enumerate(clock):
        if n > 0:  # the step from point n - 1: u from the inputs set there, held over the step
            out, _ = ctl.output(clock[n - 1], state, *recorded[n])
            state = ctl.advance(clock[n - 1], state, out, steps[n - 1])
        out, vdot = ctl.output(t, state, *recorded[n])
        rows.append(out.named(vdot))
    return rows


@pytest.mark.parametrize("fuzzy", [True, False])
def test_the_controller_alone_with_an_input_file_equals_the_library(project_fmus, fuzzy):
    grid = np.linspace(0.0, 6.0, 301)  # linear pieces of 20 ms between the rows
    columns = {"time": grid}
    for key in _controller_inputs(0):
        columns[key] = np.array([_controller_inputs(0, offset=t)[key] for t in grid])
    inputs = list(columns)[1:]
    result = simulate_fmu(str(project_fmus[CONTROLLER]), input=_structured(columns),
                          start_values={"fuzzy": fuzzy}, output=_outputs(CONTROLLER) + inputs)
    times = result["time"]
    # fmpy sets the inputs at point n, steps, then records at point n + 1 before it sets the next
    # inputs: row n + 1 shows the inputs of point n and the outputs computed from them at n + 1
    recorded = [[[float(row[f"{name}[{i}]"]) for i in JOINTS] for name in CONTROLLER_INPUTS]
                for row in result]
    expected = _controller_rows(ControllerParameters(fuzzy=fuzzy), _steps(times), recorded)
    _assert_rows_close(result, expected, **TIGHT)
    assert np.ptp(result["u_eq[1]"]) > 1.0 and np.ptp(result["V[2]"]) > 0.0
    # fmpy reads the outputs at a point before it sets that point's inputs, so V there is the V of
    # the previous point's inputs, and the backward difference Vdot is 0 throughout (the library
    # says so too); Vdot proper, with the inputs set first, is in the variable-step test below
    assert set(result["Vdot[1]"]) == set(result["Vdot[2]"]) == {0.0}
    if fuzzy:
        assert np.ptp(result["lambda[3]"]) > 0.5 and np.ptp(result["Gamma[4]"]) > 50.0
    else:
        assert set(result["lambda[1]"]) == {1.0} and set(result["Gamma[2]"]) == {200.0}


# ----------------------------------------------------------------------------- variable steps

MIXED_STEPS = [1e-3, 1e-3, 5e-4, 2.5e-3, 2.5e-3, 2.5e-3, 1e-3, 5e-4, 5e-4, 1e-3] * 12


def test_the_plant_handles_variable_step_sizes_bit_for_bit_as_the_library(project_fmus):
    # the load change falls inside the run (open loop, near the start pose, the force solve has a
    # solution for loads up to about 1 kg only: see the input-file test above)
    parameters = {"load_mass_change_time": 0.1, "load_mass_initial": 0.5, "load_mass_final": 1.0}
    fmu = Instance(project_fmus[PLANT]).start(parameters)
    inputs, rows = [], []
    for n, h in enumerate(MIXED_STEPS):
        u = tuple(2.0 * math.sin(0.3 * n + i) for i in JOINTS)
        grip = n >= 30
        for i in JOINTS:
            fmu.set(f"u[{i}]", u[i - 1])
        fmu.set("grip", grip)
        fmu.step(h)
        rows.append({name: fmu.get(name) for name in _outputs(PLANT)})
        inputs.append((u, grip))
    assert fmu.log_text(at_least=1) == ""
    fmu.close()
    expected = _library_plant(PlantParameters(**parameters), MIXED_STEPS, inputs)[1:]
    assert rows == expected  # bit for bit
    assert rows[-1]["load_mass"] == 1.0 and rows[-1]["F[1]"] > 0.0


def test_the_controller_handles_variable_step_sizes_bit_for_bit_as_the_library(project_fmus):
    fmu = Instance(project_fmus[CONTROLLER]).start()
    clock = fmu_clock(0.0, MIXED_STEPS)
    ctl, state = SampledController(ControllerParameters()), ControllerState()
    outputs = _outputs(CONTROLLER)
    for n, h in enumerate(MIXED_STEPS):
        point = _controller_inputs(n)
        for key, value in point.items():
            fmu.set(key, value)
        got = {name: fmu.get(name) for name in outputs}
        out, vdot = ctl.output(clock[n], state, *[[point[f"{name}[{i}]"] for i in JOINTS]
                                                  for name in CONTROLLER_INPUTS])
        assert got == out.named(vdot), n  # bit for bit, Vdot over the varying steps included
        assert n == 0 or (got["Vdot[1]"] != 0.0 and got["Vdot[2]"] != 0.0)
        fmu.step(h)
        state = ctl.advance(clock[n], state, out, h)
    assert fmu.log_text(at_least=1) == ""
    fmu.close()


# ----------------------------------------------------------------------------- several instances


def test_the_three_fmus_in_one_closed_loop_equal_the_libraries_bit_for_bit(project_fmus):
    """The closed loop's wiring (docs/fmus.md), Gauss-Seidel at 1 ms, across the grasp at 2 s."""
    trajectory = Instance(project_fmus[TRAJECTORY], name="trajectory").start()
    controller = Instance(project_fmus[CONTROLLER], name="controller").start()
    plant = Instance(project_fmus[PLANT], name="plant").start()
    lib_trajectory = Trajectory(TrajectoryParameters())
    lib_controller, controller_state = SampledController(ControllerParameters()), ControllerState()
    lib_plant = DualArmModel(PlantParameters())
    plant_state = lib_plant.initial_state()
    h, steps = 1e-3, 2100
    for n in range(steps):
        t = n * h
        for i in JOINTS:
            for name, source in (("theta_ref", trajectory), ("omega_ref", trajectory),
                                 ("theta", plant), ("omega", plant)):
                controller.set(f"{name}[{i}]", source.get(f"{name}[{i}]"))
        for i in JOINTS:
            plant.set(f"u[{i}]", controller.get(f"u[{i}]"))
        plant.set("grip", trajectory.get("grip"))
        reference = lib_trajectory.evaluate(t)  # the same loop on the libraries
        shown = lib_plant.outputs(t, plant_state)
        out, _ = lib_controller.output(t, controller_state, reference.theta, reference.omega, shown.theta,
                                       shown.omega)
        if n % 100 == 0 or n == steps - 1:
            assert [controller.get(f"u[{i}]") for i in JOINTS] == list(out.u), t
            assert [plant.get(f"theta[{i}]") for i in JOINTS] == list(shown.theta), t
        controller_state = lib_controller.advance(t, controller_state, out, h)
        plant_state = lib_plant.step(t, plant_state, out.u, reference.grip, h)
        for fmu in (trajectory, controller, plant):
            fmu.step(h)
    assert plant.get("grip") is True and plant.get("F[1]") > 0.0
    assert plant.outputs() == [v.hex() if isinstance(v, float) else v
                               for v in lib_plant.outputs(steps * h, plant_state).named().values()]
    for fmu in (trajectory, controller, plant):
        assert fmu.log_text(at_least=1) == ""
        fmu.close()


def test_two_instances_of_each_fmu_do_not_interfere(project_fmus):
    settings = {
        PLANT: ({"noise_seed": 3}, {"noise_seed": 4, "m[2]": 2.0, "load_mass_initial": 0.7}),
        CONTROLLER: ({"fuzzy": True}, {"fuzzy": False, "lambda_smc": 3.0}),
        TRAJECTORY: ({}, {"circle_r": 0.3, "t_grasp": 0.01}),
    }

    def drive(fmu, name, n):
        if name == PLANT:
            for i in JOINTS:
                fmu.set(f"u[{i}]", math.sin(n + i))
            fmu.set("grip", n > 10)
        elif name == CONTROLLER:
            for key, value in _controller_inputs(n).items():
                fmu.set(key, value)
        fmu.step(1e-3)
        return fmu.outputs()

    for name, (first, second) in settings.items():
        alone = []
        for k, parameters in enumerate((first, second)):
            fmu = Instance(project_fmus[name], name=f"alone{k}").start(parameters)
            alone.append([drive(fmu, name, n) for n in range(30)])
            fmu.close()
        a = Instance(project_fmus[name], name="a").start(first)
        b = Instance(project_fmus[name], name="b").start(second)
        together = [], []
        for n in range(30):
            together[0].append(drive(a, name, n))
            together[1].append(drive(b, name, n))
        assert together[0] == alone[0] and together[1] == alone[1], name
        assert alone[0] != alone[1]
        a.close()
        b.close()


# ----------------------------------------------------------------------------- the FMU state


def _drive_plant(fmu: Instance, n: int) -> None:
    for i in JOINTS:
        fmu.set(f"u[{i}]", 3.0 * math.cos(0.2 * n + i))
    fmu.set("grip", n % 17 > 3)


def _drive_controller(fmu: Instance, n: int) -> None:
    for key, value in _controller_inputs(n, offset=0.37).items():
        fmu.set(key, value)


@pytest.mark.parametrize("name, parameters, drive", [
    (PLANT, {"load_mass_change_time": 0.03, "load_mass_initial": 0.5, "load_mass_final": 1.0},
     _drive_plant),                                               # noise, grip, load change inside
    (CONTROLLER, {"fuzzy": True}, _drive_controller),
    (CONTROLLER, {"fuzzy": False}, _drive_controller),
    (TRAJECTORY, {"t_grasp": 0.03}, lambda fmu, n: None),         # the phase switch inside
])
def test_get_step_set_step_reproduces_the_outputs_bit_for_bit(project_fmus, name, parameters, drive):
    fmu = Instance(project_fmus[name]).start(parameters)
    for n in range(12):
        drive(fmu, n)
        fmu.step(1e-3)
    saved_time = fmu.time
    state = fmu.fmu.getFMUstate()

    def run():
        fmu.time = saved_time
        rows = []
        for n, h in enumerate(MIXED_STEPS[:40]):
            drive(fmu, 12 + n)
            rows.append(fmu.outputs())  # the feedthrough outputs at the point, then after the step
            fmu.step(h)
            rows.append(fmu.outputs())
        return rows

    first = run()
    fmu.fmu.setFMUstate(state)
    second = run()
    fmu.fmu.setFMUstate(state)
    third = run()
    fmu.fmu.freeFMUstate(state)
    assert first == second == third
    assert len({tuple(row) for row in first}) > 40  # it moved
    assert fmu.log_text(at_least=1) == ""
    fmu.close()


def test_a_state_restores_the_tunable_parameters_it_was_saved_with(project_fmus):
    fmu = Instance(project_fmus[CONTROLLER]).start({"fuzzy": False})
    for n in range(5):
        _drive_controller(fmu, n)
        fmu.step(1e-3)
    saved_time, state = fmu.time, fmu.fmu.getFMUstate()

    def run():
        fmu.time = saved_time
        rows = []
        for n in range(10):
            _drive_controller(fmu, 5 + n)
            rows.append(fmu.outputs())
            fmu.step(1e-3)
            rows.append(fmu.outputs())
        return rows

    expected = run()
    fmu.fmu.setFMUstate(state)
    fmu.set("lambda_smc", 4.0)
    fmu.set("T_filter", 0.003)
    changed = run()
    fmu.fmu.setFMUstate(state)  # back to the gains of the saved state, in the variables and the law
    assert (fmu.get("lambda_smc"), fmu.get("T_filter")) == (1.0, 0.0011)
    assert run() == expected != changed
    fmu.fmu.freeFMUstate(state)
    fmu.close()


@pytest.mark.parametrize("name, variable, first, second, output", [
    (PLANT, "L[1]", 1.0, 1.1, "tip1_x"), (TRAJECTORY, "circle_r", 0.4, 0.35, "load_x_ref")])
def test_a_state_saved_in_initialization_mode_restores_its_parameters(
        project_fmus, name, variable, first, second, output):
    fmu = Instance(project_fmus[name])
    fmu.fmu.setupExperiment(startTime=0.0)
    fmu.fmu.enterInitializationMode()
    fmu.set(variable, first)
    value = fmu.get(output)  # the model is built now
    state = fmu.fmu.getFMUstate()
    fmu.set(variable, second)
    assert fmu.get(output) != value
    fmu.fmu.setFMUstate(state)
    fmu.fmu.freeFMUstate(state)
    fmu.fmu.exitInitializationMode()
    assert fmu.get(variable) == first and fmu.get(output) == value
    fmu.step(1e-3)
    fresh = Instance(project_fmus[name], name="fresh").start({variable: first})
    fresh.step(1e-3)
    assert fmu.outputs() == fresh.outputs()
    fmu.close()
    fresh.close()


@pytest.mark.parametrize("fuzzy, variable, value", [
    (False, "lambda_smc", 4.0), (False, "Gamma_smc", 260.0), (True, "T_filter", 0.002),
    (True, "SF_e", 60.0), (True, "SF_de", 3.0), (True, "lambda_centers[3]", 2.5),
    (True, "Gamma_centers[2]", 170.0), (False, "m_nom[1]", 2.0), (True, "I_nom[2]", 0.2),
    (False, "L_nom[3]", 1.1), (True, "k_nom[4]", 0.5),
])
def test_a_tunable_controller_parameter_changed_mid_run_is_applied(project_fmus, fuzzy, variable, value):
    """Tunable means applied between steps: the law rebuilt, the filter state and time kept."""
    base = variable.split("[")[0]
    changed = {"fuzzy": fuzzy}
    if base == variable:
        changed[base] = value
    else:
        vector = list(getattr(ControllerParameters(), base))
        vector[int(variable[len(base) + 1:-1]) - 1] = value
        changed[base] = tuple(vector)
    fmu = Instance(project_fmus[CONTROLLER]).start({"fuzzy": fuzzy})
    ctl = SampledController(ControllerParameters(fuzzy=fuzzy))
    unchanged = SampledController(ControllerParameters(fuzzy=fuzzy))
    states = [ControllerState(), ControllerState()]   # of ctl and unchanged
    differs = []
    for n in range(20):
        point = _controller_inputs(n)
        for key, x in point.items():
            fmu.set(key, x)
        if n == 10:   # the law rebuilt with the new value, its state kept
            fmu.set(variable, value)
            ctl = SampledController(ControllerParameters(**changed))
        inputs = [[point[f"{name}[{i}]"] for i in JOINTS] for name in CONTROLLER_INPUTS]
        rows = []
        for k, library in enumerate((ctl, unchanged)):
            out, vdot = library.output(n * 1e-3, states[k], *inputs)
            rows.append(out.named(vdot))
            states[k] = library.advance(n * 1e-3, states[k], out, 1e-3)
        got = {name: fmu.get(name) for name in _outputs(CONTROLLER)}
        assert got == rows[0], n  # bit for bit
        differs.append(got != rows[1])
        fmu.step(1e-3)
    assert fmu.get(variable) == value
    assert not any(differs[:10]) and all(differs[11:])  # T_filter shows from the next step on
    assert fmu.log_text(at_least=1) == ""
    fmu.close()


# ----------------------------------------------------------------------------- fresh environment

_FRESH_SCRIPT = textwrap.dedent("""
    import json, sys
    from pathlib import Path
    from fmpy import simulate_fmu
    from fmpy.validation import validate_fmu
    folder = Path(sys.argv[1]).parent
    out = {}
    for name in ("DualArmPlant", "MimoFsmcController", "LoadTrajectory"):
        fmu = str(folder / (name + ".fmu"))
        result = simulate_fmu(fmu, stop_time=0.5, output_interval=1e-3)
        out[name] = {"problems": validate_fmu(fmu), "rows": len(result),
                     "last": {k: float(result[k][-1]) for k in result.dtype.names}}
    print(json.dumps(out))
""")


@pytest.mark.slow
def test_the_fmus_run_in_a_fresh_environment_with_only_fmpy_and_their_requirements(
        project_fmus, tmp_path, request):
    cache = Path(request.config.cache.mkdir("fmus_fresh_venv"))
    output = run_in_fresh_venv(project_fmus[PLANT], _FRESH_SCRIPT, cache, tmp_path)
    values = json.loads(output.strip().splitlines()[-1])
    for name in NAMES:
        here = simulate_fmu(str(project_fmus[name]), stop_time=0.5, output_interval=1e-3)
        assert values[name]["problems"] == [] and values[name]["rows"] == len(here) == 501
        for key, value in values[name]["last"].items():
            assert value == pytest.approx(float(here[key][-1]), rel=1e-12, abs=1e-12), (name, key)


# ----------------------------------------------------------------------------- bad input

def _started(project_fmus, name, parameters=None, steps=1) -> Instance:
    fmu = Instance(project_fmus[name]).start(parameters)
    for _ in range(steps):
        fmu.step(1e-3)
    return fmu


@pytest.mark.parametrize("name, variable, value", [
    (PLANT, "u[2]", math.nan), (PLANT, "u[4]", math.inf),
    (CONTROLLER, "theta[3]", -math.inf), (CONTROLLER, "omega_ref[1]", math.nan),
])
def test_a_non_finite_input_returns_error_and_names_variable_value_and_time(
        project_fmus, name, variable, value):
    fmu = _started(project_fmus, name)
    before = fmu.outputs()
    assert status_of(fmu.set, variable, value) == ERROR
    assert f"input {variable} = {value!r} rejected: not a finite number" in fmu.log_text()
    assert "t=0.001" in fmu.log_text()
    assert fmu.get(variable) == 0.0 and fmu.outputs() == before  # the value was not taken
    assert status_of(fmu.step, 1e-3) == ERROR  # the error state: no garbage step either
    assert "in the error state" in fmu.log_text()
    fmu.close()


@pytest.mark.parametrize("name, variable, value", [
    (PLANT, "mu", math.nan), (PLANT, "theta_start[2]", math.inf),
    (CONTROLLER, "Gamma_smc", -math.inf), (TRAJECTORY, "circle_r", math.nan),
])
def test_a_non_finite_parameter_returns_error(project_fmus, name, variable, value):
    fmu = Instance(project_fmus[name])
    fmu.fmu.setupExperiment(startTime=0.0)
    fmu.fmu.enterInitializationMode()
    assert status_of(fmu.set, variable, value) == ERROR
    assert f"parameter {variable} = {value!r} rejected: not a finite number" in fmu.log_text()
    assert "t=0.0" in fmu.log_text()
    assert status_of(fmu.fmu.exitInitializationMode) == ERROR
    fmu.close()


@pytest.mark.parametrize("start_values, expected", [
    ({"mu": math.nan}, "parameter mu = nan rejected: not a finite number"),
    ({"noise_period": -1e-3}, "ValueError: noise_period must be positive"),
])
def test_simulate_fmu_stops_with_the_error_and_its_logger_gets_the_message(
        project_fmus, start_values, expected):
    messages = []

    def logger(environment, instance, status, category, message):
        messages.append((status, message.decode()))

    with pytest.raises(FMICallException) as raised:
        simulate_fmu(str(project_fmus[PLANT]), start_values=start_values, debug_logging=True, logger=logger)
    assert raised.value.status == ERROR
    assert any(status == ERROR and expected in text and "t=0.0" in text
               for status, text in messages), messages


def test_a_non_finite_tunable_parameter_mid_run_returns_error(project_fmus):
    fmu = _started(project_fmus, CONTROLLER, steps=3)
    assert status_of(fmu.set, "lambda_centers[2]", math.nan) == ERROR
    assert "parameter lambda_centers[2] = nan rejected: not a finite number" in fmu.log_text()
    assert "t=0.003" in fmu.log_text()
    assert fmu.get("lambda_centers[2]") == 1.0
    fmu.close()


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("h", [0.0, -1e-3, math.nan, math.inf])
def test_a_non_positive_or_non_finite_step_size_returns_error(project_fmus, name, h):
    fmu = _started(project_fmus, name)
    before = fmu.outputs()
    assert status_of(fmu.fmu.doStep, 1e-3, h) == ERROR
    assert f"communicationStepSize = {h!r} must be positive and finite" in fmu.log_text()
    assert "t=0.001" in fmu.log_text()
    assert fmu.outputs() == before
    fmu.close()


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("current", [0.0, 0.0021, math.nan])
def test_a_communication_point_other_than_the_fmu_time_returns_error(project_fmus, name, current):
    fmu = _started(project_fmus, name)
    assert status_of(fmu.fmu.doStep, current, 1e-3) == ERROR
    assert f"currentCommunicationPoint = {current!r} is not the FMU's time t=0.001" in fmu.log_text()
    fmu.close()


@pytest.mark.parametrize("name, variable, value", [
    (PLANT, "m[1]", 3.0), (PLANT, "noise_seed", 5), (PLANT, "theta_start[3]", 0.5),
    (CONTROLLER, "fuzzy", False), (TRAJECTORY, "t_grasp", 1.0),
])
def test_a_fixed_parameter_set_after_initialization_returns_error(project_fmus, name, variable, value):
    fmu = _started(project_fmus, name)
    before = fmu.get(variable)
    assert status_of(fmu.set, variable, value) == ERROR
    shown = repr(float(value)) if isinstance(value, float) else repr(value)
    assert (f"fixed parameter {variable} cannot be changed after initialization (value {shown} rejected)"
            in fmu.log_text())
    assert "t=0.001" in fmu.log_text()
    assert fmu.get(variable) == before
    fmu.close()


def test_a_plant_state_that_becomes_non_finite_returns_error(project_fmus):
    fmu = _started(project_fmus, PLANT, {"noise_std": 0.0})
    for i in JOINTS:
        fmu.set(f"u[{i}]", 1e300)
    before = fmu.outputs()
    assert status_of(fmu.step, 1e-3) == ERROR
    text = fmu.log_text()
    assert "NonFiniteStateError" in text and "became non-finite" in text
    assert "theta[1..4], omega[1..4]" in text and "nan" in text
    assert "u[1..4] = (1e+300, 1e+300, 1e+300, 1e+300)" in text
    assert "t=0.001" in text
    assert fmu.outputs() == before  # the outputs stay those of the last good point
    fmu.close()


_NO_SOLUTION = {  # tests/plant/test_dynamics.py: a pose where the implicit force solve has no root
    **{f"theta_start[{i}]": v for i, v in zip(JOINTS, (-0.0814, 2.5297, 3.2228, -2.5298))},
    **{f"omega_start[{i}]": v for i, v in zip(JOINTS, (-0.087, -0.096, 0.086, 0.094))},
    "load_mass_initial": 2.0, "noise_std": 0.0,
}


def test_a_force_solve_that_does_not_converge_discards_the_step_and_a_saved_state_recovers(project_fmus):
    fmu = Instance(project_fmus[PLANT]).start(_NO_SOLUTION)
    state = fmu.fmu.getFMUstate()
    for i in JOINTS:
        fmu.set(f"u[{i}]", 1.0)
    fmu.set("grip", True)
    before = fmu.outputs()
    assert status_of(fmu.fmu.doStep, 0.0, 1e-3) == DISCARD
    text = fmu.log_text(DISCARD)
    assert "ForceSolveError: implicit interaction-force solve did not converge" in text
    assert "failed at t=0.0" in text and "load mass 2.0 kg" in text
    assert fmu.outputs() == before
    assert status_of(fmu.fmu.doStep, 0.0, 1e-3) == ERROR  # no stepping on after a discard
    fmu.fmu.setFMUstate(state)  # the master's way out: restore, and try something else
    fmu.fmu.freeFMUstate(state)
    fmu.set("grip", False)
    assert status_of(fmu.fmu.doStep, 0.0, 1e-3) == OK
    fmu.close()


def test_a_plant_parameter_the_library_rejects_returns_error_naming_it(project_fmus):
    fmu = Instance(project_fmus[PLANT])
    fmu.fmu.setupExperiment(startTime=0.0)
    fmu.fmu.enterInitializationMode()
    fmu.set("mu", -0.2)
    assert status_of(fmu.fmu.exitInitializationMode) == ERROR
    assert "failed at t=0.0: ValueError:" in fmu.log_text() and "mu" in fmu.log_text()
    assert "-0.2" in fmu.log_text()
    fmu.close()


def test_a_tunable_value_the_library_rejects_returns_error_and_is_not_taken(project_fmus):
    fmu = _started(project_fmus, CONTROLLER)
    u = fmu.get("u[1]")
    assert status_of(fmu.set, "T_filter", -1.0) == ERROR
    text = fmu.log_text()
    assert "parameters_changed(T_filter) failed at t=0.001: ValueError:" in text and "-1.0" in text
    assert fmu.get("T_filter") == 0.0011 and fmu.get("u[1]") == u
    fmu.close()


def test_controller_outputs_that_become_non_finite_return_error(project_fmus):
    fmu = _started(project_fmus, CONTROLLER, {"fuzzy": False})
    fmu.set("theta_ref[1]", 1e308)
    fmu.set("theta[1]", -1e308)  # finite inputs, but e[1] = inf
    assert status_of(fmu.fmu.getReal, [fmu.vr("u[1]")]) == ERROR
    text = fmu.log_text()
    assert "t=0.001" in text and "inf" in text and "theta=(-1e+308" in text
    assert "non-finite" in text or "not a finite number" in text
    assert status_of(fmu.step, 1e-3) == ERROR
    fmu.close()


def test_an_unreachable_trajectory_returns_error_naming_arm_time_and_target(project_fmus):
    # the transport arc from t_grasp on is far outside the arms' reach
    fmu = Instance(project_fmus[TRAJECTORY]).start({"circle_r": 2.5, "t_grasp": 0.002})
    assert [status_of(fmu.step, 1e-3) for _ in range(3)] == [OK, ERROR, ERROR]
    text = fmu.log_text()
    assert "ValueError: arm 1 cannot reach target (-2.375, 1.3999999999999997) m at t = 0.002 s" in text
    assert "in the error state" in text
    fmu.close()


# ----------------------------------------------------------------------------- docs


def test_docs_fmus_md_is_generated_from_the_current_tables():
    path = Path(__file__).resolve().parents[2] / "docs" / "fmus.md"
    text = path.read_text()
    assert docs.update(text) == text, "docs/fmus.md is out of date: run python -m fmus.packaging.docs"
    for name in NAMES:
        assert f"## {name}" in text
    for variable in ("`u[1..4]`", "`theta_start[1..4]`", "`lambda_centers[1..5]`", "`Vdot[1..2]`", "`grip`"):
        assert variable in text
