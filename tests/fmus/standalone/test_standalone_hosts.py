"""The standalone FMUs (the test lag's and the project's) in hosts that are not Python: a C host
compiled here (c/host.c), under an empty environment, under valgrind, from several threads at once,
and its Windows build under wine with the FMUs' Windows binaries.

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

from standalone_cases import ADAPTERS, CASES
from fmus.packaging import native

#: The Windows binary against the Linux one: the bound of the relative difference.
WINDOWS_BOUND = 1e-12
FOLDERS = {2: ("linux64", "win64"), 3: ("x86_64-linux", "x86_64-windows")}
#: What the host sets and reads of each FMU: (the Real inputs set, the Real outputs read, the step).
RUNS = {
    **{name: ({"u": 1.0, "u_bias": 0.5}, ("x", "y[1]", "y[2]"), 0.01) for name in ADAPTERS},
    "DualArmPlant": ({"u[1]": 2.0, "u[3]": -1.0}, ("theta[1]", "omega[1]", "theta[3]", "tip1_x", "F[1]"), 1e-3),
    "MimoFsmcController": ({"theta_ref[1]": 0.3, "theta[2]": -0.1, "omega_ref[3]": 0.2},
                           ("u[1]", "sigma[1]", "u_eq[3]", "Vdot[1]"), 1e-3),
    "LoadTrajectory": ({}, ("theta_ref[1]", "omega_ref[2]", "load_x_ref"), 1e-3),
}
#: The host's tour sets a Real input (a parameter where the FMU has none) and reads a Real output.
TOURS = {**{name: ("u", "x") for name in ADAPTERS}, "DualArmPlant": ("u[1]", "theta[1]"),
         "MimoFsmcController": ("theta_ref[1]", "u[1]"), "LoadTrajectory": ("t_grasp", "theta_ref[1]")}
#: The FMUs run under wine (the test lag in both versions: the layer's two; the project's in FMI 2.0).
WINE_CASES = [("TinyLag", 2), ("TinyLag", 3), ("DualArmPlant", 2), ("MimoFsmcController", 2), ("LoadTrajectory", 2)]


@pytest.fixture(scope="module")
def hosts(tmp_path_factory):
    """The C host for Linux and for Windows."""
    out = tmp_path_factory.mktemp("hosts")
    flags = (*STRICT, f"-I{native.fmi_headers()}")
    return {"linux": compile_c(out / "host", [HERE / "c" / "host.c"], flags=flags, libraries=["-ldl", "-lpthread"]),
            "windows": compile_c(out / "host.exe", [HERE / "c" / "host.c"], windows=True, flags=flags)}


class Unzipped:
    """A standalone FMU extracted: its token, binaries and value references."""

    def __init__(self, name, fmu, folder, fmi: int):
        fmpy.extract(str(fmu), unzipdir=str(folder))
        with zipfile.ZipFile(fmu) as archive:
            root = ET.fromstring(archive.read("modelDescription.xml"))
        self.name, self.fmi = name, fmi
        self.token = root.get("guid" if fmi == 2 else "instantiationToken")
        self.identifier = root.find("CoSimulation").get("modelIdentifier")
        self.vr = {v.name: v.valueReference for v in fmpy.read_model_description(str(folder)).modelVariables}
        self.linux = folder / "binaries" / FOLDERS[fmi][0] / f"{self.identifier}.so"
        self.windows = folder / "binaries" / FOLDERS[fmi][1] / f"{self.identifier}.dll"

    def args(self, command: str, windows: bool = False) -> list[str]:
        return [command, str(self.fmi), self.windows.name if windows else str(self.linux), self.token]

    def run_args(self, steps: int) -> list[str]:
        inputs, outputs, h = RUNS[self.name]
        return [str(steps), repr(h), *(f"{self.vr[n]}={x!r}" for n, x in inputs.items()), "--",
                *(str(self.vr[n]) for n in outputs)]

    def tour_args(self) -> list[str]:
        return [str(self.vr[name]) for name in TOURS[self.name]]


@pytest.fixture(scope="module")
def fmus(fmus_of_both_runtimes, tmp_path_factory):
    """(name, fmi) -> the standalone FMU, extracted once."""
    cache = {}

    def unzipped(name: str, fmi: int) -> Unzipped:
        if (name, fmi) not in cache:
            cache[name, fmi] = Unzipped(name, fmus_of_both_runtimes(name, fmi)[1],
                                        tmp_path_factory.mktemp(f"{name}{fmi}"), fmi)
        return cache[name, fmi]

    return unzipped


def _doubles(lines: str) -> list[list[float]]:
    """The host's lines: each double as the 16 hex digits of its bits."""
    return [[struct.unpack("<d", int(word, 16).to_bytes(8, "little"))[0] for word in line.split()]
            for line in lines.replace("\r\n", "\n").splitlines() if line.strip()]


