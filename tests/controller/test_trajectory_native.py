"""The compiled reference trajectory (controller/trajectory_native.c) against the readable Python
trajectory, bit for bit.

The library is compiled once for the module with the FMU build's flags
(:func:`fmus.packaging.native.compile_library`); without a C compiler the module is skipped. Every
comparison is exact: the same IEEE doubles (``struct``-packed bytes, so even the sign of a zero
counts), and where Python raises, the same exception type with the same message.
"""
from __future__ import annotations

import dataclasses
import math
import random
import struct

import numpy as np
import pytest

from controller import trajectory_native as native_module
from controller.trajectory import FLAT_ORDER, GRIP_TIME_TOLERANCE, Trajectory, TrajectoryParameters
from controller.trajectory_native import N_FLAT, NativeLibrary
from twins import compiled_twin

_FLAT = struct.Struct("=14d?")
DEFAULTS = TrajectoryParameters()


@pytest.fixture(scope="module")
def library(tmp_path_factory) -> NativeLibrary:
    return compiled_twin(native_module, tmp_path_factory, "controller/trajectory_native.c cannot be compiled "
                         "here (no C compiler, or not 64-bit Linux): the native trajectory is not built, the "
                         "Python path is tested elsewhere")


def bits(values) -> bytes:
    assert len(values) == N_FLAT and type(values[14]) is bool
    return _FLAT.pack(*values)


def flatten(r) -> tuple:
    return (*r.theta, *r.omega, *r.load, *r.tip1, *r.tip2, r.grip)


def pair(params, library):
    return Trajectory(params), Trajectory(params, library)


def assert_same(python: Trajectory, native: Trajectory, t: float) -> None:
    """The compiled trajectory returns the Python trajectory's values at ``t`` (and does not
    leave them to Python): the same bytes, and equal (==) where no value is a NaN."""
    flat = native.native.reference(t)
    assert flat is not None, f"the compiled trajectory declined t = {t!r}"
    expected = python.evaluate(t)
    assert bits(flat) == bits(flatten(expected)), t
    assert bits(native.evaluate_flat(t)) == bits(python.evaluate_flat(t)) == bits(flat), t
    out = native.evaluate(t)
    assert bits(flatten(out)) == bits(flat)
    if not any(v != v for v in flat):
        assert flat == flatten(expected) == native.evaluate_flat(t) == python.evaluate_flat(t)
        assert out == expected


def outcome(call, t):
    """('ok', the values' bits) or (exception type, message) of evaluate or evaluate_flat."""
    try:
        result = call(t)
    except Exception as exc:  # the comparison is the test
        return type(exc), str(exc)
    values = result if isinstance(result, tuple) else flatten(result)
    return "ok", tuple(float(v).hex() for v in values[:14]), values[14]


def assert_same_outcome(python: Trajectory, native: Trajectory, t) -> tuple:
    expected = outcome(python.evaluate, t)
    assert outcome(native.evaluate, t) == expected, t
    assert outcome(native.evaluate_flat, t) == outcome(python.evaluate_flat, t) == expected, t
    return expected


def neighbours(x: float, n: int = 3) -> list[float]:
    """x and its n nearest floats on either side."""
    out = [x]
    lo = hi = x
    for _ in range(n):
        lo, hi = math.nextafter(lo, -math.inf), math.nextafter(hi, math.inf)
        out += [lo, hi]
    return out


def test_flat_order_is_the_fmu_block_order():
    assert FLAT_ORDER == ("theta", "omega", "load", "tip1", "tip2", "grip")


def test_dense_times_over_both_phases(library):
    python, native = pair(DEFAULTS, library)
    times = [k * 1e-3 for k in range(8001)]                       # 0..8 s, both phases
    rng = random.Random("trajectory-native-dense")
    times += [rng.uniform(0.0, 8.0) for _ in range(1000)]
    times += [rng.uniform(1.9, 2.1) for _ in range(500)]         # around the switch
    grips = set()
    for t in times:
        assert_same(python, native, t)
        grips.add(native.evaluate_flat(t)[14])
    assert grips == {False, True}


def test_at_the_grasp_and_the_end_of_the_approach(library):
    python, native = pair(DEFAULTS, library)
    t_grasp = DEFAULTS.t_grasp
    t_switch = t_grasp - GRIP_TIME_TOLERANCE
    for t in neighbours(t_grasp, 4) + neighbours(t_switch, 4) + [2000 * 0.001, sum([0.001] * 2000)]:
        assert_same(python, native, t)
    assert native.evaluate_flat(t_switch)[14] is True
    assert native.evaluate_flat(math.nextafter(t_switch, 0.0))[14] is False   # the last of the approach
    assert native.evaluate_flat(math.nextafter(t_grasp, 0.0))[14] is True
    assert native.evaluate_flat(t_grasp) == python.evaluate_flat(t_grasp)
    assert native.grasp_mismatch() == python.grasp_mismatch()


