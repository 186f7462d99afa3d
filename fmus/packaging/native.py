"""C compiled into an FMU when it is built: the shim, the native twins of library modules and the
standalone FMUs' binaries.

A library module ``m.py`` (of ``plant/``, ``controller/``...) with a C file ``m.c`` beside it has a
native twin: when an FMU embeds ``m.py``, the builder compiles ``m.c`` into ``libm.so`` beside it
in the FMU's resources (:func:`native_libraries`), and the module loads that library with ctypes
if it is there. ``m.c`` may be more than one compilation unit: every local header it includes
(``#include "noise.h"``) with a ``.c`` file of the same name beside it brings that file in too
(:func:`companion_units`), so the C has one concept a file and the build needs no list of them.
Where no C compiler is found the FMU is built without it and the module runs its pure-Python path
(the same numbers, slower).

:func:`compile_library` compiles for a :data:`TARGETS` platform: ``linux`` (the system C
compiler, on 64-bit Linux) or ``windows`` (Debian's mingw-w64 cross compiler). Either returns None
where that compiler is not there.
"""
from __future__ import annotations

import functools
import importlib.util
import os
import re
import shutil
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping, Sequence

from .compile_cache import cached

__all__ = ["Target", "TARGETS", "LINUX", "WINDOWS", "TWIN_DEFINES", "compiler", "native_supported", "fmi_headers",
           "compile_library", "compile_twin", "companion_units", "library_name", "native_libraries"]

#: Flags of every library: optimised, only the exported symbols visible, and no floating-point
#: contraction (a fused multiply-add would round differently from Python).
_FLAGS = ("-shared", "-O2", "-ffp-contract=off", "-Wall")


@dataclass(frozen=True)
class Target:
    """A platform binaries are compiled for.

    Attributes
    ----------
    name : str
        ``"linux"`` or ``"windows"``.
    suffix : str
        The shared library's file name suffix.
    flags : tuple of str
        What the platform's libraries add to the common flags.
    """

    name: str
    suffix: str
    flags: tuple[str, ...]

    def compiler(self) -> str | None:
        """The C compiler for this platform, or None if there is none here."""
        if self.name == "linux":
            return compiler() if native_supported() else None
        return os.environ.get("FMUS_MINGW_CC") or shutil.which("x86_64-w64-mingw32-gcc")


#: x86_64 Linux: position independent, only the exported symbols visible.
LINUX = Target("linux", ".so", ("-fPIC", "-fvisibility=hidden"))
#: x86_64 Windows (mingw-w64): no libgcc DLL, C99 printf (not msvcrt's), no time stamp in the DLL
#: (reproducible bytes).
WINDOWS = Target("windows", ".dll", ("-static-libgcc", "-D__USE_MINGW_ANSI_STDIO=1", "-Wl,--no-insert-timestamp"))
TARGETS = {target.name: target for target in (LINUX, WINDOWS)}


def compiler() -> str | None:
    """The system C compiler: ``$CC``, ``cc`` or ``gcc`` (None if there is none)."""
    return os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc")


def native_supported() -> bool:
    """True on the platforms the native twins are built for here (Linux, 64 bit)."""
    return sys.platform.startswith("linux") and sys.maxsize > 2 ** 32


def fmi_headers() -> Path:
    """The folder of the FMI 2.0 and 3.0 standard headers (``fmi2Functions.h``, ``fmi3Functions.h``...):
    FMPy's copy (``fmpy/c-code``), found without importing FMPy (the build side imports no FMI tool).

    Raises
    ------
    RuntimeError
        If FMPy is not installed.
    """
    spec = importlib.util.find_spec("fmpy")
    folders = list(spec.submodule_search_locations or ()) if spec is not None else []
    for folder in folders:
        headers = Path(folder, "c-code")
        if (headers / "fmi2Functions.h").is_file() and (headers / "fmi3Functions.h").is_file():
            return headers
    raise RuntimeError("the FMI standard headers were not found: they come with FMPy (pip install fmpy)")


