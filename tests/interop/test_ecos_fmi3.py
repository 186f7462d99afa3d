"""ecos (ecospy 0.7.2 in this process, and its C++ command line) runs the FMI 3.0 FMUs as it runs
the FMI 2.0 ones: the same numbers, bit for bit, for the pythonfmu FMUs and the standalone ones
(runtime c, ``NAME-c-fmi3.fmu``), alone and mixed.

ecos loads an FMU of either version through fmi4c (``fmi4c_getFmiVersion`` picks FMI 2.0 or
3.0), so the closed loop of FMI 3.0 FMUs, and a mixed one, is built exactly as test_ecos.py builds
the FMI 2.0 one (:func:`~interop_support.ecos_structure`; an FMI 3.0 Float64 is a real
connection) or read from an SSP written by our master (``write_ssp(closed_loop(..., fmi=3))``).
The FMI 2.0 runs are the oracle; test_ecos.py and test_ecos_cli.py tie those to our Jacobi.

What differs for a user (docs/other-tools.md, *FMI 3.0*):

* fmi4c prints ``Function "fmi3GetVersion" is not provided by this FMU.`` once per FMI 3.0 FMU
  (ecos asks the version before the library is loaded) and ``Loading FMI version 3...`` once per
  instance, on stdout, whatever the log level;
* every variable of causality ``independent``, ``time``, is a Real to ecos: its CSV has the
  columns ``plant::time[REAL]``, ``controller::time[REAL]``, ``trajectory::time[REAL]`` more;
  ``get_real("plant::time")`` is the FMU's own time k h, not ecos's accumulated one;
* ecos instantiates both versions with ``loggingOn = false`` and ignores the statuses. The FMI
  3.0 FMUs still send their error messages, so ecos's debug log shows them in process; the FMI
  2.0 ones, pythonfmu's, stay silent there;
* a NULL from ``fmi3InstantiateCoSimulation`` goes unnoticed by fmi4c, as for FMI 2.0: ecos goes
  on with a failed instance, and the shim answers the NULL instance with fmi3Error.
"""
from __future__ import annotations

import numpy as np
import pytest

from fmus.packaging import build_all, builder
from fmus.packaging.names import RUNTIMES
from fmus.packaging.shim import PythonBinding, compile_shim, python_binding
from interop_support import (COMPARED, H, STEPS, JacobiThenRefresh, ecos_binary, ecos_id, ecos_structure,
                             import_ecospy, master_result, read_ecos_csv, require_python_binding, run_ecos,
                             run_ecos_cli)
from orchestration.dualarm.closed_loop import closed_loop
from orchestration.master import System, write_ssp

pytestmark = [pytest.mark.interop, pytest.mark.slow]

#: The independent variables an FMI 3.0 closed loop adds to ecos's CSV (FMI 2.0 has none).
TIME_COLUMNS = ("trajectory.time", "controller.time", "plant.time")
FMI3_NOISE = ('Function "fmi3GetVersion" is not provided by this FMU.', "Loading FMI version 3...")


@pytest.fixture(scope="module")
def ecospy():
    return import_ecospy()


def _ecos_closed_loop(ecospy, fmu_dir, fmi, runtime="python", steps: int = STEPS, names=COMPARED):
    """ecos on the closed loop of FMI version(s) ``fmi`` and runtime(s) ``runtime`` through its Python
    API, as test_ecos.py."""
    system = closed_loop(fmu_dir, "fsmc", fmi=fmi, runtime=runtime)
    with ecos_structure(ecospy, system) as structure:
        structure.add_parameter_set("closed-loop", {ecos_id(r): v for r, v in system.start_values.items()})
        return run_ecos(ecospy, names, steps, H, structure=structure, parameter_set="closed-loop")


@pytest.fixture(scope="module")
def ecos_fmi2(ecospy, fmu_dir):
    return _ecos_closed_loop(ecospy, fmu_dir, 2)


@pytest.fixture(scope="module", params=RUNTIMES)
def ecos_fmi3(ecospy, fmu_dir, fmi3_fmus, request):
    """ecos on the closed loop of the FMI 3.0 FMUs of each runtime (pythonfmu's, then the standalone ones)."""
    if request.param == "c":
        request.getfixturevalue("standalone_fmus")
    return request.param, _ecos_closed_loop(ecospy, fmu_dir, 3, request.param)