def test_start_tiny_and_huge_times(library):
    """t = 0, -0.0, subnormal, and far beyond the end (exp underflowing to 0, t * t overflowing,
    -20 s overflowing to a NaN rate: Python returns those NaNs, so must the compiled path)."""
    python, native = pair(DEFAULTS, library)
    for t in (0.0, -0.0, 5e-324, 1e-300, 1e-9, 1e3, 1e10, 1e154, 1e155, 1e200, 1e307, 1e308,
              1.7976931348623157e308):
        assert_same(python, native, t)
    assert math.isnan(native.evaluate_flat(1.7976931348623157e308)[4])


def _reachable_point(rng: random.Random, base: float, la: float, lb: float) -> tuple[float, float]:
    r = rng.uniform(abs(la - lb) + 0.15, la + lb - 0.15)
    angle = rng.uniform(0.3, math.pi - 0.3)
    return base + r * math.cos(angle), r * math.sin(angle)


def random_parameters(rng: random.Random) -> TrajectoryParameters:
    """Random parameters whose reference stays reachable on a 20 ms grid (resampled until so)."""
    while True:
        L = tuple(rng.uniform(0.7, 1.6) for _ in range(4))
        d2 = rng.uniform(0.6, 1.6)
        b1, b2 = 0.5 * d2, -0.5 * d2
        s1, s2 = _reachable_point(rng, b1, L[0], L[1]), _reachable_point(rng, b2, L[2], L[3])
        cx, cy = rng.uniform(-0.3, 0.3), rng.uniform(0.8, 1.8)
        r, d1 = rng.uniform(0.05, 0.5), rng.uniform(0.05, 0.4)
        psi_start, psi_final = rng.uniform(-math.pi, math.pi), rng.uniform(-math.pi, math.pi)
        if rng.random() < 0.5:   # continuous at the grasp
            lx, ly = cx + r * math.cos(psi_start), cy + r * math.sin(psi_start)
            f1, f2 = (lx + 0.5 * d1, ly), (lx - 0.5 * d1, ly)
        else:
            f1, f2 = _reachable_point(rng, b1, L[0], L[1]), _reachable_point(rng, b2, L[2], L[3])
        t_grasp = rng.choice((0.0, 1.0, rng.uniform(0.1, 3.0)))
        params = TrajectoryParameters(
            tip1_start_x=s1[0], tip1_start_y=s1[1], tip2_start_x=s2[0], tip2_start_y=s2[1],
            tip1_final_x=f1[0], tip1_final_y=f1[1], tip2_final_x=f2[0], tip2_final_y=f2[1],
            circle_x=cx, circle_y=cy, circle_r=r, psi_start=psi_start, psi_final=psi_final,
            t_grasp=t_grasp, d1=d1, d2=d2, L=L)
        try:
            Trajectory(params).check_reachable(0.0, t_grasp + 2.0, 0.02)
        except ValueError:
            continue
        return params


def test_random_reachable_parameters(library):
    rng = random.Random("trajectory-native-parameters")
    ok = total = 0
    for _ in range(15):
        params = random_parameters(rng)
        python, native = pair(params, library)
        tg = params.t_grasp
        times = [rng.uniform(0.0, tg + 2.0) for _ in range(200)]
        times += [k * 0.02 for k in range(round((tg + 2.0) / 0.02) + 1)]
        times += neighbours(tg, 2) + [t for t in neighbours(tg - GRIP_TIME_TOLERANCE, 2) if t >= 0.0]
        for t in times:
            total += 1
            if assert_same_outcome(python, native, t)[0] == "ok":
                ok += 1
                assert_same(python, native, t)
        assert native.grasp_mismatch() == python.grasp_mismatch()
    assert ok > 0.99 * total


def test_integer_like_parameters_and_lengths(library):
    params = dataclasses.replace(DEFAULTS, L=(1, 1.5, 1, 1.5), d2=1, t_grasp=1, circle_y=1)
    python, native = pair(params, library)
    for t in [k * 0.01 for k in range(400)] + neighbours(1.0, 2):
        assert_same_outcome(python, native, t)


