"""C compiled into an FMU when it is built: the shim, and the native twins of library modules.

A library module ``m.py`` (of ``plant/``, ``controller/``...) with a C file ``m.c`` beside it has a
native twin: when an FMU embeds ``m.py``, the builder compiles ``m.c`` into ``libm.so`` beside it
in the FMU's resources (:func:`native_libraries`), and the module loads that library with ctypes
if it is there. Where no C compiler is found the FMU is built without it and the module runs its
pure-Python path (the same numbers, slower). Linux, 64 bit, only: elsewhere nothing is compiled.
"""
from __future__ import annotations

import functools
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Mapping, Sequence

__all__ = ["compiler", "native_supported", "compile_library", "library_name", "native_libraries"]

#: Flags of every library: optimised, position independent, only the exported symbols visible,
#: and no floating-point contraction (a fused multiply-add would round differently from Python).
_FLAGS = ("-shared", "-fPIC", "-O2", "-fvisibility=hidden", "-ffp-contract=off", "-Wall")


def compiler() -> str | None:
    """The system C compiler: ``$CC``, ``cc`` or ``gcc`` (None if there is none)."""
    return os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc")


def native_supported() -> bool:
    """True on the platforms the native code is written for (Linux, 64 bit)."""
    return sys.platform.startswith("linux") and sys.maxsize > 2 ** 32


def compile_library(source: str | os.PathLike, *, defines: Sequence[str] = (),
                    libraries: Sequence[str] = (), what: str | None = None) -> bytes | None:
    """The shared library compiled from the C file ``source``, or None where nothing can be
    compiled (another platform, no compiler).

    The compiler runs in a temporary folder on a relative file name, without debug information,
    so the bytes depend only on the source, the flags and the compiler (reproducible builds).

    Raises
    ------
    RuntimeError
        If the compiler exists but fails (its messages are in the exception).
    """
    cc = compiler()
    if not native_supported() or cc is None:
        return None
    source = Path(source)
    with tempfile.TemporaryDirectory(prefix="fmus_native_") as folder:
        Path(folder, source.name).write_bytes(source.read_bytes())
        out = f"lib{source.stem}.so"
        command = [*cc.split(), *_FLAGS, *defines, "-o", out, source.name, *libraries]
        try:
            subprocess.run(command, cwd=folder, check=True, capture_output=True, text=True, timeout=120)
        except FileNotFoundError:
            return None  # $CC names no program
        except subprocess.CalledProcessError as e:
            raise RuntimeError(f"compiling {what or source.name} failed ({' '.join(command)}):\n"
                               f"{e.stderr}") from None
        return Path(folder, out).read_bytes()


def library_name(module_file: str) -> str:
    """The archive name of the native twin of the module file ``module_file`` (``.../m.py`` ->
    ``.../libm.so``; the ``lib`` prefix keeps it from being mistaken for an extension module)."""
    folder, _, name = module_file.rpartition("/")
    return f"{folder}/lib{name[:-3]}.so" if folder else f"lib{name[:-3]}.so"


@functools.lru_cache(maxsize=None)
def _compiled(source: Path, stamp: float) -> bytes | None:
    return compile_library(source)


def native_libraries(embedded: Mapping[str, Path], enabled: bool = True) -> dict[str, bytes]:
    """The native twins of the embedded modules: {archive name of the library: its bytes}.

    ``embedded`` maps each embedded module's archive name (``resources/plant/native.py``) to its
    source file; a module with a ``.c`` file beside it gets that file compiled (once per process
    and source version). ``enabled=False`` compiles nothing (the pure-Python FMU).
    """
    if not enabled:
        return {}
    libraries = {}
    for name, path in sorted(embedded.items()):
        source = Path(path).with_suffix(".c")
        if name.endswith(".py") and source.is_file():
            data = _compiled(source, source.stat().st_mtime)
            if data is not None:
                libraries[library_name(name)] = data
    return libraries
