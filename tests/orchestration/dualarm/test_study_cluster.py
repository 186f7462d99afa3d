"""``dualarm study`` on a real LocalCluster of 2 worker processes: tiny studies (--stop 0.3).

One cluster for the module (the command line reaches it with --scheduler, as it would an
existing cluster); the signal test starts the command's own cluster.
"""
import contextlib
import io
import math
import os
import shutil
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from orchestration.dualarm import cli
from orchestration.dualarm.closed_loop import fmu_paths
from orchestration.dualarm.study import rows as rowdef
from orchestration.dualarm.study import table
from orchestration.dualarm.study.design import Run, Study, parse_grid
from orchestration.dualarm.study.execute import execute
from orchestration.master import raise_interrupted, read_csv

pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parents[3]
STOP = "0.3"
# controller.Gamma_smc = 1e7 makes SMC's torques diverge at once: a failed run (MIMO-FSMC takes its gains from
# the fuzzy unit, so its runs there are ok)
GRID = ["--grid", "plant.mu=0.3,0.5", "--grid", "controller.Gamma_smc=200,1e7", "--controller", "both"]
VOLATILE = {"wall_time_s", "worker"}


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    """The study's LocalCluster of 2 worker processes; their temporary files (FMU extractions,
    which a killed worker leaves) and the dying task's markers in a folder of the test session."""
    from orchestration.dualarm.study.runner import local_cluster

    scratch = tmp_path_factory.mktemp("workers")
    cluster = local_cluster(2, env={"TMPDIR": str(scratch), "DUALARM_TEST_MARKERS": str(scratch)})
    yield cluster
    cluster.close()


@pytest.fixture(scope="module")
def study(cluster, fmu_dir, tmp_path_factory):
    """``study(*options, out=None)``: run ``dualarm study`` on the module's cluster; (status, stdout, stderr, out)."""
    def run(*options, out=None):
        out = out or tmp_path_factory.mktemp("study")
        stdout, stderr = io.StringIO(), io.StringIO()
        with contextlib.redirect_stdout(stdout), contextlib.redirect_stderr(stderr):
            code = cli.main(["study", "--scheduler", cluster.scheduler_address, "--fmus", str(fmu_dir),
                             "--stop", STOP, "--out", str(out), *options])
        return code, stdout.getvalue(), stderr.getvalue(), out
    run.cluster = cluster
    return run


@pytest.fixture(scope="module")
def grid_study(study):
    code, stdout, stderr, out = study(*GRID)
    assert code == 0, stderr
    return stdout, out


def _rows(out):
    rows, meta = table.read_table(out)
    return rows, meta


def _without(rows, keys=VOLATILE):
    return [{k: v for k, v in r.items() if k not in keys} for r in rows]


def test_every_run_is_a_row_and_a_diverging_point_a_failed_row_with_its_message(grid_study):
    stdout, out = grid_study
    rows, meta = _rows(out)
    assert len(rows) == 8 and list(rows[0]) == rowdef.columns(["plant.mu", "controller.Gamma_smc"])
    assert meta["factor_types"] == {"plant.mu": "Real", "controller.Gamma_smc": "Real"}
    assert meta["study"]["grid"] == {"plant.mu": [0.3, 0.5], "controller.Gamma_smc": [200.0, 1e7]}
    failed = [r for r in rows if r["status"] != "ok"]
    assert [(r["controller"], r["controller.Gamma_smc"]) for r in failed] == [("smc", 1e7)] * 2
    for r in failed:
        assert r["status"] == "failed" and "CosimulationError" in r["message"] and "NonFiniteStateError" in r["message"]
        assert r["end_time"] < 0.3 and r["worker"].startswith("tcp://")   # the rows before the failure count
    for r in rows:
        if r["status"] == "ok":
            assert r["message"] == "" and r["end_time"] == pytest.approx(0.3)
            assert all(r[m] is not None and r[m] >= 0 for m in rowdef.METRICS if m not in ("F1_plus_F2_N",
                                                                                             "m_g_over_mu_N"))
            assert r["F1_plus_F2_N"] is None   # the load is gripped at t = 2 s: no force balance yet
        assert r["stop"] == 0.3 and r["step"] == 1e-3 and r["wall_time_s"] > 0
    assert "8 runs: 6 ok, 2 failed, 0 ended early" in stdout and "runs/min" in stdout
    assert "MIMO-FSMC  best" in stdout and "not ok (2):" in stdout
    assert sorted(p.name for p in out.iterdir() if p.suffix == ".png") == ["heatmap_max_error.png"]


