"""The trajectory's C model (controller/trajectory_native.c, the model contract of
fmus/c/standalone/model.h) against the LoadTrajectory adapter's Python path: the same values bit
for bit where Python succeeds, and where it raises the same (status, "Type: message") from
trajectory_explain."""
from __future__ import annotations

import dataclasses
import math
import struct

import pytest

from controller import trajectory_native as native
from controller.trajectory import Trajectory, TrajectoryParameters
from controller.trajectory_native import NativeLibrary
from fmus.trajectory_fmu import LoadTrajectory
from twins import compiled_twin, python_slave

ERROR = 3
DEFAULTS = TrajectoryParameters()


@pytest.fixture(scope="module")
def library(tmp_path_factory) -> NativeLibrary:
    return compiled_twin(native, tmp_path_factory)


@pytest.fixture
def python_adapter(monkeypatch):
    """``outputs(params, t)``: ("ok", values) or ("failed", status, text) of a LoadTrajectory on its
    Python path (no compiled trajectory) at t."""
    monkeypatch.setattr(native, "find", lambda: None)

    def outputs(params: TrajectoryParameters, t: float):
        slave = python_slave(LoadTrajectory, native, params)
        slave._time = t
        try:
            slave.compute_outputs()
        except Exception as exc:
            return "failed", ERROR, f"{type(exc).__name__}: {exc}"
        return "ok", tuple(slave.values[slave.ref(name)] for name in LoadTrajectory.c_model.outputs)

    return outputs


def _c(library, params, t):
    model = library.trajectory(params)
    code, values = model.evaluate(t)
    if code:
        return ("failed", *model.explain(code, t))
    return "ok", (*values[:-1], values[-1] == 1.0)


def _bits(result):
    return result if result[0] == "failed" else (result[0], struct.pack("=14d?", *result[1]))


CASES = {   # modified parameters, t, the start of the message
    "negative time": ({}, -1.0, "ValueError: t must be finite and >= 0, got -1.0"),
    "no time": ({}, math.nan, "ValueError: t must be finite and >= 0, got nan"),
    "infinite time": ({}, math.inf, "ValueError: t must be finite and >= 0, got inf"),
    "outside": (dict(tip1_start_x=5.0), 0.0, "ValueError: arm 1 cannot reach target (5.0, 0.6) m at t = 0.0 s: its "
                                             "distance 4.440720662234904 m from the base (0.6, 0) is outside the "
                                             "workspace [0.0, 2.4] m"),
    "arm 2 late": (dict(tip2_final_x=-3.0), 0.5, "ValueError: arm 2 cannot reach target ("),
    "stretched": (dict(tip1_start_x=0.6, tip1_start_y=2.4), 0.0,
                  "ValueError: arm 1 target (0.6, 2.4) m at t = 0.0 s gives a singular pose (distance 2.4 m from the "
                  "base (0.6, 0), workspace [0.0, 2.4] m; |sin elbow| < 1e-09): the joint rates are undefined"),
    "inner hole": (dict(L=(1.2, 0.5, 1.2, 1.2), tip1_start_x=0.8, tip1_start_y=0.2), 0.0,
                   "ValueError: arm 1 cannot reach target (0.8000000000000002, 0.19999999999999996) m at t = 0.0 s: "
                   "its distance 0.28284271247461906 m from the base (0.6, 0) is outside the workspace [0.7, 1.7] m"),
    "not a number": (dict(tip1_start_x=1e308, tip1_final_x=-1e308, t_grasp=1e3), 100.0,
                     "ValueError: arm 1 inverse kinematics at t = 100.0 s: target (nan, "),
    "infinite psi": (dict(psi_start=1e308, psi_final=-1e308), 2.0, "ValueError: math domain error"),
    "psi not a number": (dict(psi_start=1e308, psi_final=-1e308), 100.0, "ValueError: arm 1 inverse kinematics at t "),
}


@pytest.mark.parametrize("name", sorted(CASES))
def test_each_failure_is_pythons(library, python_adapter, name):
    changes, t, message = CASES[name]
    params = dataclasses.replace(DEFAULTS, **changes)
    python = python_adapter(params, t)
    assert _c(library, params, t) == python
    assert python[:2] == ("failed", ERROR) and python[2].startswith(message), python


def test_a_singular_pose_is_pythons(library, monkeypatch):
    """inverse_velocity's refusal: unreachable with the defaults (an elbow that passes the inverse
    kinematics' check gives a determinant far above the bound), so the tolerance is raised, in
    Python and in the C model's constants alike, to a value just about arm 1's |sin elbow|, where
    the two checks part by rounding."""
    from controller import inverse_kinematics

    python, model = Trajectory(DEFAULTS), library.trajectory(DEFAULTS)
    t = 0.05
    reference = python.evaluate(t)
    s1 = abs(math.sin(reference.theta[1]))
    assert abs(math.sin(reference.theta[3])) > s1
    for k in range(-60, 60):
        tolerance = s1 + k * 1e-17
        monkeypatch.setattr(inverse_kinematics, "SINGULARITY_TOLERANCE", tolerance)
        model.consts[native.CONSTS.offset("singularity")] = tolerance
        try:
            python.evaluate(t)
            continue
        except ValueError as exc:
            if "pose (qa, qb)" not in str(exc):
                continue
            code, _ = model.evaluate(t)
            assert code and model.explain(code, t) == (ERROR, f"ValueError: {exc}")
            assert str(exc).startswith("arm 1 pose (qa, qb) = (") and str(exc).endswith("the joint rates are undefined")
            return
    pytest.fail("no tolerance found where the pose is singular but not the elbow")


@pytest.mark.parametrize("t", [0.0, 0.25, 1.9999999995, 2.0, 2.5, 6.0, 1e200])
def test_values_are_pythons_bit_for_bit(library, python_adapter, t):
    assert _bits(_c(library, DEFAULTS, t)) == _bits(python_adapter(DEFAULTS, t))


@pytest.mark.parametrize("params", [DEFAULTS, dataclasses.replace(DEFAULTS, d1=0.3, d2=1.5, psi_start=-2.9,
                                                                  L=(1.1, 1.3, 1.0, 1.25), t_grasp=1.5)])
def test_trajectory_setup_builds_pythons_constants(library, params):
    assert list(library.trajectory(params).consts) == Trajectory(params)._native_constants()
