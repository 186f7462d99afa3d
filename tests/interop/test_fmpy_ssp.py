"""FMPy's SSP runner (``fmpy.ssp.simulation.simulate_ssp``) on the exported SSP, against our Jacobi.

``simulate_ssp`` is a fixed-step loop: for each component in turn it sets the inputs from its
connectors, steps, and reads the outputs; only then are the connections copied. That is Jacobi
(one step of delay per connection, feedthrough outputs included) with two differences:

* no initial exchange: every connector starts at 0.0, so in the first step every input is 0
  (the plant gets u = 0 and grip = false, the controller zero measurements and references);
* each row is stamped with the *start* of its step but holds the values after it: FMPy's row
  i (time t_i) is our row i + 1 (time t_{i+1}); there is no row with the initial values.

It also applies only its ``parameter_set`` argument, not the bindings of the .ssd
(:func:`orchestration.export.fmpy_parameter_set` converts them).

The closed loop runs on the exports of both runtimes (``dualarm export-ssp``, ``--runtime c``), each
against our master on the same FMUs; the standalone FMUs give FMPy the pythonfmu FMUs' numbers,
bit for bit.
"""
from __future__ import annotations

import tempfile
import zipfile
from pathlib import Path
from xml.etree import ElementTree as ET

import numpy as np
import pytest
from fmpy.ssp.simulation import simulate_ssp

from fmus.packaging.names import RUNTIMES
from interop_support import (CHAIN, COMPARED, H, OMEGA, STOP, THETA, THETA_REF, U, master_result, max_difference,
                             reads_as, tiny_chain)
from orchestration.dualarm.closed_loop import fmu_paths
from orchestration.dualarm.export import export_ssp, fmpy_parameter_set
from orchestration.master import System, simulate, write_ssp
from orchestration.master.ssp import NS, SSD, SSD_NAME

pytestmark = [pytest.mark.interop, pytest.mark.slow]

CHAIN_H, CHAIN_STOP = 0.125, 1.0  # exact in binary: FMPy accumulates time += h


def _for_fmpy(ssp: Path) -> Path:
    """``ssp`` without the connectors FMPy 0.3.32's runner mishandles (the tiny FMUs have both).

    String connectors make it raise; an *unconnected* input connector is wired to the source
    of the input connector listed before it (``get_connections`` keeps a stale ``start_p``,
    FMPy issues #690 and #704). The exported closed loop has neither.
    """
    with zipfile.ZipFile(ssp) as archive:
        files = {name: archive.read(name) for name in archive.namelist()}
    root = ET.fromstring(files[SSD_NAME])
    connected = {(c.get("endElement"), c.get("endConnector")) for c in root.iter(f"{{{SSD}}}Connection")}
    for component in root.iter(f"{{{SSD}}}Component"):
        connectors = component.find("ssd:Connectors", NS)
        for connector in list(connectors):
            unconnected = (connector.get("kind") == "input"
                           and (component.get("name"), connector.get("name")) not in connected)
            if unconnected or connector.find("ssc:String", NS) is not None:
                connectors.remove(connector)
    files[SSD_NAME] = ET.tostring(root, encoding="UTF-8", xml_declaration=True)
    with zipfile.ZipFile(ssp, "w") as archive:
        for name, data in files.items():
            archive.writestr(name, data)
    return ssp


