"""The reliability catalogue, studies: a design too large, a scheduler that is none, TLS, a table
that is not a study's, factors that cannot act before the stop.

Each refusal comes at once, as one line, before anything is built or run: the command line runs
in a process of its own (with a time limit: the same input hung or ran for minutes before), and
``--out DIR`` has no ``fmus`` folder afterwards (the FMUs are built only after the checks). The
never-answering port and the service of another protocol are TCP servers of this module; the
TLS study runs on a real LocalCluster with certificates that openssl makes.
"""
from __future__ import annotations

import contextlib
import io
import shutil
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from orchestration.dualarm import cli
from orchestration.dualarm.settings import parse_setting
from orchestration.dualarm.study import table
from orchestration.dualarm.study.design import Study, parse_grid
from orchestration.dualarm.study.draws import Distribution
from orchestration.dualarm.study.onsets import idle_warning
from orchestration.dualarm.study.rows import row
from orchestration.dualarm.study.scheduler import HANDSHAKE_TIMEOUT
from tests.external import require_or_skip

ROOT = Path(__file__).resolve().parents[2]


def dualarm(*argv: str, timeout: float = 60) -> subprocess.CompletedProcess:
    """``dualarm ARGV`` in a process of its own; a failure if it is still running after ``timeout`` s."""
    try:
        return subprocess.run([sys.executable, "-m", "orchestration.dualarm.cli", *argv], cwd=ROOT,
                              capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        pytest.fail(f"dualarm {' '.join(argv)} still ran after {timeout:g} s", pytrace=False)


def in_process(*argv: str) -> tuple[int, str]:
    """``dualarm study ARGV`` in this process: the exit status and what it wrote to stderr."""
    stderr = io.StringIO()
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(stderr):
        code = cli.main(["study", *argv])
    return code, stderr.getvalue()


def refused(done: subprocess.CompletedProcess, out: Path, message: str) -> None:
    """The command refused its input in one line with ``message``, and built nothing into ``out``."""
    assert done.returncode == 2, done.stderr
    assert done.stderr.startswith("dualarm study: error: ") and done.stderr.count("\n") == 1, done.stderr
    assert message in done.stderr, done.stderr
    assert not (out / "fmus").exists()


# ---------------------------------------------------------------- a design larger than --max-runs

def test_the_size_of_a_design_is_its_factors_counts_times_samples_times_controllers():
    study = Study(grid=(parse_grid("plant.mu=0.2:0.6:3"), parse_grid("plant.load_mass_final=1,2,3,4,5")),
                  draws=(Distribution("plant.m[1]", "normal", 1.5, 0.1),), samples=7)
    assert study.size == 3 * 5 * 7 * 2 == len(study.runs())
    assert Study(controllers=("smc",)).size == 1 == len(Study(controllers=("smc",)).runs())
    study.check_size(210)
    with pytest.raises(ValueError, match=r"^the study has 210 runs \(3 values of plant.mu x 5 values of "
                                         r"plant.load_mass_final x 7 samples x 2 controllers\), more than "
                                         r"--max-runs 209: "):
        study.check_size(209)


@pytest.mark.parametrize("options, message", [
    # 2 controllers x 10^6 values: ran for minutes before anything happened
    (["--grid", "plant.mu=0.1:0.5:1000000", "--controller", "both"],
     "the study has 2000000 runs (1000000 values of plant.mu x 2 controllers), more than --max-runs 1000000"),
    # 10^10 values: one linspace of 80 GB (a MemoryError traceback)
    (["--grid", "plant.mu=0.1:0.5:10000000000"],
     "--grid plant.mu=0.1:0.5:10000000000: 10000000000 values give more runs than --max-runs 1000000 allows"),
    (["--grid", "plant.mu=0.1,0.2,0.3", "--grid", "plant.g=9,10", "--controller", "smc", "--max-runs", "5"],
     "the study has 6 runs (3 values of plant.mu x 2 values of plant.g x 1 controller), more than --max-runs 5"),
])
def test_a_design_larger_than_max_runs_is_refused_at_once(tmp_path, options, message):
    started = time.monotonic()
    done = dualarm("study", *options, "--out", str(tmp_path), "--scheduler", "tcp://127.0.0.1:1")
    refused(done, tmp_path, message)
    assert time.monotonic() - started < 20


def test_a_study_file_of_a_billion_samples_is_refused_at_once(tmp_path):
    """``samples = 1000000000`` drew a SeedSequence per sample: a MemoryError traceback after 107 s."""
    study = tmp_path / "huge.toml"
    study.write_text('samples = 1000000000\n[draw]\n"plant.mu" = {distribution = "normal", mean = 0.35, std = 0.05}\n'
                     '[grid]\n"plant.load_mass_final" = {start = 1.0, stop = 3.0, count = 1000001}\n')
    done = dualarm("study", str(study), "--out", str(tmp_path / "out"))
    refused(done, tmp_path / "out", f"study file {study}: [grid] plant.load_mass_final: 1000001 values give more runs")
    study.write_text('samples = 1000000000\n[draw]\n"plant.mu" = {distribution = "normal", mean = 0.35, std = 0.05}\n')
    done = dualarm("study", str(study), "--out", str(tmp_path / "out"))
    refused(done, tmp_path / "out", "the study has 1000000000 runs (1000000000 samples x 1 controller), more than "
                                    "--max-runs 1000000: give fewer values or samples, or a larger --max-runs")


# ---------------------------------------------------------------- --scheduler: a port that is no Dask scheduler

@contextlib.contextmanager
def tcp_server(answer: bytes | None):
    """A TCP server on a free port of the loopback: it accepts every connection and, to the first
    bytes it receives, replies ``answer`` (None: never a byte); yields its tcp:// address."""
    server = socket.create_server(("127.0.0.1", 0))
    accepted: list[socket.socket] = []

    def serve():
        while True:
            try:
                connection, _ = server.accept()
            except OSError:   # closed
                return
            accepted.append(connection)
            if answer is not None:
                connection.recv(65536)
                connection.sendall(answer)

    thread = threading.Thread(target=serve, daemon=True)
    thread.start()
    try:
        yield f"tcp://127.0.0.1:{server.getsockname()[1]}"
    finally:
        server.close()
        for connection in accepted:
            connection.close()


def test_a_port_that_accepts_and_never_answers_is_refused_within_30_s(tmp_path):
    """Dask's connect timeout does not cover its handshake: the client waited for ever."""
    with tcp_server(None) as address:
        started = time.monotonic()
        done = dualarm("study", "--grid", "plant.mu=0.3,0.5", "--scheduler", address, "--out", str(tmp_path),
                       timeout=45)
        took = time.monotonic() - started
    refused(done, tmp_path, f"--scheduler {address}: the connection was accepted, but no Dask handshake came back "
                            f"within {HANDSHAKE_TIMEOUT:g} s: is a Dask scheduler listening there")
    assert HANDSHAKE_TIMEOUT <= took < 30


def test_a_service_of_another_protocol_is_refused_in_one_line(tmp_path):
    """An HTTP server's answer read as a Dask message: `Unable to allocate 3.07 EiB`, a traceback."""
    with tcp_server(b"HTTP/1.1 400 Bad Request\r\nContent-Length: 0\r\n\r\n") as address:
        done = dualarm("study", "--grid", "plant.mu=0.3,0.5", "--scheduler", address, "--out", str(tmp_path))
    refused(done, tmp_path, f"--scheduler {address}: the service there does not answer as Dask does (another "
                            f"program on that port")


def test_a_port_where_nothing_listens_is_refused_at_once(tmp_path):
    with socket.socket() as bound:   # bound, so that no other program takes the port, and not listening
        bound.bind(("127.0.0.1", 0))
        address = f"tcp://127.0.0.1:{bound.getsockname()[1]}"
        started = time.monotonic()
        done = dualarm("study", "--grid", "plant.mu=0.3,0.5", "--scheduler", address, "--out", str(tmp_path))
    refused(done, tmp_path, f"--scheduler {address}: cannot connect: [Errno 111] Connection refused")
    assert time.monotonic() - started < 15


# ---------------------------------------------------------------- tls://

@pytest.mark.parametrize("options, message", [
    # TLS without certificates: a TypeError traceback (`TLS expects a ssl_context argument`)
    (["--scheduler", "tls://127.0.0.1:1"], "--scheduler tls://127.0.0.1:1: TLS needs the cluster's CA certificate "
                                           "and this client's certificate and key: give --tls-ca-file, --tls-cert"),
    (["--scheduler", "tcp://127.0.0.1:1", "--tls-ca-file", __file__],
     "--tls-ca-file: TLS options are for a tls:// scheduler (--scheduler tcp://127.0.0.1:1 is tcp://)"),
    (["--tls-cert", __file__], "--tls-cert: TLS options are for a tls:// scheduler (the local cluster has none)"),
    (["--scheduler", "tls://127.0.0.1:1", "--tls-ca-file", "/nonexistent/ca.pem", "--tls-cert", __file__],
     "--tls-ca-file /nonexistent/ca.pem: No such file or directory"),
])
def test_tls_without_what_it_needs_is_refused_in_one_line(tmp_path, options, message):
    done = dualarm("study", "--grid", "plant.mu=0.3,0.5", *options, "--out", str(tmp_path))
    refused(done, tmp_path, message)


@pytest.fixture(scope="module")
def certificates(tmp_path_factory):
    """A CA and one certificate it signed (the scheduler's, the workers' and the client's): the files."""
    if shutil.which("openssl") is None:
        require_or_skip("openssl is not installed (the TLS study's certificates)")
    folder = tmp_path_factory.mktemp("tls")
    for command in (["req", "-x509", "-newkey", "rsa:2048", "-nodes", "-keyout", "ca.key", "-out", "ca.pem",
                     "-days", "2", "-subj", "/CN=dualarm test CA"],
                    ["req", "-newkey", "rsa:2048", "-nodes", "-keyout", "node.key", "-out", "node.csr",
                     "-subj", "/CN=dualarm"],
                    ["x509", "-req", "-in", "node.csr", "-CA", "ca.pem", "-CAkey", "ca.key", "-CAcreateserial",
                     "-out", "node.pem", "-days", "2"]):
        subprocess.run(["openssl", *command], cwd=folder, check=True, capture_output=True)
    return {name: str(folder / name) for name in ("ca.pem", "node.pem", "node.key")}


@pytest.fixture(scope="module")
def tls_cluster(certificates):
    """A LocalCluster of one worker process that speaks TLS only (tls://, encryption required)."""
    from distributed.security import Security

    from orchestration.dualarm.study.runner import local_cluster

    pairs = {f"tls_{role}_{part}": certificates["node.pem" if part == "cert" else "node.key"]
             for role in ("scheduler", "worker", "client") for part in ("cert", "key")}
    security = Security(tls_ca_file=certificates["ca.pem"], require_encryption=True, **pairs)
    cluster = local_cluster(1, security=security, protocol="tls://")
    yield cluster
    cluster.close()


@pytest.mark.slow
def test_a_tls_cluster_runs_the_study_with_the_tls_options_or_dasks_config(tls_cluster, certificates, fmu_dir,
                                                                            tmp_path):
    import dask

    address = tls_cluster.scheduler_address
    assert address.startswith("tls://")
    study = ["--grid", "plant.mu=0.3", "--controller", "smc", "--stop", "0.05", "--fmus", str(fmu_dir),
             "--scheduler", address]
    code, stderr = in_process(*study, "--tls-ca-file", certificates["ca.pem"], "--tls-cert", certificates["node.pem"],
                              "--tls-key", certificates["node.key"], "--out", str(tmp_path / "options"))
    assert code == 0, stderr
    config = {"distributed.comm.tls.ca-file": certificates["ca.pem"],
              "distributed.comm.tls.client.cert": certificates["node.pem"],
              "distributed.comm.tls.client.key": certificates["node.key"]}
    with dask.config.set(config):
        code, stderr = in_process(*study, "--out", str(tmp_path / "config"))
    assert code == 0, stderr
    for out in ("options", "config"):
        rows, _ = table.read_table(tmp_path / out)
        assert [(r["status"], r["worker"].split(":")[0]) for r in rows] == [("ok", "tls")]
    # the same scheduler as tcp://: refused in one line, not read as a message length
    code, stderr = in_process(*study[:-1], address.replace("tls://", "tcp://"), "--out", str(tmp_path / "tcp"))
    assert code == 2 and "the service there does not answer as Dask does" in stderr and "tls://" in stderr, stderr
    # a worker's address
    worker = next(iter(tls_cluster.scheduler_info["workers"]))
    code, stderr = in_process(*study[:-1], worker, "--tls-ca-file", certificates["ca.pem"], "--tls-cert",
                              certificates["node.pem"], "--tls-key", certificates["node.key"],
                              "--out", str(tmp_path / "worker"))
    assert code == 2 and f"--scheduler {worker}: that is a Dask Worker, not a scheduler" in stderr, stderr


# ---------------------------------------------------------------- --resume of a table that is not a study's

def _a_study_table(folder: Path) -> pa.Table:
    study = Study(grid=(parse_grid("plant.mu=0.3,0.5"),), stop=0.3)
    rows = [row(run, "ok", worker="tcp://127.0.0.1:1") for run in study.runs()]
    table.write_table(folder, rows, {"plant.mu": "Real"}, {"study": study.as_dict(), "fmus_sha256": "ab" * 32})
    return pq.read_table(folder / table.PARQUET)


def _with_column(data: pa.Table, name: str, values) -> pa.Table:
    return data.set_column(data.schema.get_field_index(name), name, values)


def _with_meta(data: pa.Table, meta: bytes) -> pa.Table:
    return data.replace_schema_metadata({b"dualarm.study": meta})


FOREIGN = {
    # metadata of the right key but no object: AttributeError ('list' object has no attribute 'get')
    "a list for metadata": (lambda t: _with_meta(t, b"[1, 2]"), "its dualarm.study metadata has no factor types"),
    # no run_id: KeyError 'run_id'
    "no run_id": (lambda t: t.drop_columns(["run_id"]), "its columns are sample, controller, plant.mu"),
    # an integer run_id: every run ran again, then the table could not be written with the new rows
    "an integer run_id": (lambda t: _with_column(t, "run_id", pa.array(range(t.num_rows), pa.int64())),
                          "column run_id is int64, not string"),
    "a factor of text": (lambda t: _with_column(t, "plant.mu", pa.array(["0.3"] * t.num_rows)),
                         "column plant.mu is string, not double"),
    "a run twice": (lambda t: pa.concat_tables([t, t.slice(0, 1)]), "a run_id is missing or given twice"),
    "metadata that is no JSON": (lambda t: _with_meta(t, b"{nope"), "its dualarm.study metadata is not JSON"),
}


@pytest.mark.parametrize("case", FOREIGN)
def test_resume_refuses_a_table_that_is_not_a_studys_before_running_anything(tmp_path, case):
    change, message = FOREIGN[case]
    pq.write_table(change(_a_study_table(tmp_path)), tmp_path / table.PARQUET)
    before = (tmp_path / table.PARQUET).read_bytes()
    code, stderr = in_process("--grid", "plant.mu=0.3,0.5,0.7", "--stop", "0.3", "--resume",
                              "--scheduler", "tcp://127.0.0.1:1", "--out", str(tmp_path))
    assert code == 2 and stderr.count("\n") == 1, stderr
    assert stderr.startswith(f"dualarm study: error: {tmp_path / table.PARQUET} is not a study table written by "
                             f"dualarm study: {message}"), stderr
    assert not (tmp_path / "fmus").exists() and (tmp_path / table.PARQUET).read_bytes() == before


# ---------------------------------------------------------------- factors that cannot act before the stop

def _study(*grid: str, stop: float, settings: tuple[str, ...] = (), **more) -> Study:
    return Study(grid=tuple(parse_grid(g) for g in grid), stop=stop,
                 settings=tuple(parse_setting(s) for s in settings), **more)


@pytest.mark.parametrize("study, warning", [
    (_study("plant.mu=0.3,0.5", stop=1.5),
     "every run stops at 1.5 s, before plant.mu (from the grip, t = 2 s: trajectory.t_grasp) can act: the runs do "
     "not differ in it"),
    (_study("plant.mu=0.3,0.5", "plant.load_mass_final=1,3", stop=1.5),
     "before plant.mu (from the grip, t = 2 s: trajectory.t_grasp) and plant.load_mass_final (from the load "
     "change, t = 3 s: plant.load_mass_change_time) can act: the runs do not differ in them"),
    (_study("plant.load_mass_final=1,3", stop=2.5), "plant.load_mass_final (from the load change, t = 3 s"),
    # the times are the run's parameters: a later grip, a later load change than the defaults
    (_study("plant.mu=0.3,0.5", stop=2.5, settings=("trajectory.t_grasp=2.8",)), "plant.mu (from the grip, t = 2.8 s"),
    (_study("plant.load_mass_final=1,3", stop=3.5, settings=("plant.load_mass_change_time=4",)),
     "plant.load_mass_final (from the load change, t = 4 s"),
    # a load change before the grip: the final mass waits for the grip
    (_study("plant.load_mass_final=1,3", stop=1.5, settings=("plant.load_mass_change_time=1",)),
     "plant.load_mass_final (from the grip, t = 2 s"),
    (_study("plant.mu=0.3,0.5", stop=2.0), None),   # at t = 2 s the grip counts: m g / mu differs
    (_study("plant.mu=0.3,0.5", "trajectory.t_grasp=1,2", stop=1.5), None),   # the earliest grip is before
    (_study("plant.mu=0.3,0.5", stop=1.5, settings=("trajectory.t_grasp=1",)), None),
    (_study("plant.noise_std=0,1", stop=1.5), None),
    (_study("trajectory.circle_r=0.4,0.45", stop=1.0), "trajectory.circle_r (from the grip"),
])
def test_a_study_says_which_factors_cannot_act_before_its_stop(study, warning):
    found = idle_warning(study)
    assert found is None if warning is None else warning in found, found


def test_the_command_line_warns_once_of_factors_that_cannot_act_before_the_stop(tmp_path):
    """`--stop` before the grip varied nothing and said nothing (here the study stops at the
    scheduler refused right after the warning)."""
    done = dualarm("study", "--grid", "plant.mu=0.3,0.5", "--stop", "1.5", "--scheduler", "tcp://127.0.0.1:1",
                   "--out", str(tmp_path))
    assert done.returncode == 2, done.stderr
    warning = ("WARNING dualarm.study: every run stops at 1.5 s, before plant.mu (from the grip, t = 2 s: "
               "trajectory.t_grasp) can act: the runs do not differ in it")
    assert done.stderr.splitlines()[0] == warning and done.stderr.count(warning) == 1, done.stderr