def _assert_same(a, b, names=("time",) + COMPARED):
    for name in names:
        assert np.array_equal(a[name], b[name]), (name, float(np.max(np.abs(a[name] - b[name]))))


def test_ecos_runs_the_fmi3_closed_loop_bit_for_bit_like_the_fmi2_one(ecos_fmi3, ecos_fmi2):
    """The standalone FMI 3.0 loop too: it gives the pythonfmu FMI 2.0 loop's numbers."""
    _, result = ecos_fmi3
    assert len(result["time"]) == STEPS + 1
    _assert_same(result, ecos_fmi2)  # every column, the reported (refreshed) torques too


def test_ecos_fmi3_closed_loop_is_our_jacobi_with_a_second_read(ecos_fmi3, fmu_dir):
    """As test_ecos.py shows for FMI 2.0: 0 in every column but ecos's accumulated time."""
    runtime, result = ecos_fmi3
    ours = master_result(fmu_dir, JacobiThenRefresh(), runtime=runtime)
    np.testing.assert_allclose(result["time"], ours["time"], rtol=0, atol=1e-11)
    _assert_same(result, ours, COMPARED)


@pytest.mark.parametrize("fmi, runtime", [({"controller": 3}, "python"), ({"trajectory": 3, "plant": 3}, "python"),
                                          ({"controller": 3}, {"plant": "c", "controller": "c"})],
                         ids=["controller3", "plant3", "c-plant-c-controller3"])
def test_ecos_runs_a_mixed_closed_loop_bit_for_bit(ecospy, fmu_dir, fmi3_fmus, standalone_fmus, ecos_fmi2,
                                                   fmi, runtime):
    """Versions mixed, and both: a standalone FMI 2.0 plant, a standalone FMI 3.0 controller and
    pythonfmu's FMI 2.0 trajectory."""
    _assert_same(_ecos_closed_loop(ecospy, fmu_dir, fmi, runtime), ecos_fmi2)


PARAMETERS = {"controller::fuzzy": False, "plant::noise_seed": 7, "plant::noise_std": 0.5}
TUNE_AT, TUNED = 500, ("controller::Gamma_smc", 120.0)  # a tunable Float64, set between steps


def _ecos_typed_run(ecospy, fmu_dir, fmi, parameters, tune: bool, steps: int = 1000) -> np.ndarray:
    """Rows after every step: the Int32 seed, the Booleans, the tuned gain, the FMU's time, COMPARED."""
    system = closed_loop(fmu_dir, "fsmc", fmi=fmi)
    rows = []
    with ecos_structure(ecospy, system) as structure:
        structure.add_parameter_set("typed", parameters)
        with ecospy.EcosSimulation(step_size=H, structure=structure) as simulation:

            class Listener(ecospy.SimulationListener):
                def pre(self, info):
                    if tune and info.iterations == TUNE_AT:
                        simulation.set_real(*TUNED)

                def post(self, info):
                    rows.append([simulation.get_integer("plant::noise_seed"),
                                 simulation.get_bool("trajectory::grip"), simulation.get_bool("plant::grip"),
                                 simulation.get_bool("controller::fuzzy"), simulation.get_real(TUNED[0]),
                                 simulation.get_real("plant::noise_std"),
                                 simulation.get_real("plant::time") if fmi == 3 else np.nan]
                                + [simulation.get_real(ecos_id(n)) for n in COMPARED])

            simulation.add_listener("typed", Listener())
            assert simulation.init(parameter_set="typed") is not False
            simulation.step(steps)
            simulation.terminate()
    return np.array(rows, dtype=float)


