"""Compiled libraries kept by what made them: sources compiled before take no compiler time.

The builds are reproducible (no debug information, no time stamps, relative file names), so a
library's bytes are a function of its sources, the compiler command and the compiler. They are
kept under the SHA-256 of those three in ``$FMUS_BUILD_CACHE`` (default
``$XDG_CACHE_HOME/fmus-packaging``, else ``~/.cache/fmus-packaging``); ``FMUS_BUILD_CACHE=off``
compiles every time. The compiler is known by its ``--version`` and its executable's size and
modification time, and a header folder named by an absolute ``-I`` (FMPy's FMI headers) by its
headers' names, sizes and modification times. A cache that cannot be read or written is passed
over: the library is compiled as if there were none.
"""
from __future__ import annotations

import functools
import hashlib
import os
import shutil
import subprocess
import tempfile
from pathlib import Path
from typing import Callable, Mapping, Sequence

__all__ = ["cache_folder", "cached"]


def cache_folder() -> Path | None:
    """Where compiled libraries are kept, or None (``FMUS_BUILD_CACHE=off``)."""
    chosen = os.environ.get("FMUS_BUILD_CACHE")
    if chosen is not None:
        return None if chosen.strip().lower() in ("", "off", "0", "no") else Path(chosen)
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base, "fmus-packaging")


@functools.lru_cache(maxsize=None)
def _compiler_identity(program: str) -> str:
    path = shutil.which(program)
    if path is None:
        return program
    status = os.stat(path)
    try:
        version = subprocess.run([path, "--version"], capture_output=True, text=True, timeout=60).stdout
    except (OSError, subprocess.SubprocessError):
        version = ""
    return f"{os.path.realpath(path)} {status.st_size} {status.st_mtime_ns}\n{version}"


def _header_folder_identity(folder: Path) -> str:
    if not folder.is_dir():
        return ""
    return "\n".join(f"{p.relative_to(folder).as_posix()} {p.stat().st_size} {p.stat().st_mtime_ns}"
                     for p in sorted(folder.rglob("*.h")))


def _key(command: Sequence[str], sources: Mapping[str, bytes], compilers: Sequence[str]) -> str:
    digest = hashlib.sha256()
    for program in compilers:
        digest.update(_compiler_identity(program).encode() + b"\0")
    for argument in command:
        digest.update(argument.encode() + b"\0")
        if argument.startswith("-I") and os.path.isabs(argument[2:]):
            digest.update(_header_folder_identity(Path(argument[2:])).encode() + b"\0")
    for name in sorted(sources):
        digest.update(name.encode() + b"\0" + hashlib.sha256(sources[name]).digest())
    return digest.hexdigest()


def cached(command: Sequence[str], sources: Mapping[str, bytes], compilers: Sequence[str],
           compile: Callable[[], bytes | None]) -> bytes | None:
    """The library ``command`` makes of ``sources`` with ``compilers`` (the programs that command
    starts): kept from an earlier ``compile()``, or ``compile()``'s now (kept for the next time
    unless it is None)."""
    folder = cache_folder()
    if folder is None:
        return compile()
    path = folder / _key(command, sources, compilers)
    try:
        return path.read_bytes()
    except OSError:
        pass
    library = compile()
    if library is not None:
        try:
            folder.mkdir(parents=True, exist_ok=True)
            with tempfile.NamedTemporaryFile(dir=folder, prefix=path.name, suffix=".partial", delete=False) as file:
                file.write(library)
            os.replace(file.name, path)
        except OSError:
            pass
    return library