def test_the_standalone_fmus_give_the_study_the_same_rows(grid_study, study, standalone_fmus):
    code, _, stderr, out = study(*GRID, "--runtime", "c")
    assert code == 0, stderr
    c, python = _without(_rows(out)[0]), _without(_rows(grid_study[1])[0])
    for a, b in zip(c, python):
        assert {k: (a[k], b[k]) for k in a if a[k] != b[k]} == {}
    assert len(c) == len(python)
    assert (out / "fmus").exists() is False   # --fmus: the standalone FMUs of fmu_dir, none built


def test_a_point_of_the_table_equals_a_single_dualarm_simulate_of_it(grid_study, fmu_dir, tmp_path, capsys,
                                                                    monkeypatch):
    _, out = grid_study
    monkeypatch.setattr(cli, "write_figures", lambda *args, **kwargs: [])   # the numbers are compared, not drawn
    rows, _ = _rows(out)
    row = next(r for r in rows if r["controller"] == "smc" and r["plant.mu"] == 0.5 and r["status"] == "ok")
    code = cli.main(["simulate", "--controller", "smc", "--fmus", str(fmu_dir), "--stop", STOP,
                     "--set", "plant.mu=0.5", "--set", "controller.Gamma_smc=200.0", "--out", str(tmp_path)])
    assert code == 0, capsys.readouterr().err
    result = read_csv(tmp_path / "smc.csv")
    for i in rowdef.JOINTS:
        e = np.abs(result[f"controller.e[{i}]"])
        assert row[f"max_e{i}_deg"] == math.degrees(e.max())
        assert row[f"rms_e{i}_deg"] == pytest.approx(math.degrees(np.sqrt(np.mean(e ** 2))), rel=1e-15)
        assert row[f"max_u{i}_Nm"] == np.abs(result[f"controller.u[{i}]"]).max()
    assert row["end_time"] == result["time"][-1]


def test_the_parquet_and_the_csv_table_agree(grid_study):
    _, out = grid_study
    rows, meta = _rows(out)
    assert table.read_csv_table(out, meta["factor_types"]).to_pylist() == rows
    assert (out / table.CSV).read_text().splitlines()[0].startswith('"run_id","sample","controller","plant.mu"')


def test_resume_runs_only_what_the_folder_has_no_row_of(grid_study, study, tmp_path):
    _, first = grid_study
    out = tmp_path / "resumed"
    shutil.copytree(first, out)
    before, _ = _rows(out)
    code, _, stderr, _ = study(*GRID, out=out)                      # without --resume: refused
    assert code == 2 and "holds a study already" in stderr and "--resume" in stderr

    code, stdout, stderr, _ = study("--grid", "plant.mu=0.3,0.5,0.4", *GRID[2:], "--resume", out=out)
    assert code == 0, stderr
    assert "ran 4 in" in stdout and "8 were done already" in stdout and "12 runs: 9 ok, 3 failed" in stdout
    after, _ = _rows(out)
    assert len(after) == 12 and len({r["run_id"] for r in after}) == 12
    kept = {r["run_id"]: r for r in after}
    assert all(kept[r["run_id"]] == r for r in before)              # wall times and workers too: not run again
    assert [r["plant.mu"] for r in after] == [0.3] * 4 + [0.5] * 4 + [0.4] * 4   # the study's order

    code, stdout, stderr, _ = study("--grid", "plant.mu=0.3,0.5,0.4", *GRID[2:], "--resume", out=out)
    assert code == 0 and "nothing to run: the 12 runs were done already" in stdout
    assert _rows(out)[0] == after

    code, _, stderr, _ = study("--grid", "plant.mu=0.3", "--controller", "both", "--resume", out=out)
    assert code == 2 and "varies plant.mu, controller.Gamma_smc, this one plant.mu" in stderr


