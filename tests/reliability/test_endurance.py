"""The reliability catalogue, part 3: runs repeated, many Executions in one process, memory errors.

Smaller counts than the targets (300 CLI runs without an abort, 3,000 Executions with RSS growth
under 100 MiB), which ``benchmarks/bench_reliability.py`` checks at full size with the same code.
The FMI 3.0 cases run the benchmark's Executions on the FMI 3.0 closed loop (its ``closed_loop``
given ``fmi=3``), the master's command line on the FMI 3.0 SSP, and valgrind on an FMI 3.0 FMU.
"""
from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

from external import require_or_skip

ROOT = Path(__file__).resolve().parents[2]
BENCH = ROOT / "benchmarks" / "bench_reliability.py"

pytestmark = pytest.mark.slow


#: Every part of bench_reliability.py off: a test turns on the one it runs (argparse: the last value wins).
NO_PARTS = ("--cli-runs", "0", "--executions", "0", "--long-steps", "0", "--write-rows", "0", "--isolate-steps", "0")


def _bench(*parts: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(BENCH), *NO_PARTS, *parts], capture_output=True, text=True,
                          timeout=1800)


#: The benchmark's Executions in a process of their own, on the FMUs of a version in a folder.
EXECUTIONS = """
import functools, sys
from pathlib import Path
sys.path.insert(0, sys.argv[1])
import bench_reliability as bench
bench.closed_loop = functools.partial(bench.closed_loop, fmi=int(sys.argv[3]))
sys.exit(0 if bench.executions(Path(sys.argv[2]), int(sys.argv[4]), float(sys.argv[5])) else 1)
"""


def _executions(fmu_dir: Path, fmi: int, count: int, max_rss_growth: float) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", EXECUTIONS, str(BENCH.parent), str(fmu_dir), str(fmi), str(count),
                           str(max_rss_growth)], capture_output=True, text=True, timeout=600, cwd=ROOT)


def _check_executions(process: subprocess.CompletedProcess, checkpoints: list[int]) -> None:
    assert process.returncode == 0, process.stdout + process.stderr
    rows = re.findall(r"^\s+(\d+)\s+([\d.]+)\s+(\d+)\s+(\d+)\s+(\d+)", process.stdout, re.M)
    assert [int(r[0]) for r in rows] == checkpoints
    mappings = [int(r[2]) for r in rows]
    # A leak maps its libraries again per Execution (39 mappings each before issue 9); the
    # allocator may add an arena or two once, which is no leak.
    assert max(mappings) - min(mappings) <= 10, mappings
    assert len({r[3] for r in rows}) == 1   # sys.path


def test_many_executions_in_one_process_neither_leak_mappings_nor_memory():
    _check_executions(_bench("--executions", "150", "--max-rss-growth", "15"), [1, 10, 100, 150])


def test_many_fmi3_executions_in_one_process_neither_leak_mappings_nor_memory(fmi3_fmus):
    fmu_dir = fmi3_fmus["DualArmPlant"].parent
    _check_executions(_executions(fmu_dir, 3, 150, 15.0), [1, 10, 100, 150])


def test_repeated_command_line_runs_all_exit_cleanly():
    process = _bench("--cli-runs", "4")
    assert process.returncode == 0, process.stdout + process.stderr
    assert "aborts at exit: 0" in process.stdout


def test_repeated_fmi3_command_line_runs_all_exit_cleanly(fmi3_fmus, tmp_path):
    """The master's command line on the FMI 3.0 closed loop (``dualarm simulate`` runs FMI 2.0)."""
    from orchestration.dualarm.export import export_ssp

    ssp = export_ssp(tmp_path / "closed_loop3.ssp", fmi3_fmus["DualArmPlant"].parent, "fsmc", fmi=3)

    def one(i: int) -> subprocess.CompletedProcess:
        return subprocess.run([sys.executable, "-m", "orchestration.master", str(ssp), "--stop", "0.2",
                               "--out", str(tmp_path / f"r{i}.csv")], capture_output=True, text=True, cwd=ROOT,
                              timeout=300)

    with ThreadPoolExecutor(max_workers=2) as pool:
        runs = list(pool.map(one, range(4)))
    assert [run.returncode for run in runs] == [0] * 4, [run.stderr[-2000:] for run in runs if run.returncode]
    assert sorted(p.name for p in tmp_path.glob("r*.csv")) == [f"r{i}.csv" for i in range(4)]


