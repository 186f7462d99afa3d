"""Faults: a failing FMU stops the run with a clear error, keeps the rows, frees every instance."""

import csv
import gc
import os
import signal

import fmpy.fmi2
import pytest

from orchestration.master import CosimulationError, Execution, Observer, System, TimeSeriesRecorder, exchange, partial_path
from tiny_fmus import build_tiny_fmus

H = 0.1


@pytest.fixture(scope="session")
def fmus(tmp_path_factory):
    return build_tiny_fmus(tmp_path_factory.mktemp("tiny_fmus_faults"))


@pytest.fixture
def lifecycle(monkeypatch):
    """Spy on fmpy's FMU2Slave: instances instantiated, freed, and extraction dirs."""
    calls = {"instantiated": [], "freed": [], "dirs": [], "fmus": []}
    instantiate, free_instance = fmpy.fmi2.FMU2Slave.instantiate, fmpy.fmi2.FMU2Slave.freeInstance

    def spy_instantiate(self, *args, **kwargs):
        instantiate(self, *args, **kwargs)
        calls["instantiated"].append(self.instanceName)
        calls["dirs"].append(self.unzipDirectory)
        calls["fmus"].append(self.guid)

    def spy_free(self):
        calls["freed"].append(self.instanceName)
        free_instance(self)

    monkeypatch.setattr(fmpy.fmi2.FMU2Slave, "instantiate", spy_instantiate)
    monkeypatch.setattr(fmpy.fmi2.FMU2Slave, "freeInstance", spy_free)
    return calls


def assert_all_freed(lifecycle, n, except_fatal=()):
    """All n instances freed, but those that returned fmi2Fatal (FMI 2.0: no call after it)."""
    assert len(lifecycle["instantiated"]) == n
    expected = sorted(set(lifecycle["instantiated"]) - set(except_fatal))
    assert sorted(lifecycle["freed"]) == expected
    # the instances of one FMU file load its one extraction, kept for the process's next Execution
    assert len(set(lifecycle["dirs"])) == len(set(lifecycle["fmus"]))
    assert all(os.path.isdir(d) for d in lifecycle["dirs"])


def failing_system(fmus, fail_time, fail_mode=0):
    system = System()
    system.add_instance("src", fmus["source"])
    system.add_instance("gain", fmus["gain"])
    system.add_instance("int", fmus["integrator"])
    system.set_start("src.fail_time", fail_time)
    system.set_start("src.fail_mode", fail_mode)
    system.connect("src.y", "gain.u")
    system.connect("gain.y", "int.u")
    return system


def read_rows(path):
    with open(path, newline="") as file:
        return list(csv.reader(file))


def test_a_failing_step_names_the_instance_the_function_and_the_time(fmus, tmp_path, lifecycle, caplog):
    """The source raises in its step: pythonfmu returns fmi2Fatal. (A step that returns False
    is pythonfmu's request to end the simulation: test_runs.)"""
    path = tmp_path / "result.csv"
    execution = Execution(
        failing_system(fmus, fail_time=0.25, fail_mode=0),
        step=H,
        observers=[TimeSeriesRecorder(path=path)],
    )
    with pytest.raises(CosimulationError) as info:
        execution.run(1.0)
    error = info.value
    assert (error.instance, error.function, error.status) == ("src", "fmi2DoStep", 4)
    assert error.time == pytest.approx(0.2)  # the step from 0.2 to 0.3 reaches fail_time
    assert any("tiny source fails at t=0.2" in m for m in error.messages)  # the FMU's own log
    assert "instance 'src': fmi2DoStep failed at t=0.2" in str(error)
    assert not path.exists()  # the run did not reach its stop: its rows are in NAME.partial.csv
    rows = read_rows(partial_path(path))
    assert rows[0][:3] == ["time", "src.y", "src.n"]
    assert [float(r[0]) for r in rows[1:]] == pytest.approx([0.0, 0.1, 0.2])  # every row before the fault
    assert execution.closed
    gc.collect()  # the interpreter is intact (freeing a fatal pythonfmu instance corrupts it)
    assert_all_freed(lifecycle, 3, except_fatal=["src"])
    assert any("'src' returned fmi2Fatal" in r.getMessage() for r in caplog.records)