MONTE_CARLO = """
controller = "smc"
samples = 2
seed = 5
[draw]
"plant.mu" = {distribution = "normal", mean = 0.35, std = 0.05}
"controller.m_nom[1]" = {distribution = "lognormal", median = 1.5, sigma = 0.1}
"""


def test_a_seeded_monte_carlo_study_gives_the_same_table_again(study, tmp_path):
    path = tmp_path / "mc.toml"
    path.write_text(MONTE_CARLO)
    tables = []
    for name in ("a", "b"):
        code, stdout, stderr, out = study(str(path), out=tmp_path / name)
        assert code == 0, stderr
        tables.append(_rows(out)[0])
    assert _without(tables[0]) == _without(tables[1])
    rows = tables[0]
    assert [r["sample"] for r in rows] == [0, 1] and all(r["status"] == "ok" for r in rows)
    assert len({r["plant.noise_seed"] for r in rows}) == 2 and len({r["max_e1_deg"] for r in rows}) == 2
    assert sorted(p.name for p in (tmp_path / "a").iterdir() if p.suffix == ".png") == ["distribution_max_error.png"]


def test_bad_input_is_refused_before_anything_runs(study):
    for options, message in [(["--grid", "plant.muu=1,2"], "unknown factor plant.muu: the closed loop has no "
                                                            "variable 'muu' in instance 'plant'"),
                             (["--grid", "plant.theta[1]=1,2"], "factor plant.theta[1] is output, not a parameter"),
                             (["--grid", "controller.fuzzy=0,1"], "controller.fuzzy cannot be a factor"),
                             (["--grid", "plant.noise_seed=1.5,2"], "is an Integer: [1.5, 2] has a fraction"),
                             (["--grid", "plant.mu=0.3", "--set", "plant.mu=0.4"], "plant.mu is given more than once"),
                             (["--workers", "2"], "--workers sizes the local cluster")]:
        code, _, stderr, out = study(*options)
        assert code == 2 and message in stderr, (options, stderr)
        assert not (out / table.PARQUET).exists()


def _dies(run, fmu_dir, worker=""):
    """A task that kills its worker process: always at mu = 0.5, once (a marker file) at mu = 0.4."""
    mu = dict(run.values)["plant.mu"]
    marker = Path(os.environ["DUALARM_TEST_MARKERS"]) / f"{run.run_id}"
    if mu == 0.5 or (mu == 0.4 and not marker.exists()):
        marker.touch()
        os._exit(1)
    return execute(run, fmu_dir, worker)


def test_a_worker_that_dies_is_replaced_and_its_run_retried_once_then_recorded_as_failed(cluster, fmu_dir):
    import cloudpickle
    from distributed import Client

    from orchestration.dualarm.study.runner import run_all
    from orchestration.dualarm.study.shipping import FmuShipment, read_fmus

    cloudpickle.register_pickle_by_value(sys.modules[__name__])
    client = Client(cluster)
    first_workers = set(client.scheduler_info()["workers"])
    try:
        # the two that die first, so that both workers die (and are replaced) at once; 5 runs, more than twice
        # the threads: the scheduler queues them and gives a worker one at a time (docs/studies.md)
        runs = Study(grid=(parse_grid("plant.mu=0.4,0.5,0.3,0.2,0.6"),), controllers=("smc",), stop=0.3).runs()
        rows = []
        outcome = run_all(client, runs, FmuShipment(read_fmus(fmu_paths(fmu_dir))), rows.append, task=_dies)
    finally:
        client.close()
        cloudpickle.unregister_pickle_by_value(sys.modules[__name__])
    by_mu = {r["plant.mu"]: r for r in rows}
    assert outcome.ran == 5 and outcome.interrupted is None
    assert all(by_mu[mu]["status"] == "ok" for mu in (0.2, 0.3, 0.4, 0.6))
    assert by_mu[0.4]["worker"] not in first_workers   # both first workers died: retried on a replacement
    assert by_mu[0.5]["status"] == "failed" and by_mu[0.5]["message"].startswith(
        "KilledWorker: 2 worker processes died running it")


def test_a_failure_before_the_run_is_a_failed_row_too(fmu_dir):
    row = execute(Run("fsmc", (("plant.k[1]", 1.5),), 0, 0.3, 1e-3), fmu_dir)
    assert row["status"] == "failed" and "k[1] = 1.5 m lies beyond the end of link 1" in row["message"]
    assert row["end_time"] is None and row["max_e1_deg"] is None


