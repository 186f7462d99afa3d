"""Gauss-Seidel and Jacobi on chains of tiny FMUs: delays, ordering, loops, recording."""

import csv
import io
import logging

import numpy as np
import pytest

from orchestration.master import (AlgebraicLoopError, Execution, GaussSeidel, OrchestrationError, ProgressObserver, System,
                                  TimeSeriesRecorder, VariableRef, simulate, write_csv)
from orchestration.master.algorithms import dependency_schedule, jacobi_schedule
from orchestration.master.network import Network
from tiny_fmus import build_tiny_fmus, chain

H = 0.1


@pytest.fixture(scope="session")
def fmus(tmp_path_factory):
    return build_tiny_fmus(tmp_path_factory.mktemp("tiny_fmus_algorithms"))


def run(system, stop=1.0, **kwargs):
    """Every output of ``system`` from 0 to ``stop``, recorded."""
    recorder = TimeSeriesRecorder()
    with Execution(system, step=H, observers=[recorder], **kwargs) as execution:
        assert execution.run(stop) is None   # the results are the observers'
    return recorder.result()


def test_gauss_seidel_has_no_delay_along_a_feedthrough_chain(fmus):
    result = run(chain(fmus))
    assert len(result) == 11  # t0 and every communication point
    y = 1.0 + result["time"]
    np.testing.assert_allclose(result["src.y"], y, rtol=0, atol=1e-12)
    np.testing.assert_allclose(result["g1.y"], 2 * y, rtol=0, atol=1e-12)
    np.testing.assert_allclose(result["g2.y"], 6 * y, rtol=0, atol=1e-12)
    # the integrator sees 6*y(t_k) over [t_k, t_k + h]: forward Euler of the same signal
    expected = np.concatenate([[0.0], np.cumsum(H * 6 * y[:-1])])
    np.testing.assert_allclose(result["int.x"], expected, rtol=0, atol=1e-12)


def test_jacobi_delays_one_step_per_connection(fmus):
    result = run(chain(fmus), algorithm="jacobi")
    y = 1.0 + result["time"]
    delayed = lambda signal, n: np.concatenate([np.full(n, signal[0]), signal[:-n]])  # noqa: E731
    np.testing.assert_allclose(result["src.y"], y, rtol=0, atol=1e-12)
    np.testing.assert_allclose(result["g1.y"], 2 * delayed(y, 1), rtol=0, atol=1e-12)
    np.testing.assert_allclose(result["g2.y"], 6 * delayed(y, 2), rtol=0, atol=1e-12)
    u = 6 * delayed(y, 2)  # the integrator is set at t_k to the g2.y read at t_k
    np.testing.assert_allclose(result["int.x"], np.concatenate([[0.0], np.cumsum(H * u[:-1])]), atol=1e-12)


def test_initialization_propagates_in_dependency_order_for_both_algorithms(fmus):
    for algorithm in ("gauss-seidel", "jacobi"):
        result = run(chain(fmus), stop=0.0, algorithm=algorithm)
        assert len(result) == 1
        assert result["g2.y"][0] == pytest.approx(6.0)  # 3 * 2 * (1 + 0), through two feedthroughs


def test_communication_points_are_computed_not_accumulated(fmus):
    start, step, n = 0.3, 0.1, 40
    recorder = TimeSeriesRecorder()
    with Execution(chain(fmus), start=start, step=step, observers=[recorder]) as execution:
        execution.run(start + n * step)
    result = recorder.result()
    assert len(result) == n + 1
    assert np.array_equal(result["time"], start + np.arange(n + 1) * step)
    assert execution.time == start + n * step
    np.testing.assert_allclose(result["src.y"], 1.0 + result["time"], rtol=0, atol=1e-12)


def test_gauss_seidel_orders_a_closed_loop_like_the_robot(fmus):
    """trajectory-like source and plant-like integrator first, then the controller-like gain."""
    system = System()
    system.add_instance("ctrl", fmus["gain"])  # added first: the order comes from the graph
    system.add_instance("plant", fmus["integrator"])
    system.add_instance("traj", fmus["source"])
    system.connect("traj.flag", "ctrl.enable")
    system.connect("plant.x", "ctrl.u")
    system.connect("ctrl.y", "plant.u")
    steps = dependency_schedule(Network.from_system(system))
    assert [(t.kind, t.instance) for t in steps] == [
        ("get", "plant"),
        ("get", "traj"),
        ("set", "ctrl"),
        ("get", "ctrl"),
        ("set", "plant"),
    ]
    assert steps[2].kind == "set" and set(steps[2].names) == {"u", "enable"}  # one batch
    jacobi = jacobi_schedule(Network.from_system(system))
    assert [t.kind for t in jacobi] == ["get"] * 3 + ["set"] * 2


def ref(text):
    return VariableRef.parse(text)


