"""A standalone FMU compiled from its own sources, as docs/other-tools.md tells a user on another
platform to do it, gives the shipped binary's numbers bit for bit.

Each standalone FMU carries its C under ``sources/`` (FMI 2.0 lists the units in
``<SourceFiles>``, FMI 3.0 in ``sources/buildDescription.xml``); the FMI headers come from the
importer (here FMPy's copy, :func:`fmus.packaging.native.fmi_headers`). The page's two ways are
both run here, on Linux, in place of the shipped Linux binary: the ``cc`` command (the plant,
FMI 2.0; the controller, FMI 3.0) and FMPy's ``build_platform_binary`` with cmake (the
trajectory, FMI 2.0). The closed loop of the three rebuilt FMUs is then the loop of the shipped
ones, bit for bit. (tests/fmus/standalone/test_standalone_fmus.py builds a small FMU both ways
with the build's own flags.)
"""
from __future__ import annotations

import re
import shutil
import subprocess
import zipfile
from pathlib import Path

import numpy as np
import pytest

from external import require_or_skip
from fmus.packaging import native
from fmus.packaging.names import fmu_file_name
from interop_support import COMPARED, H, STOP, master_result
from orchestration.dualarm.closed_loop import closed_loop
from orchestration.master import simulate

pytestmark = [pytest.mark.interop, pytest.mark.slow]

DOCS = Path(__file__).resolve().parents[2] / "docs" / "other-tools.md"
#: The page's command, run in ``sources/`` with FMI_HEADERS and BINARY set.
COMMAND = ("cc -std=c99 -O2 -ffp-contract=off -shared -fPIC "
           "-I\"$FMI_HEADERS\" $(find . -name '*.c') -lm -o \"$BINARY\"")
#: The page's FMPy call, on the unzipped FMU (``folder``).
FLAGS = "-ffp-contract=off"   # no contraction into fused multiply-adds, which round otherwise
FMPY_CALL = f'build_platform_binary(folder, cmake_options={{"CMAKE_C_FLAGS:STRING": "{FLAGS}"}})'
FOLDERS = {2: "linux64", 3: "x86_64-linux"}


def _unzip(fmu: Path, folder: Path) -> Path:
    with zipfile.ZipFile(fmu) as archive:
        archive.extractall(folder)
    return folder


def _zip(folder: Path, fmu: Path) -> Path:
    with zipfile.ZipFile(fmu, "w", zipfile.ZIP_DEFLATED) as archive:
        for path in sorted(folder.rglob("*")):
            if path.is_file():
                archive.write(path, path.relative_to(folder).as_posix())
    return fmu


def _without_the_linux_binary(folder: Path, model: str, fmi: int) -> tuple[Path, bytes]:
    binary = folder / "binaries" / FOLDERS[fmi] / f"{model}.so"
    shipped = binary.read_bytes()
    binary.unlink()
    return binary, shipped


def _exports(library: Path) -> list[str]:
    """The functions and data a shared library exports (``nm -D --defined-only``)."""
    nm = shutil.which("nm") or require_or_skip("nm is not installed (Debian package binutils)")
    listed = subprocess.run([nm, "-D", "--defined-only", str(library)], capture_output=True, text=True, check=True)
    return sorted(line.split()[-1] for line in listed.stdout.splitlines())


def _compile_with_cc(folder: Path, model: str, fmi: int) -> bytes:
    binary, shipped = _without_the_linux_binary(folder, model, fmi)
    done = subprocess.run(["bash", "-c", COMMAND], cwd=folder / "sources", capture_output=True, text=True,
                          env={"PATH": "/usr/bin:/bin", "FMI_HEADERS": str(native.fmi_headers()),
                               "BINARY": f"../binaries/{FOLDERS[fmi]}/{model}.so"}, timeout=300)
    assert done.returncode == 0 and done.stderr == "", done.stdout + done.stderr   # no warning either
    assert binary.is_file() and binary.read_bytes() != shipped  # ours, not the build's
    return shipped


def _compile_with_fmpy(folder: Path, model: str, fmi: int, build: Path) -> bytes:
    from fmpy.build import build_platform_binary

    binary, shipped = _without_the_linux_binary(folder, model, fmi)
    build.mkdir()
    # the page's call, with the build folder of the test (default: a temporary one)
    build_platform_binary(folder, build_dir=build, cmake_options={"CMAKE_C_FLAGS:STRING": FLAGS})
    assert binary.is_file() and binary.read_bytes() != shipped
    return shipped


