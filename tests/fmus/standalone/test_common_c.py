"""fmus/c/common: the registry of handles, the platform layer and Python's repr of a double, on Linux and
(mingw, wine) Windows."""
from __future__ import annotations

import math
import random
import struct

import pytest

from ctools import HERE, ROOT, compile_c, run, tool

COMMON = ROOT / "fmus" / "c" / "common"


@pytest.fixture(scope="module")
def registry_check(tmp_path_factory):
    out = tmp_path_factory.mktemp("registry")
    return out, [HERE / "c" / "registry_check.c", COMMON / "registry.c"]


def test_handles_are_checked_reused_and_thread_safe_on_linux(registry_check):
    out, sources = registry_check
    program = compile_c(out / "registry_check", sources, libraries=["-lpthread"])
    result = run([program])
    assert result.returncode == 0 and result.stdout == "ok\n", result.stdout + result.stderr


def test_handles_are_checked_reused_and_thread_safe_on_windows_without_winpthread(registry_check, wine):
    out, sources = registry_check
    program = compile_c(out / "registry_check.exe", sources, windows=True)
    imports = run([tool("x86_64-w64-mingw32-objdump"), "-p", program]).stdout
    dlls = sorted({line.split()[-1].lower() for line in imports.splitlines() if "DLL Name" in line})
    assert dlls == ["kernel32.dll", "msvcrt.dll"]   # the SRWLOCK, no winpthread
    result = wine.run([program])
    assert result.returncode == 0 and result.stdout.replace("\r\n", "\n") == "ok\n", result.stdout + result.stderr


def _doubles() -> list[float]:
    """Every power of two and of ten, the edges, and random bit patterns and decimals."""
    rng = random.Random(19)
    xs = [0.0, -0.0, 0.1, 0.001, 1e-5, 1e-4, 1e15, 1e16, 1e22, 1e23, 5e-324, 2.2250738585072014e-308,
          1.7976931348623157e308, math.inf, -math.inf, math.nan, 3.0, 2 / 3, 9007199254740993.0, 1234.5]
    xs += [2.0 ** k for k in range(-1074, 1024)] + [float(f"1e{k}") for k in range(-323, 309)]
    xs += [struct.unpack("<d", rng.getrandbits(64).to_bytes(8, "little"))[0] for _ in range(20000)]
    xs += [round(rng.uniform(-1000, 1000), rng.randint(0, 6)) for _ in range(10000)]
    return xs


@pytest.fixture(scope="module")
def reprs(tmp_path_factory):
    """(doubles, their repr by Python, the input of repr_check.c, its sources)."""
    xs = _doubles()
    lines = "".join(struct.pack(">d", x).hex() + "\n" for x in xs)
    return xs, [repr(x) for x in xs], lines, [HERE / "c" / "repr_check.c", COMMON / "pyrepr.c"]


def test_the_c_repr_of_a_double_is_pythons(reprs, tmp_path):
    xs, expected, lines, sources = reprs
    result = run([compile_c(tmp_path / "repr_check", sources)], input=lines)
    got = result.stdout.splitlines()
    assert len(got) == len(xs)
    assert [(x, r) for x, r, e in zip(xs, got, expected) if r != e] == []


def test_the_c_repr_of_a_double_is_pythons_under_windows_too(reprs, tmp_path, wine):
    xs, expected, lines, sources = reprs
    result = wine.run([compile_c(tmp_path / "repr_check.exe", sources, windows=True)], input=lines)
    assert result.stdout.replace("\r\n", "\n").splitlines() == expected