@pytest.mark.parametrize("t", [math.nan, -math.nan, math.inf, -math.inf, -1.0, -5e-324, -1e300])
def test_bad_times_raise_the_python_error(library, t):
    python, native = pair(DEFAULTS, library)
    assert native.native.reference(t) is None
    expected = assert_same_outcome(python, native, t)
    assert expected[0] is ValueError and expected[1].startswith("t must be finite and >= 0")


UNREACHABLE = {   # modified parameters -> (t, a fragment of the message)
    "outside": (dict(tip1_start_x=5.0), 0.0, "arm 1 cannot reach"),
    "outside-arm2": (dict(tip2_start_x=-4.0, tip2_start_y=0.1), 0.0, "arm 2 cannot reach"),
    "outside-late": (dict(tip1_final_x=3.0), 0.5, "arm 1 cannot reach"),
    "stretched": (dict(tip1_start_x=0.6, tip1_start_y=2.4), 0.0, "gives a singular pose"),
    "folded": (dict(tip2_start_x=-0.6, tip2_start_y=0.0), 0.0, "arm 2 target (-0.6, 0.0) m"),
    "inner-hole": (dict(L=(1.2, 0.5, 1.2, 1.2), tip1_start_x=0.8, tip1_start_y=0.2), 0.0,
                   "outside the workspace"),
    "transport-outside": (dict(circle_r=3.0), 2.5, "cannot reach"),
    "transport-arm2": (dict(L=(1.2, 1.2, 0.6, 0.6)), 2.0, "arm 2 cannot reach"),
    "overflowing-tips": (dict(tip1_start_x=1e308, tip1_final_x=-1e308), 0.0, "cannot reach"),
    "nan-tips": (dict(tip1_start_x=1e308, tip1_final_x=-1e308, t_grasp=1e3), 100.0, "is not a number"),
    "infinite-psi": (dict(psi_start=1e308, psi_final=-1e308), 2.0, "math domain error"),
    "nan-psi": (dict(psi_start=1e308, psi_final=-1e308), 100.0, "is not a number"),
}


@pytest.mark.parametrize("name", sorted(UNREACHABLE))
def test_unreachable_targets_raise_the_python_error(library, name):
    changes, t, fragment = UNREACHABLE[name]
    python, native = pair(dataclasses.replace(DEFAULTS, **changes), library)
    assert native.native.reference(t) is None
    expected = assert_same_outcome(python, native, t)
    assert expected[0] is ValueError and fragment in expected[1], expected
    with pytest.raises(ValueError) as raised:
        native.check_reachable(0.0, 3.0, 0.01)
    with pytest.raises(ValueError) as raised_py:
        python.check_reachable(0.0, 3.0, 0.01)
    assert str(raised.value) == str(raised_py.value)


def test_non_float_times_take_the_python_path(library):
    """An int t (exact int-float comparisons in Python) runs in Python; a numpy float is a float."""
    python, native = pair(DEFAULTS, library)
    for t in (0, 1, 2, 3, True, np.float64(2.0), np.float64(1.25)):
        assert native.evaluate_flat(t) == python.evaluate_flat(t)
        assert native.evaluate(t) == python.evaluate(t)
    for t in ("1.0", None, -1):
        assert outcome(native.evaluate_flat, t) == outcome(python.evaluate_flat, t)
        assert outcome(native.evaluate_flat, t)[0] in (TypeError, ValueError)


def test_without_a_library_the_trajectory_is_the_python_trajectory():
    trajectory = Trajectory(DEFAULTS)
    assert trajectory.native is None
    for t in (0.0, 1.0, 2.0, 3.5):
        flat = trajectory.evaluate_flat(t)
        assert flat == flatten(trajectory.evaluate(t)) and type(flat[14]) is bool


def test_a_library_of_another_version_is_refused(library, monkeypatch):
    monkeypatch.setattr(native_module, "CONSTS", native_module.Layout(*native_module.CONSTS.fields, ("more", 1)))
    with pytest.raises(ValueError, match="another version"):
        NativeLibrary(library.path)


def test_find_loads_the_library_beside_the_module_once(library, tmp_path, monkeypatch):
    monkeypatch.setattr(native_module, "_found", [])
    monkeypatch.setattr(native_module, "LIBRARY", tmp_path / "libtrajectory_native.so")
    assert native_module.find() is None                     # absent
    monkeypatch.setattr(native_module, "_found", [])
    (tmp_path / "libtrajectory_native.so").write_bytes(b"not a shared library")
    assert native_module.find() is None                     # not loadable
    monkeypatch.setattr(native_module, "_found", [])
    (tmp_path / "libtrajectory_native.so").write_bytes(library.path.read_bytes())
    found = native_module.find()
    assert isinstance(found, NativeLibrary) and native_module.find() is found
