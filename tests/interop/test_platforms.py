"""What each build needs on the machine of the tool that loads it, as docs/other-tools.md's table of
builds and its table of capability flags say: the libraries the shipped binaries link and the
glibc symbol versions they take, the Windows DLLs' imports, and the flags of the modelDescriptions.

The standalone FMUs' Linux binary links libc and libm only, and its newest glibc symbol is
GLIBC_2.14 (``memcpy``; libm's ``exp`` and ``pow`` are taken in the version every glibc has, not the
GLIBC_2.29 one, fmus/c/common/platform.h): it loads on glibc 2.14 or newer. The pythonfmu FMUs' shim
takes GLIBC_2.34 symbols. The standalone Windows DLL imports KERNEL32.dll and msvcrt.dll only; the
pythonfmu FMI 2.0 FMU's win64 DLL is pythonfmu's own, which imports python3.dll.
"""
from __future__ import annotations

import re
import shutil
import subprocess
import zipfile
from pathlib import Path
from xml.etree import ElementTree as ET

import pytest

from external import require_or_skip
from fmus.packaging import FMUS
from fmus.packaging.names import fmu_file_name

pytestmark = [pytest.mark.interop]

DOCS = Path(__file__).resolve().parents[2] / "docs" / "other-tools.md"
LINUX = {2: "linux64", 3: "x86_64-linux"}
WINDOWS = {2: "win64", 3: "x86_64-windows"}


def _tool(name: str, package: str) -> str:
    path = shutil.which(name)
    if path is None:
        require_or_skip(f"{name} is not installed (Debian package {package})")
    return path


def _binary(fmu: Path, name: str, folder: Path) -> Path:
    with zipfile.ZipFile(fmu) as archive:
        out = folder / f"{fmu.stem}-{Path(name).name}"
        out.write_bytes(archive.read(name))
    return out


def _glibc(library: Path) -> tuple[list[str], tuple[int, ...]]:
    """(the NEEDED libraries, the newest GLIBC_x.y symbol version) of a Linux shared library."""
    dynamic = subprocess.run([_tool("readelf", "binutils"), "-d", "-W", str(library)], capture_output=True,
                             text=True, check=True).stdout
    symbols = subprocess.run([_tool("objdump", "binutils"), "-T", str(library)], capture_output=True, text=True,
                             check=True).stdout
    versions = {tuple(int(p) for p in v.split(".")) for v in re.findall(r"GLIBC_([0-9.]+)\)?\s", symbols)}
    return sorted(re.findall(r"\(NEEDED\)\s+Shared library: \[(.+)\]", dynamic)), max(versions)


def _imports(dll: Path) -> list[str]:
    dump = subprocess.run([_tool("x86_64-w64-mingw32-objdump", "binutils-mingw-w64-x86-64"), "-p", str(dll)],
                          capture_output=True, text=True, check=True).stdout
    return sorted(re.findall(r"DLL Name: (\S+)", dump), key=str.lower)


@pytest.mark.parametrize("fmi", [2, 3])
def test_the_standalone_linux_binary_needs_libc_and_libm_of_glibc_2_14(standalone_fmus, fmu_dir, fmi, tmp_path):
    math = set()
    for name in FMUS:
        library = _binary(standalone_fmus[name, fmi], f"binaries/{LINUX[fmi]}/{name}.so", tmp_path)
        assert _glibc(library) == (["libc.so.6", "libm.so.6"], (2, 14)), name
        symbols = subprocess.run([_tool("objdump", "binutils"), "-T", str(library)], capture_output=True,
                                 text=True, check=True).stdout
        math |= set(re.findall(r"\(GLIBC_2\.2\.5\)\s+(exp|pow)$", symbols, re.M))
    assert math == {"exp", "pow"}   # libm's, of the version glibc 2.2.5 introduced
    shim = _binary(fmu_dir / fmu_file_name("DualArmPlant", 2), "binaries/linux64/DualArmPlant.so", tmp_path)
    assert _glibc(shim)[1] == (2, 34)


@pytest.mark.parametrize("fmi", [2, 3])
def test_the_standalone_windows_binary_imports_only_kernel32_and_msvcrt(standalone_fmus, fmi, tmp_path):
    for name in FMUS:
        dll = _binary(standalone_fmus[name, fmi], f"binaries/{WINDOWS[fmi]}/{name}.dll", tmp_path)
        assert _imports(dll) == ["KERNEL32.dll", "msvcrt.dll"], name


def test_the_pythonfmu_windows_binary_needs_python_and_the_fmi3_one_is_missing(fmu_dir, fmi3_fmus, tmp_path):
    dll = _binary(fmu_dir / "DualArmPlant.fmu", "binaries/win64/DualArmPlant.dll", tmp_path)
    assert "python3.dll" in _imports(dll)
    with zipfile.ZipFile(fmi3_fmus["DualArmPlant"]) as archive:
        assert not [n for n in archive.namelist() if n.startswith("binaries/") and "linux" not in n]


def _flag_table() -> dict[str, tuple[str, str]]:
    """docs/other-tools.md's table of capability flags: flag -> (python, c)."""
    text = DOCS.read_text()
    table = text[text.index("| flag | `NAME.fmu` (python) | `NAME-c.fmu` (c) |"):].split("\n\n")[0]
    flags = {}
    for row in table.splitlines()[2:]:
        cells = [c.strip().strip("*") for c in row.strip("|").split("|")]
        for flag in re.findall(r"`(\w+)`", cells[0]):
            flags[flag] = (cells[1], cells[2])
    return flags


def test_the_pages_capability_flags_are_the_modelDescriptions(fmu_dir, standalone_fmus):
    flags = _flag_table()
    assert len(flags) == 10   # every attribute FMI 2.0 gives CoSimulation but modelIdentifier
    for runtime, column in (("python", 0), ("c", 1)):
        for name in FMUS:
            with zipfile.ZipFile(fmu_dir / fmu_file_name(name, 2, runtime)) as archive:
                cosimulation = ET.fromstring(archive.read("modelDescription.xml")).find("CoSimulation")
            declared = {k: v for k, v in cosimulation.attrib.items() if k != "modelIdentifier"}
            assert declared == {flag: values[column] for flag, values in flags.items()}, (runtime, name)
