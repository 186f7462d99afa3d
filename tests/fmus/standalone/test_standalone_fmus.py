"""What a standalone FMU is made of: its modelDescription beside the pythonfmu build's, its binaries
(what they need and export), its sources (complete, clean C99, compilable by another tool to the
same numbers), its reproducible bytes, and the refusal to build one without both compilers."""
from __future__ import annotations

import re
import shutil
import zipfile
import xml.etree.ElementTree as ET
from pathlib import Path

import fmpy
import pytest

from ctools import STRICT, compile_c, run, tool

import lag_fmu
from fmus.packaging import native
from fmus.packaging.names import fmu_file_name
from fmus.packaging.standalone import COMPILER_PACKAGES, StandaloneBuildError, build_standalone_fmu

FOLDERS = {2: ("linux64", "win64"), 3: ("x86_64-linux", "x86_64-windows")}


def _description(fmu: Path) -> ET.Element:
    with zipfile.ZipFile(fmu) as archive:
        return ET.fromstring(archive.read("modelDescription.xml"))


def _without(root: ET.Element, attributes: set[str]) -> list:
    """Every element as (tag, attributes but those named), SourceFiles left out: the description
    less what differs between the runtimes."""
    return [(e.tag, {k: v for k, v in e.attrib.items() if k not in attributes}) for e in root.iter()
            if e.tag not in ("SourceFiles", "File")]


@pytest.mark.parametrize("fmi", [2, 3])
def test_the_model_description_is_the_pythonfmu_builds_but_where_the_runtime_differs(lag_fmus, fmi):
    python, c = (_description(lag_fmus["TinyLag", runtime, fmi]) for runtime in ("python", "c"))
    differing = {"guid", "instantiationToken", "generationTool", "needsExecutionTool", "canSerializeFMUstate",
                 "canSerializeFMUState"}
    assert _without(c, differing) == _without(python, differing)   # names, references, units, starts, structure
    cosimulation = c.find("CoSimulation")
    assert cosimulation.get("needsExecutionTool") == "false"
    assert cosimulation.get("canSerializeFMUstate" if fmi == 2 else "canSerializeFMUState") == "true"
    assert python.find("CoSimulation").get("needsExecutionTool") == "true"
    assert c.get("generationTool") != python.get("generationTool")
    assert (c.find("CoSimulation/SourceFiles") is not None) == (fmi == 2)


def test_the_four_kinds_have_their_own_names():
    assert [fmu_file_name("M", fmi, runtime) for runtime in ("python", "c") for fmi in (2, 3)] == [
        "M.fmu", "M-fmi3.fmu", "M-c.fmu", "M-c-fmi3.fmu"]
    with pytest.raises(ValueError, match="runtime must be one of"):
        fmu_file_name("M", 2, "java")


@pytest.fixture(scope="module")
def unzipped(lag_fmus, tmp_path_factory):
    """fmi -> the standalone TinyLag FMU extracted."""
    out = {}
    for fmi in (2, 3):
        folder = tmp_path_factory.mktemp(f"standalone{fmi}")
        fmpy.extract(str(lag_fmus["TinyLag", "c", fmi]), unzipdir=str(folder))
        out[fmi] = folder
    return out


def _exports(library: Path) -> list[str]:
    return sorted(run([tool("nm"), "-D", "--defined-only", library]).stdout.split()[2::3])


@pytest.mark.parametrize("fmi", [2, 3])
def test_the_linux_binary_needs_only_libc_and_libm_and_exports_the_shims_fmi_functions(unzipped, lag_fmus, fmi,
                                                                                       tmp_path):
    library = unzipped[fmi] / "binaries" / FOLDERS[fmi][0] / "TinyLag.so"
    dynamic = run([tool("readelf"), "-d", library]).stdout
    assert sorted(re.findall(r"\(NEEDED\)\s+Shared library: \[(.+)\]", dynamic)) == ["libc.so.6", "libm.so.6"]
    with zipfile.ZipFile(lag_fmus["TinyLag", "python", fmi]) as archive:   # the shim of the pythonfmu FMU
        (tmp_path / "shim.so").write_bytes(archive.read(f"binaries/{FOLDERS[fmi][0]}/TinyLag.so"))
    shim = [name for name in _exports(tmp_path / "shim.so") if name.startswith(f"fmi{fmi}")]
    assert _exports(library) == shim        # every FMI function, nothing else
    assert len(shim) == (34 if fmi == 2 else 75)


