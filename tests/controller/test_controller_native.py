"""The compiled control law (controller/native.c) against the readable Python law, bit for bit.

The library is compiled once for the module with the FMU build's flags
(:func:`fmus.packaging.native.compile_library`); without a C compiler the module is skipped. Every
comparison is exact: the same IEEE doubles (``struct``-packed bytes, so even the sign of a zero
counts), and where Python raises, the same exception type with the same message.
"""
from __future__ import annotations

import ctypes
import math
import random
import struct
import types

import pytest

from controller import native as native_module
from controller.fuzzy.defuzz import EmptyOutputSetError
from controller.native import CONSTS, N_FLAT, OUTPUT_SET, NativeLibrary
from controller.sampled import ControllerState, SampledController
from controller.sliding_mode import ControllerParameters, SlidingModeLaw
from twins import compiled_twin

_FLAT = struct.Struct(f"={N_FLAT}d")


@pytest.fixture(scope="module")
def library(tmp_path_factory) -> NativeLibrary:
    return compiled_twin(native_module, tmp_path_factory, "controller/native.c cannot be compiled here (no C "
                         "compiler, or not 64-bit Linux): the native law is not built, the Python path is "
                         "tested elsewhere")


def bits(values) -> bytes:
    return _FLAT.pack(*values)


def flatten(out) -> tuple:
    return (*out.u, *out.u_eq, *out.sigma, *out.lambda_, *out.Gamma, *out.e, *out.de, *out.V)


# Parameter sets: the defaults of both laws, and others (scale factors that are powers of two so
# that the scaled inputs hit the triangle boundaries exactly, other centres, nominal masses).
PARAMETERS = {
    "fsmc": ControllerParameters(fuzzy=True),
    "smc": ControllerParameters(fuzzy=False),
    "fsmc-unit-scale": ControllerParameters(fuzzy=True, SF_e=1.0, SF_de=1.0),
    "fsmc-pow2": ControllerParameters(fuzzy=True, SF_e=4.0, SF_de=0.5,
                                      lambda_centers=(-3.0, -1.0, 0.25, 2.0, 9.5),
                                      Gamma_centers=(10.0, 11.0, 50.0, 51.0, 1000.0)),
    "fsmc-nominal": ControllerParameters(fuzzy=True, SF_e=37.3, SF_de=2.9,
                                         lambda_centers=(0.1, 0.7, 1.3, 5.0, 20.0),
                                         Gamma_centers=(30.0, 80.0, 120.0, 500.0, 501.0),
                                         m_nom=(2.1, 0.7, 1.9, 1.1), I_nom=(0.05, 0.3, 0.11, 0.02),
                                         L_nom=(1.0, 0.8, 1.4, 1.1), k_nom=(0.5, 0.8, 0.3, 0.9)),
    "smc-other": ControllerParameters(fuzzy=False, lambda_smc=3.7, Gamma_smc=123.4,
                                      m_nom=(1.2, 2.5, 1.5, 0.9), k_nom=(0.2, 1.1, 0.6, 0.48)),
    "smc-int-gains": ControllerParameters(fuzzy=False, lambda_smc=2, Gamma_smc=150),
}


def laws(params, library):
    return SlidingModeLaw(params), SlidingModeLaw(params, library)


def assert_same(python: SlidingModeLaw, native: SlidingModeLaw, args) -> None:
    """The compiled law returns the Python law's values (and does not leave them to Python)."""
    flat = native.native.law(*args)
    assert flat is not None, f"the compiled law declined ordinary inputs {args!r}"
    expected = python.evaluate(*args)
    assert bits(flat) == bits(flatten(expected)), args
    assert native.evaluate_flat(*args) == flat
    out = native.evaluate(*args)
    assert out == expected and bits(flatten(out)) == bits(flat)


def outcome(call, *args):
    """('ok', the values' bits) or (exception type, message) of evaluate or evaluate_flat."""
    try:
        result = call(*args)
    except Exception as exc:  # the comparison is the test
        return type(exc), str(exc)
    values = result if isinstance(result, tuple) else flatten(result)
    return "ok", tuple(float(v).hex() for v in values)