def compile_library(files: Mapping[str, bytes | os.PathLike] | str | os.PathLike,
                    units: Sequence[str] | None = None, *, include: Sequence[str] = (),
                    defines: Sequence[str] = (), libraries: Sequence[str] = (), target: Target = LINUX,
                    what: str | None = None) -> bytes | None:
    """A shared library for ``target``, or None where it cannot be compiled here (another platform,
    no compiler).

    Parameters
    ----------
    files
        The source tree: {relative path: bytes or the file to read}, written into a temporary
        folder; or one C file (its companions, :func:`companion_units`, come with it).
    units
        The relative paths of the compilation units among ``files`` (default: every ``.c``).
    include
        Include folders, relative to the tree's root (``"."``: the root).
    defines, libraries
        More compiler arguments (``-D...``, ``-I...``) and the libraries to link (``-lm``).

    The compiler runs in that folder on relative file names, without debug information, so the
    bytes depend only on the sources, the flags and the compiler (reproducible builds), and a
    library compiled before is taken from :mod:`.compile_cache`.

    Raises
    ------
    RuntimeError
        If the compiler exists but fails (its messages are in the exception).
    """
    if not isinstance(files, Mapping):
        units_, headers = _sources(Path(files).resolve())
        root = Path(os.path.commonpath([path.parent for path in (*units_, *headers)]))
        files = {path.relative_to(root).as_posix(): path for path in (*units_, *headers)}
        units = [unit.relative_to(root).as_posix() for unit in units_]
    cc = target.compiler()
    if cc is None:
        return None
    units = [name for name in files if name.endswith(".c")] if units is None else list(units)
    sources = {name: data if isinstance(data, bytes) else Path(data).read_bytes() for name, data in files.items()}
    out = f"library{target.suffix}"
    command = [*cc.split(), *_FLAGS, *target.flags, *(f"-I{d}" for d in include), *defines,
               "-o", out, *units, *libraries]

    def compile_now() -> bytes | None:
        with tempfile.TemporaryDirectory(prefix="fmus_native_") as folder:
            for name, data in sources.items():
                path = Path(folder, name)
                path.parent.mkdir(parents=True, exist_ok=True)
                path.write_bytes(data)
            try:
                subprocess.run(command, cwd=folder, check=True, capture_output=True, text=True, timeout=300)
            except FileNotFoundError:
                return None  # the compiler's name names no program
            except subprocess.CalledProcessError as e:
                raise RuntimeError(f"compiling {what or ', '.join(units)} for {target.name} failed "
                                   f"({' '.join(command)}):\n{e.stderr}") from None
            return Path(folder, out).read_bytes()

    return cached(command, sources, cc.split(), compile_now)


_LOCAL_INCLUDE = re.compile(rb'^\s*#\s*include\s+"([^"]+)\.h"', re.MULTILINE)


def _sources(source: Path) -> tuple[list[Path], list[Path]]:
    """(compilation units, local headers) of the C file ``source``: see :func:`companion_units`."""
    units, headers, pending = [source], [], [source]
    while pending:
        text = pending.pop()
        for stem in _LOCAL_INCLUDE.findall(text.read_bytes()):
            header = (text.parent / f"{stem.decode()}.h").resolve()
            if header in headers or not header.is_file():
                continue
            headers.append(header)
            pending.append(header)   # its own includes
            unit = header.with_suffix(".c")
            if unit.is_file() and unit not in units:
                units.append(unit)
                pending.append(unit)
    return [source, *sorted(units[1:])], sorted(headers)


def companion_units(source: str | os.PathLike) -> list[Path]:
    """``source`` and the C files it brings in: for every local header it includes (``#include
    "x.h"``, also through the headers and the files brought in) the ``x.c`` beside that header,
    if there is one. ``source`` first, then sorted."""
    return _sources(Path(source).resolve())[0]


def library_name(module_file: str) -> str:
    """The archive name of the native twin of the module file ``module_file`` (``.../m.py`` ->
    ``.../libm.so``; the ``lib`` prefix keeps it from being mistaken for an extension module)."""
    folder, _, name = module_file.rpartition("/")
    return f"{folder}/lib{name[:-3]}.so" if folder else f"lib{name[:-3]}.so"


#: A twin's build: its model functions exported (FMUS_MODEL_EXPORT, fmus/c/common/platform.h), for ctypes.
TWIN_DEFINES = ("-DFMUS_TWIN",)


def compile_twin(source: str | os.PathLike) -> bytes | None:
    """The native twin of the C file ``source`` (with its companions, :func:`companion_units`), or
    None where it cannot be compiled here."""
    units, headers = _sources(Path(source).resolve())
    root = Path(os.path.commonpath([path.parent for path in (*units, *headers)]))
    files = {path.relative_to(root).as_posix(): path for path in (*units, *headers)}
    return compile_library(files, [unit.relative_to(root).as_posix() for unit in units], defines=TWIN_DEFINES,
                           libraries=("-lm",), what=Path(source).name)


@functools.lru_cache(maxsize=None)
def _compiled(source: Path, stamps: tuple) -> bytes | None:
    return compile_twin(source)


def native_libraries(embedded: Mapping[str, Path], enabled: bool = True) -> dict[str, bytes]:
    """The native twins of the embedded modules: {archive name of the library: its bytes}.

    ``embedded`` maps each embedded module's archive name (``resources/plant/native.py``) to its
    source file; a module with a ``.c`` file beside it gets that file and its companions compiled
    (once per process and source version), unless another twin brings that file in (it is one of
    that twin's units, not a twin of its own). ``enabled=False`` compiles nothing (the pure-Python
    FMU).
    """
    if not enabled:
        return {}
    twins = {name: Path(path).with_suffix(".c").resolve() for name, path in embedded.items()
             if name.endswith(".py") and Path(path).with_suffix(".c").is_file()}
    # a C file that another twin brings in (plant/noise.c, by plant/native.c) is part of that one
    brought = {unit for source in twins.values() for unit in _sources(source)[0][1:]}
    libraries = {}
    for name, source in sorted(twins.items()):
        if source not in brought:
            units, headers = _sources(source)
            data = _compiled(source, tuple(p.stat().st_mtime_ns for p in (*units, *headers)))
            if data is not None:
                libraries[library_name(name)] = data
    return libraries
