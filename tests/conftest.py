"""Shared, session-scoped results: the expensive runs are computed once."""
import functools
import signal

import pytest

from controller.sliding_mode import ControllerParameters
from controller.trajectory import TrajectoryParameters
from orchestration.dualarm import monolithic
from plant.parameters import PlantParameters


@pytest.fixture(scope="session", autouse=True)
def ctrl_c_reaches_python():
    """A test suite started in the background of a non-interactive shell inherits SIGINT
    ignored, and Python then leaves it so: the Ctrl-C tests (in this process and in the
    command lines they start, which inherit the disposition) need Python's default handler."""
    if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)
        yield
        signal.signal(signal.SIGINT, signal.SIG_IGN)
    else:
        yield


@functools.lru_cache(maxsize=None)
def sampled_reference(controller: str, noise_std: float = 1.0, stop: float = 6.0, step: float = 1e-3):
    """The monolithic sampled reference with the defaults (cached for the session)."""
    return monolithic.simulate_sampled(PlantParameters(noise_std=noise_std),
                                       ControllerParameters(fuzzy=(controller == "fsmc")),
                                       TrajectoryParameters(), stop=stop, step=step)


@pytest.fixture(scope="session")
def reference_run():
    return sampled_reference


@pytest.fixture(scope="session")
def fmu_dir(tmp_path_factory):
    """The project's three FMUs, built once for the session into a temporary folder."""
    from fmus.packaging import build_all

    out = tmp_path_factory.mktemp("fmus")
    build_all(out)
    return out


@pytest.fixture(scope="session")
def fmi3_fmus(fmu_dir):
    """The three FMUs as FMI 3.0 FMUs (``NAME-fmi3.fmu``), built once for the session beside the
    FMI 2.0 ones in ``fmu_dir`` (so that mixed closed loops find both): name -> .fmu."""
    from fmus.packaging import build_all

    return build_all(fmu_dir, fmi=3)


@pytest.fixture(scope="session")
def standalone_fmus(fmu_dir):
    """The three FMUs as standalone FMUs (runtime c, ``NAME-c.fmu``, ``NAME-c-fmi3.fmu``), both FMI
    versions, built once for the session beside the pythonfmu ones in ``fmu_dir`` (the four kinds
    of a model sit in one folder): (name, fmi) -> .fmu."""
    from fmus.packaging import build_all

    return {(name, fmi): path for fmi in (2, 3) for name, path in build_all(fmu_dir, fmi=fmi, runtime="c").items()}


@pytest.fixture(scope="session")
def cosimulation(fmu_dir):
    """``run(controller, noise_std=1.0, stop=6.0, step=1e-3, algorithm="gauss-seidel")``: the
    closed loop of the FMUs co-simulated by the master, every output recorded (the recorder's
    structured array), cached for the session like :func:`sampled_reference`."""
    from orchestration.dualarm.closed_loop import closed_loop
    from orchestration.dualarm.settings import parse_settings
    from orchestration.master import simulate

    cache = {}

    def run(controller: str, noise_std: float = 1.0, stop: float = 6.0, step: float = 1e-3,
            algorithm: str = "gauss-seidel"):
        key = (controller, float(noise_std), float(stop), float(step), algorithm)
        if key not in cache:
            system = closed_loop(fmu_dir, controller, parse_settings([f"plant.noise_std={float(noise_std)!r}"]))
            cache[key] = simulate(system, stop, step=step, algorithm=algorithm, progress=False)
        return cache[key]

    return run


@pytest.fixture(scope="session")
def tiny_fmus(tmp_path_factory):
    """The tiny FMUs (tests/tiny_fmus), built once for the session."""
    from tiny_fmus import build_tiny_fmus

    return build_tiny_fmus(tmp_path_factory.mktemp("tiny_fmus"))


@pytest.fixture(scope="session")
def tiny_ssp(tiny_fmus, tmp_path_factory):
    """The tiny chain as an .ssp whose DefaultExperiment runs from 0 to 0.5 s."""
    from orchestration.master import write_ssp
    from tiny_fmus import chain

    return write_ssp(chain(tiny_fmus), tmp_path_factory.mktemp("ssp") / "chain.ssp", default_experiment=(0.0, 0.5))
