"""The compiled stepping loop equals the Python loop bit for bit, ends and fails as it does, and says
why it does not run an execution (issue 21, item 1).

The systems are the C test FMUs (Tiny3, FMI 3.0, a variable of every type; TinyLinear, FMI 2.0)
and the pythonfmu tiny FMUs; the dual-arm closed loop is tests/orchestration/dualarm/test_compiled_loop.py.
"""

import logging
import math
import signal
from pathlib import Path

import pytest
from loops import assert_same, by_both_loops
from tiny_fmus import build_tiny_fmus
from tiny_fmus.c3_fmu import build_c3_fmu
from tiny_fmus.typed import typed_gain

from orchestration.master import (
    Execution,
    Observer,
    OrchestrationError,
    ProgressLog,
    System,
    TimeSeriesRecorder,
)
from orchestration.master import compiled, native
from orchestration.master.calls import CONVERT, GATHER

H = 0.1


@pytest.fixture(scope="module")
def fmus(tmp_path_factory, c_fmus):
    dest = tmp_path_factory.mktemp("compiled")
    tiny = build_tiny_fmus(dest)
    return {"tiny3": build_c3_fmu(dest), "linear": c_fmus["deps"], "typed": typed_gain(tiny["gain"], dest), **tiny}


def typed(fmus) -> System:
    """src, lin (FMI 2.0) -> p (FMI 3.0) -> q, r (FMI 3.0), g, e (FMI 2.0): every numeric correspondence,
    so values are copied, scattered, gathered and cast between types (no String: that is Python's)."""
    system = System("typed")
    system.add_instance("src", fmus["source"])
    system.add_instance("lin", fmus["linear"])
    system.add_instance("p", fmus["tiny3"])
    system.add_instance("q", fmus["tiny3"])
    system.add_instance("r", fmus["tiny3"])
    system.add_instance("g", fmus["gain"])
    system.add_instance("e", fmus["typed"])
    for name, value in {"f32_in": 0.25, "i16_in": 3, "u64_in": 2 ** 64 - 1, "u8_in": 7, "mode_in": "boost",
                        "a": -2.0, "x0": 1.0, "d": 0.5}.items():
        system.set_start(f"p.{name}", value)
    system.set_start("src.flag_time", 0.25)
    system.set_start("lin.d", 0.25)
    for source, target in [("src.y", "p.u"), ("src.n", "p.i64_in"), ("src.flag", "p.bool_in"), ("src.y", "lin.u"),
                           ("lin.y", "p.f32_in"), ("p.i8_out", "q.i64_in"), ("p.u32_out", "q.u64_in"),
                           ("p.f32_out", "q.u"), ("p.y", "q.f32_in"), ("p.u8_out", "q.i16_in"),
                           ("p.u16_out", "q.i32_in"), ("p.i16_out", "g.sign"), ("p.bool_out", "g.enable"),
                           ("p.f32_out", "g.u"), ("p.y", "e.u"), ("p.mode_out", "e.sign"),
                           ("q.i64_out", "r.i64_in"), ("q.mode_out", "r.mode_in")]:   # read apart: gathered
        system.connect(source, target)
    return system


TYPED = ["src.y", "src.n", "src.flag", "lin.y", "lin.x", "p.x", "p.y", "p.f32_out", "p.i8_out", "p.u8_out",
         "p.i16_out", "p.u16_out", "p.i32_out", "p.u32_out", "p.i64_out", "p.u64_out", "p.bool_out", "p.mode_out",
         "q.x", "q.y", "q.f32_out", "q.i64_out", "q.u64_out", "q.i16_out", "q.i32_out", "g.y", "e.y", "q.u",
         "p.bool_in", "r.i64_out", "r.mode_out"]