def random_scalar(rng: random.Random, scale: float) -> float:
    """A value of an input whose scaled value ``scale * x`` lands anywhere: inside the universe,
    on a triangle boundary or next to one, saturated, tiny, or huge."""
    kind = rng.randrange(7)
    if kind == 0:
        return rng.uniform(-1.5, 1.5) / scale
    if kind == 1:   # deep in saturation
        return rng.choice((-1.0, 1.0)) * 10.0 ** rng.uniform(0.0, 6.0) / scale
    if kind == 2:   # a boundary of the input triangles, or a neighbour of one
        x = rng.choice((-1.0, -0.5, 0.0, 0.5, 1.0)) / scale
        for _ in range(rng.randrange(4)):
            x = math.nextafter(x, rng.choice((-math.inf, math.inf)))
        return x
    if kind == 3:
        return rng.choice((-1.0, 1.0)) * 10.0 ** rng.uniform(-300.0, -5.0)
    if kind == 4:
        return 0.0
    return rng.gauss(0.0, 1.0 / scale)


def random_args(rng: random.Random, params: ControllerParameters):
    """Inputs with the errors e = theta_ref - theta and de of :func:`random_scalar`."""
    sf_e, sf_de = (params.SF_e, params.SF_de) if params.fuzzy else (100.0, 5.0)
    theta = [rng.choice((0.0, rng.uniform(-4.0, 4.0))) for _ in range(4)]
    omega = [rng.choice((0.0, rng.uniform(-3.0, 3.0))) for _ in range(4)]
    theta_ref = [t + random_scalar(rng, sf_e) for t in theta]
    omega_ref = [w + random_scalar(rng, sf_de) for w in omega]
    u_eq_hat = tuple(rng.choice((0.0, rng.uniform(-500.0, 500.0))) for _ in range(4))
    return theta_ref, omega_ref, theta, omega, u_eq_hat


@pytest.mark.parametrize("name", sorted(PARAMETERS))
def test_the_compiled_law_equals_the_python_law_bit_for_bit(library, name):
    params = PARAMETERS[name]
    python, native = laws(params, library)
    rng = random.Random(f"controller-native-{name}")
    for _ in range(2000):
        assert_same(python, native, random_args(rng, params))


@pytest.mark.parametrize("name", ["fsmc-unit-scale", "fsmc-pow2"])
def test_scaled_inputs_exactly_on_and_next_to_every_triangle_boundary(library, name):
    """x = SF e on -1, -0.5, 0, 0.5, 1, their neighbours (x + 1 rounding up to 2 at 1 - 2**-53
    gives the index 4), and beyond; all pairs (x_e, x_de) over all joints."""
    params = PARAMETERS[name]
    python, native = laws(params, library)
    points = []
    for p in (-1.0, -0.5, 0.0, 0.5, 1.0):
        points += [p, math.nextafter(p, -math.inf), math.nextafter(p, math.inf)]
    points += [1.0 - 2.0 ** -53, -1.0 + 2.0 ** -53, 0.25, -0.75, 1.5, -7.0, 1e-300, -1e-300]
    assert (1.0 - 2.0 ** -53 + 1.0) * 2.0 == 4.0   # the rounding case is among them
    zero = (0.0,) * 4
    for i, xe in enumerate(points):
        for xd in points:
            e = xe / params.SF_e
            de = xd / params.SF_de
            if abs(xe) > 1e-290 and abs(xd) > 1e-290:   # (not the subnormal neighbours of 0)
                assert e * params.SF_e == xe and de * params.SF_de == xd
            theta_ref = (e, -e, e, math.nextafter(e, 0.0))
            omega_ref = (de, de, -de, de)
            assert_same(python, native, (theta_ref, omega_ref, zero, zero, (1.0, -2.0, 0.0, 3.0)))


def test_elbow_angles_and_the_nominal_mass_matrix(library):
    params = PARAMETERS["fsmc-nominal"]
    python, native = laws(params, library)
    rng = random.Random(7)
    for qb in (0.0, math.pi / 2, math.pi, -math.pi, 1e-300, 1e6, -1e12, 3.0e8):
        theta = (rng.uniform(-1, 1), qb, rng.uniform(-1, 1), -qb)
        theta_ref = tuple(t + 0.003 for t in theta)
        assert_same(python, native, (theta_ref, (0.1,) * 4, theta, (0.0,) * 4, (0.0,) * 4))


def _bad_inputs():
    """(index into the 20 inputs, value): NaN and both infinities at every input position."""
    for pos in range(20):
        for value in (math.nan, math.inf, -math.inf):
            yield pos, value