def _finished_rows_written(out, stderr, name):
    rows, _ = _rows(out)
    assert f"interrupted by {name} after {len(rows)} of 20 runs" in stderr and "--resume" in stderr, stderr
    assert 0 < len(rows) < 20 and all(r["status"] == "ok" for r in rows)
    assert "Traceback" not in stderr


def test_sigterm_stops_the_study_cleanly_with_every_finished_row_written(study, tmp_path):
    out = tmp_path / "out"
    running = threading.Event()

    def terminate_after_the_first_row():
        deadline = time.monotonic() + 60
        while not (out / table.PARQUET).exists() and time.monotonic() < deadline:
            time.sleep(0.02)
        if running.is_set():
            os.kill(os.getpid(), signal.SIGTERM)

    before = signal.signal(signal.SIGTERM, raise_interrupted)   # as `dualarm` has it (run_command)
    watcher = threading.Thread(target=terminate_after_the_first_row)
    try:
        running.set()
        watcher.start()
        code, _, stderr, _ = study("--grid", "plant.mu=0.2:0.6:20", "--controller", "smc", "--stop", "0.5", out=out)
        running.clear()
        watcher.join()
    finally:
        signal.signal(signal.SIGTERM, before)
    assert code == 128 + signal.SIGTERM, stderr
    _finished_rows_written(out, stderr, "SIGTERM")
    scheduler = study.cluster.scheduler
    deadline = time.monotonic() + 10   # the runs not finished were cancelled: the scheduler forgets them
    while any(str(key).startswith("dualarm-") for key in scheduler.tasks) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not any(str(key).startswith("dualarm-") for key in scheduler.tasks)


def test_ctrl_c_stops_the_study_and_its_own_cluster_cleanly(fmu_dir, tmp_path):
    """The command's own LocalCluster (--workers 1), and SIGINT to the process group as a terminal's
    Ctrl-C sends it: to the worker processes too."""
    import psutil

    out = tmp_path / "out"
    process = subprocess.Popen([sys.executable, "-m", "orchestration.dualarm.cli", "study", "--grid",
                                "plant.mu=0.2:0.6:20", "--controller", "smc", "--stop", "0.5", "--workers", "1",
                                "--fmus", str(fmu_dir), "--out", str(out)],
                               cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                               start_new_session=True)
    for line in process.stderr:
        if " runs on 1 workers" in line:   # the cluster is up, the runs submitted
            break
    processes = [process.pid, *(p.pid for p in psutil.Process(process.pid).children(recursive=True))]
    deadline = time.monotonic() + 60
    while not (out / table.PARQUET).exists() and time.monotonic() < deadline:
        time.sleep(0.02)
    os.killpg(process.pid, signal.SIGINT)
    _, stderr = process.communicate(timeout=60)
    assert process.returncode == 128 + signal.SIGINT, stderr
    _finished_rows_written(out, stderr, "SIGINT")
    assert len(processes) >= 2   # the command and its worker process (at least)
    _, alive = psutil.wait_procs([psutil.Process(p) for p in processes if psutil.pid_exists(p)], timeout=10)
    assert not [p for p in alive if p.status() != psutil.STATUS_ZOMBIE]


@pytest.mark.skipif(sys.platform == "win32", reason="no fork server on Windows")
def test_a_worker_forked_from_the_fork_server_starts_with_what_a_run_imports():
    """The fork server ``dualarm study`` starts ahead of its cluster imports a run's modules once,
    for every worker it forks: a forked process has them before it imports anything."""
    script = ("import multiprocessing, sys\n"
              "from orchestration.dualarm.study import forking\n"
              "forking.start()\n"
              "assert 'distributed' not in sys.modules   # this process has imported no Dask\n"
              "check = \"import sys; sys.exit(0 if all(m in sys.modules for m in %r) else 3)\" % (forking.PRELOAD,)\n"
              "child = multiprocessing.get_context('forkserver').Process(target=exec, args=(check,))\n"
              "child.start(); child.join(); sys.exit(child.exitcode)\n")
    assert subprocess.run([sys.executable, "-c", script], cwd=ROOT, timeout=60).returncode == 0