def test_ecos_sets_and_reads_float64_int32_and_boolean_variables_of_fmi3_fmus(ecospy, fmu_dir, fmi3_fmus):
    """Parameters of the three types in an ecos parameter set, a tunable gain set between steps
    (``set_real``), the values read back (``get_integer``, ``get_bool``, ``get_real``)."""
    fmi3 = _ecos_typed_run(ecospy, fmu_dir, 3, PARAMETERS, tune=True)
    fmi2 = _ecos_typed_run(ecospy, fmu_dir, 2, PARAMETERS, tune=True)
    assert np.array_equal(fmi3[:, :6], fmi2[:, :6]) and np.array_equal(fmi3[:, 7:], fmi2[:, 7:])
    assert np.all(fmi3[:, 0] == 7) and np.all(fmi3[:, 3] == 0) and np.all(fmi3[:, 5] == 0.5)
    assert np.array_equal(fmi3[:, 4], np.where(np.arange(len(fmi3)) < TUNE_AT, 200.0, TUNED[1]))
    # the FMU keeps its own time k h (ecos accumulates t += h)
    assert np.array_equal(fmi3[:, 6], H * np.arange(1, len(fmi3) + 1))
    # each setting took effect: other torques than without the tuning, than the FSMC defaults
    untuned = _ecos_typed_run(ecospy, fmu_dir, 3, PARAMETERS, tune=False)
    assert np.array_equal(untuned[:TUNE_AT, 7:], fmi3[:TUNE_AT, 7:])
    assert not np.array_equal(untuned[TUNE_AT:, 7:], fmi3[TUNE_AT:, 7:])
    defaults = _ecos_typed_run(ecospy, fmu_dir, 3, {"plant::noise_std": 1.0}, tune=False, steps=TUNE_AT)
    assert np.all(defaults[:, 0] == 1) and np.all(defaults[:, 3] == 1)
    assert np.max(np.abs(defaults[:, 7:] - fmi3[:TUNE_AT, 7:])) > 1.0


def test_ecos_resets_and_runs_two_instances_of_one_fmi3_fmu(ecospy, fmi3_fmus, fmu_dir):
    """fmi4c reloads an FMU's library for each instance; ``reset()`` is fmi3Reset. Both as for FMI 2.0."""
    results = {}
    for fmi, fmu in ((2, fmu_dir / "LoadTrajectory.fmu"), (3, fmi3_fmus["LoadTrajectory"])):
        with ecospy.EcosSimulationStructure() as structure:
            structure.add_model("a", str(fmu))
            structure.add_model("b", str(fmu))
            with ecospy.EcosSimulation(step_size=H, structure=structure) as simulation:
                runs = []
                for _ in range(2):
                    simulation.init()
                    simulation.step(100)
                    runs.append((simulation.get_time(), simulation.get_real("a::theta_ref[1]"),
                                 simulation.get_real("b::theta_ref[1]")))
                    simulation.reset()
                simulation.terminate()
        assert runs[0] == runs[1] and runs[0][1] == runs[0][2], (fmi, runs)
        results[fmi] = runs[0]
    assert results[3] == results[2]


def _bad_parameter_run(ecospy, fmu_dir, fmi, runtime) -> tuple[bool, float]:
    """``plant.noise_std = -1`` (rejected by the plant), 5 steps: (init's result, theta[1] at the end)."""
    system = closed_loop(fmu_dir, "fsmc", fmi=fmi, runtime=runtime)
    with ecos_structure(ecospy, system) as structure:
        structure.add_parameter_set("bad", {"plant::noise_std": -1.0})
        with ecospy.EcosSimulation(step_size=H, structure=structure) as simulation:
            initialized = simulation.init(parameter_set="bad")
            simulation.step(5)
            theta = simulation.get_real("plant::theta[1]")
            simulation.terminate()
    return initialized, theta


@pytest.mark.parametrize("runtime", RUNTIMES)
def test_ecos_shows_the_errors_of_an_fmi3_fmu_but_goes_on(ecospy, fmu_dir, fmi3_fmus, capfd, runtime, request):
    """ecos ignores the statuses of both versions; only the FMI 3.0 FMU's messages reach its log
    (a standalone FMU logs what the pythonfmu one does, loggingOn off as on)."""
    fmu = fmi3_fmus["DualArmPlant"] if runtime == "python" else request.getfixturevalue("standalone_fmus")[
        "DualArmPlant", 3]
    ecospy.EcosLib.set_log_level("debug")
    try:
        outputs = {}
        for fmi in (2, 3):
            capfd.readouterr()
            assert _bad_parameter_run(ecospy, fmu_dir, fmi, runtime) == (True, 0.0)  # the plant refuses to step
            outputs[fmi] = capfd.readouterr().out
    finally:
        ecospy.EcosLib.set_log_level("warn")
    message = "noise_std must be non-negative, got -1.0"
    assert f"[plant] Error DualArmPlant '{fmu}': setup_model/compute_outputs failed " \
           f"at t=0.0: ValueError: {message}" in outputs[3]
    assert "doStep(currentCommunicationPoint=0.004, communicationStepSize=0.001) refused" in outputs[3]
    assert message not in outputs[2] and "Initialized." in outputs[2]


