"""The paper's closed loop of every kind of FMU through the master: FMI 2.0 and 3.0, pythonfmu's
(runtime python) and standalone (runtime c), and mixes of them.

The pythonfmu FMI 2.0 loop is the oracle (its own tests hold it to the sampled reference): the FMI
3.0 loop, the loops of standalone FMUs, FMI 2.0 and 3.0, and mixed loops (an FMI 3.0 controller
with FMI 2.0 plant and trajectory, a standalone plant with the pythonfmu controller and trajectory,
and others) give it bit for bit, every recorded column, both controllers, noise on, 6 s at 1 ms.
``dualarm simulate --fmi 3`` and ``--runtime c`` write the very bytes of the default.
"""
from __future__ import annotations

import zipfile

import numpy as np
import pytest

from orchestration.dualarm.cli import main
from orchestration.dualarm.closed_loop import INSTANCES, closed_loop, fmu_paths
from orchestration.dualarm.settings import parse_settings
from orchestration.master import simulate

NOISE_ON = parse_settings(["plant.noise_std=1.0"])

#: (fmi, runtime) of the loops held to the pythonfmu FMI 2.0 loop.
LOOPS = {
    "python-fmi3": (3, "python"),
    "python-fmi3-controller": ({"controller": 3}, "python"),
    "c-fmi2": (2, "c"),
    "c-fmi3": (3, "c"),
    "c-plant": (2, {"plant": "c"}),
    "c-controller-fmi3": ({"controller": 3}, {"controller": "c"}),
    "python-plant-fmi3-rest-c": ({"plant": 3}, {"controller": "c", "trajectory": "c"}),
}


def _same_columns(a: np.ndarray, b: np.ndarray) -> None:
    assert a.dtype.names == b.dtype.names and a.size == b.size
    different = [name for name in a.dtype.names if not np.array_equal(a[name], b[name])]
    assert different == []


@pytest.mark.slow
@pytest.mark.parametrize("controller", ["fsmc", "smc"])
@pytest.mark.parametrize("loop", list(LOOPS))
def test_every_kind_and_mix_of_fmus_gives_the_pythonfmu_fmi2_loop_bit_for_bit(fmu_dir, fmi3_fmus, standalone_fmus,
                                                                             cosimulation, controller, loop):
    fmi, runtime = LOOPS[loop]
    system = closed_loop(fmu_dir, controller, NOISE_ON, fmi=fmi, runtime=runtime)
    _same_columns(simulate(system, 6.0, step=1e-3, progress=False), cosimulation(controller))


def test_the_runtime_and_the_version_are_chosen_per_instance(fmu_dir, fmi3_fmus, standalone_fmus):
    paths = fmu_paths(fmu_dir, fmi={"controller": 3}, runtime={"plant": "c", "controller": "c"})
    assert {name: path.name for name, path in paths.items()} == {
        "trajectory": "LoadTrajectory.fmu", "controller": "MimoFsmcController-c-fmi3.fmu",
        "plant": "DualArmPlant-c.fmu"}
    with pytest.raises(ValueError, match="runtime must be one of 'python', 'c', got 'rust'"):
        fmu_paths(fmu_dir, runtime={"plant": "rust"})
    with pytest.raises(ValueError, match="no instance robot in the closed loop"):
        fmu_paths(fmu_dir, runtime={"robot": "c"})


def test_the_closed_loop_reads_an_fmu_file_again_once_it_is_rewritten(fmu_dir, standalone_fmus, tmp_path):
    for name, path in fmu_paths(fmu_dir).items():
        (tmp_path / path.name).write_bytes(path.read_bytes())
    first, again = closed_loop(tmp_path, "smc"), closed_loop(tmp_path, "fsmc")
    assert again.component("plant") is first.component("plant")   # described once while the files stay
    assert again.connections == first.connections and again.start_values != first.start_values
    # another plant under the same name (the standalone one: another GUID) is read as it now is
    (tmp_path / "DualArmPlant.fmu").write_bytes((fmu_dir / "DualArmPlant-c.fmu").read_bytes())
    rewritten = closed_loop(tmp_path, "smc").component("plant")
    assert rewritten.model_description.guid != first.component("plant").model_description.guid
    assert rewritten.model_description.guid == closed_loop(fmu_dir, "smc", runtime="c").component(
        "plant").model_description.guid


def test_a_missing_standalone_fmu_is_named_with_the_command_that_builds_it(tmp_path):
    with pytest.raises(FileNotFoundError, match=rf"DualArmPlant-c-fmi3\.fmu .*`dualarm build --fmi both --runtime both "
                                                rf"--out {tmp_path}`"):
        closed_loop(tmp_path, fmi=3, runtime="c")


@pytest.mark.slow
def test_dualarm_simulate_runtime_c_writes_the_pythonfmu_csv_bit_for_bit(fmu_dir, standalone_fmus, tmp_path):
    for runtime in ("python", "c"):
        assert main(["simulate", "--fmus", str(fmu_dir), "--runtime", runtime, "--controller", "both",
                     "--out", str(tmp_path / runtime)]) == 0
    for controller in ("fsmc", "smc"):
        assert (tmp_path / "c" / f"{controller}.csv").read_bytes() == \
            (tmp_path / "python" / f"{controller}.csv").read_bytes()


def test_dualarm_simulate_runtime_c_builds_the_standalone_fmus(tmp_path, capsys):
    assert main(["simulate", "--runtime", "c", "--fmi", "3", "--controller", "smc", "--stop", "0.05",
                 "--out", str(tmp_path)]) == 0
    assert sorted(p.name for p in (tmp_path / "fmus").glob("*.fmu")) == sorted(
        f"{model}-c-fmi3.fmu" for model in INSTANCES.values())
    assert (tmp_path / "smc.csv").is_file()


def test_dualarm_export_ssp_runtime_c_packs_the_standalone_fmus(fmu_dir, standalone_fmus, tmp_path):
    path = tmp_path / "loop.ssp"
    assert main(["export-ssp", "--fmus", str(fmu_dir), "--runtime", "c", "--out", str(path)]) == 0
    assert sorted(n for n in zipfile.ZipFile(path).namelist() if n.endswith(".fmu")) == [
        f"resources/{name}-c.fmu" for name in ("DualArmPlant", "LoadTrajectory", "MimoFsmcController")]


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
