"""The master against an FMU written in C: TinyLinear (tests/tiny_fmus/c/tiny_linear.c).

x' = a x + b u, y = c x + d u, integrated exactly with u held over each step; compiled here with
the C compiler (skipped when there is none, unless CI is set).
"""

import contextlib
import shutil

import numpy as np
import pytest
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2Discard,
    fmi2Error,
    fmi2LastSuccessfulTime,
    fmi2Terminated,
)
from fmpy.validation import validate_fmu
from tiny_fmus import build_tiny_fmus
from tiny_fmus.c_fmu import build_c_fmu, state_feedback

from orchestration.master import (
    AlgebraicLoopError,
    Execution,
    GaussSeidel,
    System,
    SystemDescriptionError,
    TimeSeriesRecorder,
)
from orchestration.master.fmu_log import FmuLog

H = 0.1


def exact_x(t, a, b, x0, u):
    """x(t) of x' = a x + b u with u constant."""
    t = np.asarray(t, dtype=float)
    return x0 + b * u * t if a == 0 else np.exp(a * t) * x0 + np.expm1(a * t) / a * b * u


def zoh(a, b, h=H):
    """x_{k+1} = phi x_k + gamma u_k: the exact discretization with u held."""
    return np.exp(a * h), (h if a == 0 else np.expm1(a * h) / a) * b


@contextlib.contextmanager
def slave(fmu, **starts):
    """An initialized FMU2Slave of ``fmu`` at t=0, its value references and its log."""
    md = read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    folder = extract(str(fmu))
    log = FmuLog("lin", 50)
    callbacks = log.callbacks()
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=folder, modelIdentifier=md.coSimulation.modelIdentifier,
                    instanceName="lin")
    try:
        fmu.instantiate(callbacks=callbacks, loggingOn=True)
        fmu.setupExperiment(startTime=0.0)
        fmu.setReal([vr[name] for name in starts], list(starts.values()))
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        yield fmu, vr, log
    finally:
        fmu.freeInstance()
        log.close()
        shutil.rmtree(folder, ignore_errors=True)


# ---------------------------------------------------------------------- the FMU itself
@pytest.mark.parametrize("variant", ["deps", "no_deps"])
def test_validate_fmu_reports_no_problem(c_fmus, variant):
    assert validate_fmu(str(c_fmus[variant])) == []


def test_model_structure_declares_feedthrough_to_y_only(c_fmus):
    md = read_model_description(str(c_fmus["deps"]))
    assert md.coSimulation.canGetAndSetFMUstate and md.coSimulation.canSerializeFMUstate
    assert {u.variable.name: [d.name for d in u.dependencies] for u in md.outputs} == {"y": ["u"], "x": []}
    md = read_model_description(str(c_fmus["no_deps"]))
    assert [u.dependencies for u in md.outputs] == [None, None]  # "depends on every input"


@pytest.mark.parametrize("a", [-2.0, 0.0, 0.7])
def test_simulate_fmu_gives_the_exact_solution_for_a_constant_input(c_fmus, a):
    b, c, d, x0, u = 3.0, -0.5, 0.25, 0.5, 1.5
    signal = np.array([(0.0, u), (2.0, u)], dtype=[("time", float), ("u", float)])
    result = simulate_fmu(str(c_fmus["deps"]), start_values={"a": a, "b": b, "c": c, "d": d, "x0": x0},
                          input=signal, output_interval=H, stop_time=2.0)
    assert len(result) == 21
    x = exact_x(result["time"], a, b, x0, u)
    np.testing.assert_allclose(result["x"], x, rtol=0, atol=1e-12)
    np.testing.assert_allclose(result["y"], c * x + d * u, rtol=0, atol=1e-12)


