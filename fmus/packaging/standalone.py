"""Build a standalone FMU: C only, no Python, for FMI 2.0 or 3.0, with Linux and Windows binaries.

:func:`build_standalone_fmu` writes ``NAME-c.fmu`` (FMI 2.0) or ``NAME-c-fmi3.fmu`` (FMI 3.0,
:func:`~fmus.packaging.names.fmu_file_name`) of an adapter class that declares its model in C
(``c_model``)::

    modelDescription.xml                    the same writer and table as the pythonfmu build's
                                            (runtime "c": no execution tool, a serializable FMU
                                            state; FMI 2.0: <SourceFiles>)
    binaries/linux64/NAME.so                x86_64 Linux (gcc): needs libc and libm only
    binaries/win64/NAME.dll                 x86_64 Windows (mingw-w64): KERNEL32 and the C runtime
    sources/fmus/c/standalone/*.c, *.h      the FMI layer (FMI 2.0: fmi2*.c; FMI 3.0: fmi3*.c)
    sources/fmus/c/common/*.c, *.h          what it shares with the shim and the models
    sources/plant/native.c ...              the model's C and the files it brings in
    sources/NAME_table.c                    its FmuTable (fmus.packaging.c_table), with the token
    sources/buildDescription.xml            FMI 3.0: how to compile the sources

FMI 3.0 puts the binaries in ``binaries/x86_64-linux/`` and ``binaries/x86_64-windows/``. The
sources keep the repository's relative paths, so their ``#include "..."`` resolve in sources/ as
they do here; they include the FMI headers, which the importing tool provides (the standard's
rule). Nothing is read from resources/: the FMU has none.

Both binaries are required: a standalone FMU without its Windows binary is not what it promises,
so a missing compiler is an error naming the Debian package that brings it. The bytes depend only
on the sources, the compilers and the flags (fmus.packaging.native), and the zip is
fmus.packaging.archive's.
"""
from __future__ import annotations

import os
import re
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Iterable
from xml.etree.ElementTree import Element, SubElement, indent, tostring

from fmus.runtime.model_description import model_description

from .archive import write_zip
from .c_table import render, table_file_name, table_of
from .names import fmu_file_name
from .native import LINUX, WINDOWS, Target, companion_units, compile_library, fmi_headers

__all__ = ["LAYER", "COMMON", "BINARY_FOLDERS", "COMPILER_PACKAGES", "StandaloneBuildError", "source_files",
           "build_standalone_fmu"]

_C = Path(__file__).resolve().parents[1] / "c"
#: The standalone FMI layer's C, and what it shares with the pythonfmu shims.
LAYER, COMMON = _C / "standalone", _C / "common"
#: The FMI version's own units of the layer (the others serve both versions).
_VERSION_UNITS = {2: ("fmi2.c",), 3: ("fmi3.c", "fmi3_values.c")}
#: The FMI version -> the binaries/ folders of (Linux, Windows).
BINARY_FOLDERS = {2: ("linux64", "win64"), 3: ("x86_64-linux", "x86_64-windows")}
#: The Debian package of each target's compiler.
COMPILER_PACKAGES = {LINUX.name: "gcc", WINDOWS.name: "gcc-mingw-w64-x86-64"}
#: What every unit is compiled with besides fmus.packaging.native's flags: C99 (the sources' language).
#: Nothing else is needed: the C itself hides all but FMI's functions (fmus/c/common/platform.h).
_DEFINES = ("-std=c99",)
_LOCAL_INCLUDE = re.compile(rb'^\s*#\s*include\s+"([^"]+)"', re.MULTILINE)


class StandaloneBuildError(RuntimeError):
    """A standalone FMU cannot be built here (a compiler is missing, a declaration does not fit)."""


def _model_source(cls) -> Path:
    """The model's C file of ``cls.c_model`` (``package/file.c`` in the package that holds it): the
    package beside the adapter's module or above it (the project's ``plant/`` beside ``fmus/``),
    else on ``sys.path``. Not through ``sys.modules``: a pythonfmu build imports the library from
    staged copies, which are gone once it is built."""
    declared = cls.c_model
    if declared is None:
        raise StandaloneBuildError(f"{cls.__name__} declares no c_model: a standalone FMU needs its model in C")
    package, _, name = declared.source.partition("/")
    module_file = getattr(sys.modules.get(cls.__module__), "__file__", None)
    here = [Path(module_file).resolve().parent] if module_file else []
    roots = [*here, *(here[0].parents if here else ()), *(Path(entry or ".").resolve() for entry in sys.path)]
    for root in roots:
        if (root / package / "__init__.py").is_file() and (root / package / name).is_file():
            return (root / package / name).resolve()
    raise StandaloneBuildError(f"{cls.__name__}: its c_model source {declared.source!r} was found in no package "
                               f"{package!r} beside its module or on sys.path")


def _headers(units: Iterable[Path]) -> list[Path]:
    """The local headers the units include, and theirs (``#include "..."`` found beside the includer)."""
    found: list[Path] = []
    pending = list(units)
    while pending:
        file = pending.pop()
        for name in _LOCAL_INCLUDE.findall(file.read_bytes()):
            header = (file.parent / name.decode()).resolve()
            if header.is_file() and header not in found:
                found.append(header)
                pending.append(header)
    return sorted(found)


