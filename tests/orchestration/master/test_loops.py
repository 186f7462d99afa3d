"""Algebraic loops solved at every communication point (and in initialization).

The loop: p (TinyLinear in C: x' = a x + b u, y = c x + d u, d = 1) and g (a pythonfmu gain,
y = k u when enabled) with p.y -> g.u and g.y -> p.u, so y_p = c x_p + k y_p: a loop of gain k
with the solution y_p = c x_p / (1 - k). The gain is enabled by a source's flag from t = 0.5, so
the loop is trivial before and algebraic after: fixed-point iteration contracts for |k| < 1 and
diverges for |k| > 1, where Newton solves it.
"""

import numpy as np
import pytest
from tiny_fmus import build_tiny_fmus
from tiny_fmus.c_fmu import state_feedback

from orchestration.master import (
    AlgebraicLoopError,
    Execution,
    GaussSeidel,
    LoopSettings,
    System,
    TimeSeriesRecorder,
    read_csv,
)

H = 0.1
A, B, C, X0 = -1.0, 2.0, 1.0, 1.0
FLAG = 0.45   # the gain is enabled from t = 0.5


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    return build_tiny_fmus(tmp_path_factory.mktemp("tiny_fmus_loops"))


def gain_loop(tiny, c_fmus, k: float, flag_time: float = FLAG) -> System:
    system = System("gain_loop")
    system.add_instance("src", tiny["source"])
    system.add_instance("p", c_fmus["deps"])
    system.add_instance("g", tiny["gain"])
    for name, value in {"a": A, "b": B, "c": C, "d": 1.0, "x0": X0}.items():
        system.set_start(f"p.{name}", value)
    system.set_start("g.k", k)
    system.set_start("src.flag_time", flag_time)
    system.connect("src.flag", "g.enable")
    system.connect("p.y", "g.u")
    system.connect("g.y", "p.u")
    return system


def expected(k: float, stop: float, flag_time: float = FLAG) -> dict[str, np.ndarray]:
    """The loop solved exactly at each t_n, then x stepped with u = g.y held (zero-order hold)."""
    t = np.round(np.arange(0, stop + H / 2, H), 12)
    phi, gamma = np.exp(A * H), np.expm1(A * H) / A * B
    x, y, u = np.empty_like(t), np.empty_like(t), np.empty_like(t)
    x[0] = X0
    for n in range(len(t)):
        gain = k if t[n] >= flag_time else 0.0
        y[n] = C * x[n] / (1 - gain)
        u[n] = gain * y[n]
        if n + 1 < len(t):
            x[n + 1] = phi * x[n] + gamma * u[n]
    return {"time": t, "p.x": x, "p.y": y, "g.y": u}


def run(system: System, stop: float = 1.0, **options):
    recorder = TimeSeriesRecorder(["p.x", "p.y", "g.y"])
    with Execution(system, step=H, observers=[recorder], **options) as execution:
        execution.run(stop)
        statistics = execution.loop_statistics()
    return recorder.result(), statistics


def assert_matches(result, reference, rtol=1e-7):
    """Within what the default tolerances allow: the residual (1e-8 |y|) over 1 - k."""
    for name in ("p.x", "p.y", "g.y"):
        np.testing.assert_allclose(result[name], reference[name], rtol=rtol, atol=1e-10, err_msg=name)


@pytest.mark.parametrize("method", ["fixed-point", "auto", "newton"])
def test_a_contracting_loop_is_solved(tiny, c_fmus, method):
    result, statistics = run(gain_loop(tiny, c_fmus, k=0.5), loops=LoopSettings(method=method))
    assert_matches(result, expected(0.5, 1.0))
    [(name, (solves, mean, most))] = statistics.items()
    assert name == "p.y -> g.u -> g.y -> p.u -> p.y"
    assert solves == 11 and 1 <= mean <= most <= 40   # t0 and 10 steps


@pytest.mark.parametrize("method", ["auto", "newton"])
def test_newton_solves_a_loop_that_does_not_contract(tiny, c_fmus, method):
    result, _ = run(gain_loop(tiny, c_fmus, k=1.6), loops=LoopSettings(method=method))
    assert_matches(result, expected(1.6, 1.0))


def test_relaxation_makes_a_diverging_fixed_point_iteration_converge(tiny, c_fmus):
    """x <- x + w (G(x) - x) with G(x) = 1.6 x + c: contracts for w < 2 / 2.6, here 0.5."""
    result, _ = run(gain_loop(tiny, c_fmus, k=-1.6), loops=LoopSettings(method="fixed-point", relaxation=0.5))
    assert_matches(result, expected(-1.6, 1.0))


