"""Rows go to disk as they are computed (issue 20, item 1): the result file is streamed to
``NAME.partial.csv`` (appended and flushed every chunk of rows and every second), renamed when
the run is complete, so a process that dies keeps its rows, and a signal after the steps keeps
the complete file. Memory holds one chunk; Parquet streams by row groups."""

import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from orchestration.master import (Execution, Interrupted, Observer, TimeSeriesRecorder, partial_path,
                                  raise_interrupted, read_csv, read_result, write_ssp)
from orchestration.master import cli
from tiny_fmus import chain

H = 0.05
ROOT = Path(__file__).resolve().parents[2]


def in_memory(tiny_fmus, stop, step=H):
    recorder = TimeSeriesRecorder()
    with Execution(chain(tiny_fmus), step=step, observers=[recorder], stop=stop) as execution:
        execution.run(stop)
    return recorder.result()


def assert_same(result, expected):
    assert result.dtype.names == expected.dtype.names
    for name in expected.dtype.names:
        if expected.dtype[name] == object or result.dtype[name] == object:
            assert result[name].tolist() == expected[name].tolist(), name
        else:
            assert np.array_equal(result[name], expected[name].astype(result.dtype[name])), name


def data_rows(path: Path) -> int:
    with open(path, newline="") as file:
        return max(sum(1 for _ in file) - 1, 0)


class RowsOnDisk(Observer):
    """At each communication point, the rows that the recorder's partial file holds."""

    def __init__(self, path):
        self.path, self.seen = path, []

    def communication_point(self, step, time):
        self.seen.append(data_rows(partial_path(self.path)))


# ---------------------------------------------------------------- the bound: a chunk or a second

def test_a_full_chunk_is_on_disk_at_once(tiny_fmus, tmp_path):
    out = tmp_path / "run.csv"
    watch = RowsOnDisk(out)
    recorder = TimeSeriesRecorder(path=out, capacity=4, flush_seconds=math.inf)
    with Execution(chain(tiny_fmus), step=H, observers=[recorder, watch], stop=1.0) as execution:
        execution.run(1.0)
    assert watch.seen == [4 * (rows // 4) for rows in range(1, 22)]
    assert not partial_path(out).exists()
    assert_same(read_csv(out), in_memory(tiny_fmus, 1.0))


def test_the_rows_of_a_chunk_not_full_are_on_disk_once_the_flush_interval_has_passed(tiny_fmus, tmp_path):
    out = tmp_path / "run.csv"
    watch = RowsOnDisk(out)
    recorder = TimeSeriesRecorder(path=out, capacity=1000, flush_seconds=0.0)
    with Execution(chain(tiny_fmus), step=H, observers=[recorder, watch], stop=1.0) as execution:
        execution.run(1.0)
    assert watch.seen == list(range(1, 22))


def test_memory_holds_one_chunk_and_result_reads_the_file_back(tiny_fmus, tmp_path):
    out = tmp_path / "run.csv"
    recorder = TimeSeriesRecorder(path=out, capacity=3, keep=False)
    with Execution(chain(tiny_fmus), step=H, observers=[recorder], stop=1.0) as execution:
        execution.run(1.0)
        assert recorder._time.shape == (3,) and all(b.shape[0] == 3 for b in recorder._buffers)
    assert len(recorder) == 21 and recorder.last_time == 1.0
    assert_same(recorder.result(), in_memory(tiny_fmus, 1.0))


def test_rows_filled_by_someone_else_are_handed_on_as_the_recorders_own(tiny_fmus, tmp_path):
    out = tmp_path / "run.csv"
    recorder = TimeSeriesRecorder(path=out, capacity=4, flush_seconds=math.inf)

    def fill(step, time):   # a loop that writes the chunk's rows itself (the compiled stepping loop)
        assert recorder.room() == 4 - recorder._n
        recorder._time[recorder._n] = time
        recorder._reader.read_into(recorder._buffers, recorder._n)
        recorder.filled(1, step, time)

    recorder.communication_point = fill
    with Execution(chain(tiny_fmus), step=H, observers=[recorder], stop=1.0) as execution:
        execution.run(1.0)
        with pytest.raises(ValueError, match="filled\\(5\\) with 4 rows free"):
            recorder.filled(5, 21, 1.05)
        recorder._time[recorder._n] = 1.5
        with pytest.raises(ValueError, match="the last row filled has time 1.5"):
            recorder.filled(1, 22, 1.05)
    assert len(recorder) == 21 and recorder.last_time == 1.0
    assert_same(read_csv(out), in_memory(tiny_fmus, 1.0))


# ---------------------------------------------------------------- a process that dies keeps its rows

DIES = """
import ctypes, os, signal, sys
from orchestration.master import Execution, Observer, TimeSeriesRecorder, read_ssp

class Die(Observer):
    def communication_point(self, step, time):
        if step == 2500:
            {death}

recorder = TimeSeriesRecorder(path=sys.argv[2], capacity=1000, flush_seconds=1e9)
with Execution(read_ssp(sys.argv[1]), step=0.001, observers=[recorder, Die()], stop=10.0) as execution:
    execution.run(10.0)
"""

DEATHS = {"exit(0)": "os._exit(0)", "abort": "os.abort()", "SIGKILL": "os.kill(os.getpid(), signal.SIGKILL)",
          "segfault": "ctypes.string_at(0)"}


def environment():
    return {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), str(ROOT / "tests")])}