def source_files(cls, fmi: int) -> tuple[dict[str, Path], list[str]]:
    """({relative path in sources/: file}, the compilation units' relative paths) of the standalone
    FMU of ``cls`` for FMI ``fmi``, without the generated table: the layer, its common units and the
    model's C with the files it brings in, relative to the folder that holds them all."""
    units = [*sorted(p for p in LAYER.glob("*.c") if not p.name.startswith("fmi")),
             *(LAYER / name for name in _VERSION_UNITS[fmi]), *sorted(COMMON.glob("*.c"))]
    units += [unit for unit in companion_units(_model_source(cls)) if unit not in units]
    files = [*units, *_headers(units)]
    root = Path(os.path.commonpath([path.parent for path in files]))
    relative = {path.relative_to(root).as_posix(): path for path in files}
    return relative, [unit.relative_to(root).as_posix() for unit in units]


def _description(cls, fmi: int, sources: list[str]) -> tuple[bytes, str]:
    """The modelDescription.xml (bytes) and its token."""
    root = model_description(cls, fmi, runtime="c", sources=sources)
    token = root.get("guid" if fmi == 2 else "instantiationToken")
    indent(root, space="  ")
    return b'<?xml version="1.0" encoding="UTF-8"?>\n' + tostring(root, encoding="utf-8") + b"\n", token


def _build_description(model_identifier: str, units: list[str]) -> bytes:
    """FMI 3.0's sources/buildDescription.xml: the units, C99, libm."""
    root = Element("fmiBuildDescription", {"fmiVersion": "3.0"})
    configuration = SubElement(root, "BuildConfiguration", {
        "modelIdentifier": model_identifier,
        "description": "the FMI layer (fmus/c/standalone), its common units and the model's C; the FMI "
                       "headers come from the importing tool"})
    sources = SubElement(configuration, "SourceFileSet", {"language": "C99"})
    for unit in units:
        SubElement(sources, "SourceFile", {"name": unit})
    SubElement(configuration, "Library", {"name": "m", "external": "true",
                                          "description": "the C math library (libm, where it is a library of its own)"})
    indent(root, space="  ")
    return b'<?xml version="1.0" encoding="UTF-8"?>\n' + tostring(root, encoding="utf-8") + b"\n"


def _no_compiler(target: Target, what: str) -> StandaloneBuildError:
    return StandaloneBuildError(
        f"{what}: no C compiler for {target.name} here (install the Debian package "
        f"{COMPILER_PACKAGES[target.name]}, see scripts/system-deps.sh): a standalone FMU carries both "
        f"its Linux and its Windows binary")


def _compiled(files: dict[str, bytes], units: list[str], target: Target, what: str) -> bytes:
    # a shared library links with undefined symbols where a DLL does not: a model function the
    # table names and the model's C lacks is an error here too, not at the host's dlopen; the
    # shipped Linux binary takes libm's functions of the versions older glibcs have too (platform.h)
    link = ("-Wl,--no-undefined", "-DFMUS_PORTABLE_GLIBC") if target is LINUX else ()
    binary = compile_library(files, units, defines=(*_DEFINES, f"-I{fmi_headers()}", *link), libraries=("-lm",),
                             target=target, what=what)
    if binary is None:
        raise _no_compiler(target, what)
    return binary


def build_standalone_fmu(cls, out_dir: str | Path, fmi: int = 2) -> Path:
    """Build the standalone FMU of the adapter class ``cls`` into ``out_dir``; the .fmu's path.

    Parameters
    ----------
    cls
        An :class:`~fmus.runtime.slave.AdapterSlave` subclass with a ``c_model``.
    out_dir
        Folder for ``NAME-c.fmu`` / ``NAME-c-fmi3.fmu`` (created if missing; a file there is replaced).
    fmi
        2 (default) or 3.

    Raises
    ------
    StandaloneBuildError
        If a compiler is missing (naming its Debian package) or the class declares no C model.
    RuntimeError
        If a compiler fails (its messages in the exception).
    """
    if fmi not in BINARY_FOLDERS:
        raise ValueError(f"fmi must be 2 or 3, got {fmi!r}")
    identifier = cls.model_identifier
    for target in (LINUX, WINDOWS):     # both, before anything is generated or compiled
        if target.compiler() is None:
            raise _no_compiler(target, f"{identifier} ({target.name})")
    tree, units = source_files(cls, fmi)
    table_name = table_file_name(identifier)
    units = [*units, table_name]
    description, token = _description(cls, fmi, units)
    try:
        table = table_of(cls, token)
    except ValueError as e:
        raise StandaloneBuildError(str(e)) from None
    sources = {name: path.read_bytes() for name, path in tree.items()}
    sources[table_name] = render(table, f"the adapter {cls.__module__}.{cls.__qualname__}").encode()
    linux_folder, windows_folder = BINARY_FOLDERS[fmi]
    with ThreadPoolExecutor(max_workers=2) as pool:   # the two compilers side by side
        linux, windows = (pool.submit(_compiled, sources, units, target, f"{identifier} ({target.name})")
                          for target in (LINUX, WINDOWS))
        binaries = {f"binaries/{linux_folder}/{identifier}.so": linux.result(),
                    f"binaries/{windows_folder}/{identifier}.dll": windows.result()}
    files = {"modelDescription.xml": description, **binaries,
             **{f"sources/{name}": data for name, data in sources.items()}}
    if fmi == 3:
        files["sources/buildDescription.xml"] = _build_description(identifier, units)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    return write_zip(out / fmu_file_name(identifier, fmi, "c"), files,
                     executable=lambda name: name.startswith("binaries/"))
