"""The reliability catalogue, part 3: runs repeated, many Executions in one process, memory errors.

Smaller counts than the targets (300 CLI runs without an abort, 3,000 Executions with RSS growth
under 100 MiB), which ``benchmarks/bench_reliability.py`` checks at full size with the same code.
"""
from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from external import require_or_skip

ROOT = Path(__file__).resolve().parents[2]
BENCH = ROOT / "benchmarks" / "bench_reliability.py"

pytestmark = pytest.mark.slow


def _bench(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(BENCH), *args], capture_output=True, text=True, timeout=1800)


def test_many_executions_in_one_process_neither_leak_mappings_nor_memory():
    process = _bench("--cli-runs", "0", "--executions", "150", "--max-rss-growth", "15")
    assert process.returncode == 0, process.stdout + process.stderr
    rows = re.findall(r"^\s+(\d+)\s+([\d.]+)\s+(\d+)\s+(\d+)\s+(\d+)", process.stdout, re.M)
    assert [int(r[0]) for r in rows] == [1, 10, 100, 150]
    mappings = [int(r[2]) for r in rows]
    # A leak maps its libraries again per Execution (39 mappings each before issue 9); the
    # allocator may add an arena or two once, which is no leak.
    assert max(mappings) - min(mappings) <= 10, mappings
    assert len({r[3] for r in rows}) == 1   # sys.path


def test_repeated_command_line_runs_all_exit_cleanly():
    process = _bench("--cli-runs", "4", "--executions", "0")
    assert process.returncode == 0, process.stdout + process.stderr
    assert "aborts at exit: 0" in process.stdout


SCRIPT = """
import sys
from fmpy import simulate_fmu
simulate_fmu(sys.argv[1], stop_time=0.05, step_size=0.01)
"""


def test_no_memory_error_in_the_fmu_binaries_up_to_the_exit_of_the_process(fmu_dir, tmp_path):
    """pythonfmu's library released a freed block at exit (the abort of issue 9): valgrind sees
    every invalid read, write or free, in the shim and in pythonfmu's library, to the end."""
    if shutil.which("valgrind") is None:
        require_or_skip("valgrind is not installed (Debian: apt-get install valgrind)")
    log = tmp_path / "valgrind.log"
    process = subprocess.run(
        ["valgrind", "--error-limit=no", f"--log-file={log}", sys.executable, "-c", SCRIPT,
         str(Path(fmu_dir) / "LoadTrajectory.fmu")],
        capture_output=True, text=True, timeout=1200, env={**os.environ, "OPENBLAS_NUM_THREADS": "1"})
    assert process.returncode == 0, process.stderr
    records = re.split(r"\n==\d+== \n", log.read_text())
    ours = [r for r in records if re.search(r"Invalid|uninitialised|free'd", r)
            and ("libpythonfmu-export" in r or "/binaries/linux64/" in r)]
    assert ours == [], "\n\n".join(ours)