@pytest.mark.parametrize("algorithm, threads", [("gauss-seidel", 1), ("jacobi", 1), ("gauss-seidel", 2), ("jacobi", 2)])
def test_every_numeric_type_moves_as_the_python_loop_moves_it(fmus, algorithm, threads):
    outcomes = by_both_loops(lambda: typed(fmus), 1.0, TYPED, step=H, algorithm=algorithm, threads=threads)
    assert_same(outcomes)
    moves = {action.native.move for action in outcomes["compiled"].execution._exchange}
    assert CONVERT in moves and (GATHER in moves or algorithm == "jacobi")   # Jacobi reads q's two in a row


# ---------------------------------------------------------------------- ends and failures
def chain(fmus, **starts) -> System:
    """src -> gain -> int (pythonfmu), the source failing or ending as ``starts`` say."""
    system = System("chain")
    system.add_instance("src", fmus["source"])
    system.add_instance("gain", fmus["gain"])
    system.add_instance("int", fmus["integrator"])
    for name, value in starts.items():
        system.set_start(f"src.{name}", value)
    system.connect("src.y", "gain.u")
    system.connect("gain.y", "int.u")
    return system


CHAIN = ["src.y", "src.n", "src.flag", "gain.y", "int.x"]


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
@pytest.mark.parametrize("mode, ended", [(0, None), (1, "src")])
def test_a_source_that_fails_or_ends_mid_run_does_so_in_both_loops(fmus, algorithm, mode, ended):
    """fail_mode 0 raises in the source's step (pythonfmu: fmi2Fatal), 1 returns False (a request to end)."""
    outcomes = by_both_loops(lambda: chain(fmus, fail_time=0.45, fail_mode=mode), 1.0, CHAIN, step=H,
                             algorithm=algorithm)
    assert_same(outcomes)
    rows, _, steps, ended_by, error, _ = outcomes["compiled"]
    assert ended_by == ended and steps == 4 and rows["time"].tolist() == pytest.approx([0.0, 0.1, 0.2, 0.3, 0.4])
    assert (error is None) == (mode == 1)
    if error is not None:
        assert (error.instance, error.function, error.status) == ("src", "fmi2DoStep", 4)
        assert any("tiny source fails at t=0.4" in m for m in error.messages)


def linear(fmu, **starts) -> System:
    system = System("linear")
    system.add_instance("lin", fmu)
    for name, value in starts.items():
        system.set_start(f"lin.{name}", value)
    return system


def test_a_c_fmu_that_ends_in_a_discarded_step_ends_both_loops_before_it(fmus):
    outcomes = by_both_loops(lambda: linear(fmus["linear"], x0=1.0, stop_at=0.25), 1.0, ["lin.x", "lin.y"], step=H)
    assert_same(outcomes)
    assert (outcomes["compiled"].ended_by, outcomes["compiled"].steps) == ("lin", 2)


THREADS = [("gauss-seidel", 1), ("gauss-seidel", 2), ("jacobi", 2)]


@pytest.mark.parametrize("algorithm, threads", THREADS)
@pytest.mark.parametrize("stop_at, steps", [(0.3, 3), (0.25, 2)])   # completed at 0.3; discarded from 0.2
def test_an_fmi3_fmu_that_ends_the_simulation_ends_both_loops_at_the_same_point(fmus, stop_at, steps, algorithm,
                                                                              threads, caplog):
    def system():
        built = typed(fmus)
        built.set_start("q.stop_at", stop_at)
        return built

    with caplog.at_level(logging.INFO, logger="orchestration.master.execution"):
        outcomes = by_both_loops(system, 1.0, TYPED, step=H, algorithm=algorithm, threads=threads)
    assert_same(outcomes)
    assert (outcomes["compiled"].ended_by, outcomes["compiled"].steps) == ("q", steps)
    ends = [r.getMessage() for r in caplog.records if "ended the simulation" in r.getMessage()]
    assert len(ends) == 2 and ends[0] == ends[1]