@pytest.fixture(scope="module")
def ecos(tmp_path_factory):
    return ecos_binary(tmp_path_factory.mktemp("ecos_fmi3_bin"))


@pytest.mark.parametrize("runtime", RUNTIMES)
def test_the_ecos_command_line_runs_the_fmi3_closed_loop_like_the_fmi2_one(ecos, fmu_dir, fmi3_fmus, tmp_path,
                                                                          runtime, request):
    """A host without Python (only PATH=/usr/bin:/bin): the FMI 3.0 shim starts the build's Python as
    the FMI 2.0 one does; the standalone FMUs need none. The CSV is the FMI 2.0 CSV of the same
    runtime, digit for digit, plus the ``time`` columns (test_ecos_cli.py ties the FMI 2.0 CSVs of
    both runtimes to our Jacobi)."""
    if runtime == "python":
        require_python_binding()
    else:
        request.getfixturevalue("standalone_fmus")
    tables, outputs = {}, {}
    for fmi in (2, 3):
        ssp = write_ssp(closed_loop(fmu_dir, fmi=fmi, runtime=runtime), tmp_path / f"closed_loop_fmi{fmi}.ssp")
        done = run_ecos_cli(ecos, ssp, tmp_path, "6", "--parameterSet", "start-values", "-l", "warn")
        assert done.returncode == 0, done.stdout + done.stderr
        tables[fmi] = read_ecos_csv(tmp_path / f"{ssp.stem}.csv")[1]
        outputs[fmi] = done.stdout
    fmi2, fmi3 = tables[2], tables[3]
    assert set(fmi3) - set(fmi2) == set(TIME_COLUMNS) and set(fmi2) <= set(fmi3)
    for name, column in fmi2.items():
        assert fmi3[name] == column, name
    assert len(fmi3["time"]) == 6000 and fmi3["controller.fuzzy"][0] == "1"
    for name in TIME_COLUMNS:  # the FMU's time, as %f writes it
        assert fmi3[name] == [f"{k * H:.6f}" for k in range(6000)], name
    # fmi4c's messages on stdout, once per FMU and once per instance; none for FMI 2.0
    assert [line for line in outputs[3].splitlines() if line] == [FMI3_NOISE[0]] * 3 + [FMI3_NOISE[1]] * 3
    assert outputs[2].strip() == ""


def test_an_fmi3_fmu_whose_python_environment_is_gone_says_so(ecos, tmp_path, monkeypatch):
    """As for FMI 2.0 (test_ecos_cli.py): exit code 0, zeros, the reason on stderr and in ecos's debug
    log. fmi4c does not see the NULL of fmi3InstantiateCoSimulation, so ecos calls the FMU with a
    NULL instance; the shim answers fmi3Error, without a crash."""
    require_python_binding()
    binding = python_binding()
    gone = PythonBinding(binding.libpython, str(tmp_path / "moved-venv" / "bin" / "python"), binding.include)
    monkeypatch.setattr(builder, "compile_shim", lambda declared: compile_shim(declared, gone))
    fmu = build_all(tmp_path / "gone", ["LoadTrajectory"], fmi=3)["LoadTrajectory"]
    system = System("trajectory_only")
    system.add_instance("trajectory", fmu)
    ssp = write_ssp(system, tmp_path / "gone.ssp")
    done = run_ecos_cli(ecos, ssp, tmp_path, "0.02", "-l", "debug")
    assert done.returncode == 0, done.stdout + done.stderr
    message = f"the Python environment this FMU was built with is gone: {gone.executable}"
    assert message in done.stderr
    assert f"[trajectory] Fatal fmus shim: {message}" in done.stdout  # the FMU's log message
    table, _ = read_ecos_csv(tmp_path / "gone.csv")
    assert np.all(table["trajectory.theta_ref[1]"] == 0.0)


def test_fewer_than_10_steps_end_in_sigfpe_with_fmi3_too(ecos, fmi3_fmus, tmp_path):
    """A pitfall of the command line, not of the FMI version (docs/other-tools.md, *ecos*)."""
    system = System("trajectory_only")
    system.add_instance("trajectory", fmi3_fmus["LoadTrajectory"])
    done = run_ecos_cli(ecos, write_ssp(system, tmp_path / "short.ssp"), tmp_path, "0.005")
    assert done.returncode == -8, done.stdout + done.stderr  # SIGFPE