@pytest.mark.parametrize("death", DEATHS.values(), ids=DEATHS.keys())
def test_a_process_that_dies_leaves_every_chunk_handed_on_in_the_partial_file(tiny_ssp, tmp_path, death):
    out = tmp_path / "run.csv"
    subprocess.run([sys.executable, "-c", DIES.format(death=death), str(tiny_ssp), str(out)], env=environment(),
                   capture_output=True, timeout=120)
    assert not out.exists()
    rows = read_csv(partial_path(out))   # every line whole
    assert rows["time"].tolist() == [k * 0.001 for k in range(2000)]   # the two chunks of 1000 before the death
    assert np.array_equal(rows["int.x"], in_memory_rows(tiny_ssp, 2000)["int.x"])


def test_kill_9_of_the_command_line_mid_run_leaves_the_rows_streamed_so_far(tiny_ssp, tmp_path):
    out = tmp_path / "run.csv"
    process = subprocess.Popen([sys.executable, "-m", "orchestration.master", str(tiny_ssp), "--stop", "1000",
                                "--step", "0.001", "--out", str(out)], env=environment(),
                               stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    partial, sizes = partial_path(out), set()
    try:
        deadline = time.monotonic() + 60
        while len(sizes - {0}) < 2 and time.monotonic() < deadline and process.poll() is None:
            if partial.exists():   # header, then a chunk or a second's rows at a time
                sizes.add(data_rows(partial))
            time.sleep(0.05)
    finally:
        process.kill()
        process.wait()
    assert len(sizes - {0}) >= 2, f"the partial file did not grow during the run (rows seen: {sorted(sizes)})"
    rows = read_csv(partial)
    assert rows.size >= max(sizes)
    assert rows["time"].tolist() == [k * 0.001 for k in range(rows.size)]
    assert np.array_equal(rows["int.x"], in_memory_rows(tiny_ssp, rows.size)["int.x"])


def in_memory_rows(tiny_ssp, rows):
    from orchestration.master import read_ssp
    recorder = TimeSeriesRecorder(["int.x"])
    stop = (rows - 1) * 0.001
    with Execution(read_ssp(tiny_ssp), step=0.001, observers=[recorder], stop=stop) as execution:
        execution.run(stop)
    return recorder.result()


# ---------------------------------------------------------------- a signal after the steps

class SignalAtTheEnd(Observer):
    """Sends ``signum`` to this process ``times`` times when the run is finished."""

    def __init__(self, signum, times=1):
        self.signum, self.times, self.after = signum, times, False

    def run_finished(self, step, time, error):
        for _ in range(self.times):
            os.kill(os.getpid(), self.signum)
        self.after = True


@pytest.fixture
def sigterm_unwinds():
    """SIGTERM raises Interrupted, as the command lines have it (run_command)."""
    if signal.getsignal(signal.SIGTERM) is not signal.SIG_DFL:
        pytest.skip("SIGTERM is handled by someone else in this process")
    signal.signal(signal.SIGTERM, raise_interrupted)
    yield
    signal.signal(signal.SIGTERM, signal.SIG_DFL)


def test_a_signal_after_the_steps_waits_until_the_result_file_is_complete(tiny_fmus, tmp_path, sigterm_unwinds):
    out = tmp_path / "run.csv"
    recorder = TimeSeriesRecorder(path=out)
    with pytest.raises(Interrupted, match="SIGTERM"):
        with Execution(chain(tiny_fmus), step=H, observers=[SignalAtTheEnd(signal.SIGTERM), recorder],
                       stop=0.5) as execution:
            execution.run(0.5)
    assert not partial_path(out).exists()
    assert_same(read_csv(out), in_memory(tiny_fmus, 0.5))


def test_a_second_signal_stops_at_once(tiny_fmus, tmp_path, sigterm_unwinds):
    twice = SignalAtTheEnd(signal.SIGTERM, times=2)
    with pytest.raises(Interrupted):
        with Execution(chain(tiny_fmus), step=H, observers=[twice], stop=0.5) as execution:
            execution.run(0.5)
    assert not twice.after


def test_sigterm_after_the_steps_of_cosim_keeps_the_complete_file_and_exits_143(tiny_ssp, tmp_path, capsys, monkeypatch):
    if signal.getsignal(signal.SIGTERM) is not signal.SIG_DFL:
        pytest.skip("SIGTERM is handled by someone else in this process")
    monkeypatch.setattr(cli, "progress_observers", lambda: [SignalAtTheEnd(signal.SIGTERM)])
    out = tmp_path / "run.csv"
    assert cli.main([str(tiny_ssp), "--step", str(H), "--out", str(out)]) == 128 + signal.SIGTERM
    assert "interrupted by SIGTERM at t = 0.5 s of 0.5 s; the 11 rows computed are in " in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.csv"]
    assert data_rows(out) == 11


# ---------------------------------------------------------------- Parquet

def test_a_parquet_result_streams_by_row_groups_and_reads_back_in_the_recorded_types(tiny_fmus, tmp_path):
    import pyarrow.parquet as pq
    out = tmp_path / "run.parquet"
    recorder = TimeSeriesRecorder(path=out, capacity=4)
    with Execution(chain(tiny_fmus), step=H, observers=[recorder], stop=1.0) as execution:
        execution.run(0.5)   # a run continued: the complete file goes on
        assert pq.ParquetFile(out).metadata.num_rows == 11
        execution.run(1.0)
    expected = recorder.result()
    assert pq.ParquetFile(out).num_row_groups == 6   # 4 + 4 + 3 rows, then 4 + 4 + 2
    result = read_result(out)
    assert result.dtype == expected.dtype and result.dtype["src.n"] == np.int32 and result.dtype["src.flag"] == bool
    assert_same(result, expected)
    assert_same(result, in_memory(tiny_fmus, 1.0))


def test_cosim_format_parquet_writes_the_apis_result(tiny_ssp, tiny_fmus, tmp_path):
    out = tmp_path / "run.parquet"
    assert cli.main([str(tiny_ssp), "--step", str(H), "--format", "parquet", "--out", str(out)]) == 0
    assert_same(read_result(out), in_memory(tiny_fmus, 0.5))


def test_cosim_takes_parquet_from_the_suffix_and_names_its_default_file_so(tiny_ssp, tiny_fmus, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert cli.main([str(tiny_ssp), "--step", str(H), "--format", "parquet"]) == 0
    assert_same(read_result(tmp_path / "chain.parquet"), in_memory(tiny_fmus, 0.5))
    assert cli.main([str(tiny_ssp), "--step", str(H), "--out", "again.parquet"]) == 0
    assert_same(read_result(tmp_path / "again.parquet"), in_memory(tiny_fmus, 0.5))


def test_a_failed_parquet_run_keeps_its_rows_in_the_partial_file(tiny_ssp, tmp_path):
    out = tmp_path / "run.parquet"
    assert cli.main([str(tiny_ssp), "--step", str(H), "--set", "src.fail_time=0.2", "--out", str(out)]) == 2
    assert read_result(tmp_path / "run.partial.parquet")["time"].tolist() == [k * H for k in range(4)]


# ---------------------------------------------------------------- memory independent of the run's length

def peak_rss_mib(argv) -> float:
    """The peak resident memory [MiB] of the process ``argv`` (its own rusage), which must exit 0."""
    process = subprocess.Popen(argv, env=environment(), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    _, status, usage = os.wait4(process.pid, 0)
    process.returncode = os.waitstatus_to_exitcode(status)
    assert process.returncode == 0, process.stderr.read().decode()
    process.stderr.close()
    return usage.ru_maxrss / 1024


@pytest.mark.slow
def test_the_memory_of_a_cosim_of_the_closed_loop_does_not_grow_with_its_length(fmu_dir, standalone_fmus, tmp_path):
    from orchestration.dualarm.export import export_ssp
    loop = export_ssp(tmp_path / "loop.ssp", fmu_dir, "fsmc", runtime="c")
    out = tmp_path / "run.csv"
    cosim = [sys.executable, "-m", "orchestration.master", str(loop), "--step", "0.001", "--out", str(out)]
    short = peak_rss_mib([*cosim, "--stop", "0.2"])
    long = peak_rss_mib([*cosim, "--stop", "30"])   # 30,001 rows of 68 columns, 16 MB as numbers, 35 MB as text
    assert data_rows(out) == 30_001 and len(read_csv(out).dtype.names) == 68
    assert long - short < 40, f"peak resident memory {short:.0f} MiB for 200 steps, {long:.0f} MiB for 30,000"


@pytest.mark.slow
def test_simulate_format_parquet_writes_the_csvs_rows_in_their_types(fmu_dir, tmp_path):
    from orchestration.dualarm import cli as dualarm
    run = ["simulate", "--fmus", str(fmu_dir), "--stop", "0.05", "--set", "plant.noise_std=0"]
    assert dualarm.main([*run, "--out", str(tmp_path / "csv")]) == 0
    assert dualarm.main([*run, "--format", "parquet", "--out", str(tmp_path / "parquet")]) == 0
    result = read_result(tmp_path / "parquet" / "fsmc.parquet")
    assert result.dtype["trajectory.grip"] == bool and len(result.dtype.names) == 68
    assert_same(read_csv(tmp_path / "csv" / "fsmc.csv"), result)
    assert (tmp_path / "parquet" / "fig07_angles.png").exists()


@pytest.mark.slow
def test_sigterm_while_simulate_draws_its_figures_keeps_the_complete_csv_and_exits_143(fmu_dir, tmp_path):
    out = tmp_path / "out"
    process = subprocess.Popen([sys.executable, "-m", "orchestration.dualarm.cli", "simulate", "--fmus", str(fmu_dir),
                                "--stop", "1", "--out", str(out)], env=environment(),
                               stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    deadline = time.monotonic() + 120
    # the first figure written: the run is over (its CSV complete) and the figures are being drawn (a
    # signal as the CSV was renamed fell still inside the run, which reports itself interrupted)
    while not list(out.glob("fig*.png")) and time.monotonic() < deadline and process.poll() is None:
        time.sleep(0.01)
    process.send_signal(signal.SIGTERM)
    _, stderr = process.communicate(timeout=60)
    assert process.returncode == 128 + signal.SIGTERM, stderr.decode()
    assert data_rows(out / "fsmc.csv") == 1001 and not (out / "fsmc.partial.csv").exists()
    assert stderr.decode().strip().splitlines()[-1] == "dualarm simulate: interrupted by SIGTERM"


def test_the_reference_streams_its_rows_too(tmp_path):
    from controller.sliding_mode import ControllerParameters
    from controller.trajectory import TrajectoryParameters
    from orchestration.dualarm import monolithic
    from plant.parameters import PlantParameters
    out = tmp_path / "reference.csv"
    recorder = monolithic.RowRecorder(out, chunk=5, flush_seconds=math.inf)
    monolithic.simulate_sampled(PlantParameters(noise_std=0.0), ControllerParameters(), TrajectoryParameters(),
                                stop=0.012, recorder=recorder)
    assert data_rows(partial_path(out)) == 10   # two chunks on disk, the last 3 rows in memory
    assert recorder.finish(complete=True) == out and not partial_path(out).exists()
    assert_same(read_csv(out), recorder.result())
    assert len(recorder.result()) == 13


def test_a_recorder_records_a_second_execution_into_its_file_anew(tiny_fmus, tmp_path):
    out = tmp_path / "run.csv"
    recorder = TimeSeriesRecorder(path=out)
    with Execution(chain(tiny_fmus), step=H, observers=[recorder], stop=0.5) as execution:
        execution.initialize()   # never run: its file is not finished
    with Execution(chain(tiny_fmus), step=H, observers=[recorder], stop=0.5) as execution:
        execution.run(0.5)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.csv"]
    assert_same(read_csv(out), in_memory(tiny_fmus, 0.5))