def test_a_recorded_only_output_joins_the_read_after_the_inputs_are_set():
    """a.y depends on a.u, a.z on nothing: z is read with y, in one call after setting a.u."""
    deps = {ref("a.y"): frozenset({"u"}), ref("a.z"): frozenset(), ref("b.w"): frozenset()}
    network = Network(("a", "b"), (ref("a.y"), ref("a.z"), ref("b.w")), {ref("a.u"): ref("b.w")}, deps, deps)
    assert [str(t) for t in dependency_schedule(network)] == ["get b.{w}", "set a.{u}", "get a.{y, z}"]
    # but an output that an input waits for is read at once, before the feedthrough ones
    network = Network(
        ("a", "b"),
        (ref("a.y"), ref("a.z"), ref("b.w")),
        {ref("a.u"): ref("b.w"), ref("b.v"): ref("a.z")},
        deps,
        deps,
    )
    assert [str(t) for t in dependency_schedule(network)] == [
        "get a.{z}", "get b.{w}", "set a.{u}", "get a.{y}", "set b.{v}"
    ]


def test_feedback_through_a_non_feedthrough_element_is_no_loop(fmus):
    system = System()
    system.add_instance("gain", fmus["gain"])
    system.add_instance("int", fmus["integrator"])
    system.set_start("gain.k", -1.0)
    system.set_start("int.x0", 1.0)
    system.connect("int.x", "gain.u")
    system.connect("gain.y", "int.u")
    result = run(system, stop=2.0)
    k = np.arange(len(result))
    np.testing.assert_allclose(result["int.x"], (1 - H) ** k, rtol=1e-12)  # x' = -x, forward Euler


def test_a_refused_algebraic_loop_is_reported_before_any_fmu_is_loaded(fmus, monkeypatch):
    import fmpy.fmi2

    instantiated = []
    monkeypatch.setattr(fmpy.fmi2.FMU2Slave, "instantiate", lambda self, **kw: instantiated.append(self))
    system = System()
    system.add_instance("g1", fmus["gain"])
    system.add_instance("g2", fmus["gain"])
    system.connect("g1.y", "g2.u")
    system.connect("g2.y", "g1.u")
    with pytest.raises(AlgebraicLoopError) as info:
        Execution(system, algorithm=GaussSeidel(loops=False))
    assert [str(ref) for ref in info.value.cycle] == ["g1.y", "g2.u", "g2.y", "g1.u", "g1.y"]
    assert "g1.y -> g2.u -> g2.y -> g1.u -> g1.y" in str(info.value)
    assert instantiated == []


def test_a_missing_dependencies_attribute_means_all_inputs(fmus):
    """pythonfmu's default XML: x depends on u per FMI 2.0, so the feedback loop is algebraic."""
    system = System()
    system.add_instance("gain", fmus["gain"])
    system.add_instance("int", fmus["integrator_default_xml"])
    system.connect("int.x", "gain.u")
    system.connect("gain.y", "int.u")
    with pytest.raises(AlgebraicLoopError, match=r"gain\.y -> int\.u -> int\.x -> gain\.u -> gain\.y"):
        Execution(system, algorithm=GaussSeidel(loops=False))


def test_jacobi_starts_a_feedthrough_loop_from_its_solution(fmus):
    """Initialization solves the loop g1.y = 0.5 g2.y, g2.y = g1.y (whatever g1.u's start): 0.
    (Jacobi's one-step delays in a loop: test_c_fmu and test_loops.)"""
    system = System()
    system.add_instance("g1", fmus["gain"])
    system.add_instance("g2", fmus["gain"])
    system.set_start("g1.u", 1.0)
    system.set_start("g1.k", 0.5)
    system.connect("g1.y", "g2.u")
    system.connect("g2.y", "g1.u")
    result = run(system, stop=0.5, algorithm="jacobi")
    np.testing.assert_array_equal(result["g1.y"], 0.0)
    np.testing.assert_array_equal(result["g2.y"], 0.0)


def test_integer_and_boolean_values_are_exchanged(fmus):
    system = System()
    system.add_instance("src", fmus["source"])
    system.add_instance("g", fmus["gain"])
    system.set_start("src.flag_time", 0.45)
    system.connect("src.y", "g.u")
    system.connect("src.n", "g.sign")
    system.connect("src.flag", "g.enable")
    result = run(system)
    assert result.dtype["src.n"] == np.int32 and result.dtype["src.flag"] == np.bool_
    assert list(result["src.n"]) == list(range(11))
    assert list(result["src.flag"]) == [False] * 5 + [True] * 6
    expected = np.where(result["src.flag"], result["src.n"] * result["src.y"], 0.0)
    np.testing.assert_allclose(result["g.y"], expected, rtol=0, atol=1e-12)


