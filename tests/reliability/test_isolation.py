"""FMUs out of process (issue 20, item 2): a misbehaving FMU (tests/tiny_fmus/c/faulty.c) under
``--isolate`` is an error naming it, the call, the time and how its process ended; the rows are
kept, nothing extracted is left, the exit status is not 0. Without ``--isolate`` the FMU takes
the master with it, and the next run removes what it left extracted. Isolated runs give the
in-process numbers bit for bit."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from tiny_fmus.c_fmu import build_c_fmu, coupled_pair, require_c_compiler
from tiny_fmus.faulty_fmu import FAULTS, build_faulty_fmu

from orchestration.dualarm.closed_loop import closed_loop
from orchestration.master import CosimulationError, Execution, System, TimeSeriesRecorder, read_csv, write_ssp
from orchestration.master.archives import OWNER_FILE

ROOT = Path(__file__).resolve().parents[2]
STEP, FAULT_TIME = 0.01, 0.5
#: The rows before the step that reaches fault_time: t = 0, 0.01, ..., 0.49.
ROWS_BEFORE = 50
#: fault -> what the error says of it.
ENDINGS = {"segfault": "killed by SIGSEGV", "abort": "killed by SIGABRT", "exit": "exiting with status 0",
           "stack overflow": "killed by SIGSEGV", "busy loop": "no return within the step timeout of 2 s",
           "huge message": "status 3 (error)"}


@pytest.fixture(scope="module")
def faulty_ssp(tmp_path_factory):
    """An .ssp of one Faulty instance named ``faulty``."""
    require_c_compiler("the faulty FMU")
    folder = tmp_path_factory.mktemp("faulty")
    system = System("faulty")
    system.add_instance("faulty", build_faulty_fmu(folder))
    return write_ssp(system, folder / "faulty.ssp")


def _cosim(ssp: Path, tmp: Path, fault: str, *options: str, wait: bool = True, step: float = STEP):
    """``python -m orchestration.master`` on the faulty system, its TMPDIR ``tmp/t``."""
    (tmp / "t").mkdir(exist_ok=True)
    command = [sys.executable, "-m", "orchestration.master", str(ssp), "--stop", "1", "--step", str(step),
               "--set", f"faulty.fault={FAULTS[fault]}", "--set", f"faulty.fault_time={FAULT_TIME}",
               "--out", str(tmp / "run.csv"), *options]
    environment = {**os.environ, "TMPDIR": str(tmp / "t"), "PYTHONPATH": str(ROOT)}
    if not wait:
        return subprocess.Popen(command, env=environment, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    return subprocess.run(command, env=environment, capture_output=True, text=True, timeout=120)


def _extractions(tmp: Path) -> list[Path]:
    return [p for p in (tmp / "t").iterdir() if (p / OWNER_FILE).exists()]


def _partial_rows(tmp: Path) -> np.ndarray:
    partial = tmp / "run.partial.csv"
    assert partial.is_file(), "no partial result file"
    return read_csv(partial)


@pytest.mark.parametrize("fault", sorted(ENDINGS))
def test_a_fault_under_isolate_is_an_error_that_keeps_the_rows(faulty_ssp, tmp_path, fault):
    run = _cosim(faulty_ssp, tmp_path, fault, "--isolate", "--step-timeout", "2")
    assert run.returncode == 2, run.stderr
    error = run.stderr.strip().splitlines()[-1] if fault != "huge message" else run.stderr
    assert "instance 'faulty': fmi2DoStep failed at t=0.49" in error
    assert ENDINGS[fault] in error
    assert len(run.stderr) < 20_000   # a huge message is cut
    rows = _partial_rows(tmp_path)
    assert rows.size == ROWS_BEFORE
    np.testing.assert_allclose(rows["faulty.y"], rows["time"], rtol=0, atol=1e-12)
    assert not (tmp_path / "run.csv").exists()
    assert _extractions(tmp_path) == []


def test_sigterm_stops_a_busy_looping_isolated_fmu_at_once(faulty_ssp, tmp_path):
    process = _cosim(faulty_ssp, tmp_path, "busy loop", "--isolate", wait=False)
    try:
        time.sleep(3)   # loading and 49 steps take well under a second: it is in the busy loop
        assert process.poll() is None, process.communicate()
        sent = time.monotonic()
        process.send_signal(signal.SIGTERM)
        _, stderr = process.communicate(timeout=5)
    finally:
        process.kill()
    assert time.monotonic() - sent < 5
    assert process.returncode == 128 + signal.SIGTERM, stderr
    assert "interrupted by SIGTERM" in stderr
    assert _partial_rows(tmp_path).size == ROWS_BEFORE
    assert _extractions(tmp_path) == []


def test_the_next_run_removes_what_a_crashed_run_left_extracted(faulty_ssp, tmp_path):
    crashed = _cosim(faulty_ssp, tmp_path, "segfault")
    assert crashed.returncode == -signal.SIGSEGV
    left = _extractions(tmp_path)
    assert left, "the crashed run left no extraction folder to clean up: the test shows nothing"
    fine = _cosim(faulty_ssp, tmp_path, "none")
    assert fine.returncode == 0, fine.stderr
    assert _extractions(tmp_path) == []


@pytest.mark.parametrize("fault", ["segfault", "abort", "exit", "stack overflow"])
def test_an_fmu_that_takes_the_master_down_leaves_its_rows(faulty_ssp, tmp_path, fault):
    """Streamed rows reach the disk at least every 10,000 rows: of the 50,000 before the fault,
    at least 40,000 are in the file (however fast the machine, whatever the flush by time)."""
    run = _cosim(faulty_ssp, tmp_path, fault, step=1e-5)
    assert run.returncode == (0 if fault == "exit" else -signal.SIGABRT if fault == "abort" else -signal.SIGSEGV)
    rows = _partial_rows(tmp_path)
    assert 40_000 <= rows.size <= 50_000
    np.testing.assert_allclose(rows["faulty.y"], rows["time"], rtol=0, atol=1e-12)


def test_a_huge_message_is_cut_in_the_masters_process_too(faulty_ssp, tmp_path):
    run = _cosim(faulty_ssp, tmp_path, "huge message")
    assert run.returncode == 2
    assert "instance 'faulty': fmi2DoStep failed at t=0.49 with status 3 (error)" in run.stderr
    assert "xxxxxxxx" in run.stderr and len(run.stderr) < 20_000   # (fmpy's logger proxy keeps ~2 KB of it)
    assert _partial_rows(tmp_path).size == ROWS_BEFORE


def test_isolate_names_instances_of_the_system(faulty_ssp, tmp_path):
    from orchestration.master import read_ssp

    system = read_ssp(faulty_ssp)
    with pytest.raises(ValueError, match="isolate names no instance 'plant'"):
        Execution(system, isolate={"plant"})
    with pytest.raises(ValueError, match="step_timeout .* isolate them too"):
        Execution(system, step_timeout=1.0)
    run = _cosim(faulty_ssp, tmp_path, "none", "--step-timeout", "1")
    assert run.returncode == 2 and "--step-timeout bounds the steps of FMUs out of process" in run.stderr


def _recorded(system: System, **options) -> np.ndarray:
    recorder = TimeSeriesRecorder()
    with Execution(system, 0.0, 1e-3, observers=[recorder], stop=0.3, **options) as execution:
        execution.run(0.3)
    return recorder.result()


@pytest.mark.parametrize("fmi", [2, 3])
@pytest.mark.parametrize("runtime", ["python", "c"])
def test_isolated_closed_loop_is_bit_for_bit_the_in_process_one(fmu_dir, fmi3_fmus, standalone_fmus, runtime, fmi):
    system = closed_loop(fmu_dir, runtime=runtime, fmi=fmi)
    in_process = _recorded(system)
    assert in_process.size == 301
    # timed: every call waited for; untimed: consecutive gets of isolated FMUs pipelined
    for isolate, timing in ((True, False), ({"plant"}, False), (True, True)):
        isolated = _recorded(system, isolate=isolate, timing=timing)
        assert isolated.dtype == in_process.dtype
        assert isolated.tobytes() == in_process.tobytes(), f"isolate={isolate}, timing={timing}"


def test_dualarm_simulate_isolate_writes_the_in_process_numbers(fmu_dir, tmp_path):
    from orchestration.dualarm.cli import main

    assert main(["simulate", "--isolate", "--step-timeout", "60", "--fmus", str(fmu_dir), "--stop", "0.05",
                 "--out", str(tmp_path)]) == 0
    written = read_csv(tmp_path / "fsmc.csv")
    recorder = TimeSeriesRecorder()
    with Execution(closed_loop(fmu_dir), 0.0, 1e-3, observers=[recorder], stop=0.05) as execution:
        execution.run(0.05)
    expected = recorder.result()
    assert written.size == expected.size == 51
    for name in expected.dtype.names:
        assert np.array_equal(written[name], expected[name].astype(np.float64)), name


def test_isolated_error_controlled_steps_roll_the_fmu_states_back(tmp_path):
    """The FMU state calls (fmi2GetFMUstate, Set, Free) through the proxy, with the C FMU."""
    require_c_compiler("the C FMU")
    system, _, _ = coupled_pair(build_c_fmu(tmp_path))

    def run(**options):
        recorder = TimeSeriesRecorder()
        with Execution(system, 0.0, 0.01, observers=[recorder], tolerance=1e-4, **options) as execution:
            execution.run(1.0)
            accepted = execution.stepper.accepted
        return recorder.result(), accepted

    (in_process, steps), (isolated, isolated_steps) = run(), run(isolate=True)
    assert steps > 5 and isolated_steps == steps
    assert isolated.tobytes() == in_process.tobytes()


def test_an_isolated_fmu_ends_the_simulation_as_in_process(tmp_path):
    """A discarded fmi2DoStep with fmi2Terminated (TinyLinear's stop_at) through the proxy."""
    require_c_compiler("the C FMU")
    system, _, _ = coupled_pair(build_c_fmu(tmp_path))
    system.set_start("q.stop_at", 0.255)

    def run(**options):
        recorder = TimeSeriesRecorder()
        with Execution(system, 0.0, 0.01, observers=[recorder], **options) as execution:
            execution.run(1.0)
            return recorder.result(), execution.ended_by, execution.time

    in_process, isolated = run(), run(isolate=True, step_timeout=5.0)
    assert in_process[1:] == isolated[1:] == ("q", pytest.approx(0.25))
    assert isolated[0].tobytes() == in_process[0].tobytes()


def test_an_isolated_fault_in_python_names_the_instance_and_how_it_ended(faulty_ssp):
    from orchestration.master import read_ssp

    system = read_ssp(faulty_ssp)
    system.set_start("faulty.fault", FAULTS["abort"])
    recorder = TimeSeriesRecorder()
    with pytest.raises(CosimulationError) as caught:
        with Execution(system, 0.0, STEP, observers=[recorder], isolate=True) as execution:
            execution.run(1.0)
    error = caught.value
    assert (error.instance, error.function, error.time) == ("faulty", "fmi2DoStep", pytest.approx(0.49))
    assert "killed by SIGABRT (6)" in str(error)
    assert len(recorder) == ROWS_BEFORE


def test_an_fmu_its_process_cannot_load_is_an_error_and_leaves_no_process(faulty_ssp, tmp_path):
    import zipfile

    from orchestration.master import read_ssp

    folder = tmp_path / "no-binary"
    packed = read_ssp(faulty_ssp)   # (its FMU lives as long as the system)
    with zipfile.ZipFile(packed.component("faulty").fmu_path) as archive:
        archive.extract("modelDescription.xml", folder)
    system = System("broken")
    system.add_instance("faulty", folder)
    before = set(_children())
    with pytest.raises(CosimulationError, match="instance 'faulty': loading the FMU failed .*Cannot find shared library"):
        Execution(system, isolate=True).initialize()
    assert set(_children()) == before


def _children() -> list[int]:
    """The pids of this process's children that are proxies of isolated FMUs."""
    found = []
    for entry in Path("/proc").iterdir():
        try:
            if entry.name.isdigit() and int((entry / "stat").read_text().rsplit(")", 1)[1].split()[1]) == os.getpid() \
                    and b"proxy_child" in (entry / "cmdline").read_bytes():
                found.append(int(entry.name))
        except (OSError, ValueError, IndexError):
            continue
    return found



def test_the_compiled_loop_says_it_does_not_step_isolated_fmus(faulty_ssp):
    from orchestration.master import OrchestrationError, read_ssp

    with pytest.raises(OrchestrationError, match="instance 'faulty' runs in a process of its own"):
        with Execution(read_ssp(faulty_ssp), isolate=True, loop="compiled") as execution:
            execution.initialize()


def test_an_isolated_execution_is_reset_and_run_again_as_in_process(tmp_path):
    """fmi2Reset through the proxy, the calls compiled once kept (a study's worker resets its Executions)."""
    require_c_compiler("the C FMU")
    system, _, _ = coupled_pair(build_c_fmu(tmp_path))

    def runs(**options):
        recorder = TimeSeriesRecorder()
        results = []
        with Execution(system, 0.0, 0.01, observers=[recorder], **options) as execution:
            for start_values in (None, {"p.x0": 0.5}):
                if start_values is not None:
                    execution.reset(start_values)
                execution.run(0.3)
                results.append(recorder.result())
        return results

    isolated_runs, in_process_runs = runs(isolate=True), runs()
    assert in_process_runs[0]["p.x"][0] == 1.0 and in_process_runs[1]["p.x"][0] == 0.5   # reset, from x0 anew
    for isolated, in_process in zip(isolated_runs, in_process_runs):
        assert isolated.size == 31 and isolated.tobytes() == in_process.tobytes()