@pytest.mark.parametrize("name", ["fsmc", "smc", "fsmc-nominal"])
def test_non_finite_inputs_raise_the_python_error_with_its_message(library, name):
    python, native = laws(PARAMETERS[name], library)
    base = [0.1, 2.0, 3.0, -2.1, 0.5, -0.2, 0.1, 0.3, 0.09, 2.01, 3.005, -2.1, 0.4, -0.1, 0.1, 0.35,
            1.0, -2.0, 0.5, 0.25]
    for pos, value in _bad_inputs():
        flat = list(base)
        flat[pos] = value
        args = (flat[0:4], flat[4:8], flat[8:12], flat[12:16], tuple(flat[16:20]))
        expected = outcome(python.evaluate, *args)
        assert expected[0] != "ok", args
        assert issubclass(expected[0], ValueError)
        assert native.native.law(*args) is None
        assert outcome(native.evaluate, *args) == expected
        assert outcome(native.evaluate_flat, *args) == outcome(python.evaluate_flat, *args)


@pytest.mark.parametrize("name", ["fsmc", "smc"])
def test_range_errors_are_decided_as_python_decides_them(library, name):
    """Huge inputs: sigma**2 overflowing (OverflowError), u overflowing (the non-finite torque),
    theta overflowing e, an elbow of infinity (math domain error for SMC); wrong lengths and
    types. Each time the same outcome as Python's, whatever it is."""
    python, native = laws(PARAMETERS[name], library)
    z = (0.0,) * 4
    cases = [
        ((1e200, 0, 0, 0), z, z, z, z),
        (z, (1e160, 0, 0, 0), z, z, z),
        (z, (1e153, 0, 0, 0), z, z, z),           # sigma**2 finite, Python returns
        ((1e308, 0, 0, 0), z, (-1e308, 0, 0, 0), z, z),
        (z, z, z, z, (1e308, 1e308, 0, 0)),
        (z, z, z, z, (1.7e308, 0, 0, 0)),
        (z, z, z, z, (1e301, -1e301, 0, 0)),
        (z, (1e40, 1e40, 0, 0), z, z, z),
        (z, z, (0.0, math.inf, 0.0, 0.0), z, z),
        (z, z, z, z, (math.nan, 0, 0, 0)),
        ((0.0,) * 3, z, z, z, z),
        ((0.0,) * 5, z, z, z, z),
        (z, z, z, z, (0.0,) * 5),
        (z, z, z, ("a", 0, 0, 0), z),
        (z, z, z, (None, 0, 0, 0), z),
        ((10 ** 400, 0, 0, 0), z, z, z, z),
    ]
    for args in cases:
        expected = outcome(python.evaluate, *args)
        assert outcome(native.evaluate, *args) == expected, args
        assert outcome(native.evaluate_flat, *args) == outcome(python.evaluate_flat, *args), args
    assert outcome(python.evaluate, *cases[2])[0] == "ok"
    assert outcome(python.evaluate, *cases[0])[0] is OverflowError


def test_an_empty_output_set_raises_as_the_python_unit(library):
    """Not reachable with valid parameters (some rule always fires with strength >= 1/2, and a set
    wide enough to overflow is refused at set-up); lambda triangles of no width, in the Python unit
    and in the C model's constants, show that both decide it alike and say the same."""
    params = PARAMETERS["fsmc"]
    python, native = laws(params, library)
    empty = types.SimpleNamespace(width=(0.0,) * 5, p=(0.0,) * 5, hl2=(0.0,) * 5, hr2=(0.0,) * 5,
                                  gap=(0.0,) * 4, gap_mid=(0.0,) * 4)
    python._fuzzy._lambda_set = empty
    start = CONSTS.offset("lambda_set")
    native.native.consts[start:start + OUTPUT_SET.size] = [0.0] * OUTPUT_SET.size
    args = ((0.01,) * 4, (0.0,) * 4, (0.0,) * 4, (0.0,) * 4, (0.0,) * 4)
    expected = outcome(python.evaluate, *args)
    assert expected[0] is EmptyOutputSetError
    assert native.native.law(*args) is None
    io = (ctypes.c_double * 50)(*args[0], *args[1], *args[2], *args[3], *args[4])
    code = library.law(native.native.memory, io)
    assert native.native.explain(code, 0.0, 0.0, [0.0] * 16) == (3, f"EmptyOutputSetError: {expected[1]}")