@pytest.mark.parametrize("algorithm, threads", THREADS)
@pytest.mark.parametrize("parameter", ["event_at", "early_at"])
def test_an_fmi3_step_asking_for_event_mode_or_returning_early_fails_both_loops_alike(fmus, parameter, algorithm,
                                                                                    threads):
    def system():
        built = typed(fmus)
        built.set_start(f"q.{parameter}", 0.35)
        return built

    outcomes = by_both_loops(system, 1.0, TYPED, step=H, algorithm=algorithm, threads=threads)
    assert_same(outcomes)
    error = outcomes["compiled"].error
    assert (error.instance, error.function, error.time) == ("q", "fmi3DoStep", pytest.approx(0.3))


def test_the_compiled_loop_returns_to_python_at_every_full_chunk_and_for_signals(fmus):
    """A recorder's chunk of 1 row is handed on at every row, so every stretch is one step, all
    compiled; 20 000 steps take several slices; a Ctrl-C stops the run at the end of a slice,
    cleanly (the rows up to there kept)."""
    recorder = TimeSeriesRecorder(["lin.x"], capacity=1)
    with Execution(linear(fmus["linear"]), step=1e-4, observers=[recorder], loop="compiled") as execution:
        execution.run(2.0)
        assert execution.compiled.steps_run == 20000
    result = recorder.result()
    assert len(result) == 20001 and result["time"][-1] == 20000 * 1e-4

    class CtrlC(Observer):   # told at checkpoints: presses Ctrl-C at the first
        every_step = False

        def communication_point(self, step, time):
            if step > 0 and not self.pressed:
                self.pressed = step
                signal.raise_signal(signal.SIGINT)

        pressed = 0

    ctrl_c, recorder = CtrlC(), TimeSeriesRecorder(["lin.x"])
    execution = Execution(linear(fmus["linear"]), step=1e-6, observers=[recorder, ctrl_c], loop="compiled")
    with pytest.raises(KeyboardInterrupt):
        execution.run(100.0)
    assert execution.closed and 0 < ctrl_c.pressed == len(recorder) - 1 == execution.step_count


# ---------------------------------------------------------------------- when it does not run
class EveryStep(Observer):
    def communication_point(self, step, time):
        pass


def loop_of(system, **options):
    with Execution(system, step=H, **options) as execution:
        execution.initialize()
        return execution.compiled


@pytest.mark.parametrize("case, words", [
    ("string", "fmi2GetString of instance 'src' has no compiled twin"),
    ("observer", "is told of every communication point"),
    ("recorders", "more than one recorder"),
    ("loop", "algebraic loop"),
])
def test_loop_compiled_says_why_it_cannot_run_an_execution_and_auto_falls_back(fmus, case, words, caplog):
    system, observers = chain(fmus), [TimeSeriesRecorder(CHAIN)]
    if case == "string":
        observers = [TimeSeriesRecorder()]   # every output, src.label among them
    elif case == "observer":
        observers.append(EveryStep())
    elif case == "recorders":
        observers.append(TimeSeriesRecorder(["int.x"]))
    elif case == "loop":
        system = linear(fmus["linear"], d=0.5)
        system.add_instance("back", fmus["linear"])
        system.set_start("back.d", -0.5)
        system.connect("lin.y", "back.u")
        system.connect("back.y", "lin.u")
        observers = []
    with pytest.raises(OrchestrationError, match=f"the compiled loop cannot run this execution: .*{words}"):
        loop_of(system, observers=observers, loop="compiled")
    with caplog.at_level(logging.DEBUG, logger="orchestration.master.execution"):
        assert loop_of(system, observers=observers) is None
    assert any("the Python loop steps this execution" in r.getMessage() and words.split()[-1] in r.getMessage()
               for r in caplog.records)


def test_progress_observers_and_the_python_choice(fmus):
    assert loop_of(chain(fmus), observers=[TimeSeriesRecorder(CHAIN), ProgressLog()]) is not None
    assert loop_of(chain(fmus), observers=[TimeSeriesRecorder(CHAIN)], loop="python") is None
    assert loop_of(linear(fmus["linear"]), tolerance=1e-3) is None   # error-controlled steps: Python's
    with pytest.raises(ValueError, match="loop must be 'auto', 'compiled' or 'python'"):
        Execution(chain(fmus), loop="c")