def test_a_failing_initialization_frees_every_instance(fmus, tmp_path, lifecycle):
    path = tmp_path / "result.csv"
    with pytest.raises(CosimulationError) as info:
        with Execution(failing_system(fmus, fail_time=0.0), observers=[TimeSeriesRecorder(path=path)]) as ex:
            ex.run(1.0)
    assert (info.value.instance, info.value.function) == ("src", "fmi2ExitInitializationMode")
    assert any("fails to initialize" in m for m in info.value.messages)
    assert info.value.status == 4  # pythonfmu turns a Python exception into fmi2Fatal
    assert not path.exists() and not partial_path(path).exists()  # no row, no file
    assert_all_freed(lifecycle, 3, except_fatal=["src"])


class Interrupt(Observer):
    """Simulates Ctrl-C at a given communication point."""

    def __init__(self, at_step):
        self.at_step = at_step

    def communication_point(self, step, time):
        if step == self.at_step:
            raise KeyboardInterrupt


def test_ctrl_c_writes_the_rows_and_frees_every_instance(fmus, tmp_path, lifecycle):
    path = tmp_path / "result.csv"
    execution = Execution(
        failing_system(fmus, fail_time=-1.0), step=H, observers=[TimeSeriesRecorder(path=path), Interrupt(5)]
    )
    with pytest.raises(KeyboardInterrupt):
        execution.run(1.0)
    assert len(read_rows(partial_path(path))) == 1 + 6  # header, t0..t5 (recorded before the interrupt)
    assert execution.closed
    assert_all_freed(lifecycle, 3)


def test_ctrl_c_inside_an_fmu_stops_cleanly_at_the_next_communication_point(fmus, tmp_path, lifecycle):
    """The SIGINT arrives while the source's Python code runs: it must not fail the FMU."""
    path = tmp_path / "result.csv"
    system = failing_system(fmus, fail_time=-1.0)
    system.set_start("src.interrupt_time", 0.3)
    execution = Execution(system, step=H, observers=[TimeSeriesRecorder(path=path)])
    with pytest.raises(KeyboardInterrupt):
        execution.run(1.0)
    assert [float(r[0]) for r in read_rows(partial_path(path))[1:]] == pytest.approx([0.0, 0.1, 0.2, 0.3])
    assert_all_freed(lifecycle, 3)  # no fmi2Fatal: every instance terminated and freed
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler  # restored


def test_a_normal_run_frees_every_instance_on_exit(fmus, lifecycle):
    with Execution(failing_system(fmus, fail_time=-1.0), step=H) as execution:
        execution.run(0.3)
        assert lifecycle["freed"] == []  # loaded between runs
    assert_all_freed(lifecycle, 3)


def test_a_closed_execution_cannot_run(fmus):
    execution = Execution(failing_system(fmus, fail_time=-1.0), step=H)
    execution.close()
    with pytest.raises(Exception, match="closed"):
        execution.run(1.0)


def test_after_fmi2error_the_instance_is_freed_but_not_terminated(fmus, lifecycle, monkeypatch):
    """FMI 2.0: after fmi2Error only fmi2FreeInstance (or fmi2Reset) may be called."""
    from fmpy.fmi1 import FMICallException

    terminated = []
    terminate, compiled_call = fmpy.fmi2.FMU2Slave.terminate, exchange._fmi

    def failing_call(instance, function, timed):   # the master's compiled FMI calls
        call = compiled_call(instance, function, timed)
        if instance.name != "gain" or function != "fmi2DoStep":
            return call

        def do_step(component, t, h, no_set_prior):
            if t.value >= 0.3 - 1e-12:
                raise FMICallException("fmi2DoStep", 3)  # as an FMU returning fmi2Error would
            return call(component, t, h, no_set_prior)

        return do_step

    def spy_terminate(self):
        terminated.append(self.instanceName)
        return terminate(self)

    monkeypatch.setattr(exchange, "_fmi", failing_call)
    monkeypatch.setattr(fmpy.fmi2.FMU2Slave, "terminate", spy_terminate)
    with pytest.raises(CosimulationError) as info:
        with Execution(failing_system(fmus, fail_time=-1.0), step=H) as execution:
            execution.run(1.0)
    assert (info.value.instance, info.value.status, info.value.time) == ("gain", 3, pytest.approx(0.3))
    assert sorted(terminated) == ["int", "src"]
    assert_all_freed(lifecycle, 3)
