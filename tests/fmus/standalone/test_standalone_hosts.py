"""The standalone FMUs in hosts that are not Python: a C host compiled here (c/host.c), under an
empty environment, under valgrind, from several threads at once, and its Windows build under
wine with the FMUs' Windows binaries.

The Windows binary computes with Windows' C library (msvcrt), whose exp and the other libm
functions may round otherwise than glibc's in the last bit. Nothing else differs (the same C, the
same IEEE operations, no contraction), and a rounding difference does not grow in a run of a
stable model: the bound held here is 1e-12 relative for one FMU over 200 steps.
"""
from __future__ import annotations

import math
import struct
import xml.etree.ElementTree as ET
import zipfile

import fmpy
import pytest

from ctools import HERE, STRICT, compile_c, run, tool

from conftest import ADAPTERS
from fmus.packaging import native

#: The Windows binary against the Linux one: the bound of the relative difference.
WINDOWS_BOUND = 1e-12
FOLDERS = {2: ("linux64", "win64"), 3: ("x86_64-linux", "x86_64-windows")}
CASES = [(name, fmi) for name, versions in ADAPTERS.items() for fmi in versions]


@pytest.fixture(scope="module")
def hosts(tmp_path_factory):
    """The C host for Linux and for Windows."""
    out = tmp_path_factory.mktemp("hosts")
    flags = (*STRICT, f"-I{native.fmi_headers()}")
    return {"linux": compile_c(out / "host", [HERE / "c" / "host.c"], flags=flags, libraries=["-ldl", "-lpthread"]),
            "windows": compile_c(out / "host.exe", [HERE / "c" / "host.c"], windows=True, flags=flags)}


class Unzipped:
    """A standalone FMU extracted: its token, binaries and value references."""

    def __init__(self, fmu, folder, fmi: int):
        fmpy.extract(str(fmu), unzipdir=str(folder))
        with zipfile.ZipFile(fmu) as archive:
            root = ET.fromstring(archive.read("modelDescription.xml"))
        self.token = root.get("guid" if fmi == 2 else "instantiationToken")
        self.identifier = root.find("CoSimulation").get("modelIdentifier")
        self.vr = {v.name: v.valueReference for v in fmpy.read_model_description(str(folder)).modelVariables}
        self.linux = folder / "binaries" / FOLDERS[fmi][0] / f"{self.identifier}.so"
        self.windows = folder / "binaries" / FOLDERS[fmi][1] / f"{self.identifier}.dll"
        self.fmi = fmi

    def args(self, command: str, windows: bool = False) -> list[str]:
        return [command, str(self.fmi), self.windows.name if windows else str(self.linux), self.token]

    def run_args(self, steps: int) -> list[str]:
        return [str(steps), "0.01", f"{self.vr['u']}=1.0", f"{self.vr['u_bias']}=0.5", "--",
                *(str(self.vr[name]) for name in ("x", "y[1]", "y[2]"))]


@pytest.fixture(scope="module")
def fmus(lag_fmus, tmp_path_factory):
    return {(name, fmi): Unzipped(lag_fmus[name, "c", fmi], tmp_path_factory.mktemp(f"{name}{fmi}"), fmi)
            for name, fmi in CASES}


def _doubles(lines: str) -> list[list[float]]:
    """The host's lines: each double as the 16 hex digits of its bits."""
    return [[struct.unpack("<d", int(word, 16).to_bytes(8, "little"))[0] for word in line.split()]
            for line in lines.replace("\r\n", "\n").splitlines() if line.strip()]


@pytest.mark.parametrize("name,fmi", CASES, ids=[f"{n}-fmi{v}" for n, v in CASES])
def test_a_c_host_runs_the_fmu_with_no_environment_at_all(hosts, fmus, name, fmi):
    fmu = fmus[name, fmi]
    result = run(["env", "-i", hosts["linux"], *fmu.args("run"), *fmu.run_args(100)])
    assert result.returncode == 0, result.stdout + result.stderr
    rows = _doubles(result.stdout)
    assert len(rows) == 100 and all(math.isfinite(x) for row in rows for x in row)
    if name != "TinySource":   # the lag moves towards u + u_bias = 1.5 from 0.5
        assert 0.5 < rows[0][0] < rows[-1][0] < 1.5


@pytest.mark.parametrize("fmi", [2, 3])
def test_instances_are_made_and_freed_from_eight_threads_at_once(hosts, fmus, fmi):
    result = run([hosts["linux"], *fmus["TinyLag", fmi].args("threads"), "8", "300"])
    assert result.returncode == 0 and result.stdout == "ok\n", result.stdout + result.stderr


@pytest.mark.parametrize("name,fmi", CASES, ids=[f"{n}-fmi{v}" for n, v in CASES])
def test_valgrind_finds_no_memory_error_in_a_careless_hosts_calls(hosts, fmus, name, fmi, tmp_path):
    fmu = fmus[name, fmi]
    log = tmp_path / "valgrind.log"
    result = run([tool("valgrind"), "--error-exitcode=9", "--leak-check=full", "--errors-for-leak-kinds=definite",
                  f"--log-file={log}", hosts["linux"], *fmu.args("tour"), str(fmu.vr["u"]), str(fmu.vr["x"])])
    assert result.returncode == 0 and result.stdout == "ok\n", result.stdout + log.read_text()
    assert "ERROR SUMMARY: 0 errors" in log.read_text()


@pytest.fixture(scope="module")
def under_wine(hosts, fmus, wine, tmp_path_factory):
    """The Windows host's answers under wine: fmi -> (run, threads, tour) results, and the Linux
    host's run of the same FMU."""
    folder = tmp_path_factory.mktemp("windows")
    (folder / "host.exe").write_bytes(hosts["windows"].read_bytes())
    out = {}
    for fmi in (2, 3):
        fmu = fmus["TinyLag", fmi]
        (folder / fmu.windows.name).write_bytes(fmu.windows.read_bytes())
        results = [wine.run(["host.exe", *fmu.args(command, windows=True), *more], cwd=folder)
                   for command, more in (("run", fmu.run_args(200)), ("threads", ["4", "100"]),
                                         ("tour", [str(fmu.vr["u"]), str(fmu.vr["x"])]))]
        out[fmi] = results, run([hosts["linux"], *fmu.args("run"), *fmu.run_args(200)])
        (folder / fmu.windows.name).unlink()
    return out


@pytest.mark.parametrize("fmi", [2, 3])
def test_the_windows_binary_under_wine_agrees_with_the_linux_binary(under_wine, fmi):
    (windows, _, _), linux = under_wine[fmi]
    assert windows.returncode == 0 and linux.returncode == 0, windows.stdout + windows.stderr
    w, x = _doubles(windows.stdout), _doubles(linux.stdout)
    assert len(w) == len(x) == 200
    worst = max(abs(a - b) / max(abs(b), 1e-300) for row_w, row_x in zip(w, x) for a, b in zip(row_w, row_x))
    assert worst <= WINDOWS_BOUND, worst


@pytest.mark.parametrize("fmi", [2, 3])
def test_the_windows_binary_is_thread_safe_and_answers_a_careless_host(under_wine, fmi):
    _, threads, tour = under_wine[fmi][0]
    assert threads.returncode == 0 and threads.stdout.strip() == "ok", threads.stdout + threads.stderr
    assert tour.returncode == 0 and tour.stdout.strip() == "ok", tour.stdout + tour.stderr
    assert "called with an instance that was freed (or is no instance of this FMU)" in tour.stderr
