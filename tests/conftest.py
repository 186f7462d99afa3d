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
