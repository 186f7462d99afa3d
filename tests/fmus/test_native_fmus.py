"""FMUs with their compiled twins (the default build) against the pure-Python build.

Where the build finds no C compiler the FMUs carry no ``lib*.so`` and run in Python; both builds
must give the same co-simulation bit for bit, and both must be real (the native build carries its
libraries, the pure build none).
"""
from __future__ import annotations

import zipfile

import numpy as np
import pytest

from fmus.build import build_all
from fmus.build.native import compiler, native_supported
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
        pytest.skip("no C compiler here: every build is pure Python")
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