def test_requests_the_end_of_the_simulation_at_stop_at(c_fmus):
    with slave(c_fmus["deps"], a=-1.0, x0=1.0, stop_at=0.25) as (fmu, vr, log):
        fmu.setReal([vr["u"]], [2.0])
        for t in (0.0, 0.1):
            fmu.doStep(t, H)
            assert fmu.getBooleanStatus(fmi2Terminated) is False
        with pytest.raises(FMICallException) as failure:
            fmu.doStep(0.2, H)
        assert failure.value.status == fmi2Discard
        assert fmu.getBooleanStatus(fmi2Terminated) is True
        assert fmu.getRealStatus(fmi2LastSuccessfulTime) == 0.25
        # it advanced to stop_at, not to 0.3
        assert fmu.getReal([vr["x"]])[0] == pytest.approx(exact_x(0.25, -1.0, 1.0, 1.0, 2.0), abs=1e-12)
        assert any("stop_at = 0.25 reached" in m for m in log.messages)
        fmu.terminate()  # allowed after a discarded step


def test_fmu_state_rolls_back_exactly(c_fmus):
    with slave(c_fmus["deps"], a=-0.7, b=2.0, x0=1.0) as (fmu, vr, _):
        fmu.setReal([vr["u"]], [1.0])
        fmu.doStep(0.0, H)
        state = fmu.getFMUstate()
        serialized = fmu.serializeFMUstate(state)
        saved = fmu.getReal([vr["x"], vr["y"]])
        fmu.setReal([vr["u"]], [5.0])
        fmu.doStep(H, H)
        fmu.doStep(2 * H, H)
        fmu.setFMUstate(state)
        assert fmu.getReal([vr["x"], vr["y"]]) == saved  # bit for bit
        assert fmu.getRealStatus(fmi2LastSuccessfulTime) == H
        fmu.doStep(H, H)  # from the restored time; u is restored to 1 too
        after = fmu.getReal([vr["x"]])[0]
        assert after == pytest.approx(exact_x(2 * H, -0.7, 2.0, 1.0, 1.0), abs=1e-12)
        restored = fmu.deSerializeFMUstate(serialized)
        fmu.setFMUstate(restored)
        assert fmu.getReal([vr["x"], vr["y"]]) == saved
        fmu.doStep(H, H)
        assert fmu.getReal([vr["x"]])[0] == after
        fmu.freeFMUstate(state)
        fmu.freeFMUstate(restored)


def test_unknown_value_references_and_calls_in_the_wrong_state_are_logged_errors(c_fmus):
    with slave(c_fmus["deps"]) as (fmu, vr, log):
        with pytest.raises(FMICallException) as failure:
            fmu.getReal([99])
        assert failure.value.status == fmi2Error
        assert "fmi2GetReal: unknown value reference 99" in log.messages[-1]
    with slave(c_fmus["deps"]) as (fmu, vr, log):
        with pytest.raises(FMICallException):
            fmu.setReal([vr["a"]], [2.0])
        assert "a is a fixed parameter" in log.messages[-1]
    with slave(c_fmus["deps"]) as (fmu, vr, log):
        with pytest.raises(FMICallException):
            fmu.doStep(0.5, H)  # the FMU is at t = 0
        assert "is not the FMU's time" in log.messages[-1]
        with pytest.raises(FMICallException):
            fmu.doStep(0.0, H)  # after an error, only reset, free, get and FMU state calls
        assert "fmi2DoStep is not allowed in the error state" in log.messages[-1]


def test_a_wrong_guid_is_refused_with_a_message(c_fmus):
    md = read_model_description(str(c_fmus["deps"]))
    folder = extract(str(c_fmus["deps"]))
    log = FmuLog("lin", 50)
    callbacks = log.callbacks()
    fmu = FMU2Slave(guid="{not-the-guid}", unzipDirectory=folder, modelIdentifier="TinyLinear", instanceName="lin")
    try:
        with pytest.raises(Exception, match="Failed to instantiate"):
            fmu.instantiate(callbacks=callbacks, loggingOn=False)  # errors are logged anyway
        [message] = log.messages
        assert message.endswith(f"logStatusError: fmi2Instantiate: wrong GUID, expected {md.guid}")
    finally:
        fmu.freeLibrary()
        log.close()
        shutil.rmtree(folder, ignore_errors=True)


