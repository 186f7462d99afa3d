"""Shared, session-scoped results: the expensive runs are computed once."""
import functools

import pytest

from controller.sliding_mode import ControllerParameters
from controller.trajectory import TrajectoryParameters
from orchestration import reference
from plant import PlantParameters


@functools.lru_cache(maxsize=None)
def sampled_reference(controller: str, noise_std: float = 1.0, stop: float = 6.0, step: float = 1e-3):
    """The monolithic sampled reference with the defaults (cached for the session)."""
    return reference.simulate_sampled(PlantParameters(noise_std=noise_std),
                                      ControllerParameters(fuzzy=(controller == "fsmc")),
                                      TrajectoryParameters(), stop=stop, step=step)


@pytest.fixture(scope="session")
def reference_run():
    return sampled_reference


@pytest.fixture(scope="session")
def fmu_dir(tmp_path_factory):
    """The project's three FMUs, built once for the session into a temporary folder."""
    from fmus.build import build_all

    out = tmp_path_factory.mktemp("fmus")
    build_all(out)
    return out


@pytest.fixture(scope="session")
def cosimulation(fmu_dir):
    """``run(controller, noise_std=1.0, stop=6.0, step=1e-3, algorithm="gauss-seidel")``: the
    closed loop of the FMUs co-simulated by the master, every output recorded (the structured
    array of ``Execution.run``), cached for the session like :func:`sampled_reference`."""
    from orchestration.closed_loop import closed_loop
    from orchestration.execution import Execution
    from orchestration.settings import parse_settings

    cache = {}

    def run(controller: str, noise_std: float = 1.0, stop: float = 6.0, step: float = 1e-3,
            algorithm: str = "gauss-seidel"):
        key = (controller, float(noise_std), float(stop), float(step), algorithm)
        if key not in cache:
            system = closed_loop(fmu_dir, controller, parse_settings([f"plant.noise_std={float(noise_std)!r}"]))
            with Execution(system, 0.0, step, algorithm) as execution:
                cache[key] = execution.run(stop)
        return cache[key]

    return run