def _double_integrator_loop(ctl: SampledController, steps: int, flat: bool):
    """A crude plant (each joint theta'' = u / 5 - 2 theta', explicit Euler) tracking sinusoids,
    the controller sampled at h = 1 ms: the trajectory of the controller's state and outputs."""
    h = 1e-3
    theta = [0.0, 2.6, 3.1, -2.6]
    omega = [0.0, 0.0, 0.0, 0.0]
    state = ControllerState()
    trace = []
    for k in range(steps):
        t = k * h
        theta_ref = [0.3 * math.sin(2.0 * t + j) + (0.0, 2.6, 3.1, -2.6)[j] for j in range(4)]
        omega_ref = [0.6 * math.cos(2.0 * t + j) for j in range(4)]
        if flat:
            values, vdot = ctl.output_flat(t, state, theta_ref, omega_ref, theta, omega)
            state = ctl.advance_flat(t, state, values, h)
            u = values[0:4]
        else:
            out, vdot = ctl.output(t, state, theta_ref, omega_ref, theta, omega)
            state = ctl.advance(t, state, out, h)
            values, u = flatten(out), out.u
        trace.append((bits(values), vdot, state))
        for j in range(4):
            alpha = u[j] / 5.0 - 2.0 * omega[j]
            theta[j] += h * omega[j]
            omega[j] += h * alpha
    return trace, theta, omega


@pytest.mark.parametrize("name", ["fsmc", "smc"])
def test_closed_loop_with_the_compiled_law_is_identical(library, name):
    params = PARAMETERS[name]
    reference = _double_integrator_loop(SampledController(params), 3000, flat=False)
    assert reference[0][-1][1] != (0.0, 0.0)   # the loop is not trivial
    assert _double_integrator_loop(SampledController(params, library), 3000, flat=False) == reference
    assert _double_integrator_loop(SampledController(params, library), 3000, flat=True) == reference
    assert _double_integrator_loop(SampledController(params), 3000, flat=True) == reference


def test_output_flat_equals_output_at_the_same_time_and_after(library):
    ctl_py, ctl_c = SampledController(PARAMETERS["fsmc"]), SampledController(PARAMETERS["fsmc"], library)
    args = ((0.1, 2.0, 3.0, -2.1), (0.5, -0.2, 0.1, 0.3), (0.09, 2.01, 3.005, -2.1), (0.4, -0.1, 0.1, 0.35))
    for state, t in ((ControllerState(), 0.0),
                     (ControllerState((1.0, -2.0, 0.5, 0.25), (0.01, 0.02), 0.5), 0.5),   # t <= previous
                     (ControllerState((1.0, -2.0, 0.5, 0.25), (0.01, 0.02), 0.499), 0.5)):
        out, vdot = ctl_py.output(t, state, *args)
        for ctl in (ctl_py, ctl_c):
            flat, vdot_flat = ctl.output_flat(t, state, *args)
            assert bits(flat) == bits(flatten(out)) and vdot_flat == vdot
            assert ctl.advance_flat(t, state, flat, 1e-3) == ctl_py.advance(t, state, out, 1e-3)
    with pytest.raises(ValueError, match="step size must be positive"):
        ctl_c.advance_flat(0.0, ControllerState(), flat, 0.0)


def test_without_a_library_the_law_is_the_python_law():
    law = SlidingModeLaw(PARAMETERS["fsmc"])
    assert law.native is None
    args = ((0.1,) * 4, (0.0,) * 4, (0.0,) * 4, (0.0,) * 4, (0.0,) * 4)
    assert law.evaluate_flat(*args) == flatten(law.evaluate(*args))


def test_find_loads_the_library_beside_the_module_once(library, tmp_path, monkeypatch):
    monkeypatch.setattr(native_module, "_found", [])
    monkeypatch.setattr(native_module, "LIBRARY", tmp_path / "libnative.so")
    assert native_module.find() is None                     # absent
    monkeypatch.setattr(native_module, "_found", [])
    (tmp_path / "libnative.so").write_bytes(b"not a shared library")
    assert native_module.find() is None                     # not loadable
    monkeypatch.setattr(native_module, "_found", [])
    (tmp_path / "libnative.so").write_bytes(library.path.read_bytes())
    found = native_module.find()
    assert isinstance(found, NativeLibrary) and native_module.find() is found