# ---------------------------------------------------------------------- in the master
def test_master_drives_it_from_a_python_source_with_zero_order_hold(c_fmus, tmp_path):
    a, b, c, d, x0 = -1.5, 2.0, 0.5, 0.75, 0.2
    offset, slope = 1.0, -0.5
    system = System("c")
    system.add_instance("src", build_tiny_fmus(tmp_path)["source"])
    system.add_instance("lin", c_fmus["deps"])
    for name, value in {"a": a, "b": b, "c": c, "d": d, "x0": x0}.items():
        system.set_start(f"lin.{name}", value)
    system.set_start("src.offset", offset)
    system.set_start("src.slope", slope)
    system.connect("src.y", "lin.u")
    recorder = TimeSeriesRecorder(["src.y", "lin.x", "lin.y"])
    with Execution(system, step=H, observers=[recorder]) as execution:
        execution.run(2.0)
    result = recorder.result()
    t = result["time"]
    u = offset + slope * t
    phi, gamma = zoh(a, b)
    x = np.empty_like(t)
    x[0] = x0
    for k in range(len(t) - 1):
        x[k + 1] = phi * x[k] + gamma * u[k]
    assert len(t) == 21
    np.testing.assert_allclose(result["src.y"], u, rtol=0, atol=1e-12)
    np.testing.assert_allclose(result["lin.x"], x, rtol=0, atol=1e-12)
    # Gauss-Seidel reads y after setting u at t_k: the feedthrough d*u_k has no delay
    np.testing.assert_allclose(result["lin.y"], c * x + d * u, rtol=0, atol=1e-12)


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_master_runs_a_feedback_loop_of_two_c_fmus(c_fmus, algorithm):
    recorder = TimeSeriesRecorder(["p.x", "q.x", "q.y"])
    with Execution(state_feedback(c_fmus["deps"]), step=H, algorithm=algorithm, observers=[recorder]) as execution:
        execution.run(3.0)
    result = recorder.result()
    (phi_p, gamma_p), (phi_q, gamma_q) = zoh(-1.0, 0.5), zoh(-0.3, -2.0)
    step = np.array([[phi_p, gamma_p], [gamma_q, phi_q]])  # each holds the other's x over the step
    x = [np.array([1.0, 0.0])]
    for _ in range(30):
        x.append(step @ x[-1])
    x = np.array(x)
    np.testing.assert_allclose(result["p.x"], x[:, 0], rtol=0, atol=1e-12)
    np.testing.assert_allclose(result["q.x"], x[:, 1], rtol=0, atol=1e-12)
    # q.y = q.x + q.u, q.u = p.x: Gauss-Seidel reads q.y after setting q.u, Jacobi before
    u = x[:, 0] if algorithm == "gauss-seidel" else np.concatenate([x[:1, 0], x[:-1, 0]])
    np.testing.assert_allclose(result["q.y"], x[:, 1] + u, rtol=0, atol=1e-12)


def test_without_declared_dependencies_the_loop_is_algebraic(c_fmus):
    """No dependencies attribute: x reads as depending on u, so p.x -> q.u -> q.x -> p.u -> p.x."""
    with pytest.raises(AlgebraicLoopError, match="p.x -> q.u -> q.x -> p.u -> p.x"):
        Execution(state_feedback(c_fmus["no_deps"]), step=H, algorithm=GaussSeidel(loops=False))


def test_master_refuses_a_c_fmu_that_is_not_fmi_2(c_fmus, tmp_path):
    fmu = build_c_fmu(tmp_path, "TinyLinearFmi3", fmi_version="3.0")
    with pytest.raises(SystemDescriptionError, match="TinyLinearFmi3"):
        System().add_instance("lin", fmu)