@pytest.mark.parametrize("fmi", [2, 3])
def test_the_windows_binary_imports_only_kernel32_and_the_c_runtime_and_exports_only_fmi(unzipped, fmi):
    dll = unzipped[fmi] / "binaries" / FOLDERS[fmi][1] / "TinyLag.dll"
    dump = run([tool("x86_64-w64-mingw32-objdump"), "-p", dll]).stdout
    assert sorted(name.lower() for name in re.findall(r"DLL Name: (\S+)", dump)) == ["kernel32.dll", "msvcrt.dll"]
    exports = re.findall(r"^\s*\[\s*\d+\] (\w+)$", dump.split("[Ordinal/Name Pointer] Table")[1], re.M)
    assert exports and all(name.startswith(f"fmi{fmi}") for name in exports), exports
    assert len(exports) == (34 if fmi == 2 else 75)


@pytest.mark.parametrize("fmi", [2, 3])
def test_the_sources_are_complete_and_clean_c99(unzipped, fmi, tmp_path):
    sources = unzipped[fmi] / "sources"
    md = fmpy.read_model_description(str(unzipped[fmi]))   # FMI 3.0: from buildDescription.xml, validated
    units = md.buildConfigurations[0].sourceFileSets[0].sourceFiles
    assert sorted(units) == sorted(p.relative_to(sources).as_posix() for p in sources.rglob("*.c"))
    assert not (unzipped[fmi] / "resources").exists()       # nothing is read from resources/
    headers = native.fmi_headers()
    for windows in (False, True):
        for unit in units:
            compile_c(tmp_path / "unit.o", [sources / unit], windows=windows,
                      flags=(*STRICT, "-c", f"-I{headers}"))


def _simulate(folder: Path, fmi: int) -> list:
    result = fmpy.simulate_fmu(str(folder), fmi_type="CoSimulation", stop_time=1.0, output_interval=0.05,
                               start_values={"u": 1.0, "u_bias": 0.25, "k": 3.0})
    return [tuple(x.hex() if isinstance(x, float) else x for x in row) for row in result]


def test_an_fmi2_fmu_compiled_from_its_sources_by_fmpy_gives_the_same_numbers(unzipped, tmp_path):
    tool("cmake")
    folder = tmp_path / "fmu"
    shutil.copytree(unzipped[2], folder)
    binary = folder / "binaries" / "linux64" / "TinyLag.so"
    binary.unlink()
    from fmpy.build import build_platform_binary

    (tmp_path / "build").mkdir()
    build_platform_binary(str(folder), build_dir=str(tmp_path / "build"))
    assert binary.is_file()
    assert _simulate(folder, 2) == _simulate(unzipped[2], 2)


def test_an_fmi3_fmu_compiled_from_its_build_description_by_gcc_gives_the_same_numbers(unzipped, tmp_path):
    folder = tmp_path / "fmu"
    shutil.copytree(unzipped[3], folder)
    description = ET.parse(folder / "sources" / "buildDescription.xml").getroot()
    configuration = description.find("BuildConfiguration")
    files = configuration.find("SourceFileSet")
    definitions = [f"-D{d.get('name')}={d.get('value')}" for d in files.findall("PreprocessorDefinition")]
    libraries = [f"-l{library.get('name')}" for library in configuration.findall("Library")]
    binary = folder / "binaries" / "x86_64-linux" / f"{configuration.get('modelIdentifier')}.so"
    binary.unlink()
    compile_c(binary, [folder / "sources" / f.get("name") for f in files.findall("SourceFile")], shared=True,
              flags=("-std=c99", "-O2", "-fvisibility=hidden", *definitions, f"-I{native.fmi_headers()}"),
              libraries=libraries)
    assert _simulate(folder, 3) == _simulate(unzipped[3], 3)


def test_the_build_is_reproducible(lag_fmus, tmp_path, monkeypatch):
    monkeypatch.setenv("FMUS_BUILD_CACHE", "off")   # compiled again, not the kept libraries
    again = build_standalone_fmu(lag_fmu.TinyLag, tmp_path, fmi=3)
    assert again.read_bytes() == lag_fmus["TinyLag", "c", 3].read_bytes()


@pytest.mark.parametrize("target", [native.LINUX, native.WINDOWS], ids=["linux", "windows"])
def test_without_either_compiler_there_is_no_standalone_fmu_and_the_message_names_the_package(
        target, monkeypatch, tmp_path):
    monkeypatch.setattr(type(target), "compiler", lambda self: None if self.name == target.name else "gcc"
                        if self.name == "linux" else "x86_64-w64-mingw32-gcc")
    with pytest.raises(StandaloneBuildError) as info:
        build_standalone_fmu(lag_fmu.TinyLag, tmp_path, fmi=2)
    assert COMPILER_PACKAGES[target.name] in str(info.value) and target.name in str(info.value)
    assert "both its Linux and its Windows binary" in str(info.value)
    assert list(tmp_path.iterdir()) == []