@pytest.mark.parametrize("name,fmi", CASES, ids=[f"{n}-fmi{v}" for n, v in CASES])
def test_a_c_host_runs_the_fmu_with_no_environment_at_all(hosts, fmus, name, fmi):
    fmu = fmus(name, fmi)
    result = run(["env", "-i", hosts["linux"], *fmu.args("run"), *fmu.run_args(100)])
    assert result.returncode == 0, result.stdout + result.stderr
    rows = _doubles(result.stdout)
    assert len(rows) == 100 and all(math.isfinite(x) for row in rows for x in row)
    if name in ("TinyLag", "TinyHeld"):   # the lag moves towards u + u_bias = 1.5 from 0.5
        assert 0.5 < rows[0][0] < rows[-1][0] < 1.5
    if name != "TinySource":
        assert rows[0] != rows[-1]        # it moved


@pytest.mark.parametrize("fmi", [2, 3])
def test_instances_are_made_and_freed_from_eight_threads_at_once(hosts, fmus, fmi):
    result = run([hosts["linux"], *fmus("TinyLag", fmi).args("threads"), "8", "300"])
    assert result.returncode == 0 and result.stdout == "ok\n", result.stdout + result.stderr


@pytest.mark.parametrize("name,fmi", CASES, ids=[f"{n}-fmi{v}" for n, v in CASES])
def test_valgrind_finds_no_memory_error_in_a_careless_hosts_calls(hosts, fmus, name, fmi, tmp_path):
    fmu = fmus(name, fmi)
    log = tmp_path / "valgrind.log"
    result = run([tool("valgrind"), "--error-exitcode=9", "--leak-check=full", "--errors-for-leak-kinds=definite",
                  f"--log-file={log}", hosts["linux"], *fmu.args("tour"), *fmu.tour_args()])
    assert result.returncode == 0 and result.stdout == "ok\n", result.stdout + log.read_text()
    assert "ERROR SUMMARY: 0 errors" in log.read_text()


@pytest.fixture(scope="module")
def under_wine(hosts, fmus, wine, tmp_path_factory):
    """The Windows host's answers under wine: (name, fmi) -> ((run, threads, tour) results, the
    Linux host's run of the same FMU). One folder, the host and each DLL in turn beside it."""
    folder = tmp_path_factory.mktemp("windows")
    (folder / "host.exe").write_bytes(hosts["windows"].read_bytes())
    out = {}
    for name, fmi in WINE_CASES:
        fmu = fmus(name, fmi)
        (folder / fmu.windows.name).write_bytes(fmu.windows.read_bytes())
        more = [("threads", ["4", "100"]), ("tour", fmu.tour_args())] if name == "TinyLag" else []
        results = [wine.run(["host.exe", *fmu.args(command, windows=True), *arguments], cwd=folder)
                   for command, arguments in (("run", fmu.run_args(200)), *more)]
        out[name, fmi] = results, run([hosts["linux"], *fmu.args("run"), *fmu.run_args(200)])
        (folder / fmu.windows.name).unlink()
    return out


@pytest.mark.parametrize("name,fmi", WINE_CASES, ids=[f"{n}-fmi{v}" for n, v in WINE_CASES])
def test_the_windows_binary_under_wine_agrees_with_the_linux_binary(under_wine, name, fmi):
    (windows, *_), linux = under_wine[name, fmi]
    assert windows.returncode == 0 and linux.returncode == 0, windows.stdout + windows.stderr
    w, x = _doubles(windows.stdout), _doubles(linux.stdout)
    assert len(w) == len(x) == 200
    worst = max(abs(a - b) / max(abs(b), 1e-300) for row_w, row_x in zip(w, x) for a, b in zip(row_w, row_x))
    assert worst <= WINDOWS_BOUND, worst


@pytest.mark.parametrize("fmi", [2, 3])
def test_the_windows_binary_is_thread_safe_and_answers_a_careless_host(under_wine, fmi):
    _, threads, tour = under_wine["TinyLag", fmi][0]
    assert threads.returncode == 0 and threads.stdout.strip() == "ok", threads.stdout + threads.stderr
    assert tour.returncode == 0 and tour.stdout.strip() == "ok", tour.stdout + tour.stderr
    assert "called with an instance that was freed (or is no instance of this FMU)" in tour.stderr
