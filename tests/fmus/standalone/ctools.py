"""Compile and run the C of the tests: gcc for this machine, mingw-w64 for Windows, run under wine.

Not a conftest: the test modules import it by name. Every compiler and tool is found through
:func:`tool`, which skips the test where it is missing (and fails it in CI, see tests/external.py).
The flags are the standalone runtime's promise: C99, clean under -Wall -Wextra -pedantic.
"""
from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path
from typing import Sequence

from external import require_or_skip

ROOT = Path(__file__).resolve().parents[3]
HERE = Path(__file__).resolve().parent
#: The flags every C unit of the standalone runtime compiles cleanly with.
STRICT = ("-std=c99", "-Wall", "-Wextra", "-pedantic", "-Werror", "-O2", "-ffp-contract=off")
MINGW = "x86_64-w64-mingw32-gcc"
WINE = "/usr/lib/wine/wine64"
#: The Debian package of each tool the tests use.
PACKAGES = {"gcc": "gcc", MINGW: "gcc-mingw-w64-x86-64", WINE: "wine64", "valgrind": "valgrind",
            "readelf": "binutils", "x86_64-w64-mingw32-objdump": "binutils-mingw-w64-x86-64"}


def tool(name: str) -> str:
    """The path of the program ``name``, or skip (fail in CI) naming its Debian package."""
    path = shutil.which(name) or (name if os.path.isfile(name) and os.access(name, os.X_OK) else None)
    if path is None:
        require_or_skip(f"{name} is not installed (Debian package {PACKAGES.get(name, name)})")
    return path


def compile_c(out: Path, sources: Sequence[str | Path], *, windows: bool = False, shared: bool = False,
              flags: Sequence[str] = STRICT, libraries: Sequence[str] = ()) -> Path:
    """Compile ``sources`` into ``out`` (an executable, or a shared library); AssertionError with
    the compiler's messages if it fails."""
    cc = tool(MINGW if windows else "gcc")
    command = [cc, *flags, *(["-shared", "-fPIC"] if shared and not windows else ["-shared"] if shared else []),
               *(["-static-libgcc", "-D__USE_MINGW_ANSI_STDIO=1"] if windows else []),
               "-o", str(out), *map(str, sources), *libraries]
    result = subprocess.run(command, capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, f"{' '.join(command)}\n{result.stderr}"
    return out


def run(command: Sequence[str | Path], **kwargs) -> subprocess.CompletedProcess:
    """Run ``command``; its result (text output), not checked."""
    return subprocess.run([str(c) for c in command], capture_output=True, text=True, timeout=600, **kwargs)


class Wine:
    """wine64 with a prefix of its own (made at the first run, about 8 s), for a test session."""

    def __init__(self, prefix: Path):
        self.program = tool(WINE)
        self.env = {**os.environ, "WINEPREFIX": str(prefix), "WINEDEBUG": "-all", "WINEDLLOVERRIDES": "mscoree,mshtml="}

    def run(self, command: Sequence[str | Path], **kwargs) -> subprocess.CompletedProcess:
        return subprocess.run([self.program, *map(str, command)], capture_output=True, text=True, timeout=600,
                              env=self.env, **kwargs)