@pytest.fixture(scope="module")
def rebuilt(standalone_fmus, tmp_path_factory):
    """A folder with the three standalone FMUs compiled from their sources: the plant (FMI 2.0) and
    the controller (FMI 3.0) by the page's cc command, the trajectory (FMI 2.0) by FMPy."""
    for tool in ("cc", "cmake"):
        if shutil.which(tool) is None:
            require_or_skip(f"{tool} is not installed (apt-get install gcc cmake)")
    out = tmp_path_factory.mktemp("rebuilt")
    exports = {}
    for model, fmi, how in (("DualArmPlant", 2, "cc"), ("MimoFsmcController", 3, "cc"), ("LoadTrajectory", 2, "fmpy")):
        folder = _unzip(standalone_fmus[model, fmi], tmp_path_factory.mktemp(f"{model}-{fmi}"))
        if how == "cc":
            shipped = _compile_with_cc(folder, model, fmi)
        else:
            shipped = _compile_with_fmpy(folder, model, fmi, tmp_path_factory.mktemp(f"{model}-cmake") / "build")
        (folder.parent / "shipped.so").write_bytes(shipped)
        exports[model] = (_exports(folder / "binaries" / FOLDERS[fmi] / f"{model}.so"),
                          _exports(folder.parent / "shipped.so"))
        _zip(folder, out / fmu_file_name(model, fmi, "c"))
    return out, exports


def test_the_fmus_compiled_from_their_sources_give_the_shipped_numbers_bit_for_bit(rebuilt, fmu_dir):
    ours = simulate(closed_loop(rebuilt[0], fmi={"controller": 3}, runtime="c"), STOP, step=H, algorithm="jacobi",
                    variables=COMPARED, progress=False)
    shipped = master_result(fmu_dir, "jacobi", runtime="c")
    for name in ("time",) + COMPARED:
        assert np.array_equal(ours[name], shipped[name]), name


def test_the_rebuilt_binaries_export_only_the_fmi_functions_as_the_shipped_ones(rebuilt):
    """With no visibility flag (the page's command, FMPy's cmake build): the C hides all but FMI's
    functions itself (fmus/c/common/platform.h); exported, the layer's functions and the FMU's table
    would let a host that loads two FMUs with RTLD_GLOBAL bind the second one's calls to the first
    one's."""
    for model, (ours, shipped) in rebuilt[1].items():
        assert ours == shipped and all(name.startswith(("fmi2", "fmi3")) for name in ours), model
        assert len(ours) in (34, 75), model   # every FMI 2.0 or FMI 3.0 function


#: Loads the libraries named on the command line with RTLD_GLOBAL, in that order, and instantiates
#: each with its own GUID: prints what each fmi2Instantiate logs, and "instance" or "NULL".
GLOBAL_HOST = r"""
import ctypes, sys
LOGGER = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_char_p)
@LOGGER
def log(environment, name, status, category, message):
    print(message.decode(), flush=True)
class Callbacks(ctypes.Structure):
    _fields_ = [(name, ctypes.c_void_p) for name in ("logger", "allocate", "free", "step", "environment")]
libraries = [(ctypes.CDLL(path, mode=ctypes.RTLD_GLOBAL), guid) for path, guid in zip(sys.argv[1::2], sys.argv[2::2])]
for library, guid in libraries:
    library.fmi2Instantiate.restype = ctypes.c_void_p
    callbacks = Callbacks(logger=ctypes.cast(log, ctypes.c_void_p).value)
    c = library.fmi2Instantiate(b"i", 1, guid.encode(), b"", ctypes.byref(callbacks), 0, 1)
    print("instance" if c else "NULL", flush=True)
"""


def test_two_fmus_compiled_from_their_sources_with_no_visibility_flag_live_in_one_global_scope(standalone_fmus,
                                                                                               tmp_path):
    """The page's command has no visibility flag and needs none: the plant's and the trajectory's
    binaries so built, loaded with RTLD_GLOBAL into one process (a process of its own), each
    instantiate with their own GUID: neither takes the other's layer or table."""
    import sys

    arguments = []
    for model in ("DualArmPlant", "LoadTrajectory"):
        folder = _unzip(standalone_fmus[model, 2], tmp_path / model)
        guid = re.search(r'guid="([^"]+)"', (folder / "modelDescription.xml").read_text()).group(1)
        done = subprocess.run(["bash", "-c", COMMAND], cwd=folder / "sources",
                              env={"PATH": "/usr/bin:/bin", "FMI_HEADERS": str(native.fmi_headers()),
                                   "BINARY": "../rebuilt.so"}, capture_output=True, text=True, timeout=300)
        assert done.returncode == 0, done.stderr
        arguments += [str(folder / "rebuilt.so"), guid]
    done = subprocess.run([sys.executable, "-c", GLOBAL_HOST, *arguments], capture_output=True, text=True, timeout=60)
    assert done.stdout.split() == ["instance", "instance"], done.stdout + done.stderr


def test_the_page_shows_the_commands_run_here():
    text = DOCS.read_text()
    assert COMMAND in text
    assert FMPY_CALL in text