def test_timing_reports_the_compiled_loops_calls(fmus):
    with Execution(typed(fmus), step=1e-3, observers=[TimeSeriesRecorder(TYPED)], timing=True,
                   loop="compiled") as execution:
        execution.run(0.5)
        report = execution.timing()
    assert report.steps == 500 and set(report.fmu) == {"src", "lin", "p", "q", "r", "g", "e"}
    assert report.calls["p"] == 500 * 1 + sum(a.instance == "p" for a in execution._exchange) * 500
    assert all(seconds > 0 for seconds in report.fmu.values())
    assert 0 < report.instrumentation < report.wall and report.master > 0
    assert math.isfinite(report.per_step_us(report.master))


# ---------------------------------------------------------------------- the C part
def test_the_c_part_compiles_into_its_cache_and_says_why_it_cannot(tmp_path, monkeypatch, fmus, caplog):
    monkeypatch.setenv("ORCHESTRATION_MASTER_CACHE", str(tmp_path / "cache"))
    library = native._load("stepping")
    assert [p.name for p in (tmp_path / "cache").iterdir()] == [Path(library._name).name]
    assert hasattr(library, "cloop_run") and hasattr(library, "cloop_run_parallel")
    monkeypatch.setenv("CC", "false")   # a compiler that fails
    with pytest.raises(native.NativeUnavailable, match=r"compiling stepping.c failed \(false "):
        native._load("stepping")
    monkeypatch.setenv("CC", str(tmp_path / "no-such-compiler"))
    with pytest.raises(native.NativeUnavailable, match="compiling stepping.c into .* failed"):
        native._load("stepping")

    def unavailable():
        raise native.NativeUnavailable("no C compiler (set CC, or install gcc)")

    monkeypatch.setattr(compiled, "_library", unavailable)
    with caplog.at_level(logging.DEBUG, logger="orchestration.master.execution"):
        assert loop_of(chain(fmus), observers=[TimeSeriesRecorder(CHAIN)]) is None
    assert any("the Python loop steps this execution: no C compiler" in r.getMessage() for r in caplog.records)
    with pytest.raises(OrchestrationError, match="the compiled loop cannot run this execution: no C compiler"):
        loop_of(chain(fmus), loop="compiled")


@pytest.mark.parametrize("algorithm, threads", [("gauss-seidel", 1), ("jacobi", 1), ("jacobi", 2)])
@pytest.mark.parametrize("limit", ["set_limit", "get_limit"])
def test_a_get_or_set_that_fails_mid_run_fails_both_loops_alike(fmus, limit, algorithm, threads):
    """src.y = t drives flaky.u; past 0.35 the set of u, or the get of y, fails (the exchange's
    call, after the step: the point is the one after it, as in the Python loop)."""
    def system():
        built = chain(fmus)
        built.add_instance("flaky", fmus["flaky"])
        built.set_start(f"flaky.{limit}", 0.35)
        built.connect("src.y", "flaky.u")
        return built

    outcomes = by_both_loops(system, 1.0, [*CHAIN, "flaky.y"], step=H, algorithm=algorithm, threads=threads)
    assert_same(outcomes)
    error = outcomes["compiled"].error
    function = "fmi2SetReal" if limit == "set_limit" else "fmi2GetReal"
    # Jacobi reads y before it sets u: y of u = 0.4 is read at the point after
    failing = 0.5 if (limit, algorithm) == ("get_limit", "jacobi") else 0.4
    assert (error.instance, error.function, error.time) == ("flaky", function, pytest.approx(failing))
    assert any("tiny flaky" in m for m in error.messages)
    assert outcomes["compiled"].steps == round(failing / H)   # the step done, its exchange failed
    assert outcomes["compiled"].rows["time"][-1] == pytest.approx(failing - H)
