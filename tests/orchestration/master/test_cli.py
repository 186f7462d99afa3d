"""The command line for any system (``python -m orchestration.master``, ``dualarm cosim``) on
real FMUs: its CSV is the Python API's result, exactly."""

import os
import signal
import subprocess
import sys
import zipfile

import numpy as np
import pytest

from orchestration.dualarm import cli as dualarm
from orchestration.master import Execution, Observer, System, TimeSeriesRecorder, read_csv, write_ssp
from orchestration.master import cli
from tiny_fmus import chain

H = 0.05


def python_result(system, stop, start=0.0, algorithm="gauss-seidel", variables=None, **options):
    """What the Python API records for ``system`` (the Execution told its stop, as the command
    line tells it): the reference for the command line's CSV."""
    recorder = TimeSeriesRecorder(variables)
    with Execution(system, start, H, algorithm, [recorder], stop=stop, **options) as execution:
        execution.run(stop)
    return recorder.result()


def assert_csv_is(path, expected):
    """The CSV at ``path`` holds exactly ``expected`` (every column, every bit)."""
    result = read_csv(path)
    assert result.dtype.names == expected.dtype.names
    for name in expected.dtype.names:
        if expected.dtype[name] == object:
            assert result[name].tolist() == expected[name].tolist(), name
        else:
            assert np.array_equal(result[name], expected[name].astype(np.float64)), name


def run(*argv):
    return cli.main([str(a) for a in argv])


# ---------------------------------------------------------------- the result is the API's

@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_the_csv_is_what_execution_and_a_recorder_give_in_python(tiny_fmus, tiny_ssp, tmp_path, capsys, algorithm):
    out = tmp_path / "run.csv"
    assert run(tiny_ssp, "--step", H, "--algorithm", algorithm, "--out", out) == 0
    assert_csv_is(out, python_result(chain(tiny_fmus), 0.5, algorithm=algorithm))
    assert capsys.readouterr().out.startswith("chain.ssp: 10 steps to t = 0.5 s in ")


def test_set_converts_the_text_to_each_variables_type(tiny_fmus, tiny_ssp, tmp_path):
    out = tmp_path / "run.csv"
    assert run(tiny_ssp, "--step", H, "--set", "g1.k=5", "--set", "g2.sign=-1", "--set", "g2.enable=false",
               "--set", "g1.tag=a b=c", "--set", "src.offset=0.1", "--out", out) == 0
    system = chain(tiny_fmus)
    for name, value in [("g1.k", 5.0), ("g2.sign", -1), ("g2.enable", False), ("g1.tag", "a b=c"),
                        ("src.offset", 0.1)]:
        system.set_start(name, value)
    expected = python_result(system, 0.5)
    assert_csv_is(out, expected)
    assert set(expected["g1.tag_out"]) == {"a b=c"} and not expected["g2.y"].any()


def test_record_chooses_the_columns_and_their_order(tiny_fmus, tiny_ssp, tmp_path):
    out = tmp_path / "run.csv"
    assert run(tiny_ssp, "--step", H, "--record", "int.x", "--record", "g1.u", "--record", "src.label", "--out", out) == 0
    assert read_csv(out).dtype.names == ("time", "int.x", "g1.u", "src.label")
    assert_csv_is(out, python_result(chain(tiny_fmus), 0.5, variables=["int.x", "g1.u", "src.label"]))


def ssd_beside_its_fmus(tiny_ssp, folder):
    """The .ssp unpacked: SystemStructure.ssd with the FMUs in resources/ beside it."""
    with zipfile.ZipFile(tiny_ssp) as archive:
        archive.extractall(folder)
    return folder / "SystemStructure.ssd"


@pytest.mark.parametrize("kind", ["ssp", "ssd"])
@pytest.mark.parametrize("experiment, times", [((0.0, 0.25), (0.0, 0.25)), ((0.1, 0.3), (0.1, 0.3)),
                                               (None, (0.0, 1.0))],
                         ids=["stop", "start-and-stop", "none: 0 to 1 s"])
def test_start_and_stop_default_to_the_ssds_default_experiment(tiny_fmus, tmp_path, kind, experiment, times):
    path = write_ssp(chain(tiny_fmus), tmp_path / "chain.ssp", default_experiment=experiment)
    if kind == "ssd":
        path = ssd_beside_its_fmus(path, tmp_path / "unpacked")
    assert cli.default_experiment(path) == (times[0], None if experiment is None else times[1])
    out = tmp_path / "run.csv"
    assert run(path, "--step", H, "--out", out) == 0
    assert_csv_is(out, python_result(chain(tiny_fmus), times[1], start=times[0]))