def test_a_loop_that_is_not_solved_names_itself_the_residual_and_the_iterations_and_keeps_the_rows(
        tiny, c_fmus, tmp_path):
    path = tmp_path / "loop.csv"
    recorder = TimeSeriesRecorder(["p.x", "p.y"], path=path)
    system = gain_loop(tiny, c_fmus, k=1.6)
    with pytest.raises(AlgebraicLoopError) as info:
        with Execution(system, step=H, observers=[recorder],
                       loops=LoopSettings(method="fixed-point", max_iterations=30)) as execution:
            execution.run(1.0)
    error = info.value
    assert error.time == pytest.approx(0.5) and error.iterations == 30 and error.residual > 1
    text = str(error)
    assert "algebraic loop p.y -> g.u -> g.y -> p.u -> p.y not solved at t=0.5" in text
    assert "no convergence in 30 iterations" in text and "after 30 iteration(s)" in text
    rows = read_csv(tmp_path / "loop.partial.csv")
    np.testing.assert_allclose(rows["time"], [0, 0.1, 0.2, 0.3, 0.4])
    assert not path.exists()


def test_a_loop_without_a_unique_solution_is_reported_as_singular(tiny, c_fmus):
    with pytest.raises(AlgebraicLoopError, match="singular"):
        run(gain_loop(tiny, c_fmus, k=1.0), loops=LoopSettings(method="newton"))


def test_a_loop_is_solved_in_initialization_too(tiny, c_fmus):
    result, _ = run(gain_loop(tiny, c_fmus, k=0.5, flag_time=0.0), stop=0.3)
    assert result["p.y"][0] == pytest.approx(C * X0 / (1 - 0.5), rel=1e-8)
    assert_matches(result, expected(0.5, 0.3, flag_time=0.0))


def test_the_algorithm_can_refuse_loops_before_any_fmu_is_loaded(tiny, c_fmus):
    with pytest.raises(AlgebraicLoopError, match=r"p\.y -> g\.u -> g\.y -> p\.u -> p\.y cannot be ordered"):
        Execution(gain_loop(tiny, c_fmus, k=0.5), algorithm=GaussSeidel(loops=False))


def test_a_loop_through_a_variable_that_is_not_real_is_refused_before_loading(tiny):
    """A String loop: g1.tag_out -> g2.tag -> g2.tag_out -> g1.tag (feedthrough both ways)."""
    system = System()
    system.add_instance("g1", tiny["gain"])
    system.add_instance("g2", tiny["gain"])
    system.connect("g1.tag_out", "g2.tag")
    system.connect("g2.tag_out", "g1.tag")
    with pytest.raises(AlgebraicLoopError, match="of type String, and only loops of Real variables are iterated"):
        Execution(system)


def test_the_timing_report_shows_the_iterations_per_point(tiny, c_fmus):
    with Execution(gain_loop(tiny, c_fmus, k=0.5), step=H, timing=True) as execution:
        execution.run(1.0)
        report = execution.timing()
    [(solves, mean, most)] = report.loops.values()
    assert solves == 11 and mean <= most
    assert "algebraic loop p.y -> g.u -> g.y -> p.u -> p.y: 11 solves" in str(report)


# ---------------------------------------------------------------- FMUs that declare no dependencies
def record(system: System, algorithm: str = "gauss-seidel") -> np.ndarray:
    recorder = TimeSeriesRecorder(["p.x", "q.x", "q.y"])
    with Execution(system, step=H, algorithm=algorithm, observers=[recorder]) as execution:
        execution.run(2.0)
    return recorder.result()


def test_an_fmu_without_declared_dependencies_in_a_feedback_loop(c_fmus):
    """Declared (the truth), undeclared and solved as a loop, undeclared but stated by the user
    (no feedthrough: only q.y's dependency on q.u is then lost, which changes nothing here as
    q.y feeds nothing): the same result, bit for bit; Jacobi reads q.y before q.u is set."""
    truth = record(state_feedback(c_fmus["deps"]))
    solved = record(state_feedback(c_fmus["no_deps"]))
    stated = record(state_feedback(c_fmus["no_deps"], feedthrough=False))
    for name in ("p.x", "q.x"):
        np.testing.assert_array_equal(solved[name], truth[name])
        np.testing.assert_array_equal(stated[name], truth[name])
    np.testing.assert_array_equal(solved["q.y"], truth["q.x"] + truth["p.x"])
    # Jacobi: the states are the same (no feedthrough on the connections); q.y lags by q.u's step
    jacobi = record(state_feedback(c_fmus["no_deps"]), algorithm="jacobi")
    np.testing.assert_array_equal(jacobi["p.x"], truth["p.x"])
    np.testing.assert_array_equal(jacobi["q.y"][1:], truth["q.x"][1:] + truth["p.x"][:-1])