def test_fmpy_steps_the_tiny_chain_as_jacobi_from_zero_connectors(tiny, tmp_path, monkeypatch):
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))  # simulate_ssp leaves its extractions
    system = tiny_chain(tiny)
    write_ssp(system, tmp_path / "chain.ssp")
    ssp = _for_fmpy(tmp_path / "chain.ssp")
    r = simulate_ssp(str(ssp), stop_time=CHAIN_STOP, step_size=CHAIN_H, parameter_set=fmpy_parameter_set(ssp))
    n = round(CHAIN_STOP / CHAIN_H)
    t = CHAIN_H * np.arange(n + 1)
    y = 1.0 + t
    assert np.array_equal(r["time"], t[:-1])            # stamped with the step's start ...
    np.testing.assert_allclose(r["src.y"], y[1:], rtol=0, atol=1e-12)  # ... holding its end
    zero = np.zeros(1)
    g1 = 2.0 * np.concatenate([zero, y[1:-1]])          # the first step sees u = 0
    g2 = 3.0 * np.concatenate([zero, g1[:-1]])
    np.testing.assert_allclose(r["g1.y"], g1, rtol=0, atol=1e-12)
    np.testing.assert_allclose(r["g2.y"], g2, rtol=0, atol=1e-12)
    np.testing.assert_allclose(r["int.x"], np.cumsum(CHAIN_H * np.concatenate([zero, g2[:-1]])),
                               rtol=0, atol=1e-12)
    # once the zeros have left the chain, the gains are our Jacobi's, one row later
    jacobi = simulate(system, CHAIN_STOP, step=CHAIN_H, algorithm="jacobi", variables=CHAIN, progress=False)
    for name, delay in (("g1.y", 1), ("g2.y", 2)):
        np.testing.assert_allclose(r[name][delay:], jacobi[name][delay + 1:], rtol=0, atol=1e-12)


@pytest.fixture(scope="module")
def fmpy_runs(exported_ssp, exported_standalone_ssp, tmp_path_factory):
    """runtime -> ``simulate_ssp`` of that runtime's export, 6 s at 1 ms."""
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(tempfile, "tempdir", str(tmp_path_factory.mktemp("fmpy_ssp")))  # it leaves its extractions
        return {runtime: simulate_ssp(str(ssp), stop_time=STOP, step_size=H, parameter_set=fmpy_parameter_set(ssp))
                for runtime, ssp in (("python", exported_ssp), ("c", exported_standalone_ssp))}


@pytest.fixture(params=RUNTIMES)
def fmpy_closed_loop(fmpy_runs, request):
    """``(runtime, FMPy's result)``."""
    return request.param, fmpy_runs[request.param]


def test_fmpy_runs_the_standalone_fmus_bit_for_bit_as_the_pythonfmu_ones(fmpy_runs):
    python, c = fmpy_runs["python"], fmpy_runs["c"]
    assert python.dtype.names == c.dtype.names and len(python) == len(c)
    for name in ("time",) + COMPARED:
        assert np.array_equal(python[name], c[name]), name


def test_fmpy_rows_are_our_rows_one_step_later(fmpy_closed_loop, fmu_dir):
    runtime, fmpy_closed_loop = fmpy_closed_loop
    ours = master_result(fmu_dir, "jacobi", runtime=runtime)
    n = len(fmpy_closed_loop)
    assert n == 6000  # the loop runs while the accumulated time is below 6: 6000 rows here
    np.testing.assert_allclose(fmpy_closed_loop["time"], ours["time"][:n], rtol=0, atol=1e-11)
    for name in THETA_REF:  # the trajectory has no inputs: the same numbers, one row later
        assert np.array_equal(fmpy_closed_loop[name], ours[name][1:n + 1]), name


def test_fmpy_first_step_is_the_plant_and_controller_with_zero_inputs(fmpy_closed_loop, fmu_dir):
    """Where the difference comes from: no initial exchange, the connectors start at 0."""
    runtime, fmpy_closed_loop = fmpy_closed_loop
    for instance, names in (("plant", THETA + OMEGA), ("controller", U)):
        alone = System(instance)  # inputs unconnected: their start values, 0 and false
        alone.add_instance(instance, fmu_paths(fmu_dir, runtime=runtime)[instance])
        if instance == "controller":
            alone.set_start("controller.fuzzy", True)
        first = simulate(alone, H, step=H, algorithm="jacobi", variables=names, progress=False)
        for name in names:
            assert fmpy_closed_loop[name][0] == first[name][1], name