def test_string_values_are_exchanged_through_feedthrough(fmus, tmp_path):
    system = chain(fmus)
    system.set_start("src.flag_time", 0.25)
    system.connect("src.label", "g1.tag")
    system.connect("g1.tag_out", "g2.tag")
    result = run(system, stop=0.5)
    assert result.dtype["g2.tag_out"] == object
    assert list(result["g2.tag_out"]) == ["low"] * 3 + ["high"] * 3  # no delay with Gauss-Seidel
    assert list(run(system, stop=0.5, algorithm="jacobi")["g2.tag_out"]) == ["low"] * 5 + ["high"]
    path = tmp_path / "s.csv"
    write_csv(path, result)
    with open(path, newline="") as file:
        rows = list(csv.reader(file))
    column = rows[0].index("g2.tag_out")
    assert [row[column] for row in rows[1:]] == list(result["g2.tag_out"])


def test_the_recorder_records_a_chosen_list_including_inputs_and_parameters(fmus, tmp_path):
    recorder = TimeSeriesRecorder(["g2.u", "g1.k", "src.y"], path=tmp_path / "out" / "chain.csv")
    with Execution(chain(fmus), step=H, observers=[recorder]) as execution:
        execution.run(0.5)
        assert execution.value("g2.u") == pytest.approx(2 * 1.5)
    result = recorder.result()
    assert result.dtype.names == ("time", "g2.u", "g1.k", "src.y")
    np.testing.assert_allclose(result["g2.u"], 2 * result["src.y"], atol=1e-12)
    assert np.all(result["g1.k"] == 2.0)
    lines = (tmp_path / "out" / "chain.csv").read_text().splitlines()
    assert lines[0] == "time,g2.u,g1.k,src.y"
    assert len(lines) == 1 + len(result)
    rows = np.array([[float(x) for x in line.split(",")] for line in lines[1:]])
    for j, name in enumerate(result.dtype.names):
        assert np.array_equal(rows[:, j], result[name])  # exact round trip


def test_the_default_recorder_records_every_output(fmus):
    result = run(chain(fmus), stop=0.2)
    assert result.dtype.names == (
        "time", "src.y", "src.n", "src.flag", "src.label", "g1.y", "g1.tag_out", "g2.y", "g2.tag_out", "int.x"
    )


def test_run_can_continue_and_grows_the_recording(fmus):
    recorder = TimeSeriesRecorder(capacity=2)
    with Execution(chain(fmus), step=H, observers=[recorder]) as execution:
        execution.run(0.4)
        assert execution.step_count == 4
        execution.run(1.0)
        with pytest.raises(ValueError, match="before the current time"):
            execution.run(0.5)
    assert np.array_equal(recorder.result(), run(chain(fmus)))


def test_a_stop_between_communication_points_ends_at_the_last_one_before(fmus, caplog):
    with caplog.at_level(logging.WARNING, logger="orchestration"):
        result = run(chain(fmus), stop=0.55)
    assert result["time"][-1] == pytest.approx(0.5)
    assert any("not t0 + k*h" in r.getMessage() for r in caplog.records)


def test_timing_separates_fmu_time_from_the_master_time(fmus):
    with Execution(chain(fmus), step=H, observers=[TimeSeriesRecorder()], timing=True) as execution:
        execution.run(1.0)
        report = execution.timing()
    assert report.steps == 10
    assert set(report.fmu) == {"src", "g1", "g2", "int"}
    assert all(seconds > 0 for seconds in report.fmu.values())
    assert 0 < report.master < report.wall
    assert report.calls["src"] == 10 * 5  # doStep + one get per type recorded: y, n, flag, label
    assert "master (own time)" in str(report)
    with Execution(chain(fmus)) as untimed, pytest.raises(OrchestrationError, match="timing=True"):
        untimed.timing()


def test_the_progress_bar_is_drawn_only_on_a_terminal(fmus):
    class Terminal(io.StringIO):
        def isatty(self):
            return True

    for stream, drawn in ((io.StringIO(), False), (Terminal(), True)):
        with Execution(chain(fmus), step=H, observers=[ProgressObserver(stream=stream)]) as execution:
            execution.run(1.0)
        text = stream.getvalue()
        assert ("100.0%" in text) is drawn
        if drawn:
            assert text.endswith("\n") and "real time" in text


def test_simulate_is_a_one_call_run(fmus, tmp_path):
    path = tmp_path / "r.csv"
    result = simulate(chain(fmus), 1.0, step=H, result_path=path, progress=False)
    assert np.array_equal(result, run(chain(fmus)))
    assert path.exists()


def test_write_csv_writes_booleans_as_integers(tmp_path):
    data = np.zeros(2, dtype=[("time", float), ("a.b[1]", bool), ("a.n", np.int32)])
    data["time"] = [0.0, 0.1]
    data["a.b[1]"] = [False, True]
    write_csv(tmp_path / "x.csv", data)
    assert (tmp_path / "x.csv").read_text().splitlines() == ["time,a.b[1],a.n", "0.0,0,0", "0.1,1,0"]
