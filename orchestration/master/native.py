"""The master's own C, compiled on first use into a per-user cache and loaded with ctypes.

The master ships its C as package data (``orchestration/master/c/NAME.c``) and imports nothing
of the FMU builder: :func:`load` compiles a source with the system C compiler (``$CC``, ``cc`` or
``gcc``) the first time it is needed, into ``$XDG_CACHE_HOME/orchestration-master`` (default
``~/.cache/orchestration-master``; ``$ORCHESTRATION_MASTER_CACHE`` names another folder), under a
name made of the digest of the source, the compiler and its flags, so that an edited source or
another compiler builds anew and concurrent processes never see a half-written library. Without a
compiler, or where it fails, :func:`load` raises :class:`NativeUnavailable`, whose message says
why: the caller falls back to its Python twin.
"""

from __future__ import annotations

import ctypes
import functools
import hashlib
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

__all__ = ["NativeUnavailable", "load", "cache_folder"]

SOURCES = Path(__file__).parent / "c"
#: No floating-point contraction: a fused multiply-add would round differently from Python.
FLAGS = ("-shared", "-fPIC", "-O2", "-std=c11", "-D_GNU_SOURCE", "-ffp-contract=off", "-Wall", "-pthread")


class NativeUnavailable(RuntimeError):
    """The master's C cannot be compiled or loaded here (the message says why)."""


def cache_folder() -> Path:
    """Where the compiled libraries are kept."""
    named = os.environ.get("ORCHESTRATION_MASTER_CACHE")
    if named:
        return Path(named)
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base, "orchestration-master")


def _compiler() -> list[str]:
    named = os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc")
    if not named:
        raise NativeUnavailable("no C compiler (set CC, or install gcc)")
    return named.split()


def load(name: str) -> ctypes.CDLL:
    """The library of ``c/NAME.c``, compiled into the cache if it is not there yet (once per
    process: a failure is remembered, so that a study does not compile again at every run).

    Raises
    ------
    NativeUnavailable
        If there is no compiler, it fails, or the library does not load.
    """
    library = _loaded(name)
    if isinstance(library, NativeUnavailable):
        raise library
    return library


@functools.lru_cache(maxsize=None)
def _loaded(name: str) -> ctypes.CDLL | NativeUnavailable:
    try:
        return _load(name)
    except NativeUnavailable as exc:
        return exc


def _load(name: str) -> ctypes.CDLL:
    if not sys.platform.startswith("linux"):
        raise NativeUnavailable(f"the master's C is built on Linux only (this is {sys.platform})")
    source = (SOURCES / f"{name}.c").read_bytes()
    cc = _compiler()
    digest = hashlib.sha256(b"\0".join([source, *(s.encode() for s in (*cc, *FLAGS))])).hexdigest()[:16]
    library = cache_folder() / f"{name}-{digest}.so"
    if not library.is_file():
        _compile(cc, name, source, library)
    try:
        return ctypes.CDLL(str(library))
    except OSError as exc:
        raise NativeUnavailable(f"{library} does not load: {exc}") from None


def _compile(cc: list[str], name: str, source: bytes, library: Path) -> None:
    try:
        library.parent.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryDirectory(dir=library.parent, prefix=f".{name}-") as folder:
            Path(folder, f"{name}.c").write_bytes(source)
            command = [*cc, *FLAGS, "-o", f"{name}.so", f"{name}.c"]
            done = subprocess.run(command, cwd=folder, capture_output=True, text=True, timeout=120)
            if done.returncode != 0:
                raise NativeUnavailable(f"compiling {name}.c failed ({' '.join(command)}): {done.stderr.strip()}")
            os.replace(Path(folder, f"{name}.so"), library)   # atomic: a reader sees all of it or nothing
    except (OSError, subprocess.SubprocessError) as exc:
        raise NativeUnavailable(f"compiling {name}.c into {library.parent} failed: {exc}") from None