def test_the_result_file_is_named_after_the_system_in_the_current_folder(tiny_ssp, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert run(tiny_ssp, "--stop", 0.1, "--step", H) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["chain.csv"]


def test_python_m_orchestration_master_runs_a_system(tiny_fmus, tiny_ssp, tmp_path):
    process = subprocess.run([sys.executable, "-m", "orchestration.master", str(tiny_ssp), "--step", str(H)],
                             cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert process.returncode == 0, process.stderr
    assert process.stdout.startswith("chain.ssp: 10 steps to t = 0.5 s in ") and "x real time" in process.stdout
    assert_csv_is(tmp_path / "chain.csv", python_result(chain(tiny_fmus), 0.5))


def test_dualarm_cosim_is_the_same_command(tiny_ssp, tmp_path):
    argv = [str(tiny_ssp), "--step", str(H), "--set", "g1.k=4", "--record", "int.x"]
    assert cli.main([*argv, "--out", str(tmp_path / "master.csv")]) == 0
    assert dualarm.main(["cosim", *argv, "--out", str(tmp_path / "dualarm.csv")]) == 0
    assert (tmp_path / "master.csv").read_bytes() == (tmp_path / "dualarm.csv").read_bytes()


def test_verbose_may_come_before_or_after_dualarm_cosim():
    parser = dualarm.build_parser()
    assert parser.parse_args(["-v", "cosim", "x.ssp"]).verbose
    assert parser.parse_args(["cosim", "-v", "x.ssp"]).verbose
    assert not parser.parse_args(["cosim", "x.ssp"]).verbose
    assert not cli.build_parser().parse_args(["x.ssp"]).verbose


# ---------------------------------------------------------------- bad input: refused before loading

REFUSALS = [
    (["{tmp}/missing.ssp"], "missing.ssp': no such file"),
    (["{tmp}/chain.fmu"], "SYSTEM must be an .ssp archive or an .ssd file"),
    (["{tmp}/broken.ssp"], "broken.ssp: File is not a zip file"),
    (["{ssp}", "--set", "g1.k"], "--set 'g1.k': expected INSTANCE.VARIABLE=VALUE"),
    (["{ssp}", "--set", "k=1"], "--set 'k=1': 'k' is not of the form 'instance.variable'"),
    (["{ssp}", "--set", "g1.k=1", "--set", "g1.k=2"], "--set g1.k given twice"),
    (["{ssp}", "--set", "g1.k=fast"], "--set g1.k=fast: expected a number, got 'fast'"),
    (["{ssp}", "--set", "g2.sign=1.5"], "--set g2.sign=1.5: expected an integer, got '1.5'"),
    (["{ssp}", "--set", "g1.enable=maybe"], "--set g1.enable=maybe: expected a Boolean (true/false)"),
    (["{ssp}", "--set", "gain.k=1"], "--set gain.k=1: no instance named 'gain' (instances: src, g1, g2, int)"),
    (["{ssp}", "--set", "g1.gain=1"], "--set g1.gain=1: instance 'g1' has no variable 'gain'"),
    (["{ssp}", "--set", "g1.y=1"], "--set g1.y=1: cannot set the start value of g1.y: an output"),
    (["{ssp}", "--record", "int.v"], "--record int.v: instance 'int' has no variable 'v'"),
    (["{ssp}", "--record", "int.x", "--record", "int.x"], "--record int.x given twice"),
    (["{ssp}", "--no-feedthrough", "g3"], "--no-feedthrough g3: no instance named 'g3'"),
    (["{ssp}", "--step", "0.5", "--stop", "0.1"],
     "--step 0.5 s is longer than the run (--stop 0.1 s): not one communication step would be taken"),
    (["{ssp}", "--stop", "1", "--step", "0.01", "--max-steps", "10"],
     "--stop 1 s at --step 0.01 s is 100 communication steps, more than --max-steps 10"),
    (["{ssp}", "--max-step", "0.1"], "--min-step and --max-step bound error-controlled steps: give --tolerance too"),
    (["{ssp}", "--loop-relaxation", "2.5"], "algebraic-loop options: loop relaxation must be in (0, 2), got 2.5"),
]


@pytest.mark.parametrize("argv, message", REFUSALS, ids=[" ".join(a[1:]) or a[0] for a, _ in REFUSALS])
def test_bad_input_is_one_line_naming_it_exit_2_and_no_fmu_is_loaded(tiny_ssp, tmp_path, capsys, monkeypatch,
                                                                     argv, message):
    (tmp_path / "chain.fmu").write_bytes(b"")
    (tmp_path / "broken.ssp").write_text("not an archive")

    def no_execution(*args, **kwargs):
        raise AssertionError("an Execution was created")

    monkeypatch.setattr(cli, "Execution", no_execution)
    out = tmp_path / "out.csv"
    assert run(*[a.format(tmp=tmp_path, ssp=tiny_ssp) for a in argv], "--out", out) == 2
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"{cli.PROG}: error: ") and message in lines[0], lines
    assert not out.exists()


def test_a_usage_error_is_argparses(tiny_ssp, capsys):
    with pytest.raises(SystemExit) as info:
        run(tiny_ssp, "--step", "0")
    assert info.value.code == 2
    assert "--step: expected a positive finite number, got '0'" in capsys.readouterr().err


# ---------------------------------------------------------------- failed and interrupted runs

def test_a_failed_run_keeps_its_rows_in_the_partial_file_says_until_when_and_exits_2(tiny_fmus, tiny_ssp, tmp_path, capsys):
    out = tmp_path / "run.csv"
    out.write_text("an earlier run's result")
    assert run(tiny_ssp, "--step", H, "--set", "src.fail_time=0.2", "--out", out) == 2
    err = capsys.readouterr().err
    assert f"{cli.PROG}: chain.ssp: the run failed: instance 'src': fmi2DoStep failed at t=0.15" in err
    assert f"at t = 0.15 s of 0.5 s; the 4 rows computed are in {tmp_path / 'run.partial.csv'}" in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.partial.csv"]
    assert read_csv(tmp_path / "run.partial.csv")["time"].tolist() == [k * H for k in range(4)]


def test_ctrl_c_inside_an_fmu_stops_at_the_next_point_keeps_the_rows_and_exits_130(tiny_ssp, tmp_path, capsys):
    out = tmp_path / "run.csv"
    assert run(tiny_ssp, "--step", H, "--set", "src.interrupt_time=0.1", "--out", out) == 128 + signal.SIGINT
    assert ("chain.ssp: interrupted by SIGINT at t = 0.1 s of 0.5 s; the 3 rows computed are in "
            in capsys.readouterr().err)
    assert read_csv(tmp_path / "run.partial.csv")["time"].tolist() == [k * H for k in range(3)]
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


class SendSignal(Observer):
    """Sends ``signum`` to this process at communication point ``step``."""

    def __init__(self, step, signum):
        self.step, self.signum = step, signum

    def communication_point(self, step, time):
        if step == self.step:
            os.kill(os.getpid(), self.signum)


def test_sigterm_is_handled_like_ctrl_c_and_exits_143(tiny_ssp, tmp_path, capsys, monkeypatch):
    if signal.getsignal(signal.SIGTERM) is not signal.SIG_DFL:
        pytest.skip("SIGTERM is handled by someone else in this process")
    monkeypatch.setattr(cli, "progress_observers", lambda: [SendSignal(3, signal.SIGTERM)])
    out = tmp_path / "run.csv"
    assert run(tiny_ssp, "--step", H, "--out", out) == 128 + signal.SIGTERM
    assert "chain.ssp: interrupted by SIGTERM at t = 0.15 s of 0.5 s; the 4 rows computed are in " in (
        capsys.readouterr().err)
    assert len(read_csv(tmp_path / "run.partial.csv")) == 4
    assert signal.getsignal(signal.SIGTERM) is signal.SIG_DFL   # put back


# ---------------------------------------------------------------- options of the Execution API being added

@pytest.fixture
def execution_options(monkeypatch):
    """The keyword arguments that the command line gives Execution (which then runs)."""
    seen = {}

    def spy(*args, **kwargs):
        seen.update(kwargs)
        return Execution(*args, **kwargs)

    monkeypatch.setattr(cli, "Execution", spy)
    return seen


def linear_pair(fmu, **starts):
    """TinyLinear (C, it can get and set its state) twice: l1 (x' = -x, x(0) = 1) drives l2
    (x' = -2x + u)."""
    system = System("pair")
    system.add_instance("l1", fmu)
    system.add_instance("l2", fmu)
    for name, value in {"a": -1.0, "x0": 1.0, **starts}.items():
        system.set_start(f"l1.{name}", value)
    system.set_start("l2.a", -2.0)
    system.connect("l1.y", "l2.u")
    return system


def test_error_controlled_steps_are_the_executions(c_fmus, tmp_path, execution_options):
    path = write_ssp(linear_pair(c_fmus["deps"]), tmp_path / "pair.ssp")
    out = tmp_path / "pair.csv"
    assert run(path, "--stop", 1, "--step", H, "--tolerance", "1e-6", "--min-step", "0.001", "--max-step", "0.2",
               "--out", out) == 0
    assert execution_options == {"stop": 1.0, "tolerance": 1e-6, "min_step": 1e-3, "max_step": 0.2}
    assert_csv_is(out, python_result(linear_pair(c_fmus["deps"]), 1.0, tolerance=1e-6, min_step=1e-3, max_step=0.2))


def test_the_summary_names_the_fmu_that_ended_the_simulation(c_fmus, tmp_path, capsys):
    path = write_ssp(linear_pair(c_fmus["deps"], stop_at=0.22), tmp_path / "pair.ssp")
    out = tmp_path / "pair.csv"
    assert run(path, "--stop", 1, "--step", H, "--out", out) == 0
    assert ", ended by l1 at t = 0.2 s -> " in capsys.readouterr().out
    assert read_csv(out)["time"].tolist() == [k * H for k in range(5)]   # the result is complete
    assert sorted(p.name for p in tmp_path.iterdir()) == ["pair.csv", "pair.ssp"]


@pytest.mark.parametrize("argv, settings", [
    ([], {}),
    (["--loop-method", "fixed-point"], {"method": "fixed-point"}),
    (["--loop-method", "newton", "--loop-tolerance", "1e-12"],
     {"method": "newton", "abs_tol": 1e-12, "rel_tol": 1e-12}),
    (["--loop-relaxation", "0.7", "--loop-max-iterations", "40"], {"relaxation": 0.7, "max_iterations": 40}),
], ids=["defaults", "fixed-point", "newton", "relaxed"])
def test_loop_options_are_the_executions_loop_settings(c_fmus, tmp_path, execution_options, argv, settings):
    from orchestration.master import LoopSettings

    def linear_loop():
        """l1.y = x1 + u1 / 2 and l2.y = x2 + u2 / 2, each driving the other's u: an algebraic loop."""
        system = linear_pair(c_fmus["deps"], d=0.5)
        system.set_start("l2.d", 0.5)
        system.connect("l2.y", "l1.u")
        return system

    path = write_ssp(linear_loop(), tmp_path / "loop.ssp")
    out = tmp_path / "loop.csv"
    assert run(path, "--stop", 1, "--step", H, *argv, "--out", out) == 0
    assert execution_options == ({"stop": 1.0, "loops": LoopSettings(**settings)} if settings else {"stop": 1.0})
    expected = python_result(linear_loop(), 1.0, **({"loops": LoopSettings(**settings)} if settings else {}))
    assert expected["l1.y"].all()   # a loop to solve, not zeros
    assert_csv_is(out, expected)


def test_no_feedthrough_is_set_feedthrough_false(tiny_fmus, tiny_ssp, tmp_path):
    out = tmp_path / "run.csv"
    assert run(tiny_ssp, "--step", H, "--no-feedthrough", "g1", "--out", out) == 0
    system = chain(tiny_fmus)
    system.set_feedthrough("g1", False)
    expected = python_result(system, 0.5)
    assert not np.array_equal(expected["g2.y"], python_result(chain(tiny_fmus), 0.5)["g2.y"])  # it changes the run
    assert_csv_is(out, expected)


# ---------------------------------------------------------------- the paper's closed loop

def test_the_exported_closed_loop_through_dualarm_cosim_is_dualarm_simulate_bit_for_bit(fmu_dir, tmp_path,
                                                                                       monkeypatch):
    monkeypatch.setattr(dualarm, "write_figures", lambda *args, **kwargs: [])  # 15 s of drawing, not tested here
    tiny_ssp = tmp_path / "closed-loop.ssp"
    assert dualarm.main(["export-ssp", "--fmus", str(fmu_dir), "--out", str(tiny_ssp)]) == 0
    run = ["--stop", "0.2", "--step", "0.001"]
    assert dualarm.main(["cosim", str(tiny_ssp), *run, "--out", str(tmp_path / "cosim.csv")]) == 0
    assert dualarm.main(["simulate", "--fmus", str(fmu_dir), *run, "--out", str(tmp_path / "simulate")]) == 0
    cosim, simulate = read_csv(tmp_path / "cosim.csv"), read_csv(tmp_path / "simulate" / "fsmc.csv")
    assert len(simulate) == 201 and cosim.dtype.names == simulate.dtype.names
    for name in simulate.dtype.names:
        assert np.array_equal(cosim[name], simulate[name]), name