def _worst(result, ours, names, t, since: float = 0.0) -> tuple[str, float, float]:
    """(name, max |FMPy - ours|, its time) over ``names`` from ``t >= since`` on."""
    worst = {name: np.abs(result[name] - ours[name])[t >= since] for name in names}
    name = max(worst, key=lambda n: worst[n].max())
    return name, float(worst[name].max()), round(float(t[t >= since][np.argmax(worst[name])]), 9)


def test_fmpy_and_our_jacobi_differ_only_by_the_decaying_first_step(fmpy_closed_loop, fmu_dir):
    """The table of docs/other-tools.md (6 s, 1 ms, FMPy's rows aligned with ours one step later)."""
    runtime, fmpy_closed_loop = fmpy_closed_loop
    ours = master_result(fmu_dir, "jacobi", runtime=runtime)
    n = len(fmpy_closed_loop)
    later = {name: ours[name][1:n + 1] for name in THETA + OMEGA + U}
    t = ours["time"][1:n + 1]
    name, theta, at = _worst(fmpy_closed_loop, later, THETA, t)
    assert (name, at) == ("plant.theta[1]", 0.009) and reads_as(theta, "8.8e-6"), (name, theta, at)
    assert _worst(fmpy_closed_loop, later, THETA, t, 3.5)[1] < 1e-9
    assert reads_as(_worst(fmpy_closed_loop, later, THETA, t, 6.0)[1], "2.2e-12")
    name, omega, at = _worst(fmpy_closed_loop, later, OMEGA, t)
    assert (name, at) == ("plant.omega[1]", 0.004) and reads_as(omega, "1.5e-3"), (name, omega, at)
    assert _worst(fmpy_closed_loop, later, OMEGA, t, 3.91)[1] < 1e-9
    name, u, at = _worst(fmpy_closed_loop, later, U, t)
    first = {name: abs(later[name][0] - fmpy_closed_loop[name][0]) for name in U}
    assert at == 0.001 and reads_as(u, "1.64") and reads_as(first["controller.u[1]"], "1.64"), (name, u, at, first)
    assert reads_as(_worst(fmpy_closed_loop, later, U, t, 6.0)[1], "8e-10")
    # against Gauss-Seidel the difference is ten times larger and does not die out
    gauss_seidel = master_result(fmu_dir, "gauss-seidel", runtime=runtime)
    other = {name: gauss_seidel[name][1:n + 1] for name in THETA}
    assert reads_as(_worst(fmpy_closed_loop, other, THETA, t)[1], "9.8e-5")
    name, late, _ = _worst(fmpy_closed_loop, other, THETA, t, 4.0)
    assert reads_as(float(np.max(np.abs(fmpy_closed_loop["plant.theta[1]"] - other["plant.theta[1]"])[t >= 4.0])),
                    "3.8e-6") and late > 1e-6, (name, late)


def test_fmpy_ignores_the_parameters_of_the_ssd(fmu_dir, tmp_path, monkeypatch):
    """Only the parameter_set argument counts: an SMC export runs as FSMC without it."""
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))  # simulate_ssp leaves its extractions
    ssp = export_ssp(tmp_path / "smc.ssp", fmu_dir, controller="smc")
    stop = 0.02
    without = simulate_ssp(str(ssp), stop_time=stop, step_size=H)
    with_set = simulate_ssp(str(ssp), stop_time=stop, step_size=H, parameter_set=fmpy_parameter_set(ssp))
    fsmc = simulate_ssp(str(ssp), stop_time=stop, step_size=H,
                        parameter_set=fmpy_parameter_set(export_ssp(tmp_path / "fsmc.ssp", fmu_dir)))
    for name in U:
        assert np.array_equal(without[name], fsmc[name]), name
    assert max(max_difference(with_set, fsmc, U).values()) > 1e-6
