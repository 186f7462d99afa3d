"""The plant's compiled hot path (plant/native.c, dynamics.c) against its Python twin: bit for bit (the C
model's contract and its failures: tests/fmus/test_plant_c.py)."""
from __future__ import annotations


import numpy as np
import pytest

from controller.sampled import ControllerState, SampledController
from controller.sliding_mode import ControllerParameters
from controller.trajectory import Trajectory, TrajectoryParameters
from plant import native
from plant.dynamics import ForceSolveError
from plant.model import DualArmModel
from plant.parameters import PlantParameters
from twins import compiled_twin


@pytest.fixture(scope="module")
def library(tmp_path_factory) -> native.NativeLibrary:
    return compiled_twin(native, tmp_path_factory, "no C compiler here: the plant runs its Python path only")


def _closed_loop(model: DualArmModel, steps: int, h: float = 1e-3):
    """The plant under the sampled controller tracking the reference: its states."""
    trajectory = Trajectory(TrajectoryParameters())
    controller = SampledController(ControllerParameters())
    state, cstate, t, states = model.initial_state(), ControllerState(), 0.0, []
    for k in range(steps):
        r = trajectory.evaluate(t)
        out, _ = controller.output(t, cstate, r.theta, r.omega, state.x[:4], state.x[4:])
        state = model.step(t, state, out.u, r.grip, h)
        cstate = controller.advance(t, cstate, out, h)
        t = (k + 1) * h
        states.append(state)
    return states


@pytest.mark.parametrize("params", [
    PlantParameters(),                                                   # noise, load change at 3 s
    PlantParameters(noise_std=0.0, mu=0.6, load_mass_final=0.5, max_substep=1e-3),
    PlantParameters(b=(0.1, 0.2, 0.1, 0.2), load_mass_initial=2.0, load_mass_change_time=1.5),
], ids=["default", "no-noise-one-substep", "friction"])
def test_the_closed_loop_is_the_same_bit_for_bit(library, params):
    python, compiled = _closed_loop(DualArmModel(params), 3200), _closed_loop(DualArmModel(params, library), 3200)
    assert python == compiled   # every state: angles, rates, forces, grip, load position


def test_a_failed_force_solve_raises_the_python_message(library):
    """tests/plant/test_dynamics.py's pose where the implicit equation has no solution."""
    params = PlantParameters(load_mass_initial=2.0, noise_std=0.0)
    x = (-0.0814, 2.5297, 3.2228, -2.5298, -0.087, -0.096, 0.086, 0.094)
    messages = []
    for model in (DualArmModel(params), DualArmModel(params, library)):
        with pytest.raises(ForceSolveError) as caught:
            model.step(0.0, model.initial_state()._replace(x=x), (1.0,) * 4, True, 1e-3)
        messages.append(str(caught.value))
    assert messages[0] == messages[1] and "did not converge" in messages[0]


def test_a_library_of_other_layouts_is_refused(library, monkeypatch):
    """The library reports the checksum of its generated header; a module with other layouts
    (here one field more in the state) refuses it."""
    monkeypatch.setattr(native, "STATE", native.Layout(*native.STATE.fields, ("extra", 1)))
    with pytest.raises(ValueError, match="its layouts are not those of plant.native"):
        native.NativeLibrary(library.path)


def test_without_the_library_beside_it_the_plant_runs_in_python(monkeypatch, tmp_path):
    monkeypatch.setattr(native, "LIBRARY", tmp_path / "libnative.so")
    monkeypatch.setattr(native, "_found", [])
    assert native.find() is None
    assert DualArmModel(PlantParameters(), native.find()).native is None


def test_random_states_give_the_same_forces_and_pieces(library):
    """Many states near the reference, loaded: Python's x ** 2 is libm's pow, not x * x (they
    differ in the last bit for about one x in a thousand), and so must the compiled code be."""
    rng = np.random.default_rng(7)
    trajectory = Trajectory(TrajectoryParameters())
    params = PlantParameters()
    python, compiled = DualArmModel(params), DualArmModel(params, library)
    for _ in range(1500):
        ref = trajectory.evaluate(rng.uniform(2.0, 6.0))
        x = (*(np.array(ref.theta) + rng.normal(0, 0.01, 4)), *(np.array(ref.omega) + rng.normal(0, 0.1, 4)))
        x = tuple(float(v) for v in x)
        tau = tuple(float(v) for v in rng.uniform(-50, 50, 4))
        mass = float(rng.uniform(0.5, 3.0))
        assert python.forces(x, tau, mass) == compiled.forces(x, tau, mass)
        assert python.rk4_piece(x, tau, mass, 2.0, 2.001) == compiled.rk4_piece(x, tau, mass, 2.0, 2.001)
