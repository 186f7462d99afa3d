"""The paper's closed loop of FMI 3.0 FMUs, and of FMI 3.0 and 2.0 FMUs mixed, through the master.

The FMI 2.0 loop is the oracle (its own tests hold it to the sampled reference): the FMI 3.0
loop and a mixed loop (FMI 3.0 controller, FMI 2.0 plant and trajectory) give it bit for bit,
every recorded column, both controllers, noise on, 6 s at 1 ms.
"""
from __future__ import annotations

import numpy as np
import pytest

from orchestration.dualarm.cli import main
from orchestration.dualarm.closed_loop import closed_loop
from orchestration.dualarm.settings import parse_settings
from orchestration.master import simulate

NOISE_ON = parse_settings(["plant.noise_std=1.0"])


def _same_columns(a: np.ndarray, b: np.ndarray) -> None:
    assert a.dtype.names == b.dtype.names and a.size == b.size
    different = [name for name in a.dtype.names if not np.array_equal(a[name], b[name])]
    assert different == []


@pytest.mark.slow
@pytest.mark.parametrize("controller", ["fsmc", "smc"])
@pytest.mark.parametrize("fmi", [3, {"controller": 3}], ids=["all-fmi3", "fmi3-controller"])
def test_an_fmi3_or_mixed_loop_equals_the_fmi2_loop_bit_for_bit(fmu_dir, fmi3_fmus, cosimulation, controller, fmi):
    result = simulate(closed_loop(fmu_dir, controller, NOISE_ON, fmi=fmi), 6.0, step=1e-3, progress=False)
    _same_columns(result, cosimulation(controller))


def test_dualarm_build_fmi_both_writes_both_versions(tmp_path, capsys):
    assert main(["build", "--fmi", "both", "--out", str(tmp_path)]) == 0
    assert sorted(p.name for p in tmp_path.glob("*.fmu")) == sorted(
        f"{name}{suffix}.fmu" for name in ("DualArmPlant", "MimoFsmcController", "LoadTrajectory")
        for suffix in ("", "-fmi3"))


def test_a_missing_fmi3_fmu_is_named_with_the_build_command(tmp_path):
    with pytest.raises(FileNotFoundError, match=r"DualArmPlant-fmi3\.fmu .*`dualarm build --fmi both --out "):
        closed_loop(tmp_path, fmi=3)


@pytest.mark.slow
def test_dualarm_simulate_fmi3_writes_the_fmi2_csv_bit_for_bit(fmu_dir, fmi3_fmus, tmp_path):
    for fmi in ("2", "3"):
        assert main(["simulate", "--fmus", str(fmu_dir), "--fmi", fmi, "--controller", "smc", "--stop", "0.5",
                     "--out", str(tmp_path / fmi)]) == 0
    assert (tmp_path / "3" / "smc.csv").read_bytes() == (tmp_path / "2" / "smc.csv").read_bytes()


def test_dualarm_export_ssp_fmi3_packs_the_fmi3_fmus(fmu_dir, fmi3_fmus, tmp_path):
    import zipfile

    path = tmp_path / "loop.ssp"
    assert main(["export-ssp", "--fmus", str(fmu_dir), "--fmi", "3", "--out", str(path)]) == 0
    assert sorted(n for n in zipfile.ZipFile(path).namelist() if n.endswith(".fmu")) == [
        f"resources/{name}-fmi3.fmu" for name in ("DualArmPlant", "LoadTrajectory", "MimoFsmcController")]