SCRIPT = """
import sys
from fmpy import simulate_fmu
simulate_fmu(sys.argv[1], stop_time=0.05, step_size=0.01)
"""

CLOSED_LOOP = """
import sys
from orchestration.dualarm.closed_loop import closed_loop
from orchestration.dualarm.settings import parse_settings
from orchestration.master import Execution, TimeSeriesRecorder
settings = parse_settings(["plant.noise_period=2e-6"])   # a new noise chunk every eighth step
with Execution(closed_loop(sys.argv[1], "fsmc", settings), 0.0, 1e-3, observers=[TimeSeriesRecorder()]) as run:
    run.run(0.02)
from fmpy import extract, read_model_description   # an FMU state taken and restored, steps of other sizes
from fmpy.fmi2 import FMU2Slave
path = sys.argv[1] + "/DualArmPlant.fmu"
md = read_model_description(path)
plant = FMU2Slave(guid=md.guid, unzipDirectory=extract(path), modelIdentifier="DualArmPlant", instanceName="p")
plant.instantiate()
plant.setupExperiment(startTime=0.0)
plant.enterInitializationMode()
plant.exitInitializationMode()
state = plant.getFMUstate()
for _ in range(2):
    t = 0.0
    for h in (1e-3, 5e-4, 2.5e-3):
        plant.doStep(t, h)
        t += h
    plant.setFMUstate(state)
plant.freeFMUstate(state)
plant.terminate()
plant.freeInstance()
"""


def _valgrind(fmu: Path, log: Path, script: str = "") -> list[str]:
    """Run ``fmu`` (``script``: a folder of FMUs, with that script) under valgrind to the exit of
    the process; the records of invalid accesses in the FMUs' binaries (the shim, the export
    library, the models' compiled libraries in resources/)."""
    if shutil.which("valgrind") is None:
        require_or_skip("valgrind is not installed (Debian: apt-get install valgrind)")
    process = subprocess.run(
        ["valgrind", "--error-limit=no", f"--log-file={log}", sys.executable, "-c", script or SCRIPT, str(fmu)],
        capture_output=True, text=True, timeout=1200, cwd=ROOT, env={**os.environ, "OPENBLAS_NUM_THREADS": "1"})
    assert process.returncode == 0, process.stderr
    records = re.split(r"\n==\d+== \n", log.read_text())
    return [r for r in records if re.search(r"Invalid|uninitialised|free'd", r)
            and ("libpythonfmu-export" in r or re.search(r"/(binaries/(linux64|x86_64-linux)|resources)/", r))]


def test_no_memory_error_in_the_fmu_binaries_up_to_the_exit_of_the_process(fmu_dir, tmp_path):
    """pythonfmu's library released a freed block at exit (the abort of issue 9): valgrind sees
    every invalid read, write or free, in the shim and in pythonfmu's library, to the end."""
    ours = _valgrind(Path(fmu_dir) / "LoadTrajectory.fmu", tmp_path / "valgrind.log")
    assert ours == [], "\n\n".join(ours)


def test_no_memory_error_in_the_closed_loop_stepped_in_c(fmu_dir, tmp_path):
    """The three FMUs' models stepped and read by their entry points (the compiled steps, their
    state in their C models, the noise rows computed there), and a plant's FMU state taken
    and restored between steps of several sizes."""
    ours = _valgrind(Path(fmu_dir), tmp_path / "valgrind.log", CLOSED_LOOP)
    assert ours == [], "\n\n".join(ours)


def test_no_memory_error_in_the_fmi3_fmu_binaries_up_to_the_exit_of_the_process(fmi3_fmus, tmp_path):
    """The same for a project FMU built for FMI 3.0 (the shim3 and pythonfmu3's library)."""
    ours = _valgrind(fmi3_fmus["LoadTrajectory"], tmp_path / "valgrind.log")
    assert ours == [], "\n\n".join(ours)
